//! IMUs over `embedded_hal::i2c::I2c`: the BNO055 with its fused attitude (through the
//! `bno055` crate) and the raw 6-axis MPU-6050 (register level, here).

pub mod bno055;
pub mod mpu6050;

/// Standard gravity, in m/s².
pub const STANDARD_GRAVITY: f32 = 9.806_65;

/// Everything that can go wrong talking to an IMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ImuError<E> {
    /// The I2C bus reported an error.
    I2c(E),
    /// The chip-ID / WHO_AM_I register held this instead of the expected value.
    WrongChip(u8),
    /// The chip is not in a mode that gives this reading (call the set-up first).
    InvalidMode,
    /// The driver rejected a setting.
    InvalidConfig,
}

/// A unit quaternion of attitude (sensor frame relative to the world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Quaternion {
    /// Scalar part.
    pub w: f32,
    /// x of the vector part.
    pub x: f32,
    /// y of the vector part.
    pub y: f32,
    /// z of the vector part.
    pub z: f32,
}

/// Euler angles, in rad.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Euler {
    /// Roll, in rad.
    pub roll: f32,
    /// Pitch, in rad.
    pub pitch: f32,
    /// Yaw (heading), in rad.
    pub yaw: f32,
}

/// One raw 6-axis sample in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ImuSample {
    /// Specific force along x, y, z, in m/s².
    pub accel: [f32; 3],
    /// Angular rate about x, y, z, in rad/s.
    pub gyro: [f32; 3],
    /// Die temperature, in °C.
    pub temperature: f32,
}
