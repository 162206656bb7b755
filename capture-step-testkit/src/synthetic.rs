//! A synthetic, kinematic robot: sensor data generated from the controller's own
//! targets, for regression traces, benchmarks and bad-input tests. No physics.
//!
//! `no_std`, so that the host tests and the Cortex-M firmware run the same code.
//!
//! - joint angles: last tick's targets, as a perfectly tracking servo would report them
//!   one cycle later, quantised to a 4096-count encoder (MX-106);
//! - IMU: roll and pitch with deterministic noise (±0.2°), plus an optional "push" — a
//!   smooth tilt bump — so the balance controller reacts;
//! - dt: the nominal control period.
//!
//! It exercises every block of [`capture_step_core::Controller::tick`] with
//! realistic-looking data; it proves nothing about balance (that is the pendulum world's
//! and the simulator's job).

use capture_step_core::types::ImuReading;
use capture_step_core::{JointArray, Sensors};

/// Encoder resolution of the reference robot's servos, counts per revolution.
pub const ENCODER_COUNTS: f32 = 4096.0;

/// A tilt bump: roll/pitch amplitude (rad) and duration (s), starting at `start` (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TiltBump {
    /// Start time, s.
    pub start: f32,
    /// Duration, s.
    pub duration: f32,
    /// Peak roll, rad.
    pub roll: f32,
    /// Peak pitch, rad.
    pub pitch: f32,
}

/// The synthetic robot's state.
#[derive(Clone, Debug)]
pub struct SyntheticRobot {
    /// Control period, s.
    pub dt: f32,
    /// Joint angles it will report next, rad.
    pub measured: JointArray<f32>,
    /// Time, s.
    pub time: f32,
    /// An optional push.
    pub bump: Option<TiltBump>,
    rng: u32,
}

impl SyntheticRobot {
    /// A robot standing with all joints at zero.
    pub fn new(dt: f32, seed: u32) -> Self {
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

    /// The sensors of this cycle.
    pub fn sensors(&mut self) -> Sensors {
        let noise = 0.2f32.to_radians();
        let (mut roll, mut pitch) = (noise * self.noise(), noise * self.noise());
        if let Some(b) = self.bump {
            let s = (self.time - b.start) / b.duration;
            if (0.0..1.0).contains(&s) {
                // A raised-cosine bump, computed with the crate's deterministic kernels.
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
            joint_valid: JointArray::splat(true),
        }
    }

    /// Takes the controller's targets: they are reported, quantised, next cycle.
    pub fn actuate(&mut self, targets: &JointArray<f32>) {
        let step = 2.0 * capture_step_core::math::PI / ENCODER_COUNTS;
        for (m, t) in self.measured.0.iter_mut().zip(targets.0.iter()) {
            *m = libm::roundf(*t / step) * step;
        }
        self.time += self.dt;
    }
}
