//! What a run's log says beyond the summary: the footsteps footstep control commanded
//! against the ones the robot made, and the support exchanges.
//!
//! **Commanded footstep** of a step (support frame of that step, m): footstep control's
//! `c' + S'` — c' the LIPM prediction of the latency-compensated CoM state (telemetry
//! `com_predicted`) over the step time left T with the ZMP offset Z (telemetry
//! `step_time`, `zmp`; Z = 0 in the open loop), S' the footstep the amplitude A
//! realises by the controller's own model (`balance::footstep_from_amplitude`, the
//! inverse of Eqs. 32–33; in the open loop A = V̌, the nominal footstep). Evaluated on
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
use capture_step_core::footstep::reference::ReferenceShape;
use capture_step_core::footstep::{balance, lipm, reference};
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
pub fn footsteps(log: &[LogRow], shape: &ReferenceShape) -> Vec<Footstep> {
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
        let commanded = [f64::from(achievable.x + s.x), f64::from(achievable.y + s.y)];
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
