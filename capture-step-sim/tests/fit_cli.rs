//! `capture-step-sim fit` is the fitting tool of `capture-step-fit` behind the
//! simulator's CLI: its errors name the file, and a log that cannot determine a
//! parameter says which and why.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::log::write_csv;
use capture_step_sim::sim::Scenario;
use std::process::Command;

fn sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_capture-step-sim"))
}

#[test]
fn a_missing_log_is_named() {
    let out = sim()
        .args(["fit", "/nonexistent/walk.csv"])
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/walk.csv"), "{err}");
}

#[test]
fn a_log_without_sideways_walking_names_omega() {
    // Five seconds of the open-loop gait in place: a valid log, too little to fit ω.
    let mut scenario = Scenario::walk([0.0, 0.0, 0.0], 6.0);
    scenario.closed_loop = false;
    let result = capture_step_sim::run_walk(common::robot_dir(), &scenario, 1).expect("runs");
    let dir = tempfile::tempdir().expect("temporary folder");
    let log = dir.path().join("in-place.csv");
    write_csv(&log, &result.log).expect("writes");
    let out = sim()
        .arg("fit")
        .arg(&log)
        .arg("--out")
        .arg(dir.path().join("fitted.toml"))
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("omega"), "{err}");
}
