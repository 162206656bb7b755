//! The InvenSense MPU-6050 (raw 6-axis), register level.
//!
//! No released MPU-6050 crate fits: `mpu6050` 0.1 is on embedded-hal 0.2, and
//! `mpu6050-dmp` 0.6 (embedded-hal 1.0) is built around the DMP firmware upload; the
//! raw set-up and scaling are a dozen registers. Register map RM-MPU-6000A-00 rev 4.2:
//! SMPLRT_DIV 0x19, CONFIG 0x1A, GYRO_CONFIG 0x1B, ACCEL_CONFIG 0x1C, ACCEL_XOUT_H 0x3B
//! (accel, temperature, gyro: 14 bytes, big-endian), PWR_MGMT_1 0x6B, WHO_AM_I 0x75 =
//! 0x68. Temperature in °C = raw / 340 + 36.53.

use embedded_hal::delay::DelayNs;
use embedded_hal::i2c::{I2c, SevenBitAddress};

use super::{ImuError, ImuSample, STANDARD_GRAVITY};

/// Register addresses.
pub mod reg {
    /// Sample Rate Divider.
    pub const SMPLRT_DIV: u8 = 0x19;
    /// Configuration (DLPF_CFG in bits 2:0).
    pub const CONFIG: u8 = 0x1A;
    /// Gyroscope Configuration (FS_SEL in bits 4:3).
    pub const GYRO_CONFIG: u8 = 0x1B;
    /// Accelerometer Configuration (AFS_SEL in bits 4:3).
    pub const ACCEL_CONFIG: u8 = 0x1C;
    /// First of the 14 data bytes.
    pub const ACCEL_XOUT_H: u8 = 0x3B;
    /// Power Management 1.
    pub const PWR_MGMT_1: u8 = 0x6B;
    /// Who Am I.
    pub const WHO_AM_I: u8 = 0x75;
}

/// WHO_AM_I of the MPU-6050.
pub const WHO_AM_I_VALUE: u8 = 0x68;
/// PWR_MGMT_1: DEVICE_RESET.
pub const DEVICE_RESET: u8 = 0x80;
/// PWR_MGMT_1: awake, clock from the PLL with the X gyro as reference (CLKSEL = 1).
pub const CLOCK_PLL_X: u8 = 0x01;
/// Time to wait after a device reset, in ms.
pub const RESET_DELAY_MS: u32 = 100;

/// Gyroscope full-scale range (FS_SEL).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum GyroRange {
    /// ±250 °/s, 131 LSB per °/s.
    Dps250 = 0,
    /// ±500 °/s, 65.5 LSB per °/s.
    Dps500 = 1,
    /// ±1000 °/s, 32.8 LSB per °/s.
    Dps1000 = 2,
    /// ±2000 °/s, 16.4 LSB per °/s.
    Dps2000 = 3,
}

impl GyroRange {
    /// Sensitivity in LSB per °/s (data sheet table 6.1).
    pub const fn lsb_per_dps(self) -> f32 {
        match self {
            Self::Dps250 => 131.0,
            Self::Dps500 => 65.5,
            Self::Dps1000 => 32.8,
            Self::Dps2000 => 16.4,
        }
    }
}

/// Accelerometer full-scale range (AFS_SEL).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum AccelRange {
    /// ±2 g, 16384 LSB per g.
    G2 = 0,
    /// ±4 g, 8192 LSB per g.
    G4 = 1,
    /// ±8 g, 4096 LSB per g.
    G8 = 2,
    /// ±16 g, 2048 LSB per g.
    G16 = 3,
}

impl AccelRange {
    /// Sensitivity in LSB per g (data sheet table 6.2).
    pub const fn lsb_per_g(self) -> f32 {
        match self {
            Self::G2 => 16384.0,
            Self::G4 => 8192.0,
            Self::G8 => 4096.0,
            Self::G16 => 2048.0,
        }
    }
}

/// Set-up of an MPU-6050.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Mpu6050Config {
    /// Gyroscope range.
    pub gyro: GyroRange,
    /// Accelerometer range.
    pub accel: AccelRange,
    /// DLPF_CFG, 0–6 (3: 44 Hz accel / 42 Hz gyro bandwidth, 1 kHz gyro output rate).
    pub dlpf: u8,
    /// SMPLRT_DIV: sample rate = gyro output rate / (1 + value).
    pub sample_rate_div: u8,
}

impl Default for Mpu6050Config {
    /// ±1000 °/s, ±4 g, DLPF 3, 1 kHz / (1 + 4) = 200 Hz.
    fn default() -> Self {
        Self {
            gyro: GyroRange::Dps1000,
            accel: AccelRange::G4,
            dlpf: 3,
            sample_rate_div: 4,
        }
    }
}

/// An MPU-6050.
pub struct Mpu6050<I> {
    i2c: I,
    address: u8,
    config: Mpu6050Config,
}

impl<I, E> Mpu6050<I>
where
    I: I2c<SevenBitAddress, Error = E>,
{
    /// A driver at `address` (0x68 with AD0 low, 0x69 with AD0 high); nothing is sent
    /// before [`Self::setup`].
    pub fn new(i2c: I, address: u8) -> Self {
        Self {
            i2c,
            address,
            config: Mpu6050Config::default(),
        }
    }

    fn write(&mut self, register: u8, value: u8) -> Result<(), ImuError<E>> {
        self.i2c
            .write(self.address, &[register, value])
            .map_err(ImuError::I2c)
    }

    /// Set-up: check WHO_AM_I, reset (100 ms), wake with the PLL clock, then sample
    /// rate, filter and ranges.
    pub fn setup(
        &mut self,
        delay: &mut impl DelayNs,
        config: Mpu6050Config,
    ) -> Result<(), ImuError<E>> {
        if config.dlpf > 6 {
            return Err(ImuError::InvalidConfig);
        }
        let mut id = [0u8];
        self.i2c
            .write_read(self.address, &[reg::WHO_AM_I], &mut id)
            .map_err(ImuError::I2c)?;
        if id[0] != WHO_AM_I_VALUE {
            return Err(ImuError::WrongChip(id[0]));
        }
        self.write(reg::PWR_MGMT_1, DEVICE_RESET)?;
        delay.delay_ms(RESET_DELAY_MS);
        self.write(reg::PWR_MGMT_1, CLOCK_PLL_X)?;
        self.write(reg::SMPLRT_DIV, config.sample_rate_div)?;
        self.write(reg::CONFIG, config.dlpf)?;
        self.write(reg::GYRO_CONFIG, (config.gyro as u8) << 3)?;
        self.write(reg::ACCEL_CONFIG, (config.accel as u8) << 3)?;
        self.config = config;
        Ok(())
    }

    /// One burst read of accelerometer, temperature and gyroscope, in SI units.
    pub fn read(&mut self) -> Result<ImuSample, ImuError<E>> {
        let mut raw = [0u8; 14];
        self.i2c
            .write_read(self.address, &[reg::ACCEL_XOUT_H], &mut raw)
            .map_err(ImuError::I2c)?;
        Ok(convert(&raw, &self.config))
    }

    /// Gives the bus back.
    pub fn release(self) -> I {
        self.i2c
    }
}

/// Converts the 14 data bytes (ACCEL_XOUT_H … GYRO_ZOUT_L) with the ranges of `config`.
pub fn convert(raw: &[u8; 14], config: &Mpu6050Config) -> ImuSample {
    let word = |i: usize| i16::from_be_bytes([raw[2 * i], raw[2 * i + 1]]) as f32;
    let a = STANDARD_GRAVITY / config.accel.lsb_per_g();
    let g = core::f32::consts::PI / 180.0 / config.gyro.lsb_per_dps();
    ImuSample {
        accel: [word(0) * a, word(1) * a, word(2) * a],
        temperature: word(3) / 340.0 + 36.53,
        gyro: [word(4) * g, word(5) * g, word(6) * g],
    }
}
