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

use crate::robot::MappedJoint;
use capture_step_core::estimation::AttitudeSource;
use capture_step_core::joints::JOINT_COUNT;
use capture_step_core::{Config, ImuReading, JointArray, Sensors};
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
        let range = |name: &'static str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err((name, format!("must lie within [{lo}, {hi}], not {v}")))
            }
        };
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
}

/// The noise state of one run: the seeded stream and the biases drawn from it.
#[derive(Clone, Debug)]
pub struct SensorModel {
    config: SensorConfig,
    rng: ChaCha8Rng,
    gyro_bias: [f64; 3],
    accel_bias: [f64; 3],
    attitude_bias: [f64; 2],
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
        }
    }

    /// The configuration.
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    /// The one function that builds the controller's [`Sensors`]: quantised encoders
    /// (in the servo's own frame, then mapped to the core's convention), the IMU with
    /// bias and noise, and the tick period `dt`. `snapshot` is the (already delayed)
    /// true state.
    pub fn build_sensors(
        &mut self,
        joints: &[MappedJoint],
        snapshot: &Snapshot,
        dt: f32,
    ) -> Sensors {
        let step = core::f64::consts::TAU / f64::from(self.config.encoder_counts);
        let mut joint_angles = JointArray::splat(0.0f32);
        for (joint, &mjcf) in joints.iter().zip(snapshot.joint_angles.iter()) {
            let counts = libm::round(mjcf / step);
            joint_angles[joint.id] = joint.to_core(counts * step) as f32;
        }
        let imu = match self.config.imu {
            ImuKind::Raw => {
                let mut gyro = [0.0f32; 3];
                let mut accel = [0.0f32; 3];
                for i in 0..3 {
                    let g = snapshot.gyro.get(i).copied().unwrap_or(0.0)
                        + self.gyro_bias.get(i).copied().unwrap_or(0.0)
                        + self.config.gyro_noise * gaussian(&mut self.rng);
                    let a = snapshot.accel.get(i).copied().unwrap_or(0.0)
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
                let [br, bp] = self.attitude_bias;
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
        Sensors::new(joint_angles, imu, dt)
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
