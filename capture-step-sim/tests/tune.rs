//! `tune`: CMA-ES on a tiny budget writes a partial config that loads, reproducibly
//! from its seed; bad parameter names are errors naming them.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::Robot;
use capture_step_sim::survey::thread_pool;
use capture_step_sim::tune::{
    TuneSettings, apply_overrides, best_config_toml, get_parameter, parse_parameters, tune,
    with_parameters,
};

fn settings(robot: &Robot) -> TuneSettings {
    let params = [
        "motion.halt_pose.foot_pitch".to_string(),
        "motion.swing_lift_height:0.005".to_string(),
    ];
    TuneSettings {
        parameters: parse_parameters(&robot.config, &params).expect("parameters"),
        commands: vec![[0.0, 0.0, 0.0]],
        seeds: vec![1],
        duration: 5.5,
        closed_loop: false,
        generations: 1,
        population: Some(3),
        sigma: 0.5,
        velocity_weight: 5.0,
        step_weight: 1.0,
        seed: 7,
    }
}

#[test]
fn tune_on_a_tiny_budget_writes_a_loadable_config_reproducibly() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let s = settings(&robot);
    assert_eq!(s.parameters[1].scale, 0.005);
    let a = tune(&robot, &s, &thread_pool(2).expect("pool"), false).expect("tunes");
    let b = tune(&robot, &s, &thread_pool(1).expect("pool"), false).expect("tunes");
    assert_eq!(a, b, "the same seed on 1 and 2 threads");
    assert_eq!(a.evaluations, 4, "baseline + a population of 3");
    assert!(a.best.score <= a.baseline.score);
    assert_eq!(a.history.len(), 1);

    let text = best_config_toml(&a, "capture-step-sim tune (test)");
    assert!(
        text.starts_with("# Tuned by `capture-step-sim tune`"),
        "{text}"
    );
    assert!(
        text.contains("capture-step-sim tune (test)") && text.contains("Score"),
        "{text}"
    );
    let dir = tempfile::tempdir().expect("temporary folder");
    let path = dir.path().join("tuned.toml");
    std::fs::write(&path, &text).expect("writes");
    let tuned = apply_overrides(&robot, &path).expect("the written config loads");
    for (p, v) in a.settings.parameters.iter().zip(&a.best.values) {
        let got = get_parameter(&tuned.config, &p.name).expect("numeric");
        assert_eq!(got as f32, *v as f32, "{}", p.name);
    }
    // Everything not tuned keeps the robot's value.
    assert_eq!(tuned.config.footstep, robot.config.footstep);
}

#[test]
fn bad_parameters_are_errors_naming_them() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let e =
        parse_parameters(&robot.config, &["motion.no_such_gain".to_string()]).expect_err("unknown");
    assert!(e.contains("motion.no_such_gain"), "{e}");
    let e = parse_parameters(&robot.config, &["motion.swing_lift_height:-1".to_string()])
        .expect_err("negative scale");
    assert!(e.contains("motion.swing_lift_height"), "{e}");
    let e = with_parameters(
        &robot.config,
        &["motion.max_step_frequency".to_string()],
        &[-3.0],
    )
    .expect_err("the core rejects it");
    assert!(e.contains("motion.max_step_frequency"), "{e}");
    let dir = tempfile::tempdir().expect("temporary folder");
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, "[motion]\nswing_lift_hieght = 0.03\n").expect("writes");
    let e = apply_overrides(&robot, &path)
        .expect_err("typo")
        .to_string();
    assert!(
        e.contains("bad.toml") && e.contains("motion.swing_lift_hieght"),
        "{e}"
    );
}
