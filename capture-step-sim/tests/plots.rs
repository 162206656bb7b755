//! `walk --plot`: the three SVG plots are written, non-empty, titled and labelled.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::plot::write_walk_plots;
use capture_step_sim::sim::{Scenario, run_robot};
use capture_step_sim::{Robot, SimError};

#[test]
fn walk_plots_are_written_and_labelled() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let result = run_robot(&robot, &Scenario::walk([0.2, 0.0, 0.0], 4.0), 1, |_, _| {
        Ok(())
    })
    .expect("runs");
    // Ticks with the feet unloaded (no centre of pressure), as in a flight or a fall.
    let mut log = result.log;
    for row in log.iter_mut().step_by(7) {
        row.truth.cop_in_support = None;
    }
    let dir = tempfile::tempdir().expect("temporary folder");
    let out = dir.path().join("plots");
    let files = write_walk_plots(
        &out,
        &log,
        "test run",
        robot.config.footstep.pendulum_constant,
    )
    .expect("plots");
    let names: Vec<String> = files
        .iter()
        .map(|p| {
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        })
        .collect();
    assert_eq!(
        names,
        ["top_view.svg", "time_traces.svg", "com_lateral.svg"]
    );
    let expect = [
        (
            "top_view.svg",
            ["Top view — test run", "world x (m)", "CoM (ground truth)"],
        ),
        (
            "time_traces.svg",
            [
                "Time traces — test run",
                "time (s)",
                "swing amplitude A (1)",
            ],
        ),
        (
            "com_lateral.svg",
            [
                "Fig. 5",
                "lateral CoM y in the support-foot frame (m)",
                "LIPM reference",
            ],
        ),
    ];
    // The true centre of pressure is drawn against Z_x, also with unloaded ticks.
    let traces = std::fs::read_to_string(out.join("time_traces.svg")).expect("reads");
    assert!(traces.contains("true centre of pressure x"));
    for (name, texts) in expect {
        let svg = std::fs::read_to_string(out.join(name)).expect("reads");
        assert!(svg.len() > 5_000, "{name}: {} bytes", svg.len());
        assert!(svg.starts_with("<svg"), "{name}");
        // Lines were drawn, not only axes.
        assert!(svg.matches("<polyline").count() >= 3, "{name}");
        for t in texts {
            assert!(svg.contains(t), "{name} lacks `{t}`");
        }
    }
}

#[test]
fn plotting_an_empty_log_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().expect("temporary folder");
    let e = write_walk_plots(dir.path(), &[], "empty", 12.0).expect_err("nothing to plot");
    assert!(matches!(e, SimError::Scenario(_)), "{e}");
}
