//! Garbage in: a clear error naming the file, the line and the column — never a
//! panic, never a NaN parameter.

mod common;

use capture_step_core::footstep::FootstepConfig;
use capture_step_fit::{FitError, FitOptions, fit_files, fit_logs, read_log_from_reader};
use common::{Disturbance, generate, write_logs};

const HEADER: &str = "time,com_x,com_vx,com_y,com_vy,support,cmd_x,cmd_y,cmd_yaw";

fn read(text: &str) -> Result<capture_step_fit::Log, FitError> {
    read_log_from_reader("test.csv", text.as_bytes())
}

/// The error's message names the file, and the line and column if given.
fn names(err: &FitError, line: Option<u64>, column: Option<&str>) {
    let msg = err.to_string();
    assert!(msg.contains("test.csv") || msg.contains(".csv"), "{msg}");
    if let Some(line) = line {
        assert!(msg.contains(&format!("line {line}")), "{msg}");
    }
    if let Some(column) = column {
        assert!(msg.contains(&format!("`{column}`")), "{msg}");
    }
}

#[test]
fn an_empty_file_is_an_error() {
    let err = read("").expect_err("empty");
    assert!(matches!(err, FitError::Empty { .. }), "{err:?}");
    names(&err, Some(1), None);
    let err = read(&format!("{HEADER}\n")).expect_err("header only");
    assert!(matches!(err, FitError::Empty { .. }), "{err:?}");
}

#[test]
fn a_missing_column_is_named() {
    let err = read("time,com_x,com_vx,com_y,support,cmd_x,cmd_y,cmd_yaw\n0,0,0,0.1,1,0,0,0\n")
        .expect_err("missing com_vy");
    assert!(matches!(err, FitError::MissingColumn { .. }), "{err:?}");
    names(&err, Some(1), Some("com_vy"));
}

#[test]
fn nan_and_non_numeric_cells_are_named() {
    let text = format!("{HEADER}\n0,0,0,0.1,0.1,1,0,0,0\n0.01,0,NaN,0.1,0.1,1,0,0,0\n");
    let err = read(&text).expect_err("NaN");
    assert!(matches!(err, FitError::NotFinite { .. }), "{err:?}");
    names(&err, Some(3), Some("com_vx"));
    let text = format!("{HEADER}\n0,0,0,0.1,0.1,1,0,0,0\n0.01,0,0,0.1,0.1,1,0,inf,0\n");
    let err = read(&text).expect_err("inf");
    names(&err, Some(3), Some("cmd_y"));
    let text = format!("{HEADER}\n0,0,0,0.1,0.1,1,0,0,0\n0.01,0,0,abc,0.1,1,0,0,0\n");
    let err = read(&text).expect_err("text");
    assert!(matches!(err, FitError::NotNumeric { .. }), "{err:?}");
    names(&err, Some(3), Some("com_y"));
    let text = format!("{HEADER}\n0,0,0,0.1,0.1,,0,0,0\n");
    let err = read(&text).expect_err("empty cell");
    names(&err, Some(2), Some("support"));
}

#[test]
fn a_bad_support_value_is_named() {
    let text = format!("{HEADER}\n0,0,0,0.1,0.1,0,0,0,0\n");
    let err = read(&text).expect_err("support 0");
    assert!(matches!(err, FitError::BadSupport { .. }), "{err:?}");
    names(&err, Some(2), Some("support"));
}

#[test]
fn time_must_increase() {
    let text = format!(
        "{HEADER}\n0,0,0,0.1,0.1,1,0,0,0\n0.02,0,0,0.1,0.2,1,0,0,0\n0.02,0,0,0.1,0.3,1,0,0,0\n"
    );
    let err = read(&text).expect_err("repeated time");
    assert!(matches!(err, FitError::NonMonotonicTime { .. }), "{err:?}");
    names(&err, Some(4), Some("time"));
}

#[test]
fn a_constant_com_is_an_error() {
    let mut text = format!("{HEADER}\n");
    for i in 0..300 {
        let support = if (i / 50) % 2 == 0 { 1 } else { -1 };
        text.push_str(&format!(
            "{},0.01,0,0.19,0,{support},0,0,0\n",
            i as f64 * 0.01
        ));
    }
    let err = read(&text).expect_err("constant");
    assert!(matches!(err, FitError::ConstantCom { .. }), "{err:?}");
    names(&err, Some(2), Some("com_y"));
}

#[test]
fn one_step_is_too_few() {
    // A real walking log cut to a single support run (plus nothing around it).
    let g = generate(
        &FootstepConfig::default(),
        [0.0, 0.0, 0.0],
        3.0,
        &Disturbance::none(),
    );
    let mut lines = g.csv.lines();
    let header = lines.next().expect("header");
    let support_col = header
        .split(',')
        .position(|h| h == "support")
        .expect("support");
    let rows: Vec<&str> = lines.collect();
    let first_support = rows[0]
        .split(',')
        .nth(support_col)
        .expect("cell")
        .to_string();
    let one: Vec<&str> = rows
        .iter()
        .copied()
        .take_while(|r| r.split(',').nth(support_col) == Some(first_support.as_str()))
        .collect();
    let text = format!("{header}\n{}\n", one.join("\n"));
    let log = read_log_from_reader("test.csv", text.as_bytes()).expect("a valid log");
    let err = fit_logs(&[log], &FitOptions::default()).expect_err("one step");
    assert!(matches!(err, FitError::TooFewSteps { .. }), "{err:?}");
    names(&err, Some(2), Some("support"));
}

#[test]
fn too_few_steps_for_one_command_is_named() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cfg = FootstepConfig::default();
    let mut logs = write_logs(
        dir.path(),
        "ok",
        &cfg,
        6.0,
        &Disturbance::issue(3, [0.0, 0.0]),
    );
    // A short log of another command: about three steps, none settled.
    let short = generate(
        &cfg,
        [0.3, 0.0, 0.0],
        1.6,
        &Disturbance::issue(4, [0.0, 0.0]),
    );
    let path = dir.path().join("short.csv");
    std::fs::write(&path, &short.csv).expect("write");
    logs.push((path.clone(), short));
    let paths: Vec<&std::path::Path> = logs.iter().map(|(p, _)| p.as_path()).collect();
    let err = fit_files(&paths, &FitOptions::default()).expect_err("too few steps");
    assert!(matches!(err, FitError::TooFewSteps { .. }), "{err:?}");
    let msg = err.to_string();
    assert!(
        msg.contains("short.csv") && msg.contains("`cmd_x`") && msg.contains("line "),
        "{msg}"
    );
}

#[test]
fn logs_without_sideways_or_forward_walking_name_the_missing_parameter() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cfg = FootstepConfig::default();
    let g = generate(
        &cfg,
        [0.0, 0.0, 0.0],
        8.0,
        &Disturbance::issue(5, [0.0, 0.0]),
    );
    let path = dir.path().join("inplace.csv");
    std::fs::write(&path, &g.csv).expect("write");
    let err = fit_files(&[path.as_path()], &FitOptions::default()).expect_err("no omega");
    assert!(
        matches!(
            err,
            FitError::NotIdentifiable {
                parameter: "omega",
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn random_garbage_never_panics_nor_returns_nan() {
    // Logs of the right shape but random content: every outcome is an error or a
    // finite fit.
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(99);
    for trial in 0..20 {
        let mut text = format!("{HEADER}\n");
        let mut support = 1;
        for i in 0..400 {
            if rng.random::<f64>() < 0.04 {
                support = -support;
            }
            let cmd = if trial % 2 == 0 {
                (i / 100) as f64 * 0.3 - 0.4
            } else {
                0.0
            };
            text.push_str(&format!(
                "{},{},{},{},{},{support},{cmd},{},0\n",
                i as f64 * 0.01,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                -cmd
            ));
        }
        let opts = FitOptions {
            min_steps_per_command: 0,
            settle_steps: 0,
            ..FitOptions::default()
        };
        match read_log_from_reader("random.csv", text.as_bytes())
            .and_then(|l| fit_logs(&[l], &opts))
        {
            Ok(r) => {
                for v in [r.c, r.alpha, r.delta, r.omega, r.sigma] {
                    assert!(v.value.is_finite() && v.std.is_finite(), "trial {trial}");
                }
            }
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
}
