//! The MPU6050 driver against embedded-hal-mock I2C transactions taken from the
//! data sheet (host-only: the mock needs `std`; the driver itself is `no_std`).

use embedded_hal_mock::eh1::delay::NoopDelay;
use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};

use capture_step_hal::imu::mpu6050::*;
use capture_step_hal::imu::*;

const A: u8 = 0x68;

#[test]
fn setup_and_scaled_read() {
    let t = [
        T::write_read(A, vec![0x75], vec![0x68]),
        T::write(A, vec![0x6B, 0x80]),
        T::write(A, vec![0x6B, 0x01]),
        T::write(A, vec![0x19, 4]),
        T::write(A, vec![0x1A, 3]),
        T::write(A, vec![0x1B, 2 << 3]), // ±1000 °/s
        T::write(A, vec![0x1C, 1 << 3]), // ±4 g
        // ax = +1 g (8192), ay = -0.5 g (-4096), az = 0; temperature raw -521 →
        // 35.0 °C; gx = 32.8 LSB·10 = 10 °/s (328), gy = -1000 °/s (-32800), gz 0.
        T::write_read(
            A,
            vec![0x3B],
            vec![
                0x20, 0x00, 0xF0, 0x00, 0x00, 0x00, 0xFD, 0xF7, 0x01, 0x48, 0x7F, 0xE0, 0x00, 0x00,
            ],
        ),
    ];
    let mut imu = Mpu6050::new(Mock::new(&t), A);
    imu.setup(&mut NoopDelay::new(), Mpu6050Config::default())
        .unwrap();
    let s = imu.read().unwrap();
    assert!((s.accel[0] - 9.80665).abs() < 1e-5);
    assert!((s.accel[1] + 4.903325).abs() < 1e-5);
    assert_eq!(s.accel[2], 0.0);
    assert!((s.temperature - (-521.0 / 340.0 + 36.53)).abs() < 1e-5);
    let d = core::f32::consts::PI / 180.0;
    assert!((s.gyro[0] - 10.0 * d).abs() < 1e-6);
    // 0x7FE0 = 32736 LSB at 32.8 LSB/(°/s) = 998.05 °/s.
    assert!((s.gyro[1] - 32736.0 / 32.8 * d).abs() < 1e-4);
    imu.release().done();
}

#[test]
fn scaling_tables() {
    assert_eq!(
        [
            GyroRange::Dps250,
            GyroRange::Dps500,
            GyroRange::Dps1000,
            GyroRange::Dps2000
        ]
        .map(GyroRange::lsb_per_dps),
        [131.0, 65.5, 32.8, 16.4]
    );
    assert_eq!(
        [
            AccelRange::G2,
            AccelRange::G4,
            AccelRange::G8,
            AccelRange::G16
        ]
        .map(AccelRange::lsb_per_g),
        [16384.0, 8192.0, 4096.0, 2048.0]
    );
    // ±2 g, ±250 °/s: full scale reads as 2 g and 250 °/s.
    let cfg = Mpu6050Config {
        gyro: GyroRange::Dps250,
        accel: AccelRange::G2,
        dlpf: 0,
        sample_rate_div: 0,
    };
    let mut raw = [0u8; 14];
    raw[4..6].copy_from_slice(&(-32768i16).to_be_bytes());
    raw[12..14].copy_from_slice(&32750i16.to_be_bytes());
    let s = convert(&raw, &cfg);
    assert!((s.accel[2] + 2.0 * 9.80665).abs() < 1e-4);
    assert!((s.gyro[2] - 32750.0 / 131.0 * core::f32::consts::PI / 180.0).abs() < 1e-5);
    assert!((s.temperature - 36.53).abs() < 1e-6);
}

#[test]
fn wrong_chip_and_bad_filter() {
    let t = [T::write_read(A, vec![0x75], vec![0x70])];
    let mut imu = Mpu6050::new(Mock::new(&t), A);
    assert_eq!(
        imu.setup(&mut NoopDelay::new(), Mpu6050Config::default()),
        Err(ImuError::WrongChip(0x70))
    );
    let bad = Mpu6050Config {
        dlpf: 7,
        ..Mpu6050Config::default()
    };
    assert_eq!(
        imu.setup(&mut NoopDelay::new(), bad),
        Err(ImuError::InvalidConfig)
    );
    imu.release().done();
}
