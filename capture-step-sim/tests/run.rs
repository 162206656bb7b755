//! The robot stands, and a seed fixes a run bit for bit.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::log::write_csv;
use capture_step_sim::sim::{Scenario, run_robot};
use capture_step_sim::{Robot, run_walk};

#[test]
fn the_robot_stands_five_seconds_in_the_halt_pose() {
    let result = run_walk(common::robot_dir(), &Scenario::stand(5.0), 3).expect("runs");
    assert!(!result.summary.fell, "{:?}", result.summary);
    assert_eq!(result.log.len(), 500);
    let last = result.log.last().expect("a tick");
    assert!(last.truth.tilt < 0.15, "tilt {}", last.truth.tilt);
    // The controller saw the robot upright and never went to Fallen.
    assert!(result.log.iter().all(|r| r.telemetry.faults.is_empty()));
}

#[test]
fn the_same_seed_gives_bit_identical_logs() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let scenario = Scenario {
        duration: 3.0,
        ..Scenario::walk([0.2, 0.0, 0.0], 3.0)
    };
    let dir = tempfile::tempdir().expect("temporary folder");
    let mut files = Vec::new();
    for (i, seed) in [7u64, 7, 8].into_iter().enumerate() {
        let result = run_robot(&robot, &scenario, seed, |_, _| Ok(())).expect("runs");
        let path = dir.path().join(format!("run{i}.csv"));
        write_csv(&path, &result.log).expect("writes");
        files.push(std::fs::read(&path).expect("reads"));
    }
    assert!(files[0].len() > 10_000);
    assert!(files[0] == files[1], "two runs with seed 7 differ");
    assert!(
        files[0] != files[2],
        "seeds 7 and 8 gave the same log: the noise is not seeded"
    );
}

/// Runs `command` closed loop for 20 s with seeds 1..=5 and returns the seeds that did
/// not fall, with their achieved forward speed.
fn survivors(command: [f32; 3]) -> Vec<(u64, f64)> {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let scenario = Scenario::walk(command, 20.0);
    (1..=5u64)
        .filter_map(|seed| {
            let result = run_robot(&robot, &scenario, seed, |_, _| Ok(())).expect("runs");
            (!result.summary.fell).then_some((seed, result.summary.achieved.vx))
        })
        .collect()
}

// The model is only marginally stable (README, "What does not work yet"): whether a run
// falls depends on the sensor noise, so these tests count seeds instead of trusting one.
// Measured with the shipped config (the tuned open-loop CPG and the ankle feedback, README
// "Ankle feedback and the shipped config"): 5 of 5 in place, 5 of 5 at 0.3 forward — but
// at 0.3 forward the robot steps in place (vx −0.015 to 0.006 m/s): it does not walk
// forward yet. Before the ankle feedback: 4 of 5 and 4 of 5, creeping forward at
// 0.04–0.07 m/s (the CoM-offset bias, the same in place).

#[test]
fn closed_loop_stepping_in_place_survives_twenty_seconds_for_most_seeds() {
    let alive = survivors([0.0, 0.0, 0.0]);
    assert!(
        alive.len() >= 4,
        "only seeds {alive:?} of 1..=5 did not fall"
    );
    assert!(alive.iter().all(|(_, vx)| vx.abs() < 0.05), "{alive:?}");
}

#[test]
fn closed_loop_at_a_forward_command_survives_twenty_seconds_for_most_seeds() {
    let alive = survivors([0.3, 0.0, 0.0]);
    assert!(
        alive.len() >= 4,
        "only seeds {alive:?} of 1..=5 did not fall"
    );
    // It does not walk forward yet (above), and it must not run away backward.
    assert!(alive.iter().all(|(_, vx)| *vx > -0.05), "{alive:?}");
}
