//! The true centre of pressure the simulator logs (`true_cop_x/y`, `TruthState::
//! cop_in_support`) against physics, and the ZMP feed-forward
//! (`motion.ankle_feedback.zmp_gain`) against the closed form of a compliant ankle.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::analysis::zmp_realisation;
use capture_step_sim::robot::Robot;
use capture_step_sim::sim::{Scenario, run_robot};

/// A robot at rest presses on the ground exactly under its centre of mass: the CoP the
/// contacts give must be the CoM's ground projection. Measured: 0.03 mm at most.
#[test]
fn a_standing_robot_presses_on_the_ground_under_its_centre_of_mass() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let result = run_robot(&robot, &Scenario::stand(4.0), 3, |_, _| Ok(())).expect("runs");
    let settled: Vec<_> = result.log.iter().filter(|r| r.time > 2.0).collect();
    assert!(settled.len() > 100);
    let mut worst: f64 = 0.0;
    for row in &settled {
        let com = row.truth.com_in_support;
        let cop = row.truth.cop_in_support.expect("the feet carry the robot");
        assert!(cop[0].is_finite() && cop[1].is_finite(), "t {}", row.time);
        let (dx, dy) = (cop[0] - com[0], cop[1] - com[2]);
        worst = worst.max(dx.abs()).max(dy.abs());
        assert!(
            dx.abs() < 0.001 && dy.abs() < 0.001,
            "t {}: CoP {cop:?}, CoM {com:?}",
            row.time
        );
    }
    println!("largest CoP − CoM projection: {:.2} mm", worst * 1e3);
    // Not a trivial zero: the CoM stands ahead of the sole centre (README, the halt pose)
    // and half-way between the feet, which are 0.16 m apart.
    let last = settled.last().expect("a row");
    let cop = last.truth.cop_in_support.expect("loaded");
    assert!(cop[0] > 0.02, "{last:?}");
    assert!(cop[1].abs() > 0.05, "{last:?}");
}

/// With the feed-forward k (rad/m), a flat foot's angle moves by k·Z; the two MX-106 of an
/// ankle axis (kp 44.8 N·m/rad each, `robot.xml`) turn that into a torque, which moves the
/// CoP by k·Z·K / (m·g) under the whole robot. So the slope of the true CoP on Z must rise
/// by k·K / (m·g) ≈ 0.52 at k = 1 (K = 89.6 N·m/rad, m the model's mass, 17.5 kg). The
/// slope without it is not zero (the CoP follows the CoM state Z is computed from).
/// Measured, stepping in place 10 s on the shipped config: seed 3 0.190 → 0.697
/// (+0.507), seed 4 0.103 → 0.633 (+0.530).
#[test]
fn the_zmp_feed_forward_moves_the_centre_of_pressure_as_a_compliant_ankle_does() {
    let robot = Robot::load(common::robot_dir()).expect("loads");
    let mass: f64 = robot.model.body_mass().iter().sum();
    assert!((mass - 17.5).abs() < 0.5, "model mass {mass}");
    let stiffness = 2.0 * 44.8;
    let gain = 1.0;
    let expected = gain * stiffness / (mass * 9.81);
    let mut fed = robot.clone();
    fed.config.motion.ankle_feedback.zmp_gain = gain as f32;
    let scenario = Scenario::walk([0.0, 0.0, 0.0], 10.0);
    for seed in [3, 4] {
        let slope = |robot: &Robot| {
            let result = run_robot(robot, &scenario, seed, |_, _| Ok(())).expect("runs");
            assert!(!result.summary.fell, "seed {seed}: {:?}", result.summary);
            let r = zmp_realisation(&result.log);
            assert!(r.samples > 500, "seed {seed}: {r:?}");
            assert!(r.x.slope.is_finite() && r.x.correlation.is_finite());
            r.x.slope
        };
        let (without, with) = (slope(&robot), slope(&fed));
        let rise = with - without;
        println!(
            "seed {seed}: slope {without:.3} -> {with:.3}, rise {rise:.3} (closed form {expected:.3})"
        );
        assert!(
            (rise - expected).abs() < 0.15,
            "seed {seed}: rise {rise} against {expected}"
        );
    }
}
