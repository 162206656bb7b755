//! # capture-step-core
//!
//! The `no_std`, allocation-free core of the Capture Step Framework (Missura, Bennewitz,
//! Behnke, *Capture Steps: Robust Walking for Humanoid Robots*, IJHR 2020).
//!
//! One call per control cycle, [`Controller::tick`]: measured joint angles and IMU in,
//! joint position targets out. Behind it, the crate mirrors the paper's Fig. 1:
//! - [`estimation`] — Section 5: attitude, forward kinematics and the tilted pose,
//!   support-foot detection, the CoM state;
//! - [`footstep`] — Section 6: the linear inverted pendulum (Eqs. 13–20), the reference
//!   trajectory (Eqs. 21–23), the predictive filter (Eqs. 24–26), balance control
//!   (Eqs. 27–34) and Algorithm 6.1, [`footstep::FootstepController`];
//! - [`motion`] — Section 4: the motion phase (Eq. 6), leg and arm interfaces
//!   (Eqs. 1–5), leg lifting and swing (Eqs. 7–12), halt pose, blending and limits;
//! - [`controller`] — the loop, the modes and the bad-input policy.
//!
//! Below the stages lie the words they share — [`types`], [`faults`], [`telemetry`],
//! [`joints`], [`math`] — and the configuration, [`config`] (each stage's own part in
//! its `config.rs`: [`footstep::FootstepConfig`], [`motion::MotionConfig`],
//! [`estimation::EstimationConfig`]). Every `use` points down: [`config`] imports only
//! the stages' `config.rs` files, no stage imports another, and only the controller
//! imports the stages themselves. Each stage is one call per
//! tick, `update(&mut self, cfg, input) -> output`, with the part of the one
//! [`Config`] the controller owns.
//!
//! Everything is `f32`; every transcendental and square root goes through [`math`]
//! (`libm`, or deterministic `f32` kernels), so the same inputs give bit-identical
//! outputs on a PC and on a Cortex-M.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::indexing_slicing,
        clippy::panic
    )
)]

// Tests may use the standard library under this name (the crate itself never does).
#[cfg(test)]
extern crate std as test_std;

pub mod actuation;
pub mod config;
pub mod config_error;
pub mod controller;
pub mod estimation;
pub mod faults;
pub mod footstep;
pub mod joints;
pub mod math;
pub mod motion;
pub mod telemetry;
pub mod types;

/// The nalgebra this crate's geometry is made of (`Vector3<f32>`, `Rotation3<f32>`):
/// the same version, so a user's vectors and rotations pass straight in.
pub use nalgebra;

pub use config::{Config, ControllerConfig, StepClock};
pub use config_error::{ConfigError, ConfigErrorReason};
pub use controller::{Controller, ExternalEstimate};
pub use faults::Faults;
pub use joints::{JointArray, JointCalibration, JointId, Side};
pub use telemetry::Telemetry;
pub use types::{Command, ImuReading, JointTargets, Mode, Sensors};
