//! capture-step-hal: Dynamixel servos and an I2C IMU for the capture-step controller.
#![no_std]
#![forbid(unsafe_code)]
