//! Recovery of known parameters from synthetic pendulum-world logs.
//!
//! Ground truth: the parameters the pendulum world and its open-loop walker were
//! configured with, the CoM offset added to the log, and the world's own
//! support-exchange instants — never the fit's own functions.

mod common;

use capture_step_core::footstep::FootstepConfig;
use capture_step_fit::{FitOptions, FitReport, OutputOptions, fit_files, write_outputs};
use common::{Disturbance, far_config, relative_error, write_logs};

fn fit(dir: &std::path::Path, logs: &[(std::path::PathBuf, common::Generated)]) -> FitReport {
    let _ = dir;
    let paths: Vec<&std::path::Path> = logs.iter().map(|(p, _)| p.as_path()).collect();
    fit_files(&paths, &FitOptions::default()).expect("the synthetic logs fit")
}

/// (name, fitted, truth) for the five parameters.
fn parameters(report: &FitReport, truth: &FootstepConfig) -> [(&'static str, f64, f64); 5] {
    [
        ("C", report.c.value, truth.pendulum_constant as f64),
        (
            "alpha",
            report.alpha.value,
            truth.lateral_apex_distance as f64,
        ),
        (
            "delta",
            report.delta.value,
            truth.min_lateral_exchange as f64,
        ),
        (
            "omega",
            report.omega.value,
            truth.max_lateral_exchange as f64,
        ),
        ("sigma", report.sigma.value, truth.sagittal_exchange as f64),
    ]
}

fn check_recovery(
    report: &FitReport,
    truth: &FootstepConfig,
    offset: [f64; 2],
    tolerance: f64,
    label: &str,
) {
    check_recovery_with(report, truth, offset, tolerance, Some(1e-3), label);
}

/// [`check_recovery`] with the CoM offset checked within `offset_tolerance` (m), or
/// within 4 of its standard uncertainties if `None`.
fn check_recovery_with(
    report: &FitReport,
    truth: &FootstepConfig,
    offset: [f64; 2],
    tolerance: f64,
    offset_tolerance: Option<f64>,
    label: &str,
) {
    let stds = [
        report.c.std,
        report.alpha.std,
        report.delta.std,
        report.omega.std,
        report.sigma.std,
    ];
    for ((name, fitted, true_value), std) in parameters(report, truth).into_iter().zip(stds) {
        let err = relative_error(fitted, true_value);
        eprintln!(
            "{label}: {name} fitted {fitted:.6} ± {std:.6}, truth {true_value:.6}, error {:.4} %",
            100.0 * err
        );
        assert!(fitted.is_finite() && std.is_finite() && std > 0.0, "{name}");
        assert!(
            err < tolerance,
            "{label}: {name} = {fitted} vs {true_value}: {err}"
        );
    }
    for (axis, (est, truth)) in [report.com_offset.x, report.com_offset.y]
        .into_iter()
        .zip(offset)
        .enumerate()
    {
        eprintln!(
            "{label}: offset[{axis}] fitted {:.6} ± {:.6}, truth {truth:.6}",
            est.value, est.std
        );
        let tolerance = offset_tolerance.unwrap_or(4.0 * est.std);
        assert!(
            (est.value - truth).abs() < tolerance,
            "{label}: offset[{axis}]"
        );
    }
}

#[test]
fn reference_robot_parameters_are_recovered_from_noisy_logs_with_spikes() {
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = FootstepConfig::default();
    let logs = write_logs(
        dir.path(),
        "ref",
        &truth,
        12.0,
        &Disturbance::issue(7, [0.0, 0.0]),
    );
    for (_, g) in &logs {
        assert!(
            !g.fell && g.max_zmp < 1e-4,
            "the generator must walk the nominal gait"
        );
    }
    let report = fit(dir.path(), &logs);
    check_recovery(&report, &truth, [0.0, 0.0], 0.02, "reference robot");
    // The spikes were found: about 3 rows × 2 velocity channels per step rejected.
    assert!(
        report.summary.rejected >= 5 * report.summary.steps,
        "{}",
        report.summary.rejected
    );
}

#[test]
fn far_parameters_and_a_com_offset_are_recovered_and_written_as_a_loadable_config() {
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = far_config();
    let offset = [0.012, -0.006];
    let logs = write_logs(
        dir.path(),
        "far",
        &truth,
        12.0,
        &Disturbance::issue(11, offset),
    );
    for (_, g) in &logs {
        assert!(
            !g.fell && g.max_zmp < 1e-4,
            "the generator must walk the nominal gait"
        );
    }
    let report = fit(dir.path(), &logs);
    check_recovery(&report, &truth, offset, 0.02, "far set");

    // The estimated exchange instants against the world's true ones.
    let truth_times: Vec<f64> = logs
        .iter()
        .flat_map(|(_, g)| g.exchange_times.iter().copied())
        .collect();
    let mut errors: Vec<f64> = report
        .steps
        .iter()
        .filter_map(|s| s.exchange_time)
        .map(|t| {
            truth_times
                .iter()
                .map(|x| (x - t).abs())
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    errors.sort_by(f64::total_cmp);
    let median = errors[errors.len() / 2];
    eprintln!(
        "far set: median exchange-time error {:.2} ms over {}",
        1e3 * median,
        errors.len()
    );
    assert!(median < 0.002, "median exchange-time error {median}");

    // The configuration: a base that suits the far pendulum's step limits.
    let base = capture_step_core::Config {
        footstep: truth,
        ..capture_step_core::Config::default()
    };
    let toml_path = dir.path().join("fitted.toml");
    let json_path = dir.path().join("fit.json");
    let written = write_outputs(
        &report,
        &base,
        &OutputOptions {
            correct_com_offset: true,
            scale_swing_gains: true,
            kinematic_footstep_gains: false,
            toml: Some(&toml_path),
            json: Some(&json_path),
        },
    )
    .expect("outputs written");
    assert!(written.validation.is_ok(), "{:?}", written.validation);
    // No foot columns in these logs: no realised footstep, no gain change.
    assert!(report.realised_footstep.is_none() && written.gain_changes.is_empty());
    let text = std::fs::read_to_string(&toml_path).expect("read back");
    // Its first line says it is fitted, and from which logs.
    assert_eq!(
        capture_step_fit::fitted_from(&text),
        Some(report.summary.logs.join(", ").as_str())
    );
    assert_eq!(capture_step_fit::fitted_from("[footstep]\n"), None);
    let loaded: capture_step_core::Config =
        toml::from_str(&text).expect("the controller's Config reads it");
    loaded.validate().expect("valid configuration");
    let f = &loaded.footstep;
    for (name, value, fitted) in [
        ("pendulum_constant", f.pendulum_constant, report.c.value),
        (
            "lateral_apex_distance",
            f.lateral_apex_distance,
            report.alpha.value,
        ),
        (
            "min_lateral_exchange",
            f.min_lateral_exchange,
            report.delta.value,
        ),
        (
            "max_lateral_exchange",
            f.max_lateral_exchange,
            report.omega.value,
        ),
        ("sagittal_exchange", f.sagittal_exchange, report.sigma.value),
    ] {
        assert!(
            ((value as f64) - fitted).abs() < 1e-6 * fitted.abs(),
            "{name}"
        );
    }
    // The estimator's CoM offset is corrected by the fitted offset.
    let e0 = capture_step_core::Config::default().estimation;
    assert!(((loaded.estimation.com_offset_x - e0.com_offset_x) as f64 + offset[0]).abs() < 1e-3);
    assert!(((loaded.estimation.com_offset_y - e0.com_offset_y) as f64 + offset[1]).abs() < 1e-3);
    // Everything else is the base's.
    assert_eq!(loaded.motion, base.motion);
    assert_eq!(loaded.footstep.zmp_bounds, base.footstep.zmp_bounds);

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_path).expect("read json"))
            .expect("json");
    for key in ["C", "alpha", "delta", "omega", "sigma"] {
        let v = json[key]["value"].as_f64().expect("value");
        let s = json[key]["std"].as_f64().expect("std");
        assert!(v.is_finite() && s.is_finite() && s > 0.0, "{key}");
    }
    assert_eq!(
        json["steps"].as_array().map(Vec::len),
        Some(report.steps.len())
    );
    assert!(
        json["steps"][0]["residuals"][1]["rms_inliers"]
            .as_f64()
            .is_some()
    );
}

#[test]
fn noise_free_logs_are_fitted_almost_exactly() {
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = FootstepConfig::default();
    let logs = write_logs(dir.path(), "clean", &truth, 8.0, &Disturbance::none());
    let report = fit(dir.path(), &logs);
    check_recovery(&report, &truth, [0.0, 0.0], 2e-4, "noise-free");
}

#[test]
fn the_uncertainties_cover_the_errors() {
    // Two independent seeds of the far set: each parameter's error should lie within
    // a few of its reported standard deviations (a loose check that std is not off by
    // an order of magnitude).
    let truth = far_config();
    for seed in [21, 22] {
        let dir = tempfile::tempdir().expect("temp dir");
        let logs = write_logs(
            dir.path(),
            "cov",
            &truth,
            8.0,
            &Disturbance::issue(seed, [0.0, 0.0]),
        );
        let report = fit(dir.path(), &logs);
        let stds = [
            report.c.std,
            report.alpha.std,
            report.delta.std,
            report.omega.std,
            report.sigma.std,
        ];
        for ((name, fitted, t), std) in parameters(&report, &truth).into_iter().zip(stds) {
            let z = (fitted - t).abs() / std;
            eprintln!("seed {seed}: {name} error/std = {z:.2}");
            assert!(
                z < 5.0,
                "seed {seed}: {name} error {} is {z} std",
                fitted - t
            );
        }
    }
}

#[test]
fn a_delayed_velocity_column_is_compensated_by_the_velocity_delay_option() {
    // The core's 5-sample velocity lags 2 ticks (20 ms at 100 Hz). Logged so, with the
    // issue's noise and spikes, and fitted with velocity_delay = 0.02 s.
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = far_config();
    let disturbance = Disturbance {
        velocity_delay_rows: 2,
        ..Disturbance::issue(31, [0.0, 0.0])
    };
    let logs = write_logs(dir.path(), "lag", &truth, 12.0, &disturbance);
    let paths: Vec<&std::path::Path> = logs.iter().map(|(p, _)| p.as_path()).collect();
    let options = FitOptions {
        velocity_delay: 0.02,
        ..FitOptions::default()
    };
    let report = fit_files(&paths, &options).expect("fit");
    check_recovery(&report, &truth, [0.0, 0.0], 0.02, "delay compensated");
    // Without the option the lag biases the fit (reported, not asserted beyond being
    // worse for C, whose estimate couples position and velocity).
    let plain = fit_files(&paths, &FitOptions::default()).expect("fit");
    let (with, without) = (
        relative_error(report.c.value, 3.5),
        relative_error(plain.c.value, 3.5),
    );
    eprintln!("C error with the delay option {with:.5}, without {without:.5}");
    assert!(with < without);
}

#[test]
fn the_end_of_step_prediction_is_exact_with_the_true_pendulum_only() {
    // Noise-free logs: the world's own LIPM propagation is the truth, so predicting each
    // step's last row from its first with the true C leaves only the log's rounding,
    // while a C 30 % off misses by centimetres.
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = FootstepConfig::default();
    let logs = write_logs(dir.path(), "pred", &truth, 8.0, &Disturbance::none());
    let parsed: Vec<capture_step_fit::Log> = logs
        .iter()
        .map(|(p, _)| capture_step_fit::read_log(p).expect("log"))
        .collect();
    let report = capture_step_fit::fit_logs(&parsed, &FitOptions::default()).expect("fit");
    let c = truth.pendulum_constant as f64;
    let exact = capture_step_fit::prediction_error(&parsed, &report, c, [0.0, 0.0]);
    let wrong = capture_step_fit::prediction_error(&parsed, &report, 1.3 * c, [0.0, 0.0]);
    eprintln!("true C: {exact:?}\nC × 1.3: {wrong:?}");
    assert!(exact.steps >= 60);
    assert!(exact.position_rmse.iter().all(|e| *e < 1e-5), "{exact:?}");
    assert!(exact.velocity_rmse.iter().all(|e| *e < 1e-4), "{exact:?}");
    assert!(wrong.position_rmse[1] > 0.01, "{wrong:?}");
    // The report's own prediction uses the fitted pendulum: as good as the truth.
    assert!(report.prediction.position_rmse.iter().all(|e| *e < 1e-5));
}

#[test]
fn a_command_change_within_one_log_is_handled() {
    // One continuous walk: in place for 10 s, then a three-tick command ramp to
    // forward walking for 10 s more. The steps around the change are not used for
    // α, δ, ω, σ, and the ramp's intermediate commands are no calibration commands.
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = FootstepConfig::default();
    let schedule = [
        (10.0, [0.25, 0.0, 0.0]),
        (10.01, [0.5, 0.0, 0.0]),
        (10.02, [0.75, 0.0, 0.0]),
        (10.03, [1.0, 0.0, 0.0]),
    ];
    let g = common::generate_scheduled(
        &truth,
        [0.0, 0.0, 0.0],
        &schedule,
        20.0,
        &Disturbance::issue(71, [0.0; 2]),
        [1.0, 1.0],
        false,
    );
    assert!(!g.fell);
    let joined = dir.path().join("joined.csv");
    std::fs::write(&joined, &g.csv).expect("write");
    let sideways = write_logs(
        dir.path(),
        "side",
        &truth,
        10.0,
        &Disturbance::issue(73, [0.0; 2]),
    );
    let mut paths: Vec<&std::path::Path> = vec![joined.as_path()];
    paths.extend(sideways[3..5].iter().map(|(p, _)| p.as_path()));
    let report = fit_files(&paths, &FitOptions::default()).expect("fit");
    // The world itself is back on the nominal orbit by the end (the mean end-of-step
    // location of its last ten exchanges is σ): the configuration is the truth.
    let tail: Vec<f64> = g.exchange_x.iter().rev().take(10).copied().collect();
    let sigma_world = tail.iter().sum::<f64>() / tail.len() as f64;
    assert!((sigma_world - truth.sagittal_exchange as f64).abs() < 1e-4);
    // The offset within 4 standard uncertainties (this test has half the rows of the
    // others: ±0.43 mm).
    check_recovery_with(&report, &truth, [0.0, 0.0], 0.02, None, "command change");
    // The transitional steps, whose CoM did not move like the pendulum about the ankle
    // (the ankle's ZMP at the toe for about five steps), are left out of the shared
    // fit (measured while building: with neither that nor the robust regression of
    // the end states σ came out 7 % off; with the robust regression alone, 2.2 % and
    // b_x 1.6 mm off).
    assert!(
        report.summary.steps_rejected >= 3,
        "{}",
        report.summary.steps_rejected
    );
    assert!(
        report.commands.iter().all(|c| c.usable_steps >= 3),
        "{:?}",
        report.commands
    );
    assert!(
        report
            .commands
            .iter()
            .all(|c| [0.0, 1.0].contains(&c.command[0])),
        "{:?}",
        report.commands
    );
}

#[test]
fn a_model_misfit_far_above_the_sensor_noise_keeps_c_in_its_range_and_near_the_truth() {
    // A real robot's CoM is not quite a pendulum: its legs swing, its ZMP rolls. Here a
    // smooth 1.5 mm wobble at 4 Hz (consistent between position and velocity) with
    // encoder-like position noise (50 µm) and 2 mm/s velocity noise: the misfit is 30×
    // the position noise. The fit must keep C inside `c_range` and near the truth. (The
    // MuJoCo kid-size robot's logs, whose misfit is of another shape, once sent C to
    // ~1e51: `capture-step-sim/tests/kid_size.rs`.)
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = far_config();
    let disturbance = Disturbance {
        position_std: 5e-5,
        velocity_std: 0.002,
        spike: 0.0,
        spike_rows: 0,
        wobble: [0.0015, 4.0],
        ..Disturbance::issue(41, [0.0, 0.0])
    };
    let logs = write_logs(dir.path(), "wobble", &truth, 12.0, &disturbance);
    let paths: Vec<&std::path::Path> = logs.iter().map(|(p, _)| p.as_path()).collect();
    let options = FitOptions::default();
    let report = fit_files(&paths, &options).expect("a misfit above the noise still fits");
    let c = report.c.value;
    eprintln!(
        "wobble: C fitted {c:.4} ± {:.4}, truth {}",
        report.c.std, truth.pendulum_constant
    );
    assert!(c.is_finite() && report.c.std.is_finite());
    assert!(c > options.c_range[0] && c < options.c_range[1], "C = {c}");
    let err = relative_error(c, truth.pendulum_constant as f64);
    assert!(err < 0.05, "C = {c} vs {}: {err}", truth.pendulum_constant);
}
