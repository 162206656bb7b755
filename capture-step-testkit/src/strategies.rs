//! The proptest strategies of the workspace's property tests, one copy each (feature
//! `proptest`): garbage floats and IMU readings as a broken sensor, a bus error or a
//! bad computation upstream could deliver them.

extern crate std;

use std::vec;

use capture_step_core::types::ImuReading;
use proptest::prelude::*;

/// A float as garbage comes: mostly uniform in (−`typical`, `typical`), otherwise NaN,
/// ±∞, ±10³⁰, ±`f32::MAX`, 0, the smallest normal, or any bit pattern at all.
pub fn wild_f32(typical: f32) -> impl Strategy<Value = f32> {
    prop_oneof![
        5 => -typical..typical,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(1.0e30f32),
        1 => Just(-1.0e30f32),
        1 => Just(f32::MAX),
        1 => Just(f32::MIN),
        1 => Just(0.0f32),
        1 => Just(f32::MIN_POSITIVE),
        1 => any::<f32>(),
    ]
}

/// Any IMU reading, garbage included: a reported attitude of [`wild_f32`] angles (rad),
/// raw gyro (rad/s) and accelerometer (m/s², mostly within ±30) data, or none.
pub fn any_imu() -> impl Strategy<Value = ImuReading> {
    prop_oneof![
        (wild_f32(3.5), wild_f32(3.5))
            .prop_map(|(roll, pitch)| ImuReading::Attitude { roll, pitch }),
        (
            proptest::array::uniform3(wild_f32(3.5)),
            proptest::array::uniform3(prop_oneof![3 => -30.0f32..30.0, 1 => wild_f32(3.5)])
        )
            .prop_map(|(gyro, accel)| ImuReading::Raw { gyro, accel }),
        Just(ImuReading::Missing),
    ]
}
