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
//! 5. with `motion.ankle_feedback` on, both feet's angles move by a PD law on the
//!    estimated trunk tilt, and by the ZMP offset fed forward ([`ankle_feedback`]);
//! 6. soft limits in interface space, Eqs. 1–5 ([`leg_interface`]), head hold angles;
//! 7. with a leg joint that stopped answering (`MotionInput::joint_valid`), the halt
//!    pose solved around it at its last target ([`held_joints`]), weighted by 1 − w;
//! 8. hard joint limits.
//!
//! Cost per tick: one `sin`, at most two `cos` (Eq. 9), two `sin_cos` (Eq. 1), four
//! `acos` (Eq. 2 for the legs and arms), and about 300 flops; with every leg joint
//! answering and nothing held, one pass over the twelve validity flags more. While a
//! joint is held, the two leg solves of [`held_joints`] (a few dozen flops; the halt
//! pose is computed once, in [`MotionGenerator::new`]).

pub mod ankle_feedback;
pub(crate) mod config;
pub mod halt;
pub mod held_joints;
pub mod leg_interface;
pub mod phase;
pub mod primitives;

pub use config::{MIN_SWING_WINDOW_CONFIG, MotionConfig};

use crate::config_error::{ConfigError, check};
use crate::joints::{JointArray, JointId, Side};
use crate::math::{self, PI};
use crate::types::{Amplitude, Exchange, Zmp};
use ankle_feedback::{AnkleFeedbackState, TrunkTilt};
use leg_interface::{
    ArmInterface, LegInterface, arm_joints_from_interface, leg_joints_from_interface,
};
use phase::{StepRequest, advance_phase, sanitize_phase, support_side};
use primitives::{arm_swing_pitch, left_leg_phase, leg_lift_with_sine, leg_swing, unit_swing};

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

impl MotionConfig {
    /// Checks every parameter; the error names the first offending one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_parameters()?;
        // Hard limits: finite, ordered, and containing the halt pose and head angles.
        let halt = unlimited_joint_targets(self, 0.0, &Amplitude::ZERO, 0.0, &TrunkTilt::ZERO);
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
    foot_correction: &TrunkTilt,
) -> JointArray<f32> {
    let phase = sanitize_phase(phase);
    let weight = math::clamp(math::finite_or(gait_weight, 0.0), 0.0, 1.0);
    let amplitude = amplitude.sanitized(config.max_amplitude);
    let amplitude_norm = amplitude.inf_norm();
    // The ankle feedback's correction, bounded and scaled by the gait weight (the halt
    // pose never moves).
    let bound = config.ankle_feedback.max_correction;
    let foot_roll_correction =
        weight * math::clamp(math::finite_or(foot_correction.roll, 0.0), -bound, bound);
    let foot_pitch_correction =
        weight * math::clamp(math::finite_or(foot_correction.pitch, 0.0), -bound, bound);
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
            foot_roll: halt_leg.foot_roll + foot_roll_correction,
            foot_pitch: halt_leg.foot_pitch + foot_pitch_correction,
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
    joint_targets_with_foot_correction(config, phase, amplitude, gait_weight, &TrunkTilt::ZERO)
}

/// [`joint_targets`] with both feet's roll and pitch moved by `foot_correction` (rad;
/// the ankle feedback's [`ankle_feedback::AnkleFeedback::correction`]) times the gait
/// weight. Non-finite components count as 0; each is bounded by
/// `ankle_feedback.max_correction`. The output is finite and within
/// `config.joint_limits` as for [`joint_targets`].
pub fn joint_targets_with_foot_correction(
    config: &MotionConfig,
    phase: f32,
    amplitude: &Amplitude,
    gait_weight: f32,
    foot_correction: &TrunkTilt,
) -> JointArray<f32> {
    let mut joints =
        unlimited_joint_targets(config, phase, amplitude, gait_weight, foot_correction);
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
    /// True: a safe stop — blend toward the halt pose at
    /// [`MotionConfig::safe_stop_blend_rate`] whatever `gait_active` says.
    pub safe_stop: bool,
    /// The estimated trunk attitude (rad) for the ankle feedback ([`ankle_feedback`]);
    /// `None` without a trusted IMU: the correction returns to zero at
    /// `ankle_feedback.max_correction_rate`, and the rate estimate restarts.
    pub trunk_tilt: Option<TrunkTilt>,
    /// The ZMP offset Z footstep control chose this tick (m, support frame; zero while
    /// not stepping closed loop): fed forward to the foot angles when
    /// `ankle_feedback.zmp_gain` > 0 ([`ankle_feedback`]), ignored otherwise. Non-finite
    /// components count as 0.
    pub zmp: Zmp,
    /// Which joints answered this cycle (`Sensors::joint_valid`). A leg joint that did
    /// not is taken as held at its last target, and the halt pose is solved around it
    /// ([`held_joints`]) as the gait weight falls; all `true` changes nothing.
    pub joint_valid: JointArray<bool>,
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
    /// The ankle feedback's foot-angle correction this tick (rad, before the gait weight;
    /// zero when it is off; without a trusted attitude it returns to zero at
    /// `ankle_feedback.max_correction_rate`).
    pub foot_correction: TrunkTilt,
    /// The support exchange this tick executed (`crossed_exchange`): the leg that
    /// supports the next half-cycle, age 0 s. Footstep control's clock for the step
    /// (`FootstepInput::executed_exchange`, aged by the time until its next update).
    pub executed_exchange: Option<Exchange>,
}

/// `time_since_exchange` saturates here (s) so it never overflows.
const MAX_TIME_SINCE_EXCHANGE: f32 = 1.0e6;

/// The Motion Generator: the CPG state. The caller owns the configuration (validated
/// by [`MotionGenerator::new`]) and passes it to every [`update`](Self::update).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct MotionGenerator {
    phase: f32,
    blend_progress: f32,
    amplitude: Amplitude,
    time_since_exchange: f32,
    ankle_feedback: AnkleFeedbackState,
    /// The leg joints' targets of the last update (rad, within the hard limits; the
    /// first [`LEG_JOINT_COUNT`] entries of a [`JointArray`]): the goals a servo that
    /// stops answering holds.
    last_leg_targets: [f32; LEG_JOINT_COUNT],
    /// Each leg joint's hold (in [`crate::joints::LEG_JOINTS`] order).
    holds: [JointHold; LEG_JOINT_COUNT],
    /// True while any leg joint is held or being let go.
    holding: bool,
    /// The halt pose's joint targets (rad, before the hard limits) of the configuration
    /// the generator was built with: what the held joints are solved around.
    halt: JointArray<f32>,
}

/// One leg joint's hold ([`MotionGenerator::update`]): the angle the halt pose is
/// solved around moves from where it was (`from`, rad) to the servo's held goal, or
/// back to the halt pose's angle once it answers, linearly over `progress` ∈ [0, 1], so
/// the targets never jump — also when a joint flaps between silent and answering.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
enum JointHold {
    /// Answering; not held.
    Free,
    /// Silent: held, approaching `goal` (the target last sent) at
    /// `safe_stop_blend_rate`.
    Holding { from: f32, goal: f32, progress: f32 },
    /// Answering again: approaching the halt pose's angle at `gait_blend_rate`.
    Releasing { from: f32, progress: f32 },
}

impl MotionGenerator {
    /// A generator at the halt pose (w = 0, μ = 0, A = 0), or the configuration's error.
    pub fn new(config: &MotionConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(MotionGenerator {
            phase: 0.0,
            blend_progress: 0.0,
            amplitude: Amplitude::ZERO,
            time_since_exchange: 0.0,
            ankle_feedback: AnkleFeedbackState::default(),
            last_leg_targets: leg_targets(&halt_targets(config)),
            holds: [JointHold::Free; LEG_JOINT_COUNT],
            holding: false,
            halt: halt_targets(config),
        })
    }

    /// Back to the halt pose: w = 0, μ = 0, A = 0. Held joints stay held (a servo that
    /// does not answer is not brought back by a reset).
    pub fn reset(&mut self) {
        self.phase = 0.0;
        self.blend_progress = 0.0;
        self.amplitude = Amplitude::ZERO;
        self.time_since_exchange = 0.0;
        self.ankle_feedback = AnkleFeedbackState::default();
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

    /// The step time T to run the next [`update`](Self::update) with, for footstep
    /// control's `request`: [`phase::resynchronised_step_time`] at this generator's
    /// upcoming support foot and gait time since its last exchange.
    pub fn step_time_for(&self, request: &StepRequest) -> f32 {
        phase::resynchronised_step_time(
            request,
            self.upcoming_support_side(),
            self.time_since_exchange,
        )
    }

    /// Current gait weight w ∈ [0, 1].
    pub fn gait_weight(&self) -> f32 {
        halt::smoothstep(self.blend_progress)
    }

    /// One control tick under `cfg` (the configuration the generator was built with; see
    /// the module docs). Never panics; the joints are always finite and within the hard
    /// limits of a validated `cfg`, whatever the input.
    pub fn update(&mut self, cfg: &MotionConfig, input: &MotionInput) -> MotionOutput {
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

        let (gait_active, blend_rate) = if input.safe_stop {
            (false, cfg.safe_stop_blend_rate)
        } else {
            (input.gait_active, cfg.gait_blend_rate)
        };
        self.blend_progress = halt::advance_blend(self.blend_progress, gait_active, blend_rate, dt);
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

        let feedback = &cfg.ankle_feedback;
        let foot_correction = if feedback.is_active() {
            self.ankle_feedback
                .step(feedback, input.trunk_tilt, input.zmp, dt)
        } else {
            TrunkTilt::ZERO
        };
        let mut joints =
            unlimited_joint_targets(cfg, self.phase, &self.amplitude, weight, &foot_correction);
        self.update_held_joints(cfg, &input.joint_valid, dt);
        // The halt pose around the held joints enters only as the gait weight falls, so
        // a joint that misses a few replies while walking changes nothing.
        let release = 1.0 - weight;
        if self.holding && release > 0.0 {
            let offsets =
                held_joints::halt_offsets_for_held_joints(&self.halt, &self.held_joints());
            for (q, offset) in joints.0.iter_mut().zip(offsets.0.iter()) {
                *q += release * offset;
            }
        }
        cfg.joint_limits.apply(&mut joints);
        self.last_leg_targets = leg_targets(&joints);
        MotionOutput {
            joints,
            phase: self.phase,
            crossed_exchange,
            gait_weight: weight,
            support_side: support_side(self.phase),
            time_since_exchange: self.time_since_exchange,
            amplitude: self.amplitude,
            foot_correction,
            executed_exchange: crossed_exchange.then(|| Exchange {
                support: self.upcoming_support_side(),
                age: self.time_since_exchange,
            }),
        }
    }

    /// The angles (rad) the halt pose is solved around this tick: for each held leg
    /// joint the way from where it was to its servo's held goal (or back to the halt
    /// pose's angle while it is let go); `None` for a free joint and every other joint.
    pub fn held_joints(&self) -> JointArray<Option<f32>> {
        let mut held = JointArray::splat(None);
        for ((slot, hold), halt) in held
            .0
            .iter_mut()
            .zip(self.holds.iter())
            .zip(self.halt.0.iter())
        {
            *slot = hold.angle(*halt);
        }
        held
    }

    /// Holds each leg joint that did not answer at the target it was last sent, and
    /// lets it go once it answers again (see [`JointHold`]).
    fn update_held_joints(&mut self, cfg: &MotionConfig, joint_valid: &JointArray<bool>, dt: f32) {
        let leg_valid = &joint_valid.0[..LEG_JOINT_COUNT];
        // Nothing held and every leg joint answering: the common case, nothing to do.
        if !self.holding && leg_valid.iter().all(|valid| *valid) {
            return;
        }
        let mut holding = false;
        let joints = self
            .holds
            .iter_mut()
            .zip(leg_valid.iter())
            .zip(self.last_leg_targets.iter().zip(self.halt.0.iter()));
        for ((hold, valid), (last_target, halt)) in joints {
            *hold = hold.next(*valid, *last_target, *halt, cfg, dt);
            holding |= *hold != JointHold::Free;
        }
        self.holding = holding;
    }
}

impl JointHold {
    /// The angle (rad) the halt pose is solved around; `None` when free.
    fn angle(&self, halt: f32) -> Option<f32> {
        match *self {
            JointHold::Free => None,
            JointHold::Holding {
                from,
                goal,
                progress,
            } => Some(from + progress * (goal - from)),
            JointHold::Releasing { from, progress } => Some(from + progress * (halt - from)),
        }
    }

    /// The hold one tick later: `valid` whether the joint answered, `last_target` the
    /// target it was last sent (rad), `halt` its halt-pose angle (rad).
    fn next(self, valid: bool, last_target: f32, halt: f32, cfg: &MotionConfig, dt: f32) -> Self {
        let hold_step = cfg.safe_stop_blend_rate * dt;
        let release_step = cfg.gait_blend_rate * dt;
        match (self, valid) {
            (JointHold::Free, true) => JointHold::Free,
            // From the halt pose's angle: no offset yet, so nothing jumps.
            (JointHold::Free, false) => JointHold::Holding {
                from: halt,
                goal: last_target,
                progress: math::clamp(hold_step, 0.0, 1.0),
            },
            (
                JointHold::Holding {
                    from,
                    goal,
                    progress,
                },
                false,
            ) => JointHold::Holding {
                from,
                goal,
                progress: math::clamp(progress + hold_step, 0.0, 1.0),
            },
            // Silent again while being let go: on from where it is to the new goal.
            (JointHold::Releasing { .. }, false) => JointHold::Holding {
                from: self.angle(halt).unwrap_or(halt),
                goal: last_target,
                progress: math::clamp(hold_step, 0.0, 1.0),
            },
            (JointHold::Holding { .. }, true) => JointHold::Releasing {
                from: self.angle(halt).unwrap_or(halt),
                progress: math::clamp(release_step, 0.0, 1.0),
            },
            (JointHold::Releasing { from, progress }, true) => {
                let progress = progress + release_step;
                if progress >= 1.0 {
                    JointHold::Free
                } else {
                    JointHold::Releasing { from, progress }
                }
            }
        }
    }
}

/// The leg joints come first in a [`JointArray`]: [`crate::joints::LEG_JOINTS`] are
/// the indices `0..LEG_JOINT_COUNT`, in order.
const LEG_JOINT_COUNT: usize = crate::joints::LEG_JOINTS.len();
// Checked at compile time (an index out of range fails the build, not a tick).
#[allow(clippy::indexing_slicing)]
const _: () = {
    let mut index = 0;
    while index < LEG_JOINT_COUNT {
        assert!(crate::joints::LEG_JOINTS[index].index() == index);
        index += 1;
    }
};

/// The leg joints' entries of `joints` (rad).
fn leg_targets(joints: &JointArray<f32>) -> [f32; LEG_JOINT_COUNT] {
    let mut legs = [0.0; LEG_JOINT_COUNT];
    legs.copy_from_slice(&joints.0[..LEG_JOINT_COUNT]);
    legs
}

/// The halt pose's joint targets (rad, before the hard limits): the gait at weight 0.
fn halt_targets(config: &MotionConfig) -> JointArray<f32> {
    unlimited_joint_targets(config, 0.0, &Amplitude::ZERO, 0.0, &TrunkTilt::ZERO)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config_error::ConfigErrorReason;
    use capture_step_testkit::strategies::wild_f32;
    use halt::Interval;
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
            safe_stop: false,
            joint_valid: JointArray::splat(true),
            trunk_tilt: None,
            zmp: Zmp::default(),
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
                |config| config.lateral_swing_gain = f32::NAN,
                "motion.lateral_swing_gain",
            ),
            (
                |config| config.swing_lift_height = -0.1,
                "motion.swing_lift_height",
            ),
            (
                |config| config.swing_start_phase = PI,
                "motion.swing_start_phase",
            ),
            (
                |config| config.swing_end_phase = 0.5,
                "motion.swing_end_phase",
            ),
            (
                |config| config.swing_end_phase = 0.65,
                "motion.swing_end_phase",
            ),
            (
                |config| config.nominal_step_frequency = 3.0,
                "motion.nominal_step_frequency",
            ),
            (
                |config| config.max_step_frequency = 0.0,
                "motion.max_step_frequency",
            ),
            (
                |config| config.soft_limits.leg_pitch = Interval::new(0.3, -0.3),
                "motion.soft_limits.leg_pitch.min",
            ),
            (
                |config| config.halt_pose.arm_roll_outward = 0.0,
                "motion.halt_pose.arm_roll_outward",
            ),
            (
                |config| config.joint_limits.max[JointId::RightKnee] = -1.0,
                "motion.joint_limits.max.RightKnee",
            ),
        ];
        for (break_it, name) in cases {
            let mut config = cfg();
            break_it(&mut config);
            let err = config.validate().expect_err(name);
            assert_eq!(err.parameter, name, "{err}");
            assert!(MotionGenerator::new(&config).is_err());
        }
        // A hard limit that cuts the halt pose is rejected too.
        let mut config = cfg();
        config.joint_limits.min[JointId::LeftKnee] = 0.5;
        let err = config.validate().expect_err("halt outside");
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
        let config = cfg();
        let halt = joint_targets(&config, 0.0, &Amplitude::ZERO, 0.0);
        for i in -10..=10 {
            let a = Amplitude {
                x: 0.1 * i as f32,
                y: 0.7,
                yaw: -0.3,
            };
            assert_eq!(joint_targets(&config, 0.3 * i as f32, &a, 0.0), halt);
        }
        let mut g = MotionGenerator::new(&config).expect("valid");
        for _ in 0..300 {
            let out = g.update(
                &config,
                &MotionInput {
                    gait_active: false,
                    safe_stop: false,
                    joint_valid: JointArray::splat(true),
                    trunk_tilt: None,
                    ..walking(Amplitude::ZERO, 0.0)
                },
            );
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

    /// The foot orientation (foot → trunk) of a leg's joint angles, by the testkit's
    /// independent serial chain.
    fn foot_in_trunk(
        q: &crate::joints::LegJoints,
        leg: capture_step_testkit::poses::Leg,
    ) -> [[f64; 3]; 3] {
        use capture_step_testkit::poses::{Geometry, leg_fk};
        let geometry = Geometry {
            thigh: 0.33559,
            shank: 0.33559,
            hip_width: 0.16,
            hip_offset: 0.0,
            foot_height: 0.055,
            com_offset: (0.0, 0.0),
        };
        let angles = [
            q.hip_yaw,
            q.hip_roll,
            q.hip_pitch,
            q.knee,
            q.ankle_pitch,
            q.ankle_roll,
        ]
        .map(f64::from);
        leg_fk(&geometry, leg, &angles).1
    }

    #[test]
    fn ankle_feedback_turns_the_trunk_back_about_a_flat_foot() {
        use capture_step_testkit::poses::{Leg, mul, rx, ry, transpose};
        // Legs straight down and feet level in the halt pose, so that the Leg Interface is
        // exact (leg_interface.rs) and the foot's orientation is a plain rotation.
        let mut config = cfg();
        config.halt_pose.leg_roll_outward = 0.0;
        config.halt_pose.foot_roll_outward = 0.0;
        config.halt_pose.leg_pitch = 0.0;
        config.halt_pose.foot_pitch = 0.0;
        let at = |mu: f32, c: TrunkTilt| {
            joint_targets_with_foot_correction(&config, mu, &Amplitude::ZERO, 1.0, &c)
        };
        for mu in [-2.5f32, -0.3, 0.0, 0.8, 2.0] {
            for (c, expected) in [
                (
                    TrunkTilt {
                        roll: 0.0,
                        pitch: 0.12,
                    },
                    ry(0.12),
                ),
                (
                    TrunkTilt {
                        roll: -0.07,
                        pitch: 0.0,
                    },
                    rx(-0.07),
                ),
            ] {
                let (plain, corrected) = (at(mu, TrunkTilt::ZERO), at(mu, c));
                for (side, leg) in [(Side::Left, Leg::Left), (Side::Right, Leg::Right)] {
                    // The corrected foot is the plain one turned by the correction, in the
                    // trunk frame: with the foot flat on the ground the trunk then stands
                    // turned by −c, i.e. a forward lean (c > 0 for e > 0) is pushed back.
                    let before = foot_in_trunk(&plain.leg(side), leg);
                    let after = foot_in_trunk(&corrected.leg(side), leg);
                    let turn = mul(&transpose(&before), &after);
                    for i in 0..3 {
                        for j in 0..3 {
                            assert!(
                                (turn[i][j] - expected[i][j]).abs() < 2e-5,
                                "μ {mu}, {side:?}, {c:?}: {turn:?}"
                            );
                        }
                    }
                }
            }
        }
        // The halt pose (gait weight 0) never moves.
        let halt = joint_targets(&config, 0.0, &Amplitude::ZERO, 0.0);
        let c = TrunkTilt {
            roll: 0.2,
            pitch: -0.2,
        };
        assert_eq!(
            joint_targets_with_foot_correction(&config, 0.0, &Amplitude::ZERO, 0.0, &c),
            halt
        );
    }

    /// The output after 200 ticks of the same input from a fresh generator.
    fn settled(config: &MotionConfig, input: &MotionInput) -> MotionOutput {
        let mut generator = MotionGenerator::new(config).unwrap();
        let mut last = generator.update(config, input);
        for _ in 1..200 {
            last = generator.update(config, input);
        }
        last
    }

    #[test]
    fn ankle_feedback_off_ignores_the_tilt_and_on_uses_it() {
        let off = cfg();
        let mut on = cfg();
        on.ankle_feedback.proportional_gain = 1.0;
        on.ankle_feedback.derivative_gain = 0.1;
        let lean = Some(TrunkTilt {
            roll: 0.1,
            pitch: 0.3,
        });
        let run = |config: &MotionConfig, tilt: Option<TrunkTilt>| {
            settled(
                config,
                &MotionInput {
                    trunk_tilt: tilt,
                    ..walking(Amplitude::ZERO, f32::NAN)
                },
            )
        };
        // Off (the default): bit-identical whatever the tilt.
        assert_eq!(run(&off, lean).joints, run(&off, None).joints);
        assert_eq!(run(&off, lean).foot_correction, TrunkTilt::ZERO);
        // On: a steady lean (rate 0) gives K_p·(e − band): pitch 1.0·(0.3 − 0.02), roll
        // 1.0·(0.1 − 0.02); without an attitude nothing.
        let leaning = run(&on, lean);
        assert!((leaning.foot_correction.pitch - 0.28).abs() < 1e-6);
        assert!((leaning.foot_correction.roll - 0.08).abs() < 1e-6);
        assert_ne!(leaning.joints, run(&on, None).joints);
        assert_eq!(run(&on, None).joints, run(&off, None).joints);
    }

    #[test]
    fn the_zmp_offset_reaches_the_feet_only_with_its_gain() {
        let off = cfg();
        let mut on = cfg();
        on.ankle_feedback.zmp_gain = 1.9;
        let level = Some(TrunkTilt::ZERO);
        let zmp = Zmp { x: 0.04, y: -0.02 };
        let run = |config: &MotionConfig, zmp: Zmp| {
            settled(
                config,
                &MotionInput {
                    trunk_tilt: level,
                    zmp,
                    ..walking(Amplitude::ZERO, f32::NAN)
                },
            )
        };
        // Off (the default): bit-identical whatever Z.
        assert_eq!(run(&off, zmp).joints, run(&off, Zmp::default()).joints);
        // On: pitch k·Z_x = 0.076, roll −k·Z_y = 0.038, and the feet move by it.
        let realised = run(&on, zmp);
        assert!((realised.foot_correction.pitch - 0.076).abs() < 1e-6);
        assert!((realised.foot_correction.roll - 0.038).abs() < 1e-6);
        assert_ne!(realised.joints, run(&on, Zmp::default()).joints);
        assert_eq!(
            run(&on, Zmp::default()).joints,
            run(&off, Zmp::default()).joints
        );
    }

    #[test]
    fn forward_amplitude_lands_the_swing_foot_in_front() {
        let config = cfg();
        let a = Amplitude {
            x: 0.8,
            ..Amplitude::ZERO
        };
        // Right leg at the end of its swing (own phase K_μ1), left leg in mid-support.
        let q = joint_targets(&config, config.swing_end_phase, &a, 1.0);
        let (right, left) = (q.leg(Side::Right), q.leg(Side::Left));
        assert!(
            ankle_forward(&right) > 0.05,
            "swing foot in front of the hip"
        );
        assert!(ankle_forward(&right) > ankle_forward(&left) + 0.1);
        // Stepping in place: feet under the hips (only the halt pitch 0.015).
        let q0 = joint_targets(&config, config.swing_end_phase, &Amplitude::ZERO, 1.0);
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
        let config = cfg();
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
                    let q1 = joint_targets(&config, mu, &a, w);
                    let q2 = joint_targets(&config, shifted, &mirrored, w);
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
        let config = cfg();
        let mut g = MotionGenerator::new(&config).expect("valid");
        let a = Amplitude {
            x: 0.5,
            ..Amplitude::ZERO
        };
        for &step in &[0.5f32, 0.45, 0.7, 0.2] {
            let expected = if step > 1.0 / config.max_step_frequency {
                step
            } else {
                1.0 / config.max_step_frequency
            };
            let mut since = 0.0f32;
            let mut durations = List::new();
            let mut last_out = None;
            for _ in 0..1000 {
                let out = g.update(&config, &walking(a, step - since));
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
    fn tick_bound(config: &MotionConfig, amp: f32, dt: f32) -> JointArray<f32> {
        assert!(config.support_push_height == 0.0 && config.support_push_gain == 0.0);
        let dmu = PI * config.max_step_frequency * dt;
        let da = config.amplitude_rate_limit * dt;
        let dw = 1.5 * config.gait_blend_rate * dt;
        let k0 = config.swing_start_phase;
        let k1 = config.swing_end_phase;
        let slope = (PI / (k1 - k0)).max(2.0 / (2.0 * PI - k1 + k0));
        let pushout = config
            .lateral_pushout_gain
            .max(config.rotational_pushout_gain);
        let offset_change = |gain: f32, pushout_gain: f32| {
            let magnitude = amp * (gain + pushout_gain);
            dw * magnitude + slope * dmu * amp * gain + da * (gain + pushout_gain)
        };
        let d_roll = offset_change(config.lateral_swing_gain, pushout);
        let d_pitch = offset_change(config.sagittal_swing_gain, 0.0);
        let d_yaw = offset_change(
            config.rotational_swing_gain,
            config.rotational_v_pushout_gain,
        );
        let lift = config.swing_lift_height + config.swing_lift_gain * amp;
        let d_eta = dw * lift + dmu * lift + da * config.swing_lift_gain;
        let d_arm =
            dw * config.arm_swing_gain * amp + config.arm_swing_gain * (slope * dmu * amp + da);
        let h = &config.halt_pose;
        let p_max = h.leg_pitch.abs() + amp * config.sagittal_swing_gain;
        let r_max = h.leg_roll_outward.abs() + amp * (config.lateral_swing_gain + pushout);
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
        let config = cfg();
        let bound = tick_bound(&config, 1.0, DT);
        let overall = bound.0.iter().fold(0.0f32, |m, v| m.max(*v));
        // The derived bound for the reference gait at 10 ms ticks: 0.100 rad for hip and
        // ankle pitch (all three amplitudes slewing at 4/s while the phase runs at the
        // maximal frequency), 0.082 rad for the knee (Eq. 2's arccos is steep near the
        // halt extension 0.03 when the lift starts). The scenario below observes ≈0.055
        // (knee at swing start, 2.4 steps/s) and ≤0.04 elsewhere.
        assert!(overall < 0.101, "derived bound {overall}");
        let mut g = MotionGenerator::new(&config).expect("valid");
        let mut prev = g
            .update(
                &config,
                &MotionInput {
                    gait_active: false,
                    safe_stop: false,
                    joint_valid: JointArray::splat(true),
                    trunk_tilt: None,
                    ..walking(Amplitude::ZERO, 0.5)
                },
            )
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
            let out = g.update(
                &config,
                &MotionInput {
                    amplitude,
                    step_time: step - since,
                    dt: DT,
                    gait_active: active,
                    safe_stop: false,
                    joint_valid: JointArray::splat(true),
                    trunk_tilt: None,
                    zmp: Zmp::default(),
                },
            );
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

    /// Walks a generator at A = (0.3, 0, 0) until the gait weight is 1 and the left
    /// knee is bent in mid-swing (its target at least 0.2 rad beyond the halt pose's).
    fn walking_in_left_swing(config: &MotionConfig) -> (MotionGenerator, JointArray<f32>) {
        let halt_knee = joint_targets(config, 0.0, &Amplitude::ZERO, 0.0)[JointId::LeftKnee];
        let mut g = MotionGenerator::new(config).expect("valid");
        let input = walking(
            Amplitude {
                x: 0.3,
                y: 0.0,
                yaw: 0.0,
            },
            f32::NAN,
        );
        for _ in 0..1000 {
            let out = g.update(config, &input);
            if out.gait_weight >= 1.0 && out.joints[JointId::LeftKnee] > halt_knee + 0.2 {
                return (g, out.joints);
            }
        }
        panic!("the left knee never swung");
    }

    /// A leg joint that misses a few replies while the gait is at full weight changes
    /// no target: the held halt pose enters only as the gait weight falls.
    #[test]
    fn a_joint_silent_while_walking_changes_no_target() {
        let config = cfg();
        let (mut quiet, _) = walking_in_left_swing(&config);
        let mut answering = quiet;
        let input = walking(
            Amplitude {
                x: 0.3,
                y: 0.0,
                yaw: 0.0,
            },
            f32::NAN,
        );
        for tick in 0..300 {
            let mut silent = input;
            if (10..14).contains(&tick) {
                silent.joint_valid[JointId::LeftKnee] = false;
            }
            let a = quiet.update(&config, &silent);
            let b = answering.update(&config, &input);
            assert_eq!(a.joints, b.joints, "tick {tick}");
        }
        assert_eq!(quiet.held_joints(), JointArray::splat(None), "forgotten");
    }

    /// A safe stop with the left knee frozen mid-swing: the robot stands with both knees
    /// at the frozen knee's last target, both feet flat (each leg's pitch joints sum to
    /// the halt pose's foot pitch, the rolls as in the halt pose); when the servo answers
    /// again the ordinary halt pose returns within 1/`gait_blend_rate`, exactly.
    #[test]
    fn a_safe_stop_stands_around_a_frozen_knee_and_lets_go_when_it_answers() {
        let config = cfg();
        let halt = joint_targets(&config, 0.0, &Amplitude::ZERO, 0.0);
        let (mut g, sent) = walking_in_left_swing(&config);
        let frozen = sent[JointId::LeftKnee];
        let mut input = walking(
            Amplitude {
                x: 0.3,
                y: 0.0,
                yaw: 0.0,
            },
            f32::NAN,
        );
        input.joint_valid[JointId::LeftKnee] = false;
        let mut out = g.update(&config, &input);
        for tick in 1..100 {
            input.safe_stop = tick >= 5;
            out = g.update(&config, &input);
        }
        assert_eq!(out.gait_weight, 0.0, "stopped");
        assert_eq!(
            out.joints[JointId::LeftKnee],
            frozen,
            "the frozen knee keeps its goal"
        );
        assert!(
            (out.joints[JointId::RightKnee] - frozen).abs() < 1e-6,
            "the other knee follows"
        );
        for side in [Side::Left, Side::Right] {
            let (q, h) = (out.joints.leg(side), halt.leg(side));
            let foot_pitch = q.hip_pitch + q.knee + q.ankle_pitch;
            let halt_foot_pitch = h.hip_pitch + h.knee + h.ankle_pitch;
            assert!(
                (foot_pitch - halt_foot_pitch).abs() < 1e-5,
                "{side:?}: foot pitch"
            );
            assert!((q.hip_pitch + 0.5 * q.knee - (h.hip_pitch + 0.5 * h.knee)).abs() < 1e-5);
            assert_eq!(
                (q.hip_roll, q.ankle_roll, q.hip_yaw),
                (h.hip_roll, h.ankle_roll, h.hip_yaw)
            );
        }
        // The servo answers again: back to the ordinary halt pose, smoothly.
        let standing = MotionInput {
            gait_active: false,
            ..walking(Amplitude::ZERO, f32::NAN)
        };
        let limit = 1.0 / config.gait_blend_rate;
        let mut previous = out.joints;
        let mut ticks = 0;
        while g.held_joints() != JointArray::splat(None) {
            out = g.update(&config, &standing);
            let step = (out.joints[JointId::RightKnee] - previous[JointId::RightKnee]).abs();
            assert!(
                step <= 1.01
                    * config.gait_blend_rate
                    * DT
                    * (frozen - halt[JointId::RightKnee]).abs()
            );
            previous = out.joints;
            ticks += 1;
            assert!(
                ticks as f32 * DT <= limit + DT,
                "let go within 1/gait_blend_rate"
            );
        }
        out = g.update(&config, &standing);
        assert_eq!(out.joints, halt, "the halt pose, exactly");
        assert_eq!(g.held_joints(), JointArray::splat(None));
    }

    /// A servo that flaps between silent and answering while the robot stands around it
    /// (a loose connector): no target jumps. Only the left knee (and later the left
    /// ankle) is held, so the right knee follows the left knee's held angle alone, which
    /// moves at most `safe_stop_blend_rate`·dt (holding) or `gait_blend_rate`·dt (letting
    /// go) of its way per tick.
    #[test]
    fn a_flapping_servo_moves_no_target_by_a_jump() {
        let config = cfg();
        let halt = joint_targets(&config, 0.0, &Amplitude::ZERO, 0.0);
        let (mut g, sent) = walking_in_left_swing(&config);
        let frozen = sent[JointId::LeftKnee];
        let mut input = walking(Amplitude::ZERO, f32::NAN);
        input.safe_stop = true;
        input.joint_valid[JointId::LeftKnee] = false;
        let mut out = g.update(&config, &input);
        for _ in 0..60 {
            out = g.update(&config, &input);
        }
        assert_eq!(out.gait_weight, 0.0);
        input.safe_stop = false;
        input.gait_active = false;
        let rate = config.safe_stop_blend_rate.max(config.gait_blend_rate);
        let bound = rate * DT * (frozen - halt[JointId::LeftKnee]).abs() + 1e-6;
        let mut previous = out.joints;
        // Answering for 50 ticks, silent for 10, the ankle silent too for 20, both
        // answering for good.
        for tick in 0..300 {
            input.joint_valid[JointId::LeftKnee] = !(50..80).contains(&tick);
            input.joint_valid[JointId::LeftAnklePitch] = !(60..80).contains(&tick);
            out = g.update(&config, &input);
            let change = (out.joints[JointId::RightKnee] - previous[JointId::RightKnee]).abs();
            assert!(
                change <= bound,
                "tick {tick}: the right knee moved {change} > {bound}"
            );
            previous = out.joints;
        }
        assert_eq!(g.held_joints(), JointArray::splat(None));
        assert_eq!(out.joints, halt);
    }

    fn wild_input() -> impl Strategy<Value = MotionInput> {
        (
            wild_f32(3.0),
            wild_f32(3.0),
            wild_f32(3.0),
            wild_f32(3.0),
            wild_f32(3.0),
            any::<bool>(),
            any::<bool>(),
            prop::array::uniform20(prop::bool::weighted(0.8)),
        )
            .prop_map(|(x, y, z, t, dt, active, safe_stop, valid)| MotionInput {
                amplitude: Amplitude { x, y, yaw: z },
                step_time: t,
                dt,
                gait_active: active,
                safe_stop,
                joint_valid: JointArray(valid),
                trunk_tilt: None,
                zmp: Zmp::default(),
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// (e) Adversarial inputs: no panic, no NaN, never outside the hard limits.
        #[test]
        fn adversarial_inputs_stay_finite_and_within_limits(
            inputs in proptest::collection::vec(wild_input(), 1..200)
        ) {
            let config = cfg();
            let mut g = MotionGenerator::new(&config).expect("valid");
            for input in inputs {
                let out = g.update(&config, &input);
                for (j, q) in out.joints.iter() {
                    prop_assert!(q.is_finite(), "{j:?} NaN for {input:?}");
                    prop_assert!(*q >= config.joint_limits.min[j] && *q <= config.joint_limits.max[j]);
                }
                prop_assert!((-PI..=PI).contains(&out.phase));
                prop_assert!((0.0..=1.0).contains(&out.gait_weight));
                prop_assert!(out.time_since_exchange.is_finite() && out.time_since_exchange >= 0.0);
                let a = out.amplitude;
                for v in [a.x, a.y, a.yaw] {
                    prop_assert!(v.is_finite() && v.abs() <= config.max_amplitude);
                }
            }
        }

        #[test]
        fn stateless_targets_are_safe_for_any_input(
            mu in wild_f32(3.0), x in wild_f32(3.0), y in wild_f32(3.0), z in wild_f32(3.0), w in wild_f32(3.0)
        ) {
            let config = cfg();
            let q = joint_targets(&config, mu, &Amplitude { x, y, yaw: z }, w);
            for (j, v) in q.iter() {
                prop_assert!(v.is_finite() && *v >= config.joint_limits.min[j] && *v <= config.joint_limits.max[j]);
            }
        }

        /// (c) Continuity for arbitrary step-time sequences (any T, incl. NaN/±∞/1e30),
        /// arbitrary |A| ≤ 1 command jumps and on/off toggling of the gait.
        #[test]
        fn per_tick_change_stays_below_the_derived_bound(
            inputs in proptest::collection::vec(
                (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, wild_f32(3.0), prop::bool::weighted(0.9)), 1..400)
        ) {
            let config = cfg();
            let bound = tick_bound(&config, 1.0, DT);
            let mut g = MotionGenerator::new(&config).expect("valid");
            let mut prev = joint_targets(&config, 0.0, &Amplitude::ZERO, 0.0);
            for (x, y, z, t, active) in inputs {
                let input = MotionInput {
                    amplitude: Amplitude { x, y, yaw: z },
                    step_time: t,
                    dt: DT,
                    gait_active: active,
                    safe_stop: false,
                    joint_valid: JointArray::splat(true),
                    trunk_tilt: None,
                    zmp: Zmp::default(),
                };
                let out = g.update(&config, &input);
                for ((j, q), p) in out.joints.iter().zip(prev.0.iter()) {
                    prop_assert!((q - p).abs() <= bound[j], "{j:?}: {} > {}", (q - p).abs(), bound[j]);
                }
                prev = out.joints;
            }
        }
    }
}
