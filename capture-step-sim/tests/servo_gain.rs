//! The NimbRo-OP2-class model's best diagnosis for not translating: the servos' P gain
//! (README, "Why it does not translate: the servos' P gain"). At the model's P = 32 the
//! shipped open-loop gait steps at 0.5 forward without going anywhere, and the
//! reference robot's larger swing (lift 0.06 m, K8 0.2) does not walk; with every servo at
//! P = 64 (`servo_gain_scale` 2) that swing walks forward faster than the reference
//! velocity. Ground truth, open loop (the gait does not depend on the noise's seed
//! except through the support detection), one seed.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::faults::FaultConfig;
use capture_step_sim::sim::{Scenario, run_robot};
use capture_step_sim::{Robot, WalkSummary};

fn forward_open_loop(robot: &Robot) -> WalkSummary {
    let mut scenario = Scenario::walk([0.5, 0.0, 0.0], 20.0);
    scenario.closed_loop = false;
    run_robot(robot, &scenario, 3, |_, _| Ok(()))
        .expect("runs")
        .summary
}

fn with_reference_swing(robot: &Robot) -> Robot {
    let mut r = robot.clone();
    r.config.motion.swing_lift_height = 0.06;
    r.config.motion.sagittal_swing_gain = 0.2;
    r
}

#[test]
fn stiffer_servos_turn_the_swing_into_travel() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let stiff = robot
        .with_faults(&FaultConfig {
            servo_gain_scale: 2.0,
            ..FaultConfig::default()
        })
        .expect("valid faults");

    let shipped = forward_open_loop(&robot);
    assert!(!shipped.fell, "{shipped:?}");
    assert!(shipped.step_frequency_hz > 2.0, "it steps: {shipped:?}");
    assert!(
        shipped.achieved.vx.is_finite() && shipped.achieved.vx.abs() < 0.03,
        "at P = 32 it steps in place: {shipped:?}"
    );

    // The reference swing at P = 32 does not walk: on the gait before 2026-12-25 it fell;
    // on the gait searched with sideways commands it stands without a step (measured:
    // step frequency 0, vx 0.002 m/s).
    let soft = forward_open_loop(&with_reference_swing(&robot));
    assert!(
        soft.fell || (soft.achieved.vx.is_finite() && soft.achieved.vx.abs() < 0.03),
        "the reference swing at P = 32: {soft:?}"
    );

    let walking = forward_open_loop(&with_reference_swing(&stiff));
    assert!(!walking.fell, "{walking:?}");
    // The reference velocity at V̌x = 0.5 is 0.157 m/s.
    assert!(
        walking.achieved.vx > 0.25,
        "at P = 64 the reference swing walks: {walking:?}"
    );
}
