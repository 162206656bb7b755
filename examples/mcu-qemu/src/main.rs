//! The golden walk-and-push trace of `tests/golden_trace.rs`, run on an emulated
//! Cortex-M4F (QEMU `mps2-an386`), with tick boundaries marked for instruction counting.
//!
//! - The scenario is the host test's, bit for bit: the synthetic robot of
//!   `src/synthetic.rs` (seed `0x2020`, ±0.2° IMU noise, a raised-cosine tilt bump of
//!   0.05 rad roll / 0.08 rad pitch over 0.25 s from t = 9 s, joint angles fed back
//!   quantised to 2π/4096), walking requested at tick 100 with command (0.4, 0.1, 0.2),
//!   stopped at tick 1500 (t = 15 s), 2400 ticks at dt = 0.01 s. The FNV-1a-64 hash of the
//!   outputs is printed; it must equal `tests/golden/tick_trace.fnv64`.
//! - Every `Controller::tick` is bracketed by two `SEV` instructions (a hint the compiler
//!   never emits and QEMU treats as a no-op). The TCG plugin in `plugin/` counts the
//!   instructions executed between consecutive pairs of `SEV`s. Before the trace, a few
//!   empty pairs measure the marker overhead.
//! - Output, over semihosting: `MARKERS calibration=<pairs> ticks=<n>` first,
//!   `MODE <tick> <mode>` at each mode change (the mode after that tick), then
//!   `HASH <hex>`, `EXCHANGES <n>` and `RESULT ok|FAIL ...`; the exit status is 0 only if
//!   the trace checks pass (the hash comparison is the script's job, so a mismatch still
//!   prints everything).

#![no_std]
#![no_main]

use core::hint::black_box;
use core::sync::atomic::{Ordering, compiler_fence};

use capture_step_core::estimation::ImuReading;
use capture_step_core::{Command, Config, Controller, JointArray, JointTargets, Mode, Sensors};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use panic_semihosting as _;

/// Empty marker pairs run before the trace (the plugin's first intervals).
const CALIBRATION_PAIRS: u32 = 4;
/// Ticks of the trace.
const TICKS: u32 = 2400;

/// Tick-boundary marker: one `SEV`, fenced so the compiler keeps memory accesses on
/// their side of it.
#[inline(always)]
fn marker() {
    compiler_fence(Ordering::SeqCst);
    cortex_m::asm::sev();
    compiler_fence(Ordering::SeqCst);
}

/// One tick between two markers. Not inlined, so nothing of the caller's work (sensor
/// generation, hashing) can be scheduled inside the measured interval; `tick` is called
/// through an opaque function pointer, so it is never inlined here either and the
/// interval holds the whole call (prologue and epilogue included) at every opt-level.
#[inline(never)]
fn measured_tick(controller: &mut Controller, sensors: &Sensors) -> JointTargets {
    let tick: fn(&mut Controller, &Sensors) -> JointTargets = Controller::tick;
    let tick = black_box(tick);
    let sensors = black_box(sensors);
    marker();
    let targets = tick(controller, sensors);
    marker();
    black_box(targets)
}

/// An empty measured interval (the overhead to subtract).
#[inline(never)]
fn empty_interval() {
    marker();
    marker();
}

/// FNV-1a, 64 bit, over little-endian `f32` bits (NaN canonicalised), as the host test.
struct Fnv64(u64);

impl Fnv64 {
    fn new() -> Self {
        Fnv64(0xcbf2_9ce4_8422_2325)
    }
    fn write_f32(&mut self, v: f32) {
        let bits = if v.is_nan() { 0x7fc0_0000 } else { v.to_bits() };
        for b in bits.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// A port of `capture_step::synthetic::SyntheticRobot` (that crate needs `std`): the same
/// arithmetic in the same order.
struct SyntheticRobot {
    dt: f32,
    measured: JointArray<f32>,
    time: f32,
    bump: Option<TiltBump>,
    rng: u32,
}

#[derive(Clone, Copy)]
struct TiltBump {
    start: f32,
    duration: f32,
    roll: f32,
    pitch: f32,
}

const ENCODER_COUNTS: f32 = 4096.0;

impl SyntheticRobot {
    fn new(dt: f32, seed: u32) -> Self {
        SyntheticRobot {
            dt,
            measured: JointArray::splat(0.0),
            time: 0.0,
            bump: None,
            rng: seed | 1,
        }
    }

    fn noise(&mut self) -> f32 {
        // xorshift32 → [−1, 1)
        self.rng ^= self.rng << 13;
        self.rng ^= self.rng >> 17;
        self.rng ^= self.rng << 5;
        (self.rng >> 8) as f32 / (1u32 << 23) as f32 - 1.0
    }

    fn sensors(&mut self) -> Sensors {
        let noise = 0.2f32.to_radians();
        let (mut roll, mut pitch) = (noise * self.noise(), noise * self.noise());
        if let Some(b) = self.bump {
            let s = (self.time - b.start) / b.duration;
            if (0.0..1.0).contains(&s) {
                let w =
                    0.5 - 0.5 * capture_step_core::math::cos(2.0 * capture_step_core::math::PI * s);
                roll += b.roll * w;
                pitch += b.pitch * w;
            }
        }
        Sensors {
            joint_angles: self.measured,
            imu: ImuReading::Attitude { roll, pitch },
            dt: self.dt,
        }
    }

    fn actuate(&mut self, targets: &JointArray<f32>) {
        let step = 2.0 * capture_step_core::math::PI / ENCODER_COUNTS;
        for (m, t) in self.measured.0.iter_mut().zip(targets.0.iter()) {
            *m = libm::roundf(*t / step) * step;
        }
        self.time += self.dt;
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Halt => "Halt",
        Mode::Starting => "Starting",
        Mode::Walking => "Walking",
        Mode::Stopping => "Stopping",
        Mode::Fallen => "Fallen",
    }
}

fn fail(what: &str) -> ! {
    hprintln!("RESULT FAIL {}", what);
    debug::exit(debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}

#[entry]
fn main() -> ! {
    hprintln!("MARKERS calibration={} ticks={}", CALIBRATION_PAIRS, TICKS);
    for _ in 0..CALIBRATION_PAIRS {
        empty_interval();
    }

    let Ok(mut controller) = Controller::new(&Config::default()) else {
        fail("Controller::new rejected Config::default()");
    };
    let mut robot = SyntheticRobot::new(0.01, 0x2020);
    robot.bump = Some(TiltBump {
        start: 9.0,
        duration: 0.25,
        roll: 0.05,
        pitch: 0.08,
    });
    let mut hash = Fnv64::new();
    let expected_modes = [
        Mode::Halt,
        Mode::Starting,
        Mode::Walking,
        Mode::Stopping,
        Mode::Halt,
    ];
    let mut modes_seen = 0usize;
    let mut modes_ok = true;
    let mut last_mode: Option<Mode> = None;
    let mut exchanges = 0u32;
    let mut finite = true;

    for tick in 0..TICKS {
        if tick == 100 {
            controller.set_walking(true);
            controller.set_command(Command::new(0.4, 0.1, 0.2));
        }
        if tick == 1500 {
            controller.set_command(Command::default());
            controller.set_walking(false);
        }
        let sensors = robot.sensors();
        let targets = measured_tick(&mut controller, &sensors);
        for q in targets.0 {
            finite &= q.is_finite();
            hash.write_f32(q);
        }
        let t = controller.telemetry();
        for v in [
            t.amplitude.x,
            t.amplitude.y,
            t.amplitude.yaw,
            t.step_time,
            t.zmp.x,
            t.zmp.y,
            t.com_filtered.x,
            t.com_filtered.vy,
            t.phase,
        ] {
            hash.write_f32(v);
        }
        if last_mode != Some(t.mode) {
            hprintln!("MODE {} {}", tick, mode_name(t.mode));
            modes_ok &= expected_modes.get(modes_seen) == Some(&t.mode);
            modes_seen += 1;
            last_mode = Some(t.mode);
        }
        exchanges += t.support_exchanged as u32;
        robot.actuate(&targets);
    }

    hprintln!("HASH {:016x}", hash.0);
    hprintln!("EXCHANGES {}", exchanges);
    if !finite {
        fail("non-finite joint target");
    }
    if !modes_ok || modes_seen != expected_modes.len() {
        fail("mode sequence differs from Halt, Starting, Walking, Stopping, Halt");
    }
    if exchanges <= 20 {
        fail("too few support exchanges");
    }
    hprintln!("RESULT ok");
    debug::exit(debug::EXIT_SUCCESS);
    #[allow(clippy::empty_loop)]
    loop {}
}
