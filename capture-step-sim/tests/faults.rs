//! Fault injection (issue 11, item 3): each fault checked against something the
//! injection code does not compute (the MuJoCo model read back, ground truth, the
//! core's own fault flags, binomial statistics).
#![cfg(feature = "mujoco")]

mod common;

use capture_step_core::{Faults, ImuReading, JointId, Mode};
use capture_step_sim::faults::{
    EncoderGlitch, FaultConfig, HAL_SAFE_STOP_AFTER, ServoDropout, WeakServo,
};
use capture_step_sim::log::LogRow;
use capture_step_sim::sim::{Scenario, run_robot};
use capture_step_sim::{Robot, SimError, WalkResult};
use mujoco_rs::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn kid_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("robots")
        .join("kid-size")
}

fn kid() -> Robot {
    Robot::load(kid_dir()).expect("the kid-size robot loads")
}

fn run(robot: &Robot, scenario: &Scenario, seed: u64) -> WalkResult {
    run_robot(robot, scenario, seed, |_, _| Ok(())).expect("runs")
}

fn with(robot: &Robot, faults: FaultConfig) -> Robot {
    robot.with_faults(&faults).expect("valid faults")
}

/// Every value of a log row the controller produced or received, as f64.
fn row_values(r: &LogRow) -> Vec<f64> {
    let t = &r.telemetry;
    let mut v: Vec<f64> = vec![
        f64::from(t.time),
        f64::from(t.phase),
        f64::from(t.gait_weight),
        f64::from(t.trunk_roll),
        f64::from(t.trunk_pitch),
        f64::from(t.foot_height_difference),
        f64::from(t.step_time),
        f64::from(t.motion_step_time),
        f64::from(t.nominal_step_time),
        f64::from(t.amplitude.x),
        f64::from(t.amplitude.y),
        f64::from(t.amplitude.yaw),
        f64::from(t.command.x),
        f64::from(t.command.y),
        f64::from(t.command.yaw),
    ];
    for c in [t.com_measured, t.com_filtered, t.com_predicted, t.nominal] {
        v.extend([c.x, c.vx, c.y, c.vy].map(f64::from));
    }
    for j in JointId::ALL {
        v.push(f64::from(r.targets[j]));
        v.push(f64::from(r.sensors.joint_angles[j]));
    }
    v
}

#[test]
fn with_no_fault_set_a_run_is_bit_identical() {
    let robot = kid();
    let scenario = Scenario::walk([0.2, 0.0, 0.0], 4.0);
    let plain = run(&robot, &scenario, 5);
    let default = run(&with(&robot, FaultConfig::default()), &scenario, 5);
    // Every injection path taken with neutral values: the robot's own latency, a servo at
    // full torque, glitches that never happen, a zero IMU bias, noise × 1.
    let neutral = FaultConfig {
        latency: Some(robot.sensors.latency()),
        weak_servo: Some(WeakServo {
            joint: "left_knee".into(),
            fraction: 1.0,
        }),
        encoder_glitch: Some(EncoderGlitch {
            probability: 0.0,
            counts: 7,
        }),
        ..FaultConfig::default()
    };
    let neutral = run(&with(&robot, neutral), &scenario, 5);
    assert!(plain.log.len() > 300);
    // Debug prints every float in its shortest round-trip form: equal text, equal bits.
    let text = |r: &WalkResult| format!("{:?}", r.log);
    assert!(
        text(&plain) == text(&default),
        "a default FaultConfig changed the run"
    );
    assert!(
        text(&plain) == text(&neutral),
        "neutral faults changed the run"
    );
    assert_eq!(plain.summary.fell, default.summary.fell);
    assert!(default.summary.faults.is_none());
    // And the seed still matters (the comparison is not vacuous).
    let other = run(&robot, &scenario, 6);
    assert!(text(&plain) != text(&other));
}

#[test]
fn a_weak_servo_scales_only_its_joints_force_range() {
    let robot = kid();
    let weak = with(
        &robot,
        FaultConfig {
            weak_servo: Some(WeakServo {
                joint: "left_knee".into(),
                fraction: 0.5,
            }),
            ..FaultConfig::default()
        },
    );
    let before = &robot.model;
    let after = &weak.model;
    // The MJCF joint of the core's left_knee, looked up by name in the model itself.
    let knee = before
        .name_to_id(MjtObjBase::mjOBJ_JOINT, "left_knee")
        .expect("the kid-size model has a left_knee joint");
    let mut knee_actuators = 0;
    for (a, trn) in before.actuator_trnid().iter().enumerate() {
        let old = before.actuator_forcerange()[a];
        let new = after.actuator_forcerange()[a];
        assert_eq!(
            before.actuator_gainprm()[a],
            after.actuator_gainprm()[a],
            "actuator {a}: the position gain must not change"
        );
        if usize::try_from(trn[0]).ok() == Some(knee) {
            knee_actuators += 1;
            assert!(old[1] > 0.0, "the knee actuator is force limited");
            assert_eq!(new, [0.5 * old[0], 0.5 * old[1]], "actuator {a}");
        } else {
            assert_eq!(new, old, "actuator {a} is not the knee's");
        }
    }
    assert_eq!(knee_actuators, 1);
    // The loaded robot's own model is untouched.
    assert_eq!(
        Robot::load(kid_dir())
            .expect("loads")
            .model
            .actuator_forcerange(),
        robot.model.actuator_forcerange()
    );
}

fn gain_scaled(robot: &Robot, scale: f64) -> Robot {
    with(
        robot,
        FaultConfig {
            servo_gain_scale: scale,
            ..FaultConfig::default()
        },
    )
}

#[test]
fn a_servo_gain_scale_scales_every_position_gain_and_nothing_else() {
    // The NimbRo-class model: two position actuators on most leg joints.
    let robot = Robot::load(common::robot_dir()).expect("the NimbRo-class robot loads");
    let stiff = gain_scaled(&robot, 2.0);
    let (before, after) = (&robot.model, &stiff.model);
    assert_eq!(
        before.actuator_gainprm().len(),
        after.actuator_gainprm().len()
    );
    assert!(before.actuator_gainprm().len() >= 20);
    for a in 0..before.actuator_gainprm().len() {
        let (g0, g1) = (before.actuator_gainprm()[a], after.actuator_gainprm()[a]);
        let (b0, b1) = (before.actuator_biasprm()[a], after.actuator_biasprm()[a]);
        assert!(g0[0] > 0.0, "actuator {a} is a position servo");
        assert_eq!(g1[0], 2.0 * g0[0], "actuator {a}: kp");
        assert_eq!(b1[1], 2.0 * b0[1], "actuator {a}: −kp in the bias");
        assert_eq!(
            (b1[0], b1[2]),
            (b0[0], b0[2]),
            "actuator {a}: the rest of the bias"
        );
        assert_eq!(&g1[1..], &g0[1..], "actuator {a}: the rest of the gain");
        assert_eq!(
            after.actuator_forcerange()[a],
            before.actuator_forcerange()[a],
            "actuator {a}: the torque limit must not change"
        );
        assert_eq!(after.actuator_trnid()[a], before.actuator_trnid()[a]);
    }
    assert_eq!(after.dof_damping(), before.dof_damping());
    assert_eq!(after.dof_armature(), before.dof_armature());
    assert_eq!(after.dof_frictionloss(), before.dof_frictionloss());
    assert_eq!(after.body_mass(), before.body_mass());
    // Against the data sheet (servo-model.md section 2): an MX-106 at P = 64, 12 V has
    // K = 0.158 per rad · 64 · 8.87 N·m = 89.7 N·m/rad per servo.
    let single = 0.158 * 64.0 * 8.87;
    let hip_yaw = before
        .name_to_id(MjtObjBase::mjOBJ_JOINT, "left_hip_yaw")
        .expect("a left_hip_yaw joint");
    let mut found = 0;
    for (a, trn) in after.actuator_trnid().iter().enumerate() {
        if usize::try_from(trn[0]).ok() == Some(hip_yaw) {
            found += 1;
            let k = after.actuator_gainprm()[a][0];
            assert!(
                (k / single - 1.0).abs() < 0.005,
                "hip yaw kp {k} against {single}"
            );
        }
    }
    assert_eq!(found, 1, "hip yaw has one servo");
    // The loaded robot's own model is untouched, and scale 1 is no change at all.
    assert_eq!(
        robot.model.actuator_gainprm(),
        Robot::load(common::robot_dir())
            .expect("loads")
            .model
            .actuator_gainprm()
    );
    assert!(Arc::ptr_eq(&gain_scaled(&robot, 1.0).model, &robot.model));
}

/// Mean |true − commanded| angle of `joint` over the standing rows (gait weight 0)
/// after 0.5 s of a 1 s run in place, rad.
fn standing_sag(robot: &Robot, joint: JointId) -> f64 {
    let result = run(robot, &Scenario::walk([0.0, 0.0, 0.0], 1.0), 3);
    let rows: Vec<_> = result
        .log
        .iter()
        .filter(|r| r.time >= 0.5 && r.telemetry.gait_weight == 0.0)
        .collect();
    assert!(
        rows.len() >= 40,
        "the robot stands for the last half second"
    );
    rows.iter()
        .map(|r| (r.truth.joints[joint.index()] - f64::from(r.targets[joint])).abs())
        .sum::<f64>()
        / rows.len() as f64
}

#[test]
fn a_doubled_servo_gain_halves_the_standing_sag() {
    // Physics, not the model's arrays: a position servo holding a static load settles
    // at the error τ/K, so twice the gain gives half the sag of the loaded knee and
    // ankle (Coulomb friction, which the gain does not scale, keeps it from exactly 0.5).
    let robot = kid();
    let stiff = gain_scaled(&robot, 2.0);
    for joint in [
        JointId::LeftKnee,
        JointId::LeftAnklePitch,
        JointId::RightKnee,
    ] {
        let soft = standing_sag(&robot, joint);
        let hard = standing_sag(&stiff, joint);
        assert!(soft > 0.01, "{joint:?} sags {soft} rad at the model's gain");
        let ratio = hard / soft;
        assert!(
            (0.4..=0.6).contains(&ratio),
            "{joint:?}: sag {hard} at twice the gain against {soft}: ratio {ratio}"
        );
    }
}

/// Mean of (estimated − true) trunk roll and pitch over the rows after `from` s, rad.
fn attitude_error(log: &[LogRow], from: f64) -> [f64; 2] {
    let rows: Vec<&LogRow> = log.iter().filter(|r| r.time >= from).collect();
    assert!(rows.len() > 50);
    let n = rows.len() as f64;
    let roll = rows
        .iter()
        .map(|r| f64::from(r.telemetry.trunk_roll) - r.truth.trunk_rpy[0])
        .sum::<f64>()
        / n;
    let pitch = rows
        .iter()
        .map(|r| f64::from(r.telemetry.trunk_pitch) - r.truth.trunk_rpy[1])
        .sum::<f64>()
        / n;
    [roll, pitch]
}

/// Standing still, the core's estimated attitude is off by the bias: the difference of
/// (estimate − ground truth) between a biased and an unbiased run of the same seed.
/// Both runs share the sensor noise draws and the random biases, so these cancel; what
/// is left is the bias plus the attitude filter's tracking of the slightly different
/// motion, and the second-order coupling of the bias rotation with the trunk's own
/// tilt (≤ bias × tilt ≈ 0.035 × 0.1 rad). 0.2° (3.5 mrad) bounds both.
fn check_imu_bias(robot: &Robot, label: &str) {
    let scenario = Scenario::stand(4.0);
    let (roll_deg, pitch_deg) = (1.5, -2.0);
    let biased = with(
        robot,
        FaultConfig {
            imu_bias_roll_deg: roll_deg,
            imu_bias_pitch_deg: pitch_deg,
            ..FaultConfig::default()
        },
    );
    let a = run(robot, &scenario, 4);
    let b = run(&biased, &scenario, 4);
    assert!(!a.summary.fell && !b.summary.fell, "{label}: fell standing");
    let ea = attitude_error(&a.log, 2.0);
    let eb = attitude_error(&b.log, 2.0);
    let tolerance = 0.2f64.to_radians();
    let roll = eb[0] - ea[0];
    let pitch = eb[1] - ea[1];
    eprintln!(
        "{label}: estimated attitude offset roll {:.4}°, pitch {:.4}° (bias {roll_deg}°, {pitch_deg}°)",
        roll.to_degrees(),
        pitch.to_degrees()
    );
    assert!(
        (roll - roll_deg.to_radians()).abs() < tolerance,
        "{label}: roll offset {:.3}° for a bias of {roll_deg}°",
        roll.to_degrees()
    );
    assert!(
        (pitch - pitch_deg.to_radians()).abs() < tolerance,
        "{label}: pitch offset {:.3}° for a bias of {pitch_deg}°",
        pitch.to_degrees()
    );
}

#[test]
fn an_imu_bias_tilts_the_estimated_attitude_by_the_bias() {
    check_imu_bias(&kid(), "raw IMU");
    // The same robot with a fused-attitude IMU.
    let dir = tempfile::tempdir().expect("temporary folder");
    for name in ["robot.xml", "joints.toml", "config.toml"] {
        let text = std::fs::read_to_string(kid_dir().join(name)).expect("reads");
        let text = text.replace("imu = \"raw\"", "imu = \"attitude\"").replace(
            "source = \"GyroAccelerometerFilter\"",
            "source = \"ImuAttitude\"",
        );
        std::fs::write(dir.path().join(name), text).expect("writes");
    }
    let attitude = Robot::load(dir.path()).expect("the attitude-IMU variant loads");
    assert_eq!(
        attitude.sensors.imu,
        capture_step_sim::sensors::ImuKind::Attitude
    );
    check_imu_bias(&attitude, "attitude IMU");
}

/// The gyro and accelerometer readings minus the true values MuJoCo's sensors give at
/// the tick (latency 0, so the reading is of the tick's own state), per axis, with the
/// constant bias removed: (gyro, accel) standard deviations.
fn imu_noise(robot: &Robot, seed: u64) -> (f64, f64) {
    let mut truth: Vec<[f64; 6]> = Vec::new();
    let (g, a) = (robot.gyro_adr, robot.accel_adr);
    let result = run_robot(robot, &Scenario::stand(4.0), seed, |data, _| {
        let s = data.sensordata();
        truth.push([s[g], s[g + 1], s[g + 2], s[a], s[a + 1], s[a + 2]]);
        Ok(())
    })
    .expect("runs");
    assert_eq!(truth.len(), result.log.len());
    let mut residuals: [Vec<f64>; 6] = Default::default();
    for (row, t) in result.log.iter().zip(&truth) {
        let ImuReading::Raw { gyro, accel } = row.sensors.imu else {
            panic!("the kid-size robot has a raw IMU");
        };
        for i in 0..3 {
            residuals[i].push(f64::from(gyro[i]) - t[i]);
            residuals[3 + i].push(f64::from(accel[i]) - t[3 + i]);
        }
    }
    let sd = |axes: &[Vec<f64>]| {
        let (mut sum, mut n) = (0.0, 0usize);
        for v in axes {
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            sum += v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>();
            n += v.len() - 1;
        }
        libm::sqrt(sum / n as f64)
    };
    (sd(&residuals[..3]), sd(&residuals[3..]))
}

#[test]
fn noise_scale_two_doubles_the_measured_imu_noise() {
    let robot = with(
        &kid(),
        FaultConfig {
            latency: Some(0.0),
            ..FaultConfig::default()
        },
    );
    let doubled = with(
        &kid(),
        FaultConfig {
            latency: Some(0.0),
            noise_scale: 2.0,
            ..FaultConfig::default()
        },
    );
    // Different seeds: two independent samples of 400 ticks × 3 axes each (the
    // standard deviation's relative error is about 1/√(2·1200) ≈ 2 %).
    let (g1, a1) = imu_noise(&robot, 11);
    let (g2, a2) = imu_noise(&doubled, 12);
    eprintln!("σ gyro {g1} → {g2}, accel {a1} → {a2}");
    // The residual is the configured white noise (0.01 rad/s, 0.05 m/s²).
    assert!(
        (g1 / robot.sensors.gyro_noise - 1.0).abs() < 0.15,
        "gyro σ {g1}"
    );
    assert!(
        (a1 / robot.sensors.accel_noise - 1.0).abs() < 0.15,
        "accel σ {a1}"
    );
    for (name, ratio) in [("gyro", g2 / g1), ("accelerometer", a2 / a1)] {
        assert!(
            (1.7..=2.3).contains(&ratio),
            "{name} noise ratio {ratio} (σ {g1}/{g2}, {a1}/{a2})"
        );
    }
}

/// The lag τ (whole ms in 0..=80) that best explains the reported angles of `joints`
/// as the true angles τ earlier (true angles linearly interpolated between ticks).
fn encoder_lag_ms(log: &[LogRow], joints: &[JointId], from: f64) -> u32 {
    let times: Vec<f64> = log.iter().map(|r| r.time).collect();
    let truth_at = |j: JointId, t: f64| -> Option<f64> {
        let k = times.partition_point(|&x| x <= t);
        if k == 0 || k >= times.len() {
            return None;
        }
        let (t0, t1) = (times[k - 1], times[k]);
        let (q0, q1) = (
            log[k - 1].truth.joints[j.index()],
            log[k].truth.joints[j.index()],
        );
        Some(q0 + (q1 - q0) * (t - t0) / (t1 - t0))
    };
    let sse = |lag: f64| -> f64 {
        let mut sum = 0.0;
        for r in log.iter().filter(|r| r.time >= from) {
            for &j in joints {
                if let Some(q) = truth_at(j, r.time - lag) {
                    let e = f64::from(r.sensors.joint_angles[j]) - q;
                    sum += e * e;
                }
            }
        }
        sum
    };
    (0..=80u32)
        .min_by(|a, b| sse(f64::from(*a) * 1e-3).total_cmp(&sse(f64::from(*b) * 1e-3)))
        .expect("lags")
}

#[test]
fn a_latency_override_delays_readings_and_goals_by_its_split() {
    let robot = kid();
    let latency = 0.054;
    let slow = with(
        &robot,
        FaultConfig {
            latency: Some(latency),
            ..FaultConfig::default()
        },
    );
    // The split keeps the robot's ratio (15 : 10 ms), in whole 1 ms physics steps.
    let ratio = robot.sensors.observation_delay / robot.sensors.latency();
    let observation_ms = (latency * ratio * 1e3).round();
    assert_eq!(observation_ms, 32.0);
    let total = slow.sensors.observation_delay + slow.sensors.actuation_delay;
    assert!((total - latency).abs() < 1e-12, "total {total}");

    let knee = JointId::LeftKnee;
    let joints = [JointId::LeftKnee, JointId::RightKnee, JointId::LeftHipPitch];
    let scenario = Scenario::walk([0.0, 0.0, 0.0], 5.0);
    let ctrl_of = |robot: &Robot| {
        let actuator = robot.joints[knee.index()].actuators[0];
        let mut ctrl = Vec::new();
        let result = run_robot(robot, &scenario, 3, |data, _| {
            ctrl.push(data.ctrl()[actuator]);
            Ok(())
        })
        .expect("runs");
        (result, ctrl)
    };
    for (robot, expected_observation_ms, expected_ticks) in [
        // Default 15 + 10 ms: a goal is applied 10 ms after its tick, so at a tick the
        // servo holds the goal of two ticks before (applied 10–19 ms after its tick).
        (&robot, 15, 2usize),
        // 32 + 22 ms: three ticks before (applied 20–29 ms after its tick).
        (&slow, observation_ms as u32, 3),
    ] {
        let (result, ctrl) = ctrl_of(robot);
        assert!(!result.summary.fell, "{:?}", result.summary);
        let lag = encoder_lag_ms(&result.log, &joints, 2.0);
        eprintln!("encoder lag {lag} ms (configured {expected_observation_ms} ms)");
        assert!(
            lag.abs_diff(expected_observation_ms) <= 1,
            "the encoders lag the truth by {lag} ms, configured {expected_observation_ms} ms"
        );
        // The knee's servo goal at each tick is the target of `expected_ticks` ticks
        // before (kid-size: sign +1, offset 0), exactly, once walking.
        let mut checked = 0;
        for (m, c) in ctrl.iter().enumerate().skip(200) {
            let issued = f64::from(result.log[m - expected_ticks].targets[knee]);
            assert_eq!(*c, issued, "tick {m}");
            checked += 1;
        }
        assert!(checked > 200);
        // And not the one of a tick earlier or later (the goals move while walking).
        let mismatch = |k: usize| {
            ctrl.iter()
                .enumerate()
                .skip(200)
                .filter(|&(m, c)| *c != f64::from(result.log[m - k].targets[knee]))
                .count()
        };
        assert!(mismatch(expected_ticks - 1) > 100 && mismatch(expected_ticks + 1) > 100);
    }
}

fn dropout(joint: &str, holds_goal: bool) -> FaultConfig {
    dropout_at(joint, holds_goal, 5.0)
}

fn dropout_at(joint: &str, holds_goal: bool, start: f64) -> FaultConfig {
    FaultConfig {
        servo_dropout: Some(ServoDropout {
            joint: joint.into(),
            start,
            ticks: 50,
            holds_goal,
        }),
        ..FaultConfig::default()
    }
}

/// A 0.5 s dropout of a leg servo while walking in place: exactly those 50 ticks are
/// stale (and the core flags exactly them), the servo's goal does not move while it is
/// silent (if it holds its goal), every value stays finite, and the HAL's safe stop
/// latches at the 5th stale tick, stops stepping on that tick and brings the robot to the
/// halt pose without a fall.
fn check_dropout(faults: FaultConfig, seed: u64) {
    let robot = with(&kid(), faults.clone());
    let (joint, start, ticks) = faults.dropout_joint().expect("a dropout");
    let holds_goal = faults.dropout_holds_goal();
    let actuator = robot.joints[joint.index()].actuators[0];
    let mut ctrl = Vec::new();
    let duration = start + 5.0;
    let result = run_robot(
        &robot,
        &Scenario::walk([0.0; 3], duration),
        seed,
        |data, _| {
            ctrl.push(data.ctrl()[actuator]);
            Ok(())
        },
    )
    .expect("runs");
    let label = format!("{faults:?}, seed {seed}");
    let log = &result.log;
    let window = |t: f64| t >= start - 1e-9 && t < start + f64::from(ticks) * 0.01 - 1e-9;
    let stale: Vec<usize> = (0..log.len())
        .filter(|&k| !log[k].sensors.joint_valid[joint])
        .collect();
    assert_eq!(stale.len(), ticks as usize, "{label}");
    for (k, r) in log.iter().enumerate() {
        assert_eq!(
            !r.sensors.joint_valid[joint],
            window(r.time),
            "{label}: tick {k}"
        );
        assert_eq!(
            r.telemetry.faults.contains(Faults::JOINT_STALE),
            window(r.time),
            "{label}: the core's JOINT_STALE at t = {}",
            r.time
        );
        for other in JointId::ALL.into_iter().filter(|&j| j != joint) {
            assert!(
                r.sensors.joint_valid[other],
                "{label}: {other} at {}",
                r.time
            );
        }
        for v in row_values(r) {
            assert!(
                v.is_finite(),
                "{label}: a non-finite value at t = {}",
                r.time
            );
        }
    }
    // While silent, the angle repeats the last good one …
    let first = stale[0];
    for &k in &stale {
        assert_eq!(
            log[k].sensors.joint_angles[joint],
            log[first - 1].sensors.joint_angles[joint],
            "{label}: tick {k}"
        );
    }
    // … and the servo's goal stays at the last one it received: the goal of the tick
    // before the dropout, which (10 ms actuation delay) the servo holds from the tick
    // after the dropout's first on; the goals of the silent ticks never arrive, so the
    // goal first moves three ticks after the last silent one.
    if holds_goal {
        let last = *stale.last().expect("stale ticks");
        let held = ctrl[first + 1];
        assert_eq!(held, f64::from(log[first - 1].targets[joint]), "{label}");
        for (k, c) in ctrl.iter().enumerate().take(last + 3).skip(first + 1) {
            assert_eq!(
                *c, held,
                "{label}: the silent servo's goal moved at tick {k}"
            );
        }
        assert_eq!(
            ctrl[last + 3],
            f64::from(log[last + 1].targets[joint]),
            "{label}"
        );
    } else {
        // The goals keep arriving: at each tick, the target of two ticks before.
        for k in first + 2..first + 50 {
            assert_eq!(
                ctrl[k],
                f64::from(log[k - 2].targets[joint]),
                "{label}: tick {k}"
            );
        }
    }
    // The documented safe state: the safe stop latched at the 5th stale tick (the
    // HAL's default), stepping stopped on that tick (no wait for an exchange), the
    // halt pose 0.1 s later and at the end, and no fall.
    let report = result.summary.fault_report;
    assert_eq!(report.dropout_ticks, ticks, "{label}");
    let at = report.safe_stop_at_s.expect("the safe stop latched");
    let latch = stale[HAL_SAFE_STOP_AFTER as usize - 1];
    assert!(
        (at - log[latch].time).abs() < 1e-9,
        "{label}: latched at {at}"
    );
    assert_eq!(log[latch - 1].telemetry.mode, Mode::Walking, "{label}");
    assert_eq!(log[latch].telemetry.mode, Mode::Stopping, "{label}");
    assert!(
        log.iter()
            .filter(|r| r.time > at + 0.2)
            .all(|r| r.telemetry.mode == Mode::Halt),
        "{label}: not halted 0.2 s after the safe stop"
    );
    assert!(
        !result.summary.fell,
        "{label}: fell at {:?}",
        result.summary.fell_at_s
    );
    let last = log.last().expect("rows");
    assert_eq!(last.telemetry.mode, Mode::Halt, "{label}");
    assert!(
        log.iter()
            .filter(|r| r.time > at + 2.0)
            .all(|r| r.telemetry.mode == Mode::Halt),
        "{label}: not halted 2 s after the safe stop"
    );
}

#[test]
fn a_half_second_leg_servo_dropout_ends_in_the_safe_stop_without_a_nan() {
    // The servo holds its last goal while silent (the default): a knee frozen for 0.5 s.
    for seed in [1, 2, 3] {
        check_dropout(dropout("left_knee", true), seed);
    }
    // Frozen mid-swing: these fell before the safe stop stood the robot around the held
    // joint (README, "Fault injection": the knee at 10.0 s, seeds 1 and 5; the ankle
    // pitch at 10.0 s, seeds 1, 5 and 6).
    for seed in [1, 5] {
        check_dropout(dropout_at("left_knee", true, 10.0), seed);
    }
    for seed in [1, 5, 6] {
        check_dropout(dropout_at("left_ankle_pitch", true, 10.0), seed);
    }
    // Only the replies lost, the goals still arrive.
    for seed in [2, 3] {
        check_dropout(dropout("left_knee", false), seed);
    }
}

#[test]
fn a_knee_at_half_torque_is_walked_through_with_the_ankle_feedback_and_fells_capture_steps_without_it()
 {
    // README, "Ankle feedback on the kid robot": the left knee at half torque sags
    // 0.1–0.3 rad in support and the compliant trunk leans back with it. Without the
    // core's ankle feedback (the kid config before 2026-12-24) the capture steps fall
    // within 3.7–5.3 s (seeds 3–20); the shipped config turns the trunk back and walks on.
    let weak = FaultConfig {
        weak_servo: Some(WeakServo {
            joint: "left_knee".into(),
            fraction: 0.5,
        }),
        ..FaultConfig::default()
    };
    let shipped = kid();
    assert!(
        shipped.config.motion.ankle_feedback.proportional_gain > 0.0,
        "the kid config ships the ankle feedback"
    );
    let mut without_feedback = shipped.clone();
    let feedback = &mut without_feedback.config.motion.ankle_feedback;
    feedback.proportional_gain = 0.0;
    feedback.derivative_gain = 0.0;
    let without_feedback = with(&without_feedback, weak.clone());
    let with_feedback = with(&shipped, weak);
    let scenario = Scenario::walk([0.0; 3], 12.0);
    for seed in [3, 4] {
        let before = run(&without_feedback, &scenario, seed);
        let fell_at = before.summary.fell_at_s;
        assert!(
            fell_at.is_some_and(|t| t < 8.0),
            "seed {seed}: without the feedback the weak knee was survived ({fell_at:?})"
        );
        let after = run(&with_feedback, &scenario, seed);
        assert!(!after.summary.fell, "seed {seed}: {:?}", after.summary);
        assert!(after.summary.step_frequency_hz > 3.0, "{:?}", after.summary);
        for row in &after.log {
            assert!(
                row_values(row).iter().all(|v| v.is_finite()),
                "seed {seed}: a non-finite value at {} s",
                row.telemetry.time
            );
        }
        // The trunk is held near upright: the feedback acts (ground truth, after the
        // start-up; the run without it leans back past 0.3 rad before it falls).
        let worst_pitch = after
            .log
            .iter()
            .filter(|r| r.telemetry.time > 2.0)
            .map(|r| r.truth.trunk_rpy[1].abs())
            .fold(0.0_f64, f64::max);
        assert!(
            worst_pitch < 0.25,
            "seed {seed}: |pitch| up to {worst_pitch}"
        );
    }
}

#[test]
fn without_the_safe_stop_a_dropout_is_walked_through() {
    let faults = FaultConfig {
        safe_stop_after: 0,
        ..dropout("left_knee", false)
    };
    let robot = with(&kid(), faults);
    let result = run(&robot, &Scenario::walk([0.0; 3], 8.0), 2);
    assert!(!result.summary.fell);
    assert_eq!(result.summary.fault_report.safe_stop_at_s, None);
    assert_eq!(result.summary.fault_report.dropout_ticks, 50);
    assert_eq!(
        result.log.last().map(|r| r.telemetry.mode),
        Some(Mode::Walking)
    );
}

#[test]
fn encoder_glitches_occur_at_their_probability() {
    let p = 0.01;
    let counts = 20u32;
    let robot = with(
        &kid(),
        FaultConfig {
            // Latency 0: the reading is of the tick's own state, the logged truth.
            latency: Some(0.0),
            encoder_glitch: Some(EncoderGlitch {
                probability: p,
                counts,
            }),
            ..FaultConfig::default()
        },
    );
    let step = core::f64::consts::TAU / f64::from(robot.sensors.encoder_counts);
    let result = run(&robot, &Scenario::walk([0.0; 3], 6.0), 2);
    let mut glitched = 0u64;
    let mut readings = 0u64;
    for r in &result.log {
        for v in row_values(r) {
            assert!(v.is_finite(), "t = {}", r.time);
        }
        for j in JointId::ALL {
            readings += 1;
            let error = (f64::from(r.sensors.joint_angles[j]) - r.truth.joints[j.index()]).abs();
            // Unglitched: within half a count (quantisation, f32); glitched: 20 ± ½.
            if error > 2.0 * step {
                glitched += 1;
                assert!(
                    (error / step - f64::from(counts)).abs() < 1.0,
                    "{j} at {}: off by {} counts",
                    r.time,
                    error / step
                );
            }
        }
    }
    let n = readings as f64;
    let sd = libm::sqrt(n * p * (1.0 - p));
    let expected = n * p;
    assert!(
        (glitched as f64 - expected).abs() <= 4.0 * sd,
        "{glitched} glitches in {readings} readings, expected {expected:.0} ± {sd:.1}"
    );
    eprintln!("{glitched} glitches in {readings} readings, expected {expected:.0} ± {sd:.1}");
    assert_eq!(result.summary.fault_report.glitched_readings, glitched);
    // Same seed, same glitches.
    let again = run(&robot, &Scenario::walk([0.0; 3], 6.0), 2);
    assert!(format!("{:?}", again.log) == format!("{:?}", result.log));
}

fn field_error(text: &str) -> String {
    let dir = tempfile::tempdir().expect("temporary folder");
    let path = dir.path().join("faults.toml");
    std::fs::write(&path, text).expect("writes");
    match FaultConfig::load(&path) {
        Ok(f) => panic!("accepted {text:?}: {f:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn fault_config_errors_name_the_field() {
    let e = field_error("[faults]\nnoise_scal = 2.0\n");
    assert!(e.contains("noise_scal"), "{e}");
    let e = field_error("[faults]\nnoise_scale = 2.0\n[sensors]\ngyro_noise = 1\n");
    assert!(e.contains("sensors"), "{e}");
    for (text, field) in [
        (
            "[faults]\nweak_servo = { joint = \"left_knee\", fraction = 1.5 }\n",
            "faults.weak_servo.fraction",
        ),
        (
            "[faults]\nweak_servo = { joint = \"left_knee\", fraction = 0.0 }\n",
            "faults.weak_servo.fraction",
        ),
        ("[faults]\nlatency = -0.01\n", "faults.latency"),
        (
            "[faults]\nservo_gain_scale = 0.0\n",
            "faults.servo_gain_scale",
        ),
        (
            "[faults]\nservo_gain_scale = 11.0\n",
            "faults.servo_gain_scale",
        ),
        (
            "[faults]\nweak_servo = { joint = \"left_knie\", fraction = 0.5 }\n",
            "faults.weak_servo.joint",
        ),
        (
            "[faults]\nservo_dropout = { joint = \"knee\", start = 1.0, ticks = 5 }\n",
            "faults.servo_dropout.joint",
        ),
        (
            "[faults]\nencoder_glitch = { probability = 1.5, counts = 3 }\n",
            "faults.encoder_glitch.probability",
        ),
    ] {
        let e = field_error(text);
        assert!(e.contains(field), "{text:?}: {e}");
    }
    let e = field_error("[faults]\nweak_servo = { joint = \"left_knie\", fraction = 0.5 }\n");
    assert!(e.contains("left_knie"), "{e}");
    // A valid file loads.
    let dir = tempfile::tempdir().expect("temporary folder");
    let path = dir.path().join("ok.toml");
    std::fs::write(
        &path,
        "[faults]\nnoise_scale = 2\nlatency = 0.054\nimu_bias_pitch_deg = 2\nweak_servo = { joint = \"left_knee\", fraction = 0.5 }\n",
    )
    .expect("writes");
    let f = FaultConfig::load(&path).expect("loads");
    assert_eq!(f.noise_scale, 2.0);
    assert_eq!(f.weak_joint(), Some((JointId::LeftKnee, 0.5)));
    // The robot refuses invalid faults with the field named.
    let bad = FaultConfig {
        latency: Some(-0.001),
        ..FaultConfig::default()
    };
    match kid().with_faults(&bad) {
        Err(SimError::Fault { field, .. }) => assert_eq!(field, "faults.latency"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_cli_takes_fault_flags_and_names_a_bad_one() {
    let exe = env!("CARGO_BIN_EXE_capture-step-sim");
    let kid = kid_dir();
    let out = std::process::Command::new(exe)
        .args(["walk", "--robot"])
        .arg(&kid)
        .args(["--duration", "0.2", "--weak-servo", "left_knie:0.5"])
        .output()
        .expect("runs the binary");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("faults.weak_servo.joint"), "{err}");
    let out = std::process::Command::new(exe)
        .args(["walk", "--robot"])
        .arg(&kid)
        .args([
            "--duration",
            "0.5",
            "--noise-scale",
            "2",
            "--latency",
            "0.054",
            "--imu-bias-deg",
            "2",
            "--weak-servo",
            "left_knee:0.5",
        ])
        .output()
        .expect("runs the binary");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(line.trim()).expect("one JSON line");
    assert_eq!(v["faults"]["noise_scale"], 2.0);
    assert_eq!(v["faults"]["latency"], 0.054);
    assert_eq!(v["faults"]["imu_bias_pitch_deg"], 2.0);
    assert_eq!(v["faults"]["imu_bias_roll_deg"], 0.0);
    assert_eq!(v["faults"]["weak_servo"]["joint"], "left_knee");
}

/// RMS (x, ẋ, y, ẏ) of footstep control's input (`com_measured`) against the tracked
/// point's truth in the frame of the support foot footstep control used, from the logged
/// ground truth: the trunk origin (the kid's tracked point: hip midpoint = trunk origin,
/// no CoM offset), the ankle positions and the trunk yaw, the velocity a finite
/// difference of the logged trunk positions. Walking ticks after `from` s, exchanges
/// and their next tick skipped.
fn tracked_point_error(log: &[LogRow], from: f64) -> [f64; 4] {
    let mut sum = [0.0; 4];
    let mut n = 0.0;
    for pair in log.windows(2) {
        let (prev, r) = (&pair[0], &pair[1]);
        let t = &r.telemetry;
        if r.time < from
            || t.mode != Mode::Walking
            || t.support_exchanged
            || prev.telemetry.support_exchanged
        {
            continue;
        }
        let foot = match t.support {
            capture_step_core::Side::Left => r.truth.foot_xy[0],
            capture_step_core::Side::Right => r.truth.foot_xy[1],
        };
        let yaw = r.truth.trunk_rpy[2];
        let (s, c) = (libm::sin(yaw), libm::cos(yaw));
        let (dx, dy) = (r.truth.trunk[0] - foot[0], r.truth.trunk[1] - foot[1]);
        let dt = r.time - prev.time;
        let (vx, vy) = (
            (r.truth.trunk[0] - prev.truth.trunk[0]) / dt,
            (r.truth.trunk[1] - prev.truth.trunk[1]) / dt,
        );
        let truth = [
            c * dx + s * dy,
            c * vx + s * vy,
            -s * dx + c * dy,
            -s * vx + c * vy,
        ];
        let m = t.com_measured;
        let got = [m.x, m.vx, m.y, m.vy].map(f64::from);
        for k in 0..4 {
            assert!(got[k].is_finite());
            sum[k] += (got[k] - truth[k]).powi(2);
        }
        n += 1.0;
    }
    assert!(n > 300.0, "{n} ticks");
    sum.map(|s| libm::sqrt(s / n))
}

/// `truth_estimate` hands footstep control the tracked point's true state in the frame
/// of the truly lower foot: walking forward and sideways on the kid robot it lies within
/// a few millimetres of the state derived from the logged ground truth (what is left is
/// the sensors' 15 ms observation delay and the ankle-to-sole step), several times
/// closer than state estimation's own, and the run is reproducible.
#[test]
fn the_truth_estimate_is_the_true_state_as_old_as_the_sensors() {
    let robot = kid();
    let scenario = Scenario::walk([0.3, 0.3, 0.0], 8.0);
    let truth = with(
        &robot,
        FaultConfig {
            truth_estimate: true,
            ..FaultConfig::default()
        },
    );
    let fed = run(&truth, &scenario, 2);
    assert!(!fed.summary.fell);
    let own = run(&robot, &scenario, 2);
    let fed_error = tracked_point_error(&fed.log, 3.0);
    let own_error = tracked_point_error(&own.log, 3.0);
    eprintln!("truth estimate RMS (x, vx, y, vy): {fed_error:?}; state estimation: {own_error:?}");
    assert!(
        fed_error[0] < 0.003 && fed_error[2] < 0.006,
        "{fed_error:?}"
    );
    assert!(fed_error[1] < 0.03 && fed_error[3] < 0.03, "{fed_error:?}");
    assert!(
        own_error[0] > 2.0 * fed_error[0]
            && own_error[2] > 2.0 * fed_error[2]
            && own_error[3] > 2.0 * fed_error[3],
        "state estimation {own_error:?} against the truth {fed_error:?}"
    );
    let again = run(&truth, &scenario, 2);
    assert_eq!(
        fed.log.iter().map(row_values).collect::<Vec<_>>(),
        again.log.iter().map(row_values).collect::<Vec<_>>()
    );
}
