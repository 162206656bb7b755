//! The command line of the fit (`capture-step-fit …` and `capture-step-sim fit …`): one
//! argument set, one function, so both binaries behave alike.

use crate::{FitOptions, OutputOptions, fit_logs, read_config_layers, read_log, write_outputs};
use std::path::PathBuf;

/// Fit the capture-step pendulum (C, α, δ, ω, σ and the CoM offset) to CSV logs of a
/// robot walking open loop, and write a controller configuration with the fitted values.
#[derive(clap::Args, Debug, Clone)]
pub struct FitArgs {
    /// CSV logs (columns by header name: time, com_x, com_vx, com_y, com_vy, support,
    /// cmd_x, cmd_y, cmd_yaw; extra columns ignored).
    #[arg(required = true)]
    pub logs: Vec<PathBuf>,
    /// Write the fitted controller configuration (TOML, the whole core `Config`) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the fit report (JSON) here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// The configuration the logs were recorded with (TOML as written by `--out`);
    /// its other parameters are kept. Default: the reference robot's defaults.
    #[arg(long)]
    pub base: Option<PathBuf>,
    /// A partial configuration applied on top of `--base` (for example the tuned gait
    /// the logs were recorded with: `walk --overrides FILE`); repeat the flag to layer
    /// several, each on top of the one before, as `walk` does.
    #[arg(long, value_name = "FILE")]
    pub base_overrides: Vec<PathBuf>,
    /// Do not change `estimation.com_offset_x/y` by the fitted CoM offset.
    #[arg(long)]
    pub keep_com_offset: bool,
    /// Rows to drop at the start of every step (on top of the robust weighting).
    #[arg(long, default_value_t = 0)]
    pub skip_after_exchange: usize,
    /// Steps after a command change before a step counts for α, δ, ω, σ.
    #[arg(long, default_value_t = 2)]
    pub settle_steps: usize,
    /// Usable steps each command needs.
    #[arg(long, default_value_t = 3)]
    pub min_steps_per_command: usize,
    /// Delay of the velocity column behind the positions, s.
    #[arg(long, default_value_t = 0.0)]
    pub velocity_delay: f64,
    /// Include every row's residual in the JSON report.
    #[arg(long)]
    pub residual_samples: bool,
    /// Scale the swing gains K8 and K5 so that the gait realises the footstep the
    /// controller assumes (needs the optional `foot_x`, `foot_y` columns).
    #[arg(long)]
    pub scale_swing_gains: bool,
    /// Set footstep control's divisors of Eqs. (32)–(33), `footstep.sagittal_footstep_gain`
    /// and `footstep.lateral_footstep_gain`, to the gait's kinematic ones (how far the
    /// swing moves the foot per unit A_x, A_y: K8 or K5 · (1 − η) · leg · cos(halt pitch or
    /// roll)) instead of the paper's σ and ω − δ (docs/paper-notes.md N16); after
    /// `--scale-swing-gains` if both are given.
    #[arg(long)]
    pub kinematic_footstep_gains: bool,
    /// Write a Fig. 5-style SVG per log into this folder (`<log file stem>.svg`).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Seconds of each log the plot shows (from its first fitted step).
    #[arg(long, default_value_t = 5.0)]
    pub plot_seconds: f64,
    /// Fit one pendulum constant per axis (sagittal C_x, lateral C_y) instead of one C
    /// for both; writes `footstep.pendulum_constant` = C_y and
    /// `footstep.sagittal_pendulum_constant` = C_x, and the report's `C_x`.
    #[arg(long)]
    pub per_axis_pendulum: bool,
    /// Take ω from the realised footstep (δ + half the leading step's widening per unit
    /// |A_y|) instead of from the CoM at the exchange, so that footstep control's
    /// lateral footstep model is the gait's own (needs `foot_x`, `foot_y` and sideways
    /// walking; the CoM's ω is reported as `omega_from_exchange`).
    #[arg(long)]
    pub omega_from_footstep: bool,
    /// Take σ from the realised footstep (half the foot-to-foot step per unit A_x)
    /// instead of from the CoM at the exchange, so that footstep control's sagittal
    /// footstep model is the gait's own (needs `foot_x`, `foot_y` and forward or
    /// backward walking; the CoM's σ is reported as `sigma_from_exchange`).
    #[arg(long)]
    pub sigma_from_footstep: bool,
    /// Take C from the gait's in-place step time T (C = 2·acosh(δ/α)/T) instead of from
    /// the CoM trajectory, so that the fitted orbit takes as long as the gait's steps
    /// (needs in-place steps; the trajectory's C is reported as `c_from_trajectory`).
    #[arg(long)]
    pub c_from_step_time: bool,
}

/// Runs the fit as the command line asks: reads the logs, fits, writes the outputs and
/// prints the estimates. `Ok(false)`: the fitted configuration does not validate (it is
/// written anyway, with a warning).
pub fn run(args: &FitArgs) -> Result<bool, crate::FitError> {
    let options = FitOptions {
        skip_after_exchange: args.skip_after_exchange,
        settle_steps: args.settle_steps,
        min_steps_per_command: args.min_steps_per_command,
        velocity_delay: args.velocity_delay,
        residual_samples: args.residual_samples,
        per_axis_pendulum: args.per_axis_pendulum,
        omega_from_footstep: args.omega_from_footstep,
        sigma_from_footstep: args.sigma_from_footstep,
        c_from_step_time: args.c_from_step_time,
        ..FitOptions::default()
    };
    let layers: Vec<&std::path::Path> = args
        .base
        .iter()
        .chain(&args.base_overrides)
        .map(PathBuf::as_path)
        .collect();
    let base = if layers.is_empty() {
        capture_step_core::Config::default()
    } else {
        read_config_layers(&layers)?
    };
    let logs = args
        .logs
        .iter()
        .map(|p| read_log(p))
        .collect::<Result<Vec<_>, _>>()?;
    let start = std::time::Instant::now();
    let report = fit_logs(&logs, &options)?;
    let elapsed = start.elapsed();
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir)
            .map_err(|e| crate::FitError::Output(format!("{}: {e}", dir.display())))?;
        for (log, path) in logs.iter().zip(&args.logs) {
            let stem = path
                .file_stem()
                .map_or_else(|| "log".into(), |s| s.to_string_lossy());
            let out = dir.join(format!("{stem}.svg"));
            crate::plot::plot_log(&report, log, &out, args.plot_seconds)?;
        }
    }
    let written = write_outputs(
        &report,
        &base,
        &OutputOptions {
            correct_com_offset: !args.keep_com_offset,
            scale_swing_gains: args.scale_swing_gains,
            kinematic_footstep_gains: args.kinematic_footstep_gains,
            toml: args.out.as_deref(),
            json: args.json.as_deref(),
        },
    )?;
    for note in written
        .gain_changes
        .iter()
        .chain(&written.footstep_gain_changes)
    {
        println!("{note}");
    }
    let valid = written.validation;
    let e = |name: &str, est: &crate::Estimate, unit: &str| {
        println!("{name:<7} = {:>9.5} ± {:.5} {unit}", est.value, est.std);
    };
    match &report.c_x {
        Some(c_x) => {
            e("C_x", c_x, "1/s");
            e("C_y", &report.c, "1/s");
        }
        None => e("C", &report.c, "1/s"),
    }
    e("alpha", &report.alpha, "m");
    e("delta", &report.delta, "m");
    e("omega", &report.omega, "m");
    if let Some(from_exchange) = &report.omega_from_exchange {
        println!(
            "  (omega from the realised footstep; the CoM at the exchange gives {:.5} ± {:.5} m)",
            from_exchange.value, from_exchange.std
        );
    }
    e("sigma", &report.sigma, "m");
    if let Some(from_exchange) = &report.sigma_from_exchange {
        println!(
            "  (sigma from the realised footstep; the CoM at the exchange gives {:.5} ± {:.5} m)",
            from_exchange.value, from_exchange.std
        );
    }
    if let (Some(t), Some(from_trajectory)) = (&report.step_time, &report.c_from_trajectory) {
        println!(
            "  (C from the in-place step time {:.4} ± {:.4} s over {} steps; the CoM trajectory gives {:.5} ± {:.5} 1/s)",
            t.duration.value, t.duration.std, t.steps, from_trajectory.value, from_trajectory.std
        );
    }
    e("b_x", &report.com_offset.x, "m");
    e("b_y", &report.com_offset.y, "m");
    println!(
        "{} rows, {} steps ({} rejected residuals), fitted in {:.1} ms",
        report.summary.rows,
        report.summary.steps,
        report.summary.rejected,
        elapsed.as_secs_f64() * 1e3
    );
    if let Some(r) = &report.realised_footstep {
        if let Some(s) = &r.sagittal {
            println!(
                "realised sagittal step {:.4} ± {:.4} m per unit A_x (assumed {:.4}); RMS error {:.4} m assumed, {:.4} m fitted",
                s.per_unit.value,
                s.per_unit.std,
                s.assumed_per_unit.unwrap_or(f64::NAN),
                s.rms_error_assumed.unwrap_or(f64::NAN),
                s.rms_error_fitted
            );
        }
        if let Some(l) = &r.lateral {
            if let Some(t) = &l.travel_per_cycle_per_unit {
                println!(
                    "realised sideways travel {:.4} ± {:.4} m per cycle per unit A_y (assumed {:.4}); width {:.4} m (assumed {:.4}); RMS error {:.4} m assumed, {:.4} m fitted",
                    t.value,
                    t.std,
                    l.assumed[3],
                    l.width.value,
                    l.assumed[0],
                    l.rms_error_assumed,
                    l.rms_error_fitted
                );
            }
        }
        if let Some(y) = &r.yaw {
            println!(
                "realised yaw step {:.4} ± {:.4} rad per unit A_yaw",
                y.per_unit.value, y.per_unit.std
            );
        }
    }
    let p = &report.prediction;
    let sagittal = base.footstep.sagittal_pendulum_constant;
    let q = crate::predict::prediction_error_with(
        &logs,
        &report,
        base.footstep.pendulum_constant as f64,
        (sagittal != 0.0).then_some(sagittal as f64),
        [0.0, 0.0],
    );
    for (name, e) in [("fitted", p), ("base", &q)] {
        let constants = match e.sagittal_pendulum_constant {
            Some(c_x) => format!("C_x = {c_x:.4}, C_y = {:.4}", e.pendulum_constant),
            None => format!("C = {:.4}", e.pendulum_constant),
        };
        println!(
            "end-of-step prediction, {name} {constants}: RMSE position x {:.4} y {:.4} m, velocity x {:.4} y {:.4} m/s ({} steps)",
            e.position_rmse[0], e.position_rmse[1], e.velocity_rmse[0], e.velocity_rmse[1], e.steps
        );
    }
    match valid {
        Ok(()) => Ok(true),
        Err(err) => {
            let advice = if err.parameter == "footstep.sagittal_pendulum_constant" {
                "the fitted sagittal C_x is outside the controller's range: check the \
                 forward/backward logs, or fit one C (without --per-axis-pendulum)"
            } else if err.parameter == "footstep.max_lateral_exchange" && !args.omega_from_footstep
            {
                "the CoM's exchange distance does not widen with sideways walking in these \
                 logs (omega <= delta); --omega-from-footstep takes omega from the footstep \
                 the gait realises instead"
            } else if err.parameter == "footstep.sagittal_exchange" && !args.sigma_from_footstep {
                "the CoM at the exchange does not lie ahead of the support foot when these \
                 logs walk forward (sigma <= 0); --sigma-from-footstep takes sigma from the \
                 footstep the gait realises instead"
            } else {
                "adjust that parameter of the base configuration"
            };
            eprintln!(
                "warning: the fitted configuration does not validate ({err}); it was written \
                 anyway: {advice}"
            );
            Ok(false)
        }
    }
}
