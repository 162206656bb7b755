//! The golden walk-and-push trace of `tests/golden_trace.rs`, run on an emulated
//! Cortex-M4F (QEMU `mps2-an386`), with tick boundaries marked for instruction counting.
//!
//! - The scenario is the host test's, by construction: both run
//!   `capture_step_testkit::golden::run` (the synthetic robot of `capture-step-testkit`,
//!   walking at (0.4, 0.1, 0.2) from tick 100, a tilt push at t = 9 s, stop at tick 1500,
//!   2400 ticks at dt = 0.01 s). The FNV-1a-64 hash of the outputs is printed; it must
//!   equal `tests/golden/tick_trace.fnv64`.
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

use capture_step_core::{Controller, JointTargets, Mode, Sensors};
use capture_step_testkit::golden;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use panic_semihosting as _;

/// Empty marker pairs run before the trace (the plugin's first intervals).
const CALIBRATION_PAIRS: u32 = 4;
/// Ticks of the trace.
const TICKS: u32 = golden::TICKS;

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

    let outcome = golden::run(measured_tick, |tick, mode| {
        hprintln!("MODE {} {}", tick, mode_name(mode));
    });
    let Ok(outcome) = outcome else {
        fail("Controller::new rejected Config::default()");
    };
    let golden::Outcome {
        hash,
        exchanges,
        modes_as_expected,
        all_finite,
    } = outcome;

    hprintln!("HASH {:016x}", hash);
    hprintln!("EXCHANGES {}", exchanges);
    if !all_finite {
        fail("non-finite joint target");
    }
    if !modes_as_expected {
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
