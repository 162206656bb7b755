//! # capture-step-sim
//!
//! The worlds the capture-step controller is tested in. Today: a MuJoCo humanoid
//! (NimbRo-OP2 class, `robots/nimbro-op2-class/`) driven by
//! [`capture_step_core::Controller::tick`] through simulated servos and sensors.
//!
//! - [`robot`]: a robot is a folder with an MJCF model, a joint map and a controller
//!   configuration; [`robot::Robot::load`] checks all three and names the file and the
//!   field of any error.
//! - [`sensors`]: quantised encoders, a noisy, biased IMU and the loop latency; the
//!   controller's `Sensors` is built in one function.
//! - [`sim`]: the loop (physics at 1 ms, a tick every 10 ms) and [`sim::run_walk`].
//! - [`log`]: the per-tick CSV log (telemetry + ground truth).
//! - `video` (feature `video`): an MP4/GIF of a run from MuJoCo's offscreen renderer.
//!
//! MuJoCo comes from the PyPI wheel: run `capture-step-sim/setup-mujoco.sh` once (see
//! the crate's README).
#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

pub mod error;
pub mod log;
pub mod robot;
pub mod sensors;
pub mod sim;
#[cfg(feature = "video")]
pub mod video;

pub use error::SimError;
pub use robot::Robot;
pub use sim::{Scenario, WalkResult, WalkSummary, run_walk};
