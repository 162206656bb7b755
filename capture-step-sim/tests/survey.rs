//! `survey`: seeds × commands in parallel give the same results on 1 and 2 threads.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::Robot;
use capture_step_sim::survey::{parse_commands, parse_seeds, survey, table, thread_pool};

#[test]
fn a_survey_is_the_same_on_one_and_two_threads() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let commands = [[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]];
    let seeds = [1, 2, 3];
    let one = survey(
        &robot,
        &commands,
        &seeds,
        5.5,
        true,
        &thread_pool(1).expect("pool"),
        false,
    )
    .expect("runs");
    let two = survey(
        &robot,
        &commands,
        &seeds,
        5.5,
        true,
        &thread_pool(2).expect("pool"),
        false,
    )
    .expect("runs");
    assert_eq!(one, two);
    assert_eq!(
        serde_json::to_string(&one).expect("json"),
        serde_json::to_string(&two).expect("json")
    );
    // Commands outer, seeds inner; every run walked (exchanges counted, footsteps compared).
    assert_eq!(one.runs.len(), 6);
    assert_eq!(
        (one.runs[4].command, one.runs[4].seed),
        ([0.3, 0.0, 0.0], 2)
    );
    assert!(
        one.runs.iter().all(|r| r.step_frequency_hz > 1.0),
        "{:?}",
        one.runs
    );
    assert!(one.runs.iter().all(|r| r.footstep_error.steps > 0));
    // Closed loop, every run compares its ZMP offset with the true CoP.
    assert!(one.runs.iter().all(|r| {
        let z = &r.zmp_realisation;
        z.samples > 100
            && [z.x.slope, z.x.correlation, z.y.slope, z.y.correlation]
                .iter()
                .all(|v| v.is_finite() && *v != 0.0)
    }));
    assert_eq!(one.summary.len(), 2);
    assert!(one.summary.iter().all(|s| s.runs == 3));
    let t = table(&one);
    assert!(t.contains("| 0.3, 0, 0 | closed |"), "{t}");
}

#[test]
fn seed_and_command_lists_parse_and_errors_name_the_entry() {
    assert_eq!(parse_seeds("1..4,9").expect("parses"), [1, 2, 3, 4, 9]);
    assert_eq!(parse_seeds("3").expect("parses"), [3]);
    for bad in ["", "a..3", "5..2", "1,x"] {
        assert!(parse_seeds(bad).is_err(), "`{bad}`");
    }
    assert_eq!(
        parse_commands("0,0,0; 0.3,0,-0.1").expect("parses"),
        [[0.0, 0.0, 0.0], [0.3, 0.0, -0.1]]
    );
    let e = parse_commands("0,0,0;0,2,0").expect_err("out of range");
    assert!(e.contains("entry 2") && e.contains("vy"), "{e}");
    let e = parse_commands("0,0").expect_err("two numbers");
    assert!(e.contains("entry 1") && e.contains("VX,VY,VYAW"), "{e}");
}
