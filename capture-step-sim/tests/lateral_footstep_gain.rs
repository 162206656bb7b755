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

/// The stack without the forward falls: the lift CPG with the ankle feedback's K_d at
/// 0.15 s (`tuned/nimbro-op2-class-ankle-damped.toml`) recorded and fitted together, the
/// fit's kinematic divisors (`capture_step_fit::set_kinematic_footstep_gains`, what
/// `fit --kinematic-footstep-gains` writes), then the deadbeat step with the sagittal ZMP
/// bounds at ±0.045 m (`tuned/nimbro-op2-class-omni-footstep.toml`) and the measured
/// landing weighted 0.25 (`tuned/nimbro-op2-class-measured-landing.toml`). Measured over 60 s at issue 8's seven
/// commands: seeds 3–100 686 of 686, every run the commanded way (without the weight:
/// seeds 3–50 336 of 336, seeds 51–100 349 of 350); without the weight these 20 s walks
/// on seeds 3–10 went: in place 0.005, 0.5 forward 0.040, 0.5 backward −0.0015 to −0.014
/// (each seed backward), sideways +0.039 / −0.023 m/s, turning +0.078 rad/s. With the ZMP
/// bounds at ±0.03 the backward command walks forward (+0.003 m/s, 60 s).
///
/// Last, the walk the weight keeps: seed 55 at 0.5 left falls at 5.75 s on the layer
/// without the weight (the filter's model, moved by the full commanded step at each
/// exchange, drifts behind the CoM, and the robot falls forward), and walks on with it.
#[test]
fn the_damped_ankle_stack_walks_every_direction_the_commanded_way() {
    let shipped = Robot::load(common::robot_dir()).expect("loads");
    let tuned = common::robot_dir().join("../../tuned");
    let mut robot = shipped;
    for layer in [
        "nimbro-op2-class-open-loop-lift.toml",
        "nimbro-op2-class-ankle-damped.toml",
    ] {
        robot =
            capture_step_sim::tune::apply_overrides(&robot, &tuned.join(layer)).expect("layers");
    }
    assert_eq!(robot.config.motion.ankle_feedback.derivative_gain, 0.15);
    let (mut fitted, _) = common::gait_fit(&robot);
    let notes = capture_step_fit::set_kinematic_footstep_gains(&mut fitted.config);
    assert_eq!(notes.len(), 2);
    let mut omni = fitted.clone();
    for layer in [
        "nimbro-op2-class-omni-footstep.toml",
        "nimbro-op2-class-measured-landing.toml",
    ] {
        omni = capture_step_sim::tune::apply_overrides(&omni, &tuned.join(layer)).expect("layers");
    }
    // The layer keeps the fit and the divisors.
    let (f, g) = (&omni.config.footstep, &fitted.config.footstep);
    assert_eq!(f.pendulum_constant, g.pendulum_constant);
    assert_eq!(f.sagittal_exchange, g.sagittal_exchange);
    assert_eq!(f.max_lateral_exchange, g.max_lateral_exchange);
    assert_eq!(f.lateral_footstep_gain, g.lateral_footstep_gain);
    assert_eq!(f.sagittal_footstep_gain, g.sagittal_footstep_gain);
    assert_eq!(f.zmp_bounds.x_max, 0.045);
    assert_eq!(f.measured_landing_weight, 0.25);
    // (command, seed, which velocity: 0 vx, 1 vy, 2 vyaw, open interval it lies in)
    for (command, seed, check) in [
        ([0.0, 0.0, 0.0], 3, (0usize, -0.015, 0.015)),
        ([-0.5, 0.0, 0.0], 4, (0, -1.0, 0.0)),
        ([0.5, 0.0, 0.0], 5, (0, 0.02, 1.0)),
        ([0.0, 0.5, 0.0], 6, (1, 0.01, 1.0)),
        ([0.0, -0.5, 0.0], 7, (1, -1.0, -0.01)),
        ([0.0, 0.0, 0.5], 8, (2, 0.03, 1.0)),
    ] {
        let result = walk_20s(&omni, command, seed);
        let what = format!("{command:?}, seed {seed}");
        assert!(!result.summary.fell, "{what}: {:?}", result.summary);
        assert_finite(&result, &what);
        let a = &result.summary.achieved;
        let v = [a.vx, a.vy, a.vyaw][check.0];
        eprintln!("{what}: vx {:.4}, vy {:.4}, vyaw {:.4}", a.vx, a.vy, a.vyaw);
        assert!(v.is_finite() && v > check.1 && v < check.2, "{what}: {v}");
    }
    let walk_8s = |robot: &Robot| {
        run_robot(robot, &Scenario::walk([0.0, 0.5, 0.0], 8.0), 55, |_, _| {
            Ok(())
        })
        .expect("runs")
    };
    let mut unweighted = omni.clone();
    unweighted.config.footstep.measured_landing_weight = 0.0;
    unweighted.config.validate().expect("valid");
    let fell = walk_8s(&unweighted).summary;
    assert!(
        fell.fell,
        "seed 55 at 0.5 left without the weight: {fell:?}"
    );
    let kept = walk_8s(&omni);
    assert!(
        !kept.summary.fell,
        "seed 55 at 0.5 left: {:?}",
        kept.summary
    );
    assert_finite(&kept, "seed 55 at 0.5 left");
}
