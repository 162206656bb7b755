//! The paper's calibration step on the NimbRo-OP2-class robot, end to end (issue 9): its
//! open-loop gait is logged as `scripts/fit-robot.sh` logs it, the pendulum is fitted
//! (the `gait` variant: C from the step time, ω and σ from the realised footstep), and
//! the robot then walks closed loop on the fitted values with the footstep-control layer
//! tuned on them (`tuned/nimbro-op2-class-gait-footstep.toml`, which sets none of the
//! fitted keys, with the lateral ZMP off). Without that layer the same fitted values fall:
//! the layer is what the test is about, and that fall is checked too
//! (capture-step-sim/README.md, "Fitted parameters on the NimbRo-class robot with
//! footstep control tuned on them", "A gait searched with sideways commands"). On the
//! gait shipped since 2026-12-25 the layer as the search left it, with its lateral ZMP and
//! its rate limit of 0.2 /s, survives too (126 of 126 runs of 60 s, seeds 3–20, measured;
//! it drifts sideways the wrong way at 0.023 m/s, the shipped layer at 0.011–0.014), so
//! the fall of that layer this test used to check is gone with the old gait.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::Robot;
use capture_step_sim::sim::{Scenario, run_robot};
use std::path::PathBuf;

fn tuned_layer() -> PathBuf {
    common::robot_dir().join("../../tuned/nimbro-op2-class-gait-footstep.toml")
}

/// A closed-loop walk of 20 s at `command` (V̌x, V̌y, V̌ψ) on `seed`.
fn walk_20s(robot: &Robot, command: [f32; 3], seed: u64) -> capture_step_sim::sim::WalkResult {
    run_robot(robot, &Scenario::walk(command, 20.0), seed, |_, _| Ok(())).expect("runs")
}

/// The `gait` fit of `scripts/fit-robot.sh` on this robot (`common::gait_fit`), checked
/// for sanity and validity.
fn fitted_robot() -> Robot {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let (fitted, report) = common::gait_fit(&robot);
    // A sanity bound, not the fit's own arithmetic: C lies above √(g/h) for this robot's
    // CoM height (about 0.64 m: 3.9 1/s) and well below the hand-set 12.25 of its
    // config.toml, which is a closed-loop tuning knob, not a pendulum of this gait
    // (measured with these logs: 6.46 ± 0.13 1/s).
    let c = report.c.value;
    assert!(c.is_finite() && c > 4.0 && c < 10.0, "C = {c}");
    for p in [&report.alpha, &report.delta, &report.omega, &report.sigma] {
        assert!(p.value.is_finite() && p.std.is_finite(), "{p:?}");
    }
    fitted
        .config
        .validate()
        .expect("the gait fit validates on this robot");
    fitted
}

#[test]
fn walks_closed_loop_on_its_fitted_pendulum_with_the_tuned_footstep_layer() {
    let fitted = fitted_robot();
    let layered = capture_step_sim::tune::apply_overrides(&fitted, &tuned_layer()).expect("layers");
    // The layer leaves every fitted value as the fit wrote it.
    let (f, l) = (&fitted.config.footstep, &layered.config.footstep);
    assert_eq!(f.pendulum_constant, l.pendulum_constant);
    assert_eq!(f.lateral_apex_distance, l.lateral_apex_distance);
    assert_eq!(f.min_lateral_exchange, l.min_lateral_exchange);
    assert_eq!(f.max_lateral_exchange, l.max_lateral_exchange);
    assert_eq!(f.sagittal_exchange, l.sagittal_exchange);
    assert_eq!(
        fitted.config.estimation.com_offset_x,
        layered.config.estimation.com_offset_x
    );
    // The layer's lateral ZMP is off (docs/paper-notes.md N15).
    assert_eq!(l.zmp_bounds.y_min, 0.0);
    assert_eq!(l.zmp_bounds.y_max, 0.0);
    // Held-out seeds (the layer was tuned on seeds 11 to 14), closed loop, 20 s, at
    // issue 8's magnitude.
    for (command, seed) in [
        ([0.0, 0.0, 0.0], 3),
        ([0.5, 0.0, 0.0], 4),
        ([0.0, 0.5, 0.0], 5),
        ([0.0, 0.0, -0.5], 6),
    ] {
        let result = walk_20s(&layered, command, seed);
        assert!(
            !result.summary.fell,
            "{command:?}, seed {seed}: {:?}",
            result.summary
        );
        for row in &result.log {
            let t = &row.telemetry;
            let values = [
                t.amplitude.x,
                t.amplitude.y,
                t.amplitude.yaw,
                t.step_time,
                t.zmp.x,
                t.zmp.y,
                t.com_filtered.x,
                t.com_filtered.vx,
                t.com_filtered.y,
                t.com_filtered.vy,
            ];
            assert!(
                values
                    .iter()
                    .chain(row.targets.0.iter())
                    .all(|v| v.is_finite()),
                "{command:?}, seed {seed}: a non-finite value at {} s",
                row.time
            );
        }
    }
    // The same fitted values without the layer: the walk at 0.5 left on seed 5 that the
    // layer survives above falls (measured: at 11.7 s; over seeds 3–20 at 60 s the fit
    // alone survives 0 of 18 runs at 0.5 left and right and 76 of 126 at issue 8's seven
    // commands, the layer 126 of 126).
    let result = walk_20s(&fitted, [0.0, 0.5, 0.0], 5);
    assert!(result.summary.fell, "{:?}", result.summary);
}
