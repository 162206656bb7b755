//! # capture-step-testkit
//!
//! `no_std` test fixtures shared by the host tests, the benchmarks and the Cortex-M4F
//! firmware (`examples/mcu-qemu`), so that all of them run bit for bit the same scenario:
//! - [`synthetic`] — a kinematic robot that turns the controller's targets into sensor
//!   data (no physics);
//! - [`golden`] — the golden walk-and-push trace and the FNV-1a-64 hash of its outputs;
//! - [`poses`] — robot poses built in `f64` independently of the core (analytic leg IK,
//!   generic chain FK, a robot placed in the world): the second derivation the core's
//!   forward kinematics and state estimation are tested against;
//! - `strategies` (feature `proptest`, host only) — the proptest strategies of the
//!   workspace's property tests, one copy each.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod golden;
pub mod poses;
#[cfg(feature = "proptest")]
pub mod strategies;
pub mod synthetic;
