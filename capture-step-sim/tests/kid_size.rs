//! The second robot (`robots/kid-size`: half the leg length, 4.67 kg, one XM430-W350 per
//! joint) runs through the same harness from its own folder, no code change: it loads,
//! stands, its open-loop gait steps in place and walks slowly forward, and closed loop
//! (on its tuned, not yet fitted, parameters) it walks forward, backward and sideways,
//! and at issue 8's ±0.5 commands it moves the way it is commanded.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_core::JointId;
use capture_step_sim::sim::Scenario;
use capture_step_sim::{Robot, run_walk};
use std::path::PathBuf;

fn kid_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("robots")
        .join("kid-size")
}

#[test]
fn the_kid_size_robot_loads_and_adds_up() {
    let robot = Robot::load(kid_dir()).expect("loads");
    assert_eq!(robot.name, "kid-size");
    assert_eq!(robot.joints.len(), 20);
    for (joint, id) in robot.joints.iter().zip(JointId::ALL) {
        assert_eq!(joint.id, id);
        assert_eq!(joint.actuators.len(), 1, "{}", joint.mjcf_name);
    }
    assert_eq!(robot.model.nu(), 20);
    let total: f64 = robot.model.body_mass().iter().sum();
    assert!((total - 4.67).abs() < 1e-9, "total mass {total} kg");
    // Its own chain, not the NimbRo's.
    assert_eq!(robot.config.estimation.thigh_length, 0.17);
    assert_eq!(robot.config.estimation.hip_width, 0.09);
}

#[test]
fn it_stands_and_its_open_loop_gait_steps_and_walks() {
    let stand = run_walk(kid_dir(), &Scenario::stand(5.0), 1).expect("runs");
    assert!(!stand.summary.fell, "{:?}", stand.summary);
    for command in [[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]] {
        let mut scenario = Scenario::walk(command, 20.0);
        scenario.closed_loop = false;
        let result = run_walk(kid_dir(), &scenario, 1).expect("runs");
        let s = &result.summary;
        assert!(!s.fell, "{command:?}: {s:?}");
        assert!(s.step_frequency_hz > 2.0, "{command:?}: {s:?}");
        // Forward faster than in place (both creep forward: the lean that keeps the
        // compliant ankles upright).
        if command[0] > 0.0 {
            assert!(s.achieved.vx > 0.09, "{s:?}");
        }
    }
}

#[test]
fn closed_loop_it_walks_forward_backward_and_sideways() {
    // Measured (README, "The second robot"): 4 of 4 seeds (3–6) survive 60 s at each of
    // these commands; here seed 3, 20 s each.
    for command in [
        [0.2, 0.0, 0.0],
        [-0.2, 0.0, 0.0],
        [0.0, 0.2, 0.0],
        [0.0, 0.0, -0.2],
    ] {
        let result = run_walk(kid_dir(), &Scenario::walk(command, 20.0), 3).expect("runs");
        let s = &result.summary;
        assert!(!s.fell, "{command:?}: {s:?}");
        assert!(s.step_frequency_hz > 3.0, "{command:?}: {s:?}");
    }
}

#[test]
fn closed_loop_at_half_speed_it_moves_the_way_it_is_commanded() {
    // Issue 8's ±0.5 commands. Measured (README, "Ankle feedback on the kid robot"):
    // at seed 3 over 20 s it moves vx 0.214 and -0.081 m/s at +-0.5 forward (0.088 in
    // place: it creeps forward), vy 0.115 and -0.032 at +-0.5 sideways, vyaw 0.630 and
    // -0.637 rad/s turning. The bounds keep about half of each margin.
    let walk = |command: [f32; 3]| {
        let result = run_walk(kid_dir(), &Scenario::walk(command, 20.0), 3).expect("runs");
        let s = result.summary;
        assert!(!s.fell, "{command:?}: {s:?}");
        let a = s.achieved;
        assert!(
            a.vx.is_finite() && a.vy.is_finite() && a.vyaw.is_finite(),
            "{command:?}: {a:?}"
        );
        a
    };
    let in_place = walk([0.0, 0.0, 0.0]);
    let forward = walk([0.5, 0.0, 0.0]);
    assert!(
        forward.vx - in_place.vx > 0.06,
        "{forward:?} vs {in_place:?}"
    );
    let backward = walk([-0.5, 0.0, 0.0]);
    assert!(backward.vx < -0.04, "{backward:?}");
    let left = walk([0.0, 0.5, 0.0]);
    assert!(left.vy > 0.05, "{left:?}");
    let right = walk([0.0, -0.5, 0.0]);
    assert!(right.vy < -0.01, "{right:?}");
    let counter_clockwise = walk([0.0, 0.0, 0.5]);
    assert!(counter_clockwise.vyaw > 0.3, "{counter_clockwise:?}");
    let clockwise = walk([0.0, 0.0, -0.5]);
    assert!(clockwise.vyaw < -0.3, "{clockwise:?}");
}

#[test]
fn its_open_loop_logs_fit_a_pendulum_near_the_one_its_com_height_gives() {
    // The paper's calibration step on the kid robot: open loop in place, forward and
    // sideways, then `fit`. Its CoM is not quite a pendulum (compliant ankles roll the
    // ZMP), so the misfit is far above the encoder noise; the fit used to run C to ~1e51
    // on these logs ("104 samples with weight for 1275 parameters"). Independent check:
    // the fitted C lies near √(g/h), h the true CoM height MuJoCo reports.
    let dir = tempfile::tempdir().expect("temporary folder");
    let mut paths = Vec::new();
    let mut heights = Vec::new();
    for (i, command) in [
        [0.0, 0.0, 0.0],
        [0.2, 0.0, 0.0],
        [0.0, 0.2, 0.0],
        [0.0, -0.2, 0.0],
    ]
    .into_iter()
    .enumerate()
    {
        let mut scenario = Scenario::walk(command, 15.0);
        scenario.closed_loop = false;
        let result = run_walk(kid_dir(), &scenario, 3).expect("runs");
        assert!(!result.summary.fell, "{command:?}: {:?}", result.summary);
        heights.extend(result.log.iter().map(|r| r.truth.com[2]));
        let path = dir.path().join(format!("open-loop-{i}.csv"));
        capture_step_sim::log::write_csv(&path, &result.log).expect("writes");
        paths.push(path);
    }
    let paths: Vec<&std::path::Path> = paths.iter().map(|p| p.as_path()).collect();
    let options = capture_step_fit::FitOptions::default();
    let report = capture_step_fit::fit_files(&paths, &options).expect("the open-loop logs fit");
    let height = heights.iter().sum::<f64>() / heights.len() as f64;
    let geometric = libm::sqrt(9.81 / height);
    let c = report.c.value;
    eprintln!(
        "kid-size fit: C = {c:.3} ± {:.3} 1/s, √(g/h) = {geometric:.3} 1/s (h = {height:.3} m)",
        report.c.std
    );
    assert!(c.is_finite() && report.c.std.is_finite() && report.c.std > 0.0);
    assert!(c > options.c_range[0] && c < options.c_range[1], "C = {c}");
    assert!(
        c > 0.8 * geometric && c < 1.5 * geometric,
        "C = {c} vs √(g/h) = {geometric}"
    );
    for p in [&report.alpha, &report.delta, &report.omega, &report.sigma] {
        assert!(p.value.is_finite() && p.std.is_finite());
    }
    // ω from the realised footstep gives a configuration that loads as it is (the CoM's
    // ω, measured, lies at or below δ on this robot: its exchange distance does not
    // widen when it walks sideways).
    let options = capture_step_fit::FitOptions {
        omega_from_footstep: true,
        ..options
    };
    let report = capture_step_fit::fit_files(&paths, &options).expect("fits");
    eprintln!(
        "kid-size fit: omega from the footstep {:.4}, from the exchange {:.4}, delta {:.4}",
        report.omega.value,
        report.omega_from_exchange.expect("kept").value,
        report.delta.value
    );
    let robot = Robot::load(kid_dir()).expect("loads");
    let fitted = capture_step_fit::fitted_config(&robot.config, &report, true);
    fitted
        .validate()
        .expect("the fitted configuration validates");
}

#[test]
fn state_estimation_from_encoders_and_imu_agrees_with_the_simulated_physics() {
    // The CoM state the controller measures (joint encoders + IMU, through the sensor
    // model's noise, quantisation and 15 ms delay) against MuJoCo's own whole-body CoM
    // in the same support-foot frame, at the instant the readings describe. Measured
    // (seed 3, 0.2 forward, 10 s; capture-step-sim/README.md, "How well footstep control knows the CoM state"):
    // x bias −3.9 mm, sd 1.7 mm; y sd 6.7 mm; ẋ sd 0.029, ẏ sd 0.087 m/s.
    let robot = Robot::load(kid_dir()).expect("loads");
    let result = run_walk(kid_dir(), &Scenario::walk([0.2, 0.0, 0.0], 10.0), 3).expect("runs");
    assert!(!result.summary.fell, "{:?}", result.summary);
    let e = capture_step_sim::analysis::state_error(
        &result.log,
        robot.sensors.observation_delay,
        robot.sensors.actuation_delay,
    );
    // About 8.5 s of walking at 100 Hz, less the ticks next to an exchange.
    assert!(e.samples > 600, "{}", e.samples);
    let m = &e.measured;
    for stat in [m.x_m, m.vx_mps, m.y_m, m.vy_mps]
        .iter()
        .chain([e.filtered.x_m, e.predicted.vy_mps].iter())
    {
        assert!(stat.bias.is_finite() && stat.sd.is_finite() && stat.rms.is_finite());
    }
    assert!(m.x_m.bias.abs() < 0.01 && m.x_m.sd < 0.004, "{:?}", m.x_m);
    assert!(m.y_m.bias.abs() < 0.01 && m.y_m.sd < 0.012, "{:?}", m.y_m);
    assert!(m.vx_mps.rms < 0.06, "{:?}", m.vx_mps);
    assert!(m.vy_mps.rms < 0.15, "{:?}", m.vy_mps);
    // The timing matters: against the truth of the tick itself (no observation delay)
    // rx's lateral position is further off. (Against the truth 30 ms before the tick
    // it is closer still — 6.6 against 7.7 mm rms, measured: the lateral estimate lags
    // beyond the sensor delay, through the attitude filter.)
    let w = capture_step_sim::analysis::state_error(&result.log, 0.0, 0.0);
    assert!(
        w.measured.y_m.rms > m.y_m.rms * 1.1,
        "{:?} against {:?}",
        w.measured.y_m,
        m.y_m
    );
}

#[test]
fn its_tuned_footstep_control_layers_on_a_fit_without_touching_the_fitted_values() {
    // `tuned/kid-size-one-c-footstep.toml` goes on top of `out/fit/kid-size/one-c.toml`
    // (README, "Footstep control tuned on the fitted values"). Here the fitted layer is
    // the robot's own config.toml under the fit's header: the tuned layer must load on
    // top of it and leave it fitted, i.e. set none of the fitted keys.
    let tuned = kid_dir().join("../../tuned/kid-size-one-c-footstep.toml");
    let robot = Robot::load(kid_dir()).expect("loads");
    let layered = capture_step_sim::tune::apply_overrides(&robot, &tuned).expect("layers");
    assert_ne!(
        layered.config.footstep.latency,
        robot.config.footstep.latency
    );
    assert_eq!(
        layered.config.footstep.pendulum_constant,
        robot.config.footstep.pendulum_constant
    );
    // Its divisor of Eq. (33) is the one the gait's kinematics give, not a searched
    // value (docs/paper-notes.md N16): K5·(1 − η)·(thigh + shank)·cos φ₀ of this robot.
    let kinematic = robot.config.kinematic_lateral_footstep_gain();
    assert!(
        (layered.config.footstep.lateral_footstep_gain - kinematic).abs() < 1e-5,
        "{} against {kinematic}",
        layered.config.footstep.lateral_footstep_gain
    );
    // So is its divisor of Eq. (32): K8·(1 − η)·(thigh + shank)·cos θ₀, rounded to 0.0660.
    let kinematic = robot.config.kinematic_sagittal_footstep_gain();
    assert!(
        (layered.config.footstep.sagittal_footstep_gain - kinematic).abs() < 1e-4,
        "{} against {kinematic}",
        layered.config.footstep.sagittal_footstep_gain
    );
    let dir = tempfile::tempdir().expect("temporary folder");
    let fitted = dir.path().join("one-c.toml");
    common::write_fitted_layer(&fitted, &kid_dir().join("config.toml"));
    let p =
        capture_step_sim::push::Provenance::of(&kid_dir().join("config.toml"), &[fitted, tuned]);
    assert!(p.fitted, "{p:?}");
}

/// The kid's shipped stack, as `scripts/fit-robot.sh` and the README build it: the one-C
/// fit (open-loop logs of 30 s at seed 3 in place, 0.2 forward, ±0.2 sideways;
/// `--velocity-delay 0.02 --omega-from-footstep`), then `tuned/kid-size-one-c-footstep.toml`.
/// Its sagittal divisor of Eq. (32) (`footstep.sagittal_footstep_gain`, the gait's own
/// K8·(1 − η)·(thigh + shank)·cos θ₀) keeps the walk that fell without it: 0.5 left,
/// seed 31, fell at 9.4 s on the fit's σ. Measured at issue 8's seven commands, 60 s:
/// 574 of 574 (seeds 3–10, 13–86) with the divisor, 559 of 574 without.
#[test]
fn the_sagittal_divisor_keeps_the_kid_walk_that_fell_on_sigma() {
    use capture_step_sim::sim::run_robot;
    let robot = Robot::load(kid_dir()).expect("loads");
    let (fitted, _) = common::open_loop_fit(
        &robot,
        &capture_step_fit::FitOptions {
            velocity_delay: 0.02,
            omega_from_footstep: true,
            ..capture_step_fit::FitOptions::default()
        },
    );
    let tuned = kid_dir().join("../../tuned/kid-size-one-c-footstep.toml");
    let stack = capture_step_sim::tune::apply_overrides(&fitted, &tuned).expect("layers");
    let sigma = stack.config.footstep.sagittal_exchange;
    assert!(
        stack.config.footstep.sagittal_footstep_gain > 3.0 * sigma,
        "the divisor {} against σ = {sigma}",
        stack.config.footstep.sagittal_footstep_gain
    );
    let mut on_sigma = stack.clone();
    on_sigma.config.footstep.sagittal_footstep_gain = 0.0;
    let walk = |r: &Robot| {
        run_robot(r, &Scenario::walk([0.0, 0.5, 0.0], 14.0), 31, |_, _| Ok(())).expect("runs")
    };
    let before = walk(&on_sigma);
    eprintln!("on sigma: {:?}", before.summary.fell_at_s);
    assert!(before.summary.fell, "{:?}", before.summary);
    let after = walk(&stack);
    eprintln!("on the divisor: vy {:.4}", after.summary.achieved.vy);
    assert!(!after.summary.fell, "{:?}", after.summary);
    assert!(
        after.summary.achieved.vy > 0.05,
        "{:?}",
        after.summary.achieved
    );
    for row in &after.log {
        let t = &row.telemetry;
        assert!(
            [t.amplitude.x, t.amplitude.y, t.step_time, t.zmp.x]
                .iter()
                .chain(row.targets.0.iter())
                .all(|v| v.is_finite()),
            "a non-finite value at {} s",
            row.time
        );
    }
}
