//! The core's actuator model (`[actuation]`, gravity compensation) on the MuJoCo robot:
//! with the reference robot's halt pose (feet flat, no lean) the compliant MX-106
//! servos sag and the robot falls backwards; with the compensation it stands, and its
//! joints reach the commanded angles far more closely.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_core::JointId;
use capture_step_sim::run_walk;
use capture_step_sim::sim::Scenario;

/// The shipped robot with the reference halt pose (foot pitch 0, leg pitch 0, CoM
/// offset 0) and, if `compensate`, the actuator model on.
fn reference_pose_robot(compensate: bool) -> tempfile::TempDir {
    common::edited_robot(|name, text| {
        if name != "config.toml" {
            return text;
        }
        let mut text = text
            .replace("com_offset_x = -0.0354", "com_offset_x = 0.0")
            .replace("foot_pitch = -0.041248742", "foot_pitch = 0.0")
            .replace("leg_pitch = 0.0049830554", "leg_pitch = 0.0");
        assert!(text.contains("foot_pitch = 0.0\n") && text.contains("leg_pitch = 0.0\n"));
        if compensate {
            text.push_str("\n[actuation]\ngravity_compensation = true\ntilt_feedback = 1.0\n");
        }
        text
    })
}

#[test]
fn the_reference_halt_pose_stands_only_with_gravity_compensation() {
    let without = reference_pose_robot(false);
    let result = run_walk(without.path(), &Scenario::stand(10.0), 1).expect("runs");
    assert!(
        result.summary.fell,
        "the sagging robot was expected to fall: {:?}",
        result.summary
    );

    // The commanded halt pose (no compensation in these targets), and how far the
    // sagging knee is from it 0.5 s in.
    let row = &result.log[50];
    let knee = JointId::LeftKnee;
    let commanded = f64::from(row.targets[knee]);
    let sag = row.truth.joints[knee as usize] - commanded;

    let with = reference_pose_robot(true);
    let result = run_walk(with.path(), &Scenario::stand(10.0), 1).expect("runs");
    assert!(!result.summary.fell, "{:?}", result.summary);
    let last = result.log.last().expect("a tick");
    assert!(last.truth.tilt < 0.08, "tilt {} rad", last.truth.tilt);
    // The knee holds the commanded bend: its goal lies beyond it by the predicted
    // sag, the joint itself close to it.
    let row = &result.log[50];
    let held = row.truth.joints[knee as usize] - commanded;
    assert!(sag > 0.04, "uncompensated knee sag {sag} rad");
    assert!(
        held.abs() < 0.3 * sag,
        "compensated knee error {held} rad (sag {sag})"
    );
    assert!(
        f64::from(row.targets[knee]) < commanded - 0.03,
        "goal {} commanded {commanded}",
        row.targets[knee]
    );
}
