//! `Controller::tick` as a user sees it: modes, command limits, continuity, falls, the
//! open/closed-loop switch, and every item of the bad-input policy.

use capture_step_core::types::ImuReading;
use capture_step_core::{Command, Config, Controller, Faults, JointArray, JointId, Mode, Sensors};
use capture_step_testkit::strategies::{any_imu, wild_f32};
use capture_step_testkit::synthetic::{SyntheticRobot, TiltBump};
use proptest::prelude::*;

const DT: f32 = 0.01;

struct Rig {
    controller: Controller,
    robot: SyntheticRobot,
    config: Config,
    last: JointArray<f32>,
}

impl Rig {
    fn new() -> Self {
        let config = Config::default();
        Rig {
            controller: Controller::new(&config).unwrap(),
            robot: SyntheticRobot::new(DT, 11),
            config,
            last: JointArray::splat(0.0),
        }
    }

    /// One tick with the robot's own sensors, optionally altered.
    fn tick_with(&mut self, alter: impl FnOnce(&mut Sensors)) -> JointArray<f32> {
        let mut s = self.robot.sensors();
        alter(&mut s);
        let t = self.controller.tick(&s);
        self.check_limits(&t);
        self.robot.actuate(&t);
        self.last = t;
        t
    }

    fn tick(&mut self) -> JointArray<f32> {
        self.tick_with(|_| {})
    }

    fn check_limits(&self, t: &JointArray<f32>) {
        let l = &self.config.motion.joint_limits;
        for j in JointId::ALL {
            assert!(t[j].is_finite(), "{j:?} is not finite");
            assert!(
                t[j] >= l.min[j] && t[j] <= l.max[j],
                "{j:?} = {} outside its limits",
                t[j]
            );
        }
    }

    fn walk_until(&mut self, mode: Mode, max_ticks: usize) -> usize {
        for i in 0..max_ticks {
            self.tick();
            if self.controller.mode() == mode {
                return i;
            }
        }
        panic!(
            "mode {mode:?} not reached within {max_ticks} ticks (at {:?})",
            self.controller.mode()
        );
    }
}

fn max_change(a: &JointArray<f32>, b: &JointArray<f32>) -> f32 {
    a.0.iter()
        .zip(b.0.iter())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn starts_walks_and_stops_only_at_a_support_exchange() {
    let mut rig = Rig::new();
    for _ in 0..50 {
        rig.tick();
        assert_eq!(rig.controller.mode(), Mode::Halt);
    }
    rig.controller.set_walking(true);
    rig.controller.set_command(Command::new(0.5, 0.0, 0.0));
    rig.walk_until(Mode::Starting, 2);
    // While starting the gait steps in place.
    assert_eq!(rig.controller.telemetry().command, Command::default());
    rig.walk_until(Mode::Walking, 300);
    for _ in 0..300 {
        rig.tick();
    }
    assert!((rig.controller.telemetry().command.x - 0.5).abs() < 1e-6);
    rig.controller.set_walking(false);
    // The command ramps down first (0.5 at 0.6/s takes ~0.83 s), then the next
    // exchange ends walking.
    let mut ticks = 0;
    loop {
        rig.tick();
        ticks += 1;
        let t = rig.controller.telemetry();
        if t.mode == Mode::Stopping {
            assert!(t.command.x.abs() <= rig.config.controller.stop_threshold);
            let at_exchange =
                t.phase.abs() < 1e-4 || (t.phase.abs() - core::f32::consts::PI).abs() < 1e-4;
            assert!(at_exchange, "stopping began at phase {}", t.phase);
            break;
        }
        assert!(ticks < 400);
    }
    assert!(
        ticks >= 80,
        "stopped after {ticks} ticks, before the command ramped down"
    );
    rig.walk_until(Mode::Halt, 300);
    // Standing again: the phase no longer moves.
    let phase = rig.controller.telemetry().phase;
    for _ in 0..20 {
        rig.tick();
    }
    assert_eq!(rig.controller.telemetry().phase, phase);
}

#[test]
fn a_safe_stop_stops_stepping_at_once_and_reaches_the_halt_pose_fast() {
    let mut rig = Rig::new();
    rig.controller.safe_stop();
    rig.tick();
    // Nothing to stop in Halt.
    assert!(!rig.controller.safe_stopping());
    assert_eq!(rig.controller.mode(), Mode::Halt);
    rig.controller.set_walking(true);
    rig.controller.set_command(Command::new(0.5, 0.0, 0.0));
    rig.walk_until(Mode::Walking, 300);
    for _ in 0..137 {
        rig.tick();
    }
    let phase = rig.controller.telemetry().phase;
    assert!(
        phase.abs() > 0.3 && (phase.abs() - core::f32::consts::PI).abs() > 0.3,
        "the test stops mid-step, not at an exchange: phase {phase}"
    );
    assert!(rig.controller.telemetry().command.x > 0.4);
    rig.controller.safe_stop();
    assert!(rig.controller.safe_stopping());
    let before = rig.last;
    rig.tick();
    // Stopping on this very tick: no ramp-down of the command, no exchange awaited.
    assert_eq!(rig.controller.mode(), Mode::Stopping);
    // A walking request during the safe stop is ignored.
    rig.controller.set_walking(true);
    let rate = rig.config.motion.safe_stop_blend_rate;
    assert_eq!(rate, 10.0);
    let mut previous = before;
    let mut ticks = 1;
    let mut largest_change = 0.0f32;
    while rig.controller.mode() != Mode::Halt {
        let t = rig.tick();
        largest_change = largest_change.max(max_change(&previous, &t));
        previous = t;
        ticks += 1;
        assert_ne!(
            rig.controller.mode(),
            Mode::Starting,
            "restarted at tick {ticks}"
        );
        assert!(ticks <= 20, "not halted after {ticks} ticks");
    }
    // The blend takes 1/rate = 0.1 s = 10 ticks (the smoothstep of the progress), and the
    // mode follows on the tick the weight reaches 0.
    assert!((10..=11).contains(&ticks), "halted after {ticks} ticks");
    assert_eq!(rig.controller.telemetry().gait_weight, 0.0);
    // Fast, but no jump: the largest change per 10 ms tick stays below 0.2 rad.
    assert!(largest_change < 0.2, "{largest_change} rad in one tick");
    assert!(!rig.controller.safe_stopping());
    // Standing, the halt pose; a new request walks again.
    let phase = rig.controller.telemetry().phase;
    for _ in 0..20 {
        rig.tick();
    }
    assert_eq!(rig.controller.telemetry().phase, phase);
    rig.controller.set_walking(true);
    rig.walk_until(Mode::Starting, 2);
}

#[test]
fn the_command_respects_the_acceleration_and_norm_limits() {
    let mut rig = Rig::new();
    rig.controller.set_walking(true);
    rig.walk_until(Mode::Walking, 300);
    let c = rig.config.controller;
    rig.controller.set_command(Command::new(1.0, 1.0, 1.0));
    let mut last = rig.controller.telemetry().command;
    for _ in 0..400 {
        rig.tick();
        let now = rig.controller.telemetry().command;
        assert!(now.x - last.x <= c.forward_acceleration * DT + 1e-6);
        assert!((now.y - last.y).abs() <= c.lateral_acceleration * DT + 1e-6);
        assert!((now.yaw - last.yaw).abs() <= c.rotational_acceleration * DT + 1e-6);
        last = now;
    }
    let norm = libm::sqrtf(last.x * last.x + last.y * last.y + last.yaw * last.yaw);
    assert!((norm - c.command_norm_limit).abs() < 1e-3, "norm {norm}");
    // Backward: the backward limit applies.
    rig.controller.set_command(Command::new(-1.0, 0.0, 0.0));
    for _ in 0..400 {
        rig.tick();
        let now = rig.controller.telemetry().command;
        let limit = if now.x < 0.0 || last.x <= 0.0 {
            c.backward_acceleration.max(c.forward_acceleration)
        } else {
            c.forward_acceleration
        };
        assert!((now.x - last.x).abs() <= limit * DT + 1e-6);
        if last.x < 0.0 {
            assert!((now.x - last.x).abs() <= c.backward_acceleration * DT + 1e-6);
        }
        last = now;
    }
    assert!(last.x < -0.5);
    // Turning the command from one axis to another at full norm: the per-axis ramps
    // alone would pass through (0.7, 0.7, 0)·… beyond the norm limit; the applied
    // command never leaves it.
    let norm = |c: &Command| libm::sqrtf(c.x * c.x + c.y * c.y + c.yaw * c.yaw);
    for target in [
        Command::new(1.0, 0.0, 0.0),
        Command::new(0.0, 1.0, 0.0),
        Command::new(0.0, 0.0, -1.0),
        Command::new(-0.6, -0.6, 0.6),
        Command::new(1.0, 0.0, 0.0),
    ] {
        rig.controller.set_command(target);
        for _ in 0..300 {
            rig.tick();
            let now = rig.controller.telemetry().command;
            assert!(
                now.x.is_finite() && norm(&now) <= c.command_norm_limit * (1.0 + 1e-6),
                "norm {} beyond {} at {now:?}",
                norm(&now),
                c.command_norm_limit
            );
        }
    }
}

#[test]
fn targets_are_continuous_through_start_walk_push_and_stop() {
    // Bound: the motion generator's own continuity bound (0.1 rad per 10 ms tick, derived
    // in motion::tests from the gains and the maximum step frequency).
    let mut rig = Rig::new();
    rig.robot.bump = Some(TiltBump {
        start: 4.0,
        duration: 0.2,
        roll: 0.06,
        pitch: 0.08,
    });
    let mut prev = rig.tick();
    let mut worst = 0.0f32;
    for i in 0..1500 {
        if i == 20 {
            rig.controller.set_walking(true);
            rig.controller.set_command(Command::new(0.6, -0.3, 0.4));
        }
        if i == 900 {
            rig.controller.set_walking(false);
        }
        let t = rig.tick();
        worst = worst.max(max_change(&prev, &t));
        prev = t;
    }
    assert_eq!(rig.controller.mode(), Mode::Halt);
    assert!(worst < 0.1, "largest per-tick change {worst} rad");
}

#[test]
fn a_fall_stops_stepping_blends_to_the_halt_pose_and_recovers_when_upright() {
    let mut rig = Rig::new();
    rig.controller.set_walking(true);
    rig.controller.set_command(Command::new(0.3, 0.0, 0.0));
    rig.walk_until(Mode::Walking, 300);
    for _ in 0..100 {
        rig.tick();
    }
    let mut prev = rig.last;
    let tilted = |s: &mut Sensors| {
        s.imu = ImuReading::Attitude {
            roll: 0.1,
            pitch: 0.9,
        }
    };
    rig.tick_with(tilted);
    assert_eq!(rig.controller.mode(), Mode::Fallen);
    assert!(rig.controller.telemetry().faults.contains(Faults::FALLEN));
    for _ in 0..200 {
        let t = rig.tick_with(tilted);
        assert!(
            max_change(&prev, &t) < 0.1,
            "the blend to the halt pose is smooth"
        );
        prev = t;
    }
    let t = rig.controller.telemetry();
    assert_eq!(t.gait_weight, 0.0);
    let phase = t.phase;
    rig.tick_with(tilted);
    assert_eq!(
        rig.controller.telemetry().phase,
        phase,
        "no stepping while fallen"
    );
    // Upright again for the recovery time: back to Halt (walking must be asked again).
    let ticks = rig.walk_until(Mode::Halt, 200);
    assert!(ticks as f32 * DT >= rig.config.controller.fall_recovery_time - 2.0 * DT);
    for _ in 0..50 {
        rig.tick();
    }
    assert_eq!(rig.controller.mode(), Mode::Halt);
}

#[test]
fn open_and_closed_loop_switch_at_run_time() {
    let mut rig = Rig::new();
    rig.controller.set_walking(true);
    rig.controller.set_command(Command::new(0.4, 0.2, -0.3));
    rig.walk_until(Mode::Walking, 300);
    for _ in 0..200 {
        rig.tick();
    }
    assert!(rig.controller.telemetry().closed_loop);
    rig.controller.set_closed_loop(false);
    for _ in 0..5 {
        rig.tick();
    }
    let t = rig.controller.telemetry();
    assert!(!t.closed_loop);
    assert_eq!(
        (t.amplitude.x, t.amplitude.y, t.amplitude.yaw),
        (t.command.x, t.command.y, t.command.yaw)
    );
    assert_eq!(t.step_time, t.nominal_step_time);
    rig.controller.set_closed_loop(true);
    rig.tick();
    assert!(rig.controller.telemetry().closed_loop);
}

#[test]
fn the_open_loop_phase_keeps_the_nominal_step_duration() {
    // The support-detection lag must not stretch the open-loop step, and no half-cycle
    // may start at the maximum rate (the phase and state estimation resynchronise).
    let mut rig = Rig::new();
    rig.controller.set_closed_loop(false);
    rig.controller.set_walking(true);
    rig.controller.set_command(Command::new(0.3, 0.0, 0.0));
    rig.walk_until(Mode::Walking, 300);
    for _ in 0..200 {
        rig.tick();
    }
    let nominal = {
        let shape = rig.config.footstep.shape();
        capture_step_core::footstep::reference::nominal_step_duration(
            &shape,
            &Command::new(0.3, 0.0, 0.0),
        )
    };
    let mut crossings = Vec::new();
    let mut last_phase = rig.controller.telemetry().phase;
    let max_nominal_increment = core::f32::consts::PI * DT / nominal * 1.05;
    for i in 0..600 {
        rig.tick();
        let phase = rig.controller.telemetry().phase;
        let moved = (phase - last_phase).abs();
        let moved = moved.min(2.0 * core::f32::consts::PI - moved);
        assert!(
            moved <= max_nominal_increment,
            "tick {i}: phase moved {moved} (nominal {})",
            max_nominal_increment / 1.05
        );
        if phase.abs() < 1e-4 || (phase.abs() - core::f32::consts::PI).abs() < 1e-4 {
            crossings.push(i);
        }
        last_phase = phase;
    }
    assert!(crossings.len() >= 10);
    for w in crossings.windows(2) {
        let ticks = (w[1] - w[0]) as f32;
        assert!(
            (ticks * DT - nominal).abs() <= 1.01 * DT,
            "half-cycle of {ticks} ticks, nominal {nominal} s"
        );
    }
}

fn walking_rig() -> Rig {
    let mut rig = Rig::new();
    rig.controller.set_walking(true);
    rig.controller.set_command(Command::new(0.3, 0.0, 0.0));
    rig.walk_until(Mode::Walking, 300);
    for _ in 0..100 {
        rig.tick();
    }
    rig
}

#[test]
fn a_stale_joint_is_ignored_flagged_and_recovered_from() {
    // A servo that did not answer: its angle is marked stale, and whatever the array
    // holds there (here a plausible but wrong 0.9 rad) must not reach the estimate.
    let mut rig = walking_rig();
    let mut twin = walking_rig();
    let knee = JointId::LeftKnee;
    for _ in 0..20 {
        let t = rig.tick_with(|s| {
            s.joint_angles[knee] = 0.9;
            s.joint_valid[knee] = false;
        });
        let t_twin = twin.tick_with(|s| {
            s.joint_valid[knee] = false;
        });
        let faults = rig.controller.telemetry().faults;
        assert!(faults.contains(Faults::JOINT_STALE), "{faults:?}");
        assert!(!faults.contains(Faults::JOINT_ANGLE_INVALID));
        // The stale value is ignored: the same output as with the true value stale.
        assert_eq!(t, t_twin);
    }
    rig.tick();
    assert!(
        !rig.controller
            .telemetry()
            .faults
            .contains(Faults::JOINT_STALE)
    );
    assert_eq!(rig.controller.mode(), Mode::Walking);
}

/// A leg servo cut off the bus mid-step keeps its last goal. After the HAL's five stale
/// cycles a safe stop stands the robot around it: the silent ankle at the goal it holds,
/// both feet flat (each leg's pitch joints add up to the halt pose's foot pitch), the
/// leg's foot under its hip and both legs at one extension; when the servo answers
/// again the ordinary halt pose returns within 1/`gait_blend_rate`.
#[test]
fn a_safe_stop_stands_around_a_silent_leg_servo_and_lets_go_when_it_answers() {
    let halt = Rig::new().tick();
    let mut rig = walking_rig();
    let ankle = JointId::LeftAnklePitch;
    let mut ticks = 0;
    while (rig.last[ankle] - halt[ankle]).abs() < 0.05 {
        rig.tick();
        ticks += 1;
        assert!(ticks < 200, "the left ankle never left its halt angle");
    }
    let goal = rig.last[ankle];
    for i in 0..60 {
        if i == 5 {
            rig.controller.safe_stop();
        }
        let mut sensors = rig.robot.sensors();
        sensors.joint_valid[ankle] = false;
        let mut targets = rig.controller.tick(&sensors);
        rig.check_limits(&targets);
        assert!(
            rig.controller
                .telemetry()
                .faults
                .contains(Faults::JOINT_STALE)
        );
        // The servo holds its goal whatever it is sent.
        targets[ankle] = goal;
        rig.robot.actuate(&targets);
        rig.last = targets;
    }
    assert_eq!(rig.controller.mode(), Mode::Halt);
    let mut sensors = rig.robot.sensors();
    sensors.joint_valid[ankle] = false;
    let standing = rig.controller.tick(&sensors);
    assert!(
        (standing[ankle] - goal).abs() < 1e-6,
        "{} vs the held {goal}",
        standing[ankle]
    );
    let foot_pitch = |q: &JointArray<f32>, side| {
        let [_, _, hip, knee, ankle, _] = capture_step_core::joints::leg_joint_ids(side);
        (q[hip] + q[knee] + q[ankle], q[hip] + 0.5 * q[knee], q[knee])
    };
    use capture_step_core::joints::Side;
    for side in [Side::Left, Side::Right] {
        let (pitch, leg_pitch, _) = foot_pitch(&standing, side);
        let (halt_pitch, halt_leg_pitch, _) = foot_pitch(&halt, side);
        assert!(
            (pitch - halt_pitch).abs() < 1e-5,
            "{side:?}: the sole is not flat"
        );
        assert!(
            (leg_pitch - halt_leg_pitch).abs() < 1e-5,
            "{side:?}: the foot moved"
        );
    }
    let (_, _, left_knee) = foot_pitch(&standing, Side::Left);
    let (_, _, right_knee) = foot_pitch(&standing, Side::Right);
    assert!((left_knee - right_knee).abs() < 1e-5, "one extension");
    assert!(
        (left_knee - halt[JointId::LeftKnee]).abs() > 0.05,
        "the legs crouched or stretched"
    );
    // The servo answers again.
    let release_ticks = (1.0 / (rig.config.motion.gait_blend_rate * DT)) as usize + 2;
    for _ in 0..release_ticks {
        rig.tick();
    }
    assert_eq!(rig.tick(), halt, "the ordinary halt pose");
    assert!(
        !rig.controller
            .telemetry()
            .faults
            .contains(Faults::JOINT_STALE)
    );
}

#[test]
fn invalid_joint_angles_are_replaced_flagged_and_recovered_from() {
    let mut rig = walking_rig();
    for (i, bad) in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30, 7.0, -4.0]
        .into_iter()
        .enumerate()
    {
        let joint = JointId::ALL[(i * 5) % 12];
        for _ in 0..5 {
            rig.tick_with(|s| s.joint_angles[joint] = bad);
            assert!(
                rig.controller
                    .telemetry()
                    .faults
                    .contains(Faults::JOINT_ANGLE_INVALID),
                "{bad} on {joint:?}"
            );
        }
    }
    rig.tick();
    assert!(
        !rig.controller
            .telemetry()
            .faults
            .contains(Faults::JOINT_ANGLE_INVALID)
    );
    assert_eq!(rig.controller.mode(), Mode::Walking);
}

#[test]
fn a_missing_imu_degrades_to_the_open_loop_and_recovers() {
    let mut rig = walking_rig();
    let timeout_ticks = (rig.config.controller.imu_fault_timeout / DT) as usize;
    for i in 0..timeout_ticks + 20 {
        rig.tick_with(|s| s.imu = ImuReading::Missing);
        let t = rig.controller.telemetry();
        assert!(t.faults.contains(Faults::IMU_MISSING));
        let fallback = t.faults.contains(Faults::OPEN_LOOP_FALLBACK);
        // The fallback comes after the timeout (± one tick of rounding), never before.
        if i + 2 < timeout_ticks {
            assert!(!fallback, "tick {i}");
        }
        if i > timeout_ticks + 1 {
            assert!(fallback, "tick {i}");
        }
        assert_eq!(t.closed_loop, !fallback);
    }
    rig.tick();
    let t = rig.controller.telemetry();
    assert!(
        !t.faults.contains(Faults::IMU_MISSING) && !t.faults.contains(Faults::OPEN_LOOP_FALLBACK)
    );
    assert!(t.closed_loop);
}

#[test]
fn a_stuck_imu_is_flagged_stale_and_recovers() {
    let mut rig = walking_rig();
    let stuck = ImuReading::Attitude {
        roll: 0.01,
        pitch: -0.02,
    };
    let mut seen_stale = false;
    for _ in 0..120 {
        rig.tick_with(|s| s.imu = stuck);
        seen_stale |= rig
            .controller
            .telemetry()
            .faults
            .contains(Faults::IMU_STALE);
    }
    assert!(seen_stale);
    assert!(
        rig.controller
            .telemetry()
            .faults
            .contains(Faults::OPEN_LOOP_FALLBACK)
    );
    for _ in 0..3 {
        rig.tick();
    }
    let f = rig.controller.telemetry().faults;
    assert!(
        !f.contains(Faults::IMU_STALE) && !f.contains(Faults::OPEN_LOOP_FALLBACK),
        "{f:?}"
    );
}

#[test]
fn an_invalid_imu_reading_is_flagged() {
    let mut rig = walking_rig();
    for bad in [
        ImuReading::Attitude {
            roll: f32::NAN,
            pitch: 0.0,
        },
        ImuReading::Attitude {
            roll: 0.0,
            pitch: 9.0,
        },
        ImuReading::Raw {
            gyro: [0.0; 3],
            accel: [0.0, 0.0, 9.81],
        },
    ] {
        rig.tick_with(|s| s.imu = bad);
        assert!(
            rig.controller
                .telemetry()
                .faults
                .contains(Faults::IMU_INVALID),
            "{bad:?}"
        );
    }
    rig.tick();
    assert!(
        !rig.controller
            .telemetry()
            .faults
            .contains(Faults::IMU_INVALID)
    );
}

#[test]
fn a_jump_in_time_is_flagged_bounded_and_recovered_from() {
    let mut rig = walking_rig();
    for bad in [0.5f32, f32::NAN, -0.01, 0.0, f32::INFINITY, 1e30] {
        let before = rig.controller.telemetry().phase;
        rig.tick_with(|s| s.dt = bad);
        let t = rig.controller.telemetry();
        assert!(t.faults.contains(Faults::TIME_JUMP), "dt = {bad}");
        // At most one nominal period of phase: π·f_max·ρ.
        let max_step = core::f32::consts::PI * rig.config.motion.max_step_frequency * DT;
        let moved = (t.phase - before).abs();
        let moved = moved.min(2.0 * core::f32::consts::PI - moved);
        assert!(moved <= max_step + 1e-4, "dt = {bad}: phase moved {moved}");
        rig.tick();
        assert!(
            !rig.controller
                .telemetry()
                .faults
                .contains(Faults::TIME_JUMP)
        );
    }
    assert_eq!(rig.controller.mode(), Mode::Walking);
}

#[test]
fn a_garbage_command_is_sanitised() {
    let mut rig = walking_rig();
    rig.controller
        .set_command(Command::new(f32::NAN, 5.0, f32::NEG_INFINITY));
    rig.tick();
    let t = rig.controller.telemetry();
    assert!(t.faults.contains(Faults::COMMAND_SANITIZED));
    assert!(t.command.x.is_finite() && t.command.y.abs() <= 1.0 && t.command.yaw.abs() <= 1.0);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
    #[test]
    fn no_sensor_sequence_panics_or_leaves_the_limits(
        garbage in proptest::collection::vec((0usize..20, wild_f32(4.0), any_imu(), wild_f32(4.0), any::<bool>()), 50..150),
    ) {
        let mut rig = Rig::new();
        rig.controller.set_walking(true);
        rig.controller.set_command(Command::new(0.5, 0.2, 0.1));
        for (joint, value, imu, dt, corrupt) in garbage {
            if corrupt {
                rig.tick_with(|s| {
                    s.joint_angles[JointId::ALL[joint]] = value;
                    s.imu = imu;
                    s.dt = dt;
                });
            } else {
                rig.tick();
            }
            let t = rig.controller.telemetry();
            prop_assert!(t.step_time.is_finite() && t.amplitude.x.is_finite() && t.phase.is_finite());
        }
    }
}

#[test]
fn inconsistent_blocks_are_rejected_with_the_parameter_named() {
    let base = Config::default();
    let mut c = base;
    c.estimation.min_dt = 0.02; // above the control period: every tick a "time jump"
    assert_eq!(
        Controller::new(&c).err().map(|e| e.parameter),
        Some("estimation.min_dt")
    );
    let mut c = base;
    c.motion.max_step_frequency = 1.5; // cannot step at the nominal 2 steps/s
    c.motion.nominal_step_frequency = 1.5;
    assert_eq!(
        Controller::new(&c).err().map(|e| e.parameter),
        Some("motion.max_step_frequency")
    );
    let mut c = base;
    c.controller.fall_recovery_tilt = 0.8; // above the fall threshold
    let err = Controller::new(&c).err().unwrap();
    assert_eq!(err.parameter, "controller.fall_tilt");
    assert!(
        err.to_string().contains("controller.fall_recovery_tilt"),
        "{err}"
    );
    assert!(Controller::new(&base).is_ok());
}

#[test]
fn the_ankle_feedback_acts_only_on_a_trusted_imu() {
    // Twin controllers on one sensor stream: B as configured by default (no ankle
    // feedback), A with it on and a reference 0.2 rad off the robot's attitude, so that it
    // always corrects. They differ only in the ankle feedback's foot angles, so while the
    // IMU is missing A's targets must equal B's, and differ again once it is back.
    let mut on = Config::default();
    on.motion.ankle_feedback.proportional_gain = 1.0;
    on.motion.ankle_feedback.derivative_gain = 0.1;
    on.motion.ankle_feedback.reference_pitch = -0.2;
    on.motion.ankle_feedback.deadband = 0.0;
    let mut a = Controller::new(&on).unwrap();
    let mut rig = Rig::new();
    for c in [&mut a, &mut rig.controller] {
        c.set_walking(true);
        c.set_command(Command::new(0.3, 0.0, 0.0));
    }
    let ankles = [
        JointId::LeftAnklePitch,
        JointId::LeftAnkleRoll,
        JointId::RightAnklePitch,
        JointId::RightAnkleRoll,
    ];
    let step = |rig: &mut Rig, a: &mut Controller, missing: bool| {
        let mut s = rig.robot.sensors();
        if missing {
            s.imu = ImuReading::Missing;
        }
        let ta = a.tick(&s);
        let tb = rig.controller.tick(&s);
        rig.check_limits(&ta);
        rig.robot.actuate(&tb);
        assert_eq!(a.mode(), rig.controller.mode());
        (ta, tb)
    };
    for _ in 0..400 {
        step(&mut rig, &mut a, false);
    }
    assert_eq!(rig.controller.mode(), Mode::Walking);
    let (ta, tb) = step(&mut rig, &mut a, false);
    assert!(ankles.iter().any(|&j| ta[j] != tb[j]), "the feedback acts");
    // The telemetry shows the correction: A's within ±max_correction (0.3 rad), its
    // pitch the larger (the reference is 0.2 rad off in pitch only); B's exactly zero.
    let (ca, cb) = (a.telemetry(), rig.controller.telemetry());
    let correction =
        |t: &capture_step_core::Telemetry| [t.foot_correction_roll, t.foot_correction_pitch];
    assert!(
        correction(&ca)
            .iter()
            .all(|c| c.is_finite() && c.abs() <= 0.3),
        "{ca:?}"
    );
    assert!(ca.foot_correction_pitch.abs() > 0.05, "{ca:?}");
    assert!(
        ca.foot_correction_pitch.abs() > ca.foot_correction_roll.abs(),
        "{ca:?}"
    );
    assert_eq!(correction(&cb), [0.0, 0.0]);
    for j in JointId::ALL {
        if !ankles.contains(&j) {
            assert_eq!(ta[j], tb[j], "{j:?}: only the ankles move");
        }
    }
    // Without an IMU the correction returns to zero at `max_correction_rate` (5 rad/s:
    // 0.05 rad per tick), so within 0.3 / 0.05 = 6 ticks A's targets are B's.
    let gap = |ta: &JointArray<f32>, tb: &JointArray<f32>| {
        ankles
            .iter()
            .fold(0.0f32, |m, &j| m.max((ta[j] - tb[j]).abs()))
    };
    let mut last_gap = f32::INFINITY;
    for i in 0..50 {
        let (ta, tb) = step(&mut rig, &mut a, true);
        let g = gap(&ta, &tb);
        assert!(g <= last_gap, "tick {i}: the gap grew to {g}");
        if i >= 6 {
            assert_eq!(ta, tb, "tick {i} without an IMU");
            let t = a.telemetry();
            assert_eq!(
                (t.foot_correction_roll, t.foot_correction_pitch),
                (0.0, 0.0)
            );
        }
        last_gap = g;
    }
    let (ta, tb) = step(&mut rig, &mut a, false);
    assert!(ankles.iter().any(|&j| ta[j] != tb[j]), "acts again");
}

/// Fed the very state a second, identical state estimator computes from the same
/// sensors, `tick_with_external_estimate` gives the targets and footstep outputs of
/// `tick` bit for bit: the external estimate replaces state estimation's CoM state and
/// support foot and nothing else. Walking forward and sideways, through exchanges.
#[test]
fn an_external_estimate_equal_to_state_estimation_changes_nothing() {
    use capture_step_core::ExternalEstimate;
    use capture_step_core::estimation::{EstimationInput, StateEstimator};
    let config = Config::default();
    let mut own = Controller::new(&config).unwrap();
    let mut fed = Controller::new(&config).unwrap();
    let mut estimator = StateEstimator::new(&config.estimation).unwrap();
    let mut robot = SyntheticRobot::new(DT, 11);
    for c in [&mut own, &mut fed] {
        c.set_walking(true);
        c.set_command(Command::new(0.4, -0.3, 0.1));
    }
    let mut exchanges = 0;
    for i in 0..600 {
        let s = robot.sensors();
        let e = estimator.update(
            &config.estimation,
            &EstimationInput {
                joint_angles: &s.joint_angles,
                imu: s.imu,
                dt: s.dt,
                joint_valid: &s.joint_valid,
            },
        );
        let a = own.tick(&s);
        let b = fed.tick_with_external_estimate(
            &s,
            &ExternalEstimate {
                com: e.com,
                support: e.support,
            },
        );
        assert_eq!(a.0.map(f32::to_bits), b.0.map(f32::to_bits), "tick {i}");
        let (ta, tb) = (own.telemetry(), fed.telemetry());
        assert_eq!(ta.amplitude, tb.amplitude, "tick {i}");
        assert_eq!(ta.step_time.to_bits(), tb.step_time.to_bits(), "tick {i}");
        assert_eq!(ta.support, tb.support, "tick {i}");
        assert_eq!(ta.support_exchanged, tb.support_exchanged, "tick {i}");
        exchanges += usize::from(ta.support_exchanged);
        robot.actuate(&a);
    }
    assert_eq!(own.mode(), Mode::Walking);
    assert!(exchanges >= 10, "{exchanges} exchanges");
}

/// An external state that is not finite is treated like a measured one: footstep
/// control coasts on its model and flags it, the targets stay finite and in their
/// limits, and a good state afterwards clears the flag.
#[test]
fn a_non_finite_external_estimate_is_rejected_flagged_and_recovered_from() {
    use capture_step_core::ExternalEstimate;
    use capture_step_core::types::ComState;
    let mut rig = walking_rig();
    let bad = ExternalEstimate {
        com: ComState {
            x: f32::NAN,
            vx: 0.0,
            y: f32::INFINITY,
            vy: 0.0,
        },
        support: rig.controller.telemetry().support,
    };
    for _ in 0..20 {
        let s = rig.robot.sensors();
        let t = rig.controller.tick_with_external_estimate(&s, &bad);
        rig.check_limits(&t);
        rig.robot.actuate(&t);
        let tel = rig.controller.telemetry();
        assert!(tel.faults.contains(Faults::COM_REJECTED));
        assert!(tel.amplitude.x.is_finite() && tel.amplitude.y.is_finite());
        assert!(tel.com_filtered.is_finite() && tel.com_measured.is_finite());
    }
    rig.tick();
    assert!(
        !rig.controller
            .telemetry()
            .faults
            .contains(Faults::COM_REJECTED)
    );
}

/// `estimation.attitude.stepping_*_scale`: the Mahony filter corrects toward the
/// accelerometer at `filter_proportional_gain` standing and at that times
/// `stepping_proportional_gain_scale` while the gait steps. Checked against the first-order closed form of a complementary filter:
/// after the accelerometer's tilt steps from level to 0.1 rad, n ticks at gain k take
/// the estimate from r₀ to 0.1 + (r₀ − 0.1)·(1 − k·dt)ⁿ (small angles; no gyro rate,
/// no integral term).
#[test]
fn the_attitude_filter_runs_on_its_stepping_gains_while_the_gait_steps() {
    use capture_step_core::estimation::AttitudeSource;
    let mut config = Config::default();
    let a = &mut config.estimation.attitude;
    a.source = AttitudeSource::GyroAccelerometerFilter;
    a.filter_proportional_gain = 2.0;
    a.filter_integral_gain = 0.0;
    a.stepping_proportional_gain_scale = 0.1;
    a.stepping_integral_gain_scale = 0.5;
    let mut controller = Controller::new(&config).unwrap();
    let mut robot = SyntheticRobot::new(DT, 11);
    let g = 9.806_65_f32;
    // Specific force of a trunk rolled by `roll` (the attitude module's convention),
    // with a wobble far below the tolerance so the reading is never stale.
    let mut tick = |controller: &mut Controller, roll: f32, i: usize| {
        let mut s = robot.sensors();
        let w = 1e-6 * (i % 3) as f32;
        s.imu = ImuReading::Raw {
            gyro: [w, -w, 0.0],
            accel: [
                0.0,
                g * capture_step_core::math::sin(roll),
                g * capture_step_core::math::cos(roll),
            ],
        };
        let t = controller.tick(&s);
        robot.actuate(&t);
        controller.telemetry().trunk_roll
    };
    let expected =
        |r0: f32, k: f32, n: i32| 0.1 + (r0 - 0.1) * (0..n).fold(1.0, |p, _| p * (1.0 - k * DT));

    // Standing (Halt): level, then tilted for 50 ticks at k_P = 2.
    let mut i = 0;
    for _ in 0..100 {
        tick(&mut controller, 0.0, i);
        i += 1;
    }
    let r0 = controller.telemetry().trunk_roll;
    assert!(r0.abs() < 1e-3, "level: {r0}");
    let mut r = r0;
    for _ in 0..50 {
        r = tick(&mut controller, 0.1, i);
        i += 1;
    }
    assert_eq!(controller.mode(), Mode::Halt);
    let want = expected(r0, 2.0, 50);
    assert!((r - want).abs() < 0.003, "standing: {r} against {want}");

    // Walking: level until the estimate has settled, then tilted for 50 ticks at 0.2.
    controller.set_walking(true);
    controller.set_command(Command::new(0.0, 0.0, 0.0));
    for _ in 0..600 {
        tick(&mut controller, 0.0, i);
        i += 1;
    }
    assert_eq!(controller.mode(), Mode::Walking);
    let r0 = controller.telemetry().trunk_roll;
    for _ in 0..50 {
        r = tick(&mut controller, 0.1, i);
        i += 1;
    }
    let want = expected(r0, 0.2, 50);
    assert!(
        (r - want).abs() < 0.003,
        "walking: {r} against {want} (from {r0})"
    );
    // The standing gain would have gone much further.
    assert!(r < expected(r0, 2.0, 50) - 0.03, "{r}");
}

#[test]
fn stepping_attitude_gain_scales_are_bounded_and_named() {
    for (set, name) in [
        (
            (|c: &mut Config| c.estimation.attitude.stepping_proportional_gain_scale = -0.1)
                as fn(&mut Config),
            "estimation.attitude.stepping_proportional_gain_scale",
        ),
        (
            |c: &mut Config| c.estimation.attitude.stepping_proportional_gain_scale = f32::NAN,
            "estimation.attitude.stepping_proportional_gain_scale",
        ),
        (
            |c: &mut Config| c.estimation.attitude.stepping_integral_gain_scale = 1.5,
            "estimation.attitude.stepping_integral_gain_scale",
        ),
    ] {
        let mut config = Config::default();
        set(&mut config);
        let e = Controller::new(&config).expect_err("out of bounds");
        assert!(e.to_string().contains(name), "{e}");
    }
}
