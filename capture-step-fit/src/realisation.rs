//! The other half of the calibration (issue item 4): the footstep the gait realises
//! per unit of swing amplitude A, from the optional `foot_*` (and `amp_*`) columns.
//!
//! At every exchange from step k to k+1, the first row of step k+1 holds the old
//! support foot (now the swing foot, still planted) in the new support frame,
//! (a, b, ψ_o); the realised footstep — the new foot in the old support frame — is
//! then ψ = −ψ_o, (x, y) = −R(ψ)(a, b). The amplitude is the `amp_*` columns on the
//! last row of step k, or V̌ when they are absent (the open loop, A = V̌).
//!
//! Fitted by linear least squares (`nalgebra`), over the settled steps:
//! - sagittal: F_x = k_x·A_x + e_x;
//! - lateral: λF_y = w₀ + k_lead·u_lead + k_trail·u_trail, u = |A_y| on leading
//!   (λ = sgn V̌_y) resp. trailing steps; the sideways travel per cycle per unit A_y
//!   is k_lead − k_trail;
//! - yaw: F_ψ = k_ψ·A_ψ + e_ψ.
//!
//! The controller's assumption (Eqs. 21–22 with the inverse of Eqs. 32–33,
//! `balance::footstep_from_amplitude`, the footstep relative to the CoM at the
//! exchange): F_x = σ(V̌_x + A_x), λF_y = 2|ξ_y| + λ(A_y − V̌_y)(ω − δ) — in the open
//! loop 2σ per unit A_x, a width 2δ, 2(ω − δ) per unit |A_y| on the leading step and
//! 0 on the trailing one. It assumes nothing about yaw.

use crate::error::FitError;
use crate::log::Log;
use crate::reference::{Estimate, linear_least_squares, usable};
use crate::segment::Step;
use nalgebra::{DMatrix, DVector};

/// One direction's realised footstep per unit amplitude.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DirectionRealisation {
    /// Realised footstep per unit amplitude (m, or rad for yaw).
    pub per_unit: Estimate,
    /// Realised footstep at zero amplitude.
    pub intercept: Estimate,
    /// What the controller assumes per unit amplitude (with the fitted pendulum), if
    /// it models this direction.
    pub assumed_per_unit: Option<f64>,
    /// RMS of realised − the controller's assumed footstep, over the steps (before).
    pub rms_error_assumed: Option<f64>,
    /// RMS of realised − the fitted relation (after: what remains once the assumption
    /// is the fitted relation).
    pub rms_error_fitted: f64,
    /// Steps used.
    pub steps: usize,
}

/// The lateral footstep: width and per-unit growth on leading and trailing steps.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LateralRealisation {
    /// w₀: the realised foot-to-foot width at A_y = 0, m.
    pub width: Estimate,
    /// Width per unit |A_y| on the leading step, m.
    pub leading_per_unit: Option<Estimate>,
    /// Width per unit |A_y| on the trailing step, m.
    pub trailing_per_unit: Option<Estimate>,
    /// Sideways travel per cycle (leading + trailing step) per unit A_y, m.
    pub travel_per_cycle_per_unit: Option<Estimate>,
    /// The controller's assumptions: width 2δ, leading 2(ω − δ), trailing 0, travel
    /// 2(ω − δ), m.
    pub assumed: [f64; 4],
    /// RMS of realised − assumed λF_y (before), m.
    pub rms_error_assumed: f64,
    /// RMS of realised − fitted λF_y (after), m.
    pub rms_error_fitted: f64,
    /// Steps used.
    pub steps: usize,
}

/// The realised footstep per unit amplitude, per direction (each absent when the logs
/// do not excite it).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Realisation {
    /// True if every step's amplitude is its command (A = V̌: open-loop logs, or no
    /// `amp_*` columns) — what the controller's assumed relations, written per unit
    /// A, presuppose.
    pub open_loop: bool,
    /// Sagittal.
    pub sagittal: Option<DirectionRealisation>,
    /// Lateral.
    pub lateral: Option<LateralRealisation>,
    /// Rotational (yaw, rad per unit A_ψ).
    pub yaw: Option<DirectionRealisation>,
}

struct Row {
    lambda: f64,
    command: [f64; 3],
    amplitude: [f64; 3],
    footstep: [f64; 3],
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    libm::sqrt(s / n.max(1) as f64)
}

fn estimate(beta: &DVector<f64>, cov: &DMatrix<f64>, i: usize) -> Estimate {
    Estimate {
        value: beta[i],
        std: libm::sqrt(cov[(i, i)].max(0.0)),
    }
}

/// Fits a line y = k·a + e; `None` if `a` takes fewer than two distinct values.
fn line(a: &[f64], y: &[f64]) -> Option<(DVector<f64>, DMatrix<f64>, f64)> {
    let distinct = a.iter().any(|v| (v - a[0]).abs() > 1e-9);
    if !distinct || a.len() < 3 {
        return None;
    }
    let x = DMatrix::from_fn(a.len(), 2, |i, j| if j == 0 { a[i] } else { 1.0 });
    let yv = DVector::from_column_slice(y);
    let (beta, cov) = linear_least_squares(&x, &yv, "footstep").ok()?;
    let resid = rms((0..a.len()).map(|i| y[i] - beta[0] * a[i] - beta[1]));
    Some((beta, cov, resid))
}

/// The realised footsteps, if the logs have the `foot_x`, `foot_y` columns.
pub(crate) fn fit(
    steps: &[Step],
    logs: &[Log],
    shape: [f64; 3], // σ, δ, ω
) -> Result<Option<Realisation>, FitError> {
    let [sigma, delta, omega] = shape;
    let mut rows = Vec::new();
    for step in steps.iter().filter(|s| usable(s)) {
        let Some(next) = step.next else { continue };
        let samples = &logs[step.log].samples;
        let first_next = &samples[steps[next].run_rows.start];
        let Some([a, b, psi_o]) = first_next.foot else {
            continue;
        };
        let psi = -psi_o;
        let (s, c) = (libm::sin(psi), libm::cos(psi));
        let footstep = [-(c * a - s * b), -(s * a + c * b), psi];
        let last = &samples[step.run_rows.end - 1];
        rows.push(Row {
            lambda: step.support as f64,
            command: step.command,
            amplitude: last.amplitude.unwrap_or(step.command),
            footstep,
        });
    }
    if rows.is_empty() {
        return Ok(None);
    }
    // Sagittal.
    let ax: Vec<f64> = rows.iter().map(|r| r.amplitude[0]).collect();
    let fx: Vec<f64> = rows.iter().map(|r| r.footstep[0]).collect();
    let sagittal = line(&ax, &fx).map(|(beta, cov, resid)| DirectionRealisation {
        per_unit: estimate(&beta, &cov, 0),
        intercept: estimate(&beta, &cov, 1),
        assumed_per_unit: Some(2.0 * sigma),
        rms_error_assumed: Some(rms(rows
            .iter()
            .map(|r| r.footstep[0] - sigma * (r.command[0] + r.amplitude[0])))),
        rms_error_fitted: resid,
        steps: rows.len(),
    });
    // Yaw.
    let apsi: Vec<f64> = rows.iter().map(|r| r.amplitude[2]).collect();
    let fpsi: Vec<f64> = rows.iter().map(|r| r.footstep[2]).collect();
    let yaw = line(&apsi, &fpsi).map(|(beta, cov, resid)| DirectionRealisation {
        per_unit: estimate(&beta, &cov, 0),
        intercept: estimate(&beta, &cov, 1),
        assumed_per_unit: None,
        rms_error_assumed: None,
        rms_error_fitted: resid,
        steps: rows.len(),
    });
    // Lateral.
    let leading = |r: &Row| r.command[1] != 0.0 && (r.command[1] > 0.0) == (r.lambda > 0.0);
    let u_lead: Vec<f64> = rows
        .iter()
        .map(|r| {
            if leading(r) {
                r.amplitude[1].abs()
            } else {
                0.0
            }
        })
        .collect();
    let u_trail: Vec<f64> = rows
        .iter()
        .map(|r| {
            if leading(r) {
                0.0
            } else {
                r.amplitude[1].abs()
            }
        })
        .collect();
    let width: Vec<f64> = rows.iter().map(|r| r.lambda * r.footstep[1]).collect();
    let assumed_width = |r: &Row| {
        let nominal = if leading(r) {
            delta + r.command[1].abs() * (omega - delta)
        } else {
            delta
        };
        2.0 * nominal + r.lambda * (r.amplitude[1] - r.command[1]) * (omega - delta)
    };
    let rms_error_assumed = rms(rows.iter().zip(&width).map(|(r, w)| w - assumed_width(r)));
    let has_lead = u_lead.iter().any(|u| *u > 0.0);
    let has_trail = u_trail.iter().any(|u| *u > 0.0);
    let mut columns: Vec<&[f64]> = Vec::new();
    if has_lead {
        columns.push(&u_lead);
    }
    if has_trail {
        columns.push(&u_trail);
    }
    let m = rows.len();
    let x = DMatrix::from_fn(m, 1 + columns.len(), |i, j| {
        if j == 0 { 1.0 } else { columns[j - 1][i] }
    });
    let y = DVector::from_column_slice(&width);
    let lateral = match linear_least_squares(&x, &y, "lateral footstep") {
        Ok((beta, cov)) => {
            let resid = rms((0..m).map(|i| y[i] - (x.row(i) * &beta)[(0, 0)]));
            let lead = has_lead.then(|| estimate(&beta, &cov, 1));
            let ti = 1 + usize::from(has_lead);
            let trail = has_trail.then(|| estimate(&beta, &cov, ti));
            let travel = match (has_lead, has_trail) {
                (true, true) => Some(Estimate {
                    value: beta[1] - beta[2],
                    std: libm::sqrt((cov[(1, 1)] + cov[(2, 2)] - 2.0 * cov[(1, 2)]).max(0.0)),
                }),
                (true, false) => lead,
                _ => None,
            };
            Some(LateralRealisation {
                width: estimate(&beta, &cov, 0),
                leading_per_unit: lead,
                trailing_per_unit: trail,
                travel_per_cycle_per_unit: travel,
                assumed: [
                    2.0 * delta,
                    2.0 * (omega - delta),
                    0.0,
                    2.0 * (omega - delta),
                ],
                rms_error_assumed,
                rms_error_fitted: resid,
                steps: m,
            })
        }
        Err(_) => None,
    };
    let open_loop = rows.iter().all(|r| {
        r.amplitude
            .iter()
            .zip(&r.command)
            .all(|(a, c)| (a - c).abs() <= 1e-6)
    });
    Ok(Some(Realisation {
        open_loop,
        sagittal,
        lateral,
        yaw,
    }))
}

/// Scales the motion generator's swing gains so that, to first order (a CPG whose
/// step grows linearly with its gain), the gait realises what footstep control
/// assumes: K8 (`motion.sagittal_swing_gain`) by 2σ / k_x and K5
/// (`motion.lateral_swing_gain`) by 2(ω − δ) / (k_lead − k_trail). A gain is changed
/// only if its realised per-unit value is positive and more than 3 standard
/// uncertainties from zero. Returns a note per change.
pub fn scale_swing_gains(
    config: &mut capture_step_core::Config,
    realisation: &Realisation,
) -> Vec<String> {
    let mut notes = Vec::new();
    let significant = |e: &Estimate| e.value > 0.0 && e.value > 3.0 * e.std;
    if let Some(s) = &realisation.sagittal {
        if let (true, Some(assumed)) = (significant(&s.per_unit), s.assumed_per_unit) {
            let factor = assumed / s.per_unit.value;
            let old = config.motion.sagittal_swing_gain;
            config.motion.sagittal_swing_gain = (old as f64 * factor) as f32;
            notes.push(format!(
                "motion.sagittal_swing_gain {old} -> {} (realised {:.4} m per unit A_x, assumed {:.4})",
                config.motion.sagittal_swing_gain, s.per_unit.value, assumed
            ));
        }
    }
    if let Some(l) = &realisation.lateral {
        if let Some(travel) = l.travel_per_cycle_per_unit.filter(significant) {
            let factor = l.assumed[3] / travel.value;
            let old = config.motion.lateral_swing_gain;
            config.motion.lateral_swing_gain = (old as f64 * factor) as f32;
            notes.push(format!(
                "motion.lateral_swing_gain {old} -> {} (realised {:.4} m per cycle per unit A_y, assumed {:.4})",
                config.motion.lateral_swing_gain, travel.value, l.assumed[3]
            ));
        }
    }
    notes
}
