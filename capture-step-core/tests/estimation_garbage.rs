//! State estimation under garbage: whatever the joint angles, the IMU and the tick
//! period, [`StateEstimator::update`] never panics and every output is finite, for
//! both attitude sources (the module's bad-input policy).

use capture_step_core::estimation::{
    AttitudeSource, EstimationConfig, EstimationInput, StateEstimator,
};
use capture_step_core::joints::{JointArray, LEG_JOINTS};
use capture_step_testkit::strategies::{any_imu, wild_f32};
use proptest::prelude::*;

const ALL_VALID: JointArray<bool> = JointArray::splat(true);

proptest! {
    /// (e) Arbitrary garbage never panics and never yields a non-finite output,
    /// for both attitude sources.
    #[test]
    fn garbage_never_panics_or_yields_nan(
        ticks in proptest::collection::vec((proptest::array::uniform12(wild_f32(3.5)), any_imu(), prop_oneof![3 => 0.0f32..0.05, 1 => wild_f32(3.5)]), 1..40),
        raw in any::<bool>(),
    ) {
        let mut cfg = EstimationConfig::default();
        if raw {
            cfg.attitude.source = AttitudeSource::GyroAccelerometerFilter;
        }
        let mut est = StateEstimator::new(&cfg).unwrap();
        for (legs, imu, dt) in ticks {
            let mut q = JointArray::splat(0.0f32);
            for (id, v) in LEG_JOINTS.iter().zip(legs) {
                q[*id] = v;
            }
            let e = est.update(&cfg, &EstimationInput { joint_valid: &ALL_VALID, joint_angles: &q, imu, dt });
            for v in [e.com.x, e.com.vx, e.com.y, e.com.vy, e.trunk_roll, e.trunk_pitch, e.foot_height_difference] {
                prop_assert!(v.is_finite());
            }
        }
    }
}
