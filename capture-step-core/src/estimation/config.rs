//! State Estimation's parameters (`estimation.*` in a configuration file): the
//! kinematic model, the attitude filter, the support hysteresis and the accepted tick
//! periods. Lengths in m, times in s, angles in rad.

use crate::config_error::{ConfigError, check};
use crate::math;

/// Largest supported velocity window, samples.
pub const MAX_VELOCITY_WINDOW: usize = 8;

/// Parameters of the state estimation (`estimation.*`). Lengths in m, times in s.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct EstimationConfig {
    /// Hip pitch axis to knee axis, m.
    pub thigh_length: f32,
    /// Knee axis to ankle axis, m.
    pub shank_length: f32,
    /// Distance between the hip joints (trunk y), m.
    pub hip_width: f32,
    /// Hip joints below the trunk-frame origin, m (trunk −z). Does not change any
    /// output: everything is measured from the support foot.
    pub hip_offset_below_trunk: f32,
    /// Sole centre below the ankle joint (foot −z), m.
    pub foot_height: f32,
    /// Offset of the tracked "CoM" point from the hip midpoint along trunk x, m.
    pub com_offset_x: f32,
    /// Offset of the tracked "CoM" point from the hip midpoint along trunk y, m.
    pub com_offset_y: f32,
    /// Support-exchange hysteresis on the vertical foot distance, m (paper: 5 mm).
    pub support_hysteresis: f32,
    /// IMU source, Mahony gains, plausibility band, stale detector.
    pub attitude: AttitudeConfig,
    /// Smallest accepted tick period, s (smaller, zero, negative: time jump).
    pub min_dt: f32,
    /// Largest accepted tick period, s (larger: time jump).
    pub max_dt: f32,
    /// Samples in the least-squares velocity window, `2..=8` (5 = Savitzky–Golay 5).
    pub velocity_window: usize,
    /// Largest plausible |joint angle|, rad.
    pub joint_angle_limit: f32,
}

impl Default for EstimationConfig {
    /// The reference robot's kinematic model (NimbRo-OP2, `cap_gait` robotSpec) and the
    /// paper's 5 mm hysteresis.
    fn default() -> Self {
        EstimationConfig {
            thigh_length: 0.335_59,
            shank_length: 0.335_59,
            hip_width: 0.16,
            hip_offset_below_trunk: 0.0,
            foot_height: 0.055,
            com_offset_x: 0.008_95,
            com_offset_y: 0.0,
            support_hysteresis: 0.005,
            attitude: AttitudeConfig::default(),
            min_dt: 1.0e-4,
            max_dt: 0.1,
            velocity_window: 5,
            joint_angle_limit: 3.2,
        }
    }
}

impl EstimationConfig {
    /// Checks every parameter; the error names the first bad one (`estimation.*`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::range("estimation.thigh_length", self.thigh_length, 0.01, 2.0)?;
        check::range("estimation.shank_length", self.shank_length, 0.01, 2.0)?;
        check::range("estimation.hip_width", self.hip_width, 0.005, 1.0)?;
        check::range(
            "estimation.hip_offset_below_trunk",
            self.hip_offset_below_trunk,
            -1.0,
            1.0,
        )?;
        check::range("estimation.foot_height", self.foot_height, 0.0, 1.0)?;
        check::range("estimation.com_offset_x", self.com_offset_x, -0.5, 0.5)?;
        check::range("estimation.com_offset_y", self.com_offset_y, -0.5, 0.5)?;
        check::range(
            "estimation.support_hysteresis",
            self.support_hysteresis,
            0.0,
            0.1,
        )?;
        self.attitude.validate()?;
        check::range("estimation.min_dt", self.min_dt, 1e-5, 1.0)?;
        check::range("estimation.max_dt", self.max_dt, 1e-5, 1.0)?;
        check::not_above(
            "estimation.min_dt",
            self.min_dt,
            "estimation.max_dt",
            self.max_dt,
        )?;
        if !(2..=MAX_VELOCITY_WINDOW).contains(&self.velocity_window) {
            return Err(check::invalid(
                "estimation.velocity_window",
                self.velocity_window as f32,
                "must lie within [2, 8] samples",
            ));
        }
        check::range(
            "estimation.joint_angle_limit",
            self.joint_angle_limit,
            0.1,
            2.0 * math::PI + 0.1,
        )?;
        Ok(())
    }
}

/// Which kind of [`ImuReading`](crate::types::ImuReading) the robot delivers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum AttitudeSource {
    /// The IMU reports roll and pitch ([`ImuReading::Attitude`](crate::types::ImuReading::Attitude)).
    ImuAttitude,
    /// Raw gyro + accelerometer ([`ImuReading::Raw`](crate::types::ImuReading::Raw)) through the Mahony filter.
    GyroAccelerometerFilter,
}

/// Attitude parameters (`estimation.attitude.*`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AttitudeConfig {
    /// Which reading the robot delivers; a reading of the other kind is rejected.
    pub source: AttitudeSource,
    /// Mahony proportional gain k_P, 1/s: the accelerometer pulls the estimate with time
    /// constant ≈ 1/k_P. The per-tick correction k_P·dt is capped at 1.
    pub filter_proportional_gain: f32,
    /// Mahony integral gain k_I, 1/s²: gyro-bias estimation (0 disables it).
    pub filter_integral_gain: f32,
    /// Bound of each gyro-bias estimate component, rad/s (anti-windup).
    pub gyro_bias_limit: f32,
    /// Largest plausible |gyro| component, rad/s.
    pub gyro_rate_limit: f32,
    /// Smallest plausible accelerometer norm, in units of g.
    pub accel_norm_min_g: f32,
    /// Largest plausible accelerometer norm, in units of g.
    pub accel_norm_max_g: f32,
    /// A bit-identical reading on more than this many consecutive ticks is stale
    /// (0 disables the detector).
    pub stale_tick_limit: u32,
    /// While the gait steps (the controller's modes `Starting`, `Walking`, `Stopping`)
    /// the filter's k_P is `filter_proportional_gain` times this (dimensionless, [0, 1];
    /// 1, the default, keeps one gain always). While stepping, the accelerometer
    /// measures the gait's and a push's CoM accelerations besides gravity, and a gentler
    /// correction follows them less; standing, the full gains settle the attitude and
    /// the gyro bias.
    pub stepping_proportional_gain_scale: f32,
    /// The same for k_I (`filter_integral_gain`; dimensionless, [0, 1], default 1).
    pub stepping_integral_gain_scale: f32,
}

impl Default for AttitudeConfig {
    fn default() -> Self {
        AttitudeConfig {
            source: AttitudeSource::ImuAttitude,
            filter_proportional_gain: 1.0,
            filter_integral_gain: 0.01,
            gyro_bias_limit: 0.2,
            gyro_rate_limit: 35.0,
            accel_norm_min_g: 0.3,
            accel_norm_max_g: 3.0,
            stale_tick_limit: 100,
            stepping_proportional_gain_scale: 1.0,
            stepping_integral_gain_scale: 1.0,
        }
    }
}

impl AttitudeConfig {
    /// Checks every parameter; the error names it (`estimation.attitude.*`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::range(
            "estimation.attitude.filter_proportional_gain",
            self.filter_proportional_gain,
            0.0,
            100.0,
        )?;
        check::range(
            "estimation.attitude.filter_integral_gain",
            self.filter_integral_gain,
            0.0,
            10.0,
        )?;
        check::range(
            "estimation.attitude.gyro_bias_limit",
            self.gyro_bias_limit,
            0.0,
            1.0,
        )?;
        // rad/s: a gyro's full scale is 4–70 rad/s.
        check::range(
            "estimation.attitude.gyro_rate_limit",
            self.gyro_rate_limit,
            0.1,
            100.0,
        )?;
        check::range(
            "estimation.attitude.accel_norm_min_g",
            self.accel_norm_min_g,
            0.0,
            1.0,
        )?;
        check::range(
            "estimation.attitude.accel_norm_max_g",
            self.accel_norm_max_g,
            1.0,
            16.0,
        )?;
        check::exceeds(
            "estimation.attitude.accel_norm_max_g",
            self.accel_norm_max_g,
            "estimation.attitude.accel_norm_min_g",
            self.accel_norm_min_g,
        )?;
        // 0 disables the detector; otherwise up to 10 min at 100 Hz.
        if self.stale_tick_limit > 60_000 {
            return Err(check::invalid(
                "estimation.attitude.stale_tick_limit",
                self.stale_tick_limit as f32,
                "must lie within [0, 60000] ticks",
            ));
        }
        check::range(
            "estimation.attitude.stepping_proportional_gain_scale",
            self.stepping_proportional_gain_scale,
            0.0,
            1.0,
        )?;
        check::range(
            "estimation.attitude.stepping_integral_gain_scale",
            self.stepping_integral_gain_scale,
            0.0,
            1.0,
        )?;
        Ok(())
    }

    /// Whether the filter's gains change while the gait steps (a scale below 1).
    pub fn has_stepping_gains(&self) -> bool {
        self.stepping_proportional_gain_scale != 1.0 || self.stepping_integral_gain_scale != 1.0
    }

    /// This configuration with the gains scaled for stepping: what the filter runs on
    /// while the gait steps.
    pub fn while_stepping(&self) -> AttitudeConfig {
        AttitudeConfig {
            filter_proportional_gain: self.filter_proportional_gain
                * self.stepping_proportional_gain_scale,
            filter_integral_gain: self.filter_integral_gain * self.stepping_integral_gain_scale,
            ..*self
        }
    }
}
