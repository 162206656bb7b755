//! The board loop end to end against the emulated servo chain and IMU: set-up, walking
//! cycles, injected faults (a servo silent for N cycles then back, flipped bits, a reply
//! from the wrong ID, an IMU failing), safe stop, shutdown. Checked against the
//! emulator's own control tables and the data sheet's count formula, not against the
//! loop's own arithmetic.

use capture_step_core::joints::LEG_JOINTS;
use capture_step_core::{Config, Controller, Faults, JointId, Mode};
use capture_step_hal::board_loop::{
    BUS_READ_ERROR, BoardLoop, BusFault, CycleReport, IMU_READ_ERROR, LoopConfig, SAFE_STOP,
};
use capture_step_hal::dynamixel::bus::{Bus, BusConfig, NoPin, ReadMethod, SetupConfig, Shutdown};
use capture_step_hal::dynamixel::models::{Model, Protocol};
use capture_step_hal::emulator::{EmuImu, EmuServo, Emulator, SimClock};
use capture_step_hal::joint_map::{JointBinding, JointLimits, JointMap, JointMask, ServoBinding};
use capture_step_hal::time::Clock;

const BAUD: u32 = 1_000_000;
const PERIOD_NS: u64 = 10_000_000;
/// Servo ID of the left knee's second servo in [`map`] with `paired`.
const PAIR_ID: u8 = 21;

type Loop<'c> = BoardLoop<Emulator<'c>, NoPin, &'c SimClock, EmuImu>;

/// Reversed, offset calibrations on a few joints (the rest identity).
fn calibration(j: JointId) -> (f32, f32) {
    match j {
        JointId::LeftHipRoll => (-1.0, 0.1),
        JointId::RightKnee => (-1.0, 0.0),
        JointId::LeftAnklePitch => (1.0, -0.2),
        _ => (1.0, 0.0),
    }
}

/// All 20 joints, servo ID = joint index + 1, the core's default hard limits.
fn map(model: Model, paired: bool) -> JointMap {
    let config = Config::default();
    let limits = config.motion.joint_limits;
    let bindings: Vec<JointBinding> = JointId::ALL
        .iter()
        .map(|&j| {
            let (sign, offset) = calibration(j);
            let b = JointBinding::new(
                j,
                ServoBinding::new(j.index() as u8 + 1, model).calibrated(sign, offset),
                JointLimits::new(limits.min[j], limits.max[j]),
            );
            if paired && j == JointId::LeftKnee {
                b.paired(ServoBinding::new(PAIR_ID, model).calibrated(-1.0, 0.0))
            } else {
                b
            }
        })
        .collect();
    JointMap::new(&bindings).unwrap()
}

fn make_loop(clock: &SimClock, model: Model, method: ReadMethod, paired: bool) -> Loop<'_> {
    make_loop_with(clock, model, paired, LoopConfig::new(method))
}

fn make_loop_with(clock: &SimClock, model: Model, paired: bool, config: LoopConfig) -> Loop<'_> {
    let map = map(model, paired);
    let mut emu = Emulator::new(clock, model.protocol(), BAUD, false);
    for s in map.servos() {
        assert!(emu.add(EmuServo::new(s.id, model)));
    }
    let mut bus_config = BusConfig::new(model.protocol(), BAUD);
    // The factory Return Delay Time (250 × 2 µs) until the set-up changes it.
    bus_config.return_delay_us = 500;
    let bus = Bus::new(emu, NoPin, clock, bus_config);
    let controller = Controller::new(&Config::default()).unwrap();
    let mut l = BoardLoop::new(bus, EmuImu::new(), map, controller, config);
    l.setup(&SetupConfig::default()).unwrap();
    l
}

fn emu<'a, 'c>(l: &'a mut Loop<'c>) -> &'a mut Emulator<'c> {
    l.bus_mut().port_mut()
}

/// Advances the simulated clock to the next period boundary and runs one cycle.
fn step(clock: &SimClock, l: &mut Loop<'_>) -> CycleReport {
    let next = (clock.now_ns() / PERIOD_NS + 1) * PERIOD_NS;
    clock.advance_ns(next - clock.now_ns());
    let t0 = clock.now_us();
    let r = l.cycle();
    // Simulated time: the tick itself takes none, the bus (and IMU) all of it.
    assert_eq!(r.total_us, r.bus_us + r.imu_us + r.tick_us);
    assert_eq!(u64::from(r.total_us), clock.now_us() - t0);
    check_cycle(l, &r);
    r
}

/// The data sheet's conversion (4096 counts per revolution, 0 rad at 2048), written out
/// here independently of the crate's.
fn expected_counts(hardware_rad: f32) -> i32 {
    let c = (hardware_rad as f64 * 4096.0 / (2.0 * std::f64::consts::PI)).round() as i32 + 2048;
    c.clamp(0, 4095)
}

/// Every cycle: targets finite and within the limits, and every servo's Goal Position
/// in the emulator's control table is the target through its calibration.
fn check_cycle(l: &mut Loop<'_>, r: &CycleReport) {
    let limits = Config::default().motion.joint_limits;
    for j in JointId::ALL {
        let q = r.targets[j];
        assert!(q.is_finite(), "cycle {}: {j} target {q}", r.cycle);
        assert!(q >= limits.min[j] && q <= limits.max[j], "{j}: {q}");
    }
    if r.write_error.is_some() {
        return;
    }
    let servos: Vec<_> = l.map().servos().to_vec();
    let map = l.map().clone();
    for (i, s) in servos.iter().enumerate() {
        let j = map.joint_of(i).unwrap();
        let b = map.binding(j).unwrap();
        let cal = if s.id == b.servo.id {
            b.servo.calibration
        } else {
            b.second.unwrap().calibration
        };
        let want = expected_counts(cal.sign * r.targets[j] + cal.offset);
        let emu = emu(l);
        // A silent servo hears nothing either.
        let Some(servo) = emu.servo(s.id).filter(|s| s.present) else {
            continue;
        };
        assert_eq!(
            servo.goal_counts(),
            want,
            "cycle {}: servo {} ({j})",
            r.cycle,
            s.id
        );
    }
}

fn hal_bits(f: Faults) -> u32 {
    f.bits() & !0xFFFF
}

fn joint_of_id(id: u8) -> JointId {
    JointId::ALL[id as usize - 1]
}

#[test]
fn setup_configures_every_servo_as_the_data_sheet_says() {
    for model in [Model::Xm430W350, Model::Mx106P2, Model::Mx106P1] {
        let clock = SimClock::new();
        let method = if model.protocol() == Protocol::V1 {
            ReadMethod::Bulk
        } else {
            ReadMethod::Sync
        };
        let mut l = make_loop(&clock, model, method, false);
        let gain = model.p_gain_for_duty_per_rad(2.3);
        for id in 1..=20u8 {
            let s = emu(&mut l).servo(id).unwrap();
            assert!(s.torque_on(), "{model:?} {id}");
            assert_eq!(s.return_delay(), 0);
            assert_eq!(s.p_gain(), gain);
        }
        assert_eq!(l.bus().config().return_delay_us, 0);
    }
}

/// Walks 4 s with every read method on both protocols: no HAL fault, no stale joint,
/// the core walks, and the emulator's goal registers follow the targets (checked in
/// `step`); the reported bus time is the simulated time of the cycle.
#[test]
fn clean_walk_with_every_read_method() {
    let cases = [
        (Model::Xm430W350, ReadMethod::Sync),
        (Model::Xm430W350, ReadMethod::FastSync),
        (Model::Xm430W350, ReadMethod::Bulk),
        (Model::Mx106P1, ReadMethod::Bulk),
    ];
    for (model, method) in cases {
        let clock = SimClock::new();
        let mut l = make_loop(&clock, model, method, false);
        assert!(l.set_walking(true));
        let mut walked = false;
        for _ in 0..400 {
            let r = step(&clock, &mut l);
            assert_eq!(hal_bits(r.faults), 0, "{model:?} {method:?} {r:?}");
            assert!(!r.faults.contains(Faults::JOINT_STALE));
            assert!(!r.faults.contains(Faults::IMU_STALE));
            assert!(r.stale.is_empty());
            assert_eq!((r.retries, r.read_error, r.write_error), (0, None, None));
            assert_eq!(r.tick_us, 0);
            assert!(
                r.total_us < 10_000,
                "{model:?} {method:?}: {} µs",
                r.total_us
            );
            walked |= r.mode == Mode::Walking;
        }
        assert!(walked, "{model:?} {method:?}");
        let c = l.counters();
        assert_eq!(c.cycles, 400);
        assert_eq!(
            (c.timeouts, c.checksum, c.stale_joints, c.retries),
            (0, 0, 0, 0)
        );
    }
}

/// A servo that stops answering for 20 cycles (both protocols): only its joint is stale
/// (the servos after it in the chain are recovered by the retries), the core flags
/// JOINT_STALE, then everything is fresh again as soon as it answers.
#[test]
fn a_silent_servo_makes_only_its_joint_stale_and_recovers() {
    for (model, method) in [
        (Model::Xm430W350, ReadMethod::Sync),
        (Model::Xm430W350, ReadMethod::FastSync),
        (Model::Xm430W350, ReadMethod::Bulk),
        (Model::Mx106P1, ReadMethod::Bulk),
    ] {
        let clock = SimClock::new();
        // Here the retries are under test, not the safe stop: it comes after 50 cycles.
        let config = LoopConfig {
            safe_stop_after: 50,
            ..LoopConfig::new(method)
        };
        let mut l = make_loop_with(&clock, model, false, config);
        l.set_walking(true);
        for _ in 0..100 {
            step(&clock, &mut l);
        }
        let id = 4; // left knee, early in the chain
        emu(&mut l).servo_mut(id).unwrap().present = false;
        let mut want = JointMask::EMPTY;
        want.insert(joint_of_id(id));
        let mut stale_joints = 0;
        for k in 0..20 {
            let r = step(&clock, &mut l);
            stale_joints += r.stale.len();
            if k == 0 {
                // First cycle: the group read breaks at the silent servo.
                if method == ReadMethod::FastSync {
                    // One packet for all, so the retries start from nothing: at 1
                    // Mbit/s the window closes before every servo is re-read.
                    assert!(r.stale.contains(joint_of_id(id)), "{r:?}");
                    assert_eq!(r.read_error, Some(BusFault::Timeout { id: 1 }));
                } else {
                    assert_eq!(r.stale, want, "{method:?}: {r:?}");
                    assert_eq!(r.read_error, Some(BusFault::Timeout { id }));
                }
            } else {
                // From then on the silent servo is probed alone: the group is clean.
                assert_eq!(r.stale, want, "{method:?} cycle {k}: {r:?}");
                assert_eq!(r.read_error, None);
                assert_eq!((r.retries, r.recovered), (1, 0));
            }
            assert!(r.faults.contains(Faults::JOINT_STALE));
            assert!(r.faults.contains(BUS_READ_ERROR));
            assert_eq!(r.retry_error, Some(BusFault::Timeout { id }));
            assert!(!r.faults.contains(SAFE_STOP));
            assert!(
                r.total_us < 10_000,
                "{method:?} cycle {k}: {} µs",
                r.total_us
            );
        }
        emu(&mut l).servo_mut(id).unwrap().present = true;
        // Back: the probe gets it this cycle, the group read has it again the next.
        let r = step(&clock, &mut l);
        assert!(r.stale.is_empty(), "{method:?}");
        assert_eq!((r.retries, r.recovered), (1, 1));
        assert!(!r.faults.contains(Faults::JOINT_STALE));
        let r = step(&clock, &mut l);
        assert_eq!(hal_bits(r.faults), 0);
        assert_eq!(r.retries, 0);
        assert_eq!(l.counters().stale_joints, stale_joints);
    }
}

/// A flipped bit in one reply: a CRC error, the servo's position re-read in the same
/// cycle, no joint stale.
#[test]
fn a_flipped_bit_is_retried_within_the_cycle() {
    for method in [ReadMethod::Sync, ReadMethod::FastSync, ReadMethod::Bulk] {
        let clock = SimClock::new();
        let mut l = make_loop(&clock, Model::Xm430W350, method, false);
        l.set_walking(true);
        for _ in 0..50 {
            step(&clock, &mut l);
        }
        // Byte 20 of the replies: in the second servo's status (15 bytes each) or in
        // the Fast Sync packet; single-servo retries are shorter and stay clean.
        emu(&mut l).faults.flip_bit = Some((20, 0x10));
        let r = step(&clock, &mut l);
        emu(&mut l).faults.flip_bit = None;
        assert_eq!(r.read_error, Some(BusFault::Checksum), "{method:?}");
        assert!(r.recovered >= 1);
        assert!(r.stale.is_empty(), "{method:?}: {r:?}");
        assert!(!r.faults.contains(Faults::JOINT_STALE));
        assert!(l.counters().checksum >= 1);
        let r = step(&clock, &mut l);
        assert_eq!(hal_bits(r.faults), 0);
    }
}

/// A servo answering with another servo's ID: WrongId, its joint stale while it lasts,
/// the others fresh.
#[test]
fn a_reply_from_the_wrong_id_is_flagged() {
    let clock = SimClock::new();
    let mut l = make_loop(&clock, Model::Xm430W350, ReadMethod::Sync, false);
    l.set_walking(true);
    for _ in 0..50 {
        step(&clock, &mut l);
    }
    let id = 9;
    emu(&mut l).servo_mut(id).unwrap().reply_id = Some(99);
    for k in 0..3 {
        let r = step(&clock, &mut l);
        let wrong = Some(BusFault::WrongId {
            expected: id,
            got: 99,
        });
        if k == 0 {
            assert_eq!(r.read_error, wrong);
        } else {
            // Suspect from then on: asked alone, the group read is clean.
            assert_eq!((r.read_error, r.retry_error), (None, wrong));
        }
        let mut want = JointMask::EMPTY;
        want.insert(joint_of_id(id));
        assert_eq!(r.stale, want, "{r:?}");
        assert!(r.faults.contains(Faults::JOINT_STALE));
    }
    emu(&mut l).servo_mut(id).unwrap().reply_id = None;
    let r = step(&clock, &mut l);
    assert!(r.stale.is_empty());
    let r = step(&clock, &mut l);
    assert_eq!(hal_bits(r.faults), 0);
    assert!(l.counters().wrong_id >= 3);
}

/// The IMU failing: the core gets `Missing` (IMU_MISSING, then the open-loop fallback
/// after its 0.2 s timeout), the loop flags IMU_READ_ERROR; all clear afterwards.
#[test]
fn an_imu_failure_falls_back_and_recovers() {
    let clock = SimClock::new();
    let mut l = make_loop(&clock, Model::Xm430W350, ReadMethod::FastSync, false);
    l.set_walking(true);
    for _ in 0..100 {
        step(&clock, &mut l);
    }
    l.imu_mut().fail_next = 40;
    let mut open_loop = false;
    for _ in 0..40 {
        let r = step(&clock, &mut l);
        assert!(r.faults.contains(IMU_READ_ERROR));
        assert!(r.faults.contains(Faults::IMU_MISSING));
        open_loop |= r.faults.contains(Faults::OPEN_LOOP_FALLBACK);
    }
    assert!(open_loop, "no open-loop fallback after 0.4 s without IMU");
    assert_eq!(l.counters().imu_errors, 40);
    let mut clean = false;
    for _ in 0..100 {
        let r = step(&clock, &mut l);
        assert!(!r.faults.contains(IMU_READ_ERROR));
        clean |= !r
            .faults
            .intersects(Faults::IMU_MISSING | Faults::OPEN_LOOP_FALLBACK);
    }
    assert!(clean);
}

/// A leg servo silent for `safe_stop_after` (5 cycles): walking stops at once (the core's
/// safe stop: `Stopping` on that cycle, the halt pose 0.1 s later) and stays refused until the latch is cleared.
#[test]
fn repeated_failures_stop_walking() {
    let clock = SimClock::new();
    let mut l = make_loop(&clock, Model::Xm430W350, ReadMethod::Sync, false);
    l.set_walking(true);
    let mut walking = false;
    for _ in 0..200 {
        walking |= step(&clock, &mut l).mode == Mode::Walking;
    }
    assert!(walking);
    let after = LoopConfig::new(ReadMethod::Sync).safe_stop_after;
    assert_eq!(after, 5);
    emu(&mut l).servo_mut(3).unwrap().present = false;
    for k in 0..after - 1 {
        let r = step(&clock, &mut l);
        assert!(!r.faults.contains(SAFE_STOP), "cycle {k}");
        assert_eq!(r.mode, Mode::Walking, "cycle {k}");
    }
    let r = step(&clock, &mut l);
    assert!(r.faults.contains(SAFE_STOP));
    // The safe stop does not wait for a support exchange.
    assert_eq!(r.mode, Mode::Stopping);
    emu(&mut l).servo_mut(3).unwrap().present = true;
    let mut halted_after = None;
    for k in 0..300 {
        let r = step(&clock, &mut l);
        assert!(r.faults.contains(SAFE_STOP));
        if r.mode == Mode::Halt && halted_after.is_none() {
            halted_after = Some(k + 1);
        }
    }
    // At 10/s the blend takes 10 cycles of 10 ms (and one more to report Halt).
    let halted_after = halted_after.expect("did not reach Halt after the safe stop");
    assert!(halted_after <= 12, "Halt after {halted_after} cycles");
    assert!(!l.set_walking(true));
    l.clear_safe_stop();
    assert!(l.set_walking(true));
    let mut walking = false;
    for _ in 0..200 {
        let r = step(&clock, &mut l);
        assert!(!r.faults.contains(SAFE_STOP));
        walking |= r.mode == Mode::Walking;
    }
    assert!(walking);
    assert_eq!(l.counters().safe_stops, 1);
}

/// A leg servo that stops answering mid-step keeps its last Goal Position (the emulator,
/// like a real Dynamixel, hears nothing while silent). After the safe stop the core
/// stands the robot around it: its target is that goal to the count, the other knee
/// follows it and both soles stay flat (each leg's pitch joints add up to the halt
/// pose's foot pitch); once the servo answers again the ordinary halt pose returns.
#[test]
fn a_silent_leg_servo_keeps_its_goal_and_the_robot_stands_around_it() {
    let clock = SimClock::new();
    let mut l = make_loop(&clock, Model::Xm430W350, ReadMethod::Sync, false);
    let config = Config::default();
    let halt = capture_step_core::motion::joint_targets(
        &config.motion,
        0.0,
        &capture_step_core::types::Amplitude::ZERO,
        0.0,
    );
    let knee = JointId::LeftKnee;
    let id = knee.index() as u8 + 1;
    l.set_walking(true);
    let mut cycles = 0;
    loop {
        let r = step(&clock, &mut l);
        cycles += 1;
        if r.mode == Mode::Walking && (r.targets[knee] - halt[knee]).abs() > 0.1 {
            break;
        }
        assert!(cycles < 400, "the left knee never swung");
    }
    let goal = emu(&mut l).servo(id).unwrap().goal_counts();
    emu(&mut l).servo_mut(id).unwrap().present = false;
    let mut last = None;
    for _ in 0..60 {
        last = Some(step(&clock, &mut l));
        assert_eq!(
            emu(&mut l).servo(id).unwrap().goal_counts(),
            goal,
            "the silent servo's goal moved"
        );
    }
    let r = last.unwrap();
    assert!(r.faults.contains(SAFE_STOP));
    assert_eq!(r.mode, Mode::Halt);
    assert_eq!(
        expected_counts(r.targets[knee]),
        goal,
        "the core holds the servo's goal"
    );
    let right_knee = JointId::RightKnee;
    assert!(
        (r.targets[right_knee] - r.targets[knee]).abs() < 1e-5,
        "one extension"
    );
    assert!(
        (r.targets[knee] - halt[knee]).abs() > 0.05,
        "a crouch, not the halt pose"
    );
    for (hip, knee, ankle) in [
        (
            JointId::LeftHipPitch,
            JointId::LeftKnee,
            JointId::LeftAnklePitch,
        ),
        (
            JointId::RightHipPitch,
            JointId::RightKnee,
            JointId::RightAnklePitch,
        ),
    ] {
        let sole = r.targets[hip] + r.targets[knee] + r.targets[ankle];
        let halt_sole = halt[hip] + halt[knee] + halt[ankle];
        assert!(
            (sole - halt_sole).abs() < 1e-5,
            "{knee}: the sole is not flat"
        );
    }
    emu(&mut l).servo_mut(id).unwrap().present = true;
    let mut r = step(&clock, &mut l);
    for _ in 0..120 {
        r = step(&clock, &mut l);
    }
    assert!(!r.faults.contains(Faults::JOINT_STALE));
    for j in LEG_JOINTS {
        assert_eq!(r.targets[j], halt[j], "{j}: the ordinary halt pose");
    }
}

/// A paired joint: both servos get the target through their own calibrations (checked
/// in `step`); with the first servo silent, the second measures and the joint stays
/// fresh.
#[test]
fn a_paired_joint_survives_one_silent_servo() {
    let clock = SimClock::new();
    let mut l = make_loop(&clock, Model::Xm430W350, ReadMethod::Sync, true);
    assert_eq!(l.map().servos().len(), 21);
    l.set_walking(true);
    for _ in 0..100 {
        let r = step(&clock, &mut l);
        assert_eq!(hal_bits(r.faults), 0);
    }
    // The second servo is reversed: its goal mirrors the first's about 2048.
    let a = emu(&mut l).servo(4).unwrap().goal_counts();
    let b = emu(&mut l).servo(PAIR_ID).unwrap().goal_counts();
    assert!((a - 2048 + b - 2048).abs() <= 1, "{a} {b}");
    emu(&mut l).servo_mut(4).unwrap().present = false;
    for _ in 0..10 {
        let r = step(&clock, &mut l);
        assert!(r.stale.is_empty(), "{r:?}");
        assert!(!r.faults.contains(Faults::JOINT_STALE));
        assert!(r.faults.contains(BUS_READ_ERROR));
    }
}

#[test]
fn shutdown_torque_off_and_hold() {
    let clock = SimClock::new();
    let mut l = make_loop(&clock, Model::Xm430W350, ReadMethod::FastSync, false);
    l.set_walking(true);
    for _ in 0..150 {
        step(&clock, &mut l);
    }
    l.shutdown(Shutdown::Hold).unwrap();
    for id in 1..=20u8 {
        let s = emu(&mut l).servo(id).unwrap();
        assert!(s.torque_on());
        assert_eq!(s.goal_counts(), s.present_counts());
    }
    l.shutdown(Shutdown::TorqueOff).unwrap();
    for id in 1..=20u8 {
        assert!(!emu(&mut l).servo(id).unwrap().torque_on(), "{id}");
    }
}

/// Leg joints are the ones the safe stop watches; make sure the test's IDs are legs.
#[test]
fn test_ids_are_leg_joints() {
    for id in [3u8, 4, 9] {
        assert!(LEG_JOINTS.contains(&joint_of_id(id)));
    }
}
