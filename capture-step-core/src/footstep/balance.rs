//! Section 6.4: balance control (Eqs. 27–34, Figs. 9–10).
//!
//! Given the nominal exchange state s, the nominal step time Ť and the filtered,
//! latency-compensated CoM state c on support λ, BALANCECONTROL computes the ZMP offset
//! Z, the step time T, the achievable end-of-step state c', the footstep S' and the
//! swing amplitude A.

use super::config::{FootstepConfig, SagittalStepStrategy, ZmpBounds};
use super::lipm::{self, Arrival};
use super::reference::{NominalStep, ReferenceShape};
use crate::joints::Side;
use crate::math;
use crate::types::{Amplitude, AxisState, ComState, Command, StepTimeCase, Zmp};

/// Everything balance control needs besides the state.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct BalanceParams {
    /// The pendulum constant and reference-trajectory shape.
    pub(crate) shape: ReferenceShape,
    /// Bounds of the ZMP offset.
    pub(crate) zmp_bounds: ZmpBounds,
    /// c_x^max: the sagittal CoM distance from the support foot at which a step is due
    /// (Fig. 10b), m; applied symmetrically (±).
    pub(crate) sagittal_com_limit: f32,
    /// The step time used when the CoM tips over the support foot (Fig. 10d), s.
    pub(crate) tipping_step_time: f32,
    /// Upper bound T_max of the step time, s.
    pub(crate) max_step_time: f32,
    /// Largest sagittal distance between the feet, |F_x| ≤ this, m.
    pub(crate) max_sagittal_step: f32,
    /// Smallest lateral distance between the feet (no leg crossing), m.
    pub(crate) min_step_width: f32,
    /// Largest lateral distance between the feet, m.
    pub(crate) max_step_width: f32,
    /// How S'_x is chosen.
    pub(crate) sagittal_step: SagittalStepStrategy,
    /// The tipping guard of Eq. (27) ([`tipping_guarded_lateral_zmp`]) and its margin
    /// (m), or `None` for Eq. (27) as printed.
    pub(crate) tipping_guard_margin: Option<f32>,
    /// The horizon floor of Eqs. (27) and (29), s (see [`zmp_offset_to_reach`]).
    pub(crate) zmp_horizon_floor: f32,
}

/// Balance control's share of the configuration.
impl FootstepConfig {
    /// The parameters of balance control.
    pub(crate) fn balance_params(&self) -> BalanceParams {
        BalanceParams {
            shape: self.shape(),
            zmp_bounds: self.zmp_bounds,
            sagittal_com_limit: self.sagittal_com_limit,
            tipping_step_time: self.tipping_step_time,
            max_step_time: self.max_step_time,
            max_sagittal_step: self.max_sagittal_step,
            min_step_width: self.min_step_width,
            max_step_width: self.max_step_width,
            sagittal_step: self.sagittal_step,
            zmp_horizon_floor: self.zmp_horizon_floor,
            tipping_guard_margin: if self.lateral_tipping_guard {
                Some(self.tipping_guard_margin)
            } else {
                None
            },
        }
    }
}

/// A planar offset (m): the footstep S' relative to the end-of-step CoM, or a foot
/// location relative to the support foot.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Offset2 {
    /// Sagittal, m.
    pub x: f32,
    /// Lateral, m.
    pub y: f32,
}

/// The result of BALANCECONTROL.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BalanceOutput {
    /// Bounded ZMP offset Z (support frame), m.
    pub zmp: Zmp,
    /// Step time T ∈ [0, T_max]: time left until the next support exchange, s.
    pub step_time: f32,
    /// Which case of Eq. (28) chose T.
    pub step_time_case: StepTimeCase,
    /// c' = LIPMPREDICT(c, Z, T): the achievable end-of-step state (support frame).
    pub achievable: ComState,
    /// S': the next footstep relative to c' (after the step limits), m.
    pub footstep: Offset2,
    /// c' + S': the next footstep in the current support frame, m.
    pub footstep_location: Offset2,
    /// True if the step limits changed the footstep.
    pub footstep_limited: bool,
    /// The swing amplitude A.
    pub amplitude: Amplitude,
}

/// Eqs. (27) and (29): the ZMP offset (unbounded, m) that brings a pendulum from
/// (`position`, `velocity`) to the `target` position in `time` seconds:
/// (x·cosh(CT) + ẋ/C·sinh(CT) − target) / (cosh(CT) − 1).
///
/// The denominator is evaluated as 2·sinh²(CT/2) (no cancellation for small T).
///
/// **The horizon floor.** As T → 0 the denominator vanishes like C²T²/2: the offset
/// grows without bound in the direction of any error, however tiny, while its effect
/// on the end state vanishes. A 0.1 mm error 20 ms before the exchange asks for a
/// 10 cm ZMP, so a real robot's noise or a latency off by a millisecond pins the ZMP at
/// its bound at the end of every step (`docs/paper-notes.md`, N2 and N9). Below
/// `horizon_floor` (s) the offset therefore aims further: at the target trajectory
/// continued by the free pendulum (Z = 0) to `horizon_floor`, i.e. at
/// x(h − T, target) for h = `horizon_floor`. On the nominal orbit that is where the CoM
/// goes with Z = 0, so the nominal case still gives Z = 0 exactly, and the gain on a
/// position error is at most cosh(Ch)/(cosh(Ch) − 1). A NaN time gives 0. Finite for finite input,
/// never NaN.
pub fn zmp_offset_to_reach(
    pendulum_constant: f32,
    state: AxisState,
    target: AxisState,
    time: f32,
    horizon_floor: f32,
) -> f32 {
    if time.is_nan() {
        return 0.0;
    }
    let time = time.max(0.0);
    let (horizon, target_position) = if time >= horizon_floor {
        (time, target.position)
    } else {
        (
            horizon_floor,
            lipm::position_at(pendulum_constant, horizon_floor - time, target),
        )
    };
    let u = pendulum_constant * horizon;
    let half = math::sinh(0.5 * u);
    let denominator = (2.0 * half * half).max(1e-30);
    let numerator = state.position * math::cosh(u)
        + state.velocity / pendulum_constant * math::sinh(u)
        - target_position;
    let z = numerator / denominator;
    if z.is_finite() { z } else { 0.0 }
}

/// Eq. (27): lateral ZMP offset Z_y, bounded, that takes the CoM to s_y at Ť
/// (`nominal_exchange` is the lateral part of s: position and velocity).
pub(crate) fn lateral_zmp_offset(
    params: &BalanceParams,
    com: &ComState,
    nominal_exchange: AxisState,
    nominal_step_time: f32,
) -> f32 {
    let z = zmp_offset_to_reach(
        params.shape.pendulum_constant,
        com.lateral(),
        nominal_exchange,
        nominal_step_time,
        params.zmp_horizon_floor,
    );
    math::clamp(z, params.zmp_bounds.y_min, params.zmp_bounds.y_max)
}

/// Eq. (29): sagittal ZMP offset Z_x, bounded, that takes the CoM to s_x at T
/// (`nominal_exchange` is the sagittal part of s: position and velocity).
pub(crate) fn sagittal_zmp_offset(
    params: &BalanceParams,
    com: &ComState,
    nominal_exchange: AxisState,
    step_time: f32,
) -> f32 {
    let z = zmp_offset_to_reach(
        params.shape.sagittal_pendulum_constant,
        com.sagittal(),
        nominal_exchange,
        step_time,
        params.zmp_horizon_floor,
    );
    math::clamp(z, params.zmp_bounds.x_min, params.zmp_bounds.x_max)
}

/// Fig. 10d: true if the lateral CoM will tip over the support foot, i.e. the lateral
/// capture point (c_y − Z_y) + ċ_y/C lies on the far side of the pivot Z_y (λ·ξ ≤ 0).
///
/// For a CoM on its nominal side (λ(c_y − Z_y) > 0) this is the paper's condition,
/// positive orbital energy E(c_y − Z_y, ċ_y) > 0 (Eq. 18) while moving toward the
/// foot; it also covers a CoM that has already crossed.
pub fn tips_over_support_foot(
    pendulum_constant: f32,
    com: &ComState,
    lateral_zmp: f32,
    support: Side,
) -> bool {
    let capture_point = (com.y - lateral_zmp) + com.vy / pendulum_constant;
    let side = support.sign() * capture_point;
    side.is_nan() || side <= 0.0
}

/// The lateral ZMP that resists tipping most: the edge of the ZMP bounds on the far
/// side of the foot from the CoM (Z_y^min on the right foot, Z_y^max on the left).
pub fn tipping_resistant_lateral_zmp(bounds: &ZmpBounds, support: Side) -> f32 {
    match support {
        Side::Right => bounds.y_min,
        Side::Left => bounds.y_max,
    }
}

/// Guards Eq. (27) against tipping (the crate's reading of Fig. 10d with a bounded ZMP):
///
/// - the tipping test is made about the most resistant pivot
///   ([`tipping_resistant_lateral_zmp`]): the CoM tips only if even the foot's far edge
///   cannot keep the capture point on the CoM's side. Then that edge is used as Z_y;
/// - otherwise a Z_y from Eq. (27) that would itself tip the CoM over (it aims at the
///   nominal timing, not at balance) is limited so that the capture point stays at
///   least `margin` (m) on the CoM's side of it.
///
/// Returns the lateral ZMP and whether the CoM tips.
pub(crate) fn tipping_guarded_lateral_zmp(
    params: &BalanceParams,
    com: &ComState,
    lateral_zmp: f32,
    support: Side,
    margin: f32,
) -> (f32, bool) {
    let pendulum_constant = params.shape.pendulum_constant;
    let resistant = tipping_resistant_lateral_zmp(&params.zmp_bounds, support);
    if tips_over_support_foot(pendulum_constant, com, resistant, support) {
        return (resistant, true);
    }
    let lambda = support.sign();
    let capture_point = com.y + com.vy / pendulum_constant;
    // λ·(ξ − Z) ≥ margin  ⇔  λ·Z ≤ λ·ξ − margin.
    let limit = lambda * capture_point - margin;
    let z = if lambda * lateral_zmp > limit {
        lambda * limit
    } else {
        lateral_zmp
    };
    (
        math::clamp(z, params.zmp_bounds.y_min, params.zmp_bounds.y_max),
        false,
    )
}

/// The time (s) until the sagittal CoM distance next reaches ±c_x^max moving outward;
/// 0 if it is at or beyond the limit and moving outward; `None` if it never does.
pub fn time_to_sagittal_limit(pendulum_constant: f32, com: &ComState, limit: f32) -> Option<f32> {
    let state = com.sagittal();
    let mut best: Option<f32> = None;
    for bound in [limit, -limit] {
        let outside = bound * state.position >= bound * bound;
        let outward = bound * state.velocity >= 0.0;
        let t = if outside && outward {
            Some(0.0)
        } else {
            lipm::time_to_position(pendulum_constant, bound, state).time()
        };
        if let Some(t) = t {
            best = Some(best.map_or(t, |b: f32| b.min(t)));
        }
    }
    best
}

/// Eq. (28): the step time T and its case, as one explicit total order:
///
/// 1. **Tipping** (Fig. 10d) — [`tips_over_support_foot`]: T = `tipping_step_time`.
///    It wins over every other case: no step can catch a CoM crossing the support foot.
/// 2. Otherwise the lateral candidate:
///    a. **LateralExchange** (10a): T(s_y) = t_pos(s_y − Z_y, c_y − Z_y, ċ_y), the
///    latest future pass (Eq. 16), if it exists;
///    b. else **IrregularApex** (10c): t_vel(0, c_y − Z_y, ċ_y) (Eq. 17) if it is > 0;
///    c. else **Immediate** (10c): 0.
/// 3. **SagittalLimit** (10b) replaces the lateral candidate if it is strictly earlier
///    ([`time_to_sagittal_limit`], both ±c_x^max; 0 if already beyond and moving out).
/// 4. T is clamped to [0, T_max]; it is always finite.
pub(crate) fn step_time(
    params: &BalanceParams,
    com: &ComState,
    nominal_exchange_y: f32,
    lateral_zmp: f32,
    support: Side,
) -> (f32, StepTimeCase) {
    let pendulum_constant = params.shape.pendulum_constant;
    let bounded = |t: f32| math::clamp(t, 0.0, params.max_step_time);
    if tips_over_support_foot(pendulum_constant, com, lateral_zmp, support) {
        return (bounded(params.tipping_step_time), StepTimeCase::Tipping);
    }
    let relative = AxisState {
        position: com.y - lateral_zmp,
        velocity: com.vy,
    };
    let (lateral_time, lateral_case) = match lipm::time_to_position(
        pendulum_constant,
        nominal_exchange_y - lateral_zmp,
        relative,
    ) {
        Arrival::At(t) => (t, StepTimeCase::LateralExchange),
        Arrival::Never => match lipm::time_to_velocity(pendulum_constant, 0.0, relative) {
            Arrival::At(t) if t > 0.0 => (t, StepTimeCase::IrregularApex),
            _ => (0.0, StepTimeCase::Immediate),
        },
    };
    let (t, case) = match time_to_sagittal_limit(
        params.shape.sagittal_pendulum_constant,
        com,
        params.sagittal_com_limit,
    ) {
        Some(t_sag) if t_sag < lateral_time => (t_sag, StepTimeCase::SagittalLimit),
        _ => (lateral_time, lateral_case),
    };
    (bounded(t), case)
}

/// Eq. (30): the symmetric sagittal footstep S'_x = c'_x (m, relative to c').
pub fn symmetric_sagittal_step(achievable: &ComState) -> f32 {
    achievable.x
}

/// Extension of Eq. (30) ([`SagittalStepStrategy::NextStepDeadbeat`]): the S'_x (m,
/// relative to c') from which the CoM, starting at −S'_x from the new foot with
/// velocity ċ'_x and zero ZMP offset, reaches the next step's nominal exchange
/// location ξ_x after the next step's nominal duration Ť':
/// S'_x = ċ'_x·tanh(CŤ')/C − ξ_x/cosh(CŤ'). On the nominal orbit this equals c'_x.
pub fn deadbeat_sagittal_step(
    pendulum_constant: f32,
    achievable: &ComState,
    next_exchange_x: f32,
    next_step_duration: f32,
) -> f32 {
    let u = pendulum_constant * next_step_duration;
    achievable.vx * math::tanh(u) / pendulum_constant - next_exchange_x / math::cosh(u)
}

/// Eq. (31): the lateral footstep S'_y = λ·sqrt(ċ'_y²/C² + α²) (m, relative to c') that
/// puts the next lateral apex at distance α (E(S'_y, ċ'_y) = E(α, 0), Eq. 18).
///
/// Only ċ'_y² enters. If the CoM still moves back toward the old support foot at the
/// exchange (λċ'_y < 0), the step starts on the outbound half of that orbit: its apex
/// lies in the past, the orbit's energy is still the one of an apex at α, and Eq. (28)
/// will schedule the next exchange early. This is the crate's explicit handling of that
/// case (`docs/paper-notes.md`).
pub fn lateral_step(
    pendulum_constant: f32,
    lateral_apex_distance: f32,
    achievable: &ComState,
    support: Side,
) -> f32 {
    let v = achievable.vy / pendulum_constant;
    support.sign() * math::sqrt(v * v + lateral_apex_distance * lateral_apex_distance)
}

/// Eqs. (32)–(34), corrected (see `docs/paper-notes.md`): the swing amplitude for the
/// footstep S' (relative to c') under command V̌ on the support foot λ of `nominal`
/// (the step of [`reference_trajectory`](super::reference::reference_trajectory), whose
/// ξ_y enters):
/// - Eq. (32): A_x = S'_x/σ, the inverse of Eq. (22) (the printed (S'_x/2)·σ does not
///   return V̌_x in the nominal case); with `footstep.sagittal_footstep_gain` g_x set,
///   A_x = V̌_x + (S'_x − V̌_x·σ)/g_x (N16), the same on the nominal step;
/// - Eq. (33): A_y = V̌_y + λ·(λS'_y − |ξ_y|)/g_y, g_y = ω − δ as printed (or
///   `footstep.lateral_footstep_gain`, `docs/paper-notes.md` N16). On a leading step
///   this is the printed (S'_y − δ)/(ω − δ) with S'_y taken relative to the CoM (not
///   halved) and signed by λ; on a trailing step it extends it as the deviation from
///   the nominal step, so that the nominal case returns A_y = V̌_y on every step
///   whatever g_y;
/// - Eq. (34): A_ψ = V̌_ψ.
pub fn amplitude_from_footstep(
    shape: &ReferenceShape,
    command: &Command,
    nominal: &NominalStep,
    footstep: &Offset2,
) -> Amplitude {
    let lambda = nominal.support.sign();
    let nominal = math::abs(nominal.exchange_state.y);
    let x = if shape.sagittal_footstep_gain == 0.0 {
        footstep.x / shape.sagittal_exchange
    } else {
        command.x
            + (footstep.x - command.x * shape.sagittal_exchange) / shape.sagittal_footstep_gain
    };
    Amplitude {
        x,
        y: command.y + lambda * (lambda * footstep.y - nominal) / shape.lateral_footstep_gain,
        yaw: command.yaw,
    }
}

/// The inverse of [`amplitude_from_footstep`]: the footstep S' (relative to the CoM at
/// the exchange) that a motion generator realises for amplitude A under command V̌ on
/// the support foot of `nominal`. Used by the pendulum world and by the open-loop gait
/// (A = V̌ gives the nominal step).
pub fn footstep_from_amplitude(
    shape: &ReferenceShape,
    command: &Command,
    nominal: &NominalStep,
    amplitude: &Amplitude,
) -> Offset2 {
    let lambda = nominal.support.sign();
    let nominal = math::abs(nominal.exchange_state.y);
    let x = if shape.sagittal_footstep_gain == 0.0 {
        amplitude.x * shape.sagittal_exchange
    } else {
        command.x * shape.sagittal_exchange
            + (amplitude.x - command.x) * shape.sagittal_footstep_gain
    };
    Offset2 {
        x,
        y: lambda * (nominal + lambda * (amplitude.y - command.y) * shape.lateral_footstep_gain),
    }
}

/// Applies the step limits to a footstep location F (relative to the support foot):
/// |F_x| ≤ max step, λF_y ∈ [min width, max width]. NaN maps into the limits.
pub(crate) fn limit_footstep_location(
    params: &BalanceParams,
    location: Offset2,
    support: Side,
) -> Offset2 {
    let lambda = support.sign();
    Offset2 {
        x: math::clamp(
            location.x,
            -params.max_sagittal_step,
            params.max_sagittal_step,
        ),
        y: lambda
            * math::clamp(
                lambda * location.y,
                params.min_step_width,
                params.max_step_width,
            ),
    }
}

/// The reach of the swing leg: the footstep relative to the CoM, S', is limited to
/// |S'_x| ≤ max sagittal step and λS'_y ∈ [0, max step width] (the foot never lands on
/// the far side of the CoM). This bounds the amplitude whatever the CoM state:
/// |A_x| ≤ max step/σ (1 + (max step + σ)/g_x with g_x set), |A_y| ≤ 1 + max width/g_y
/// (g_y = ω − δ unless set). NaN maps into the limits.
pub(crate) fn limit_footstep_reach(
    params: &BalanceParams,
    footstep: Offset2,
    support: Side,
) -> Offset2 {
    let lambda = support.sign();
    Offset2 {
        x: math::clamp(
            footstep.x,
            -params.max_sagittal_step,
            params.max_sagittal_step,
        ),
        y: lambda * math::clamp(lambda * footstep.y, 0.0, params.max_step_width),
    }
}

/// BALANCECONTROL(s, c, λ) of Algorithm 6.1: Eqs. (27)–(34) in order.
///
/// `nominal` is the nominal step on the support foot λ (its exchange state is s),
/// `nominal_step_time` is Ť (s), `com` the filtered and latency-compensated CoM state
/// on λ.
pub(crate) fn balance_control(
    params: &BalanceParams,
    command: &Command,
    nominal: &NominalStep,
    nominal_step_time: f32,
    com: &ComState,
) -> BalanceOutput {
    let pendulum_constant = params.shape.pendulum_constant;
    let support = nominal.support;
    let nominal_exchange = &nominal.exchange_state;
    let zmp_y = lateral_zmp_offset(params, com, nominal_exchange.lateral(), nominal_step_time);
    let zmp_y = match params.tipping_guard_margin {
        Some(margin) => tipping_guarded_lateral_zmp(params, com, zmp_y, support, margin).0,
        None => zmp_y,
    };
    let (t, case) = step_time(params, com, nominal_exchange.y, zmp_y, support);
    let zmp = Zmp {
        x: sagittal_zmp_offset(params, com, nominal_exchange.sagittal(), t),
        y: zmp_y,
    };
    let achievable = lipm::predict(params.shape.constants(), com, &zmp, t);
    let sagittal = match params.sagittal_step {
        SagittalStepStrategy::Symmetric => symmetric_sagittal_step(&achievable),
        SagittalStepStrategy::NextStepDeadbeat => {
            // The next step (on the other foot) has the same ξ_x and the same nominal
            // duration as this one.
            deadbeat_sagittal_step(
                params.shape.sagittal_pendulum_constant,
                &achievable,
                nominal_exchange.x,
                nominal.step_duration,
            )
        }
    };
    let lateral = lateral_step(
        pendulum_constant,
        params.shape.lateral_apex_distance,
        &achievable,
        support,
    );
    let wanted = Offset2 {
        x: achievable.x + sagittal,
        y: achievable.y + lateral,
    };
    let location = limit_footstep_location(params, wanted, support);
    let footstep = limit_footstep_reach(
        params,
        Offset2 {
            x: location.x - achievable.x,
            y: location.y - achievable.y,
        },
        support,
    );
    let location = Offset2 {
        x: achievable.x + footstep.x,
        y: achievable.y + footstep.y,
    };
    let location = if location.x.is_finite() && location.y.is_finite() {
        location
    } else {
        footstep
    };
    let limited = location != wanted;
    BalanceOutput {
        zmp,
        step_time: t,
        step_time_case: case,
        achievable,
        footstep,
        footstep_location: location,
        footstep_limited: limited,
        amplitude: amplitude_from_footstep(&params.shape, command, nominal, &footstep),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::footstep::FootstepConfig;
    use crate::footstep::reference;
    use proptest::prelude::*;

    fn params() -> BalanceParams {
        FootstepConfig::default().balance_params()
    }

    fn pendulum_constant() -> f32 {
        params().shape.pendulum_constant
    }

    proptest! {
        #[test]
        fn eq27_and_eq29_satisfy_their_defining_equation(
            x in -0.3f32..0.3, v in -0.8f32..0.8, target in -0.3f32..0.3, t in 0.05f32..1.0,
        ) {
            // s = x(T, c − Z, ċ) + Z (Eq. 14 with the pivot at Z), for the unbounded Z.
            let state = AxisState { position: x, velocity: v };
            let z = zmp_offset_to_reach(pendulum_constant(), state, AxisState { position: target, velocity: 0.0 }, t, 0.01);
            prop_assume!(z.abs() < 2.0);
            let reached = lipm::position_at(pendulum_constant(), t, AxisState { position: x - z, velocity: v }) + z;
            prop_assert!((reached - target).abs() < 2e-4 * (1.0 + z.abs()), "{reached} vs {target} (Z = {z})");
        }

        #[test]
        fn bounded_offsets_stay_in_bounds(x in -1.0f32..1.0, v in -3.0f32..3.0, s in -0.3f32..0.3, t in 0.0f32..2.0) {
            let p = params();
            let com = ComState { x, vx: v, y: x, vy: v };
            let target = AxisState { position: s, velocity: v };
            let zy = lateral_zmp_offset(&p, &com, target, t);
            let zx = sagittal_zmp_offset(&p, &com, target, t);
            prop_assert!(zy >= p.zmp_bounds.y_min && zy <= p.zmp_bounds.y_max);
            prop_assert!(zx >= p.zmp_bounds.x_min && zx <= p.zmp_bounds.x_max);
        }

        #[test]
        fn eq31_puts_the_next_lateral_apex_at_alpha(vy in -1.0f32..1.0, y in 0.15f32..0.3) {
            let p = params();
            let achievable = ComState { x: 0.0, vx: 0.0, y, vy };
            for support in [Side::Left, Side::Right] {
                let s = lateral_step(pendulum_constant(), p.shape.lateral_apex_distance, &achievable, support);
                // After the exchange the CoM is at −S'_y from the new foot with velocity ċ'_y:
                // its orbital energy equals that of the apex (α, 0) (Eq. 18).
                let after = AxisState { position: -s, velocity: vy };
                let e = lipm::orbital_energy(pendulum_constant(), after);
                let e_apex = lipm::orbital_energy(pendulum_constant(), AxisState { position: p.shape.lateral_apex_distance, velocity: 0.0 });
                prop_assert!((e - e_apex).abs() < 1e-5);
                prop_assert!(s * support.sign() > 0.0, "the foot goes to the CoM's side");
                // Moving away from the old foot (towards the new one): the apex comes, at α.
                if vy * support.sign() > 0.01 {
                    let t_apex = lipm::time_to_velocity(pendulum_constant(), 0.0, after).time().unwrap();
                    let apex = lipm::position_at(pendulum_constant(), t_apex, after);
                    prop_assert!((apex.abs() - p.shape.lateral_apex_distance).abs() < 1e-4);
                }
            }
        }

        #[test]
        fn amplitude_and_footstep_are_inverse(ax in -2.0f32..2.0, ay in -2.0f32..2.0, vx in -1.0f32..1.0, vy in -1.0f32..1.0) {
            let shape = params().shape;
            let cmd = Command::new(vx, vy, 0.3);
            for support in [Side::Left, Side::Right] {
                let a = Amplitude { x: ax, y: ay, yaw: 0.3 };
                let nominal = reference::reference_trajectory(&shape, &cmd, support);
                let f = footstep_from_amplitude(&shape, &cmd, &nominal, &a);
                let back = amplitude_from_footstep(&shape, &cmd, &nominal, &f);
                prop_assert!((back.x - ax).abs() < 1e-4 && (back.y - ay).abs() < 1e-4 && back.yaw == 0.3);
            }
        }
    }

    #[test]
    fn eqs_32_to_34_return_the_command_on_the_nominal_step() {
        let shape = params().shape;
        for &(vx, vy, vyaw) in &[
            (1.0f32, 1.0f32, 0.5f32),
            (-0.5, 0.3, 0.0),
            (0.0, -1.0, -1.0),
            (0.2, 0.0, 0.0),
        ] {
            let cmd = Command::new(vx, vy, vyaw);
            for support in [Side::Left, Side::Right] {
                let nominal = reference::reference_trajectory(&shape, &cmd, support);
                let n = nominal.exchange_state;
                // Nominal: c' = s, S'_x = c'_x (Eq. 30), S'_y from Eq. 31.
                let footstep = Offset2 {
                    x: n.x,
                    y: lateral_step(
                        pendulum_constant(),
                        shape.lateral_apex_distance,
                        &n,
                        support,
                    ),
                };
                let a = amplitude_from_footstep(&shape, &cmd, &nominal, &footstep);
                assert!(
                    (a.x - vx).abs() < 1e-4 && (a.y - vy).abs() < 1e-4 && a.yaw == vyaw,
                    "{cmd:?} {support:?}: {a:?}"
                );
                // The deadbeat extension places the same nominal footstep.
                let next = reference::nominal_step_duration(&shape, &cmd);
                let deadbeat = deadbeat_sagittal_step(
                    pendulum_constant(),
                    &n,
                    shape.sagittal_exchange * vx,
                    next,
                );
                assert!((deadbeat - n.x).abs() < 1e-4, "{deadbeat} vs {}", n.x);
            }
        }
    }

    fn nominal_on_right(cmd: Command) -> (ComState, f32) {
        let shape = params().shape;
        let n = reference::reference_trajectory(&shape, &cmd, Side::Right);
        (n.exchange_state, n.step_duration)
    }

    #[test]
    fn eq28_case_a_lateral_exchange() {
        let (s, duration) = nominal_on_right(Command::default());
        // Half-way through the nominal step, on the orbit.
        let com = lipm::predict(
            lipm::PendulumConstants::uniform(pendulum_constant()),
            &s,
            &Zmp::default(),
            -0.5 * duration,
        );
        let (t, case) = step_time(&params(), &com, s.y, 0.0, Side::Right);
        assert_eq!(case, StepTimeCase::LateralExchange);
        assert!((t - 0.5 * duration).abs() < 1e-4);
    }

    #[test]
    fn eq28_case_b_sagittal_limit_first() {
        let (s, duration) = nominal_on_right(Command::default());
        let mut com = lipm::predict(
            lipm::PendulumConstants::uniform(pendulum_constant()),
            &s,
            &Zmp::default(),
            -0.5 * duration,
        );
        com.vx = 0.8; // racing forward: reaches c_x^max = 0.15 long before s_y
        let (t, case) = step_time(&params(), &com, s.y, 0.0, Side::Right);
        assert_eq!(case, StepTimeCase::SagittalLimit);
        let expected = lipm::time_to_position(pendulum_constant(), 0.15, com.sagittal())
            .time()
            .unwrap();
        assert!((t - expected).abs() < 1e-5);
        // Backward too (the symmetric −c_x^max), and "already beyond, moving out" is now.
        com.vx = -0.8;
        assert_eq!(
            step_time(&params(), &com, s.y, 0.0, Side::Right).1,
            StepTimeCase::SagittalLimit
        );
        com.x = 0.2;
        com.vx = 0.1;
        assert_eq!(
            step_time(&params(), &com, s.y, 0.0, Side::Right),
            (0.0, StepTimeCase::SagittalLimit)
        );
    }

    #[test]
    fn eq28_case_c_irregular_apex_and_immediate() {
        let p = params();
        // A CoM outside s_y, moving inward too slowly to reach it: it turns at an
        // irregular apex before s_y, which is never reached.
        let com = ComState {
            x: 0.0,
            vx: 0.0,
            y: 0.30,
            vy: -0.1,
        };
        let s_y = 0.1969;
        let (t, case) = step_time(&p, &com, s_y, 0.0, Side::Right);
        assert_eq!(case, StepTimeCase::IrregularApex);
        let apex = lipm::time_to_velocity(pendulum_constant(), 0.0, com.lateral())
            .time()
            .unwrap();
        assert!((t - apex).abs() < 1e-5 && t > 0.0);
        // Crossed s_y in the past, moving outward: step now.
        let com = ComState {
            x: 0.0,
            vx: 0.0,
            y: 0.30,
            vy: 0.2,
        };
        assert_eq!(
            step_time(&p, &com, s_y, 0.0, Side::Right),
            (0.0, StepTimeCase::Immediate)
        );
    }

    #[test]
    fn eq28_case_d_tipping_wins() {
        let p = params();
        // On the right foot, CoM left of it but rushing right: it will cross the foot.
        let com = ComState {
            x: 0.0,
            vx: 0.8,
            y: 0.05,
            vy: -0.6,
        };
        let (t, case) = step_time(&p, &com, 0.1969, 0.0, Side::Right);
        assert_eq!(case, StepTimeCase::Tipping);
        assert_eq!(t, p.tipping_step_time);
        // The paper's condition: positive orbital energy while moving toward the foot.
        assert!(lipm::orbital_energy(pendulum_constant(), com.lateral()) > 0.0);
        // Mirror on the left foot.
        let mirrored = ComState {
            y: -com.y,
            vy: -com.vy,
            ..com
        };
        assert_eq!(
            step_time(&p, &mirrored, -0.1969, 0.0, Side::Left).1,
            StepTimeCase::Tipping
        );
    }

    #[test]
    fn tipping_guard_tests_about_the_far_edge_and_limits_a_tipping_zmp() {
        let p = params();
        let margin = 0.01;
        // Capture point 0.01 m left of the right foot's centre: the centre pivot holds
        // (barely), a ZMP at +0.03 would tip it, the guard limits Z_y to ξ − margin = 0.
        let com = ComState {
            x: 0.0,
            vx: 0.0,
            y: 0.2,
            vy: -0.19 * pendulum_constant(),
        };
        let xi = com.y + com.vy / pendulum_constant();
        assert!((xi - 0.01).abs() < 1e-5);
        assert!(tips_over_support_foot(
            pendulum_constant(),
            &com,
            0.03,
            Side::Right
        ));
        let (z, tipping) = tipping_guarded_lateral_zmp(&p, &com, 0.03, Side::Right, margin);
        assert!(!tipping && (z - (xi - margin)).abs() < 1e-6);
        assert!(!tips_over_support_foot(
            pendulum_constant(),
            &com,
            z,
            Side::Right
        ));
        // A safe Z_y is left alone.
        assert_eq!(
            tipping_guarded_lateral_zmp(&p, &com, -0.02, Side::Right, margin),
            (-0.02, false)
        );
        // Beyond even the far edge (Z_y^min = −0.03): tipping, and the edge is used.
        let com = ComState {
            vy: -0.25 * pendulum_constant(),
            ..com
        };
        assert_eq!(
            tipping_guarded_lateral_zmp(&p, &com, 0.0, Side::Right, margin),
            (p.zmp_bounds.y_min, true)
        );
    }

    #[test]
    fn zero_time_limit_of_eqs_27_and_29_is_defined_and_bounded() {
        let p = params();
        let pendulum_constant = pendulum_constant();
        // On a free pendulum trajectory the offset is zero whatever the time left: the
        // target trajectory continued to the horizon floor is where the CoM goes.
        let start = AxisState {
            position: 0.05,
            velocity: 0.3,
        };
        for t in [0.0f32, 1e-9, 1e-4, 0.009, 0.05, 0.099, 0.2, 0.5] {
            let target = lipm::predict_axis(pendulum_constant, t, start);
            let z = zmp_offset_to_reach(pendulum_constant, start, target, t, p.zmp_horizon_floor);
            assert!(z.abs() < 1e-4, "t = {t}: Z = {z}");
        }
        // An error of 1 mm asks for at most 1 mm·cosh(Ch)/(cosh(Ch) − 1) (h = horizon
        // floor) as the time left goes to zero, instead of growing without bound.
        let ch = libm::coshf(pendulum_constant * p.zmp_horizon_floor);
        let gain_bound = ch / (ch - 1.0);
        for t in [0.0f32, 1e-6, 0.001, 0.01, 0.05, 0.0999] {
            let target = lipm::predict_axis(pendulum_constant, t, start);
            let off = AxisState {
                position: target.position + 0.001,
                ..target
            };
            let z = zmp_offset_to_reach(pendulum_constant, start, off, t, p.zmp_horizon_floor);
            assert!(
                z.is_finite() && z.abs() <= 0.001 * gain_bound * 1.01,
                "t = {t}: Z = {z}"
            );
        }
        // Bounded offsets stay within the ZMP bounds at T = 0.
        let com = ComState {
            x: 0.05,
            vx: 0.3,
            y: 0.19,
            vy: 0.1,
        };
        let z = sagittal_zmp_offset(
            &p,
            &com,
            AxisState {
                position: 0.0653,
                velocity: 0.2,
            },
            0.0,
        );
        assert!(z.is_finite() && z.abs() <= p.zmp_bounds.x_max);
        assert_eq!(
            sagittal_zmp_offset(
                &p,
                &com,
                AxisState {
                    position: 0.0653,
                    velocity: 0.2
                },
                f32::NAN
            ),
            0.0
        );
    }

    #[test]
    fn footstep_limits_hold() {
        let p = params();
        let far = Offset2 { x: 1.0, y: -1.0 };
        let l = limit_footstep_location(&p, far, Side::Right);
        assert_eq!(
            l,
            Offset2 {
                x: p.max_sagittal_step,
                y: p.min_step_width
            }
        );
        let l = limit_footstep_location(
            &p,
            Offset2 {
                x: f32::NAN,
                y: f32::NAN,
            },
            Side::Left,
        );
        assert!(l.x.is_finite() && l.y <= -p.min_step_width && l.y >= -p.max_step_width);
    }
}
