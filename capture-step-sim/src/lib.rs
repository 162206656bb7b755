//! # capture-step-sim
//!
//! The worlds the capture-step controller is tested in:
//!
//! - [`pendulum`]: an exact linear-inverted-pendulum biped (no MuJoCo needed; the root
//!   package `capture-step` re-exports it as `capture_step::pendulum_world`);
//! - with the default feature `mujoco`: a MuJoCo humanoid (NimbRo-OP2 class,
//!   `robots/nimbro-op2-class/`) driven by [`capture_step_core::Controller::tick`]
//!   through simulated servos and sensors.
//!
//! The MuJoCo world's modules:
//! - [`robot`]: a robot is a folder with an MJCF model, a joint map and a controller
//!   configuration; [`robot::Robot::load`] checks all three and names the file and the
//!   field of any error.
//! - [`faults`]: fault injection (noise scale, latency, IMU bias, a weak servo, a servo
//!   dropout, encoder glitches; issue 11).
//! - [`sensors`]: quantised encoders, a noisy, biased IMU and the loop latency; the
//!   controller's `Sensors` is built in one function.
//! - [`sim`]: the loop (physics at 1 ms, a tick every 10 ms) and [`sim::run_walk`].
//! - [`schedule`]: command schedules (start, walk, turn, stop) and per-segment results.
//! - [`analysis`]: commanded vs realised footsteps from a log.
//! - [`plot`]: SVG plots of a run (top view, time traces, Fig. 5-style CoM).
//! - [`push`]: force pulses at the trunk's CoM, the impulse sweep and random push
//!   statistics (issue 11).
//! - [`survey`]: seeds × commands on all cores (rayon), deterministic per seed.
//! - [`tune`]: CMA-ES over gait parameters against falls and velocity error.
//! - [`log`]: the per-tick CSV log (telemetry + ground truth).
//! - `video` (feature `video`): an MP4/GIF of a run from MuJoCo's offscreen renderer.
//!
//! MuJoCo comes from the PyPI wheel: run `capture-step-sim/setup-mujoco.sh` once (see
//! the crate's README).
#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

pub mod level_scan;
pub mod pendulum;

#[cfg(feature = "mujoco")]
pub mod analysis;
#[cfg(feature = "mujoco")]
pub mod error;
#[cfg(feature = "mujoco")]
pub mod faults;
#[cfg(feature = "mujoco")]
pub mod log;
#[cfg(feature = "mujoco")]
pub mod mapped_joint;
#[cfg(feature = "mujoco")]
pub mod plot;
#[cfg(feature = "mujoco")]
pub mod pulse;
#[cfg(feature = "mujoco")]
pub mod push;
#[cfg(feature = "mujoco")]
pub mod robot;
#[cfg(feature = "mujoco")]
pub mod schedule;
#[cfg(feature = "mujoco")]
pub mod sensors;
#[cfg(feature = "mujoco")]
pub mod sim;
#[cfg(feature = "mujoco")]
pub mod survey;
#[cfg(feature = "mujoco")]
pub mod tune;
#[cfg(feature = "video")]
pub mod video;

#[cfg(feature = "mujoco")]
pub use error::SimError;
#[cfg(feature = "mujoco")]
pub use robot::Robot;
#[cfg(feature = "mujoco")]
pub use sim::{Scenario, WalkResult, WalkSummary, run_walk};
