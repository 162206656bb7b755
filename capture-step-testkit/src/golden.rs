//! The golden trace: 2400 ticks of generated sensor data — standing, starting, walking at
//! V̌ = (0.4, 0.1, 0.2), a tilt push at t = 9 s, stopping at t = 15 s, standing — through
//! `Controller::tick`, hashed (FNV-1a, 64 bit) over the bits of every joint target and of
//! the telemetry that matters. The stored value is `tests/golden/tick_trace.fnv64`.

use crate::synthetic::{SyntheticRobot, TiltBump};
use capture_step_core::{Command, Config, ConfigError, Controller, JointTargets, Mode, Sensors};

/// Ticks of the trace.
pub const TICKS: u32 = 2400;
/// Tick at which walking is requested.
pub const WALK_TICK: u32 = 100;
/// Tick at which the command returns to zero and walking is no longer requested.
pub const STOP_TICK: u32 = 1500;
/// The modes the trace passes through, in order.
pub const EXPECTED_MODES: [Mode; 5] = [
    Mode::Halt,
    Mode::Starting,
    Mode::Walking,
    Mode::Stopping,
    Mode::Halt,
];

/// FNV-1a, 64 bit, over the little-endian bits of `f32` values (NaN canonicalised).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fnv64(pub u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Fnv64(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv64 {
    /// Feeds one value.
    pub fn write_f32(&mut self, v: f32) {
        let bits = if v.is_nan() { 0x7fc0_0000 } else { v.to_bits() };
        for b in bits.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// What the trace produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// The hash of every output.
    pub hash: u64,
    /// Support exchanges seen by state estimation.
    pub exchanges: u32,
    /// True if the modes passed through exactly [`EXPECTED_MODES`].
    pub modes_as_expected: bool,
    /// True if every joint target was finite.
    pub all_finite: bool,
}

/// Runs the golden trace with the default configuration. `tick` performs one control
/// cycle (normally `|c, s| c.tick(s)`; the firmware brackets it with markers);
/// `on_mode_change(tick, mode)` is told the mode after each tick that changed it.
pub fn run(
    mut tick: impl FnMut(&mut Controller, &Sensors) -> JointTargets,
    mut on_mode_change: impl FnMut(u32, Mode),
) -> Result<Outcome, ConfigError> {
    let mut controller = Controller::new(&Config::default())?;
    let mut robot = SyntheticRobot::new(0.01, 0x2020);
    robot.bump = Some(TiltBump {
        start: 9.0,
        duration: 0.25,
        roll: 0.05,
        pitch: 0.08,
    });
    let mut hash = Fnv64::default();
    let mut modes_seen = 0usize;
    let mut modes_as_expected = true;
    let mut last_mode = None;
    let mut exchanges = 0;
    let mut all_finite = true;
    for i in 0..TICKS {
        if i == WALK_TICK {
            controller.set_walking(true);
            controller.set_command(Command::new(0.4, 0.1, 0.2));
        }
        if i == STOP_TICK {
            controller.set_command(Command::default());
            controller.set_walking(false);
        }
        let sensors = robot.sensors();
        let targets = tick(&mut controller, &sensors);
        for q in targets.0 {
            all_finite &= q.is_finite();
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
            on_mode_change(i, t.mode);
            modes_as_expected &= EXPECTED_MODES.get(modes_seen) == Some(&t.mode);
            modes_seen += 1;
            last_mode = Some(t.mode);
        }
        exchanges += t.support_exchanged as u32;
        robot.actuate(&targets);
    }
    modes_as_expected &= modes_seen == EXPECTED_MODES.len();
    Ok(Outcome {
        hash: hash.0,
        exchanges,
        modes_as_expected,
        all_finite,
    })
}
