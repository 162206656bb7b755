//! The Bosch BNO055 (9-axis with on-chip fusion), through the `bno055` crate.
//!
//! `bno055` 0.4 is `no_std`, on embedded-hal 1.0, and covers the chip; this module adds
//! the set-up this project needs (explicit units, NDOF fusion) and SI units. Data
//! sheet BST-BNO055-DS000: chip ID 0xA0 at 0x00; UNIT_SEL 0x3B; OPR_MODE 0x3D (NDOF =
//! 0x0C); Euler angles at 0x1A (heading, roll, pitch; 16 LSB per degree); quaternion at
//! 0x20 (w, x, y, z; 2^14 LSB per unit); gyro at 0x14 (16 LSB per °/s).

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::{I2c, SevenBitAddress};

use super::{Euler, ImuError, Quaternion};

/// The UNIT_SEL register (page 0).
pub const UNIT_SEL: u8 = 0x3B;
/// UNIT_SEL value written at set-up: m/s², °/s, degrees, °C, Android orientation
/// (the reset value, the one the `bno055` crate's scaling assumes).
pub const UNIT_SEL_VALUE: u8 = 0x80;

/// The two I2C addresses of the chip (data sheet §4.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Bno055Address {
    /// 0x29: COM3 high.
    Default,
    /// 0x28: COM3 low (most breakout boards).
    Alternative,
}

impl Bno055Address {
    /// The 7-bit address.
    pub const fn address(self) -> u8 {
        match self {
            Self::Default => 0x29,
            Self::Alternative => 0x28,
        }
    }
}

fn map<E>(e: bno055::Error<E>) -> ImuError<E> {
    match e {
        bno055::Error::I2c(e) => ImuError::I2c(e),
        bno055::Error::InvalidChipId(id) => ImuError::WrongChip(id),
        bno055::Error::InvalidMode => ImuError::InvalidMode,
        bno055::Error::AccConfig(_) => ImuError::InvalidConfig,
    }
}

/// A BNO055 in NDOF fusion mode.
pub struct Bno055<I> {
    dev: Option<bno055::Bno055<I>>,
    address: Bno055Address,
}

impl<I, E> Bno055<I>
where
    I: I2c<SevenBitAddress, Error = E>,
{
    /// A driver on `i2c` at `address`; nothing is sent before [`Self::setup`].
    pub fn new(i2c: I, address: Bno055Address) -> Self {
        Self {
            dev: Some(Self::wrap(i2c, address)),
            address,
        }
    }

    fn wrap(i2c: I, address: Bno055Address) -> bno055::Bno055<I> {
        let dev = bno055::Bno055::new(i2c);
        match address {
            Bno055Address::Default => dev,
            Bno055Address::Alternative => dev.with_alternative_address(),
        }
    }

    fn dev(&mut self) -> Result<&mut bno055::Bno055<I>, ImuError<E>> {
        self.dev.as_mut().ok_or(ImuError::InvalidMode)
    }

    /// Set-up: check the chip ID, reset (650 ms), normal power, units (m/s², °/s,
    /// degrees, °C), then NDOF fusion mode.
    pub fn setup(&mut self, delay: &mut impl DelayNs) -> Result<(), ImuError<E>> {
        self.dev()?.init(delay).map_err(map)?;
        // The crate has no unit setter: write UNIT_SEL on the bare bus (still page 0,
        // still in CONFIG mode after init), then hand the bus back.
        let dev = self.dev.take().ok_or(ImuError::InvalidMode)?;
        let mut i2c = dev.destroy();
        let written = i2c.write(self.address.address(), &[UNIT_SEL, UNIT_SEL_VALUE]);
        self.dev = Some(Self::wrap(i2c, self.address));
        written.map_err(ImuError::I2c)?;
        self.dev()?
            .set_mode(bno055::BNO055OperationMode::NDOF, delay)
            .map_err(map)
    }

    /// The fused attitude as a unit quaternion.
    pub fn quaternion(&mut self) -> Result<Quaternion, ImuError<E>> {
        let q = self.dev()?.quaternion().map_err(map)?;
        Ok(Quaternion {
            w: q.s,
            x: q.v.x,
            y: q.v.y,
            z: q.v.z,
        })
    }

    /// The fused attitude as Euler angles, in rad.
    pub fn euler(&mut self) -> Result<Euler, ImuError<E>> {
        let e = self.dev()?.euler_angles().map_err(map)?;
        let rad = core::f32::consts::PI / 180.0;
        Ok(Euler {
            roll: e.a * rad,
            pitch: e.b * rad,
            yaw: e.c * rad,
        })
    }

    /// Angular rate about x, y, z, in rad/s.
    pub fn gyro(&mut self) -> Result<[f32; 3], ImuError<E>> {
        let g = self.dev()?.gyro_data().map_err(map)?;
        let rad = core::f32::consts::PI / 180.0;
        Ok([g.x * rad, g.y * rad, g.z * rad])
    }

    /// Calibration status of system, gyro, accelerometer and magnetometer (0–3 each).
    pub fn calibration(&mut self) -> Result<[u8; 4], ImuError<E>> {
        let c = self.dev()?.get_calibration_status().map_err(map)?;
        Ok([c.sys, c.gyr, c.acc, c.mag])
    }

    /// Gives the bus back.
    pub fn release(self) -> Option<I> {
        self.dev.map(bno055::Bno055::destroy)
    }
}
