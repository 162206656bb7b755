//! The sensors as the controller gets them: quantised joint encoders, a noisy and biased
//! trunk IMU, and the loop latency. Everything random comes from one ChaCha8 stream
//! seeded by the scenario's seed, drawn in a fixed order, so a seed fixes the run.
//!
//! The controller's [`Sensors`] value is built in exactly one function,
//! [`SensorModel::build_sensors`]; ground truth never reaches it except through that
//! function's noise, bias, quantisation and delay.
//!
//! Latency: a tick reads the physics state of `observation_delay` ago (the bus read-back
//! and the IMU filter), and its joint targets reach the servos `actuation_delay` later
//! (the bus write). Both are rounded to whole physics steps; their sum is the loop
//! latency the footstep controller's `footstep.latency` should compensate.
//!
//! Faults ([`crate::faults`]) that act here: the IMU mounting bias, the servo dropout
//! and the encoder glitches (see [`SensorModel::with_faults`]). The glitches draw from a
//! second ChaCha8 stream of the same seed (stream [`FAULT_STREAM`]), so the sensor
//! noise stream's draws are the same with and without faults.

use crate::faults::FaultConfig;
use crate::mapped_joint::MappedJoint;
use capture_step_core::estimation::AttitudeSource;
use capture_step_core::joints::JOINT_COUNT;
use capture_step_core::{Config, ImuReading, JointArray, JointId, Sensors};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Which IMU reading the simulated robot delivers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImuKind {
    /// Gyro + accelerometer ([`ImuReading::Raw`]); the core fuses them (Mahony). The
    /// controller's `estimation.attitude.source` must be `GyroAccelerometerFilter`.
    Raw,
    /// Roll and pitch from an IMU with its own fusion ([`ImuReading::Attitude`]), modelled
    /// as the true attitude plus bias and white noise. Needs `ImuAttitude`.
    Attitude,
}

/// Sensor noise, bias, resolution and latency (`[sensors]` in `joints.toml`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// Age of the physics state a tick reads, s (bus read-back, IMU filter).
    pub observation_delay: f64,
    /// Time from a tick to its joint targets reaching the servos, s (bus write).
    pub actuation_delay: f64,
    /// Encoder counts per revolution (MX-106: 4096).
    pub encoder_counts: u32,
    /// The kind of IMU reading.
    pub imu: ImuKind,
    /// Gyro white noise, standard deviation per axis and sample, rad/s.
    pub gyro_noise: f64,
    /// Gyro bias: each axis gets a constant bias drawn once from N(0, this²), rad/s.
    pub gyro_bias: f64,
    /// Accelerometer white noise, standard deviation per axis, m/s².
    pub accel_noise: f64,
    /// Accelerometer bias, standard deviation of the constant per-axis bias, m/s².
    pub accel_bias: f64,
    /// Attitude white noise (for `imu = "attitude"`), rad.
    pub attitude_noise: f64,
    /// Attitude bias, standard deviation of the constant roll/pitch bias, rad.
    pub attitude_bias: f64,
}

impl Default for SensorConfig {
    /// 25 ms total latency (15 ms observation + 10 ms actuation), MX-106 encoders, a
    /// MEMS IMU of the MPU-6000 class in a vibrating trunk (see the README's table).
    fn default() -> Self {
        SensorConfig {
            observation_delay: 0.015,
            actuation_delay: 0.010,
            encoder_counts: 4096,
            imu: ImuKind::Raw,
            gyro_noise: 0.01,
            gyro_bias: 0.01,
            accel_noise: 0.05,
            accel_bias: 0.1,
            attitude_noise: 0.003,
            attitude_bias: 0.005,
        }
    }
}

impl SensorConfig {
    /// Total loop latency, s.
    pub fn latency(&self) -> f64 {
        self.observation_delay + self.actuation_delay
    }

    /// Checks every field; the error is `(field, message)`.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let range = crate::error::check_range;
        range("observation_delay", self.observation_delay, 0.0, 0.5)?;
        range("actuation_delay", self.actuation_delay, 0.0, 0.5)?;
        range("gyro_noise", self.gyro_noise, 0.0, 1.0)?;
        range("gyro_bias", self.gyro_bias, 0.0, 0.1)?;
        range("accel_noise", self.accel_noise, 0.0, 5.0)?;
        range("accel_bias", self.accel_bias, 0.0, 2.0)?;
        range("attitude_noise", self.attitude_noise, 0.0, 0.2)?;
        range("attitude_bias", self.attitude_bias, 0.0, 0.2)?;
        if !(16..=1 << 20).contains(&self.encoder_counts) {
            return Err((
                "encoder_counts",
                format!("must lie within [16, 1048576], not {}", self.encoder_counts),
            ));
        }
        Ok(())
    }

    /// Checks that the controller expects the reading this IMU delivers; the error is
    /// `(config field, message)`.
    pub fn check_against(&self, config: &Config) -> Result<(), (&'static str, String)> {
        let wanted = match self.imu {
            ImuKind::Raw => AttitudeSource::GyroAccelerometerFilter,
            ImuKind::Attitude => AttitudeSource::ImuAttitude,
        };
        if config.estimation.attitude.source != wanted {
            return Err((
                "estimation.attitude.source",
                format!(
                    "is {:?}, but the robot's IMU (joints.toml `sensors.imu` = {:?}) needs {:?}",
                    config.estimation.attitude.source, self.imu, wanted
                ),
            ));
        }
        Ok(())
    }
}

/// The true state the sensors measure, sampled once per physics step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Snapshot {
    /// MJCF joint angles of the mapped joints, in `JointId::ALL` order, rad.
    pub joint_angles: [f64; JOINT_COUNT],
    /// Trunk angular velocity, trunk frame, rad/s.
    pub gyro: [f64; 3],
    /// Trunk specific force, trunk frame, m/s².
    pub accel: [f64; 3],
    /// True trunk roll (Z-Y-X Euler), rad.
    pub roll: f64,
    /// True trunk pitch, rad.
    pub pitch: f64,
    /// The ground truth footstep control is given with `truth_estimate`
    /// (`crate::faults::FaultConfig::truth_estimate`), as old as the readings; zero
    /// (not sampled) without it.
    pub truth: TruthSnapshot,
}

/// The true state behind one [`Snapshot`] (world frame, m, m/s, rad).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TruthSnapshot {
    /// The point state estimation tracks (hip midpoint + `estimation.com_offset_x/y`,
    /// trunk frame) and its velocity.
    pub tracked_point: [f64; 3],
    /// Its velocity.
    pub tracked_velocity: [f64; 3],
    /// Each foot's sole centre (`estimation.foot_height` below the ankle along the
    /// foot's z) and heading (yaw of its x axis), left then right.
    pub soles: [([f64; 3], f64); 2],
    /// Each foot's ankle height, left then right.
    pub ankle_z: [f64; 2],
}

/// The ChaCha8 stream (of the run's seed) the encoder glitches draw from; the sensor
/// noise uses stream 0.
pub const FAULT_STREAM: u64 = 0xFA17;

/// The faults that act on the sensor readings.
#[derive(Clone, Debug)]
struct SensorFaults {
    /// Sensor frame from trunk frame, `R_bᵀ` with `R_b = R_y(pitch) R_x(roll)` (the
    /// IMU mounting bias), for the raw IMU; `None`: no bias.
    imu_rotation: Option<[[f64; 3]; 3]>,
    /// The bias added to a fused attitude reading (roll, pitch), rad.
    attitude_offset: [f64; 2],
    /// Joint, first tick time, ticks.
    dropout: Option<(JointId, f64, u32)>,
    dropout_done: u32,
    /// Probability, counts, and the glitch stream.
    glitch: Option<(f64, f64, ChaCha8Rng)>,
    glitched: u64,
    /// The last value reported per joint (what a stale joint repeats).
    last_reported: JointArray<f32>,
}

/// The noise state of one run: the seeded stream and the biases drawn from it.
#[derive(Clone, Debug)]
pub struct SensorModel {
    config: SensorConfig,
    rng: ChaCha8Rng,
    gyro_bias: [f64; 3],
    accel_bias: [f64; 3],
    attitude_bias: [f64; 2],
    faults: Option<SensorFaults>,
}

impl SensorModel {
    /// A sensor model for one run; the biases are drawn here, from `seed`.
    pub fn new(config: SensorConfig, seed: u64) -> SensorModel {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut draw3 = |sd: f64| {
            [
                gaussian(&mut rng) * sd,
                gaussian(&mut rng) * sd,
                gaussian(&mut rng) * sd,
            ]
        };
        let gyro_bias = draw3(config.gyro_bias);
        let accel_bias = draw3(config.accel_bias);
        let attitude_bias = [
            gaussian(&mut rng) * config.attitude_bias,
            gaussian(&mut rng) * config.attitude_bias,
        ];
        SensorModel {
            config,
            rng,
            gyro_bias,
            accel_bias,
            attitude_bias,
            faults: None,
        }
    }

    /// A sensor model with the faults of `faults` that act on the readings:
    /// - the **IMU mounting bias** (`imu_bias_roll_deg`, `imu_bias_pitch_deg`): the IMU
    ///   is mounted rotated by `R_b = R_y(pitch) R_x(roll)` against the trunk, so a raw
    ///   IMU measures `R_bᵀ ω` and `R_bᵀ f` (the true trunk rate and specific force,
    ///   rotated, before its own bias and noise): standing level, the accelerometer
    ///   sees gravity tilted by exactly (roll, pitch). A fused-attitude IMU reports
    ///   roll + bias and pitch + bias;
    /// - the **servo dropout**: on `ticks` ticks from the first at or after `start` s,
    ///   the joint is stale (`joint_valid` false) and its reported angle repeats the
    ///   last value reported before (0 if there was none);
    /// - the **encoder glitches**: per tick and joint (in `JointId::ALL` order) a draw
    ///   u ∈ [0, 1) from the fault stream; u < probability glitches the reading by
    ///   ± `counts` counts (a second draw picks the sign), on top of the quantisation.
    ///   A stale joint draws but is not glitched.
    ///
    /// The noise stream's draws are those of [`SensorModel::new`]; a default
    /// `FaultConfig` gives exactly `SensorModel::new`.
    pub fn with_faults(config: SensorConfig, faults: &FaultConfig, seed: u64) -> SensorModel {
        let mut model = SensorModel::new(config, seed);
        if faults.is_none() {
            return model;
        }
        let br = faults.imu_bias_roll_deg.to_radians();
        let bp = faults.imu_bias_pitch_deg.to_radians();
        let imu_rotation = (br != 0.0 || bp != 0.0).then(|| {
            let (sr, cr) = (libm::sin(br), libm::cos(br));
            let (sp, cp) = (libm::sin(bp), libm::cos(bp));
            [
                [cp, 0.0, -sp],
                [sp * sr, cr, cp * sr],
                [sp * cr, -sr, cp * cr],
            ]
        });
        let glitch = faults.encoder_glitch.as_ref().map(|g| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(FAULT_STREAM);
            (g.probability, f64::from(g.counts), rng)
        });
        model.faults = Some(SensorFaults {
            imu_rotation,
            attitude_offset: [br, bp],
            dropout: faults.dropout_joint(),
            dropout_done: 0,
            glitch,
            glitched: 0,
            last_reported: JointArray::splat(0.0),
        });
        model
    }

    /// Ticks the dropped-out servo has not answered so far.
    pub fn dropout_ticks(&self) -> u32 {
        self.faults.as_ref().map_or(0, |f| f.dropout_done)
    }

    /// Encoder readings glitched so far.
    pub fn glitched_readings(&self) -> u64 {
        self.faults.as_ref().map_or(0, |f| f.glitched)
    }

    /// The configuration.
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    /// The one function that builds the controller's [`Sensors`]: quantised encoders
    /// (in the servo's own frame, then mapped to the core's convention), the IMU with
    /// bias and noise, and the tick period `dt`; and the faults of
    /// [`SensorModel::with_faults`]. `snapshot` is the (already delayed) true state,
    /// `time` the tick's simulated time, s.
    pub fn build_sensors(
        &mut self,
        joints: &[MappedJoint],
        snapshot: &Snapshot,
        time: f64,
        dt: f32,
    ) -> Sensors {
        let step = core::f64::consts::TAU / f64::from(self.config.encoder_counts);
        let mut joint_angles = JointArray::splat(0.0f32);
        let mut joint_valid = JointArray::splat(true);
        let dropped = self.faults.as_mut().and_then(|f| {
            let (joint, start, ticks) = f.dropout?;
            (time >= start - 1e-9 && f.dropout_done < ticks).then(|| {
                f.dropout_done += 1;
                joint
            })
        });
        for (joint, &mjcf) in joints.iter().zip(snapshot.joint_angles.iter()) {
            let mut counts = libm::round(mjcf / step);
            if let Some(f) = self.faults.as_mut() {
                if let Some((p, k, rng)) = f.glitch.as_mut() {
                    let u: f64 = rng.random();
                    if u < *p {
                        let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
                        if dropped != Some(joint.id) {
                            counts += sign * *k;
                            f.glitched += 1;
                        }
                    }
                }
            }
            joint_angles[joint.id] = joint.to_core(counts * step) as f32;
        }
        if let Some(f) = self.faults.as_mut() {
            if let Some(id) = dropped {
                joint_angles[id] = f.last_reported[id];
                joint_valid[id] = false;
            }
            f.last_reported = joint_angles;
        }
        let imu_rotation = self.faults.as_ref().and_then(|f| f.imu_rotation);
        let rotate = |v: [f64; 3]| match imu_rotation {
            None => v,
            Some(m) => m.map(|row| row[0] * v[0] + row[1] * v[1] + row[2] * v[2]),
        };
        let true_gyro = rotate(snapshot.gyro);
        let true_accel = rotate(snapshot.accel);
        let imu = match self.config.imu {
            ImuKind::Raw => {
                let mut gyro = [0.0f32; 3];
                let mut accel = [0.0f32; 3];
                for i in 0..3 {
                    let g = true_gyro.get(i).copied().unwrap_or(0.0)
                        + self.gyro_bias.get(i).copied().unwrap_or(0.0)
                        + self.config.gyro_noise * gaussian(&mut self.rng);
                    let a = true_accel.get(i).copied().unwrap_or(0.0)
                        + self.accel_bias.get(i).copied().unwrap_or(0.0)
                        + self.config.accel_noise * gaussian(&mut self.rng);
                    if let (Some(gs), Some(as_)) = (gyro.get_mut(i), accel.get_mut(i)) {
                        *gs = g as f32;
                        *as_ = a as f32;
                    }
                }
                ImuReading::Raw { gyro, accel }
            }
            ImuKind::Attitude => {
                let [mut br, mut bp] = self.attitude_bias;
                if let Some(f) = &self.faults {
                    br += f.attitude_offset[0];
                    bp += f.attitude_offset[1];
                }
                let roll =
                    snapshot.roll + br + self.config.attitude_noise * gaussian(&mut self.rng);
                let pitch =
                    snapshot.pitch + bp + self.config.attitude_noise * gaussian(&mut self.rng);
                ImuReading::Attitude {
                    roll: roll as f32,
                    pitch: pitch as f32,
                }
            }
        };
        let mut sensors = Sensors::new(joint_angles, imu, dt);
        sensors.joint_valid = joint_valid;
        sensors
    }
}

/// A standard normal sample (Box–Muller with `libm`, so it is the same everywhere).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    // u1 ∈ (0, 1]: 1 − [0, 1).
    let u1 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random();
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(core::f64::consts::TAU * u2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_has_unit_variance() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 20_000;
        let samples: Vec<f64> = (0..n).map(|_| gaussian(&mut rng)).collect();
        let mean = samples.iter().sum::<f64>() / n as f64;
        let var = samples.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "variance {var}");
    }

    #[test]
    fn defaults_are_valid() {
        assert!(SensorConfig::default().validate().is_ok());
        assert!(SensorConfig::default().latency() >= 0.02);
    }
}
