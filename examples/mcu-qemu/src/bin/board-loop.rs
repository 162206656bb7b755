//! The whole board loop (capture-step-hal's `BoardLoop` + capture-step-core) on an
//! emulated Cortex-M4F (QEMU `mps2-an386`), against the HAL's emulated servo chain and
//! IMU in memory, with the instructions of the core tick and of the rest of each cycle
//! (bus transactions, conversions, report) counted apart.
//!
//! - Chain: 20 XM430-W350 on Protocol 2.0 at 1 Mbit/s (simulated time), joint map IDs
//!   1–20 with the core's default limits; set-up (ping, Return Delay Time 0, P gain,
//!   torque on), then per run [`CYCLES`] cycles walking at (0.3, 0, 0), with faults
//!   injected: servo 4 (left knee) silent for cycles 200–219, one flipped reply bit at
//!   cycle 300, the IMU failing for cycles 350–369; then torque off.
//! - Runs: Sync Read, then Fast Sync Read (each on a fresh chain and controller).
//! - Markers: per cycle three `SEV` pairs — (A) cycle start up to the tick: present-
//!   position read, retries, IMU, conversion to `Sensors`; (B) `Controller::tick`;
//!   (C) after the tick: goal conversion, Sync Write, report. The emulated servos'
//!   own work (decoding instructions, building status packets; a real chain does it
//!   in the servos) runs between two `YIELD`s, which pause the plugin's count: it is
//!   reported in the second column, not counted as the board's. The UART wrapper
//!   waits for the next byte instead of busy-polling (see `Uart::read_ready`).
//! - Output over semihosting: `MARKERS calibration=<n>`, then `RUN <name>
//!   cycles=<n>` before each run's intervals, a `CHECK …` line per run (fault counts,
//!   the simulated bus time of clean cycle 150 and the largest, in µs), and `RESULT
//!   ok|FAIL …`; exit status 0 only if every check passes.

#![no_std]
#![no_main]

use core::hint::black_box;
use core::sync::atomic::{Ordering, compiler_fence};

use capture_step_core::{
    Command, Config, Controller, Faults, JointId, JointTargets, Mode, Sensors,
};
use capture_step_hal::board_loop::{BoardLoop, CycleReport, LoopConfig};
use capture_step_hal::dynamixel::bus::{Bus, BusConfig, NoPin, ReadMethod, SetupConfig, Shutdown};
use capture_step_hal::dynamixel::models::Model;
use capture_step_hal::emulator::{EmuImu, EmuServo, EmuTimeout, Emulator, SimClock};
use capture_step_hal::joint_map::{JointBinding, JointLimits, JointMap, ServoBinding};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use panic_semihosting as _;

/// Empty marker pairs before the runs (the plugin's first intervals).
const CALIBRATION_PAIRS: u32 = 4;
/// Cycles per run.
const CYCLES: u32 = 500;
const BAUD: u32 = 1_000_000;
const PERIOD_NS: u64 = 10_000_000;
const SILENT_SERVO: u8 = 4;

#[inline(always)]
fn marker() {
    compiler_fence(Ordering::SeqCst);
    cortex_m::asm::sev();
    compiler_fence(Ordering::SeqCst);
}

/// Pauses or resumes the plugin's count (a `YIELD`: a hint the compiler never emits).
#[inline(always)]
fn pause_toggle() {
    compiler_fence(Ordering::SeqCst);
    // SAFETY: YIELD is a hint without effect on memory, registers or flags.
    unsafe { core::arch::asm!("yield", options(nomem, nostack, preserves_flags)) };
    compiler_fence(Ordering::SeqCst);
}

/// The emulated chain as the board's UART, with the emulator's work paused.
struct Uart<'c>(Emulator<'c>);

impl embedded_io::ErrorType for Uart<'_> {
    type Error = EmuTimeout;
}

impl embedded_io::Read for Uart<'_> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, EmuTimeout> {
        pause_toggle();
        let r = self.0.read(buf);
        pause_toggle();
        r
    }
}

impl embedded_io::Write for Uart<'_> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, EmuTimeout> {
        pause_toggle();
        let r = self.0.write(buf);
        pause_toggle();
        r
    }
    fn flush(&mut self) -> Result<(), EmuTimeout> {
        self.0.flush()
    }
}

impl embedded_io::ReadReady for Uart<'_> {
    /// Ready as soon as a byte is on its way: the following `read` then waits (in
    /// simulated time) for it, as firmware sleeps in WFI until the next RX interrupt.
    /// Only with nothing on its way does a poll cost one byte time (the emulator's
    /// `read_ready`), so the counts are the work per byte, not a busy-wait whose
    /// length depends on the baud rate.
    fn read_ready(&mut self) -> Result<bool, EmuTimeout> {
        pause_toggle();
        let r = if self.0.pending() > 0 {
            Ok(true)
        } else {
            self.0.read_ready()
        };
        pause_toggle();
        r
    }
}

type Board<'c> = BoardLoop<Uart<'c>, NoPin, &'c SimClock, EmuImu>;

fn fail(what: &str) -> ! {
    hprintln!("RESULT FAIL {}", what);
    debug::exit(debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}

fn joint_map(config: &Config) -> JointMap {
    let limits = &config.motion.joint_limits;
    let mut b = [JointBinding::new(
        JointId::LeftHipYaw,
        ServoBinding::new(1, Model::Xm430W350),
        JointLimits::new(-1.0, 1.0),
    ); 20];
    for (b, j) in b.iter_mut().zip(JointId::ALL) {
        *b = JointBinding::new(
            j,
            ServoBinding::new(j.index() as u8 + 1, Model::Xm430W350),
            JointLimits::new(limits.min[j], limits.max[j]),
        );
    }
    match JointMap::new(&b) {
        Ok(m) => m,
        Err(_) => fail("joint map rejected"),
    }
}

/// One cycle with its three measured intervals.
#[inline(never)]
fn measured_cycle(board: &mut Board<'_>) -> CycleReport {
    let tick: fn(&mut Controller, &Sensors) -> JointTargets = Controller::tick;
    let tick = black_box(tick);
    marker(); // open A
    let r = board.cycle_with(|c, s| {
        marker(); // close A
        marker(); // open B
        let t = tick(c, s);
        marker(); // close B
        marker(); // open C
        t
    });
    marker(); // close C
    black_box(r)
}

fn run(name: &str, method: ReadMethod) {
    hprintln!("RUN {} cycles={}", name, CYCLES);
    let clock = SimClock::new();
    let config = Config::default();
    let map = joint_map(&config);
    let mut emu = Emulator::new(&clock, map.protocol(), BAUD, false);
    for s in map.servos() {
        emu.add(EmuServo::new(s.id, s.model));
    }
    let mut bus_config = BusConfig::new(map.protocol(), BAUD);
    bus_config.return_delay_us = 500;
    let bus = Bus::new(Uart(emu), NoPin, &clock, bus_config);
    let Ok(controller) = Controller::new(&config) else {
        fail("Controller::new rejected Config::default()");
    };
    let mut board = BoardLoop::new(bus, EmuImu::new(), map, controller, LoopConfig::new(method));
    if board.setup(&SetupConfig::default()).is_err() {
        fail("set-up");
    }
    board
        .controller_mut()
        .set_command(Command::new(0.3, 0.0, 0.0));
    board.set_walking(true);

    let mut walked = false;
    let mut stale_seen = 0u32;
    let mut stale_after = 0u32;
    let mut imu_flagged = 0u32;
    let mut max_bus_us = 0u32;
    let mut clean_bus_us = 0u32;
    for k in 0..CYCLES {
        let next = (clock.now_ns() / PERIOD_NS + 1) * PERIOD_NS;
        clock.advance_ns(next - clock.now_ns());
        let emu = &mut board.bus_mut().port_mut().0;
        match k {
            200 => emu
                .servo_mut(SILENT_SERVO)
                .map_or((), |s| s.present = false),
            220 => emu.servo_mut(SILENT_SERVO).map_or((), |s| s.present = true),
            300 => emu.faults.flip_bit = Some((20, 0x10)),
            301 => emu.faults.flip_bit = None,
            350 => board.imu_mut().fail_next = 20,
            _ => {}
        }
        let r = measured_cycle(&mut board);
        if !r.targets.0.iter().all(|q| q.is_finite()) {
            fail("non-finite target");
        }
        walked |= r.mode == Mode::Walking;
        if r.faults.contains(Faults::JOINT_STALE) {
            if (200..222).contains(&k) {
                stale_seen += 1;
            } else {
                stale_after += 1;
            }
        }
        if r.faults.contains(Faults::IMU_MISSING) {
            imu_flagged += 1;
        }
        max_bus_us = max_bus_us.max(r.bus_us);
        if k == 150 {
            clean_bus_us = r.bus_us;
        }
    }
    if board.shutdown(Shutdown::TorqueOff).is_err() {
        fail("shutdown");
    }
    let emu = &board.bus_mut().port_mut().0;
    let torque_on = (1..=20u8)
        .filter(|&id| emu.servo(id).is_some_and(|s| s.torque_on()))
        .count();
    let c = board.counters();
    hprintln!(
        "CHECK {} walked={} stale_cycles_in_window={} stale_cycles_elsewhere={} imu_missing_cycles={} \
         timeouts={} checksum={} retries={} recovered={} torque_on_after_shutdown={} sim_bus_us_cycle150={} sim_bus_us_max={}",
        name,
        walked,
        stale_seen,
        stale_after,
        imu_flagged,
        c.timeouts,
        c.checksum,
        c.retries,
        c.recovered,
        torque_on,
        clean_bus_us,
        max_bus_us
    );
    if !walked {
        fail("never walked");
    }
    if stale_seen < 20 || stale_after != 0 {
        fail("stale flags not where the silent servo was");
    }
    if imu_flagged < 20 || c.imu_errors != 20 {
        fail("IMU failure not flagged");
    }
    if c.checksum == 0 || c.timeouts < 20 {
        fail("injected faults not counted");
    }
    if torque_on != 0 {
        fail("torque still on after shutdown");
    }
}

#[entry]
fn main() -> ! {
    hprintln!("MARKERS calibration={}", CALIBRATION_PAIRS);
    for _ in 0..CALIBRATION_PAIRS {
        marker();
        marker();
    }
    run("sync", ReadMethod::Sync);
    run("fast-sync", ReadMethod::FastSync);
    hprintln!("RESULT ok");
    debug::exit(debug::EXIT_SUCCESS);
    #[allow(clippy::empty_loop)]
    loop {}
}
