#![doc = include_str!("../README.md")]
//!
//! ## This package
//!
//! This root package re-exports the library crates and owns the workspace's examples,
//! benchmarks and integration tests:
//! - [`core`] — `capture-step-core`, the `no_std` controller;
//! - [`pendulum_world`] — an exact linear-inverted-pendulum biped (host only) to test the
//!   footstep controller against, with pushes, an open-loop baseline and the
//!   capturability bound (`capture_step_sim::pendulum`, re-exported; built without
//!   the sim crate's MuJoCo feature, so this package needs no MuJoCo);
//! - [`synthetic`] and [`golden`] — (from `capture-step-testkit`, `no_std`) a kinematic
//!   robot that turns the controller's targets into sensor data, and the golden trace.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub use capture_step_core as core;

pub use capture_step_sim::pendulum as pendulum_world;
pub use capture_step_testkit::{golden, synthetic};
