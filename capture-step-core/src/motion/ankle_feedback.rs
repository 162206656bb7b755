//! Ankle feedback of the trunk tilt (`motion.ankle_feedback`, off by default): both
//! feet's pitch and roll move by a PD law on the estimated trunk tilt, so that a foot on
//! the ground turns the leg and the trunk back toward the attitude the gait walks at.
//!
//! # Why
//! The paper's CPG is open loop: its joint targets ignore the trunk attitude. On a robot
//! whose compliant ankle servos are softer than the body's toppling stiffness m·g·h
//! (the simulated NimbRo-OP2-class model: two MX-106 at P = 32 per ankle, 89.6 N·m/rad,
//! against about 107 N·m/rad), a trunk that has started to lean keeps leaning, and the
//! open-loop gait falls within seconds whatever its parameters (`capture-step-sim/README.md`,
//! "Ankle feedback"). A servo P gain cannot be raised without losing the compliance the
//! framework is built for; feeding the tilt to the foot angles adds restoring torque
//! only where the trunk leaves its attitude. Attitude feedback to the foot angles is among
//! the corrective actions of NimbRo's later feedback gait (Allgeuer and Behnke,
//! "Omnidirectional bipedal walking with direct fused angle feedback mechanisms",
//! Humanoids 2016); this is a plain PD law written from that idea, not from their code or
//! their exact formulation.
//!
//! # The law
//! With e = the estimated tilt minus [`AnkleFeedback::reference_pitch`] /
//! [`AnkleFeedback::reference_roll`], shrunk by [`AnkleFeedback::deadband`], and ė the
//! estimated tilt's rate (a finite difference, low-passed with
//! [`AnkleFeedback::rate_time_constant`]), each foot angle moves by
//! `w·clamp(K_p·e + K_d·ė, ±max_correction)`, approached at most
//! [`AnkleFeedback::max_correction_rate`] per second (w the gait weight, so the halt pose
//! never moves). The Leg Interface's foot angles are relative to the trunk
//! ([`super::leg_interface`]): the world foot orientation is Ry(θ + foot pitch), so with
//! the foot flat on the ground a foot pitch raised by c turns the trunk by −c about the
//! foot — a forward lean (e > 0) is answered with the toes pressed down, which pushes the
//! body back; the same about x for roll.
//!
//! # The ZMP offset through the ankles ([`AnkleFeedback::zmp_gain`], off by default)
//! The paper passes only A and T to the motion generator (Section 6.4.4: "the ZMP is not
//! passed on to the Motion Generator"), trusting the step to place the centre of pressure
//! where Eqs. (27)–(29) chose Z. On a robot whose steps do not (`docs/paper-notes.md`,
//! N15) the model then counts on a push nothing makes. With `zmp_gain` = k > 0 the
//! correction also carries a feed-forward of Z: the foot pitch moves by k·Z_x and the foot
//! roll by −k·Z_y. A compliant position servo of stiffness K (N·m/rad) turns an angle
//! offset c of a flat foot into an ankle torque K·c, which moves the centre of pressure by
//! K·c / (m·g) under a robot of mass m, so k = m·g / K makes the centre of pressure move
//! by Z: toes pressed down (c > 0) push it forward, the roll's sign moves it toward −y.
//! The term shares the PD law's bound and slew limit, and is zero without a trusted
//! attitude (the estimate Z was computed from is then poor as well).
//!
//! Cost per tick when enabled: about 30 flops, no transcendental; when both gains and
//! `zmp_gain` are 0, one comparison.

use crate::config_error::{ConfigError, check};
use crate::math;
use crate::types::Zmp;

/// `motion.ankle_feedback.*`: the PD gains on the trunk tilt, the attitude it holds, the
/// feed-forward of the ZMP offset and the bounds. All three gains 0 (the default) turn it
/// off.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct AnkleFeedback {
    /// K_p: foot-angle correction per radian of tilt deviation beyond the dead band
    /// (dimensionless, [0, 3]).
    pub proportional_gain: f32,
    /// K_d: foot-angle correction per rad/s of tilt rate (s, [0, 1]).
    pub derivative_gain: f32,
    /// The estimated trunk pitch the gait walks at (rad, [−0.5, 0.5]; positive = leaning
    /// forward, the sign of `Telemetry::trunk_pitch`).
    pub reference_pitch: f32,
    /// The estimated trunk roll the gait walks at (rad, [−0.3, 0.3]; the right-hand rule
    /// about the trunk's x, the sign of `Telemetry::trunk_roll`).
    pub reference_roll: f32,
    /// Deviations up to this size do not count, beyond it only the excess (rad, [0, 0.3]):
    /// the trunk's own sway while walking should not move the feet.
    pub deadband: f32,
    /// Largest correction of a foot angle, per axis (rad, [0, 0.6]).
    pub max_correction: f32,
    /// Time constant of the first-order low-pass on the tilt rate (s, [0.001, 1]).
    pub rate_time_constant: f32,
    /// Fastest change of the correction (rad/s, [0.1, 100]): a jump of the estimated
    /// tilt moves the feet at most this fast, so the ankle targets stay continuous.
    pub max_correction_rate: f32,
    /// k: foot-angle correction per metre of the ZMP offset Z footstep control chose
    /// (rad/m, [0, 20]); pitch += k·Z_x, roll −= k·Z_y. m·g / K (robot mass m, one ankle
    /// axis's servo stiffness K in N·m/rad) realises Z through the ankle torque; 0 (the
    /// default) leaves Z to the steps, as the paper does.
    pub zmp_gain: f32,
}

impl Default for AnkleFeedback {
    fn default() -> Self {
        AnkleFeedback {
            proportional_gain: 0.0,
            derivative_gain: 0.0,
            reference_pitch: 0.0,
            reference_roll: 0.0,
            deadband: 0.02,
            max_correction: 0.3,
            rate_time_constant: 0.05,
            max_correction_rate: 5.0,
            zmp_gain: 0.0,
        }
    }
}

impl AnkleFeedback {
    /// Checks every parameter; the error names the first offending one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::range(
            "motion.ankle_feedback.proportional_gain",
            self.proportional_gain,
            0.0,
            3.0,
        )?;
        check::range(
            "motion.ankle_feedback.derivative_gain",
            self.derivative_gain,
            0.0,
            1.0,
        )?;
        check::range(
            "motion.ankle_feedback.reference_pitch",
            self.reference_pitch,
            -0.5,
            0.5,
        )?;
        check::range(
            "motion.ankle_feedback.reference_roll",
            self.reference_roll,
            -0.3,
            0.3,
        )?;
        check::range("motion.ankle_feedback.deadband", self.deadband, 0.0, 0.3)?;
        check::range(
            "motion.ankle_feedback.max_correction",
            self.max_correction,
            0.0,
            0.6,
        )?;
        check::range(
            "motion.ankle_feedback.rate_time_constant",
            self.rate_time_constant,
            0.001,
            1.0,
        )?;
        check::range(
            "motion.ankle_feedback.max_correction_rate",
            self.max_correction_rate,
            0.1,
            100.0,
        )?;
        check::range("motion.ankle_feedback.zmp_gain", self.zmp_gain, 0.0, 20.0)?;
        Ok(())
    }

    /// True when a gain is above zero.
    pub fn is_active(&self) -> bool {
        self.proportional_gain > 0.0 || self.derivative_gain > 0.0 || self.zmp_gain > 0.0
    }

    /// The foot-angle correction (rad, per axis, before the gait weight) for the
    /// estimated tilt, its rate and the ZMP offset Z (m, support frame):
    /// `clamp(K_p·e + K_d·ė + k·Z_x, ±max_correction)` in pitch and
    /// `clamp(K_p·e + K_d·ė − k·Z_y, ±max_correction)` in roll, e the deviation beyond
    /// the dead band. `None` (no trusted attitude) gives zero; a non-finite angle, rate
    /// or offset counts as the reference / zero, an offset beyond ±[`MAX_ZMP_OFFSET`] as
    /// that.
    pub fn correction(&self, tilt: Option<TrunkTilt>, rate: &TrunkTilt, zmp: Zmp) -> TrunkTilt {
        match tilt {
            Some(tilt) => TrunkTilt {
                roll: self.axis_correction(
                    tilt.roll,
                    self.reference_roll,
                    rate.roll,
                    -self.zmp_term(zmp.y),
                ),
                pitch: self.axis_correction(
                    tilt.pitch,
                    self.reference_pitch,
                    rate.pitch,
                    self.zmp_term(zmp.x),
                ),
            },
            None => TrunkTilt::ZERO,
        }
    }

    /// k·Z on one axis (rad), Z sanitised.
    fn zmp_term(&self, offset: f32) -> f32 {
        let offset = math::clamp(
            math::finite_or(offset, 0.0),
            -MAX_ZMP_OFFSET,
            MAX_ZMP_OFFSET,
        );
        self.zmp_gain * offset
    }

    fn axis_correction(&self, angle: f32, reference: f32, rate: f32, feed_forward: f32) -> f32 {
        let error = math::finite_or(angle, reference) - reference;
        let beyond = if error > self.deadband {
            error - self.deadband
        } else if error < -self.deadband {
            error + self.deadband
        } else {
            0.0
        };
        let rate = math::clamp(math::finite_or(rate, 0.0), -MAX_TILT_RATE, MAX_TILT_RATE);
        let correction =
            self.proportional_gain * beyond + self.derivative_gain * rate + feed_forward;
        math::clamp(correction, -self.max_correction, self.max_correction)
    }
}

/// A trunk attitude, its rate or a correction (rad or rad/s): roll about the trunk's x
/// (the right-hand rule), pitch about y (positive = leaning forward).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TrunkTilt {
    /// Roll (rad or rad/s).
    pub roll: f32,
    /// Pitch (rad or rad/s).
    pub pitch: f32,
}

impl TrunkTilt {
    /// Zero on both axes.
    pub const ZERO: TrunkTilt = TrunkTilt {
        roll: 0.0,
        pitch: 0.0,
    };
}

/// The tilt rate estimate is bounded here (rad/s), whatever the input.
pub const MAX_TILT_RATE: f32 = 10.0;

/// A ZMP offset fed forward is bounded here (m, per axis), whatever the input; footstep
/// control's own bounds are validated to at most this.
pub const MAX_ZMP_OFFSET: f32 = 0.5;

/// The ankle feedback's state: the tilt-rate estimator (a finite difference of
/// successive tilts, low-passed) and the correction last applied. Plain data, bounded
/// ([`MAX_TILT_RATE`], `max_correction`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct AnkleFeedbackState {
    last: Option<TrunkTilt>,
    rate: TrunkTilt,
    correction: TrunkTilt,
}

impl AnkleFeedbackState {
    /// The current rate estimate (rad/s).
    pub fn rate(&self) -> TrunkTilt {
        self.rate
    }

    /// One tick: `tilt` the estimated attitude (`None` or non-finite: forget, rate 0),
    /// `dt` the tick period (s; not positive: the rate holds), `time_constant` the
    /// low-pass's (s, > 0). After a steady ramp of slope r for n ticks the rate is
    /// r·(1 − (1 − b)ⁿ⁻¹), b = min(1, dt / time_constant).
    pub fn update(&mut self, tilt: Option<TrunkTilt>, dt: f32, time_constant: f32) {
        let tilt = tilt.filter(|t| t.roll.is_finite() && t.pitch.is_finite());
        match (tilt, self.last) {
            (Some(now), Some(last)) if dt > 0.0 => {
                let blend = math::clamp(dt / time_constant, 0.0, 1.0);
                let bound = MAX_TILT_RATE;
                let roll = math::clamp((now.roll - last.roll) / dt, -bound, bound);
                let pitch = math::clamp((now.pitch - last.pitch) / dt, -bound, bound);
                // Bounded again: the blend of two values within ±bound can round past
                // it (8.7673217 + 1·(−10 − 8.7673217) = −10.000001 in f32).
                let low_pass = |rate: f32, sample: f32| {
                    math::clamp(rate + blend * (sample - rate), -bound, bound)
                };
                self.rate.roll = low_pass(self.rate.roll, roll);
                self.rate.pitch = low_pass(self.rate.pitch, pitch);
            }
            (None, _) => self.rate = TrunkTilt::ZERO,
            _ => {}
        }
        self.last = tilt;
    }

    /// One tick of the whole feedback: the rate estimate ([`Self::update`]), the PD
    /// correction with the ZMP feed-forward ([`AnkleFeedback::correction`]), then at
    /// most `max_correction_rate`·dt of change from the last correction, bounded by
    /// ±`max_correction` (again: a step from one value within it to another can round
    /// past it). Returns the correction to apply (rad).
    pub fn step(
        &mut self,
        config: &AnkleFeedback,
        tilt: Option<TrunkTilt>,
        zmp: Zmp,
        dt: f32,
    ) -> TrunkTilt {
        self.update(tilt, dt, config.rate_time_constant);
        let target = config.correction(tilt, &self.rate, zmp);
        let dt = if dt > 0.0 { dt } else { 0.0 };
        let max_step = config.max_correction_rate * dt;
        let bound = config.max_correction;
        let approach =
            |from: f32, to: f32| math::clamp(math::approach(from, to, max_step), -bound, bound);
        self.correction = TrunkTilt {
            roll: approach(self.correction.roll, target.roll),
            pitch: approach(self.correction.pitch, target.pitch),
        };
        self.correction
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config_error::ConfigErrorReason;
    use capture_step_testkit::strategies::wild_f32;
    use proptest::prelude::*;

    fn on(proportional_gain: f32, derivative_gain: f32) -> AnkleFeedback {
        AnkleFeedback {
            proportional_gain,
            derivative_gain,
            reference_pitch: 0.08,
            reference_roll: -0.01,
            ..AnkleFeedback::default()
        }
    }

    fn tilt(roll: f32, pitch: f32) -> TrunkTilt {
        TrunkTilt { roll, pitch }
    }

    #[test]
    fn correction_is_the_pd_law_beyond_the_dead_band() {
        let f = on(0.5, 0.1);
        // Pitch 0.05 beyond the reference (0.03 beyond the 0.02 band), rate 0.3 rad/s:
        // 0.5·0.03 + 0.1·0.3 = 0.045. Roll 0.01 off the reference: inside the band, only
        // the rate −0.2 counts: 0.1·(−0.2) = −0.02.
        let c = f.correction(Some(tilt(0.0, 0.13)), &tilt(-0.2, 0.3), Zmp::default());
        assert!((c.pitch - 0.045).abs() < 1e-6, "{c:?}");
        assert!((c.roll + 0.02).abs() < 1e-6, "{c:?}");
        // Leaning back: the sign flips.
        let c = f.correction(Some(tilt(-0.01, 0.03)), &TrunkTilt::ZERO, Zmp::default());
        assert!((c.pitch - 0.5 * (0.03 - 0.08 + 0.02)).abs() < 1e-6, "{c:?}");
        assert_eq!(c.roll, 0.0);
        // Bounded by max_correction (0.3) on each axis.
        let c = f.correction(Some(tilt(-2.0, 2.0)), &tilt(-9.0, 9.0), Zmp::default());
        assert_eq!((c.roll, c.pitch), (-0.3, 0.3));
    }

    #[test]
    fn the_zmp_feed_forward_adds_k_times_z_with_the_pitch_and_roll_signs() {
        // Inside the dead band and at rest only the feed-forward counts: pitch k·Z_x,
        // roll −k·Z_y (k = 1.9 rad/m: 17.5 kg·9.81 m/s² over 89.6 N·m/rad ≈ 1.916).
        let f = AnkleFeedback {
            zmp_gain: 1.9,
            ..on(0.5, 0.1)
        };
        assert!(f.is_active());
        let level = Some(tilt(-0.01, 0.08));
        let c = f.correction(level, &TrunkTilt::ZERO, Zmp { x: 0.04, y: -0.02 });
        assert!((c.pitch - 1.9 * 0.04).abs() < 1e-6, "{c:?}");
        assert!((c.roll - 1.9 * 0.02).abs() < 1e-6, "{c:?}");
        // With a lean it adds to the PD law: 0.5·0.03 + 0.1·0.3 + 1.9·(−0.01).
        let c = f.correction(
            Some(tilt(-0.01, 0.13)),
            &tilt(0.0, 0.3),
            Zmp { x: -0.01, y: 0.0 },
        );
        assert!((c.pitch - (0.045 - 0.019)).abs() < 1e-6, "{c:?}");
        assert_eq!(c.roll, 0.0);
        // Only the feed-forward on: active, and bounded by max_correction (0.3), an
        // offset beyond MAX_ZMP_OFFSET counts as that, a non-finite one as zero.
        let only = AnkleFeedback {
            zmp_gain: 20.0,
            ..AnkleFeedback::default()
        };
        assert!(only.is_active());
        let c = only.correction(
            Some(TrunkTilt::ZERO),
            &TrunkTilt::ZERO,
            Zmp { x: 0.01, y: 0.01 },
        );
        assert!(
            (c.pitch - 0.2).abs() < 1e-6 && (c.roll + 0.2).abs() < 1e-6,
            "{c:?}"
        );
        let c = only.correction(
            Some(TrunkTilt::ZERO),
            &TrunkTilt::ZERO,
            Zmp { x: 1e30, y: -1.0 },
        );
        assert_eq!((c.roll, c.pitch), (0.3, 0.3));
        let small = AnkleFeedback {
            zmp_gain: 0.5,
            max_correction: 0.6,
            ..AnkleFeedback::default()
        };
        let c = small.correction(
            Some(TrunkTilt::ZERO),
            &TrunkTilt::ZERO,
            Zmp {
                x: 9.0,
                y: f32::NAN,
            },
        );
        assert_eq!((c.roll, c.pitch), (0.0, 0.5 * MAX_ZMP_OFFSET));
    }

    #[test]
    fn no_trusted_attitude_means_no_correction() {
        let f = AnkleFeedback {
            zmp_gain: 2.0,
            ..on(1.0, 0.2)
        };
        assert_eq!(
            f.correction(None, &tilt(1.0, 1.0), Zmp { x: 0.1, y: 0.1 }),
            TrunkTilt::ZERO
        );
        // A non-finite angle counts as the reference, a non-finite rate as zero.
        let c = f.correction(
            Some(tilt(f32::NAN, f32::INFINITY)),
            &tilt(f32::NAN, -f32::INFINITY),
            Zmp {
                x: f32::NAN,
                y: f32::INFINITY,
            },
        );
        assert_eq!(c, TrunkTilt::ZERO);
        // Off (both gains zero): zero whatever the tilt.
        let off = AnkleFeedback::default();
        assert!(!off.is_active());
        assert_eq!(
            off.correction(
                Some(tilt(0.4, -0.4)),
                &tilt(3.0, 3.0),
                Zmp { x: 0.2, y: -0.2 }
            ),
            TrunkTilt::ZERO
        );
    }

    #[test]
    fn tilt_rate_follows_the_first_order_closed_form() {
        // A steady pitch ramp of slope r: after n updates the rate is r·(1 − (1 − b)^(n−1)).
        let (r, dt, tau) = (0.4f32, 0.01f32, 0.05f32);
        let b = f64::from(dt / tau);
        let mut estimator = AnkleFeedbackState::default();
        for n in 1..=40u32 {
            let t = n as f32 * dt;
            estimator.update(Some(tilt(-0.5 * r * t, r * t)), dt, tau);
            let expected = f64::from(r) * (1.0 - libm::pow(1.0 - b, f64::from(n - 1)));
            let got = estimator.rate();
            assert!(
                (f64::from(got.pitch) - expected).abs() < 1e-4,
                "n {n}: {got:?} vs {expected}"
            );
            assert!(
                (f64::from(got.roll) + 0.5 * expected).abs() < 1e-4,
                "n {n}: {got:?}"
            );
        }
        // dt = 0 holds the rate; losing the attitude resets it.
        let held = estimator.rate();
        estimator.update(Some(tilt(0.0, 10.0)), 0.0, tau);
        assert_eq!(estimator.rate(), held);
        estimator.update(None, dt, tau);
        assert_eq!(estimator.rate(), TrunkTilt::ZERO);
        // After the reset the first sample only seeds the difference.
        estimator.update(Some(tilt(0.3, 0.3)), dt, tau);
        assert_eq!(estimator.rate(), TrunkTilt::ZERO);
    }

    #[test]
    fn the_correction_is_slew_limited_and_settles_on_the_pd_law() {
        let f = on(1.0, 0.0);
        let mut state = AnkleFeedbackState::default();
        let dt = 0.01;
        let lean = Some(tilt(-0.01, 0.08 + 0.25));
        let max_step = f.max_correction_rate * dt;
        let mut last = TrunkTilt::ZERO;
        for n in 1..=10 {
            let c = state.step(&f, lean, Zmp::default(), dt);
            assert!(
                (c.pitch - last.pitch).abs() <= max_step + 1e-7,
                "tick {n}: {c:?}"
            );
            // The target 1.0·(0.25 − 0.02) = 0.23 is reached after ⌈0.23 / 0.05⌉ = 5 ticks.
            let expected = if n < 5 { n as f32 * max_step } else { 0.23 };
            assert!((c.pitch - expected).abs() < 1e-6, "tick {n}: {c:?}");
            last = c;
        }
        // Losing the attitude: the correction returns to zero at the same rate.
        let c = state.step(&f, None, Zmp::default(), dt);
        assert!((c.pitch - (0.23 - max_step)).abs() < 1e-6, "{c:?}");
    }

    /// The case proptest found (CI, 2026-12-24): a full blend (dt ≫ the time constant)
    /// from a rate of 8.77 rad/s to a sample clamped at −10 rounded to −10.000001.
    #[test]
    fn a_full_blend_stays_within_the_rate_bound() {
        let mut estimator = AnkleFeedbackState::default();
        for (roll, pitch, dt) in [
            (0.0, 1e30, 0.0),
            (8.767_321_7e30, 1e30, 1e30),
            (f32::MIN, 0.0, 1.319_182e12),
        ] {
            estimator.update(Some(tilt(roll, pitch)), dt, 0.001);
            let rate = estimator.rate();
            assert!(rate.roll.is_finite() && rate.pitch.is_finite(), "{rate:?}");
            assert!(
                rate.roll.abs() <= MAX_TILT_RATE && rate.pitch.abs() <= MAX_TILT_RATE,
                "{rate:?}"
            );
        }
        assert_eq!(estimator.rate().roll, -MAX_TILT_RATE);
    }

    proptest! {
        #[test]
        fn tilt_rate_stays_finite_and_bounded(
            samples in proptest::collection::vec(
                (wild_f32(0.5), wild_f32(0.5), wild_f32(0.01), any::<bool>(), wild_f32(0.1), wild_f32(0.05)),
                1..60,
            ),
            tau in 0.001f32..1.0,
        ) {
            let f = AnkleFeedback { zmp_gain: 20.0, ..on(3.0, 1.0) };
            let mut estimator = AnkleFeedbackState::default();
            let mut stepped = AnkleFeedbackState::default();
            for (roll, pitch, dt, present, zmp_x, zmp_y) in samples {
                let input = present.then_some(tilt(roll, pitch));
                let zmp = Zmp { x: zmp_x, y: zmp_y };
                estimator.update(input, dt, tau);
                let rate = estimator.rate();
                prop_assert!(rate.roll.is_finite() && rate.pitch.is_finite());
                prop_assert!(rate.roll.abs() <= MAX_TILT_RATE && rate.pitch.abs() <= MAX_TILT_RATE);
                let c = f.correction(input, &rate, zmp);
                prop_assert!(c.roll.is_finite() && c.pitch.is_finite());
                prop_assert!(c.roll.abs() <= f.max_correction && c.pitch.abs() <= f.max_correction);
                let applied = stepped.step(&f, input, zmp, dt);
                prop_assert!(applied.roll.is_finite() && applied.pitch.is_finite());
                prop_assert!(applied.roll.abs() <= f.max_correction);
                prop_assert!(applied.pitch.abs() <= f.max_correction);
            }
        }
    }

    #[test]
    fn every_parameter_is_bounded_and_named() {
        type Breaker = fn(&mut AnkleFeedback, f32);
        let cases: [(Breaker, &str, f32, f32); 9] = [
            (
                |f, v| f.proportional_gain = v,
                "proportional_gain",
                -0.1,
                3.1,
            ),
            (|f, v| f.derivative_gain = v, "derivative_gain", -0.1, 1.1),
            (|f, v| f.reference_pitch = v, "reference_pitch", -0.6, 0.6),
            (|f, v| f.reference_roll = v, "reference_roll", -0.4, 0.4),
            (|f, v| f.deadband = v, "deadband", -0.01, 0.4),
            (|f, v| f.max_correction = v, "max_correction", -0.01, 0.7),
            (
                |f, v| f.rate_time_constant = v,
                "rate_time_constant",
                0.0,
                1.1,
            ),
            (
                |f, v| f.max_correction_rate = v,
                "max_correction_rate",
                0.05,
                101.0,
            ),
            (|f, v| f.zmp_gain = v, "zmp_gain", -0.1, 20.1),
        ];
        assert_eq!(AnkleFeedback::default().validate(), Ok(()));
        for (breaker, name, below, above) in cases {
            for value in [below, above, f32::NAN] {
                let mut f = on(1.0, 0.1);
                breaker(&mut f, value);
                let error = f.validate().expect_err(name);
                assert_eq!(
                    error.parameter.strip_prefix("motion.ankle_feedback."),
                    Some(name)
                );
                assert!(matches!(
                    error.reason,
                    ConfigErrorReason::OutOfRange { .. } | ConfigErrorReason::NotFinite
                ));
            }
        }
    }
}
