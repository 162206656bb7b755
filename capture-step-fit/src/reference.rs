//! The reference-trajectory parameters α, δ, ω, σ from the steps' endpoints.
//!
//! For each usable step k (a settled command, a directly following step in the same
//! log) the exchange time t*_k is found from the continuity of the CoM velocity: the
//! fitted pendulum of step k and that of step k+1 must have the same velocity at the
//! exchange (the support-foot frames of consecutive steps are taken as parallel),
//! searched within [last row of k, first row of k+1]. The end-of-step state of step k
//! is its pendulum at t*_k, relative to the pendulum base.
//!
//! - α: the (robust) mean lateral apex distance √(p0² − (v0/C_y)²) of the steps' lateral
//!   orbits (Eq. 18: the apex of an orbit of energy E lies at √(−2E)/C); C_y is the one
//!   C, or the lateral one if the fit is per axis.
//! - δ, ω: (robust) linear least squares of the lateral exchange distance λ·y(t*) =
//!   δ + u·(ω − δ), u = |V̌_y| on a leading step (λ = sgn V̌_y), 0 otherwise (Eq. 21).
//! - σ: (robust) least squares through the origin of the sagittal exchange location
//!   x(t*) = V̌_x·σ (Eq. 22).
//!
//! Every one of these regressions over per-step values is robust (Tukey's bisquare by
//! iterative reweighting, `linear_least_squares`): steps that have not yet reached
//! the gait's limit cycle after a command change — the open-loop gait can take
//! several steps — carry no weight.

use crate::error::{FitError, Location};
use crate::pendulum::{AxisStart, MAD_TO_STD, lipm, median_abs, tukey_weight};
use crate::segment::Step;
use crate::{FitOptions, Log};
use nalgebra::{DMatrix, DVector};

/// The end of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Endpoint {
    /// Exchange time, s (log time).
    pub time: f64,
    /// End-of-step state relative to the pendulum base (x, ẋ, y, ẏ).
    pub state: [f64; 4],
}

/// The exchange time between step `k` (ending) and `next`, by velocity continuity;
/// `c` = (C_x, C_y).
pub(crate) fn exchange(
    c: [f64; 2],
    k: (&Step, &[AxisStart; 2]),
    next: (&Step, &[AxisStart; 2]),
    window: (f64, f64),
) -> Endpoint {
    let eval = |(step, st): (&Step, &[AxisStart; 2]), t: f64| {
        let x = lipm(c[0], st[0], t - step.t_ref);
        let y = lipm(c[1], st[1], t - step.t_ref);
        [x[0], x[1], y[0], y[1]]
    };
    let mut t = 0.5 * (window.0 + window.1);
    for _ in 0..4 {
        let a = eval(k, t);
        let b = eval(next, t);
        let dv = [a[1] - b[1], a[3] - b[3]];
        // d(Δv_a)/dt = C_a²·Δp_a.
        let da = [c[0] * c[0] * (a[0] - b[0]), c[1] * c[1] * (a[2] - b[2])];
        let norm = da[0] * da[0] + da[1] * da[1];
        if norm <= 1e-12 {
            break;
        }
        t = (t - (dv[0] * da[0] + dv[1] * da[1]) / norm).clamp(window.0, window.1);
    }
    Endpoint {
        time: t,
        state: eval(k, t),
    }
}

/// One estimated parameter.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its standard uncertainty (1σ).
    pub std: f64,
}

/// α, δ, ω, σ with their statistical variances (before propagating C and b).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ReferenceValues {
    pub values: [f64; 4],
    pub variances: [f64; 4],
    pub counts: [usize; 4],
}

/// Per-step inputs to the reference fit.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StepEnd {
    pub support: f64,
    pub command: [f64; 3],
    pub apex: Option<f64>,
    pub end: Option<Endpoint>,
}

/// Computes every usable step's apex and endpoint for the pendulum constants
/// `c` = (C_x, C_y) (the apex is lateral: it uses C_y).
pub(crate) fn step_ends(
    c: [f64; 2],
    steps: &[Step],
    starts: &[[AxisStart; 2]],
    logs: &[Log],
) -> Vec<StepEnd> {
    steps
        .iter()
        .enumerate()
        .map(|(k, step)| {
            let lambda = step.support as f64;
            let [p0, v0] = starts[k][1];
            let q = p0 * p0 - (v0 / c[1]) * (v0 / c[1]);
            let apex = (q > 0.0 && lambda * p0 > 0.0).then(|| libm::sqrt(q));
            let end = step.next.map(|n| {
                let samples = &logs[step.log].samples;
                let window = (
                    samples[step.run_rows.end - 1].time,
                    samples[steps[n].run_rows.start].time,
                );
                exchange(c, (step, &starts[k]), (&steps[n], &starts[n]), window)
            });
            StepEnd {
                support: lambda,
                command: step.command,
                apex,
                end,
            }
        })
        .collect()
}

/// Which steps the reference parameters use.
pub(crate) fn usable(step: &Step) -> bool {
    step.settled && step.command_constant && step.next.is_some()
}

/// α, δ, ω, σ from the step ends of the usable steps.
pub(crate) fn estimate(steps: &[Step], ends: &[StepEnd]) -> Result<ReferenceValues, FitError> {
    let chosen: Vec<&StepEnd> = steps
        .iter()
        .zip(ends)
        .filter(|(s, _)| usable(s))
        .map(|(_, e)| e)
        .collect();
    // α.
    let apexes: Vec<f64> = chosen.iter().filter_map(|e| e.apex).collect();
    if apexes.len() < 2 {
        return Err(FitError::NotIdentifiable {
            parameter: "alpha",
            reason: format!(
                "{} usable step(s) with a lateral apex; the lateral CoM must swing between the feet",
                apexes.len()
            ),
        });
    }
    let ones = DMatrix::from_element(apexes.len(), 1, 1.0);
    let (a, acov) = linear_least_squares(&ones, &DVector::from_column_slice(&apexes), "alpha")?;
    let (alpha, alpha_var) = (a[0], acov[(0, 0)]);

    // δ, ω.
    let lateral: Vec<(f64, f64)> = chosen
        .iter()
        .filter_map(|e| {
            let end = e.end?;
            let vy = e.command[1];
            let leading = vy != 0.0 && (vy > 0.0) == (e.support > 0.0);
            let u = if leading { vy.abs() } else { 0.0 };
            Some((u, e.support * end.state[2]))
        })
        .collect();
    let leading = lateral.iter().filter(|(u, _)| *u > 0.0).count();
    let trailing = lateral.len() - leading;
    if leading == 0 {
        return Err(FitError::NotIdentifiable {
            parameter: "omega",
            reason: "no settled step walking sideways (cmd_y ≠ 0): log the robot walking sideways"
                .into(),
        });
    }
    if trailing == 0 || lateral.len() < 3 {
        return Err(FitError::NotIdentifiable {
            parameter: "delta",
            reason: "need steps with the support exchange at δ (walking in place, or the trailing steps of sideways walking)".into(),
        });
    }
    let m = lateral.len();
    let x = DMatrix::from_fn(m, 2, |i, j| if j == 0 { 1.0 } else { lateral[i].0 });
    let y = DVector::from_iterator(m, lateral.iter().map(|p| p.1));
    let (beta, cov) = linear_least_squares(&x, &y, "delta/omega")?;
    let delta = beta[0];
    let omega = beta[0] + beta[1];
    let delta_var = cov[(0, 0)];
    let omega_var = cov[(0, 0)] + cov[(1, 1)] + 2.0 * cov[(0, 1)];

    // σ.
    let sagittal: Vec<(f64, f64)> = chosen
        .iter()
        .filter_map(|e| Some((e.command[0], e.end?.state[0])))
        .collect();
    if !sagittal.iter().any(|(v, _)| *v != 0.0) {
        return Err(FitError::NotIdentifiable {
            parameter: "sigma",
            reason: "no settled step walking forward or backward (cmd_x ≠ 0): log the robot walking forward".into(),
        });
    }
    let ms = sagittal.len();
    let xs = DMatrix::from_fn(ms, 1, |i, _| sagittal[i].0);
    let ys = DVector::from_iterator(ms, sagittal.iter().map(|p| p.1));
    let (s, scov) = linear_least_squares(&xs, &ys, "sigma")?;
    Ok(ReferenceValues {
        values: [alpha, delta, omega, s[0]],
        variances: [alpha_var, delta_var, omega_var, scov[(0, 0)]],
        counts: [apexes.len(), m, m, ms],
    })
}

/// Weighted least squares (SVD solve, `nalgebra`) of X·β ≈ y with row weights `w`.
fn weighted_solve(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    w: &DVector<f64>,
    what: &str,
) -> Result<DVector<f64>, FitError> {
    let sw = w.map(libm::sqrt);
    let mut xw = x.clone();
    for (i, mut row) in xw.row_iter_mut().enumerate() {
        row *= sw[i];
    }
    let yw = y.component_mul(&sw);
    xw.svd(true, true)
        .solve(&yw, 1e-12)
        .map_err(|e| FitError::Numerical(format!("{what}: {e}")))
}

/// Robust linear least squares X·β ≈ y over per-step values: ordinary least squares,
/// then Tukey's bisquare (c = 4.685, scale 1.4826·MAD of the residuals) by iterative
/// reweighting, so that a step that had not yet reached the gait's limit cycle (after
/// a command change) or a bad exchange estimate carries no weight. Covariance:
/// s²(XᵀWX)⁻¹ with s² = Σwr²/(n_w − p), n_w the rows with weight > 0.
pub(crate) fn linear_least_squares(
    x: &DMatrix<f64>,
    y: &DVector<f64>,
    what: &str,
) -> Result<(DVector<f64>, DMatrix<f64>), FitError> {
    let (m, p) = x.shape();
    if m <= p {
        return Err(FitError::TooFewSteps {
            at: Location::new("(all logs)", None, None),
            found: m,
            needed: p + 1,
            what: format!("the {what} regression"),
        });
    }
    let normal = |w: &DVector<f64>| {
        let mut xtwx = DMatrix::zeros(p, p);
        for (i, row) in x.row_iter().enumerate() {
            xtwx += w[i] * row.transpose() * row;
        }
        xtwx
    };
    // The scale never falls below the data's own rounding (noise-free logs: the MAD of
    // many exact residuals would be 0 and reject everything else).
    let floor = (1e-6 * y.amax()).max(1e-12);
    let mut w = DVector::from_element(m, 1.0);
    let mut beta = weighted_solve(x, y, &w, what)?;
    for _ in 0..30 {
        let r = y - x * &beta;
        let scale = (MAD_TO_STD * median_abs(r.iter().copied())).max(floor);
        let next = r.map(|ri| tukey_weight(ri / scale));
        // Keep the previous weights if these would leave fewer rows than parameters
        // or a direction of X without data (e.g. every forward step rejected).
        let spans = normal(&next).cholesky().is_some_and(|c| {
            let d = c.l().diagonal();
            d.iter().all(|v| *v > 1e-9 * d.amax())
        });
        if next.iter().filter(|v| **v > 0.0).count() <= p || !spans {
            break;
        }
        w = next;
        let b = weighted_solve(x, y, &w, what)?;
        let change = (&b - &beta).amax();
        beta = b;
        if change < 1e-12 {
            break;
        }
    }
    let r = y - x * &beta;
    let n_w = w.iter().filter(|v| **v > 0.0).count();
    if n_w <= p {
        return Err(FitError::TooFewSteps {
            at: Location::new("(all logs)", None, None),
            found: n_w,
            needed: p + 1,
            what: format!("the {what} regression (steps with weight)"),
        });
    }
    let s2 = r
        .iter()
        .zip(w.iter())
        .map(|(ri, wi)| wi * ri * ri)
        .sum::<f64>()
        / (n_w - p) as f64;
    let inv = normal(&w)
        .try_inverse()
        .ok_or_else(|| FitError::Numerical(format!("singular {what} regression")))?;
    Ok((beta, inv * s2))
}

/// Per-command step counts; an error names the first line with a command that has
/// fewer usable steps than `options.min_steps_per_command`.
pub(crate) fn check_steps_per_command(
    steps: &[Step],
    logs: &[Log],
    options: &FitOptions,
) -> Result<Vec<([f64; 3], usize)>, FitError> {
    let mut commands: Vec<([f64; 3], usize, usize, usize)> = Vec::new(); // command, count, log, line
    // Commands seen only in steps during which the command changed (a ramp) are not
    // calibration commands and are not counted.
    for step in steps.iter().filter(|s| s.command_constant) {
        let first = &logs[step.log].samples[step.run_rows.start];
        let entry = commands.iter_mut().find(|c| c.0 == step.command);
        let count = usize::from(usable(step));
        match entry {
            Some(e) => e.1 += count,
            None => commands.push((step.command, count, step.log, first.line as usize)),
        }
    }
    for (command, count, log, line) in &commands {
        if *count < options.min_steps_per_command {
            return Err(FitError::TooFewSteps {
                at: Location::new(&logs[*log].name, Some(*line as u64), Some("cmd_x")),
                found: *count,
                needed: options.min_steps_per_command,
                what: format!(
                    "command ({}, {}, {}): steps after it settled ({} step(s)) with a following step",
                    command[0], command[1], command[2], options.settle_steps
                ),
            });
        }
    }
    Ok(commands.into_iter().map(|c| (c.0, c.1)).collect())
}
