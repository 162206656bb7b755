//! Section 6.2: the reference trajectory (Eqs. 21–23) and the nominal step time.

use crate::joints::Side;
use crate::math;
use crate::types::{ComState, Command};

/// The pendulum and reference-trajectory parameters (Fig. 7), SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ReferenceShape {
    /// C, 1/s: the lateral axis's (the nominal step time, Eq. 23's lateral part).
    pub pendulum_constant: f32,
    /// C_x, 1/s: the sagittal axis's (Eq. 23's sagittal velocity).
    pub sagittal_pendulum_constant: f32,
    /// α, lateral apex distance, m.
    pub lateral_apex_distance: f32,
    /// δ, minimal lateral support-exchange distance, m.
    pub min_lateral_exchange: f32,
    /// ω, maximal lateral support-exchange distance, m.
    pub max_lateral_exchange: f32,
    /// σ, sagittal support-exchange displacement at V̌_x = 1, m.
    pub sagittal_exchange: f32,
    /// g_y, lateral footstep per unit of lateral amplitude (the divisor of Eq. 33), m:
    /// `footstep.lateral_footstep_gain`, or ω − δ where that is 0 (the paper).
    pub lateral_footstep_gain: f32,
    /// g_x, sagittal footstep per unit of sagittal amplitude (the divisor of Eq. 32),
    /// m: `footstep.sagittal_footstep_gain`; 0 for the printed A_x = S'_x/σ.
    pub sagittal_footstep_gain: f32,
}

impl ReferenceShape {
    /// The pendulum constants of both axes.
    pub fn constants(&self) -> crate::footstep::lipm::PendulumConstants {
        crate::footstep::lipm::PendulumConstants {
            sagittal: self.sagittal_pendulum_constant,
            lateral: self.pendulum_constant,
        }
    }
}

/// Eq. (21): the nominal lateral support-exchange location ξ_y (m, support frame) for the
/// lateral command `command_y` while standing on `support`.
///
/// The leading step (the support sign equals sgn V̌_y) exchanges between δ and ω;
/// the trailing step (and walking in place) at δ.
pub fn lateral_support_exchange_location(
    shape: &ReferenceShape,
    command_y: f32,
    support: Side,
) -> f32 {
    let lambda = support.sign();
    let leading = command_y != 0.0 && (command_y > 0.0) == (lambda > 0.0);
    let delta = shape.min_lateral_exchange;
    if leading {
        lambda * (delta + math::abs(command_y) * (shape.max_lateral_exchange - delta))
    } else {
        lambda * delta
    }
}

/// Eq. (22): the nominal sagittal support-exchange location ξ_x = V̌_x·σ (m).
pub fn sagittal_support_exchange_location(shape: &ReferenceShape, command_x: f32) -> f32 {
    command_x * shape.sagittal_exchange
}

/// τ of Eq. (23): the time (s) the CoM needs from the lateral apex α to the lateral
/// distance |ξ_y|, i.e. t_pos(ξ_y, λα, 0) of Eq. (16) in closed form, acosh(|ξ_y|/α)/C.
pub fn time_from_apex(shape: &ReferenceShape, lateral_exchange: f32) -> f32 {
    let ratio = math::abs(lateral_exchange) / shape.lateral_apex_distance;
    // ratio ≥ δ/α > 1 for a validated shape; guard anyway so the result is never NaN.
    math::acosh(ratio.max(1.0)) / shape.pendulum_constant
}

/// The nominal duration Ť (s) of a whole step: from the previous exchange
/// distance |ξ_y(V̌, −λ)| in through the apex and out to |ξ_y(V̌, λ)|, τ_prev + τ
/// (Eqs. 21 and 23; [`NominalGait::step_duration`]).
///
/// Equals the paper's Ť = 2τ when walking in place or straight; differs when walking
/// sideways, where the leading and trailing steps exchange at different distances
/// (see `docs/paper-notes.md`, "Nominal step time"). A step on either foot passes both
/// exchange distances once, so the duration is the same on either foot.
pub fn nominal_step_duration(shape: &ReferenceShape, command: &Command) -> f32 {
    NominalGait::new(shape, command).step_duration
}

/// The nominal gait of one command V̌ on both feet (Eqs. 21–23): what footstep control
/// derives from the command once per control period and passes down, so that no stage
/// recomputes ξ_y or τ.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct NominalGait {
    /// ξ_x = V̌_x·σ (Eq. 22), m: the sagittal exchange location, the same on either foot.
    pub sagittal_exchange: f32,
    /// ξ_y while the left foot supports (Eq. 21), m, support frame (negative).
    pub lateral_exchange_left: f32,
    /// ξ_y while the right foot supports (Eq. 21), m, support frame (positive).
    pub lateral_exchange_right: f32,
    /// τ(ξ_y) on the left foot (Eq. 23), s.
    pub time_from_apex_left: f32,
    /// τ(ξ_y) on the right foot (Eq. 23), s.
    pub time_from_apex_right: f32,
    /// Ť at the start of a step, τ_prev + τ = τ_left + τ_right, s: the same on either
    /// foot.
    pub step_duration: f32,
}

impl NominalGait {
    /// Eqs. (21)–(23) for command V̌ on both feet: two ξ_y, two τ (one `acosh` each).
    pub fn new(shape: &ReferenceShape, command: &Command) -> NominalGait {
        let lateral_exchange_left = lateral_support_exchange_location(shape, command.y, Side::Left);
        let lateral_exchange_right =
            lateral_support_exchange_location(shape, command.y, Side::Right);
        let time_from_apex_left = time_from_apex(shape, lateral_exchange_left);
        let time_from_apex_right = time_from_apex(shape, lateral_exchange_right);
        NominalGait {
            sagittal_exchange: sagittal_support_exchange_location(shape, command.x),
            lateral_exchange_left,
            lateral_exchange_right,
            time_from_apex_left,
            time_from_apex_right,
            step_duration: time_from_apex_left + time_from_apex_right,
        }
    }

    /// ξ_y (Eq. 21, m, support frame) while `support` supports.
    pub fn lateral_exchange(&self, support: Side) -> f32 {
        match support {
            Side::Left => self.lateral_exchange_left,
            Side::Right => self.lateral_exchange_right,
        }
    }

    /// τ (Eq. 23, s) of a step on `support`.
    pub fn time_from_apex(&self, support: Side) -> f32 {
        match support {
            Side::Left => self.time_from_apex_left,
            Side::Right => self.time_from_apex_right,
        }
    }

    /// Eq. (23): the nominal support-exchange state s on `support` (REFERENCETRAJECTORY
    /// of Algorithm 6.1); see [`reference_trajectory`].
    pub fn step(&self, shape: &ReferenceShape, support: Side) -> NominalStep {
        let pendulum_constant = shape.pendulum_constant;
        let xi_x = self.sagittal_exchange;
        let xi_y = self.lateral_exchange(support);
        let step_duration = self.step_duration;
        let half = 0.5 * shape.sagittal_pendulum_constant * step_duration;
        // coth(half) with half ≥ C·τ_δ > 0 for a validated shape.
        let coth = math::cosh(half) / math::sinh(half).max(1e-6);
        let alpha = shape.lateral_apex_distance;
        let lateral_speed = pendulum_constant * math::sqrt((xi_y * xi_y - alpha * alpha).max(0.0));
        NominalStep {
            exchange_state: ComState {
                x: xi_x,
                vx: shape.sagittal_pendulum_constant * xi_x * coth,
                y: xi_y,
                vy: support.sign() * lateral_speed,
            },
            time_from_apex: self.time_from_apex(support),
            step_duration,
            support,
        }
    }
}

/// The nominal end-of-step state s and the nominal step duration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct NominalStep {
    /// s = (s_x, ṡ_x, s_y, ṡ_y): the CoM state at the nominal support exchange,
    /// support-foot frame (m, m/s).
    pub exchange_state: ComState,
    /// τ: time from the lateral apex to the exchange, s.
    pub time_from_apex: f32,
    /// Ť at the start of the step: τ_prev + τ, s.
    pub step_duration: f32,
    /// λ: the support foot the step is on.
    pub support: Side,
}

/// Eq. (23): the nominal support-exchange state s for command V̌ on `support`
/// (REFERENCETRAJECTORY of Algorithm 6.1).
///
/// ṡ_x is the *end-of-step* velocity of the symmetric sagittal step of duration Ť,
/// C·ξ_x·coth(C·Ť/2); the paper prints C·ξ_x·csch(Cτ), the mid-stance velocity
/// (see `docs/paper-notes.md`). Balance control does not use ṡ_x. Footstep control
/// computes the [`NominalGait`] once per period and takes the step from it.
pub fn reference_trajectory(
    shape: &ReferenceShape,
    command: &Command,
    support: Side,
) -> NominalStep {
    NominalGait::new(shape, command).step(shape, support)
}

/// The nominal step time Ť: set to the nominal step duration at each support exchange
/// and decremented by the control period in every tick (Section 6.2), floored at 0.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct NominalStepTimer {
    /// Ť, the nominal time left in the current step, s.
    pub(crate) remaining: f32,
}

impl NominalStepTimer {
    /// Restarts the timer at a support exchange.
    pub(crate) fn restart(&mut self, step_duration: f32) {
        self.remaining = step_duration.max(0.0);
    }

    /// Decrements Ť by one control period `dt` (s), never below 0.
    pub(crate) fn decrement(&mut self, dt: f32) {
        self.remaining = (self.remaining - dt).max(0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::super::lipm;
    use super::*;
    use crate::types::AxisState;

    fn shape() -> ReferenceShape {
        ReferenceShape {
            pendulum_constant: 1.995,
            sagittal_pendulum_constant: 1.995,
            lateral_apex_distance: 0.1746,
            min_lateral_exchange: 0.1969,
            max_lateral_exchange: 0.225,
            sagittal_exchange: 0.0653,
            lateral_footstep_gain: 0.225 - 0.1969,
            sagittal_footstep_gain: 0.0,
        }
    }

    #[test]
    fn leading_and_trailing_exchange_locations() {
        let s = shape();
        // Walking left (V̌_y > 0): the right foot (λ = +1) is support on the leading step.
        assert!((lateral_support_exchange_location(&s, 1.0, Side::Right) - 0.225).abs() < 1e-6);
        assert!((lateral_support_exchange_location(&s, 1.0, Side::Left) + 0.1969).abs() < 1e-6);
        assert!(
            (lateral_support_exchange_location(&s, -0.5, Side::Left) + (0.1969 + 0.5 * 0.0281))
                .abs()
                < 1e-6
        );
        assert!((lateral_support_exchange_location(&s, 0.0, Side::Right) - 0.1969).abs() < 1e-6);
        assert!((sagittal_support_exchange_location(&s, -0.5) + 0.5 * 0.0653).abs() < 1e-7);
    }

    #[test]
    fn nominal_state_lies_on_the_apex_orbit() {
        let s = shape();
        for &vy in &[-1.0f32, -0.3, 0.0, 0.4, 1.0] {
            for side in [Side::Left, Side::Right] {
                let cmd = Command::new(0.5, vy, 0.0);
                let n = reference_trajectory(&s, &cmd, side);
                let st = n.exchange_state;
                // Lateral: the energy of s equals that of the apex state (α, 0).
                let e = lipm::orbital_energy(
                    1.995,
                    AxisState {
                        position: st.y,
                        velocity: st.vy,
                    },
                );
                let e_apex = lipm::orbital_energy(
                    1.995,
                    AxisState {
                        position: 0.1746,
                        velocity: 0.0,
                    },
                );
                assert!((e - e_apex).abs() < 1e-6);
                // Moving outward (away from the support foot) at the exchange.
                assert!(st.vy * side.sign() >= 0.0 && st.y * side.sign() > 0.0);
                // τ takes the apex state to s.
                let p = lipm::predict_axis(
                    1.995,
                    n.time_from_apex,
                    AxisState {
                        position: side.sign() * 0.1746,
                        velocity: 0.0,
                    },
                );
                assert!((p.position - st.y).abs() < 1e-5 && (p.velocity - st.vy).abs() < 1e-4);
                // Sagittal: the symmetric step from −ξ_x ends at ξ_x with ṡ_x after Ť.
                let q = lipm::predict_axis(
                    1.995,
                    n.step_duration,
                    AxisState {
                        position: -st.x,
                        velocity: st.vx,
                    },
                );
                assert!((q.position - st.x).abs() < 1e-5 && (q.velocity - st.vx).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn nominal_step_duration_matches_the_lateral_pendulum() {
        let s = shape();
        for &vy in &[-1.0f32, -0.5, 0.0, 0.5, 1.0] {
            for side in [Side::Left, Side::Right] {
                let cmd = Command::new(0.0, vy, 0.0);
                let t = nominal_step_duration(&s, &cmd);
                // Start: the CoM at the previous exchange distance, moving inward.
                let prev = lateral_support_exchange_location(&s, vy, side.other()).abs();
                let v0 = -side.sign() * 1.995 * math::sqrt(prev * prev - 0.1746f32 * 0.1746);
                let start = AxisState {
                    position: side.sign() * prev,
                    velocity: v0,
                };
                let target = lateral_support_exchange_location(&s, vy, side);
                let t_pos = lipm::time_to_position(1.995, target, start).time().unwrap();
                assert!((t - t_pos).abs() < 2e-4, "vy={vy} {t} vs {t_pos}");
            }
        }
        // In place: Ť = 2τ = 0.50 s for the reference robot.
        let t0 = nominal_step_duration(&s, &Command::default());
        assert!((t0 - 0.5).abs() < 0.005);
    }

    #[test]
    fn timer_counts_down_and_floors() {
        let mut t = NominalStepTimer::default();
        t.restart(0.025);
        t.decrement(0.01);
        assert!((t.remaining - 0.015).abs() < 1e-7);
        t.decrement(0.01);
        t.decrement(0.01);
        assert_eq!(t.remaining, 0.0);
    }

    #[test]
    fn command_sanitizing() {
        let command = Command::new(f32::NAN, 3.0, -f32::INFINITY).sanitized();
        assert_eq!(command, Command::new(0.0, 1.0, -1.0));
    }
}
