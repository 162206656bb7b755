//! What a run's log says beyond the summary: the footsteps footstep control commanded
//! against the ones the robot made, and the support exchanges.
//!
//! **Commanded footstep** of a step (support frame of that step, m): footstep control's
//! `c' + S'` — c' the LIPM prediction of the latency-compensated CoM state (telemetry
//! `com_predicted`) over the step time left T with the ZMP offset Z (telemetry
//! `step_time`, `zmp`; Z = 0 in the open loop), S' the footstep the amplitude A
//! realises by the controller's own model (`balance::footstep_from_amplitude`, the
//! inverse of Eqs. 32–33; in the open loop A = V̌, the nominal footstep), brought within
//! the step limits as the controller brings it (`|x| ≤ max_sagittal_step`, `λy` within
//! [`min_step_width`, `max_step_width`]: a prediction over a long T — 2 s when the
//! lateral tipping guard holds the step — grows as cosh(C·T), the landing does not,
//! and the unclamped figure once averaged 216 m). Evaluated on
//! the step's last tick before state estimation reports the exchange (usually T = 0
//! there; where the exchange is reported early, c' is the prediction over the T left).
//!
//! **Realised footstep**: on the first tick after the exchange, the old support foot
//! (now the swing foot, still planted) in the new support frame is (a, b, ψ_o) (log
//! columns `foot_x, foot_y, foot_yaw`, true poses); the new foot in the old support
//! frame is ψ = −ψ_o, (x, y) = −R(ψ)(a, b) (as `capture-step-fit` computes it).
//!
//! Only steps whose last and first ticks are both in mode `walking` count.

use crate::log::LogRow;
use capture_step_core::Mode;
use capture_step_core::footstep::{FootstepConfig, balance, lipm, reference};
use capture_step_core::types::{Amplitude, Command};
use serde::Serialize;

/// One step's commanded and realised footstep (support frame of the step, m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Footstep {
    /// Time of the exchange tick, s.
    pub time: f64,
    /// The step's support foot: +1 right, −1 left.
    pub support: f32,
    /// Commanded `c' + S'`, (x, y), m.
    pub commanded: [f64; 2],
    /// Realised, (x, y), m.
    pub realised: [f64; 2],
}

/// Commanded vs realised footsteps over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FootstepError {
    /// Steps compared.
    pub steps: usize,
    /// Mean Euclidean distance realised − commanded, m.
    pub mean_m: f64,
    /// Mean |realised − commanded| along x, m.
    pub mean_abs_x_m: f64,
    /// Mean |realised − commanded| along y, m.
    pub mean_abs_y_m: f64,
}

/// The footsteps of a log (see the module documentation).
pub fn footsteps(log: &[LogRow], config: &FootstepConfig) -> Vec<Footstep> {
    let shape = &config.shape();
    let mut out = Vec::new();
    for pair in log.windows(2) {
        let (last, first) = (&pair[0], &pair[1]);
        let (a, b) = (&last.telemetry, &first.telemetry);
        if a.support == b.support || a.mode != Mode::Walking || b.mode != Mode::Walking {
            continue;
        }
        let achievable = lipm::predict(shape.constants(), &a.com_predicted, &a.zmp, a.step_time);
        let command: Command = a.command;
        let amplitude: Amplitude = a.amplitude;
        let nominal = reference::reference_trajectory(shape, &command, a.support);
        let s = balance::footstep_from_amplitude(shape, &command, &nominal, &amplitude);
        let commanded = within_step_limits(
            config,
            [f64::from(achievable.x + s.x), f64::from(achievable.y + s.y)],
            f64::from(a.support.sign()),
        );
        let [fa, fb, psi_o] = first.truth.swing_foot;
        let psi = -psi_o;
        let (sn, cs) = (libm::sin(psi), libm::cos(psi));
        let realised = [-(cs * fa - sn * fb), -(sn * fa + cs * fb)];
        if commanded
            .iter()
            .chain(realised.iter())
            .all(|v| v.is_finite())
        {
            out.push(Footstep {
                time: first.time,
                support: a.support.sign(),
                commanded,
                realised,
            });
        }
    }
    out
}

/// A landing (x, y) relative to the support foot λ brought within the step limits:
/// |x| ≤ `max_sagittal_step`, λy ∈ [`min_step_width`, `max_step_width`] (what the
/// controller does to the footstep it commands). Non-finite input stays non-finite (the
/// caller drops it).
fn within_step_limits(config: &FootstepConfig, landing: [f64; 2], lambda: f64) -> [f64; 2] {
    let max_x = f64::from(config.max_sagittal_step);
    let (min_w, max_w) = (
        f64::from(config.min_step_width),
        f64::from(config.max_step_width),
    );
    let [x, y] = landing;
    if !(x.is_finite() && y.is_finite()) {
        return landing;
    }
    [
        x.clamp(-max_x, max_x),
        lambda * (lambda * y).clamp(min_w, max_w),
    ]
}

/// The mean error of `steps`, realised − commanded.
pub fn footstep_error(steps: &[Footstep]) -> FootstepError {
    if steps.is_empty() {
        return FootstepError::default();
    }
    let n = steps.len() as f64;
    let (mut d, mut ex, mut ey) = (0.0, 0.0, 0.0);
    for s in steps {
        let dx = s.realised[0] - s.commanded[0];
        let dy = s.realised[1] - s.commanded[1];
        d += libm::sqrt(dx * dx + dy * dy);
        ex += dx.abs();
        ey += dy.abs();
    }
    FootstepError {
        steps: steps.len(),
        mean_m: d / n,
        mean_abs_x_m: ex / n,
        mean_abs_y_m: ey / n,
    }
}

/// Ground-truth support exchanges: the indices of the log rows where `true_support`
/// changes.
pub fn true_exchanges(log: &[LogRow]) -> Vec<usize> {
    log.windows(2)
        .enumerate()
        .filter(|(_, p)| p[0].truth.support != p[1].truth.support)
        .map(|(i, _)| i + 1)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::within_step_limits;
    use capture_step_core::footstep::FootstepConfig;

    #[test]
    fn the_commanded_landing_is_limited_as_the_controller_limits_it() {
        let cfg = FootstepConfig::default();
        let (mx, wmin, wmax) = (
            f64::from(cfg.max_sagittal_step),
            f64::from(cfg.min_step_width),
            f64::from(cfg.max_step_width),
        );
        // A 2 s prediction's landing, hundreds of metres away, lands at the limits.
        assert_eq!(within_step_limits(&cfg, [216.0, -300.0], 1.0), [mx, wmin]);
        assert_eq!(within_step_limits(&cfg, [-216.0, 300.0], 1.0), [-mx, wmax]);
        // Left support (λ = −1): the new foot lies at −y.
        assert_eq!(within_step_limits(&cfg, [0.0, 300.0], -1.0), [0.0, -wmin]);
        assert_eq!(within_step_limits(&cfg, [0.0, -300.0], -1.0), [0.0, -wmax]);
        // Inside the limits nothing changes.
        let inside = [0.5 * mx, 0.5 * (wmin + wmax)];
        assert_eq!(within_step_limits(&cfg, inside, 1.0), inside);
        assert!(within_step_limits(&cfg, [f64::NAN, 0.0], 1.0)[0].is_nan());
    }
}
