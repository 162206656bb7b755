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

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec;

    use embedded_hal_mock::eh1::delay::NoopDelay;
    use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};

    use super::*;

    const A: u8 = 0x28;
    const PAGE: [u8; 2] = [0x07, 0x00];

    /// The set-up transactions from the data sheet's register map.
    fn setup_transactions() -> std::vec::Vec<T> {
        vec![
            T::write(A, PAGE.to_vec()),
            T::write(A, PAGE.to_vec()),
            T::write_read(A, vec![0x00], vec![0xA0]), // CHIP_ID
            T::write(A, PAGE.to_vec()),
            T::write(A, vec![0x3F, 0x20]), // SYS_TRIGGER: RST_SYS
            T::write(A, PAGE.to_vec()),
            T::write(A, vec![0x3E, 0x00]), // PWR_MODE normal
            T::write(A, vec![0x3F, 0x00]), // SYS_TRIGGER: internal oscillator
            T::write(A, vec![0x3B, 0x80]), // UNIT_SEL
            T::write(A, PAGE.to_vec()),
            T::write(A, vec![0x3D, 0x0C]), // OPR_MODE NDOF
        ]
    }

    #[test]
    fn setup_then_fused_attitude_in_si_units() {
        let mut t = setup_transactions();
        // Quaternion: w = 2^14 (1.0), x = -2^13 (-0.5), y = 0, z = 2^12 (0.25).
        t.push(T::write(A, PAGE.to_vec()));
        t.push(T::write_read(
            A,
            vec![0x20],
            vec![0x00, 0x40, 0x00, 0xE0, 0x00, 0x00, 0x00, 0x10],
        ));
        // Euler: heading 90° (1440), roll -45° (-720), pitch 10° (160).
        t.push(T::write(A, PAGE.to_vec()));
        t.push(T::write_read(
            A,
            vec![0x1A],
            vec![0xA0, 0x05, 0x30, 0xFD, 0xA0, 0x00],
        ));
        // Gyro: x 180 °/s (2880 LSB).
        t.push(T::write(A, PAGE.to_vec()));
        t.push(T::write_read(A, vec![0x14], vec![0x40, 0x0B, 0, 0, 0, 0]));
        // Calibration status 0b11_10_01_00.
        t.push(T::write(A, PAGE.to_vec()));
        t.push(T::write_read(A, vec![0x35], vec![0xE4]));
        let mut imu = Bno055::new(Mock::new(&t), Bno055Address::Alternative);
        imu.setup(&mut NoopDelay::new()).unwrap();
        let q = imu.quaternion().unwrap();
        assert_eq!((q.w, q.x, q.y, q.z), (1.0, -0.5, 0.0, 0.25));
        let e = imu.euler().unwrap();
        let d = core::f32::consts::PI / 180.0;
        assert!((e.yaw - 90.0 * d).abs() < 1e-6);
        assert!((e.roll + 45.0 * d).abs() < 1e-6);
        assert!((e.pitch - 10.0 * d).abs() < 1e-6);
        let g = imu.gyro().unwrap();
        assert!((g[0] - core::f32::consts::PI).abs() < 1e-5);
        assert_eq!(imu.calibration().unwrap(), [3, 2, 1, 0]);
        imu.release().unwrap().done();
    }

    #[test]
    fn wrong_chip_id_is_reported() {
        let t = [
            T::write(0x29, PAGE.to_vec()),
            T::write(0x29, PAGE.to_vec()),
            T::write_read(0x29, vec![0x00], vec![0x68]),
        ];
        let mut imu = Bno055::new(Mock::new(&t), Bno055Address::Default);
        assert_eq!(
            imu.setup(&mut NoopDelay::new()),
            Err(ImuError::WrongChip(0x68))
        );
        imu.release().unwrap().done();
    }

    #[test]
    fn no_attitude_before_setup() {
        // The crate selects page 0, then refuses: CONFIG mode has no fusion output.
        let t = [T::write(0x29, PAGE.to_vec())];
        let mut imu = Bno055::new(Mock::new(&t), Bno055Address::Default);
        assert_eq!(imu.quaternion(), Err(ImuError::InvalidMode));
        imu.release().unwrap().done();
    }
}
