//! Golden trace: 2400 ticks of generated sensor data (standing, starting, walking,
//! a push, stopping, standing) through `Controller::tick`. The output bits hash to the
//! value stored in `tests/golden/tick_trace.fnv64`; debug and release builds must agree
//! (`scripts/test.sh` runs this test in both), and later work compares it across
//! targets. Regenerate deliberately with `UPDATE_GOLDEN=1 cargo test --test golden_trace`.

use capture_step::synthetic::{SyntheticRobot, TiltBump};
use capture_step_core::{Command, Config, Controller, Mode};

const GOLDEN: &str = "tests/golden/tick_trace.fnv64";

struct Fnv64(u64);

impl Fnv64 {
    fn new() -> Self {
        Fnv64(0xcbf2_9ce4_8422_2325)
    }
    fn write_f32(&mut self, v: f32) {
        // Canonicalise NaN (none is expected; the assertion below checks it).
        let bits = if v.is_nan() { 0x7fc0_0000 } else { v.to_bits() };
        for b in bits.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
}

#[test]
fn golden_trace_is_reproduced_bit_for_bit() {
    let mut controller = Controller::new(&Config::default()).unwrap();
    let mut robot = SyntheticRobot::new(0.01, 0x2020);
    robot.bump = Some(TiltBump {
        start: 9.0,
        duration: 0.25,
        roll: 0.05,
        pitch: 0.08,
    });
    let mut hash = Fnv64::new();
    let mut modes = Vec::new();
    let mut exchanges = 0;
    for tick in 0..2400 {
        if tick == 100 {
            controller.set_walking(true);
            controller.set_command(Command::new(0.4, 0.1, 0.2));
        }
        if tick == 1500 {
            controller.set_command(Command::default());
            controller.set_walking(false);
        }
        let sensors = robot.sensors();
        let targets = controller.tick(&sensors);
        for q in targets.0 {
            assert!(q.is_finite());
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
        if modes.last() != Some(&t.mode) {
            modes.push(t.mode);
        }
        exchanges += t.support_exchanged as u32;
        robot.actuate(&targets);
    }
    // The trace exercises what it claims to.
    assert_eq!(
        modes,
        vec![
            Mode::Halt,
            Mode::Starting,
            Mode::Walking,
            Mode::Stopping,
            Mode::Halt
        ],
        "{modes:?}"
    );
    assert!(exchanges > 20, "{exchanges} support exchanges");

    let value = format!("{:016x}", hash.0);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(GOLDEN);
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::write(&path, format!("{value}\n")).unwrap();
    }
    let stored = std::fs::read_to_string(&path)
        .expect("golden hash file missing (UPDATE_GOLDEN=1 writes it)");
    assert_eq!(
        stored.trim(),
        value,
        "the tick trace changed: if deliberate, regenerate it (see the module docs)"
    );
}
