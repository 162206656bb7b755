//! The Motion Generator's parameters (`motion.*` in a configuration file), paper
//! symbols for each.

use super::ankle_feedback::AnkleFeedback;
use super::halt::{HaltPose, InterfaceLimits, Interval, JointLimits};
use crate::config_error::{ConfigError, check};
use crate::math::PI;

/// Motion Generator configuration. Paper symbols are given for each parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MotionConfig {
    /// K1: leg-extension push during support (dimensionless η, ≥ 0; Eq. 7).
    pub support_push_height: f32,
    /// K2: leg-extension lift during swing, the step height (dimensionless η, ≥ 0; Eq. 7).
    pub swing_lift_height: f32,
    /// K3: extra support push per unit ‖A‖∞ (η per unit amplitude, ≥ 0; Eq. 7).
    pub support_push_gain: f32,
    /// K4: extra swing lift per unit ‖A‖∞ (η per unit amplitude, ≥ 0; Eq. 7).
    pub swing_lift_gain: f32,
    /// K5: leg-roll swing per unit lateral amplitude A_y (rad, ≥ 0; Eq. 10).
    pub lateral_swing_gain: f32,
    /// K6: leg-roll pushout per unit |A_y| (rad, ≥ 0; Eq. 10).
    pub lateral_pushout_gain: f32,
    /// K7: leg-roll pushout per unit |A_ψ| (rad, ≥ 0; Eq. 10).
    pub rotational_pushout_gain: f32,
    /// K8: leg-pitch swing per unit sagittal amplitude A_x (rad, ≥ 0; Eq. 11).
    pub sagittal_swing_gain: f32,
    /// K9: leg-yaw swing per unit rotational amplitude A_ψ (rad, ≥ 0; Eq. 12).
    pub rotational_swing_gain: f32,
    /// K10: leg-yaw "V" pushout (toes out) per unit |A_ψ| (rad, ≥ 0; Eq. 12).
    pub rotational_v_pushout_gain: f32,
    /// K_μ0: leg phase at which the swing starts (rad, in (−π, π); Eq. 9).
    pub swing_start_phase: f32,
    /// K_μ1: leg phase at which the swing ends (rad, in (−π, π), > K_μ0 + 0.1; Eq. 9).
    pub swing_end_phase: f32,
    /// Largest step frequency (steps/s; one step = π of phase; in (0, 10]).
    pub max_step_frequency: f32,
    /// Nominal step frequency (steps/s, ≤ max), used when the step time is NaN.
    pub nominal_step_frequency: f32,
    /// Arm pitch swing per unit A_x (rad, ≥ 0).
    pub arm_swing_gain: f32,
    /// Bound on each amplitude component (dimensionless, > 0); larger commands saturate.
    pub max_amplitude: f32,
    /// Largest change of each applied amplitude component per second (1/s, > 0). Bounds
    /// the joint-target rate when A jumps; the default 4/s moves A by 1 in 0.25 s (half
    /// a step at 2 steps/s). Set it high to pass A through unfiltered.
    pub amplitude_rate_limit: f32,
    /// Halt ↔ gait blend progress per second (1/s, > 0): the blend takes 1/rate s.
    pub gait_blend_rate: f32,
    /// Gait → halt blend progress per second on a safe stop
    /// ([`Controller::safe_stop`](crate::Controller::safe_stop); 1/s, > 0): the gait is
    /// out within 1/rate s. Default 10 (0.1 s): on the simulated kid-size robot, stopping
    /// 5 cycles into a 0.5 s knee-servo freeze, 27 of 32 runs survived with it and 22 of
    /// 32 at the ordinary rate 1 (`capture-step-sim/README.md`, "Fault injection").
    pub safe_stop_blend_rate: f32,
    /// Longest tick period honoured (s, in (0, 1]); a longer `dt` counts as this.
    pub max_tick_period: f32,
    /// Head yaw held while walking (rad, positive = look left).
    pub head_yaw: f32,
    /// Head pitch held while walking (rad, positive = look down).
    pub head_pitch: f32,
    /// The halt (standing) pose, interface space.
    pub halt_pose: HaltPose,
    /// Soft limits, interface space.
    pub soft_limits: InterfaceLimits,
    /// Hard per-joint limits (rad).
    pub joint_limits: JointLimits,
    /// Ankle feedback of the estimated trunk tilt (off by default; [`super::ankle_feedback`]).
    pub ankle_feedback: AnkleFeedback,
}

impl Default for MotionConfig {
    /// The reference robot's open-loop gait (reference-robot.md, "Gait (open loop)");
    /// the amplitude bound and rate, blend rate, tick bound and head angles are this
    /// crate's own choices.
    fn default() -> Self {
        MotionConfig {
            support_push_height: 0.0,
            swing_lift_height: 0.06,
            support_push_gain: 0.0,
            swing_lift_gain: 0.035,
            lateral_swing_gain: 0.15,
            lateral_pushout_gain: 0.07,
            rotational_pushout_gain: 0.01,
            sagittal_swing_gain: 0.2,
            rotational_swing_gain: 0.25,
            rotational_v_pushout_gain: 0.05,
            swing_start_phase: 0.6,
            swing_end_phase: PI - 0.25,
            max_step_frequency: 2.4,
            nominal_step_frequency: 2.0,
            arm_swing_gain: 0.2,
            max_amplitude: 2.0,
            amplitude_rate_limit: 4.0,
            gait_blend_rate: 1.0,
            safe_stop_blend_rate: 10.0,
            max_tick_period: 0.05,
            head_yaw: 0.0,
            head_pitch: 0.0,
            halt_pose: HaltPose::default(),
            soft_limits: InterfaceLimits::default(),
            joint_limits: JointLimits::default(),
            ankle_feedback: AnkleFeedback::default(),
        }
    }
}

/// Smallest swing window K_μ1 − K_μ0 a configuration may have (rad).
pub const MIN_SWING_WINDOW_CONFIG: f32 = 0.1;

fn check_interval(
    min_name: &'static str,
    max_name: &'static str,
    interval: &Interval,
    lo: f32,
    hi: f32,
) -> Result<(), ConfigError> {
    check::range(min_name, interval.min, lo, hi)?;
    check::range(max_name, interval.max, lo, hi)?;
    check::not_above(min_name, interval.min, max_name, interval.max)?;
    Ok(())
}

fn check_open_phase(name: &'static str, value: f32) -> Result<f32, ConfigError> {
    check::range(name, value, -PI, PI)?;
    if value <= -PI || value >= PI {
        return Err(check::invalid(
            name,
            value,
            "must lie strictly inside (−π, π)",
        ));
    }
    Ok(value)
}

impl MotionConfig {
    /// Checks every parameter but the hard joint limits (which [`MotionConfig::validate`]
    /// checks against the halt pose in joint space); the error names the first
    /// offending one.
    pub(crate) fn check_parameters(&self) -> Result<(), ConfigError> {
        // Leg extension η is a fraction of the leg length: heights and gains up to 1/2.
        check::range(
            "motion.support_push_height",
            self.support_push_height,
            0.0,
            0.5,
        )?;
        check::range("motion.swing_lift_height", self.swing_lift_height, 0.0, 0.5)?;
        check::range("motion.support_push_gain", self.support_push_gain, 0.0, 0.5)?;
        check::range("motion.swing_lift_gain", self.swing_lift_gain, 0.0, 0.5)?;
        // Angles per unit amplitude: at most 1 rad (57°) per unit.
        check::range(
            "motion.lateral_swing_gain",
            self.lateral_swing_gain,
            0.0,
            1.0,
        )?;
        check::range(
            "motion.lateral_pushout_gain",
            self.lateral_pushout_gain,
            0.0,
            1.0,
        )?;
        check::range(
            "motion.rotational_pushout_gain",
            self.rotational_pushout_gain,
            0.0,
            1.0,
        )?;
        check::range(
            "motion.sagittal_swing_gain",
            self.sagittal_swing_gain,
            0.0,
            1.0,
        )?;
        check::range(
            "motion.rotational_swing_gain",
            self.rotational_swing_gain,
            0.0,
            1.0,
        )?;
        check::range(
            "motion.rotational_v_pushout_gain",
            self.rotational_v_pushout_gain,
            0.0,
            1.0,
        )?;
        let start = check_open_phase("motion.swing_start_phase", self.swing_start_phase)?;
        let end = check_open_phase("motion.swing_end_phase", self.swing_end_phase)?;
        check::exceeds(
            "motion.swing_end_phase",
            end,
            "motion.swing_start_phase",
            start,
        )?;
        if end - start < MIN_SWING_WINDOW_CONFIG {
            return Err(check::invalid(
                "motion.swing_end_phase",
                end,
                "must exceed motion.swing_start_phase by at least 0.1 rad",
            ));
        }
        check::range(
            "motion.max_step_frequency",
            self.max_step_frequency,
            0.1,
            10.0,
        )?;
        check::range(
            "motion.nominal_step_frequency",
            self.nominal_step_frequency,
            0.1,
            10.0,
        )?;
        check::not_above(
            "motion.nominal_step_frequency",
            self.nominal_step_frequency,
            "motion.max_step_frequency",
            self.max_step_frequency,
        )?;
        check::range("motion.arm_swing_gain", self.arm_swing_gain, 0.0, 1.0)?;
        check::range("motion.max_amplitude", self.max_amplitude, 0.1, 10.0)?;
        // A changes by 1 in at most 10 s, at least 1 ms.
        check::range(
            "motion.amplitude_rate_limit",
            self.amplitude_rate_limit,
            0.1,
            1000.0,
        )?;
        // The halt ↔ gait blend takes between 10 ms and 20 s.
        check::range("motion.gait_blend_rate", self.gait_blend_rate, 0.05, 100.0)?;
        check::range(
            "motion.safe_stop_blend_rate",
            self.safe_stop_blend_rate,
            0.05,
            100.0,
        )?;
        check::range("motion.max_tick_period", self.max_tick_period, 1e-3, 1.0)?;
        check::range("motion.head_yaw", self.head_yaw, -PI, PI)?;
        check::range("motion.head_pitch", self.head_pitch, -PI, PI)?;
        self.ankle_feedback.validate()?;

        let s = &self.soft_limits;
        let big = 2.0 * PI;
        check_interval(
            "motion.soft_limits.leg_extension.min",
            "motion.soft_limits.leg_extension.max",
            &s.leg_extension,
            0.0,
            1.0,
        )?;
        check_interval(
            "motion.soft_limits.leg_roll_outward.min",
            "motion.soft_limits.leg_roll_outward.max",
            &s.leg_roll_outward,
            -big,
            big,
        )?;
        check_interval(
            "motion.soft_limits.leg_pitch.min",
            "motion.soft_limits.leg_pitch.max",
            &s.leg_pitch,
            -big,
            big,
        )?;
        check_interval(
            "motion.soft_limits.leg_yaw_outward.min",
            "motion.soft_limits.leg_yaw_outward.max",
            &s.leg_yaw_outward,
            -big,
            big,
        )?;
        check_interval(
            "motion.soft_limits.foot_roll_outward.min",
            "motion.soft_limits.foot_roll_outward.max",
            &s.foot_roll_outward,
            -big,
            big,
        )?;
        check_interval(
            "motion.soft_limits.foot_pitch.min",
            "motion.soft_limits.foot_pitch.max",
            &s.foot_pitch,
            -big,
            big,
        )?;
        check_interval(
            "motion.soft_limits.arm_extension.min",
            "motion.soft_limits.arm_extension.max",
            &s.arm_extension,
            0.0,
            1.0,
        )?;
        check_interval(
            "motion.soft_limits.arm_roll_outward.min",
            "motion.soft_limits.arm_roll_outward.max",
            &s.arm_roll_outward,
            -big,
            big,
        )?;
        check_interval(
            "motion.soft_limits.arm_pitch.min",
            "motion.soft_limits.arm_pitch.max",
            &s.arm_pitch,
            -big,
            big,
        )?;

        // The halt pose must lie within the soft limits (else standing is already clipped).
        let h = &self.halt_pose;
        let within = |name: &'static str, v: f32, i: &Interval, why: &'static str| {
            check::finite(name, v)?;
            if v >= i.min && v <= i.max {
                Ok(())
            } else {
                Err(check::invalid(name, v, why))
            }
        };
        within(
            "motion.halt_pose.leg_extension",
            h.leg_extension,
            &s.leg_extension,
            "must lie within motion.soft_limits.leg_extension (min and max)",
        )?;
        within(
            "motion.halt_pose.leg_roll_outward",
            h.leg_roll_outward,
            &s.leg_roll_outward,
            "must lie within motion.soft_limits.leg_roll_outward (min and max)",
        )?;
        within(
            "motion.halt_pose.leg_pitch",
            h.leg_pitch,
            &s.leg_pitch,
            "must lie within motion.soft_limits.leg_pitch (min and max)",
        )?;
        within(
            "motion.halt_pose.foot_roll_outward",
            h.foot_roll_outward,
            &s.foot_roll_outward,
            "must lie within motion.soft_limits.foot_roll_outward (min and max)",
        )?;
        within(
            "motion.halt_pose.foot_pitch",
            h.foot_pitch,
            &s.foot_pitch,
            "must lie within motion.soft_limits.foot_pitch (min and max)",
        )?;
        within(
            "motion.halt_pose.arm_extension",
            h.arm_extension,
            &s.arm_extension,
            "must lie within motion.soft_limits.arm_extension (min and max)",
        )?;
        within(
            "motion.halt_pose.arm_roll_outward",
            h.arm_roll_outward,
            &s.arm_roll_outward,
            "must lie within motion.soft_limits.arm_roll_outward (min and max)",
        )?;
        within(
            "motion.halt_pose.arm_pitch",
            h.arm_pitch,
            &s.arm_pitch,
            "must lie within motion.soft_limits.arm_pitch (min and max)",
        )?;
        Ok(())
    }
}
