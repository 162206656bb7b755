//! Fault injection (issue 11, item 3): scaled sensor noise, a latency override, an IMU
//! mounting bias, one weak servo, a servo that stops answering, encoder glitches; and
//! two studies: every servo's P gain scaled (a servo setting other than the model's, for
//! studies of how stiff a gait needs the servos to be), and footstep control on the
//! ground-truth state (`truth_estimate`, what state estimation costs).
//!
//! A [`FaultConfig`] comes from a TOML file with a `[faults]` table (`--faults FILE`,
//! next to `--overrides`) and/or from per-field CLI flags, which override the file. It
//! is validated once ([`FaultConfig::validate`]: every error names the field) and
//! attached to a loaded robot with [`Robot::with_faults`](crate::Robot::with_faults),
//! so every runner (walk, survey, push, sweep, push-stats) uses it.
//!
//! Where each fault acts:
//! - `noise_scale`, `latency`, `servo_gain_scale`, `weak_servo`: applied once in
//!   `Robot::with_faults` (the sensor config's white-noise σ and delays, the position
//!   actuators' gain in a model recompiled from the robot's MJCF, the MuJoCo model's
//!   actuator force range);
//! - `imu_bias_*_deg`, `servo_dropout`, `encoder_glitch`: in the one function that
//!   builds the controller's `Sensors`, `SensorModel::build_sensors`;
//! - `servo_dropout` also in the run loop: the dropped joint's servo receives no new
//!   goal, and the HAL's safe-stop policy (`safe_stop_after`) is mirrored there;
//! - `truth_estimate` in the run loop, which hands the observed true state to the
//!   controller with the sensors.
//!
//! A default `FaultConfig` changes nothing: a run is bit-identical to one without it
//! (tested), and the glitches draw from their own random stream, never from the sensor
//! noise stream.

use crate::error::SimError;
use capture_step_core::JointId;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The HAL board loop's default safe stop: this many consecutive cycles with a stale
/// leg joint stop walking (`capture_step_hal::board_loop::LoopConfig::safe_stop_after`;
/// `Controller::safe_stop`).
pub const HAL_SAFE_STOP_AFTER: u32 = 5;

/// One servo at a fraction of its torque.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeakServo {
    /// The generic joint (`JointId` name, e.g. `left_knee`).
    pub joint: String,
    /// Fraction of the actuators' force range kept, in (0, 1].
    pub fraction: f64,
}

/// A servo that stops answering.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoDropout {
    /// The generic joint.
    pub joint: String,
    /// Simulated time of the first silent tick, s (the first tick at or after it).
    pub start: f64,
    /// Silent control ticks (10 ms each by default).
    pub ticks: u32,
    /// Whether the goals written while it is silent are lost (`true`, the default: the
    /// servo holds its last goal, as a servo cut off the bus) or still reach it
    /// (`false`: only its replies are lost).
    #[serde(default = "yes")]
    pub holds_goal: bool,
}

fn yes() -> bool {
    true
}

/// Encoder glitches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EncoderGlitch {
    /// Per tick and joint, the probability of a glitched reading, in [0, 1].
    pub probability: f64,
    /// A glitched reading is off by ± this many encoder counts (sign 50:50).
    pub counts: u32,
}

/// The faults of one run (`[faults]` in a `--faults` file; every field optional).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FaultConfig {
    /// Multiplies every sensor white-noise σ (gyro, accelerometer, attitude); the
    /// biases are not scaled. Default 1.
    pub noise_scale: f64,
    /// Total loop latency, s, replacing the robot's `observation_delay +
    /// actuation_delay`, split in the robot's own ratio (see the README). The
    /// controller's `footstep.latency` is not changed. Default: the robot's.
    pub latency: Option<f64>,
    /// IMU mounting bias about the trunk's x axis (roll), degrees.
    pub imu_bias_roll_deg: f64,
    /// IMU mounting bias about the trunk's y axis (pitch), degrees.
    pub imu_bias_pitch_deg: f64,
    /// Multiplies the position gain `kp` of every position actuator of the model (MJCF
    /// `<position kp>`: MuJoCo's `gainprm[0]` and `−biasprm[1]`), as a P gain other than
    /// the model's (a Dynamixel MX-106 at P = 64 instead of 32 is 2); the force range
    /// (stall torque), damping, armature and friction are not changed. In [0.1, 10].
    /// Default 1.
    pub servo_gain_scale: f64,
    /// One servo at a fraction of its torque limit.
    pub weak_servo: Option<WeakServo>,
    /// One servo that stops answering for a number of ticks.
    pub servo_dropout: Option<ServoDropout>,
    /// Encoder glitches on every joint.
    pub encoder_glitch: Option<EncoderGlitch>,
    /// As the HAL's board loop: this many consecutive ticks with a stale leg joint stop
    /// walking (`Controller::safe_stop`), latched for the rest of the run (0: never).
    /// Default 5, the HAL's.
    pub safe_stop_after: u32,
    /// A study, not a fault: footstep control runs on the ground truth instead of state
    /// estimation's CoM state and support foot (`Controller::tick_with_external_estimate`),
    /// as old as the sensors (the observation delay), so that a run measures what state
    /// estimation costs. The true state is the tracked point (hip midpoint +
    /// `estimation.com_offset_x/y`, trunk frame) in the footstep frame of the truly lower
    /// foot (ankle heights, 5 mm hysteresis). Default false.
    pub truth_estimate: bool,
}

impl Default for FaultConfig {
    fn default() -> Self {
        FaultConfig {
            noise_scale: 1.0,
            latency: None,
            imu_bias_roll_deg: 0.0,
            imu_bias_pitch_deg: 0.0,
            servo_gain_scale: 1.0,
            weak_servo: None,
            servo_dropout: None,
            encoder_glitch: None,
            safe_stop_after: HAL_SAFE_STOP_AFTER,
            truth_estimate: false,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FaultFile {
    #[serde(default)]
    faults: FaultConfig,
}

fn joint_of(field: &'static str, name: &str) -> Result<JointId, (&'static str, String)> {
    name.parse::<JointId>().map_err(|_| {
        let known: Vec<&str> = JointId::ALL.iter().map(|j| j.name()).collect();
        (
            field,
            format!(
                "`{name}` is not a joint; the joints are {}",
                known.join(", ")
            ),
        )
    })
}

impl FaultConfig {
    /// Whether no fault is set (the default, `safe_stop_after` aside).
    pub fn is_none(&self) -> bool {
        *self
            == FaultConfig {
                safe_stop_after: self.safe_stop_after,
                ..FaultConfig::default()
            }
    }

    /// Reads a TOML file with a `[faults]` table (nothing else); validates it. Errors
    /// name the file and the field.
    pub fn load(path: &Path) -> Result<FaultConfig, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file: FaultFile = toml::from_str(&text).map_err(|e| SimError::Toml {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        file.faults.validate().map_err(|(field, message)| {
            SimError::field(path, format!("faults.{field}"), message)
        })?;
        Ok(file.faults)
    }

    /// Checks every field; the error is `(field, reason)` (the field as a TOML path
    /// inside `[faults]`).
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let range = crate::error::check_range;
        range("noise_scale", self.noise_scale, 0.0, 20.0)?;
        if let Some(l) = self.latency {
            range("latency", l, 0.0, 0.5)?;
        }
        range("imu_bias_roll_deg", self.imu_bias_roll_deg, -30.0, 30.0)?;
        range("imu_bias_pitch_deg", self.imu_bias_pitch_deg, -30.0, 30.0)?;
        range("servo_gain_scale", self.servo_gain_scale, 0.1, 10.0)?;
        if let Some(w) = &self.weak_servo {
            joint_of("weak_servo.joint", &w.joint)?;
            if !(w.fraction.is_finite() && w.fraction > 0.0 && w.fraction <= 1.0) {
                return Err((
                    "weak_servo.fraction",
                    format!("must lie within (0, 1], not {}", w.fraction),
                ));
            }
        }
        if let Some(d) = &self.servo_dropout {
            joint_of("servo_dropout.joint", &d.joint)?;
            range("servo_dropout.start", d.start, 0.0, 3600.0)?;
            if !(1..=1_000_000).contains(&d.ticks) {
                return Err((
                    "servo_dropout.ticks",
                    format!("must lie within [1, 1000000], not {}", d.ticks),
                ));
            }
        }
        if let Some(g) = &self.encoder_glitch {
            range("encoder_glitch.probability", g.probability, 0.0, 1.0)?;
            if !(1..=1 << 20).contains(&g.counts) {
                return Err((
                    "encoder_glitch.counts",
                    format!("must lie within [1, 1048576], not {}", g.counts),
                ));
            }
        }
        Ok(())
    }

    /// The weak servo's joint and fraction (after [`Self::validate`]).
    pub fn weak_joint(&self) -> Option<(JointId, f64)> {
        let w = self.weak_servo.as_ref()?;
        Some((w.joint.parse().ok()?, w.fraction))
    }

    /// Whether the dropped-out servo misses the goals written while it is silent.
    pub fn dropout_holds_goal(&self) -> bool {
        self.servo_dropout.as_ref().is_some_and(|d| d.holds_goal)
    }

    /// The dropped-out servo's joint, first tick time and tick count (after
    /// [`Self::validate`]).
    pub fn dropout_joint(&self) -> Option<(JointId, f64, u32)> {
        let d = self.servo_dropout.as_ref()?;
        Some((d.joint.parse().ok()?, d.start, d.ticks))
    }
}

/// What the faults did in one run (the summary's `fault_report`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FaultReport {
    /// Ticks on which the dropped-out servo did not answer.
    pub dropout_ticks: u32,
    /// Encoder readings glitched (joint-ticks).
    pub glitched_readings: u64,
    /// Simulated time the safe stop latched, s (`None`: it did not).
    pub safe_stop_at_s: Option<f64>,
}

fn split<'a>(text: &'a str, what: &str, n: usize) -> Result<Vec<&'a str>, String> {
    let parts: Vec<&str> = text.split(':').map(str::trim).collect();
    if parts.len() == n {
        Ok(parts)
    } else {
        Err(format!("expected {what}, got `{text}`"))
    }
}

fn number<T: std::str::FromStr>(s: &str) -> Result<T, String>
where
    T::Err: std::fmt::Display,
{
    s.parse::<T>()
        .map_err(|e| format!("`{s}` is not a number: {e}"))
}

/// Parses `--weak-servo JOINT:FRACTION`.
pub fn parse_weak_servo(text: &str) -> Result<WeakServo, String> {
    let p = split(text, "JOINT:FRACTION", 2)?;
    Ok(WeakServo {
        joint: p[0].to_string(),
        fraction: number(p[1])?,
    })
}

/// Parses `--servo-dropout JOINT:START_S:TICKS`.
pub fn parse_servo_dropout(text: &str) -> Result<ServoDropout, String> {
    let p = split(text, "JOINT:START_S:TICKS", 3)?;
    Ok(ServoDropout {
        joint: p[0].to_string(),
        start: number(p[1])?,
        ticks: number(p[2])?,
        holds_goal: true,
    })
}

/// Parses `--encoder-glitch PROBABILITY:COUNTS`.
pub fn parse_encoder_glitch(text: &str) -> Result<EncoderGlitch, String> {
    let p = split(text, "PROBABILITY:COUNTS", 2)?;
    Ok(EncoderGlitch {
        probability: number(p[0])?,
        counts: number(p[1])?,
    })
}

/// Parses `--imu-bias-deg`: `PITCH` (roll 0) or `ROLL,PITCH`, degrees.
pub fn parse_imu_bias(text: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    match parts.as_slice() {
        [p] => Ok([0.0, number(p)?]),
        [r, p] => Ok([number(r)?, number(p)?]),
        _ => Err(format!(
            "expected PITCH or ROLL,PITCH (degrees), got `{text}`"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_none() {
        assert!(FaultConfig::default().validate().is_ok());
        assert!(FaultConfig::default().is_none());
    }

    #[test]
    fn flags_parse() {
        assert_eq!(
            parse_weak_servo("left_knee:0.5"),
            Ok(WeakServo {
                joint: "left_knee".into(),
                fraction: 0.5
            })
        );
        assert_eq!(
            parse_servo_dropout("right_knee:5:50"),
            Ok(ServoDropout {
                joint: "right_knee".into(),
                start: 5.0,
                ticks: 50,
                holds_goal: true
            })
        );
        assert!(parse_servo_dropout("right_knee:5").is_err());
        assert_eq!(parse_imu_bias("2"), Ok([0.0, 2.0]));
        assert_eq!(parse_imu_bias("1,-2"), Ok([1.0, -2.0]));
        assert!(parse_encoder_glitch("0.01:x").is_err());
    }
}
