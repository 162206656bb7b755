//! Fit the capture-step pendulum to logs of a robot walking open loop — the paper's
//! calibration step (Missura, Bennewitz, Behnke 2020, Sections 6.1–6.2, Fig. 5) as a
//! library and a command-line tool.
//!
//! The paper never hand-tunes the pendulum constant C (ẍ = C²x, Eq. 13) or the
//! reference-trajectory parameters α, δ, ω, σ (Eqs. 21–23): it fits them to the CoM
//! trajectory of the robot walking with the open-loop CPG. This crate does that from
//! one or more CSV logs ([`log::REQUIRED_COLUMNS`]) and writes the fitted values, each
//! with an uncertainty, the residuals per step, and a configuration file the
//! controller loads as it is.
//!
//! It is a crate of its own (host-side, `std`) rather than a module of the MuJoCo
//! simulator so that a team can fit the logs of their **real robot** without building
//! MuJoCo; the simulator's `fit` subcommand calls [`fit_files`] and
//! [`write_outputs`].
//!
//! ```no_run
//! use capture_step_fit::{FitOptions, fit_files, fitted_config};
//! let report = fit_files(&["walk.csv".as_ref()], &FitOptions::default())?;
//! println!("C = {} ± {} 1/s", report.c.value, report.c.std);
//! let config = fitted_config(&capture_step_core::Config::default(), &report, true);
//! # Ok::<(), capture_step_fit::FitError>(())
//! ```
//!
//! # Method
//! 1. Cut every log into steps at the support exchanges (a change of `support`); the
//!    first and last run of a log are incomplete and dropped.
//! 2. Fit one C and one CoM offset b = (b_x, b_y) shared by all steps, and a free
//!    start state per step and axis, to the positions *and* velocities (Eqs. 14–15) —
//!    see [`pendulum`] for the model, the variable-projection
//!    Levenberg–Marquardt solver and the robust weighting (Huber, then Tukey's
//!    bisquare; the spikes of the first ticks after an exchange get weight 0). With
//!    [`FitOptions::per_axis_pendulum`] (`--per-axis-pendulum`) each axis gets its own
//!    C — sagittal C_x, lateral C_y, the core's `footstep.sagittal_pendulum_constant`
//!    and `footstep.pendulum_constant` (docs/paper-notes.md, N12) — for robots whose
//!    sagittal CoM does not swing like the lateral pendulum; every later step then
//!    uses each axis's own C (α the lateral C_y).
//! 3. Find every step's exchange instant and end-of-step state, and fit α, δ, ω, σ
//!    to them across commands (see [`reference`](mod@crate::reference)).
//! 4. Uncertainties: C (or C_x and C_y) and b from the Gauss–Newton covariance
//!    s²(J̃ᵀJ̃)⁻¹ at the solution (J̃ the projected Jacobian, s² the residual variance of the
//!    standardised weighted residuals); α, δ, ω, σ from the scatter of the per-step
//!    values about their fitted relation (OLS covariance scaled by the residual
//!    variance), plus C's and b's covariance propagated through them by central
//!    differences.
//! 5. Optionally, the footstep the gait realises per unit amplitude, from the
//!    optional `foot_*`/`amp_*` columns ([`realisation`]), and a Fig. 5-style SVG per
//!    log ([`plot::plot_log`]).
//!
//! # Outputs
//! [`FitReport`] serialises to the JSON report (`C`, `alpha`, `delta`, `omega`,
//! `sigma` each `{"value", "std"}`; per axis `C` is the lateral C_y and `C_x` is added,
//! absent otherwise); [`fitted_config`] and [`config_toml`] give the
//! whole `capture_step_core::Config` (base configuration with `footstep.pendulum_constant`,
//! `sagittal_pendulum_constant` (0, or C_x per axis),
//! `lateral_apex_distance`, `min_lateral_exchange`, `max_lateral_exchange`,
//! `sagittal_exchange` and `estimation.com_offset_x/y` replaced) as TOML that
//! `toml::from_str::<capture_step_core::Config>` reads as it is; [`write_outputs`]
//! writes both. The crate's README has the CSV schema, the measured accuracy and the
//! timing.

#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod cli;
pub mod error;
pub mod log;
pub mod pendulum;
pub mod plot;
pub mod predict;
pub mod realisation;
pub mod reference;
pub mod segment;

pub use error::{FitError, Location};
pub use log::{Log, OPTIONAL_COLUMNS, REQUIRED_COLUMNS, Sample, read_log, read_log_from_reader};
pub use predict::{PredictionError, prediction_error};
pub use realisation::{Realisation, scale_swing_gains};
pub use reference::Estimate;

use segment::Step;
use std::path::Path;

/// Options of the fit. [`Default`] is what the command-line tool uses.
#[derive(Clone, Debug, PartialEq)]
pub struct FitOptions {
    /// Rows to drop at the start of every step (hard trimming on top of the robust
    /// weighting). Default 0: the robust weights alone handle the exchange spikes.
    pub skip_after_exchange: usize,
    /// A step with fewer rows (after trimming) is not used. Default 6.
    pub min_samples_per_step: usize,
    /// Steps after a command change before a step counts for α, δ, ω, σ (the gait
    /// needs them to reach its new orbit). Default 2.
    pub settle_steps: usize,
    /// Each command in the logs needs at least this many usable steps. Default 3.
    pub min_steps_per_command: usize,
    /// Delay of the velocity column behind the position column, s (e.g. 0.02 for the
    /// core's 5-sample velocity window at 100 Hz, if the log does not compensate it).
    /// Default 0.
    pub velocity_delay: f64,
    /// The range searched for the starting value of C, 1/s. Default [0.3, 30].
    pub c_range: [f64; 2],
    /// Include every row's residuals in the report (large). Default false.
    pub residual_samples: bool,
    /// Fit one pendulum constant per axis, C_x (sagittal) and C_y (lateral), instead
    /// of the paper's one C for both (docs/paper-notes.md, N12). The axes then
    /// decouple: each has its own (ln C_a, b_a) and its steps' start states, each C
    /// its own grid start (scored by that axis's channels) and uncertainty, both kept
    /// inside `c_range`. The report then has `c` = C_y and `c_x` = C_x. Default false:
    /// one C, bit for bit the fit without this option.
    pub per_axis_pendulum: bool,
    /// Take ω from the footstep the gait realises instead of from the CoM at the
    /// exchange: ω = δ + k_lead/2, k_lead the realised widening of the leading step
    /// per unit |A_y| ([`realisation`]). Footstep control turns a lateral footstep
    /// into A_y through ω − δ (the inverse of Eq. 33 assumes 2(ω − δ) per unit on the
    /// leading step), so this makes that assumption the gait's own. For a gait whose
    /// CoM exchange distance does not widen when it walks sideways (the fitted ω is
    /// then at or below δ and the configuration invalid) it is the only ω that
    /// validates. Needs the optional `foot_x`, `foot_y` columns and sideways walking.
    /// The report keeps the CoM's value as `omega_from_exchange`. Default false.
    pub omega_from_footstep: bool,
    /// Take σ from the footstep the gait realises instead of from the CoM at the
    /// exchange: σ = k_x/2, k_x the realised foot-to-foot step per unit A_x
    /// ([`realisation`]). Footstep control turns a sagittal footstep into A_x through σ
    /// (Eq. 32; the open loop is assumed to step 2σ per unit), so this makes that
    /// assumption the gait's own — the sagittal counterpart of `omega_from_footstep`.
    /// For a gait whose CoM at the exchange lies *behind* the support foot when it walks
    /// forward (σ from the CoM < 0, which does not validate) it is the only σ that does.
    /// Needs `foot_x`, `foot_y` and forward or backward walking. The report keeps the
    /// CoM's value as `sigma_from_exchange`. Default false.
    pub sigma_from_footstep: bool,
    /// Take C from the gait's step time instead of from the CoM trajectory's curvature:
    /// C = 2·acosh(δ/α)/T, T the (10 %-trimmed) mean duration of the logs' settled
    /// in-place steps — the C with which the fitted lateral orbit (apex α, exchange δ)
    /// takes as long as the gait's steps do. Footstep control times every step with it
    /// (Eqs. 16, 28; the open loop steps at the nominal 2·acosh(δ/α)/C, rounded up to
    /// whole control periods), so a C whose orbit is slower or faster than the gait
    /// retimes the gait it was fitted on. With
    /// [`per_axis_pendulum`](Self::per_axis_pendulum) it replaces the lateral C_y. The
    /// report keeps the trajectory's C as `c_from_trajectory`; the prediction error is
    /// the written C's. Needs in-place steps. Default false.
    pub c_from_step_time: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            skip_after_exchange: 0,
            min_samples_per_step: 6,
            settle_steps: 2,
            min_steps_per_command: 3,
            velocity_delay: 0.0,
            c_range: [0.3, 30.0],
            residual_samples: false,
            per_axis_pendulum: false,
            omega_from_footstep: false,
            sigma_from_footstep: false,
            c_from_step_time: false,
        }
    }
}

/// The gait's in-place step duration ([`FitOptions::c_from_step_time`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StepTime {
    /// The 10 %-trimmed mean duration between consecutive support exchanges, s, and its
    /// standard error.
    pub duration: Estimate,
    /// The steps it is the mean of (after trimming).
    pub steps: usize,
}

/// The fitted CoM offset b: the logged CoM minus the pendulum's CoM, support frame, m.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ComOffset {
    /// Sagittal, m.
    pub x: Estimate,
    /// Lateral, m.
    pub y: Estimate,
}

/// Robust noise scales of the residuals (1.4826·MAD), per channel.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct NoiseScales {
    /// m.
    pub com_x: f64,
    /// m/s.
    pub com_vx: f64,
    /// m.
    pub com_y: f64,
    /// m/s.
    pub com_vy: f64,
}

/// The residuals of one channel over one step.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ChannelResiduals {
    /// Root mean square over all rows.
    pub rms: f64,
    /// Root mean square over the rows with a non-zero robust weight.
    pub rms_inliers: f64,
    /// Largest |residual|.
    pub max_abs: f64,
    /// Rows the robust weighting rejected (weight 0).
    pub rejected: usize,
    /// Every row's residual (observation − fitted pendulum), if asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples: Option<Vec<f64>>,
}

/// One step of the fit.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StepReport {
    /// The log it comes from.
    pub log: String,
    /// First and last line of the step in that log.
    pub lines: [u64; 2],
    /// λ: +1 right, −1 left.
    pub support: i8,
    /// V̌ on the step's last row.
    pub command: [f64; 3],
    /// Time of the first and last row, s.
    pub time: [f64; 2],
    /// Rows used.
    pub samples: usize,
    /// True if the step entered the fit of α, δ, ω, σ.
    pub used_for_reference: bool,
    /// True if the step was left out of the shared fit of C and b as a whole: its
    /// residuals, worst channel, were more than 5 χ² standard deviations above the
    /// median step's (its CoM did not move like the pendulum about the ankle).
    pub pendulum_outlier: bool,
    /// The pendulum's state (x, ẋ, y, ẏ) at `t_ref`, relative to the pendulum base.
    pub state_at_t_ref: [f64; 4],
    /// The time of that state (the mean time of the step's rows), s.
    pub t_ref: f64,
    /// Residuals per channel: `com_x`, `com_vx`, `com_y`, `com_vy`.
    pub residuals: [ChannelResiduals; 4],
    /// The lateral apex distance of the step's orbit, m (if it has one).
    pub apex: Option<f64>,
    /// The estimated support-exchange instant at the end of the step, s.
    pub exchange_time: Option<f64>,
    /// The end-of-step state (x, ẋ, y, ẏ) relative to the pendulum base.
    pub end_state: Option<[f64; 4]>,
    /// λ·y_end − (δ + u(ω − δ)): the lateral exchange distance's residual, m.
    pub lateral_exchange_residual: Option<f64>,
    /// x_end − V̌_x·σ: the sagittal exchange location's residual, m.
    pub sagittal_exchange_residual: Option<f64>,
}

/// How many usable steps a command had.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CommandSummary {
    /// V̌.
    pub command: [f64; 3],
    /// Steps used for α, δ, ω, σ.
    pub usable_steps: usize,
}

/// Totals of the fit.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// The logs, in input order.
    pub logs: Vec<String>,
    /// Rows read.
    pub rows: usize,
    /// Steps fitted (complete runs of one support).
    pub steps: usize,
    /// Steps used for α (apex), δ/ω and σ (endpoints).
    pub steps_used: [usize; 4],
    /// Steps left out of the shared fit as a whole (`pendulum_outlier`).
    pub steps_rejected: usize,
    /// Residuals the robust weighting rejected (weight 0), all channels.
    pub rejected: usize,
    /// Residuals with a weight below 1.
    pub downweighted: usize,
    /// Robust reweighting passes.
    pub irls_iterations: usize,
    /// Residual evaluations of Levenberg–Marquardt, all passes.
    pub lm_evaluations: usize,
    /// s²: the variance of the standardised weighted residuals (≈ 1 for a good fit).
    pub variance_factor: f64,
    /// RMS residual per channel over the inliers: `com_x`, `com_vx`, `com_y`, `com_vy`.
    pub rms_inliers: [f64; 4],
}

/// Everything the fit found. Serialised (serde) this is the JSON report: the
/// top-level keys `C`, `alpha`, `delta`, `omega`, `sigma` are each
/// `{"value": …, "std": …}` (std = 1σ standard uncertainty; units 1/s and m). With
/// [`FitOptions::per_axis_pendulum`], `C` is the lateral C_y (the core's
/// `footstep.pendulum_constant`) and the key `C_x` (same form) the sagittal one (the
/// core's `footstep.sagittal_pendulum_constant`); without it `C` is the one C of both
/// axes and `C_x` is absent.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FitReport {
    /// C of ẍ = C²x, 1/s: both axes', or the lateral axis's (C_y) if the fit was per
    /// axis.
    #[serde(rename = "C")]
    pub c: Estimate,
    /// The sagittal C_x, 1/s, if the fit was per axis ([`FitOptions::per_axis_pendulum`]);
    /// `None` (absent from the JSON) otherwise.
    #[serde(rename = "C_x", skip_serializing_if = "Option::is_none")]
    pub c_x: Option<Estimate>,
    /// α, lateral apex distance, m.
    pub alpha: Estimate,
    /// δ, minimal lateral support-exchange distance, m.
    pub delta: Estimate,
    /// ω, maximal lateral support-exchange distance (|V̌_y| = 1), m: from the CoM at
    /// the exchange, or with [`FitOptions::omega_from_footstep`] from the realised
    /// footstep.
    pub omega: Estimate,
    /// With [`FitOptions::omega_from_footstep`]: the ω the CoM at the exchange gives
    /// (what `omega` is without the option); absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub omega_from_exchange: Option<Estimate>,
    /// σ, sagittal support-exchange displacement at V̌_x = 1, m: from the CoM at the
    /// exchange, or with [`FitOptions::sigma_from_footstep`] from the realised footstep.
    pub sigma: Estimate,
    /// With [`FitOptions::sigma_from_footstep`]: the σ the CoM at the exchange gives;
    /// absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_from_exchange: Option<Estimate>,
    /// With [`FitOptions::c_from_step_time`]: the C (the lateral C_y if per axis) the CoM
    /// trajectory gives, 1/s; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub c_from_trajectory: Option<Estimate>,
    /// With [`FitOptions::c_from_step_time`]: the in-place step duration C is taken from,
    /// s, and the steps it is the mean of; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step_time: Option<StepTime>,
    /// The CoM offset b (logged CoM − pendulum CoM), m.
    pub com_offset: ComOffset,
    /// Units of the above.
    pub units: Units,
    /// Residual noise scales.
    pub noise: NoiseScales,
    /// Totals.
    pub summary: Summary,
    /// Usable steps per command.
    pub commands: Vec<CommandSummary>,
    /// The fitted pendulum's prediction of every step's end from its start
    /// ([`predict`]); compare [`prediction_error`] with another C (e.g. the defaults').
    pub prediction: PredictionError,
    /// The realised footstep per unit amplitude, if the logs have the optional
    /// `foot_x`, `foot_y` columns ([`realisation`]); `null` otherwise.
    pub realised_footstep: Option<Realisation>,
    /// Every step.
    pub steps: Vec<StepReport>,
}

impl FitReport {
    /// The fitted pendulum constants (C_x, C_y), 1/s: `[c, c]` unless the fit was per
    /// axis.
    pub fn pendulum_constants(&self) -> [f64; 2] {
        [self.c_x.unwrap_or(self.c).value, self.c.value]
    }
}

/// The units of the report's parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Units {
    /// "1/s".
    #[serde(rename = "C")]
    pub c: &'static str,
    /// "m" (α, δ, ω, σ, the CoM offset).
    pub lengths: &'static str,
}

/// Reads and fits the logs at `paths`.
pub fn fit_files(paths: &[&Path], options: &FitOptions) -> Result<FitReport, FitError> {
    let logs = paths
        .iter()
        .map(|p| read_log(p))
        .collect::<Result<Vec<_>, _>>()?;
    fit_logs(&logs, options)
}

fn channel_residuals(r: &[f64], w: &[f64], keep: bool) -> ChannelResiduals {
    let n = r.len().max(1) as f64;
    let rms = libm::sqrt(r.iter().map(|v| v * v).sum::<f64>() / n);
    let inl: Vec<f64> = r
        .iter()
        .zip(w)
        .filter(|(_, w)| **w > 0.0)
        .map(|(v, _)| *v)
        .collect();
    let rms_inliers = libm::sqrt(inl.iter().map(|v| v * v).sum::<f64>() / inl.len().max(1) as f64);
    ChannelResiduals {
        rms,
        rms_inliers,
        max_abs: r.iter().fold(0.0, |m, v| m.max(v.abs())),
        rejected: w.iter().filter(|w| **w <= 0.0).count(),
        samples: keep.then(|| r.to_vec()),
    }
}

/// Fits parsed logs (see the crate docs for the method).
pub fn fit_logs(logs: &[Log], options: &FitOptions) -> Result<FitReport, FitError> {
    if logs.is_empty() {
        return Err(FitError::Empty {
            at: Location::new("(no logs)", None, None),
            what: "no log given",
        });
    }
    let steps = segment::segment(logs, options);
    let needed = 3;
    if steps.len() < needed {
        let log = &logs[0];
        return Err(FitError::TooFewSteps {
            at: Location::new(
                &log.name,
                log.samples.first().map(|s| s.line),
                Some("support"),
            ),
            found: steps.len(),
            needed,
            what: "complete steps (runs of one support foot between two exchanges) in all logs"
                .into(),
        });
    }
    let commands = reference::check_steps_per_command(&steps, logs, options)?;
    let data: Vec<pendulum::StepData> = steps
        .iter()
        .map(|s| pendulum::StepData::new(s, &logs[s.log]))
        .collect();
    let fit = pendulum::fit(&data, options)?;
    let layout = fit.params.layout;
    // A step left out of the shared fit gives no apex and no endpoint.
    let mask = |mut ends: Vec<reference::StepEnd>| {
        for (e, rejected) in ends.iter_mut().zip(&fit.step_rejected) {
            if *rejected {
                e.apex = None;
                e.end = None;
            }
        }
        ends
    };
    let ends = mask(reference::step_ends(
        fit.params.pendulum_constants(),
        &steps,
        &fit.starts,
        logs,
    ));
    let values = reference::estimate(&steps, &ends)?;

    // Propagate the covariance of θ (ln C and b per axis) through α, δ, ω, σ.
    let h = 1e-5;
    let mut gradient = nalgebra::DMatrix::<f64>::zeros(4, layout.parameters());
    for j in 0..layout.parameters() {
        let eval = |sign: f64| -> Result<[f64; 4], FitError> {
            let mut params = fit.params;
            params.theta[j] += sign * h;
            let starts = pendulum::solve_starts(
                &data,
                &params,
                &fit.weights,
                &fit.scales,
                options.velocity_delay,
            );
            let ends = mask(reference::step_ends(
                params.pendulum_constants(),
                &steps,
                &starts,
                logs,
            ));
            Ok(reference::estimate(&steps, &ends)?.values)
        };
        let (plus, minus) = (eval(1.0)?, eval(-1.0)?);
        for p in 0..4 {
            gradient[(p, j)] = (plus[p] - minus[p]) / (2.0 * h);
        }
    }
    let cov = &fit.covariance;
    let estimate = |p: usize| {
        let g = gradient.row(p).transpose();
        let propagated = (g.transpose() * cov * &g)[(0, 0)];
        Estimate {
            value: values.values[p],
            std: libm::sqrt((values.variances[p] + propagated).max(0.0)),
        }
    };
    let [alpha, delta, omega, sigma] = [estimate(0), estimate(1), estimate(2), estimate(3)];
    // C_a = exp(ln C_a): std(C_a) = C_a·std(ln C_a).
    let pendulum_constant = |axis: usize| {
        let (c, i) = (fit.params.c(axis), layout.ln_c(axis));
        Estimate {
            value: c,
            std: c * libm::sqrt(cov[(i, i)].max(0.0)),
        }
    };
    let report_c = pendulum_constant(1);
    let report_c_x = (layout == pendulum::Layout::PerAxis).then(|| pendulum_constant(0));
    let offset = |axis: usize| {
        let i = layout.b(axis);
        Estimate {
            value: fit.params.b(axis),
            std: libm::sqrt(cov[(i, i)].max(0.0)),
        }
    };
    let c_x = report_c_x.map_or([0.0; 2], |e| [e.value, e.std]);
    let all = [
        report_c.value,
        report_c.std,
        c_x[0],
        c_x[1],
        alpha.value,
        alpha.std,
        delta.value,
        delta.std,
        omega.value,
        omega.std,
        sigma.value,
        sigma.std,
    ];
    if !all.iter().all(|v| v.is_finite()) {
        return Err(FitError::Numerical(
            "a fitted parameter is not finite".into(),
        ));
    }

    let mut realised_footstep =
        realisation::fit(&steps, logs, [sigma.value, delta.value, omega.value])?;
    let omega_from_exchange = omega;
    let sigma_from_exchange = sigma;
    if (options.omega_from_footstep || options.sigma_from_footstep)
        && realised_footstep.as_ref().is_some_and(|r| !r.open_loop)
    {
        return Err(FitError::NotIdentifiable {
            parameter: if options.sigma_from_footstep {
                "sigma"
            } else {
                "omega"
            },
            reason: "omega or sigma from the realised footstep needs open-loop logs: the \
                     amp_* columns differ from the command (A ≠ V̌), and the per-unit \
                     relations they are read from hold for A = V̌"
                .into(),
        });
    }
    let omega = if options.omega_from_footstep {
        omega_from_realised_footstep(realised_footstep.as_ref(), &delta)?
    } else {
        omega
    };
    let sigma = if options.sigma_from_footstep {
        sigma_from_realised_footstep(realised_footstep.as_ref())?
    } else {
        sigma
    };
    if options.omega_from_footstep || options.sigma_from_footstep {
        // The controller's assumptions, reported next to the realised footstep, with the
        // ω and σ that are written.
        realised_footstep =
            realisation::fit(&steps, logs, [sigma.value, delta.value, omega.value])?;
    }
    let step_time = if options.c_from_step_time {
        Some(in_place_step_time(&steps, logs)?)
    } else {
        None
    };
    let c_from_trajectory = report_c;
    let report_c = match &step_time {
        Some(t) => c_from_step_time(&alpha, &delta, &t.duration)?,
        None => report_c,
    };
    let step_reports: Vec<StepReport> = steps
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let samples = &logs[s.log].samples;
            let st = fit.starts[k];
            let end = ends[k].end;
            let used = reference::usable(s) && !fit.step_rejected[k];
            let leading = s.command[1] != 0.0 && (s.command[1] > 0.0) == (s.support > 0);
            let u = if leading { s.command[1].abs() } else { 0.0 };
            StepReport {
                log: logs[s.log].name.clone(),
                lines: [samples[s.rows.start].line, samples[s.rows.end - 1].line],
                support: s.support,
                command: s.command,
                time: [samples[s.rows.start].time, samples[s.rows.end - 1].time],
                samples: s.rows.len(),
                used_for_reference: used,
                pendulum_outlier: fit.step_rejected[k],
                state_at_t_ref: [st[0][0], st[0][1], st[1][0], st[1][1]],
                t_ref: s.t_ref,
                residuals: std::array::from_fn(|ch| {
                    channel_residuals(
                        &fit.residuals[k][ch],
                        &fit.weights[k][ch],
                        options.residual_samples,
                    )
                }),
                apex: ends[k].apex,
                exchange_time: end.map(|e| e.time),
                end_state: end.map(|e| e.state),
                lateral_exchange_residual: end.map(|e| {
                    s.support as f64 * e.state[2]
                        - (delta.value + u * (omega_from_exchange.value - delta.value))
                }),
                sagittal_exchange_residual: end
                    .map(|e| e.state[0] - s.command[0] * sigma_from_exchange.value),
            }
        })
        .collect();
    let weights_flat = || {
        fit.weights
            .iter()
            .flat_map(|w| w.iter().flat_map(|c| c.iter()))
    };
    let rms_inliers = std::array::from_fn(|ch| {
        let (sum, n) = fit
            .residuals
            .iter()
            .zip(&fit.weights)
            .flat_map(|(r, w)| r[ch].iter().zip(&w[ch]))
            .filter(|(_, w)| **w > 0.0)
            .fold((0.0, 0usize), |(s, n), (r, _)| (s + r * r, n + 1));
        libm::sqrt(sum / n.max(1) as f64)
    });
    let mut report = FitReport {
        c: report_c,
        c_x: report_c_x,
        alpha,
        delta,
        omega,
        omega_from_exchange: options.omega_from_footstep.then_some(omega_from_exchange),
        sigma,
        sigma_from_exchange: options.sigma_from_footstep.then_some(sigma_from_exchange),
        c_from_trajectory: options.c_from_step_time.then_some(c_from_trajectory),
        step_time,
        com_offset: ComOffset {
            x: offset(0),
            y: offset(1),
        },
        units: Units {
            c: "1/s",
            lengths: "m",
        },
        noise: NoiseScales {
            com_x: fit.scales[0],
            com_vx: fit.scales[1],
            com_y: fit.scales[2],
            com_vy: fit.scales[3],
        },
        summary: Summary {
            logs: logs.iter().map(|l| l.name.clone()).collect(),
            rows: logs.iter().map(|l| l.samples.len()).sum(),
            steps: steps.len(),
            steps_used: values.counts,
            steps_rejected: fit.step_rejected.iter().filter(|r| **r).count(),
            rejected: weights_flat().filter(|w| **w <= 0.0).count(),
            downweighted: weights_flat().filter(|w| **w < 1.0).count(),
            irls_iterations: fit.irls_iterations,
            lm_evaluations: fit.lm_evaluations,
            variance_factor: fit.variance_factor,
            rms_inliers,
        },
        commands: commands
            .into_iter()
            .map(|(command, usable_steps)| CommandSummary {
                command,
                usable_steps,
            })
            .collect(),
        prediction: PredictionError {
            pendulum_constant: report_c.value,
            sagittal_pendulum_constant: None,
            offset: [fit.params.b(0), fit.params.b(1)],
            position_rmse: [0.0; 2],
            velocity_rmse: [0.0; 2],
            steps: 0,
        },
        realised_footstep,
        steps: step_reports,
    };
    report.prediction = predict::prediction_error_with(
        logs,
        &report,
        report_c.value,
        report_c_x.map(|e| e.value),
        [fit.params.b(0), fit.params.b(1)],
    );
    Ok(report)
}

/// σ from the realised footstep ([`FitOptions::sigma_from_footstep`]): k_x/2, with k_x
/// the realised foot-to-foot step per unit A_x.
fn sigma_from_realised_footstep(realised: Option<&Realisation>) -> Result<Estimate, FitError> {
    let k = realised
        .and_then(|r| r.sagittal.as_ref())
        .map(|s| s.per_unit)
        .ok_or_else(|| FitError::NotIdentifiable {
            parameter: "sigma",
            reason: "sigma from the realised footstep needs the optional foot_x, foot_y \
                     columns and steps walking forward or backward (cmd_x ≠ 0)"
                .into(),
        })?;
    Ok(Estimate {
        value: 0.5 * k.value,
        std: 0.5 * k.std,
    })
}

/// The 10 %-trimmed mean duration between consecutive support exchanges over the settled
/// steps of V̌ = 0 whose next step follows in the same log
/// ([`FitOptions::c_from_step_time`]).
fn in_place_step_time(steps: &[Step], logs: &[Log]) -> Result<StepTime, FitError> {
    let mut durations: Vec<f64> = steps
        .iter()
        .filter(|s| s.settled && s.command_constant && s.command == [0.0; 3])
        .filter_map(|s| {
            let next = &steps[s.next?];
            let samples = &logs[s.log].samples;
            Some(samples[next.run_rows.start].time - samples[s.run_rows.start].time)
        })
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    if durations.len() < 3 {
        return Err(FitError::NotIdentifiable {
            parameter: "C",
            reason: format!(
                "C from the step time needs at least 3 settled in-place steps (cmd = 0), \
                 found {}",
                durations.len()
            ),
        });
    }
    durations.sort_by(f64::total_cmp);
    // The 10 %-trimmed mean: robust to an odd step, and it averages the control
    // period's quantisation of each duration, which a median would keep.
    let trim = durations.len() / 10;
    let kept = &durations[trim..durations.len() - trim];
    let n = kept.len();
    let mean = kept.iter().sum::<f64>() / n as f64;
    let var = kept.iter().map(|d| (d - mean) * (d - mean)).sum::<f64>() / (n - 1) as f64;
    Ok(StepTime {
        duration: Estimate {
            value: mean,
            std: libm::sqrt(var / n as f64),
        },
        steps: n,
    })
}

/// C = 2·acosh(δ/α)/T ([`FitOptions::c_from_step_time`]), its uncertainty from α's, δ's
/// and T's (taken as independent).
fn c_from_step_time(
    alpha: &Estimate,
    delta: &Estimate,
    t: &Estimate,
) -> Result<Estimate, FitError> {
    let r = delta.value / alpha.value;
    if !(r > 1.0 && t.value > 0.0 && r.is_finite()) {
        return Err(FitError::NotIdentifiable {
            parameter: "C",
            reason: format!(
                "C from the step time needs delta > alpha > 0 (fitted alpha {:.5} m, delta \
                 {:.5} m)",
                alpha.value, delta.value
            ),
        });
    }
    let c = 2.0 * libm::acosh(r) / t.value;
    let rel_r2 = (delta.std / delta.value).powi(2) + (alpha.std / alpha.value).powi(2);
    let dc_dr = 2.0 / (t.value * libm::sqrt(r * r - 1.0));
    let var = dc_dr * dc_dr * r * r * rel_r2 + (c * t.std / t.value).powi(2);
    Ok(Estimate {
        value: c,
        std: libm::sqrt(var),
    })
}

/// ω from the realised footstep ([`FitOptions::omega_from_footstep`]): δ + k_lead/2,
/// with k_lead the realised widening of the leading step per unit |A_y|; its
/// uncertainty combines δ's and k_lead's (taken as independent).
fn omega_from_realised_footstep(
    realised: Option<&Realisation>,
    delta: &Estimate,
) -> Result<Estimate, FitError> {
    let lead = realised
        .and_then(|r| r.lateral.as_ref())
        .and_then(|l| l.leading_per_unit)
        .ok_or_else(|| FitError::NotIdentifiable {
            parameter: "omega",
            reason: "omega from the realised footstep needs the optional foot_x, foot_y \
                     columns and steps walking sideways (cmd_y ≠ 0)"
                .into(),
        })?;
    Ok(Estimate {
        value: delta.value + 0.5 * lead.value,
        std: libm::sqrt(delta.std * delta.std + 0.25 * lead.std * lead.std),
    })
}

/// The controller configuration with the fitted parameters: `base` with
/// `footstep.pendulum_constant` = C for both axes (the paper's one pendulum;
/// `footstep.sagittal_pendulum_constant` = 0) or, if the fit was per axis
/// ([`FitOptions::per_axis_pendulum`]), `footstep.pendulum_constant` = C_y (lateral)
/// and `footstep.sagittal_pendulum_constant` = C_x (a C_x outside the core's
/// [0.5, 20] gives a configuration that does not validate, the error naming
/// `footstep.sagittal_pendulum_constant`), `footstep.lateral_apex_distance` = α,
/// `footstep.min_lateral_exchange` = δ, `footstep.max_lateral_exchange` = ω,
/// `footstep.sagittal_exchange` = σ and, if `correct_com_offset`,
/// `estimation.com_offset_x/y` reduced by the fitted offset b (so that the estimated
/// CoM lands on the pendulum's; `base` must then be the configuration the logs were
/// recorded with). Every other parameter is `base`'s.
pub fn fitted_config(
    base: &capture_step_core::Config,
    report: &FitReport,
    correct_com_offset: bool,
) -> capture_step_core::Config {
    let mut config = *base;
    let f = &mut config.footstep;
    f.pendulum_constant = report.c.value as f32;
    f.sagittal_pendulum_constant = report.c_x.map_or(0.0, |c_x| c_x.value as f32);
    f.lateral_apex_distance = report.alpha.value as f32;
    f.min_lateral_exchange = report.delta.value as f32;
    f.max_lateral_exchange = report.omega.value as f32;
    f.sagittal_exchange = report.sigma.value as f32;
    if correct_com_offset {
        let e = &mut config.estimation;
        e.com_offset_x -= report.com_offset.x.value as f32;
        e.com_offset_y -= report.com_offset.y.value as f32;
    }
    config
}

/// The configuration as TOML (the whole [`capture_step_core::Config`], as its serde
/// derive reads it: sections `[footstep]`, `[motion]`, `[estimation]`, `[controller]`).
pub fn config_toml(config: &capture_step_core::Config) -> Result<String, FitError> {
    toml::to_string(config).map_err(|e| FitError::Output(e.to_string()))
}

/// Reads a configuration TOML: either the whole configuration as written by
/// [`config_toml`], or a partial one that names only the parameters differing from
/// [`capture_step_core::Config::default`] (a simulator robot's `config.toml`). The file
/// is merged onto the defaults; a key the configuration does not have is an error
/// naming it.
pub fn read_config_toml(path: &Path) -> Result<capture_step_core::Config, FitError> {
    read_config_layers(&[path])
}

/// [`read_config_toml`] for several partial files applied in order on top of the
/// defaults (a robot's `config.toml`, then overrides such as a tuned gait); an error
/// names the file.
pub fn read_config_layers(paths: &[&Path]) -> Result<capture_step_core::Config, FitError> {
    let mut merged = toml::Table::try_from(capture_step_core::Config::default())
        .map_err(|e| FitError::Output(e.to_string()))?;
    for path in paths {
        let text = std::fs::read_to_string(path).map_err(|source| FitError::Io {
            file: path.display().to_string(),
            source,
        })?;
        let bad = |e: String| FitError::Output(format!("{}: {e}", path.display()));
        let user: toml::Table = text.parse().map_err(|e| bad(format!("{e}")))?;
        merge_partial_config(&mut merged, user, "").map_err(|e| bad(e.to_string()))?;
    }
    let name = paths
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(" + ");
    toml::Value::Table(merged)
        .try_into()
        .map_err(|e: toml::de::Error| FitError::Output(format!("{name}: {e}")))
}

/// Why [`merge_partial_config`] refused a key.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum MergeError {
    /// `path` is not a parameter of the configuration.
    Unknown {
        /// The dotted key, e.g. `footstep.latencyy`.
        path: String,
    },
    /// `path` is a section of the configuration, and the file gives it a value.
    NotATable {
        /// The dotted key.
        path: String,
        /// The TOML type the file gave it.
        found: &'static str,
    },
}

impl core::fmt::Display for MergeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            MergeError::Unknown { path } => write!(f, "unknown parameter `{path}`"),
            MergeError::NotATable { path, found } => {
                write!(f, "`{path}` is a section, not a value ({found})")
            }
        }
    }
}

/// Merges a partial configuration `user` onto `base` (the serialised defaults) key by
/// key, `prefix` the dotted path of `base`; a key `base` does not have, or a value
/// where `base` has a section, is refused with its path. The one merge of partial
/// configuration files: the fitting tool's `--base` and the simulator's robot folders
/// both use it.
pub fn merge_partial_config(
    base: &mut toml::Table,
    user: toml::Table,
    prefix: &str,
) -> Result<(), MergeError> {
    for (key, value) in user {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match (base.get_mut(&key), value) {
            (None, _) => return Err(MergeError::Unknown { path }),
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) => {
                merge_partial_config(b, u, &path)?
            }
            (Some(toml::Value::Table(_)), other) => {
                return Err(MergeError::NotATable {
                    path,
                    found: other.type_str(),
                });
            }
            (Some(slot), v) => *slot = v,
        }
    }
    Ok(())
}

/// The report as pretty-printed JSON.
pub fn report_json(report: &FitReport) -> Result<String, FitError> {
    serde_json::to_string_pretty(report).map_err(|e| FitError::Output(e.to_string()))
}

/// What [`write_outputs`] writes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OutputOptions<'a> {
    /// Correct `estimation.com_offset_x/y` by the fitted CoM offset.
    pub correct_com_offset: bool,
    /// Scale the swing gains by the realised footstep ([`scale_swing_gains`]).
    pub scale_swing_gains: bool,
    /// Set footstep control's divisors of Eqs. (32)–(33) to the gait's kinematic ones
    /// ([`set_kinematic_footstep_gains`]), after any swing-gain scaling.
    pub kinematic_footstep_gains: bool,
    /// Write the configuration TOML here.
    pub toml: Option<&'a Path>,
    /// Write the JSON report here.
    pub json: Option<&'a Path>,
}

/// What [`write_outputs`] produced.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The fitted configuration.
    pub config: capture_step_core::Config,
    /// Its validation (an invalid one is still written: the step limits and other
    /// hand-set parameters of the base may not suit the fitted pendulum, and the error
    /// names the parameter to adjust).
    pub validation: Result<(), capture_step_core::ConfigError>,
    /// The swing gains changed, one note each.
    pub gain_changes: Vec<String>,
    /// The divisors of Eqs. (32)–(33) set from the gait's kinematics, one note each
    /// (empty unless [`OutputOptions::kinematic_footstep_gains`]).
    pub footstep_gain_changes: Vec<String>,
}

/// Sets `footstep.lateral_footstep_gain` and `footstep.sagittal_footstep_gain` (the
/// divisors of Eqs. (33) and (32), `docs/paper-notes.md` N16) to
/// [`capture_step_core::Config::kinematic_lateral_footstep_gain`] and
/// [`capture_step_core::Config::kinematic_sagittal_footstep_gain`] of `config` itself:
/// how far its CPG's swing moves the foot per unit amplitude, from its swing gains, leg
/// lengths and halt pose. Call it after the swing gains are final (after
/// [`scale_swing_gains`]); returns one note per divisor, with the fitted pendulum's own
/// ω − δ and σ that the paper divides by instead.
///
/// The two values are derived from the configuration, not fitted from the logs, so they
/// are not among [`FITTED_KEYS`]: a layer that sets them (such as the simulator's
/// `tuned/*-kinematic.toml`) keeps the pendulum fitted.
pub fn set_kinematic_footstep_gains(config: &mut capture_step_core::Config) -> Vec<String> {
    let lateral = config.kinematic_lateral_footstep_gain();
    let sagittal = config.kinematic_sagittal_footstep_gain();
    let f = &mut config.footstep;
    let notes = vec![
        format!(
            "footstep.lateral_footstep_gain = {lateral:.5} m (the gait's kinematics; the fit's omega - delta = {:.5} m)",
            f.max_lateral_exchange - f.min_lateral_exchange
        ),
        format!(
            "footstep.sagittal_footstep_gain = {sagittal:.5} m (the gait's kinematics; the fit's sigma = {:.5} m)",
            f.sagittal_exchange
        ),
    ];
    f.lateral_footstep_gain = lateral;
    f.sagittal_footstep_gain = sagittal;
    notes
}

/// The first line of every configuration file the fit writes starts with this, followed
/// by the logs it was fitted from and a full stop: how a tool that loads the file can
/// tell fitted parameters from hand-set ones ([`fitted_from`]).
pub const FITTED_HEADER: &str = "# Fitted by capture-step-fit from ";

/// The configuration keys (TOML paths) whose values the fit sets ([`fitted_config`],
/// [`scale_swing_gains`]); every other key of a fitted file is its base's. A file layered
/// on top of a fitted one keeps the pendulum fitted only if it sets none of these.
pub const FITTED_KEYS: [&str; 10] = [
    "footstep.pendulum_constant",
    "footstep.sagittal_pendulum_constant",
    "footstep.lateral_apex_distance",
    "footstep.min_lateral_exchange",
    "footstep.max_lateral_exchange",
    "footstep.sagittal_exchange",
    "estimation.com_offset_x",
    "estimation.com_offset_y",
    "motion.sagittal_swing_gain",
    "motion.lateral_swing_gain",
];

/// The logs a configuration file's text was fitted from (as its first line names them),
/// or `None` if the text was not written by the fit.
pub fn fitted_from(text: &str) -> Option<&str> {
    let first = text.lines().next()?;
    let logs = first.strip_prefix(FITTED_HEADER)?;
    Some(logs.strip_suffix('.').unwrap_or(logs))
}

/// Writes the fitted configuration (TOML) and the report (JSON).
pub fn write_outputs(
    report: &FitReport,
    base: &capture_step_core::Config,
    options: &OutputOptions<'_>,
) -> Result<Written, FitError> {
    let mut config = fitted_config(base, report, options.correct_com_offset);
    let gain_changes = match (&report.realised_footstep, options.scale_swing_gains) {
        (Some(r), true) => scale_swing_gains(&mut config, r),
        _ => Vec::new(),
    };
    let footstep_gain_changes = if options.kinematic_footstep_gains {
        set_kinematic_footstep_gains(&mut config)
    } else {
        Vec::new()
    };
    let (toml_path, json_path) = (options.toml, options.json);
    if let Some(path) = toml_path {
        let sagittal = report.c_x.map_or(String::new(), |c_x| {
            format!(
                "# C_x = {:.5} ± {:.5} 1/s (sagittal; C is the lateral C_y).\n",
                c_x.value, c_x.std
            )
        });
        let kinematic: String = footstep_gain_changes
            .iter()
            .map(|note| format!("# Not fitted: {note}.\n"))
            .collect();
        let text = format!(
            "{FITTED_HEADER}{}.\n{sagittal}{kinematic}# C = {:.5} ± {:.5} 1/s, alpha = {:.5} ± {:.5} m, delta = {:.5} ± {:.5} m,\n# omega = {:.5} ± {:.5} m, sigma = {:.5} ± {:.5} m.\n{}",
            report.summary.logs.join(", "),
            report.c.value,
            report.c.std,
            report.alpha.value,
            report.alpha.std,
            report.delta.value,
            report.delta.std,
            report.omega.value,
            report.omega.std,
            report.sigma.value,
            report.sigma.std,
            config_toml(&config)?
        );
        std::fs::write(path, text)
            .map_err(|e| FitError::Output(format!("{}: {e}", path.display())))?;
    }
    if let Some(path) = json_path {
        std::fs::write(path, report_json(report)?)
            .map_err(|e| FitError::Output(format!("{}: {e}", path.display())))?;
    }
    let validation = config.validate();
    Ok(Written {
        config,
        validation,
        gain_changes,
        footstep_gain_changes,
    })
}
