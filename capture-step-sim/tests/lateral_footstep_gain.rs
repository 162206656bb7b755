//! The divisor of Eq. (33) on the simulated robot (`footstep.lateral_footstep_gain`,
//! `docs/paper-notes.md` N16, capture-step-sim/README.md "The divisor of Eq. (33)"). The
//! NimbRo-class CPG searched at a higher lift (`tuned/nimbro-op2-class-open-loop-lift.toml`)
//! steps sideways the right way open loop, but barely widens its steps: its pendulum fit
//! (the `gait` recipe of `scripts/fit-robot.sh`) gives ω − δ of a few millimetres, and on
//! the paper's divisor ω − δ the fitted robot falls. With the divisor its swing foot
//! actually moves per unit A_y (`Config::kinematic_lateral_footstep_gain`: K5·(1 − η)·
//! (thigh + shank)·cos φ₀, about 0.1 m) the same fitted robot walks ±0.5 sideways the
//! commanded way, no footstep layer on top.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::Robot;
use capture_step_sim::sim::{Scenario, WalkResult, run_robot};

fn walk_20s(robot: &Robot, command: [f32; 3], seed: u64) -> WalkResult {
    run_robot(robot, &Scenario::walk(command, 20.0), seed, |_, _| Ok(())).expect("runs")
}

/// The lift CPG with the `gait` fit of `scripts/fit-robot.sh` (`common::gait_fit`).
fn fitted_lift_robot() -> Robot {
    let shipped = Robot::load(common::robot_dir()).expect("loads");
    let lift = common::robot_dir().join("../../tuned/nimbro-op2-class-open-loop-lift.toml");
    let robot = capture_step_sim::tune::apply_overrides(&shipped, &lift).expect("layers");
    let (fitted, _) = common::gait_fit(&robot);
    // δ of this gait is below the shipped min_step_width / 2 (measured: δ 0.106, ω 0.112);
    // the fit keeps the step limits valid.
    fitted
        .config
        .validate()
        .expect("the gait fit validates on this robot");
    fitted
}

fn assert_finite(result: &WalkResult, what: &str) {
    for row in &result.log {
        let t = &row.telemetry;
        assert!(
            [
                t.amplitude.x,
                t.amplitude.y,
                t.amplitude.yaw,
                t.step_time,
                t.zmp.y
            ]
            .iter()
            .chain(row.targets.0.iter())
            .all(|v| v.is_finite()),
            "{what}: a non-finite value at {} s",
            row.time
        );
    }
}

#[test]
fn the_kinematic_divisor_walks_the_lift_gait_sideways_on_its_fit() {
    let fitted = fitted_lift_robot();
    let footstep = &fitted.config.footstep;
    let paper_divisor = footstep.max_lateral_exchange - footstep.min_lateral_exchange;
    let kinematic = fitted.config.kinematic_lateral_footstep_gain();
    // The two divisors differ by an order of magnitude on this gait (measured: 5.8 mm
    // against 0.0997 m).
    assert_eq!(
        footstep.lateral_footstep_gain, 0.0,
        "the fit sets no divisor"
    );
    assert!(paper_divisor < 0.02, "ω − δ = {paper_divisor}");
    assert!(
        (kinematic - 0.09968).abs() < 1e-4,
        "kinematic g_y = {kinematic}"
    );

    // On the paper's divisor the fitted robot falls walking left (measured on seeds 3–6,
    // 60 s: 0 of 28 runs at issue 8's seven commands survive, all within 9 s).
    let paper = walk_20s(&fitted, [0.0, 0.5, 0.0], 5);
    assert!(paper.summary.fell, "{:?}", paper.summary);

    // With the kinematic divisor it walks, and sideways the way it is told (measured
    // over seeds 7–20, 60 s: 98 of 98 runs, 0.5 left +0.033 m/s, 0.5 right −0.024 m/s;
    // these 20 s walks: +0.035 and −0.009). The shipped gait drifts the wrong way at
    // 0.011–0.014 m/s, so 5 mm/s the commanded way tells the two apart.
    let mut kinematic_robot = fitted.clone();
    kinematic_robot.config.footstep.lateral_footstep_gain = kinematic;
    kinematic_robot.config.validate().expect("valid");
    for (command, seed) in [
        ([0.0, 0.5, 0.0], 5),
        ([0.0, -0.5, 0.0], 6),
        ([0.0, 0.0, 0.0], 3),
    ] {
        let result = walk_20s(&kinematic_robot, command, seed);
        let what = format!("{command:?}, seed {seed}");
        assert!(!result.summary.fell, "{what}: {:?}", result.summary);
        assert_finite(&result, &what);
        let vy = result.summary.achieved.vy;
        eprintln!("{what}: vy {vy:.4} m/s");
        assert!(vy.is_finite(), "{what}: vy {vy}");
        if command[1] != 0.0 {
            assert!(
                vy * f64::from(command[1]).signum() > 0.005,
                "{what}: sideways at {vy} m/s"
            );
        }
    }
}

/// Both divisors from the kinematics and the deadbeat step
/// (`tuned/nimbro-op2-class-lift-kinematic.toml`) on the same fit: every direction the
/// commanded way. Measured over seeds 3–20, 60 s: 125 of 126 survive; in place 0.002
/// m/s, 0.5 forward 0.098, backward −0.021, sideways +0.040 / −0.033; these 20 s walks
/// 0.001, −0.009, 0.126, +0.044, −0.024. With the lateral divisor alone the same fit
/// creeps forward in place at 0.025 m/s and goes forward under the backward command.
#[test]
fn both_kinematic_divisors_and_the_deadbeat_step_walk_every_direction() {
    let fitted = fitted_lift_robot();
    let layer = common::robot_dir().join("../../tuned/nimbro-op2-class-lift-kinematic.toml");
    let robot = capture_step_sim::tune::apply_overrides(&fitted, &layer).expect("layers");
    let f = &robot.config.footstep;
    // The file's values are the config's own kinematic ones, and it leaves the fit alone.
    assert!(
        (f.lateral_footstep_gain - robot.config.kinematic_lateral_footstep_gain()).abs() < 1e-4
    );
    assert!(
        (f.sagittal_footstep_gain - robot.config.kinematic_sagittal_footstep_gain()).abs() < 1e-4
    );
    assert_eq!(
        f.sagittal_exchange,
        fitted.config.footstep.sagittal_exchange
    );
    assert_eq!(
        f.max_lateral_exchange,
        fitted.config.footstep.max_lateral_exchange
    );
    for (command, seed, check) in [
        ([0.0, 0.0, 0.0], 3, (0usize, -0.01, 0.01)),
        ([-0.5, 0.0, 0.0], 4, (0, -1.0, -0.005)),
        ([0.5, 0.0, 0.0], 5, (0, 0.05, 1.0)),
        ([0.0, 0.5, 0.0], 5, (1, 0.01, 1.0)),
        ([0.0, -0.5, 0.0], 6, (1, -1.0, -0.01)),
    ] {
        let result = walk_20s(&robot, command, seed);
        let what = format!("{command:?}, seed {seed}");
        assert!(!result.summary.fell, "{what}: {:?}", result.summary);
        assert_finite(&result, &what);
        let a = &result.summary.achieved;
        let v = [a.vx, a.vy][check.0];
        eprintln!("{what}: vx {:.4}, vy {:.4} m/s", a.vx, a.vy);
        assert!(
            v.is_finite() && v > check.1 && v < check.2,
            "{what}: {v} m/s"
        );
    }
}
