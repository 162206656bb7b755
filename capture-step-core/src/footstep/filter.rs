//! Section 6.3: the predictive filter (Eqs. 24–26, Fig. 8).
//!
//! - **rx**: the CoM state measured by state estimation this tick;
//! - **mx**: a model state, advanced by the LIPM each tick and blended with rx;
//! - **tx**: mx predicted by the latency l; this is what balance control sees.
//!
//! [`FootstepController`](super::FootstepController) uses the blend (Eqs. 24–26,
//! `PredictiveFilter::correct`) but carries mx and predicts tx along the commanded
//! periods itself, across support exchanges (`docs/paper-notes.md`, "Latency and the
//! support exchange"). Fig. 8 within one support phase, as printed
//! (`PredictiveFilter::update` and `latency_prediction`), is built for the tests only:
//! they check the blend against it.

use super::config::FootstepConfig;
#[cfg(test)]
use super::lipm;
use super::lipm::PendulumConstants;
use crate::math;
use crate::types::ComState;
#[cfg(test)]
use crate::types::Zmp;

/// Parameters of the predictive filter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct FilterParams {
    /// C of each axis, 1/s.
    pub(crate) pendulum_constant: PendulumConstants,
    /// k of Eq. (26): blend gain per unit of ‖rx − mx‖ (1/(m or m/s)).
    pub(crate) gain: f32,
    /// ε of Eq. (25): step-noise suppression time, s.
    pub(crate) step_noise_time: f32,
    /// l: latency compensated by the prediction tx, s.
    pub(crate) latency: f32,
    /// b_min: the smallest blend factor outside the step-noise window (extension, see
    /// [`blend_factor`]), 1.
    pub(crate) min_blend: f32,
}

/// The predictive filter's share of the configuration.
impl FootstepConfig {
    /// The parameters of the predictive filter.
    pub(crate) fn filter_params(&self) -> FilterParams {
        FilterParams {
            pendulum_constant: self.shape().constants(),
            gain: self.filter_gain,
            step_noise_time: self.step_noise_time,
            latency: self.latency,
            min_blend: self.filter_min_blend,
        }
    }
}

/// Eq. (25): step-noise suppression f_s = 1 − exp(−max(t_s − ε, 0)² / (2ε²)),
/// 0 right after a support exchange, rising to 1; `time_since_exchange` = t_s in s.
pub fn step_noise_suppression(time_since_exchange: f32, step_noise_time: f32) -> f32 {
    let late = (time_since_exchange - step_noise_time).max(0.0);
    let eps2 = 2.0 * step_noise_time * step_noise_time;
    1.0 - math::exp(-(late * late) / eps2)
}

/// Eq. (26): deviation factor f_d = k·‖rx − mx‖ (unbounded as printed).
pub fn deviation_factor(gain: f32, measured: &ComState, model: &ComState) -> f32 {
    gain * measured.distance(model)
}

/// The blend factor of Eq. (24): b = f_s·clamp(f_d, b_min, 1).
///
/// The paper writes b = f_s·f_d and requires b ∈ [0, 1]; Eq. (26) is unbounded, so f_d
/// is clamped at 1. It is also floored at b_min: the LIPM model is unstable (its
/// divergent component grows by e^{Cρ} per tick), so with b → 0 as mx → rx a model
/// left to itself drifts off until the blending balances the growth, at an error of
/// about Cρ/k (0.04 at the paper's numbers) even with perfect measurements. Any
/// b_min > 1 − e^{−Cρ} makes the rx–mx loop contract. b_min = 0 is the printed filter.
/// NaN maps to 0 (keep the model).
pub fn blend_factor(step_noise: f32, deviation: f32, min_blend: f32) -> f32 {
    let fd = if deviation.is_nan() {
        0.0
    } else {
        math::clamp(deviation, min_blend, 1.0)
    };
    math::clamp(step_noise * fd, 0.0, 1.0)
}

/// Eq. (24): mx ← b·rx + (1 − b)·mx.
pub fn blend(measured: &ComState, model: &ComState, b: f32) -> ComState {
    let mix = |r: f32, m: f32| b * r + (1.0 - b) * m;
    ComState {
        x: mix(measured.x, model.x),
        vx: mix(measured.vx, model.vx),
        y: mix(measured.y, model.y),
        vy: mix(measured.vy, model.vy),
    }
}

/// The filter's output for one tick (Fig. 8 as printed; tests only).
#[cfg(test)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct FilterOutput {
    /// mx after blending, support frame.
    pub(crate) model: ComState,
    /// tx: mx predicted by the latency, support frame. Input of balance control.
    pub(crate) predicted: ComState,
    /// The blend factor b used this tick.
    pub(crate) blend: f32,
    /// True if rx was not finite and the model coasted without it.
    pub(crate) measurement_rejected: bool,
}

/// The predictive filter's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) struct PredictiveFilter {
    model: ComState,
    time_since_exchange: f32,
    initialised: bool,
}

impl PredictiveFilter {
    /// A filter that takes its first measurement as the model state.
    pub const fn new() -> Self {
        PredictiveFilter {
            model: ComState {
                x: 0.0,
                vx: 0.0,
                y: 0.0,
                vy: 0.0,
            },
            time_since_exchange: 0.0,
            initialised: false,
        }
    }

    /// Forgets the model; the next measurement is taken as it is.
    pub(crate) fn reset(&mut self) {
        *self = PredictiveFilter::new();
    }

    /// Time since the last support exchange t_s, s.
    #[cfg(test)]
    pub(crate) fn time_since_exchange(&self) -> f32 {
        self.time_since_exchange
    }

    /// Relocation at a support exchange: re-expresses mx in the frame of the new
    /// support foot, which lies at `new_support_origin` (m) in the old support frame,
    /// and restarts t_s. Velocities are unchanged (the frames are parallel).
    pub(crate) fn relocate(&mut self, new_support_origin_x: f32, new_support_origin_y: f32) {
        self.model.x -= new_support_origin_x;
        self.model.y -= new_support_origin_y;
        self.time_since_exchange = 0.0;
    }

    /// Replaces the model state mx (after carrying it along the timeline); a model that
    /// is not initialised stays uninitialised.
    pub(crate) fn set_model(&mut self, model: ComState) {
        if self.initialised {
            self.model = model;
        }
    }

    /// Shifts the model's position by (−x, −y) (m) without touching t_s: a correction
    /// of where the current support foot lies.
    pub(crate) fn relocate_model_only(&mut self, x: f32, y: f32) {
        self.model.x -= x;
        self.model.y -= y;
    }

    /// Advances t_s by `t` seconds (saturating).
    pub(crate) fn advance_clock(&mut self, t: f32) {
        if t.is_finite() && t > 0.0 {
            self.time_since_exchange = (self.time_since_exchange + t).min(1.0e3);
        }
    }

    /// Restarts t_s (a support exchange was crossed).
    pub(crate) fn restart_clock(&mut self) {
        self.time_since_exchange = 0.0;
    }

    #[cfg(test)]
    /// Advances the model state mx by `t` seconds of the LIPM with ZMP offset `zmp`
    /// (Eq. 20), and t_s with it. A model that is not initialised stays as it is.
    pub(crate) fn advance(&mut self, pendulum_constant: PendulumConstants, zmp: &Zmp, t: f32) {
        if self.initialised {
            self.model = lipm::predict(pendulum_constant, &self.model, zmp, t);
        }
        self.time_since_exchange = (self.time_since_exchange + t).min(1.0e3);
    }

    /// Eqs. (24)–(26): blends the measurement rx into the model, mx ← b·rx + (1 − b)·mx,
    /// with b = clamp(f_s·f_d, 0, 1). The first finite measurement initialises mx. A
    /// non-finite rx is rejected (the model coasts); a model that became non-finite is
    /// replaced by rx (or zero). Returns the blend factor and whether rx was rejected.
    pub(crate) fn correct(&mut self, params: &FilterParams, measured: &ComState) -> (f32, bool) {
        let measurement_ok = measured.is_finite();
        if !self.initialised || !self.model.is_finite() {
            self.model = if measurement_ok {
                *measured
            } else {
                ComState::default()
            };
            self.initialised = measurement_ok;
            return (if measurement_ok { 1.0 } else { 0.0 }, !measurement_ok);
        }
        if !measurement_ok {
            return (0.0, true);
        }
        let fs = step_noise_suppression(self.time_since_exchange, params.step_noise_time);
        let fd = deviation_factor(params.gain, measured, &self.model);
        let b = blend_factor(fs, fd, params.min_blend);
        self.model = blend(measured, &self.model, b);
        (b, false)
    }

    #[cfg(test)]
    /// The block tx: mx predicted by the latency l with ZMP offset `zmp`.
    pub(crate) fn latency_prediction(&self, params: &FilterParams, zmp: &Zmp) -> ComState {
        lipm::predict(params.pendulum_constant, &self.model, zmp, params.latency)
    }

    #[cfg(test)]
    /// One tick of Fig. 8 without a support exchange: advance mx by `dt` (s) under
    /// `zmp`, blend rx in, predict tx.
    pub(crate) fn update(
        &mut self,
        params: &FilterParams,
        measured: &ComState,
        zmp: &Zmp,
        dt: f32,
    ) -> FilterOutput {
        self.advance(params.pendulum_constant, zmp, dt);
        let (blend, measurement_rejected) = self.correct(params, measured);
        FilterOutput {
            model: self.model,
            predicted: self.latency_prediction(params, zmp),
            blend,
            measurement_rejected,
        }
    }

    /// The model state mx.
    pub(crate) fn model(&self) -> &ComState {
        &self.model
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: FilterParams = FilterParams {
        pendulum_constant: PendulumConstants::uniform(1.995),
        gain: 0.5,
        step_noise_time: 0.07,
        latency: 0.05,
        min_blend: 0.05,
    };

    #[test]
    fn step_noise_suppression_rises_from_zero_to_one() {
        assert_eq!(step_noise_suppression(0.0, 0.07), 0.0);
        assert_eq!(step_noise_suppression(0.07, 0.07), 0.0);
        let mut last = 0.0;
        for i in 0..100 {
            let f = step_noise_suppression(0.07 + i as f32 * 0.01, 0.07);
            assert!(f >= last && f <= 1.0);
            last = f;
        }
        assert!(last > 0.999);
    }

    #[test]
    fn blend_factor_is_clamped() {
        assert_eq!(blend_factor(1.0, 5.0, 0.0), 1.0);
        assert_eq!(blend_factor(0.5, 0.5, 0.0), 0.25);
        assert_eq!(blend_factor(f32::NAN, 1.0, 0.0), 0.0);
        assert_eq!(blend_factor(1.0, f32::NAN, 0.1), 0.0);
        assert_eq!(blend_factor(1.0, -1.0, 0.0), 0.0);
        // The floor applies outside the step-noise window only.
        assert_eq!(blend_factor(1.0, 1e-6, 0.05), 0.05);
        assert_eq!(blend_factor(0.0, 1e-6, 0.05), 0.0);
    }

    #[test]
    fn an_exact_model_is_not_disturbed_and_tx_predicts_the_latency() {
        let mut f = PredictiveFilter::new();
        let zmp = Zmp { x: 0.01, y: -0.01 };
        let mut truth = ComState {
            x: -0.05,
            vx: 0.3,
            y: 0.19,
            vy: -0.1,
        };
        for _ in 0..40 {
            let out = f.update(&P, &truth, &zmp, 0.01);
            let ahead = lipm::predict(PendulumConstants::uniform(1.995), &truth, &zmp, 0.05);
            assert!(out.model.distance(&truth) < 1e-4);
            assert!(out.predicted.distance(&ahead) < 1e-4);
            truth = lipm::predict(PendulumConstants::uniform(1.995), &truth, &zmp, 0.01);
        }
    }

    #[test]
    fn the_model_follows_a_jump_in_the_measurement() {
        let mut f = PredictiveFilter::new();
        let zero = Zmp::default();
        let mut truth = ComState {
            x: 0.0,
            vx: 0.2,
            y: 0.18,
            vy: 0.0,
        };
        f.update(&P, &truth, &zero, 0.01);
        for _ in 0..20 {
            truth = lipm::predict(PendulumConstants::uniform(1.995), &truth, &zero, 0.01);
            f.update(&P, &truth, &zero, 0.01);
        }
        // A push: +0.5 m/s.
        truth.vx += 0.5;
        let before = f.update(&P, &truth, &zero, 0.01).model;
        let mut err = (before.vx - truth.vx).abs();
        assert!(err > 0.2, "one tick does not take the whole jump (b < 1)");
        for _ in 0..100 {
            truth = lipm::predict(PendulumConstants::uniform(1.995), &truth, &zero, 0.01);
            let m = f.update(&P, &truth, &zero, 0.01).model;
            let e = (m.vx - truth.vx).abs();
            assert!(e <= err + 1e-4, "the error never grows");
            err = e;
        }
        assert!(err < 0.05, "converges: {err}");
    }

    #[test]
    fn the_floor_keeps_an_unstable_model_on_the_measurement() {
        // A model that is off by a tiny amount diverges with the LIPM unless blended.
        for (min_blend, should_track) in [(0.0f32, false), (0.05, true)] {
            let params = FilterParams {
                min_blend,
                gain: 0.5,
                ..P
            };
            let mut f = PredictiveFilter::new();
            let zero = Zmp::default();
            // Truth: a pendulum passing over the base; the model starts 1 mm off.
            let mut truth = ComState {
                x: -0.1,
                vx: 0.2005,
                y: 0.0,
                vy: 0.0,
            };
            f.update(
                &params,
                &ComState {
                    x: truth.x + 0.001,
                    ..truth
                },
                &zero,
                0.01,
            );
            f.relocate(0.0, 0.0);
            let mut worst = 0.0f32;
            for _ in 0..150 {
                truth = lipm::predict(PendulumConstants::uniform(1.995), &truth, &zero, 0.01);
                let m = f.update(&params, &truth, &zero, 0.01).model;
                worst = worst.max(m.distance(&truth));
            }
            let last = f.model().distance(&truth);
            assert_eq!(
                last < 1e-4,
                should_track,
                "b_min={min_blend}: error {last} (worst {worst})"
            );
        }
    }

    #[test]
    fn relocation_moves_the_model_into_the_new_frame() {
        let mut f = PredictiveFilter::new();
        let zero = Zmp::default();
        let c = ComState {
            x: 0.06,
            vx: 0.25,
            y: 0.2,
            vy: 0.05,
        };
        f.update(&P, &c, &zero, 0.01);
        f.relocate(0.12, 0.4);
        assert_eq!(f.time_since_exchange(), 0.0);
        // Right after the exchange f_s = 0: the model is used, expressed in the new frame.
        let rx = ComState {
            x: c.x - 0.12,
            y: c.y - 0.4,
            ..c
        };
        let out = f.update(&P, &rx, &zero, 0.0);
        assert_eq!(out.blend, 0.0);
        assert!(out.model.distance(&rx) < 1e-6);
    }

    #[test]
    fn non_finite_measurements_are_rejected_and_the_model_coasts() {
        let mut f = PredictiveFilter::new();
        let zero = Zmp::default();
        let c = ComState {
            x: 0.0,
            vx: 0.1,
            y: 0.18,
            vy: 0.0,
        };
        f.update(&P, &c, &zero, 0.01);
        let bad = ComState { x: f32::NAN, ..c };
        let out = f.update(&P, &bad, &zero, 0.01);
        assert!(out.measurement_rejected && out.model.is_finite() && out.predicted.is_finite());
        let out = f.update(&P, &c, &zero, 0.01);
        assert!(!out.measurement_rejected);
        // Never initialised with good data: a defined zero state.
        let mut g = PredictiveFilter::new();
        let out = g.update(&P, &bad, &zero, 0.01);
        assert!(out.model.is_finite());
    }
}
