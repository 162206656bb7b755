//! The Motion Generator (paper Section 4): an open-loop central pattern generator that
//! turns the swing amplitude A and the step time T into whole-body joint targets.
//!
//! One tick ([`MotionGenerator::update`]):
//! 1. the gait weight w ∈ [0, 1] moves toward 1 (gait) or 0 (halt) at
//!    [`MotionConfig::gait_blend_rate`], shaped by a smoothstep;
//! 2. the applied amplitude follows the commanded one at most
//!    [`MotionConfig::amplitude_rate_limit`] per second (bounded target rates);
//! 3. while w > 0 the motion phase μ advances (Eq. 6, [`phase`]); at w = 0 it holds;
//! 4. the primitives (Eqs. 7–12 and the arm swing, [`primitives`]) give gait offsets in
//!    interface space at each leg's own phase; targets = halt + w·offsets ([`halt`]);
//! 5. soft limits in interface space, Eqs. 1–5 ([`leg_interface`]), head hold angles,
//!    hard joint limits.
//!
//! Cost per tick: one `sin`, at most two `cos` (Eq. 9), two `sin_cos` (Eq. 1), four
//! `acos` (Eq. 2 for the legs and arms), and about 300 flops.

pub mod halt;
pub mod leg_interface;
pub mod phase;
pub mod primitives;

use crate::config_error::{ConfigError, check};
use crate::joints::{JointArray, JointId, Side};
use crate::math::{self, PI};
use crate::types::Amplitude;
use halt::{HaltPose, InterfaceLimits, Interval, JointLimits};
use leg_interface::{
    ArmInterface, LegInterface, arm_joints_from_interface, leg_joints_from_interface,
};
use phase::{advance_phase, sanitize_phase, support_side};
use primitives::{arm_swing_pitch, left_leg_phase, leg_lift_with_sine, leg_swing, unit_swing};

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
            max_tick_period: 0.05,
            head_yaw: 0.0,
            head_pitch: 0.0,
            halt_pose: HaltPose::default(),
            soft_limits: InterfaceLimits::default(),
            joint_limits: JointLimits::default(),
        }
    }
}

/// Smallest swing window K_μ1 − K_μ0 a configuration may have (rad).
pub const MIN_SWING_WINDOW_CONFIG: f32 = 0.1;

macro_rules! joint_limit_names {
    ($prefix:literal; $($joint:ident),* $(,)?) => {
        [$(concat!($prefix, stringify!($joint))),*]
    };
}

/// `motion.joint_limits.min.<Joint>`, in `JointId::ALL` order.
const JOINT_MIN_NAMES: [&str; crate::joints::JOINT_COUNT] = joint_limit_names!("motion.joint_limits.min.";
    LeftHipYaw, LeftHipRoll, LeftHipPitch, LeftKnee, LeftAnklePitch, LeftAnkleRoll,
    RightHipYaw, RightHipRoll, RightHipPitch, RightKnee, RightAnklePitch, RightAnkleRoll,
    LeftShoulderPitch, LeftShoulderRoll, LeftElbow, RightShoulderPitch, RightShoulderRoll,
    RightElbow, HeadYaw, HeadPitch);
/// `motion.joint_limits.max.<Joint>`, in `JointId::ALL` order.
const JOINT_MAX_NAMES: [&str; crate::joints::JOINT_COUNT] = joint_limit_names!("motion.joint_limits.max.";
    LeftHipYaw, LeftHipRoll, LeftHipPitch, LeftKnee, LeftAnklePitch, LeftAnkleRoll,
    RightHipYaw, RightHipRoll, RightHipPitch, RightKnee, RightAnklePitch, RightAnkleRoll,
    LeftShoulderPitch, LeftShoulderRoll, LeftElbow, RightShoulderPitch, RightShoulderRoll,
    RightElbow, HeadYaw, HeadPitch);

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
    /// Checks every parameter; the error names the first offending one.
    pub fn validate(&self) -> Result<(), ConfigError> {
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
        check::range("motion.max_tick_period", self.max_tick_period, 1e-3, 1.0)?;
        check::range("motion.head_yaw", self.head_yaw, -PI, PI)?;
        check::range("motion.head_pitch", self.head_pitch, -PI, PI)?;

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

        // Hard limits: finite, ordered, and containing the halt pose and head angles.
        let halt = unlimited_joint_targets(self, 0.0, &Amplitude::ZERO, 0.0);
        let names = JOINT_MIN_NAMES.iter().zip(JOINT_MAX_NAMES.iter());
        for (((min_name, max_name), lo), (hi, q)) in names
            .zip(self.joint_limits.min.0.iter())
            .zip(self.joint_limits.max.0.iter().zip(halt.0.iter()))
        {
            // A joint turns at most a full turn either way.
            check::range(min_name, *lo, -2.0 * PI, 2.0 * PI)?;
            check::range(max_name, *hi, -2.0 * PI, 2.0 * PI)?;
            check::exceeds(max_name, *hi, min_name, *lo)?;
            if q.is_nan() || *q < *lo {
                return Err(check::invalid(
                    min_name,
                    *lo,
                    "lies above this joint's angle in the halt pose",
                ));
            }
            if *q > *hi {
                return Err(check::invalid(
                    max_name,
                    *hi,
                    "lies below this joint's angle in the halt pose",
                ));
            }
        }
        Ok(())
    }
}

/// The joint targets before the hard limits (shared by [`joint_targets`] and validation).
fn unlimited_joint_targets(
    config: &MotionConfig,
    phase: f32,
    amplitude: &Amplitude,
    gait_weight: f32,
) -> JointArray<f32> {
    let phase = sanitize_phase(phase);
    let weight = math::clamp(math::finite_or(gait_weight, 0.0), 0.0, 1.0);
    let amplitude = amplitude.sanitized(config.max_amplitude);
    let amplitude_norm = amplitude.inf_norm();
    let (start, end) = (config.swing_start_phase, config.swing_end_phase);

    // Eq. 8; sin(μ_l) = sin(μ ± π) = −sin(μ): one sine for both legs.
    let right_phase = phase;
    let left_phase = left_leg_phase(phase);
    let right_sine = math::sin(right_phase);
    let right_zeta = unit_swing(right_phase, start, end);
    let left_zeta = unit_swing(left_phase, start, end);

    let mut joints = JointArray::splat(0.0);
    for (side, own_phase, own_sine, own_zeta, opposite_zeta) in [
        (Side::Right, right_phase, right_sine, right_zeta, left_zeta),
        (Side::Left, left_phase, -right_sine, left_zeta, right_zeta),
    ] {
        let lift = leg_lift_with_sine(own_phase, own_sine, amplitude_norm, config);
        let swing = leg_swing(side, own_zeta, &amplitude, config);
        let halt_leg = config.halt_pose.leg(side);
        let leg = LegInterface {
            extension: halt::blend(halt_leg.extension, weight, lift),
            leg_roll: halt::blend(halt_leg.leg_roll, weight, swing.roll),
            leg_pitch: halt::blend(halt_leg.leg_pitch, weight, swing.pitch),
            leg_yaw: halt::blend(halt_leg.leg_yaw, weight, swing.yaw),
            foot_roll: halt_leg.foot_roll,
            foot_pitch: halt_leg.foot_pitch,
        };
        let leg = config.soft_limits.limit_leg(side, &leg);
        joints.set_leg(side, leg_joints_from_interface(&leg));

        let halt_arm = config.halt_pose.arm(side);
        let arm = ArmInterface {
            arm_pitch: halt::blend(
                halt_arm.arm_pitch,
                weight,
                arm_swing_pitch(opposite_zeta, &amplitude, config),
            ),
            ..halt_arm
        };
        let arm = config.soft_limits.limit_arm(side, &arm);
        joints.set_arm(side, arm_joints_from_interface(&arm));
    }
    joints[JointId::HeadYaw] = config.head_yaw;
    joints[JointId::HeadPitch] = config.head_pitch;
    joints
}

/// The whole-body joint targets (rad) at motion phase μ, amplitude A and gait weight w:
/// `halt + w·(Eqs. 7–12 and arm swing offsets)` → soft limits → Eqs. 1–5 → hard limits.
///
/// Stateless. Inputs are sanitized (phase as `phase::sanitize_phase`; amplitude as
/// [`Amplitude::sanitized`] with `config.max_amplitude`; w clamped to [0, 1], NaN
/// → 0). For a configuration that passes [`MotionConfig::validate`] the output is finite
/// and within `config.joint_limits` for any input.
pub fn joint_targets(
    config: &MotionConfig,
    phase: f32,
    amplitude: &Amplitude,
    gait_weight: f32,
) -> JointArray<f32> {
    let mut joints = unlimited_joint_targets(config, phase, amplitude, gait_weight);
    config.joint_limits.apply(&mut joints);
    joints
}

/// The per-tick input of the Motion Generator.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MotionInput {
    /// Commanded swing amplitude A (dimensionless; see [`Amplitude`]). Non-finite
    /// components count as 0; components saturate at `max_amplitude`.
    pub amplitude: Amplitude,
    /// T: remaining time to the next support exchange (s). 0 or negative = step now (at
    /// the maximal frequency); NaN = nominal frequency; +∞ = hold the phase.
    pub step_time: f32,
    /// Tick period (s). NaN, ±∞ or negative → 0; longer than `max_tick_period` → that.
    pub dt: f32,
    /// True: blend toward the gait; false: blend toward the halt pose.
    pub gait_active: bool,
}

/// The per-tick output of the Motion Generator.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MotionOutput {
    /// Joint targets (rad), within the hard limits, never NaN.
    pub joints: JointArray<f32>,
    /// Motion phase μ after this tick (rad, [−π, π]).
    pub phase: f32,
    /// True on the tick that landed on a support exchange (μ = 0 or π).
    pub crossed_exchange: bool,
    /// Gait weight w ∈ [0, 1] used this tick (0 = halt pose, 1 = full gait).
    pub gait_weight: f32,
    /// The leg in support at `phase` (right while μ ≤ 0).
    pub support_side: Side,
    /// Gait time since the motion phase last reached an exchange (s; 0 on an exchange
    /// tick; advances with dt while the gait weight is above 0, also while T = +∞ holds
    /// the phase). An open-loop caller passes `T_step − this` as T.
    pub time_since_exchange: f32,
    /// The amplitude applied this tick (after saturation and the rate limit).
    pub amplitude: Amplitude,
}

/// `time_since_exchange` saturates here (s) so it never overflows.
const MAX_TIME_SINCE_EXCHANGE: f32 = 1.0e6;

/// The Motion Generator: owns a validated configuration and the CPG state.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MotionGenerator {
    config: MotionConfig,
    phase: f32,
    blend_progress: f32,
    amplitude: Amplitude,
    time_since_exchange: f32,
}

impl MotionGenerator {
    /// A generator at the halt pose (w = 0, μ = 0, A = 0), or the configuration's error.
    pub fn new(config: &MotionConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(MotionGenerator {
            config: *config,
            phase: 0.0,
            blend_progress: 0.0,
            amplitude: Amplitude::ZERO,
            time_since_exchange: 0.0,
        })
    }

    /// Replaces the configuration (state kept) if it validates; otherwise keeps the old one.
    pub fn set_config(&mut self, config: &MotionConfig) -> Result<(), ConfigError> {
        config.validate()?;
        self.config = *config;
        Ok(())
    }

    /// The (validated) configuration in use.
    pub fn config(&self) -> &MotionConfig {
        &self.config
    }

    /// Back to the halt pose: w = 0, μ = 0, A = 0.
    pub fn reset(&mut self) {
        self.phase = 0.0;
        self.blend_progress = 0.0;
        self.amplitude = Amplitude::ZERO;
        self.time_since_exchange = 0.0;
    }

    /// Current motion phase μ (rad).
    pub fn phase(&self) -> f32 {
        self.phase
    }

    /// The leg in support at the current phase (the right while μ ≤ 0).
    pub fn support_side(&self) -> Side {
        support_side(self.phase)
    }

    /// The leg in support during the half-cycle the *next* update runs: at an exchange
    /// phase (ν ≤ [`phase::EXCHANGE_TOLERANCE`]) that is the other leg, since the next
    /// update starts the next half-cycle.
    pub fn upcoming_support_side(&self) -> Side {
        let side = support_side(self.phase);
        if phase::remaining_phase(self.phase) <= phase::EXCHANGE_TOLERANCE {
            side.other()
        } else {
            side
        }
    }

    /// Gait time since the motion phase last crossed an exchange, s.
    pub fn time_since_exchange(&self) -> f32 {
        self.time_since_exchange
    }

    /// Current gait weight w ∈ [0, 1].
    pub fn gait_weight(&self) -> f32 {
        halt::smoothstep(self.blend_progress)
    }

    /// One control tick (see the module docs). Never panics; the joints are always
    /// finite and within the hard limits, whatever the input.
    pub fn update(&mut self, input: &MotionInput) -> MotionOutput {
        let cfg = &self.config;
        let dt = if input.dt.is_finite() && input.dt > 0.0 {
            input.dt
        } else {
            0.0
        };
        let dt = if dt < cfg.max_tick_period {
            dt
        } else {
            cfg.max_tick_period
        };

        self.blend_progress = halt::advance_blend(
            self.blend_progress,
            input.gait_active,
            cfg.gait_blend_rate,
            dt,
        );
        let weight = halt::smoothstep(self.blend_progress);

        let target = input.amplitude.sanitized(cfg.max_amplitude);
        self.amplitude = self
            .amplitude
            .approach(&target, cfg.amplitude_rate_limit * dt);

        let mut crossed_exchange = false;
        if weight > 0.0 {
            let update = advance_phase(
                self.phase,
                input.step_time,
                dt,
                cfg.max_step_frequency,
                cfg.nominal_step_frequency,
            );
            self.phase = update.phase;
            crossed_exchange = update.crossed_exchange;
            self.time_since_exchange = if crossed_exchange {
                0.0
            } else {
                math::clamp(self.time_since_exchange + dt, 0.0, MAX_TIME_SINCE_EXCHANGE)
            };
        }

        MotionOutput {
            joints: joint_targets(cfg, self.phase, &self.amplitude, weight),
            phase: self.phase,
            crossed_exchange,
            gait_weight: weight,
            support_side: support_side(self.phase),
            time_since_exchange: self.time_since_exchange,
            amplitude: self.amplitude,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config_error::ConfigErrorReason;
    use proptest::prelude::*;
    use test_std::vec::Vec as List;

    const DT: f32 = 0.01;

    fn cfg() -> MotionConfig {
        MotionConfig::default()
    }

    fn walking(amplitude: Amplitude, step_time: f32) -> MotionInput {
        MotionInput {
            amplitude,
            step_time,
            dt: DT,
            gait_active: true,
        }
    }

    #[test]
    fn default_config_validates() {
        assert_eq!(cfg().validate(), Ok(()));
        assert!(MotionGenerator::new(&cfg()).is_ok());
    }

    #[test]
    fn invalid_parameters_are_named() {
        type Breaker = fn(&mut MotionConfig);
        let cases: [(Breaker, &str); 10] = [
            (
                |c| c.lateral_swing_gain = f32::NAN,
                "motion.lateral_swing_gain",
            ),
            (|c| c.swing_lift_height = -0.1, "motion.swing_lift_height"),
            (|c| c.swing_start_phase = PI, "motion.swing_start_phase"),
            (|c| c.swing_end_phase = 0.5, "motion.swing_end_phase"),
            (|c| c.swing_end_phase = 0.65, "motion.swing_end_phase"),
            (
                |c| c.nominal_step_frequency = 3.0,
                "motion.nominal_step_frequency",
            ),
            (|c| c.max_step_frequency = 0.0, "motion.max_step_frequency"),
            (
                |c| c.soft_limits.leg_pitch = Interval::new(0.3, -0.3),
                "motion.soft_limits.leg_pitch.min",
            ),
            (
                |c| c.halt_pose.arm_roll_outward = 0.0,
                "motion.halt_pose.arm_roll_outward",
            ),
            (
                |c| c.joint_limits.max[JointId::RightKnee] = -1.0,
                "motion.joint_limits.max.RightKnee",
            ),
        ];
        for (break_it, name) in cases {
            let mut c = cfg();
            break_it(&mut c);
            let err = c.validate().expect_err(name);
            assert_eq!(err.parameter, name, "{err}");
            assert!(MotionGenerator::new(&c).is_err());
        }
        // A hard limit that cuts the halt pose is rejected too.
        let mut c = cfg();
        c.joint_limits.min[JointId::LeftKnee] = 0.5;
        let err = c.validate().expect_err("halt outside");
        assert_eq!(err.parameter, "motion.joint_limits.min.LeftKnee");
        assert!(matches!(err.reason, ConfigErrorReason::Invalid(_)));
    }

    #[test]
    fn joint_limit_names_follow_joint_ids() {
        for ((j, lo), hi) in JointId::ALL
            .iter()
            .zip(JOINT_MIN_NAMES.iter())
            .zip(JOINT_MAX_NAMES.iter())
        {
            let name = test_std::format!("{j:?}");
            assert!(
                lo.ends_with(&test_std::format!(".min.{name}"))
                    && hi.ends_with(&test_std::format!(".max.{name}"))
            );
        }
    }

    #[test]
    fn zero_gait_weight_is_the_halt_pose_and_holds_the_phase() {
        let c = cfg();
        let halt = joint_targets(&c, 0.0, &Amplitude::ZERO, 0.0);
        for i in -10..=10 {
            let a = Amplitude {
                x: 0.1 * i as f32,
                y: 0.7,
                yaw: -0.3,
            };
            assert_eq!(joint_targets(&c, 0.3 * i as f32, &a, 0.0), halt);
        }
        let mut g = MotionGenerator::new(&c).expect("valid");
        for _ in 0..300 {
            let out = g.update(&MotionInput {
                gait_active: false,
                ..walking(Amplitude::ZERO, 0.0)
            });
            assert_eq!(out.phase, 0.0);
            assert_eq!(out.gait_weight, 0.0);
            assert_eq!(out.joints, halt);
        }
    }

    /// x of the ankle relative to the hip for zero leg yaw (the yaw→roll→pitch chain
    /// leaves x to the pitch joints), per unit link length.
    fn ankle_forward(q: &crate::joints::LegJoints) -> f32 {
        -(math::sin(q.hip_pitch) + math::sin(q.hip_pitch + q.knee))
    }

    #[test]
    fn forward_amplitude_lands_the_swing_foot_in_front() {
        let c = cfg();
        let a = Amplitude {
            x: 0.8,
            ..Amplitude::ZERO
        };
        // Right leg at the end of its swing (own phase K_μ1), left leg in mid-support.
        let q = joint_targets(&c, c.swing_end_phase, &a, 1.0);
        let (right, left) = (q.leg(Side::Right), q.leg(Side::Left));
        assert!(
            ankle_forward(&right) > 0.05,
            "swing foot in front of the hip"
        );
        assert!(ankle_forward(&right) > ankle_forward(&left) + 0.1);
        // Stepping in place: feet under the hips (only the halt pitch 0.015).
        let q0 = joint_targets(&c, c.swing_end_phase, &Amplitude::ZERO, 1.0);
        assert!(ankle_forward(&q0.leg(Side::Right)).abs() < 0.04);
    }

    fn mirrored_leg(a: &crate::joints::LegJoints, b: &crate::joints::LegJoints) -> bool {
        let close = |x: f32, y: f32| (x - y).abs() < 2e-5;
        close(a.hip_yaw, -b.hip_yaw)
            && close(a.hip_roll, -b.hip_roll)
            && close(a.ankle_roll, -b.ankle_roll)
            && close(a.hip_pitch, b.hip_pitch)
            && close(a.knee, b.knee)
            && close(a.ankle_pitch, b.ankle_pitch)
    }

    #[test]
    fn left_at_mu_plus_pi_mirrors_right_at_mu() {
        let c = cfg();
        for &(ax, ay, ap) in &[
            (0.0, 0.0, 0.0),
            (0.8, 0.0, 0.0),
            (-0.6, 0.0, 0.0),
            (0.5, 0.4, -0.7),
            (1.5, -1.0, 1.2),
        ] {
            for &w in &[1.0, 0.4] {
                for i in 0..=64 {
                    let mu = -PI + 2.0 * PI * i as f32 / 64.0;
                    let shifted = math::wrap_angle(mu + PI);
                    let a = Amplitude {
                        x: ax,
                        y: ay,
                        yaw: ap,
                    };
                    // The general symmetry mirrors the lateral and rotational amplitudes;
                    // with A_y = A_ψ = 0 (first cases) A itself is unchanged.
                    let mirrored = Amplitude {
                        x: ax,
                        y: -ay,
                        yaw: -ap,
                    };
                    let q1 = joint_targets(&c, mu, &a, w);
                    let q2 = joint_targets(&c, shifted, &mirrored, w);
                    assert!(
                        mirrored_leg(&q1.leg(Side::Right), &q2.leg(Side::Left)),
                        "mu {mu} A {a:?}: {:?} vs {:?}",
                        q1.leg(Side::Right),
                        q2.leg(Side::Left)
                    );
                    let (ra, la) = (q1.arm(Side::Right), q2.arm(Side::Left));
                    assert!((ra.shoulder_pitch - la.shoulder_pitch).abs() < 2e-5);
                    assert!((ra.shoulder_roll + la.shoulder_roll).abs() < 2e-5);
                    assert!((ra.elbow - la.elbow).abs() < 2e-5);
                }
            }
        }
    }

    #[test]
    fn generator_exchange_timing_follows_the_step_time() {
        let c = cfg();
        let mut g = MotionGenerator::new(&c).expect("valid");
        let a = Amplitude {
            x: 0.5,
            ..Amplitude::ZERO
        };
        for &step in &[0.5f32, 0.45, 0.7, 0.2] {
            let expected = if step > 1.0 / c.max_step_frequency {
                step
            } else {
                1.0 / c.max_step_frequency
            };
            let mut since = 0.0f32;
            let mut durations = List::new();
            let mut last_out = None;
            for _ in 0..1000 {
                let out = g.update(&walking(a, step - since));
                since = out.time_since_exchange;
                if out.crossed_exchange {
                    durations.push(last_out.map_or(0.0, |t: f32| t + DT));
                }
                last_out = Some(out.time_since_exchange);
            }
            // Skip the first two (blend-in, changed T mid-step).
            for d in durations.iter().skip(2) {
                assert!(
                    (d - expected).abs() <= DT + 1e-3,
                    "T {step}: {d} vs {expected}"
                );
            }
            assert!(durations.len() > 10);
        }
    }

    // ---- (c) continuity ---------------------------------------------------------------

    /// A per-joint bound on |Δq| for one tick, derived from the configuration for
    /// commands with |A_i| ≤ `amp`, tick `dt`, from the chain of Lipschitz constants:
    ///
    /// - phase: Δμ ≤ π·f_max·dt; amplitude: ΔA ≤ rate·dt; weight: Δw ≤ 1.5·blend·dt
    ///   (smoothstep slope ≤ 1.5); unit swing: |Δζ| ≤ S·Δμ, S = max(π/(K_μ1 − K_μ0),
    ///   2/(2π − K_μ1 + K_μ0)), |ζ| ≤ 1; |Δ sin μ| ≤ Δμ.
    /// - a gait offset g = ζ·A·K (+ pushout |A|·K') changes by ≤ S·Δμ·amp·K + ΔA·(K + K');
    ///   the blended parameter halt + w·g by ≤ Δw·|g|max + Δg. Clamps are 1-Lipschitz.
    /// - Eq. 1 is a rotation of (pitch, roll) by the yaw: Δ(p', r') ≤ |Δ(p, r)| +
    ///   Δψ·|(p, r)|, |(p, r)| ≤ the largest blended values.
    /// - Eq. 2: Δζ_leg ≤ Δη / sqrt(2η_lo − η_lo²), η_lo the smallest extension, which is
    ///   the halt extension when K1 = K3 = 0 (no push).
    /// - Eqs. 3–5: hip pitch, ankle pitch ≤ Δp' + Δζ_leg; knee ≤ 2Δζ_leg; hip/ankle roll
    ///   ≤ Δr'; hip yaw ≤ Δψ; shoulder pitch ≤ the arm swing's change.
    fn tick_bound(c: &MotionConfig, amp: f32, dt: f32) -> JointArray<f32> {
        assert!(c.support_push_height == 0.0 && c.support_push_gain == 0.0);
        let dmu = PI * c.max_step_frequency * dt;
        let da = c.amplitude_rate_limit * dt;
        let dw = 1.5 * c.gait_blend_rate * dt;
        let k0 = c.swing_start_phase;
        let k1 = c.swing_end_phase;
        let slope = (PI / (k1 - k0)).max(2.0 / (2.0 * PI - k1 + k0));
        let pushout = c.lateral_pushout_gain.max(c.rotational_pushout_gain);
        let offset_change = |gain: f32, pushout_gain: f32| {
            let magnitude = amp * (gain + pushout_gain);
            dw * magnitude + slope * dmu * amp * gain + da * (gain + pushout_gain)
        };
        let d_roll = offset_change(c.lateral_swing_gain, pushout);
        let d_pitch = offset_change(c.sagittal_swing_gain, 0.0);
        let d_yaw = offset_change(c.rotational_swing_gain, c.rotational_v_pushout_gain);
        let lift = c.swing_lift_height + c.swing_lift_gain * amp;
        let d_eta = dw * lift + dmu * lift + da * c.swing_lift_gain;
        let d_arm = dw * c.arm_swing_gain * amp + c.arm_swing_gain * (slope * dmu * amp + da);
        let h = &c.halt_pose;
        let p_max = h.leg_pitch.abs() + amp * c.sagittal_swing_gain;
        let r_max = h.leg_roll_outward.abs() + amp * (c.lateral_swing_gain + pushout);
        let d_rot = math::sqrt(d_pitch * d_pitch + d_roll * d_roll)
            + d_yaw * math::sqrt(p_max * p_max + r_max * r_max);
        let eta_lo = h.leg_extension;
        let d_zeta = d_eta / math::sqrt(2.0 * eta_lo - eta_lo * eta_lo);
        let mut b = JointArray::splat(0.0f32);
        for side in [Side::Left, Side::Right] {
            b.set_leg(
                side,
                crate::joints::LegJoints {
                    hip_yaw: d_yaw,
                    hip_roll: d_rot,
                    hip_pitch: d_rot + d_zeta,
                    knee: 2.0 * d_zeta,
                    ankle_pitch: d_rot + d_zeta,
                    ankle_roll: d_rot,
                },
            );
            b.set_arm(
                side,
                crate::joints::ArmJoints {
                    shoulder_pitch: d_arm,
                    shoulder_roll: 0.0,
                    elbow: 0.0,
                },
            );
        }
        for v in b.0.iter_mut() {
            *v += 1e-5; // f32 rounding
        }
        b
    }

    fn max_step(prev: &JointArray<f32>, next: &JointArray<f32>, worst: &mut JointArray<f32>) {
        for ((w, a), b) in worst.0.iter_mut().zip(prev.0.iter()).zip(next.0.iter()) {
            *w = w.max((a - b).abs());
        }
    }

    #[test]
    fn targets_are_continuous_while_starting_walking_changing_and_stopping() {
        let c = cfg();
        let bound = tick_bound(&c, 1.0, DT);
        let overall = bound.0.iter().fold(0.0f32, |m, v| m.max(*v));
        // The derived bound for the reference gait at 10 ms ticks: 0.100 rad for hip and
        // ankle pitch (all three amplitudes slewing at 4/s while the phase runs at the
        // maximal frequency), 0.082 rad for the knee (Eq. 2's arccos is steep near the
        // halt extension 0.03 when the lift starts). The scenario below observes ≈0.055
        // (knee at swing start, 2.4 steps/s) and ≤0.04 elsewhere.
        assert!(overall < 0.101, "derived bound {overall}");
        let mut g = MotionGenerator::new(&c).expect("valid");
        let mut prev = g
            .update(&MotionInput {
                gait_active: false,
                ..walking(Amplitude::ZERO, 0.5)
            })
            .joints;
        let mut worst = JointArray::splat(0.0f32);
        let mut since = 0.0f32;
        let schedule = |t: f32| -> (bool, Amplitude, f32) {
            let a = |x, y, z| Amplitude { x, y, yaw: z };
            match t {
                t if t < 0.5 => (false, a(0.0, 0.0, 0.0), 0.5),
                t if t < 2.0 => (true, a(0.0, 0.0, 0.0), 0.5),
                t if t < 4.0 => (true, a(1.0, 0.0, 0.0), 0.45),
                t if t < 6.0 => (true, a(-0.5, 1.0, -1.0), 0.6),
                t if t < 7.0 => (true, a(0.3, -0.7, 0.6), 0.0),
                t if t < 8.0 => (true, a(-1.0, -1.0, 1.0), 0.42),
                t if t < 8.6 => (false, a(1.0, 1.0, 1.0), 0.5),
                t if t < 9.0 => (true, a(1.0, 1.0, 1.0), 0.5),
                _ => (false, a(0.0, 0.0, 0.0), 0.5),
            }
        };
        let mut steps = 0;
        for k in 0..1200 {
            let (active, amplitude, step) = schedule(k as f32 * DT);
            let out = g.update(&MotionInput {
                amplitude,
                step_time: step - since,
                dt: DT,
                gait_active: active,
            });
            since = out.time_since_exchange;
            steps += out.crossed_exchange as u32;
            max_step(&prev, &out.joints, &mut worst);
            prev = out.joints;
        }
        assert!(steps > 15, "it walked ({steps} steps)");
        assert_eq!(g.gait_weight(), 0.0, "and stopped");
        for (j, w) in worst.iter() {
            assert!(*w <= bound[j], "{j:?}: {w} > {}", bound[j]);
        }
        let observed = worst.0.iter().fold(0.0f32, |m, v| m.max(*v));
        assert!(
            observed > 0.2 * overall,
            "the scenario exercises the bound ({observed})"
        );
    }

    fn wild_f32() -> impl Strategy<Value = f32> {
        prop_oneof![
            4 => -3.0f32..3.0,
            1 => Just(f32::NAN),
            1 => Just(f32::INFINITY),
            1 => Just(f32::NEG_INFINITY),
            1 => Just(1.0e30f32),
            1 => Just(-1.0e30f32),
            1 => Just(0.0f32),
            1 => any::<f32>(),
        ]
    }

    fn wild_input() -> impl Strategy<Value = MotionInput> {
        (
            wild_f32(),
            wild_f32(),
            wild_f32(),
            wild_f32(),
            wild_f32(),
            any::<bool>(),
        )
            .prop_map(|(x, y, z, t, dt, active)| MotionInput {
                amplitude: Amplitude { x, y, yaw: z },
                step_time: t,
                dt,
                gait_active: active,
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// (e) Adversarial inputs: no panic, no NaN, never outside the hard limits.
        #[test]
        fn adversarial_inputs_stay_finite_and_within_limits(
            inputs in proptest::collection::vec(wild_input(), 1..200)
        ) {
            let c = cfg();
            let mut g = MotionGenerator::new(&c).expect("valid");
            for input in inputs {
                let out = g.update(&input);
                for (j, q) in out.joints.iter() {
                    prop_assert!(q.is_finite(), "{j:?} NaN for {input:?}");
                    prop_assert!(*q >= c.joint_limits.min[j] && *q <= c.joint_limits.max[j]);
                }
                prop_assert!((-PI..=PI).contains(&out.phase));
                prop_assert!((0.0..=1.0).contains(&out.gait_weight));
                prop_assert!(out.time_since_exchange.is_finite() && out.time_since_exchange >= 0.0);
                let a = out.amplitude;
                for v in [a.x, a.y, a.yaw] {
                    prop_assert!(v.is_finite() && v.abs() <= c.max_amplitude);
                }
            }
        }

        #[test]
        fn stateless_targets_are_safe_for_any_input(
            mu in wild_f32(), x in wild_f32(), y in wild_f32(), z in wild_f32(), w in wild_f32()
        ) {
            let c = cfg();
            let q = joint_targets(&c, mu, &Amplitude { x, y, yaw: z }, w);
            for (j, v) in q.iter() {
                prop_assert!(v.is_finite() && *v >= c.joint_limits.min[j] && *v <= c.joint_limits.max[j]);
            }
        }

        /// (c) Continuity for arbitrary step-time sequences (any T, incl. NaN/±∞/1e30),
        /// arbitrary |A| ≤ 1 command jumps and on/off toggling of the gait.
        #[test]
        fn per_tick_change_stays_below_the_derived_bound(
            inputs in proptest::collection::vec(
                (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, wild_f32(), prop::bool::weighted(0.9)), 1..400)
        ) {
            let c = cfg();
            let bound = tick_bound(&c, 1.0, DT);
            let mut g = MotionGenerator::new(&c).expect("valid");
            let mut prev = joint_targets(&c, 0.0, &Amplitude::ZERO, 0.0);
            for (x, y, z, t, active) in inputs {
                let input = MotionInput {
                    amplitude: Amplitude { x, y, yaw: z },
                    step_time: t,
                    dt: DT,
                    gait_active: active,
                };
                let out = g.update(&input);
                for ((j, q), p) in out.joints.iter().zip(prev.0.iter()) {
                    prop_assert!((q - p).abs() <= bound[j], "{j:?}: {} > {}", (q - p).abs(), bound[j]);
                }
                prev = out.joints;
            }
        }
    }
}
