//! Command schedules: parsing errors name the segment and the field; a schedule starts,
//! walks and stops the robot, and the per-segment results cover it.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_core::Mode;
use capture_step_sim::schedule::{Request, Schedule, segment_results};
use capture_step_sim::sim::{Scenario, run_schedule};
use capture_step_sim::{Robot, SimError};

fn parse_error(text: &str) -> String {
    match Schedule::parse(text) {
        Ok(s) => panic!("`{text}` parsed as {s:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_schedule_parses_into_segments() {
    let s = Schedule::parse("1:0,0,0; 5:0.3,0,0 ;12:0,-0.3,0;19:0,0,0.3;26:stop").expect("parses");
    assert_eq!(s.segments.len(), 5);
    assert_eq!(s.segments[0].start, 1.0);
    assert_eq!(s.segments[2].request, Request::Walk([0.0, -0.3, 0.0]));
    assert_eq!(s.segments[4].request, Request::Stop);
    assert_eq!(s.first_command(), [0.0; 3]);
    // Before the first segment nothing is requested; a segment holds until the next.
    assert_eq!(s.request_at_step(999, 0.001), None);
    assert_eq!(
        s.request_at_step(1000, 0.001),
        Some(Request::Walk([0.0; 3]))
    );
    assert_eq!(s.request_at_step(30_000, 0.001), Some(Request::Stop));
}

#[test]
fn schedule_errors_name_the_segment_and_the_field() {
    let cases = [
        ("1:0,0,0;x:0.3,0,0", "segment 2", "start"),
        ("1:0,zero,0", "segment 1", "vy"),
        ("1:0,0,2", "segment 1", "vyaw"),
        ("1:1.5,0,0", "segment 1", "vx"),
        ("1:0,0", "segment 1", "VX,VY,VYAW"),
        ("1 0,0,0", "segment 1", "START:"),
        ("5:0,0,0;2:stop", "segment 2", "later than"),
        ("-1:0,0,0", "segment 1", "start"),
        ("", "no segment", ""),
    ];
    for (text, segment, field) in cases {
        let e = parse_error(text);
        assert!(
            e.contains(segment) && e.contains(field),
            "`{text}`: `{e}` does not name {segment} and {field}"
        );
    }
}

#[test]
fn schedule_file_errors_name_the_file_and_the_field() {
    let dir = tempfile::tempdir().expect("temporary folder");
    let cases = [
        ("[[segment]]\nstart = 1.0\n", "segment[0].command"),
        (
            "[[segment]]\nstart = 1.0\ncommand = [0.0, 0.0, 0.0]\n[[segment]]\nstart = 2.0\ncommand = [0.0, 3.0, 0.0]\n",
            "segment[1].command",
        ),
        (
            "[[segment]]\nstart = 1.0\ncommand = [0.0, 0.0, 0.0]\nstop = true\n",
            "segment[0].stop",
        ),
        ("[[segment]]\nstart = 1.0\nspeed = 3\n", "speed"),
        ("[[segment]]\nstart = \"soon\"\nstop = true\n", "start"),
    ];
    for (i, (text, field)) in cases.into_iter().enumerate() {
        let path = dir.path().join(format!("schedule{i}.toml"));
        std::fs::write(&path, text).expect("writes");
        let e = Schedule::load(&path)
            .expect_err("must be rejected")
            .to_string();
        assert!(
            e.contains(&path.display().to_string()) && e.contains(field),
            "{text:?}: `{e}` does not name the file and `{field}`"
        );
    }
    let missing = Schedule::load(&dir.path().join("none.toml")).expect_err("no file");
    assert!(matches!(missing, SimError::Io { .. }), "{missing}");
    let good = dir.path().join("good.toml");
    std::fs::write(
        &good,
        "[[segment]]\nstart = 1.0\ncommand = [0.2, 0.0, 0.0]\n[[segment]]\nstart = 3.0\nstop = true\n",
    )
    .expect("writes");
    assert_eq!(
        Schedule::load(&good).expect("loads"),
        Schedule::parse("1:0.2,0,0;3:stop").expect("parses")
    );
}

#[test]
fn a_plain_walk_and_its_one_segment_schedule_give_identical_logs() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let scenario = Scenario::walk([0.2, 0.0, 0.0], 2.5);
    let plain =
        capture_step_sim::sim::run_robot(&robot, &scenario, 4, |_, _| Ok(())).expect("runs");
    let schedule = Schedule::parse("1:0.2,0,0").expect("parses");
    let scheduled =
        run_schedule(&robot, &scenario, Some(&schedule), 4, |_, _| Ok(())).expect("runs");
    assert_eq!(plain.log, scheduled.log);
}

#[test]
fn the_robot_starts_steps_and_stops_on_a_schedule() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let schedule = Schedule::parse("0.5:0,0,0;4:stop").expect("parses");
    let mut scenario = Scenario::walk(schedule.first_command(), 7.0);
    scenario.stand_time = schedule.first_start();
    // Seed 3 steps in place without falling (measured: walking from 1.5 s, stopping at
    // 4.45 s, halt pose from 5.46 s).
    let result = run_schedule(&robot, &scenario, Some(&schedule), 3, |_, _| Ok(())).expect("runs");
    assert!(!result.summary.fell, "{:?}", result.summary);
    let mode_at = |t: f64| {
        result
            .log
            .iter()
            .find(|r| r.time >= t)
            .map(|r| r.telemetry.mode)
    };
    assert_eq!(mode_at(0.2), Some(Mode::Halt));
    assert_eq!(mode_at(3.0), Some(Mode::Walking));
    assert_eq!(mode_at(6.9), Some(Mode::Halt));
    let segments = segment_results(&schedule, &result.log, 1.0, result.summary.fell_at_s);
    assert_eq!(segments.len(), 2);
    assert!(segments.iter().all(|s| s.reached && !s.fell));
    assert!(segments[0].step_frequency_hz > 1.5, "{:?}", segments[0]);
    // After the stop the robot stands: no exchanges at the end of the stop segment.
    assert!(segments[1].stop && segments[1].command.is_none());
    assert!(segments[1].step_frequency_hz < segments[0].step_frequency_hz);
}
