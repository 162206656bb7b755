//! capture-step-hal: Dynamixel servos and an I2C IMU for the capture-step controller.
//!
//! `no_std`, no allocation, no `unsafe`. Everything talks to hardware only through the
//! traits every Rust HAL implements: `embedded_io::{Read, Write, ReadReady}` for the
//! servo UART, `embedded_hal::digital::OutputPin` for a direction pin and
//! `embedded_hal::i2c::I2c` for the IMU.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod board_loop;
pub mod dynamixel;
pub mod imu;
pub mod joint_map;
pub mod time;

#[cfg(feature = "emulator")]
pub mod emulator;
