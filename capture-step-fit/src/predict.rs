//! How well a pendulum predicts the end of each step from its start (issue 9, "what
//! must be shown" 2): for every fitted step, the observed CoM state on its first row
//! is propagated with the LIPM (Eqs. 14–15, constant C — or one per axis, C_x and C_y —
//! pendulum base at the CoM offset) to the time of its last row and compared with the observed state there.
//!
//! Rows whose residual against the fitted pendulum exceeds Tukey's cut-off in any
//! channel (the spikes after an exchange) are skipped: the first and last rows used are
//! the first and last clean ones. The observations are used as they are, so the RMSE
//! includes the log's noise amplified by the prediction.

use crate::log::Log;
use crate::pendulum::{TUKEY_C, lipm};
use crate::{FitReport, StepReport};

/// The prediction error of one pendulum over all steps.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PredictionError {
    /// The pendulum constant used, 1/s: both axes', or the lateral one if
    /// `sagittal_pendulum_constant` is set.
    pub pendulum_constant: f64,
    /// The sagittal pendulum constant used, 1/s, if the sagittal axis had its own
    /// (absent from the JSON otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sagittal_pendulum_constant: Option<f64>,
    /// The pendulum base (CoM offset) used, m.
    pub offset: [f64; 2],
    /// RMS over steps of the end-of-step position error, per axis (x, y), m.
    pub position_rmse: [f64; 2],
    /// RMS over steps of the end-of-step velocity error, per axis (x, y), m/s.
    pub velocity_rmse: [f64; 2],
    /// Steps evaluated.
    pub steps: usize,
}

fn clean(report: &FitReport, step: &StepReport, t: f64, com: &[f64; 4]) -> bool {
    let c = report.pendulum_constants();
    let s = step.state_at_t_ref;
    let x = lipm(c[0], [s[0], s[1]], t - step.t_ref);
    let y = lipm(c[1], [s[2], s[3]], t - step.t_ref);
    let model = [
        x[0] + report.com_offset.x.value,
        x[1],
        y[0] + report.com_offset.y.value,
        y[1],
    ];
    let scales = [
        report.noise.com_x,
        report.noise.com_vx,
        report.noise.com_y,
        report.noise.com_vy,
    ];
    (0..4).all(|ch| ((com[ch] - model[ch]) / scales[ch]).abs() < TUKEY_C)
}

/// The prediction error of the pendulum (C = `pendulum_constant` on both axes, base
/// at `offset`) over the steps of `report` (fitted from `logs`).
pub fn prediction_error(
    logs: &[Log],
    report: &FitReport,
    pendulum_constant: f64,
    offset: [f64; 2],
) -> PredictionError {
    prediction_error_with(logs, report, pendulum_constant, None, offset)
}

/// [`prediction_error`] with a sagittal pendulum constant of its own, as the core's
/// configuration has them: `pendulum_constant` is C_y (and C_x if
/// `sagittal_pendulum_constant` is `None`), `sagittal_pendulum_constant` C_x.
pub fn prediction_error_with(
    logs: &[Log],
    report: &FitReport,
    pendulum_constant: f64,
    sagittal_pendulum_constant: Option<f64>,
    offset: [f64; 2],
) -> PredictionError {
    let c = [
        sagittal_pendulum_constant.unwrap_or(pendulum_constant),
        pendulum_constant,
    ];
    let mut sums = [0.0f64; 4];
    let mut steps = 0usize;
    for step in &report.steps {
        let Some(log) = logs.iter().find(|l| l.name == step.log) else {
            continue;
        };
        let rows: Vec<_> = log
            .samples
            .iter()
            .filter(|s| s.line >= step.lines[0] && s.line <= step.lines[1])
            .filter(|s| clean(report, step, s.time, &s.com))
            .collect();
        let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
            continue;
        };
        let t = last.time - first.time;
        if t <= 0.0 || !c.iter().all(|c| *c > 0.0 && c.is_finite()) {
            continue;
        }
        let x = lipm(c[0], [first.com[0] - offset[0], first.com[1]], t);
        let y = lipm(c[1], [first.com[2] - offset[1], first.com[3]], t);
        let err = [
            x[0] + offset[0] - last.com[0],
            y[0] + offset[1] - last.com[2],
            x[1] - last.com[1],
            y[1] - last.com[3],
        ];
        for (s, e) in sums.iter_mut().zip(err) {
            *s += e * e;
        }
        steps += 1;
    }
    let n = steps.max(1) as f64;
    let r = |i: usize| libm::sqrt(sums[i] / n);
    PredictionError {
        pendulum_constant,
        sagittal_pendulum_constant,
        offset,
        position_rmse: [r(0), r(1)],
        velocity_rmse: [r(2), r(3)],
        steps,
    }
}
