//! The core's ankle feedback (`[motion.ankle_feedback]`) on the MuJoCo NimbRo-OP2-class
//! robot: with it the shipped open-loop gait steps in place and at 0.5 backward; with its
//! gains set to zero (the paper's open-loop CPG, nothing else changed) the same gait falls
//! within seconds (README, "Ankle feedback and the shipped config"; on the gait searched
//! with sideways commands, shipped since 2026-12-25, it falls at 13.5 s in place and 5.0 s
//! backward, and survives 0.5 forward and turning, "A gait searched with sideways
//! commands"). Open-loop runs do not depend on the sensor noise's seed except through the
//! support detection, so one seed each.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::run_walk;
use capture_step_sim::sim::Scenario;

fn without_ankle_feedback() -> tempfile::TempDir {
    common::edited_robot(|name, text| {
        if name != "config.toml" {
            return text;
        }
        let edited = text
            .replace("proportional_gain = 0.5", "proportional_gain = 0.0")
            .replace("derivative_gain = 0.1", "derivative_gain = 0.0");
        assert_ne!(edited, text, "the shipped config has the ankle feedback on");
        edited
    })
}

fn open_loop(command: [f32; 3], duration: f64) -> Scenario {
    let mut scenario = Scenario::walk(command, duration);
    scenario.closed_loop = false;
    scenario
}

#[test]
fn the_open_loop_gait_steps_with_the_ankle_feedback_and_falls_without() {
    let off = without_ankle_feedback();
    for command in [[0.0, 0.0, 0.0], [-0.5, 0.0, 0.0]] {
        let scenario = open_loop(command, 15.0);
        let with = run_walk(common::robot_dir(), &scenario, 3).expect("runs");
        assert!(!with.summary.fell, "{command:?} with: {:?}", with.summary);
        assert!(with.summary.step_frequency_hz > 2.0, "{:?}", with.summary);
        let without = run_walk(off.path(), &scenario, 3).expect("runs");
        assert!(
            without.summary.fell,
            "{command:?} without: {:?}",
            without.summary
        );
    }
}
