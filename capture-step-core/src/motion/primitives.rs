//! Motion primitives of the CPG gait (paper Section 4.2, Eqs. 7–12, and the arm swing).
//!
//! Every primitive is evaluated at a **leg's own phase**: μ_r = μ for the right leg and
//! μ_l (Eq. 8) for the left. Each leg is in support while its own phase is ≤ 0 and
//! swings while it is > 0 (Eq. 7's case split). The outputs are *gait offsets* in Leg
//! Interface space (robot frame, not mirrored) that are added to the halt pose.
//!
//! # Amplitude convention
//! A = (A_x, A_y, A_ψ) = ([`Amplitude::x`], [`Amplitude::y`],
//! [`Amplitude::yaw`]). The sagittal amplitude drives leg **pitch** (Eq. 11),
//! the lateral amplitude leg **roll** and the lateral pushout K6 (Eq. 10): the paper's
//! Motion Generator section labels them the other way round, its Footstep Control
//! section (Eqs. 32–33) and the reference implementation this way.

use super::config::MotionConfig;
use crate::joints::Side;
use crate::math::{self, PI};
use crate::motion::phase::sanitize_phase;
use crate::types::Amplitude;

/// Eq. (8): the left leg's phase μ_l = μ + π for μ ≤ 0, μ − π otherwise (rad, in
/// [−π, π]). Non-finite μ counts as 0.
pub fn left_leg_phase(phase: f32) -> f32 {
    let phase = sanitize_phase(phase);
    if phase <= 0.0 { phase + PI } else { phase - PI }
}

/// A leg's own phase: μ_r = μ (right), μ_l = Eq. (8) (left).
pub fn leg_phase(side: Side, phase: f32) -> f32 {
    match side {
        Side::Right => sanitize_phase(phase),
        Side::Left => left_leg_phase(phase),
    }
}

/// Eq. (7): leg lifting, the gait offset of the leg extension η (dimensionless).
///
/// η = sin(μ)·(K1 + K3‖A‖∞) in support (μ ≤ 0: a push, η ≤ 0 for K1, K3 ≥ 0) and
/// sin(μ)·(K2 + K4‖A‖∞) in swing (μ > 0: the lift). `leg_phase` is the leg's own phase.
pub fn leg_lift(leg_phase: f32, amplitude: &Amplitude, config: &MotionConfig) -> f32 {
    let leg_phase = sanitize_phase(leg_phase);
    leg_lift_with_sine(
        leg_phase,
        math::sin(leg_phase),
        amplitude.inf_norm(),
        config,
    )
}

/// Eq. (7) with sin(μ) supplied (the two legs' sines differ only in sign, Eq. 8).
pub(crate) fn leg_lift_with_sine(
    leg_phase: f32,
    sin_leg_phase: f32,
    amplitude_inf_norm: f32,
    config: &MotionConfig,
) -> f32 {
    let (height, gain) = if leg_phase <= 0.0 {
        (config.support_push_height, config.support_push_gain)
    } else {
        (config.swing_lift_height, config.swing_lift_gain)
    };
    sin_leg_phase * (height + gain * amplitude_inf_norm)
}

/// Smallest swing window K_μ1 − K_μ0 (rad) that [`unit_swing`] accepts.
pub const MIN_SWING_WINDOW: f32 = 1.0e-3;

/// Eq. (9): the unit swing oscillator ζ(μ) ∈ [−1, 1] at a leg's own phase μ.
///
/// Linear from −1 (at K_μ1) up to +1 (at K_μ0, wrapping through ±π) during support and
/// double support, then a half cosine from +1 down to −1 over the swing window
/// [K_μ0, K_μ1). Continuous everywhere, including at ±π; the last case is closed at π.
/// `swing_start` = K_μ0, `swing_end` = K_μ1 (rad). If they are not finite with
/// −π < K_μ0 < K_μ1 < π and K_μ1 − K_μ0 ≥ [`MIN_SWING_WINDOW`] (a validated config always
/// is), the oscillator falls back to K_μ0 = 0, K_μ1 = π/2. Non-finite μ counts as 0.
/// Cost: at most one `cos`.
pub fn unit_swing(leg_phase: f32, swing_start: f32, swing_end: f32) -> f32 {
    let mu = sanitize_phase(leg_phase);
    let valid = swing_start.is_finite()
        && swing_end.is_finite()
        && swing_start > -PI
        && swing_end < PI
        && swing_end - swing_start >= MIN_SWING_WINDOW;
    let (k0, k1) = if valid {
        (swing_start, swing_end)
    } else {
        (0.0, 0.5 * PI)
    };
    // Both denominators are ≥ MIN_SWING_WINDOW for valid (k0, k1).
    let linear_span = 2.0 * PI - k1 + k0;
    let zeta = if mu < k0 {
        2.0 * (mu + 2.0 * PI - k1) / linear_span - 1.0
    } else if mu < k1 {
        math::cos(PI * (mu - k0) / (k1 - k0))
    } else {
        2.0 * (mu - k1) / linear_span - 1.0
    };
    math::clamp(zeta, -1.0, 1.0)
}

/// The leg-angle gait offsets of one leg (rad, robot frame, not mirrored).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LegSwing {
    /// Leg roll offset (rad, positive moves the foot left).
    pub roll: f32,
    /// Leg pitch offset (rad, positive moves the foot backward).
    pub pitch: f32,
    /// Leg yaw offset (rad, positive turns the toes left).
    pub yaw: f32,
}

/// Eqs. (10)–(12): leg swing, from the unit swing ζ at the leg's own phase.
///
/// - Eq. 10: roll  = −ζ·A_y·K5 − λ·max(|A_y|·K6, |A_ψ|·K7)
/// - Eq. 11: pitch =  ζ·A_x·K8
/// - Eq. 12: yaw   = −ζ·A_ψ·K9 − λ·|A_ψ|·K10  (sign of the first term: see below)
///
/// λ = `side.sign()` (left −1, right +1), so the pushouts spread the legs outward (roll)
/// and turn the toes outward (yaw, a "V"). With A_x > 0 the swing ends (ζ = −1) with
/// negative pitch, the foot in front; with A_y > 0 the swing ends with positive roll,
/// the foot to the left; with A_ψ > 0 the swing ends with positive yaw, toes left, and
/// the robot turns **counter-clockwise**, the sign of the command V̌_ψ. Eq. 12 prints
/// +ζ·A_ψ·K9, which under the `crate::joints` conventions (positive yaw = toes left)
/// turns clockwise for A_ψ > 0; the code follows Eq. 10's sign pattern instead
/// (`docs/paper-notes.md`, M3).
/// Inputs are used as given (sanitize the amplitude first); `zeta` is clamped to [−1, 1].
pub fn leg_swing(side: Side, zeta: f32, amplitude: &Amplitude, config: &MotionConfig) -> LegSwing {
    let zeta = math::clamp(zeta, -1.0, 1.0);
    let lambda = side.sign();
    let lateral_pushout = math::abs(amplitude.y) * config.lateral_pushout_gain;
    let rotational_pushout = math::abs(amplitude.yaw) * config.rotational_pushout_gain;
    let pushout = if lateral_pushout > rotational_pushout {
        lateral_pushout
    } else {
        rotational_pushout
    };
    LegSwing {
        roll: -zeta * amplitude.y * config.lateral_swing_gain - lambda * pushout,
        pitch: zeta * amplitude.x * config.sagittal_swing_gain,
        yaw: -zeta * amplitude.yaw * config.rotational_swing_gain
            - lambda * math::abs(amplitude.yaw) * config.rotational_v_pushout_gain,
    }
}

/// Antagonistic arm swing (Section 4.2.3): the arm pitch offset (rad) of one arm.
///
/// arm pitch = `arm_swing_gain`·ζ(μ_opposite)·A_x, where ζ is the unit swing of the
/// **opposite** leg (the right arm uses the left leg's phase and vice versa). Arm pitch
/// has the leg pitch's sign convention (positive = hand backward), so the arm swings
/// forward exactly while the opposite leg does (Eq. 11 with the same ζ).
pub fn arm_swing_pitch(
    zeta_opposite_leg: f32,
    amplitude: &Amplitude,
    config: &MotionConfig,
) -> f32 {
    config.arm_swing_gain * math::clamp(zeta_opposite_leg, -1.0, 1.0) * amplitude.x
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cfg() -> MotionConfig {
        MotionConfig::default()
    }

    fn zeta(mu: f32) -> f32 {
        let config = cfg();
        unit_swing(mu, config.swing_start_phase, config.swing_end_phase)
    }

    #[test]
    fn eq9_is_continuous_at_its_breakpoints_and_at_pi() {
        let config = cfg();
        let eps = 1e-4f32;
        for &k in &[config.swing_start_phase, config.swing_end_phase] {
            let jump = (zeta(k - eps) - zeta(k)).abs() + (zeta(k + eps) - zeta(k)).abs();
            assert!(jump < 1e-3, "jump {jump} at {k}");
        }
        assert!((zeta(config.swing_start_phase) - 1.0).abs() < 1e-6);
        assert!((zeta(config.swing_end_phase) + 1.0).abs() < 1e-6);
        assert!((zeta(PI) - zeta(-PI)).abs() < 1e-5);
        assert!((zeta(PI - eps) - zeta(-PI + eps)).abs() < 1e-3);
        // Lipschitz: no jump anywhere on a fine grid.
        let max_slope = (PI / (config.swing_end_phase - config.swing_start_phase))
            .max(2.0 / (2.0 * PI - config.swing_end_phase + config.swing_start_phase));
        let n = 20_000;
        for i in 0..n {
            let a = -PI + 2.0 * PI * i as f32 / n as f32;
            let b = -PI + 2.0 * PI * (i + 1) as f32 / n as f32;
            assert!((zeta(b) - zeta(a)).abs() <= max_slope * (b - a) * 1.01 + 1e-6);
        }
    }

    #[test]
    fn eq9_shape_swings_forward_then_returns_linearly() {
        let config = cfg();
        let mut prev = zeta(config.swing_start_phase);
        let mut mu = config.swing_start_phase;
        while mu < config.swing_end_phase {
            let z = zeta(mu);
            assert!(z <= prev + 1e-6, "decreasing during the swing");
            prev = z;
            mu += 0.01;
        }
        // Outside the swing window it increases (wrapping through ±π).
        let mut mu = config.swing_end_phase;
        let mut prev = -1.0;
        for _ in
            0..((2.0 * PI - (config.swing_end_phase - config.swing_start_phase)) / 0.01) as usize
        {
            let z = zeta(crate::math::wrap_angle(mu));
            assert!(z >= prev - 1e-5);
            prev = z;
            mu += 0.01;
        }
    }

    #[test]
    fn eq7_lifts_in_swing_and_pushes_in_support_with_the_inf_norm() {
        let mut config = cfg();
        config.support_push_height = 0.01;
        let a = Amplitude {
            x: 0.3,
            y: -0.8,
            yaw: 0.1,
        };
        assert_eq!(a.inf_norm(), 0.8);
        for i in 1..100 {
            let mu = PI * i as f32 / 100.0;
            assert!(leg_lift(mu, &a, &config) > 0.0);
            assert!(leg_lift(-mu, &a, &config) < 0.0);
        }
        let top = leg_lift(PI / 2.0, &a, &config);
        assert!((top - (config.swing_lift_height + config.swing_lift_gain * 0.8)).abs() < 1e-6);
        for &mu in &[0.0, PI, -PI] {
            assert!(leg_lift(mu, &a, &config).abs() < 1e-6);
        }
    }

    #[test]
    fn eq8_left_phase_is_shifted_by_pi() {
        for i in -100..=100 {
            let mu = PI * i as f32 / 100.0;
            let l = left_leg_phase(mu);
            assert!((-PI..=PI).contains(&l));
            assert!((crate::math::wrap_angle(l - mu - PI)).abs() < 1e-5);
            // Exactly one leg is in support (own phase ≤ 0), except at the exchanges.
            if mu != 0.0 && mu.abs() != PI {
                assert!((mu <= 0.0) != (l <= 0.0));
            }
        }
    }

    #[test]
    fn forward_amplitude_puts_the_swing_foot_in_front() {
        let config = cfg();
        let a = Amplitude {
            x: 0.7,
            ..Amplitude::ZERO
        };
        for side in [Side::Left, Side::Right] {
            let end = leg_swing(side, zeta(config.swing_end_phase), &a, &config);
            let start = leg_swing(side, zeta(config.swing_start_phase), &a, &config);
            assert!(end.pitch < 0.0, "negative pitch = foot forward");
            assert!(start.pitch > 0.0, "lifted from behind");
            // During support the foot moves backward (pitch rises) under the trunk.
            let mid_support = leg_swing(side, zeta(-PI / 2.0), &a, &config);
            assert!(mid_support.pitch > end.pitch && mid_support.pitch < start.pitch);
        }
    }

    /// Lateral foot position relative to the trunk (rad of roll ≈ y / leg length).
    fn width(config: &MotionConfig, a: &Amplitude, mu: f32) -> f32 {
        let left = leg_swing(Side::Left, zeta(left_leg_phase(mu)), a, config).roll;
        let right = leg_swing(Side::Right, zeta(mu), a, config).roll;
        left - right
    }

    #[test]
    fn leftward_amplitude_widens_on_the_left_swing_and_narrows_back_on_the_right() {
        let config = cfg();
        let a = Amplitude {
            y: 0.6,
            ..Amplitude::ZERO
        };
        // Left swing: left own phase in (0, π) ⇔ μ ∈ (−π, 0), ending with the landing at 0.
        let before_left_swing = width(&config, &a, -PI);
        let after_left_swing = width(&config, &a, 0.0);
        let after_right_swing = width(&config, &a, PI);
        let pushout_width = 2.0 * a.y * config.lateral_pushout_gain;
        assert!(after_left_swing > before_left_swing + 0.1 * a.y * config.lateral_swing_gain);
        assert!(
            after_left_swing > pushout_width,
            "the left step widens beyond the pushout width"
        );
        // The right step narrows the stance back to the width before the left step (the
        // gait is periodic, so "returns" is exact). With the printed Eq. 10 that width is
        // the pushout width minus the swing term: the stance oscillates about the
        // pushout width, it does not rest on it.
        assert!(after_right_swing < after_left_swing - 0.1 * a.y * config.lateral_swing_gain);
        assert!(
            (after_right_swing - before_left_swing).abs() < 1e-6,
            "the right step returns"
        );
        assert!((0.5 * (after_left_swing + after_right_swing) - pushout_width).abs() < 1e-6);
        // The left foot lands to the left (positive roll), the right swing ends left too.
        let left_end = leg_swing(Side::Left, zeta(config.swing_end_phase), &a, &config);
        let right_start = leg_swing(Side::Right, zeta(config.swing_start_phase), &a, &config);
        let right_end = leg_swing(Side::Right, zeta(config.swing_end_phase), &a, &config);
        assert!(left_end.roll > 0.0);
        assert!(
            right_end.roll > right_start.roll,
            "the right foot follows to the left"
        );
        // Pushout spreads both legs outward, mirrored by λ.
        let still = Amplitude {
            y: 0.6,
            ..Amplitude::ZERO
        };
        let l = leg_swing(Side::Left, 0.0, &still, &config);
        let r = leg_swing(Side::Right, 0.0, &still, &config);
        assert!(l.roll > 0.0 && r.roll < 0.0 && (l.roll + r.roll).abs() < 1e-7);
    }

    #[test]
    fn positive_rotational_amplitude_turns_counter_clockwise() {
        // Eq. 12 with Eq. 10's sign pattern (see `leg_swing`): V̌_ψ > 0 turns left.
        let config = cfg();
        let a = Amplitude {
            yaw: 0.5,
            ..Amplitude::ZERO
        };
        let start = leg_swing(Side::Left, zeta(config.swing_start_phase), &a, &config);
        let end = leg_swing(Side::Left, zeta(config.swing_end_phase), &a, &config);
        assert!(
            end.yaw > start.yaw,
            "swing foot lands toes-left of where it lifted"
        );
        // V pushout: toes outward on both sides.
        let l = leg_swing(Side::Left, 0.0, &a, &config);
        let r = leg_swing(Side::Right, 0.0, &a, &config);
        assert!(l.yaw > 0.0 && r.yaw < 0.0);
    }

    #[test]
    fn arms_swing_forward_with_the_opposite_leg() {
        let config = cfg();
        let a = Amplitude {
            x: 1.0,
            ..Amplitude::ZERO
        };
        for i in 0..200 {
            let mu0 = -PI + 2.0 * PI * i as f32 / 200.0;
            let mu1 = mu0 + 0.01;
            let dleg = leg_swing(Side::Left, zeta(left_leg_phase(mu1)), &a, &config).pitch
                - leg_swing(Side::Left, zeta(left_leg_phase(mu0)), &a, &config).pitch;
            let darm = arm_swing_pitch(zeta(left_leg_phase(mu1)), &a, &config)
                - arm_swing_pitch(zeta(left_leg_phase(mu0)), &a, &config);
            assert!(dleg * darm >= 0.0, "right arm moves with the left leg");
        }
    }

    proptest! {
        #[test]
        fn unit_swing_is_bounded_for_any_input(mu in any::<f32>(), k0 in any::<f32>(), k1 in any::<f32>()) {
            let z = unit_swing(mu, k0, k1);
            prop_assert!(z.is_finite() && (-1.0..=1.0).contains(&z));
            let z = unit_swing(mu, 0.6, PI - 0.25);
            prop_assert!(z.is_finite() && (-1.0..=1.0).contains(&z));
        }
    }
}
