//! The controller's configuration: every parameter, SI units, validated once.

use crate::actuation::config::ActuationConfig;
use crate::config_error::{ConfigError, check};
use crate::estimation::config::EstimationConfig;
use crate::footstep::config::FootstepConfig;
use crate::motion::config::MotionConfig;

/// Every parameter of the controller, one struct per block of the paper's Fig. 1.
///
/// Build it (or take [`Config::default`], the reference robot, NimbRo-OP2), then hand it
/// to [`Controller::new`](crate::Controller::new), which validates it once: no
/// controller can exist with an invalid configuration, and the error names the
/// parameter (`"footstep.lateral_apex_distance"`, `"motion.swing_start_phase"`, …) and
/// the reason.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Config {
    /// Footstep Control (Section 6).
    pub footstep: FootstepConfig,
    /// The Motion Generator (Section 4).
    pub motion: MotionConfig,
    /// State Estimation (Section 5).
    pub estimation: EstimationConfig,
    /// The controller's own logic: command limits, modes, fall handling.
    pub controller: ControllerConfig,
    /// The actuator model between the motion generator and the servos (an extension
    /// of the paper; off by default): static gravity compensation for compliant
    /// position servos.
    pub actuation: ActuationConfig,
}

impl Config {
    /// Checks every parameter and the relations between blocks; the error names the
    /// first offending parameter and why.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.footstep.validate()?;
        self.motion.validate()?;
        self.estimation.validate()?;
        self.controller.validate()?;
        self.actuation.validate()?;
        // Relations between the blocks.
        let period = self.footstep.control_period;
        check::not_above(
            "estimation.min_dt",
            self.estimation.min_dt,
            "footstep.control_period",
            period,
        )?;
        check::not_above(
            "footstep.control_period",
            period,
            "estimation.max_dt",
            self.estimation.max_dt,
        )?;
        check::not_above(
            "footstep.control_period",
            period,
            "motion.max_tick_period",
            self.motion.max_tick_period,
        )?;
        // The motion generator must be able to step as fast as the nominal gait: the
        // shortest nominal step (walking in place, 2τ_δ) must not be shorter than
        // 1/max_step_frequency.
        let shortest = self.footstep.in_place_step_duration();
        if shortest * self.motion.max_step_frequency < 1.0 {
            return Err(check::invalid(
                "motion.max_step_frequency",
                self.motion.max_step_frequency,
                "must allow the nominal step: at least 1/(2·τ_δ), τ_δ = acosh(footstep.min_lateral_exchange / footstep.lateral_apex_distance) / footstep.pendulum_constant",
            ));
        }
        Ok(())
    }

    /// The lateral footstep gain g_y (m per unit A_y) the motion generator's kinematics
    /// give, a value for [`FootstepConfig::lateral_footstep_gain`] derived rather than
    /// searched (`docs/paper-notes.md`, N16). At the end of a swing (ζ = −1) Eq. (10)
    /// rolls the swing leg by K5·A_y about the hip; the foot keeps its roll relative to
    /// the trunk, so the sole moves with the ankle, on a circle of radius
    /// (1 − η)·(thigh + shank) about the hip (η the halt pose's leg extension; exact
    /// for equal links, `leg_interface`). At the halt pose's leg roll φ₀ its lateral
    /// rate is
    ///
    /// g_y = K5·(1 − η)·(thigh + shank)·cos φ₀.
    ///
    /// This is the foot relative to the trunk; the paper's ω − δ is instead how far the
    /// nominal support exchange moves per unit V̌_y, which is what the pendulum fit sees.
    /// Non-finite inputs give a non-finite result (a validated `Config` has none).
    pub fn kinematic_lateral_footstep_gain(&self) -> f32 {
        self.motion.lateral_swing_gain
            * self.halt_hip_to_ankle()
            * crate::math::cos(self.motion.halt_pose.leg_roll_outward)
    }

    /// The sagittal footstep gain g_x (m per unit A_x) the motion generator's kinematics
    /// give, a value for [`FootstepConfig::sagittal_footstep_gain`] derived rather than
    /// searched (N16). At the end of a swing Eq. (11) pitches the swing leg by −K8·A_x
    /// (forward) about the hip; with the foot's pitch held relative to the trunk the
    /// sole moves with the ankle, at the halt pose's leg pitch θ₀:
    ///
    /// g_x = K8·(1 − η)·(thigh + shank)·cos θ₀.
    pub fn kinematic_sagittal_footstep_gain(&self) -> f32 {
        self.motion.sagittal_swing_gain
            * self.halt_hip_to_ankle()
            * crate::math::cos(self.motion.halt_pose.leg_pitch)
    }

    /// The hip-to-ankle distance in the halt pose, (1 − η)·(thigh + shank), m (exact for
    /// equal links, `motion::leg_interface`).
    fn halt_hip_to_ankle(&self) -> f32 {
        (1.0 - self.motion.halt_pose.leg_extension)
            * (self.estimation.thigh_length + self.estimation.shank_length)
    }
}

/// Parameters of the controller's own logic (the blocks have their own configs).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ControllerConfig {
    /// Largest change of V̌_x per second while walking forward (V̌_x > 0, or starting
    /// from 0 toward positive), speeding up or slowing down, 1/s.
    pub forward_acceleration: f32,
    /// Largest change of V̌_x per second while walking backward (V̌_x < 0, or starting
    /// from 0 toward negative), 1/s.
    pub backward_acceleration: f32,
    /// Largest change of V̌_y per second, 1/s.
    pub lateral_acceleration: f32,
    /// Largest change of V̌_ψ per second, 1/s.
    pub rotational_acceleration: f32,
    /// The command vector is scaled down to at most this Euclidean norm, 1.
    pub command_norm_limit: f32,
    /// A command whose components are all below this is "about zero" (stopping), 1.
    pub stop_threshold: f32,
    /// Trunk tilt (rad, from vertical) beyond which the robot is fallen.
    pub fall_tilt: f32,
    /// Trunk tilt (rad) below which a fallen robot counts as upright again.
    pub fall_recovery_tilt: f32,
    /// How long (s) it must stay upright before `Fallen` returns to `Halt`.
    pub fall_recovery_time: f32,
    /// How long (s) IMU faults may last before footstep control falls back to open loop.
    pub imu_fault_timeout: f32,
    /// Which event ends a step for footstep control (its support foot and Ť).
    pub step_clock: StepClock,
}

/// Which event ends a step for footstep control (`docs/paper-notes.md`, "Latency and
/// the support exchange").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum StepClock {
    /// The support foot state estimation measures (the paper): the exchange is taken
    /// at the instant the delayed measurement describes, and the filter carries the
    /// state from there to now. Right for compliant servos, whose foot lands well after
    /// the motion phase switched legs.
    #[default]
    MeasuredSupport,
    /// The motion generator's phase crossing: exact when the legs follow the phase
    /// without lag (stiff servos; the pendulum world realises its steps this way).
    MotionPhase,
}

impl Default for ControllerConfig {
    /// The reference robot's values (command acceleration limits, fall trigger 0.7 rad).
    fn default() -> Self {
        ControllerConfig {
            forward_acceleration: 0.6,
            backward_acceleration: 0.4,
            lateral_acceleration: 0.6,
            rotational_acceleration: 0.8,
            command_norm_limit: 1.0,
            stop_threshold: 0.02,
            fall_tilt: 0.7,
            fall_recovery_tilt: 0.3,
            fall_recovery_time: 1.0,
            imu_fault_timeout: 0.2,
            step_clock: StepClock::MeasuredSupport,
        }
    }
}

impl ControllerConfig {
    /// Checks every parameter; the error names the first offending one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        // From 0 to full command in 100 s at the slowest, in 10 ms at the fastest.
        let (slow, fast) = (0.01, 100.0);
        check::range(
            "controller.forward_acceleration",
            self.forward_acceleration,
            slow,
            fast,
        )?;
        check::range(
            "controller.backward_acceleration",
            self.backward_acceleration,
            slow,
            fast,
        )?;
        check::range(
            "controller.lateral_acceleration",
            self.lateral_acceleration,
            slow,
            fast,
        )?;
        check::range(
            "controller.rotational_acceleration",
            self.rotational_acceleration,
            slow,
            fast,
        )?;
        // Up to the norm of (1, 1, 1).
        check::range(
            "controller.command_norm_limit",
            self.command_norm_limit,
            0.01,
            1.75,
        )?;
        check::range("controller.stop_threshold", self.stop_threshold, 0.0, 0.5)?;
        check::range("controller.fall_tilt", self.fall_tilt, 0.05, 1.5)?;
        // Above about 1°: a real IMU never reads exactly upright, so a smaller threshold
        // would make `Fallen` permanent.
        check::range(
            "controller.fall_recovery_tilt",
            self.fall_recovery_tilt,
            0.02,
            1.5,
        )?;
        check::exceeds(
            "controller.fall_tilt",
            self.fall_tilt,
            "controller.fall_recovery_tilt",
            self.fall_recovery_tilt,
        )?;
        check::range(
            "controller.fall_recovery_time",
            self.fall_recovery_time,
            0.0,
            60.0,
        )?;
        check::range(
            "controller.imu_fault_timeout",
            self.imu_fault_timeout,
            0.0,
            10.0,
        )?;
        Ok(())
    }
}
