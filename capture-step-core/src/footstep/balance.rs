//! Section 6.4: balance control (Eqs. 27–34, Figs. 9–10).
//!
//! Given the nominal exchange state s, the nominal step time Ť and the filtered,
//! latency-compensated CoM state c on support λ, BALANCECONTROL computes the ZMP offset
//! Z, the step time T, the achievable end-of-step state c', the footstep S' and the
//! swing amplitude A.

use super::lipm::{self, Arrival, AxisState, ComState, Zmp};
use super::reference::{self, Command, ReferenceShape};
use crate::joints::Side;
use crate::math;

/// The rectangle the ZMP offset is bounded to (support-foot frame, m).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ZmpBounds {
    /// Z_x^min, m (≤ 0).
    pub x_min: f32,
    /// Z_x^max, m (≥ 0).
    pub x_max: f32,
    /// Z_y^min, m (≤ 0).
    pub y_min: f32,
    /// Z_y^max, m (≥ 0).
    pub y_max: f32,
}

/// How the sagittal footstep is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SagittalStepStrategy {
    /// Eq. (30) as printed: S'_x = c'_x, the step-symmetry assumption. The default.
    Symmetric,
    /// Extension (off by default, see `docs/paper-notes.md`): place the foot so that the
    /// *next* step, with zero ZMP offset, ends at the nominal exchange location after
    /// the nominal step duration. Identical to `Symmetric` on the nominal orbit; after
    /// a push it removes the excess sagittal momentum in one step instead of leaving it
    /// to the bounded ZMP.
    NextStepDeadbeat,
}

/// Everything balance control needs besides the state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BalanceParams {
    /// The pendulum constant and reference-trajectory shape.
    pub shape: ReferenceShape,
    /// Bounds of the ZMP offset.
    pub zmp_bounds: ZmpBounds,
    /// c_x^max: the sagittal CoM distance from the support foot at which a step is due
    /// (Fig. 10b), m; applied symmetrically (±).
    pub sagittal_com_limit: f32,
    /// The step time used when the CoM tips over the support foot (Fig. 10d), s.
    pub tipping_step_time: f32,
    /// Upper bound T_max of the step time, s.
    pub max_step_time: f32,
    /// Largest sagittal distance between the feet, |F_x| ≤ this, m.
    pub max_sagittal_step: f32,
    /// Smallest lateral distance between the feet (no leg crossing), m.
    pub min_step_width: f32,
    /// Largest lateral distance between the feet, m.
    pub max_step_width: f32,
    /// How S'_x is chosen.
    pub sagittal_step: SagittalStepStrategy,
    /// Below this time left (s; the control period) Eqs. (27) and (29) give zero.
    pub min_zmp_horizon: f32,
}

/// The cases of Eq. (28) / Fig. 10, in the crate's total order (see [`step_time`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum StepTimeCase {
    /// Fig. 10a: T = T(s_y), the CoM reaches the lateral exchange location.
    #[default]
    LateralExchange,
    /// Fig. 10b: the sagittal limit ±c_x^max is reached first.
    SagittalLimit,
    /// Fig. 10c: s_y is never reached; step at the irregular lateral apex.
    IrregularApex,
    /// Fig. 10c: s_y is never reached and no apex lies ahead; step now (T = 0).
    Immediate,
    /// Fig. 10d: the CoM tips over the support foot; slow the stepping down.
    Tipping,
}

/// The swing amplitude A = (A_x, A_y, A_ψ) handed to the motion generator: sagittal,
/// lateral and rotational step, in units of the command (1 = the nominal full step).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Amplitude {
    /// A_x, sagittal (drives leg pitch), 1.
    pub x: f32,
    /// A_y, lateral (drives leg roll), 1.
    pub y: f32,
    /// A_ψ, rotational (drives leg yaw), 1.
    pub yaw: f32,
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
/// (`position`, `velocity`) to `target` in `time` seconds:
/// (x·cosh(CT) + ẋ/C·sinh(CT) − target) / (cosh(CT) − 1).
///
/// The denominator is evaluated as 2·sinh²(CT/2) (no cancellation for small T).
///
/// **The T → 0 limit.** As T → 0 the denominator vanishes like C²T²/2 and the offset
/// grows without bound in the direction of any position error, however tiny, while
/// its effect on the end state vanishes: the ZMP has no time left to act. Within the
/// last `min_time` seconds (one control period ρ in the controller) the offset is
/// therefore **zero**. (Flooring T at ρ instead would be wrong: on the nominal orbit
/// with less than ρ left the CoM would be asked to reach s later than it does, and the
/// ZMP would saturate.) A bang-bang ZMP in the last instants of each step otherwise
/// injects velocity errors that the sagittal loop does not damp (`docs/paper-notes.md`).
/// Finite for finite input, never NaN.
pub fn zmp_offset_to_reach(pendulum_constant: f32, state: AxisState, target: f32, time: f32, min_time: f32) -> f32 {
    if !(time >= min_time) {
        return 0.0;
    }
    let u = pendulum_constant * time;
    let half = math::sinh(0.5 * u);
    let denominator = (2.0 * half * half).max(1e-30);
    let numerator = state.position * math::cosh(u) + state.velocity / pendulum_constant * math::sinh(u) - target;
    let z = numerator / denominator;
    if z.is_nan() { 0.0 } else { z }
}

/// Eq. (27): lateral ZMP offset Z_y, bounded, that takes the CoM to s_y at Ť.
pub fn lateral_zmp_offset(params: &BalanceParams, com: &ComState, nominal_exchange_y: f32, nominal_step_time: f32) -> f32 {
    let z = zmp_offset_to_reach(params.shape.pendulum_constant, com.lateral(), nominal_exchange_y, nominal_step_time, params.min_zmp_horizon);
    math::clamp(z, params.zmp_bounds.y_min, params.zmp_bounds.y_max)
}

/// Eq. (29): sagittal ZMP offset Z_x, bounded, that takes the CoM to s_x at T.
pub fn sagittal_zmp_offset(params: &BalanceParams, com: &ComState, nominal_exchange_x: f32, step_time: f32) -> f32 {
    let z = zmp_offset_to_reach(params.shape.pendulum_constant, com.sagittal(), nominal_exchange_x, step_time, params.min_zmp_horizon);
    math::clamp(z, params.zmp_bounds.x_min, params.zmp_bounds.x_max)
}

/// Fig. 10d: true if the lateral CoM will tip over the support foot, i.e. the lateral
/// capture point (c_y − Z_y) + ċ_y/C lies on the far side of the pivot (λ·ξ ≤ 0).
///
/// For a CoM on its nominal side (λ(c_y − Z_y) > 0) this is the paper's condition,
/// positive orbital energy E(c_y − Z_y, ċ_y) > 0 (Eq. 18) while moving toward the
/// foot; it also covers a CoM that has already crossed.
pub fn tips_over_support_foot(pendulum_constant: f32, com: &ComState, lateral_zmp: f32, support: Side) -> bool {
    let capture_point = (com.y - lateral_zmp) + com.vy / pendulum_constant;
    !(support.sign() * capture_point > 0.0)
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
///       latest future pass (Eq. 16), if it exists;
///    b. else **IrregularApex** (10c): t_vel(0, c_y − Z_y, ċ_y) (Eq. 17) if it is > 0;
///    c. else **Immediate** (10c): 0.
/// 3. **SagittalLimit** (10b) replaces the lateral candidate if it is strictly earlier
///    ([`time_to_sagittal_limit`], both ±c_x^max; 0 if already beyond and moving out).
/// 4. T is clamped to [0, T_max]; it is always finite.
pub fn step_time(params: &BalanceParams, com: &ComState, nominal_exchange_y: f32, lateral_zmp: f32, support: Side) -> (f32, StepTimeCase) {
    let c = params.shape.pendulum_constant;
    let bounded = |t: f32| math::clamp(t, 0.0, params.max_step_time);
    if tips_over_support_foot(c, com, lateral_zmp, support) {
        return (bounded(params.tipping_step_time), StepTimeCase::Tipping);
    }
    let relative = AxisState { position: com.y - lateral_zmp, velocity: com.vy };
    let (lateral_time, lateral_case) = match lipm::time_to_position(c, nominal_exchange_y - lateral_zmp, relative) {
        Arrival::At(t) => (t, StepTimeCase::LateralExchange),
        Arrival::Never => match lipm::time_to_velocity(c, 0.0, relative) {
            Arrival::At(t) if t > 0.0 => (t, StepTimeCase::IrregularApex),
            _ => (0.0, StepTimeCase::Immediate),
        },
    };
    let (t, case) = match time_to_sagittal_limit(c, com, params.sagittal_com_limit) {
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
pub fn deadbeat_sagittal_step(pendulum_constant: f32, achievable: &ComState, next_exchange_x: f32, next_step_duration: f32) -> f32 {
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
pub fn lateral_step(pendulum_constant: f32, lateral_apex_distance: f32, achievable: &ComState, support: Side) -> f32 {
    let v = achievable.vy / pendulum_constant;
    support.sign() * math::sqrt(v * v + lateral_apex_distance * lateral_apex_distance)
}

/// Eqs. (32)–(34), corrected (see `docs/paper-notes.md`): the swing amplitude for the
/// footstep S' (relative to c') under command V̌ on `support`:
/// - Eq. (32): A_x = S'_x/σ, the inverse of Eq. (22) (the printed (S'_x/2)·σ does not
///   return V̌_x in the nominal case);
/// - Eq. (33): A_y = V̌_y + λ·(λS'_y − |ξ_y|)/(ω − δ). On a leading step this is the
///   printed (S'_y − δ)/(ω − δ) with S'_y taken relative to the CoM (not halved) and
///   signed by λ; on a trailing step it extends it as the deviation from the nominal
///   step, so that the nominal case returns A_y = V̌_y on every step;
/// - Eq. (34): A_ψ = V̌_ψ.
pub fn amplitude_from_footstep(shape: &ReferenceShape, command: &Command, support: Side, footstep: &Offset2) -> Amplitude {
    let lambda = support.sign();
    let nominal = math::abs(reference::lateral_support_exchange_location(shape, command.y, support));
    let lateral_range = shape.max_lateral_exchange - shape.min_lateral_exchange;
    Amplitude {
        x: footstep.x / shape.sagittal_exchange,
        y: command.y + lambda * (lambda * footstep.y - nominal) / lateral_range,
        yaw: command.yaw,
    }
}

/// The inverse of [`amplitude_from_footstep`]: the footstep S' (relative to the CoM at
/// the exchange) that a motion generator realises for amplitude A. Used by the
/// pendulum world and by the open-loop gait (A = V̌ gives the nominal step).
pub fn footstep_from_amplitude(shape: &ReferenceShape, command: &Command, support: Side, amplitude: &Amplitude) -> Offset2 {
    let lambda = support.sign();
    let nominal = math::abs(reference::lateral_support_exchange_location(shape, command.y, support));
    let lateral_range = shape.max_lateral_exchange - shape.min_lateral_exchange;
    Offset2 {
        x: amplitude.x * shape.sagittal_exchange,
        y: lambda * (nominal + lambda * (amplitude.y - command.y) * lateral_range),
    }
}

/// Applies the step limits to a footstep location F (relative to the support foot):
/// |F_x| ≤ max step, λF_y ∈ [min width, max width]. NaN maps into the limits.
pub fn limit_footstep_location(params: &BalanceParams, location: Offset2, support: Side) -> Offset2 {
    let lambda = support.sign();
    Offset2 {
        x: math::clamp(location.x, -params.max_sagittal_step, params.max_sagittal_step),
        y: lambda * math::clamp(lambda * location.y, params.min_step_width, params.max_step_width),
    }
}

/// BALANCECONTROL(s, c, λ) of Algorithm 6.1: Eqs. (27)–(34) in order.
///
/// `nominal_exchange` is s, `nominal_step_time` is Ť (s), `com` the filtered and
/// latency-compensated CoM state on `support`.
pub fn balance_control(
    params: &BalanceParams,
    command: &Command,
    nominal_exchange: &ComState,
    nominal_step_time: f32,
    com: &ComState,
    support: Side,
) -> BalanceOutput {
    let c = params.shape.pendulum_constant;
    let zmp_y = lateral_zmp_offset(params, com, nominal_exchange.y, nominal_step_time);
    let (t, case) = step_time(params, com, nominal_exchange.y, zmp_y, support);
    let zmp = Zmp { x: sagittal_zmp_offset(params, com, nominal_exchange.x, t), y: zmp_y };
    let achievable = lipm::predict(c, com, &zmp, t);
    let sagittal = match params.sagittal_step {
        SagittalStepStrategy::Symmetric => symmetric_sagittal_step(&achievable),
        SagittalStepStrategy::NextStepDeadbeat => {
            let next = support.other();
            let next_exchange = reference::sagittal_support_exchange_location(&params.shape, command.x);
            let next_duration = reference::nominal_step_duration(&params.shape, command, next);
            deadbeat_sagittal_step(c, &achievable, next_exchange, next_duration)
        }
    };
    let lateral = lateral_step(c, params.shape.lateral_apex_distance, &achievable, support);
    let wanted = Offset2 { x: achievable.x + sagittal, y: achievable.y + lateral };
    let location = limit_footstep_location(params, wanted, support);
    let footstep = Offset2 { x: location.x - achievable.x, y: location.y - achievable.y };
    // The limits are finite, so a non-finite c' leaves a finite location; keep S' finite too.
    let footstep = if footstep.x.is_finite() && footstep.y.is_finite() {
        footstep
    } else {
        Offset2 { x: location.x, y: location.y }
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
        amplitude: amplitude_from_footstep(&params.shape, command, support, &footstep),
    }
}
