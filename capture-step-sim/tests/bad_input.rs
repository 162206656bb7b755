//! Malformed robot folders give a clear error naming the file (and the field), never a
//! panic.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::{Robot, SimError};

fn load_error(edit: impl Fn(&str, String) -> String) -> (SimError, String) {
    let dir = common::edited_robot(edit);
    let err = Robot::load(dir.path()).expect_err("the edited robot must not load");
    let text = err.to_string();
    (err, text)
}

#[test]
fn a_joint_map_naming_a_missing_mjcf_joint_names_the_file_and_the_field() {
    let (err, text) = load_error(|name, t| {
        if name == "joints.toml" {
            t.replace("mjcf = \"left_knee\"", "mjcf = \"left_knee_typo\"")
        } else {
            t
        }
    });
    assert!(matches!(err, SimError::Field { .. }), "{err:?}");
    assert!(text.contains("joints.toml"), "{text}");
    assert!(text.contains("joints.left_knee.mjcf"), "{text}");
    assert!(text.contains("left_knee_typo"), "{text}");
}

#[test]
fn a_joint_map_without_a_joint_names_it() {
    let (_, text) = load_error(|name, t| {
        if name == "joints.toml" {
            t.lines()
                .filter(|l| !l.starts_with("head_pitch"))
                .collect::<Vec<_>>()
                .join("\n")
        } else {
            t
        }
    });
    assert!(
        text.contains("joints.toml") && text.contains("joints.head_pitch"),
        "{text}"
    );
}

#[test]
fn a_bad_sign_or_an_unknown_joint_is_rejected() {
    let (_, text) = load_error(|name, t| {
        if name == "joints.toml" {
            t.replace(
                "mjcf = \"right_elbow\", sign = 1",
                "mjcf = \"right_elbow\", sign = 2",
            )
        } else {
            t
        }
    });
    assert!(text.contains("joints.right_elbow.sign"), "{text}");
    let (_, text) = load_error(|name, t| {
        if name == "joints.toml" {
            t.replace("head_yaw =", "neck_yaw =")
        } else {
            t
        }
    });
    assert!(text.contains("joints.neck_yaw"), "{text}");
}

#[test]
fn a_malformed_joint_map_gives_the_parser_message_with_the_file() {
    let (err, text) = load_error(|name, t| {
        if name == "joints.toml" {
            t.replace("[joints]", "[joints")
        } else {
            t
        }
    });
    assert!(matches!(err, SimError::Toml { .. }), "{err:?}");
    assert!(text.contains("joints.toml"), "{text}");
}

#[test]
fn a_malformed_mjcf_names_the_file() {
    let (err, text) = load_error(|name, t| {
        if name == "robot.xml" {
            t.replace("</worldbody>", "")
        } else {
            t
        }
    });
    assert!(matches!(err, SimError::Model { .. }), "{err:?}");
    assert!(text.contains("robot.xml"), "{text}");
}

#[test]
fn a_missing_mjcf_names_the_file() {
    let (err, text) = load_error(|name, t| {
        if name == "joints.toml" {
            t.replace("mjcf = \"robot.xml\"", "mjcf = \"nowhere.xml\"")
        } else {
            t
        }
    });
    assert!(matches!(err, SimError::Io { .. }), "{err:?}");
    assert!(text.contains("nowhere.xml"), "{text}");
}

#[test]
fn an_invalid_or_unknown_config_parameter_names_the_file_and_the_field() {
    let (err, text) = load_error(|name, t| {
        if name == "config.toml" {
            t.replace("latency = 0.025", "latency = -1.0")
        } else {
            t
        }
    });
    assert!(matches!(err, SimError::Config { .. }), "{err:?}");
    assert!(
        text.contains("config.toml") && text.contains("footstep.latency"),
        "{text}"
    );
    let (_, text) = load_error(|name, t| {
        if name == "config.toml" {
            t.replace("latency = 0.025", "latency = 0.025\nlatensy = 0.03")
        } else {
            t
        }
    });
    assert!(
        text.contains("config.toml") && text.contains("footstep.latensy"),
        "{text}"
    );
    let (_, text) = load_error(|name, t| {
        if name == "config.toml" {
            t.replace("latency = 0.025", "latency = \"fast\"")
        } else {
            t
        }
    });
    assert!(
        text.contains("config.toml") && text.contains("latency"),
        "{text}"
    );
}

#[test]
fn an_imu_the_controller_does_not_expect_is_rejected() {
    let (_, text) = load_error(|name, t| {
        if name == "joints.toml" {
            t.replace("imu = \"raw\"", "imu = \"attitude\"")
        } else {
            t
        }
    });
    assert!(text.contains("estimation.attitude.source"), "{text}");
}
