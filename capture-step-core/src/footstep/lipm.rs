//! Section 6.1: the linear inverted pendulum model (Eqs. 13–20).
//!
//! One axis of the pendulum obeys ẍ = C²x (Eq. 13), where x is the CoM displacement
//! from the pendulum base (the ZMP) in metres and C the pendulum constant in 1/s — the
//! paper's C, *not* its square (NimbRo's `cap_gait` stores C²; see `docs/paper-notes.md`).

use crate::math;
use crate::types::{AxisState, ComState, Zmp};

/// When a pendulum reaches a position or velocity: at a time, or never.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Arrival {
    /// Reached `t` seconds from now (t ≥ 0).
    At(f32),
    /// Never reached in the future (no real root, or every root lies in the past).
    Never,
}

impl Arrival {
    /// The time if reached, else `None`.
    pub fn time(self) -> Option<f32> {
        match self {
            Arrival::At(t) => Some(t),
            Arrival::Never => None,
        }
    }

    /// The time if reached, else `fallback`.
    pub fn time_or(self, fallback: f32) -> f32 {
        self.time().unwrap_or(fallback)
    }
}

/// Eq. (14): position x(t) of the pendulum that starts at (x₀, ẋ₀).
#[inline]
pub fn position_at(pendulum_constant: f32, t: f32, start: AxisState) -> f32 {
    let ct = pendulum_constant * t;
    start.position * math::cosh(ct) + start.velocity / pendulum_constant * math::sinh(ct)
}

/// Eq. (15): velocity ẋ(t) of the pendulum that starts at (x₀, ẋ₀).
#[inline]
pub fn velocity_at(pendulum_constant: f32, t: f32, start: AxisState) -> f32 {
    let ct = pendulum_constant * t;
    start.position * pendulum_constant * math::sinh(ct) + start.velocity * math::cosh(ct)
}

/// Eqs. (14)–(15) together: the state after `t` seconds (one cosh and one sinh).
#[inline]
pub fn predict_axis(pendulum_constant: f32, t: f32, start: AxisState) -> AxisState {
    let ct = pendulum_constant * t;
    let (ch, sh) = (math::cosh(ct), math::sinh(ct));
    AxisState {
        position: start.position * ch + start.velocity / pendulum_constant * sh,
        velocity: start.position * pendulum_constant * sh + start.velocity * ch,
    }
}

/// Eq. (18): orbital energy E(x, ẋ) = ½(ẋ² − C²x²), m²/s². Constant along an
/// undisturbed trajectory; negative when the CoM turns back before crossing the base.
#[inline]
pub fn orbital_energy(pendulum_constant: f32, state: AxisState) -> f32 {
    let cx = pendulum_constant * state.position;
    0.5 * (state.velocity * state.velocity - cx * cx)
}

/// The positive real roots u of `a2·u² + a1·u + a0 = 0`, in a numerically stable form
/// (no cancellation, defined when `a2 = 0`). Returns `(smaller, larger)`, each `None`
/// when absent.
fn positive_roots(a2: f32, a1: f32, a0: f32) -> (Option<f32>, Option<f32>) {
    let scale = math::abs(a2).max(math::abs(a1)).max(math::abs(a0));
    if scale.is_nan() || scale <= 0.0 || !scale.is_finite() {
        return (None, None);
    }
    let (a2, a1, a0) = (a2 / scale, a1 / scale, a0 / scale);
    let mut roots = [f32::NAN; 2];
    if math::abs(a2) < 1e-12 {
        if math::abs(a1) > 1e-12 {
            roots[0] = -a0 / a1;
        }
    } else {
        let disc = a1 * a1 - 4.0 * a2 * a0;
        if disc < 0.0 {
            return (None, None);
        }
        let q = -0.5 * (a1 + math::sign_or_positive(a1) * math::sqrt(disc));
        roots[0] = q / a2;
        if q != 0.0 {
            roots[1] = a0 / q;
        } else {
            roots[1] = roots[0];
        }
    }
    let keep = |u: f32| {
        if u > 0.0 && u.is_finite() {
            Some(u)
        } else {
            None
        }
    };
    let (r0, r1) = (keep(roots[0]), keep(roots[1]));
    match (r0, r1) {
        (Some(p), Some(q)) => (Some(p.min(q)), Some(p.max(q))),
        (Some(p), None) | (None, Some(p)) => (Some(p), None),
        (None, None) => (None, None),
    }
}

/// Converts positive roots u = e^{Ct} into arrival times, keeping t ≥ 0.
fn future_times(pendulum_constant: f32, roots: (Option<f32>, Option<f32>)) -> [Arrival; 2] {
    let to_time = |u: Option<f32>| match u {
        Some(u) => {
            let t = math::ln(u) / pendulum_constant;
            // Within a microsecond of now counts as now (rounding of u ≈ 1).
            if t >= -1e-6 && t.is_finite() {
                Arrival::At(t.max(0.0))
            } else {
                Arrival::Never
            }
        }
        None => Arrival::Never,
    };
    [to_time(roots.0), to_time(roots.1)]
}

/// Eq. (16): the times t ≥ 0 at which the pendulum starting at (x₀, ẋ₀) passes
/// `target` (m), as `[earlier, later]`.
///
/// Solves c₁u² − 2x·u + c₂ = 0 for u = e^{Ct} with c₁ = x₀ + ẋ₀/C, c₂ = x₀ − ẋ₀/C
/// (the paper's ± pair) in a form that stays defined when c₁ = 0 (a state converging
/// onto the base). Along a hyperbolic trajectory a position is passed at most twice;
/// the earlier entry is [`Arrival::Never`] when there is at most one future pass, the
/// later one also when there is none.
pub fn times_to_position(pendulum_constant: f32, target: f32, start: AxisState) -> [Arrival; 2] {
    let c1 = start.position + start.velocity / pendulum_constant;
    let c2 = start.position - start.velocity / pendulum_constant;
    let [t0, t1] = future_times(pendulum_constant, positive_roots(c1, -2.0 * target, c2));
    match (t0, t1) {
        (Arrival::At(_), Arrival::At(_)) => [t0, t1],
        (Arrival::At(_), Arrival::Never) => [Arrival::Never, t0],
        (Arrival::Never, later) => [Arrival::Never, later],
    }
}

/// Eq. (16) with the root choice of this crate: the **latest** future time the
/// pendulum passes `target`. For a lateral step that starts at the exchange distance
/// and moves inwards this is the outbound pass after the apex (the step time), not the
/// pass at t ≈ 0. [`Arrival::Never`] if the position is never reached again.
pub fn time_to_position(pendulum_constant: f32, target: f32, start: AxisState) -> Arrival {
    times_to_position(pendulum_constant, target, start)[1]
}

/// Eq. (16), the **earliest** future time the pendulum passes `target`.
pub fn earliest_time_to_position(pendulum_constant: f32, target: f32, start: AxisState) -> Arrival {
    match times_to_position(pendulum_constant, target, start) {
        [Arrival::At(t), _] => Arrival::At(t),
        [Arrival::Never, later] => later,
    }
}

/// Eq. (17): the earliest future time t ≥ 0 at which the pendulum's velocity equals
/// `target_velocity` (m/s); [`Arrival::Never`] if it never does.
///
/// Solves C·c₁u² − 2ẋ·u − C·c₂ = 0 for u = e^{Ct}.
pub fn time_to_velocity(pendulum_constant: f32, target_velocity: f32, start: AxisState) -> Arrival {
    let c1 = start.position + start.velocity / pendulum_constant;
    let c2 = start.position - start.velocity / pendulum_constant;
    let roots = positive_roots(
        pendulum_constant * c1,
        -2.0 * target_velocity,
        -pendulum_constant * c2,
    );
    match future_times(pendulum_constant, roots) {
        [Arrival::At(t), _] => Arrival::At(t),
        [Arrival::Never, later] => later,
    }
}

/// The pendulum constants of the two axes, 1/s: ẍ = C_x²·(x − Z_x) sagittally and
/// ÿ = C_y²·(y − Z_y) laterally.
///
/// The paper fits one C for both axes (Section 6.1); a robot whose sagittal dynamics
/// differ from its lateral ones (compliant ankles against a compliant hip roll) fits
/// one per axis (`docs/paper-notes.md`, N12). With both equal every result is the
/// paper's, bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PendulumConstants {
    /// C_x, sagittal, 1/s.
    pub sagittal: f32,
    /// C_y, lateral, 1/s.
    pub lateral: f32,
}

impl PendulumConstants {
    /// One C for both axes (the paper's model).
    pub const fn uniform(pendulum_constant: f32) -> PendulumConstants {
        PendulumConstants {
            sagittal: pendulum_constant,
            lateral: pendulum_constant,
        }
    }
}

/// Eq. (20) (with the printed typos corrected, see `docs/paper-notes.md`):
/// LIPMPREDICT(c, Z, t), the CoM state after `t` seconds with a constant ZMP offset Z,
/// each axis with its own pendulum constant.
pub fn predict(constants: PendulumConstants, com: &ComState, zmp: &Zmp, t: f32) -> ComState {
    let (cx, cy) = (constants.sagittal, constants.lateral);
    let (chx, shx) = (math::cosh(cx * t), math::sinh(cx * t));
    // One C for both axes (the paper's model) costs one cosh and one sinh, as before.
    let (chy, shy) = if cy.to_bits() == cx.to_bits() {
        (chx, shx)
    } else {
        (math::cosh(cy * t), math::sinh(cy * t))
    };
    let px = com.x - zmp.x;
    let py = com.y - zmp.y;
    ComState {
        x: px * chx + com.vx / cx * shx + zmp.x,
        vx: px * cx * shx + com.vx * chx,
        y: py * chy + com.vy / cy * shy + zmp.y,
        vy: py * cy * shy + com.vy * chy,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const C: f32 = 1.995;

    fn rel(a: f32, b: f32) -> f32 {
        (a - b).abs() / (1.0 + a.abs().max(b.abs()))
    }

    proptest! {
        #[test]
        fn time_to_position_inverts_eq14(x0 in -0.3f32..0.3, v0 in -1.0f32..1.0, t in 0.01f32..1.5) {
            let start = AxisState { position: x0, velocity: v0 };
            let x = position_at(C, t, start);
            let times = times_to_position(C, x, start);
            // t must be one of the (up to two) future passes.
            let hit = times.iter().any(|a| matches!(a, Arrival::At(tt) if (tt - t).abs() < 2e-3 * (1.0 + t)));
            // Skip near-tangential passes (turning point at x), where the root is ill-conditioned.
            let v = velocity_at(C, t, start);
            prop_assume!(v.abs() > 0.02);
            prop_assert!(hit, "t={t} times={times:?}");
        }

        #[test]
        fn time_to_velocity_inverts_eq15(x0 in -0.3f32..0.3, v0 in -1.0f32..1.0, t in 0.01f32..1.5) {
            let start = AxisState { position: x0, velocity: v0 };
            let v = velocity_at(C, t, start);
            // The acceleration at t must not vanish, otherwise t is ill-conditioned.
            let x = position_at(C, t, start);
            prop_assume!(x.abs() > 0.01);
            let found = time_to_velocity(C, v, start);
            match found {
                Arrival::At(tt) => {
                    // Either t itself or an earlier pass through the same velocity.
                    prop_assert!(tt <= t + 2e-3 * (1.0 + t));
                    prop_assert!(rel(velocity_at(C, tt, start), v) < 1e-3);
                }
                Arrival::Never => prop_assert!(false, "velocity {v} at t={t} not found"),
            }
        }

        #[test]
        fn orbital_energy_is_conserved(x0 in -0.3f32..0.3, v0 in -1.0f32..1.0, t in 0.0f32..1.5) {
            let start = AxisState { position: x0, velocity: v0 };
            let e0 = orbital_energy(C, start);
            let e1 = orbital_energy(C, predict_axis(C, t, start));
            let scale = 1e-5 * (1.0 + (v0 * v0 + C * C * x0 * x0) * math::cosh(2.0 * C * t));
            prop_assert!((e0 - e1).abs() < scale, "{e0} vs {e1}");
        }

        #[test]
        fn predict_with_zmp_is_a_shifted_pendulum(
            x in -0.2f32..0.2, vx in -0.8f32..0.8, y in -0.3f32..0.3, vy in -0.8f32..0.8,
            zx in -0.06f32..0.06, zy in -0.03f32..0.03, t in 0.0f32..1.0,
        ) {
            let c = ComState { x, vx, y, vy };
            let z = Zmp { x: zx, y: zy };
            let p = predict(PendulumConstants::uniform(C), &c, &z, t);
            let sx = predict_axis(C, t, AxisState { position: x - zx, velocity: vx });
            let sy = predict_axis(C, t, AxisState { position: y - zy, velocity: vy });
            prop_assert!((p.x - (sx.position + zx)).abs() < 1e-5);
            prop_assert!((p.vx - sx.velocity).abs() < 1e-5);
            prop_assert!((p.y - (sy.position + zy)).abs() < 1e-5);
            prop_assert!((p.vy - sy.velocity).abs() < 1e-5);
            // The lateral axis is independent of the sagittal velocity (the Eq. 20 typo).
            let p2 = predict(PendulumConstants::uniform(C), &ComState { vx: vx + 0.5, ..c }, &z, t);
            prop_assert_eq!(p.y, p2.y);
            prop_assert_eq!(p.vy, p2.vy);
        }

        /// Two pendulum constants: each axis follows its own closed form (Eqs. 14–15
        /// with its C), and the lateral result does not depend on C_x.
        #[test]
        fn predict_per_axis_constants(
            x in -0.3f32..0.3, vx in -1.0f32..1.0, y in -0.3f32..0.3, vy in -1.0f32..1.0,
            cx in 0.5f32..15.0, cy in 0.5f32..15.0, t in 0.0f32..0.5,
        ) {
            let c = ComState { x, vx, y, vy };
            let z = Zmp { x: 0.01, y: -0.02 };
            let p = predict(PendulumConstants { sagittal: cx, lateral: cy }, &c, &z, t);
            let ex = |k: f32, p0: f32, v0: f32| {
                let (p0, v0, k, t) = (f64::from(p0), f64::from(v0), f64::from(k), f64::from(t));
                (p0 * libm::cosh(k * t) + v0 / k * libm::sinh(k * t), p0 * k * libm::sinh(k * t) + v0 * libm::cosh(k * t))
            };
            let (px, pvx) = ex(cx, x - 0.01, vx);
            let (py, pvy) = ex(cy, y + 0.02, vy);
            let tol = |v: f64| 1e-4 * (1.0 + v.abs());
            prop_assert!((f64::from(p.x) - (px + 0.01)).abs() < tol(px));
            prop_assert!((f64::from(p.vx) - pvx).abs() < tol(pvx));
            prop_assert!((f64::from(p.y) - (py - 0.02)).abs() < tol(py));
            prop_assert!((f64::from(p.vy) - pvy).abs() < tol(pvy));
            let q = predict(PendulumConstants { sagittal: cx + 1.0, lateral: cy }, &c, &z, t);
            prop_assert_eq!(p.y.to_bits(), q.y.to_bits());
            prop_assert_eq!(p.vy.to_bits(), q.vy.to_bits());
        }
    }

    #[test]
    fn lateral_step_takes_the_later_root() {
        // From the exchange distance δ moving inward, the CoM is at δ now and again after 2τ.
        let (alpha, delta) = (0.1746f32, 0.1969f32);
        let tau = math::acosh(delta / alpha) / C;
        let v0 = -C * math::sqrt(delta * delta - alpha * alpha);
        let start = AxisState {
            position: delta,
            velocity: v0,
        };
        let t = time_to_position(C, delta, start).time().unwrap();
        assert!((t - 2.0 * tau).abs() < 1e-4, "{t} vs {}", 2.0 * tau);
        let [first, _] = times_to_position(C, delta, start);
        assert!(matches!(first, Arrival::At(t0) if t0 < 1e-3));
        assert!(
            (2.0 * tau - 0.5).abs() < 0.005,
            "the reference robot steps at 2 steps/s"
        );
    }

    #[test]
    fn unreachable_positions_are_never_not_nan() {
        // Turning back before the target (lateral apex at α = 0.1746 > 0.1).
        let start = AxisState {
            position: 0.1969,
            velocity: -0.2,
        };
        assert_eq!(time_to_position(C, 0.1, start), Arrival::Never);
        // Every pass in the past: moving away from a target behind.
        let start = AxisState {
            position: 0.3,
            velocity: 1.0,
        };
        assert_eq!(time_to_position(C, 0.2, start), Arrival::Never);
        // A state converging onto the base (c₁ = 0) still reaches positions ahead.
        let start = AxisState {
            position: 0.2,
            velocity: -0.2 * C,
        };
        let t = time_to_position(C, 0.1, start).time().unwrap();
        assert!((position_at(C, t, start) - 0.1).abs() < 1e-5);
        assert_eq!(time_to_position(C, 0.0, start), Arrival::Never);
        // Apex: velocity zero in the future only when moving toward the base.
        let start = AxisState {
            position: 0.2,
            velocity: -0.1,
        };
        assert!(time_to_velocity(C, 0.0, start).time().is_some());
        let start = AxisState {
            position: 0.2,
            velocity: 0.1,
        };
        assert_eq!(time_to_velocity(C, 0.0, start), Arrival::Never);
        // Degenerate input never yields NaN.
        for s in [f32::NAN, f32::INFINITY, 1e30] {
            let start = AxisState {
                position: s,
                velocity: s,
            };
            assert!(matches!(
                time_to_position(C, 0.1, start),
                Arrival::Never | Arrival::At(_)
            ));
            if let Arrival::At(t) = time_to_position(C, 0.1, start) {
                assert!(t.is_finite());
            }
            if let Arrival::At(t) = time_to_velocity(C, 0.0, start) {
                assert!(t.is_finite());
            }
        }
    }
}
