//! `tune`: CMA-ES on a tiny budget writes a partial config that loads, reproducibly
//! from its seed; bad parameter names are errors naming them; pushes in the score count
//! as plain push runs do.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_core::estimation::AttitudeSource;
use capture_step_sim::Robot;
use capture_step_sim::push::{DIRECTIONS, push_run};
use capture_step_sim::survey::thread_pool;
use capture_step_sim::tune::{
    BOUND_PENALTY, INVALID_SCORE, Parameter, PushScoring, TuneSettings, apply_override_files,
    apply_overrides, best_config_toml, candidate_values, get_parameter, parse_parameters,
    pushed_survivors, score, tune, with_parameters,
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
        pushes: None,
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

/// Override files that leave the attitude source other than what the robot's IMU
/// delivers (here: fused attitude for a raw gyro + accelerometer) are refused like the
/// same mismatch in the robot's own `config.toml`, naming the file that set it; before,
/// they loaded and every IMU reading was rejected (`IMU_INVALID` on every tick, the
/// ankle feedback silent). Only the layered result counts.
#[test]
fn overrides_that_do_not_match_the_robots_imu_are_an_error() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    assert_eq!(
        robot.config.estimation.attitude.source,
        AttitudeSource::GyroAccelerometerFilter
    );
    let dir = tempfile::tempdir().expect("temporary folder");
    let fused = dir.path().join("fused.toml");
    std::fs::write(&fused, "[estimation.attitude]\nsource = \"ImuAttitude\"\n").expect("writes");
    let raw = dir.path().join("raw.toml");
    std::fs::write(
        &raw,
        "[estimation.attitude]\nsource = \"GyroAccelerometerFilter\"\n",
    )
    .expect("writes");
    let other = dir.path().join("other.toml");
    std::fs::write(&other, "[motion]\nswing_lift_height = 0.05\n").expect("writes");

    let e = apply_override_files(&robot, &[fused.clone(), other.clone()])
        .expect_err("the IMU delivers gyro + accelerometer")
        .to_string();
    assert!(
        e.contains("fused.toml") && e.contains("estimation.attitude.source"),
        "{e}"
    );
    // One layer may set what a later one sets back; the matching source is accepted.
    let layered = apply_override_files(&robot, &[fused.clone(), raw.clone()]).expect("matches");
    assert_eq!(
        layered.config.estimation.attitude.source,
        AttitudeSource::GyroAccelerometerFilter
    );
    apply_override_files(&robot, &[other, raw]).expect("matches the IMU");
    // A single layer on its own is only the core's business.
    apply_overrides(&robot, &fused).expect("a valid core configuration");
}

#[test]
fn bounds_parse_and_project_candidates_into_the_box() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let start = get_parameter(&robot.config, "motion.swing_lift_height").expect("numeric");
    let (lo, hi) = (start - 0.01, start + 0.005);
    let p = parse_parameters(
        &robot.config,
        &[format!("motion.swing_lift_height::{lo}:{hi}")],
    )
    .expect("bounded, default scale");
    assert_eq!(p[0].bounds, Some([lo, hi]));
    assert_eq!(
        p[0].scale,
        (0.2 * start.abs()).max(0.01),
        "the empty scale is the default"
    );
    // Projection and its distance in scale units, by hand: start + z·scale clamped.
    let q = Parameter {
        name: "x".into(),
        start: 0.03,
        scale: 0.01,
        bounds: Some([0.02, 0.035]),
    };
    let close =
        |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-9;
    assert!(
        close(q.value_at(0.2), (0.032, 0.0)),
        "{:?}",
        q.value_at(0.2)
    );
    assert!(
        close(q.value_at(1.0), (0.035, 0.5)),
        "{:?}",
        q.value_at(1.0)
    );
    assert!(
        close(q.value_at(-2.0), (0.02, 1.0)),
        "{:?}",
        q.value_at(-2.0)
    );
    let unbounded = Parameter {
        bounds: None,
        ..q.clone()
    };
    assert!(close(unbounded.value_at(-2.0), (0.01, 0.0)));
    // What `tune` scores: the projected values, penalised by the squared distance.
    let (values, penalty) = candidate_values(&[q.clone(), unbounded.clone()], &[1.0, -2.0]);
    assert_eq!(values.len(), 2);
    assert!(
        (values[0] - 0.035).abs() < 1e-12 && (values[1] - 0.01).abs() < 1e-12,
        "{values:?}"
    );
    assert!((penalty - BOUND_PENALTY * 0.25).abs() < 1e-9, "{penalty}");
    let (_, inside) = candidate_values(std::slice::from_ref(&q), &[0.2]);
    assert_eq!(inside, 0.0);
    let (values, penalty) = candidate_values(&[q], &[f64::NAN]);
    assert!(
        values[0].is_nan(),
        "a NaN point stays NaN (validation rejects it)"
    );
    assert_eq!(penalty, INVALID_SCORE, "but its penalty is finite");

    for (entry, needle) in [
        (
            format!("motion.swing_lift_height:0.01:{hi}:{lo}"),
            "must be below",
        ),
        (
            "motion.swing_lift_height:0.01:0.5:0.6".to_string(),
            "lies outside",
        ),
        (
            "motion.swing_lift_height:0.01:low:0.6".to_string(),
            "min `low` is not a number",
        ),
        (
            "motion.swing_lift_height:0.01:0.5".to_string(),
            "name:scale:min:max",
        ),
        (
            "motion.swing_lift_height::0:inf".to_string(),
            "max must be finite",
        ),
    ] {
        let e = parse_parameters(&robot.config, std::slice::from_ref(&entry)).expect_err(&entry);
        assert!(
            e.contains("motion.swing_lift_height") && e.contains(needle),
            "{entry}: {e}"
        );
    }
}

/// Settings that score the kid robot in place closed loop on `seed` for 5.5 s, tuning
/// only the latency, with `pushes`.
fn in_place_settings(robot: &Robot, seed: u64, pushes: Option<PushScoring>) -> TuneSettings {
    TuneSettings {
        parameters: parse_parameters(&robot.config, &["footstep.latency".to_string()])
            .expect("parameters"),
        commands: vec![[0.0, 0.0, 0.0]],
        seeds: vec![seed],
        duration: 5.5,
        closed_loop: true,
        generations: 1,
        population: Some(2),
        sigma: 0.5,
        velocity_weight: 5.0,
        step_weight: 1.0,
        seed: 1,
        pushes,
    }
}

/// Pushes at `impulses`, two phases, weight 2, after 3 s.
fn two_phase_scoring(impulses: Vec<f64>) -> PushScoring {
    PushScoring {
        impulses,
        phases: 2,
        weight: 2.0,
        after: 3.0,
    }
}

/// `tune --push-impulse`: the pushes of a score are counted as plain push runs from
/// t = 0 count them (the score pauses each phase's walk at its trigger and continues
/// it per direction), a small push is survived and a huge one is not, and the score
/// adds the weight times the fraction that fell.
#[test]
fn pushes_in_the_score_recount_with_plain_push_runs() {
    let kid = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/kid-size");
    let robot = Robot::load(&kid).expect("loads");
    let seed = 4;
    let start = [robot.config.footstep.latency as f64];
    let walking = score(&robot, &in_place_settings(&robot, seed, None), &start);
    assert_eq!((walking.pushes, walking.pushes_survived), (0, 0));
    for (impulse, expected) in [(0.25, 8), (6.0, 0)] {
        let scoring = two_phase_scoring(vec![impulse]);
        scoring.validate().expect("valid");
        let mut plain = 0;
        for k in 0..scoring.phases {
            for (_, direction) in DIRECTIONS {
                let (outcome, _) = push_run(
                    &robot,
                    [0.0; 3],
                    true,
                    &scoring.push(direction, impulse, k),
                    seed,
                )
                .expect("runs");
                assert!(outcome.applied.is_some(), "the push came");
                plain += usize::from(!outcome.fell);
            }
        }
        let counted = pushed_survivors(&robot, &scoring, [0.0; 3], true, seed).expect("counts");
        assert_eq!(counted, plain, "{impulse} N·s");
        assert_eq!(counted, expected, "{impulse} N·s");

        let pushed = score(
            &robot,
            &in_place_settings(&robot, seed, Some(scoring)),
            &start,
        );
        assert_eq!((pushed.pushes, pushed.pushes_survived), (8, counted));
        let fell = (8 - counted) as f64 / 8.0;
        assert!(
            (pushed.score - walking.score - 2.0 * fell).abs() < 1e-12,
            "{} = {} + 2 × {fell}",
            pushed.score,
            walking.score
        );
    }
    // Several impulses: each direction × phase at each.
    let both = two_phase_scoring(vec![0.25, 6.0]);
    assert_eq!(both.runs(), 16);
    assert_eq!(
        pushed_survivors(&robot, &both, [0.0; 3], true, seed).expect("counts"),
        8
    );
    let pushed = score(&robot, &in_place_settings(&robot, seed, Some(both)), &start);
    assert_eq!((pushed.pushes, pushed.pushes_survived), (16, 8));
    assert!((pushed.score - walking.score - 2.0 * 0.5).abs() < 1e-12);
    // Bad push settings are errors naming the flag.
    for (scoring, flag) in [
        (
            PushScoring {
                impulses: vec![],
                phases: 4,
                weight: 1.0,
                after: 5.0,
            },
            "--push-impulse",
        ),
        (
            PushScoring {
                impulses: vec![1.0, f64::NAN],
                phases: 4,
                weight: 1.0,
                after: 5.0,
            },
            "--push-impulse",
        ),
        (
            PushScoring {
                impulses: vec![1.0],
                phases: 0,
                weight: 1.0,
                after: 5.0,
            },
            "--push-phases",
        ),
        (
            PushScoring {
                impulses: vec![1.0],
                phases: 4,
                weight: -1.0,
                after: 5.0,
            },
            "--push-weight",
        ),
    ] {
        let e = scoring.validate().expect_err("invalid").to_string();
        assert!(e.contains(flag), "{e}");
    }
}
