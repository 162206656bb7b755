//! The shipped model loads, maps all 20 generic joints and adds up.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_core::JointId;
use capture_step_sim::Robot;

#[test]
fn the_model_loads_with_the_twenty_mapped_joints() {
    let robot = Robot::load(common::robot_dir()).expect("the shipped robot loads");
    assert_eq!(robot.name, "nimbro-op2-class");
    assert_eq!(robot.joints.len(), 20);
    for (joint, id) in robot.joints.iter().zip(JointId::ALL) {
        assert_eq!(joint.id, id);
        assert!(
            !joint.actuators.is_empty(),
            "{} has no actuator",
            joint.mjcf_name
        );
        assert_eq!((joint.sign, joint.offset), (1.0, 0.0));
    }
    // Every loaded leg joint but the hip yaw is driven by two servos.
    for side in ["left", "right"] {
        for (name, servos) in [
            ("hip_yaw", 1),
            ("hip_roll", 2),
            ("hip_pitch", 2),
            ("knee", 2),
            ("ankle_pitch", 2),
            ("ankle_roll", 2),
        ] {
            let full = format!("{side}_{name}");
            let joint = robot
                .joints
                .iter()
                .find(|j| j.mjcf_name == full)
                .expect("mapped");
            assert_eq!(joint.actuators.len(), servos, "{full}");
        }
    }
    let model = &robot.model;
    // 12 leg joints (10 of them doubled) + 6 arm + 2 head servos.
    assert_eq!(model.nu(), 30);
    let total: f64 = model.body_mass().iter().sum();
    assert!((total - 17.5).abs() < 1e-9, "total mass {total} kg");
    assert!((model.ffi().opt.timestep - 0.001).abs() < 1e-12);
}

#[test]
fn the_controller_config_matches_the_model() {
    let robot = Robot::load(common::robot_dir()).expect("the shipped robot loads");
    let e = &robot.config.estimation;
    assert!((e.thigh_length - 0.335_59).abs() < 1e-6);
    assert!((e.shank_length - 0.335_59).abs() < 1e-6);
    assert!((e.hip_width - 0.16).abs() < 1e-6);
    assert!((e.foot_height - 0.055).abs() < 1e-6);
    // The predictive filter compensates the simulated loop latency.
    let latency = robot.sensors.latency() as f32;
    assert!((robot.config.footstep.latency - latency).abs() < 1e-6);
    assert!(latency >= 0.02);
}
