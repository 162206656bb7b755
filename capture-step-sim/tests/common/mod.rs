//! Shared helpers of the integration tests (not a test itself).
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The shipped NimbRo-OP2-class robot folder.
pub fn robot_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("robots")
        .join("nimbro-op2-class")
}

/// A copy of the shipped robot in a fresh temporary folder, with `edit(file name, text)`
/// applied to each of its three files.
pub fn edited_robot(edit: impl Fn(&str, String) -> String) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temporary folder");
    for name in ["robot.xml", "joints.toml", "config.toml"] {
        let text = std::fs::read_to_string(robot_dir().join(name)).expect("shipped robot file");
        std::fs::write(dir.path().join(name), edit(name, text)).expect("write robot file");
    }
    dir
}

/// `config` (a robot's config.toml) written to `path` under the header that `fit` writes,
/// naming `logs/in-place.csv` as its log: a layer the provenance counts as fitted.
pub fn write_fitted_layer(path: &Path, config: &Path) {
    let config = std::fs::read_to_string(config).expect("config");
    std::fs::write(
        path,
        format!(
            "{}logs/in-place.csv.\n{config}",
            capture_step_fit::FITTED_HEADER
        ),
    )
    .expect("write");
}

/// The `gait` fit of `scripts/fit-robot.sh` on `robot` ([`open_loop_fit`] with `fit
/// --velocity-delay 0.02 --c-from-step-time --omega-from-footstep --sigma-from-footstep`).
#[cfg(feature = "mujoco")]
pub fn gait_fit(
    robot: &capture_step_sim::Robot,
) -> (capture_step_sim::Robot, capture_step_fit::FitReport) {
    open_loop_fit(
        robot,
        &capture_step_fit::FitOptions {
            velocity_delay: 0.02,
            c_from_step_time: true,
            omega_from_footstep: true,
            sigma_from_footstep: true,
            ..capture_step_fit::FitOptions::default()
        },
    )
}

/// The open-loop logs `scripts/fit-robot.sh` records (30 s at seed 3: in place, 0.2
/// forward, ±0.2 sideways; in the order its `logs/*.csv` glob passes them to the fit),
/// fitted with `options` onto the robot's own config. Returns the fitted robot (not
/// validated) and the fit's report.
#[cfg(feature = "mujoco")]
pub fn open_loop_fit(
    robot: &capture_step_sim::Robot,
    options: &capture_step_fit::FitOptions,
) -> (capture_step_sim::Robot, capture_step_fit::FitReport) {
    use capture_step_sim::sim::{Scenario, run_robot};
    let dir = tempfile::tempdir().expect("temporary folder");
    let mut paths = Vec::new();
    for (name, command) in [
        ("forward", [0.2, 0.0, 0.0]),
        ("in-place", [0.0, 0.0, 0.0]),
        ("left", [0.0, 0.2, 0.0]),
        ("right", [0.0, -0.2, 0.0]),
    ] {
        let mut scenario = Scenario::walk(command, 30.0);
        scenario.closed_loop = false;
        let result = run_robot(robot, &scenario, 3, |_, _| Ok(())).expect("runs");
        assert!(!result.summary.fell, "{name}: {:?}", result.summary);
        let path = dir.path().join(format!("{name}.csv"));
        capture_step_sim::log::write_csv(&path, &result.log).expect("writes");
        paths.push(path);
    }
    let paths: Vec<&Path> = paths.iter().map(|p| p.as_path()).collect();
    let report = capture_step_fit::fit_files(&paths, options).expect("the open-loop logs fit");
    let mut fitted = robot.clone();
    fitted.config = capture_step_fit::fitted_config(&robot.config, &report, true);
    (fitted, report)
}
