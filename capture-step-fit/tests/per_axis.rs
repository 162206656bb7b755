//! One pendulum constant per axis (`FitOptions::per_axis_pendulum`).
//!
//! Ground truth: the pendulum constants the synthetic world walked with. The pendulum
//! world has one C for both axes; a configuration with `sagittal_pendulum_constant`
//! ≠ 0 walks the generator's composite world ([`common::SagittalWorld`]: the x axis of
//! a second world with C = C_x, driven by the same commands and exchanging on the same
//! ticks), with the open-loop walker's nominal orbit planned for C_x and C_y.

mod common;

use capture_step_core::footstep::FootstepConfig;
use capture_step_fit::{
    Estimate, FitOptions, FitReport, OutputOptions, fit_files, fitted_config, write_outputs,
};
use common::{Disturbance, far_config, relative_error, write_logs};
use std::path::{Path, PathBuf};

const C_X: f32 = 2.5;
const C_Y: f32 = 3.5;

/// far_config with its own sagittal pendulum constant C_x = 2.5 (C_y = 3.5).
fn two_pendulum_config() -> FootstepConfig {
    let config = FootstepConfig {
        sagittal_pendulum_constant: C_X,
        ..far_config()
    };
    assert_eq!(config.pendulum_constant, C_Y);
    config.validate().expect("a valid configuration");
    config
}

/// Seconds per log with C_x ≠ C_y: the sagittal C has the least information (only the
/// forward and backward logs swing the sagittal CoM; at 12 s its standard uncertainty
/// is ≈ 1.3 %, at 48 s ≈ 0.6 %).
const TWO_PENDULUM_SECONDS: f64 = 48.0;

/// The issue's noise logs of `config`, `seconds` each, checked to walk the nominal gait.
fn logs(
    dir: &Path,
    config: &FootstepConfig,
    seconds: f64,
    seed: u64,
    offset: [f64; 2],
) -> Vec<PathBuf> {
    let logs = write_logs(
        dir,
        "axis",
        config,
        seconds,
        &Disturbance::issue(seed, offset),
    );
    for (_, g) in &logs {
        assert!(
            !g.fell && g.max_zmp < 1e-4,
            "the generator must walk the nominal gait (max ZMP {})",
            g.max_zmp
        );
    }
    logs.into_iter().map(|(p, _)| p).collect()
}

fn fit(paths: &[PathBuf], per_axis_pendulum: bool) -> FitReport {
    let paths: Vec<&Path> = paths.iter().map(|p| p.as_path()).collect();
    let options = FitOptions {
        per_axis_pendulum,
        ..FitOptions::default()
    };
    fit_files(&paths, &options).expect("the synthetic logs fit")
}

/// Checks `estimate` against `truth` within `tolerance` (relative), with a finite,
/// positive uncertainty; returns the relative error.
fn check(label: &str, name: &str, estimate: Estimate, truth: f64, tolerance: f64) -> f64 {
    let err = relative_error(estimate.value, truth);
    eprintln!(
        "{label}: {name} fitted {:.5} ± {:.5}, truth {truth:.5}, error {:.3} % ({:.2} σ)",
        estimate.value,
        estimate.std,
        100.0 * err,
        (estimate.value - truth).abs() / estimate.std
    );
    assert!(
        estimate.value.is_finite() && estimate.std.is_finite() && estimate.std > 0.0,
        "{label}: {name} = {estimate:?}"
    );
    assert!(
        err < tolerance,
        "{label}: {name} = {} vs {truth}: {err}",
        estimate.value
    );
    err
}

/// α, δ, ω, σ against the configuration the world walked (2 %).
fn check_reference(label: &str, report: &FitReport, truth: &FootstepConfig) {
    for (name, estimate, value) in [
        ("alpha", report.alpha, truth.lateral_apex_distance),
        ("delta", report.delta, truth.min_lateral_exchange),
        ("omega", report.omega, truth.max_lateral_exchange),
        ("sigma", report.sigma, truth.sagittal_exchange),
    ] {
        check(label, name, estimate, value as f64, 0.02);
    }
}

#[test]
fn per_axis_fit_recovers_different_sagittal_and_lateral_constants() {
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = two_pendulum_config();
    let offset = [0.012, -0.006];
    let paths = logs(dir.path(), &truth, TWO_PENDULUM_SECONDS, 23, offset);

    let per_axis = fit(&paths, true);
    let c_x = per_axis.c_x.expect("a per-axis fit reports C_x");
    check("per axis", "C_x", c_x, C_X as f64, 0.02);
    check("per axis", "C_y", per_axis.c, C_Y as f64, 0.02);
    assert_eq!(per_axis.pendulum_constants(), [c_x.value, per_axis.c.value]);
    check_reference("per axis", &per_axis, &truth);
    // C from the step time replaces the lateral C_y only: the step time is the lateral
    // orbit's (2·acosh(δ/α)/C_y), and C_x stays the trajectory's.
    let timed = fit_files(
        &paths.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
        &FitOptions {
            per_axis_pendulum: true,
            c_from_step_time: true,
            ..FitOptions::default()
        },
    )
    .expect("fit");
    check(
        "per axis, C from the step time",
        "C_y",
        timed.c,
        C_Y as f64,
        0.02,
    );
    assert_eq!(timed.c_x, Some(c_x));
    assert_eq!(timed.c_from_trajectory, Some(per_axis.c));
    assert_eq!(timed.pendulum_constants(), [c_x.value, timed.c.value]);
    for (name, b, true_b) in [
        ("b_x", per_axis.com_offset.x, offset[0]),
        ("b_y", per_axis.com_offset.y, offset[1]),
    ] {
        eprintln!(
            "per axis: {name} {:.5} ± {:.5}, truth {true_b}",
            b.value, b.std
        );
        assert!((b.value - true_b).abs() < 1e-3, "{name}: {b:?}");
    }

    // One C for both axes cannot fit both: the lateral swing dominates it, so it lies
    // between the two, far from C_x, and the sagittal residuals are larger.
    let shared = fit(&paths, false);
    assert!(shared.c_x.is_none());
    let c = shared.c.value;
    let errors = [relative_error(c, C_X as f64), relative_error(c, C_Y as f64)];
    let rms = |r: &FitReport| r.summary.rms_inliers;
    eprintln!(
        "shared: C = {c:.5} ± {:.5} (error {:.2} % to C_x, {:.2} % to C_y); RMS inliers \
         x {:.5} / {:.5} m, ẋ {:.5} / {:.5} m/s, y {:.5} / {:.5} m, ẏ {:.5} / {:.5} m/s \
         (shared / per axis); s² {:.4} / {:.4}",
        shared.c.std,
        100.0 * errors[0],
        100.0 * errors[1],
        rms(&shared)[0],
        rms(&per_axis)[0],
        rms(&shared)[1],
        rms(&per_axis)[1],
        rms(&shared)[2],
        rms(&per_axis)[2],
        rms(&shared)[3],
        rms(&per_axis)[3],
        shared.summary.variance_factor,
        per_axis.summary.variance_factor,
    );
    assert!(
        c > C_X as f64 && c < C_Y as f64,
        "the shared C {c} lies between C_x and C_y"
    );
    assert!(errors[0] > 0.2, "the shared C {c} is far from C_x");
    assert!(
        rms(&shared)[1] > 1.05 * rms(&per_axis)[1],
        "the shared fit's sagittal velocity residuals are larger: {} vs {}",
        rms(&shared)[1],
        rms(&per_axis)[1]
    );
    for ch in 0..4 {
        assert!(
            rms(&shared)[ch] >= rms(&per_axis)[ch] * (1.0 - 1e-3),
            "channel {ch}: the per-axis fit is not worse"
        );
    }
}

#[test]
fn per_axis_fit_of_one_pendulum_recovers_the_same_constant_on_both_axes() {
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = far_config();
    let paths = logs(dir.path(), &truth, 12.0, 29, [0.0, 0.0]);
    let report = fit(&paths, true);
    let c_x = report.c_x.expect("C_x");
    let c = truth.pendulum_constant as f64;
    check("one pendulum, per axis", "C_x", c_x, c, 0.02);
    check("one pendulum, per axis", "C_y", report.c, c, 0.02);
    check_reference("one pendulum, per axis", &report, &truth);
}

#[test]
fn per_axis_outputs_name_both_constants() {
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = two_pendulum_config();
    let paths = logs(dir.path(), &truth, 12.0, 31, [0.0, 0.0]);
    let report = fit(&paths, true);
    let c_x = report.c_x.expect("C_x");

    // The configuration: lateral C_y as `pendulum_constant`, C_x as the sagittal one;
    // written as TOML the controller reads and validates.
    let base = capture_step_core::Config {
        footstep: far_config(),
        ..capture_step_core::Config::default()
    };
    let toml_path = dir.path().join("fitted.toml");
    let json_path = dir.path().join("fit.json");
    let written = write_outputs(
        &report,
        &base,
        &OutputOptions {
            correct_com_offset: true,
            scale_swing_gains: false,
            kinematic_footstep_gains: false,
            toml: Some(&toml_path),
            json: Some(&json_path),
        },
    )
    .expect("outputs written");
    assert!(written.validation.is_ok(), "{:?}", written.validation);
    let loaded: capture_step_core::Config =
        toml::from_str(&std::fs::read_to_string(&toml_path).expect("toml")).expect("a Config");
    loaded.validate().expect("valid");
    let f = &loaded.footstep;
    assert_eq!(f.pendulum_constant, report.c.value as f32);
    assert_eq!(f.sagittal_pendulum_constant, c_x.value as f32);
    assert!(relative_error(f.sagittal_pendulum_constant as f64, C_X as f64) < 0.05);

    // The JSON: `C` is C_y, `C_x` the sagittal one.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_path).expect("json")).expect("json");
    assert_eq!(json["C"]["value"].as_f64(), Some(report.c.value));
    assert_eq!(json["C_x"]["value"].as_f64(), Some(c_x.value));
    assert_eq!(json["C_x"]["std"].as_f64(), Some(c_x.std));
    assert_eq!(
        json["prediction"]["sagittal_pendulum_constant"].as_f64(),
        Some(c_x.value)
    );
    // Without the option the key is absent and the sagittal constant 0 ("none").
    let shared = fit(&paths, false);
    let shared_json = capture_step_fit::report_json(&shared).expect("json");
    let shared_json: serde_json::Value = serde_json::from_str(&shared_json).expect("json");
    assert!(shared_json.get("C_x").is_none() && shared_json.get("C").is_some());
    assert_eq!(
        fitted_config(&base, &shared, false)
            .footstep
            .sagittal_pendulum_constant,
        0.0
    );

    // A C_x outside the core's range gives a configuration whose error names it.
    let mut low = report.clone();
    low.c_x = Some(Estimate {
        value: 0.3,
        std: 0.01,
    });
    let err = fitted_config(&base, &low, false)
        .validate()
        .expect_err("C_x = 0.3 is outside [0.5, 20]");
    assert_eq!(err.parameter, "footstep.sagittal_pendulum_constant");
    assert!(
        err.to_string()
            .contains("footstep.sagittal_pendulum_constant")
    );
}

#[test]
fn the_binary_fits_per_axis_with_its_flag() {
    let dir = tempfile::tempdir().expect("temp dir");
    let truth = two_pendulum_config();
    let paths = logs(dir.path(), &truth, TWO_PENDULUM_SECONDS, 37, [0.0, 0.0]);
    let base = dir.path().join("base.toml");
    let base_config = capture_step_core::Config {
        footstep: far_config(),
        ..capture_step_core::Config::default()
    };
    std::fs::write(
        &base,
        capture_step_fit::config_toml(&base_config).expect("toml"),
    )
    .expect("write the base");
    let out = dir.path().join("fitted.toml");
    let plots = dir.path().join("plots");
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_capture-step-fit"))
        .args(paths.iter().map(|p| p.as_os_str()))
        .arg("--per-axis-pendulum")
        .arg("--base")
        .arg(&base)
        .arg("--out")
        .arg(&out)
        .arg("--plot")
        .arg(&plots)
        .output()
        .expect("run the binary");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{output:?}");
    let value = |name: &str| -> f64 {
        let line = stdout
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no {name} line in {stdout}"));
        line.split_whitespace()
            .nth(2)
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{line}"))
    };
    assert!(relative_error(value("C_x"), C_X as f64) < 0.02, "{stdout}");
    assert!(relative_error(value("C_y"), C_Y as f64) < 0.02, "{stdout}");
    assert!(!stdout.lines().any(|l| l.starts_with("C ")), "{stdout}");
    let config: capture_step_core::Config =
        toml::from_str(&std::fs::read_to_string(&out).expect("toml")).expect("a Config");
    config.validate().expect("valid");
    assert!((config.footstep.sagittal_pendulum_constant as f64 - value("C_x")).abs() < 1e-4);
    assert!((config.footstep.pendulum_constant as f64 - value("C_y")).abs() < 1e-4);
    let svg = std::fs::read_to_string(plots.join("axis-0.svg")).expect("svg");
    assert!(svg.contains("C_x = ") && svg.contains("C_y = "));
}
