//! The motion phase μ and its per-tick increment (paper Section 4.2, Eq. 6).
//!
//! # The phase
//! μ ∈ [−π, π] (rad) drives every motion primitive. The support exchanges are expected at
//! μ = 0 and μ = ±π. The right leg (whose own phase is μ) is in support while μ ≤ 0; the
//! left leg (own phase μ ± π, Eq. 8) is in support while μ > 0. One half-cycle (one
//! step) is π of phase.
//!
//! # The increment (Eq. 6 made total)
//! The paper increments μ by δμ = ρ·ν/T, with ν the remaining phase to the next exchange
//! (Eq. 6) and T the commanded step time. ν/T is the phase rate that reaches the exchange
//! in exactly T seconds, so T is the **remaining time to the next support exchange**
//! (recomputed every tick by the footstep controller). With T counting down, the rate
//! ν/T stays constant over a step and the exchange comes after exactly T seconds. A
//! *constant* T instead makes ν decay geometrically (ν·(1 − ρ/T) per tick): the phase
//! slows and approaches the exchange without reaching it. An open-loop caller with a
//! fixed step duration passes `T_step − time since the last exchange`.
//!
//! [`advance_phase`] makes Eq. 6 total and safe:
//! - the phase rate is bounded by π·`max_step_frequency` (rad/s);
//! - T is floored at [`MIN_STEP_TIME`] and ν at [`EXCHANGE_TOLERANCE`], so T = 0 means
//!   "step now at the maximal frequency" and a huge T means "slow";
//! - the increment never passes the exchange phase of the current half-cycle: a tick that
//!   would reach or pass it lands **exactly** on it (μ = 0 or μ = π) and reports
//!   `crossed_exchange`;
//! - a phase at the exchange (ν ≤ [`EXCHANGE_TOLERANCE`]) belongs to the *next*
//!   half-cycle: the next tick starts it with ν = π (a full step remaining) from 0, or
//!   from −π after μ = π. So the gait keeps stepping, and the step that begins is timed
//!   by the T the caller passes for that new step;
//! - non-finite inputs degrade to defined behaviour (see [`advance_phase`]).

use crate::joints::Side;
use crate::math::{self, PI};

/// Smallest step time used in the increment (s). A smaller or negative T is overdue: the
/// phase moves at the maximal step frequency.
pub const MIN_STEP_TIME: f32 = 1.0e-6;

/// Remaining phase (rad) at or below which the phase counts as *at* the exchange. Also
/// the floor of ν in the increment. A geometric approach (constant T) snaps onto the
/// exchange once ν falls below it.
pub const EXCHANGE_TOLERANCE: f32 = 1.0e-5;

/// Eq. (6): remaining motion phase ν (rad) to the next expected support exchange.
///
/// ν = −μ for μ ≤ 0 and π − μ otherwise, so ν ∈ [0, π] for μ ∈ [−π, π]. A non-finite
/// phase is treated as 0 (at the exchange, ν = 0); a phase outside [−π, π] is wrapped.
pub fn remaining_phase(phase: f32) -> f32 {
    let phase = sanitize_phase(phase);
    if phase <= 0.0 { -phase } else { PI - phase }
}

/// The leg in support at motion phase μ (Eq. 7's case split): the right leg while
/// μ ≤ 0, the left leg otherwise. Non-finite μ counts as 0 (right).
pub fn support_side(phase: f32) -> Side {
    if sanitize_phase(phase) <= 0.0 {
        Side::Right
    } else {
        Side::Left
    }
}

/// `phase` mapped into [−π, π]: non-finite → 0, outside the range → wrapped.
pub fn sanitize_phase(phase: f32) -> f32 {
    if !phase.is_finite() {
        0.0
    } else if (-PI..=PI).contains(&phase) {
        phase
    } else {
        math::clamp(math::wrap_angle(phase), -PI, PI)
    }
}

/// The result of one phase update.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PhaseUpdate {
    /// The new motion phase μ (rad), in [−π, π].
    pub phase: f32,
    /// True on the tick that landed on a support exchange (μ = 0 or μ = π): a half-cycle
    /// finished.
    pub crossed_exchange: bool,
    /// The phase increment δμ applied this tick (rad, ≥ 0).
    pub increment: f32,
}

/// Eq. (6) and the increment δμ = dt·ν/T, bounded and exchange-exact (see the module docs).
///
/// Arguments: `phase` μ (rad); `step_time` T, remaining time to the next exchange (s);
/// `dt` the tick period (s); `max_step_frequency` and `nominal_step_frequency` (steps/s,
/// one step = π of phase).
///
/// Non-finite or degenerate inputs:
/// - `phase`: as [`sanitize_phase`];
/// - `step_time`: NaN → the phase moves at the nominal rate π·`nominal_step_frequency`;
///   +∞ → rate 0 (the phase holds); negative, −∞ or below [`MIN_STEP_TIME`] → the
///   maximal rate;
/// - `dt`: NaN, ±∞ or negative → 0 (nothing moves); large finite values are fine (the
///   phase lands on the exchange and stops there for this tick);
/// - frequencies: non-finite or ≤ 0 → the rate is 0 for a bad maximum; a bad nominal
///   frequency falls back to the maximum. (A validated `MotionConfig` never has these.)
pub fn advance_phase(
    phase: f32,
    step_time: f32,
    dt: f32,
    max_step_frequency: f32,
    nominal_step_frequency: f32,
) -> PhaseUpdate {
    let phase = sanitize_phase(phase);
    let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
    let max_rate = if max_step_frequency.is_finite() && max_step_frequency > 0.0 {
        PI * max_step_frequency
    } else {
        0.0
    };
    let nominal_rate = if nominal_step_frequency.is_finite() && nominal_step_frequency > 0.0 {
        math::clamp(PI * nominal_step_frequency, 0.0, max_rate)
    } else {
        max_rate
    };

    // The half-cycle this tick moves in: (start, exchange phase at its end, ν).
    let remaining = remaining_phase(phase);
    let (start, end, remaining) = if remaining <= EXCHANGE_TOLERANCE {
        // At the exchange: the next half-cycle begins, with a full step remaining.
        if phase > 0.0 {
            (-PI, 0.0, PI)
        } else {
            (0.0, PI, PI)
        }
    } else if phase <= 0.0 {
        (phase, 0.0, remaining)
    } else {
        (phase, PI, remaining)
    };

    let rate = if step_time.is_nan() {
        nominal_rate
    } else if step_time == f32::INFINITY {
        0.0
    } else {
        let step_time = if step_time > MIN_STEP_TIME {
            step_time
        } else {
            MIN_STEP_TIME
        };
        let nu = if remaining > EXCHANGE_TOLERANCE {
            remaining
        } else {
            EXCHANGE_TOLERANCE
        };
        // nu ≤ π and step_time ≥ 1e-6: the quotient is finite (≤ 3.2e6).
        math::clamp(nu / step_time, 0.0, max_rate)
    };
    let increment = rate * dt;
    if increment.is_nan() || increment >= remaining - EXCHANGE_TOLERANCE {
        // Reaches (or would pass) the exchange: land exactly on it.
        PhaseUpdate {
            phase: end,
            crossed_exchange: true,
            increment: remaining,
        }
    } else {
        PhaseUpdate {
            phase: start + increment,
            crossed_exchange: false,
            increment,
        }
    }
}

/// What footstep control asks of the motion phase for the coming half-cycle: the part
/// of its output (`FootstepOutput`) the phase resynchronises with.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StepRequest {
    /// λ: the support foot footstep control's T refers to.
    pub support: Side,
    /// T: time left until the exchange that ends the step on `support`, s.
    pub step_time: f32,
    /// The nominal duration of a whole step (τ_prev + τ), s: the open-loop phase's clock.
    pub nominal_step_duration: f32,
    /// True in open loop (A = V̌, T = Ť).
    pub open_loop: bool,
}

/// The step time T handed to the phase increment (Eq. 6): footstep control's T, or 0
/// when the two disagree about the support foot.
///
/// T is the time left until the exchange that ends the step on footstep control's
/// support foot λ; the motion phase implies its own support foot for the half-cycle it
/// runs next (`upcoming_support`). Around an exchange the two can disagree for a few
/// ticks: with the measured support foot as the step clock
/// ([`StepClock::MeasuredSupport`](crate::config::StepClock::MeasuredSupport)) after the
/// phase has crossed and before the measurement shows the touchdown; with either clock
/// when the measured foot came down before the phase crossed. T then refers to another
/// step than the phase, and the half-cycle the phase runs is finished at once (T = 0, at
/// the maximum step frequency) until they agree again. (Running the new half-cycle on
/// its nominal duration instead was measured on the MuJoCo robot: in place, 8 seeds of
/// 20 s, 0 survived against 6 with T = 0; `docs/paper-notes.md`, C6.)
///
/// In open loop (A = V̌, T = Ť) the phase always runs on its own clock, the nominal
/// duration minus `time_since_exchange` (s, the gait time since the phase crossed).
pub fn resynchronised_step_time(
    request: &StepRequest,
    upcoming_support: Side,
    time_since_exchange: f32,
) -> f32 {
    if request.open_loop {
        return (request.nominal_step_duration - time_since_exchange).max(0.0);
    }
    if upcoming_support == request.support {
        request.step_time
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use capture_step_testkit::strategies::wild_f32;
    use proptest::prelude::*;
    use test_std::vec::Vec as List;

    fn request(support: Side, step_time: f32, open_loop: bool) -> StepRequest {
        StepRequest {
            support,
            step_time,
            nominal_step_duration: 0.5,
            open_loop,
        }
    }

    #[test]
    fn the_step_time_resynchronises_the_phase_with_footstep_control() {
        // Agreement: footstep control's T.
        let t = |r: &StepRequest, upcoming, since| resynchronised_step_time(r, upcoming, since);
        assert_eq!(
            t(&request(Side::Left, 0.321, false), Side::Left, 0.1),
            0.321
        );
        // The foot came down early (footstep control switched 20 ms ago, the phase
        // crossed 180 ms ago and still runs the old half-cycle): finish it now.
        assert_eq!(
            t(&request(Side::Left, 0.321, false), Side::Right, 0.18),
            0.0
        );
        // The phase crossed 10 ms ago, footstep control has not seen the touchdown: the
        // two disagree, the half-cycle is hurried until they agree.
        assert_eq!(t(&request(Side::Left, 0.0, false), Side::Right, 0.01), 0.0);
        // Open loop: always the phase's own clock.
        assert!((t(&request(Side::Left, 0.3, true), Side::Left, 0.2) - 0.3).abs() < 1e-6);
        assert_eq!(t(&request(Side::Left, 0.3, true), Side::Left, 0.7), 0.0);
    }

    const DT: f32 = 0.01;
    const F_MAX: f32 = 2.4;
    const F_NOM: f32 = 2.0;

    #[test]
    fn eq6_remaining_phase_cases() {
        assert_eq!(remaining_phase(-1.0), 1.0);
        assert_eq!(remaining_phase(0.0), 0.0);
        assert_eq!(remaining_phase(-PI), PI);
        assert!((remaining_phase(1.0) - (PI - 1.0)).abs() < 1e-6);
        assert_eq!(remaining_phase(PI), 0.0);
        assert_eq!(remaining_phase(f32::NAN), 0.0);
        assert_eq!(support_side(-0.5), Side::Right);
        assert_eq!(support_side(0.0), Side::Right);
        assert_eq!(support_side(0.5), Side::Left);
    }

    /// Runs the phase with a caller that counts the remaining time down from `step_time`
    /// after each exchange (the footstep controller's nominal behaviour), and returns the
    /// measured exchange-to-exchange durations.
    fn half_cycle_durations(step_time: f32, counting_down: bool, halves: usize) -> List<f32> {
        let mut phase = 0.0;
        let mut since = 0.0f32;
        let mut out = List::new();
        let mut ticks = 0;
        while out.len() < halves && ticks < 100_000 {
            let t = if counting_down {
                step_time - since
            } else {
                step_time
            };
            let u = advance_phase(phase, t, DT, F_MAX, F_NOM);
            phase = u.phase;
            since += DT;
            ticks += 1;
            if u.crossed_exchange {
                out.push(since);
                since = 0.0;
            }
        }
        out
    }

    #[test]
    fn exchange_to_exchange_time_equals_the_counted_down_step_time() {
        for &step_time in &[1.0 / F_MAX + 0.013, 0.5, 0.6, 0.77, 1.3, 3.0] {
            let d = half_cycle_durations(step_time, true, 6);
            assert_eq!(d.len(), 6);
            for dur in d {
                assert!(
                    (dur - step_time).abs() <= DT + 1e-4,
                    "T = {step_time}: half took {dur}"
                );
            }
        }
    }

    #[test]
    fn step_time_below_minimum_gives_the_maximal_frequency() {
        // Counted down from a step duration below 1/f_max, or held at (or below) zero:
        // the half-cycle takes 1/f_max. (A *constant* positive T is the geometric
        // approach of `constant_step_time_approaches_geometrically_then_snaps`.)
        let min_duration = 1.0 / F_MAX;
        let cases = [
            (0.3, true),
            (0.1, true),
            (0.0, true),
            (-1.0, true),
            (0.0, false),
            (-1.0, false),
            (f32::NEG_INFINITY, false),
            (1.0e-9, false),
        ];
        for &(step_time, counting) in &cases {
            {
                let d = half_cycle_durations(step_time, counting, 6);
                assert_eq!(d.len(), 6);
                for dur in d {
                    assert!(
                        dur >= min_duration - 1e-4 && dur <= min_duration + DT + 1e-4,
                        "T = {step_time}: half took {dur}"
                    );
                }
            }
        }
    }

    #[test]
    fn nan_step_time_walks_at_the_nominal_frequency() {
        let d = half_cycle_durations(f32::NAN, false, 4);
        assert_eq!(d.len(), 4);
        for dur in d {
            assert!((dur - 1.0 / F_NOM).abs() <= DT + 1e-4, "half took {dur}");
        }
    }

    #[test]
    fn infinite_step_time_holds_and_huge_step_time_is_slow() {
        let u = advance_phase(-1.0, f32::INFINITY, DT, F_MAX, F_NOM);
        assert_eq!(u.phase, -1.0);
        let u = advance_phase(-1.0, 1.0e30, DT, F_MAX, F_NOM);
        assert!(u.increment < 1e-20 && !u.crossed_exchange);
    }

    #[test]
    fn constant_step_time_approaches_geometrically_then_snaps() {
        // Documented property of Eq. 6 with a constant T: ν shrinks by (1 − dt/T) per tick.
        let mut phase = -PI;
        for _ in 0..10 {
            let before = remaining_phase(phase);
            let u = advance_phase(phase, 0.5, DT, F_MAX, F_NOM);
            let after = remaining_phase(u.phase);
            assert!((after - before * (1.0 - DT / 0.5)).abs() < 1e-5);
            phase = u.phase;
        }
        // …and it does land eventually (ν < tolerance), not stall forever.
        let d = half_cycle_durations(0.5, false, 1);
        assert_eq!(d.len(), 1);
    }

    #[test]
    fn landing_is_exact_and_the_next_tick_moves_on() {
        let u = advance_phase(-0.001, 0.0, DT, F_MAX, F_NOM);
        assert!(u.crossed_exchange);
        assert_eq!(u.phase, 0.0);
        let v = advance_phase(u.phase, 0.5, DT, F_MAX, F_NOM);
        assert!(!v.crossed_exchange && v.phase > 0.0);
        assert!((v.phase - DT * PI / 0.5).abs() < 1e-6);
        let u = advance_phase(PI - 0.001, 0.0, DT, F_MAX, F_NOM);
        assert!(u.crossed_exchange);
        assert_eq!(u.phase, PI);
        let v = advance_phase(u.phase, 0.5, DT, F_MAX, F_NOM);
        assert!(!v.crossed_exchange && v.phase < 0.0 && v.phase > -PI);
    }

    proptest! {
        /// Never overshoots: within a half-cycle ν never increases and the phase never
        /// changes half except from exactly the exchange phase reported the tick before.
        #[test]
        fn never_overshoots_the_exchange(
            inputs in proptest::collection::vec((wild_f32(5.0), wild_f32(5.0)), 1..300)
        ) {
            let mut phase = -PI;
            let mut at_exchange = false;
            for (t, dt) in inputs {
                let u = advance_phase(phase, t, dt, F_MAX, F_NOM);
                prop_assert!(u.phase.is_finite() && (-PI..=PI).contains(&u.phase));
                prop_assert!(u.increment >= 0.0 && u.increment <= PI * F_MAX * 5.0 + PI);
                let same_half = (phase <= 0.0) == (u.phase <= 0.0) || phase == -PI;
                if !at_exchange {
                    // Still in the same half-cycle (μ = π and μ = 0 end their halves).
                    prop_assert!(same_half || u.crossed_exchange,
                        "{phase} -> {} without an exchange", u.phase);
                    prop_assert!(remaining_phase(u.phase) <= remaining_phase(phase) + 1e-6
                        || (u.crossed_exchange && remaining_phase(u.phase) == 0.0));
                }
                if u.crossed_exchange {
                    prop_assert!(u.phase == 0.0 || u.phase == PI);
                }
                at_exchange = u.crossed_exchange || (at_exchange && u.increment == 0.0);
                phase = u.phase;
            }
        }

        #[test]
        fn any_input_gives_a_phase_in_range(
            phase in wild_f32(5.0), t in wild_f32(5.0), dt in wild_f32(5.0),
            fmax in wild_f32(5.0), fnom in wild_f32(5.0)
        ) {
            let u = advance_phase(phase, t, dt, fmax, fnom);
            prop_assert!(u.phase.is_finite() && (-PI..=PI).contains(&u.phase));
            prop_assert!(u.increment.is_finite() && u.increment >= 0.0);
            let nu = remaining_phase(phase);
            prop_assert!(nu.is_finite() && (0.0..=PI).contains(&nu));
        }
    }
}
