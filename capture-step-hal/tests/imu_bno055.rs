//! The BNO055 driver against embedded-hal-mock I2C transactions taken from the
//! data sheet (host-only: the mock needs `std`; the driver itself is `no_std`).

use embedded_hal_mock::eh1::delay::NoopDelay;
use embedded_hal_mock::eh1::i2c::{Mock, Transaction as T};

use capture_step_hal::imu::bno055::*;
use capture_step_hal::imu::*;

const A: u8 = 0x28;
const PAGE: [u8; 2] = [0x07, 0x00];

/// The set-up transactions from the data sheet's register map.
fn setup_transactions() -> Vec<T> {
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
