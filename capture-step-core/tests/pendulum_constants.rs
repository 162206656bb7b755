//! Per-axis pendulum constants (`footstep.sagittal_pendulum_constant`): 0 (unset) is
//! the paper's one C, bit for bit; set, it changes the sagittal axis only, as the closed
//! forms say; out of range it is rejected by name.

use capture_step_core::footstep::reference::reference_trajectory;
use capture_step_core::{Command, Config, Controller, Side};
use capture_step_testkit::synthetic::SyntheticRobot;

const DT: f32 = 0.01;

/// Walks the kinematic robot for `ticks` at `command` and returns every tick's joint
/// targets and telemetry, as bits.
fn walk(config: &Config, command: Command, ticks: usize) -> Vec<(Vec<u32>, Vec<u32>)> {
    let mut controller = Controller::new(config).expect("valid");
    let mut robot = SyntheticRobot::new(DT, 5);
    controller.set_walking(true);
    controller.set_command(command);
    (0..ticks)
        .map(|_| {
            let targets = controller.tick(&robot.sensors());
            robot.actuate(&targets);
            let t = controller.telemetry();
            let telemetry = [
                t.com_filtered.x,
                t.com_filtered.vx,
                t.com_predicted.x,
                t.amplitude.x,
                t.amplitude.y,
                t.step_time,
                t.zmp.x,
                t.zmp.y,
            ];
            (
                targets.0.iter().map(|v| v.to_bits()).collect(),
                telemetry.iter().map(|v| v.to_bits()).collect(),
            )
        })
        .collect()
}

#[test]
fn unset_is_the_single_constant_bit_for_bit() {
    let unset = Config::default();
    assert_eq!(unset.footstep.sagittal_pendulum_constant, 0.0);
    let mut same = unset;
    same.footstep.sagittal_pendulum_constant = unset.footstep.pendulum_constant;
    let command = Command::new(0.4, 0.2, 0.1);
    assert_eq!(walk(&unset, command, 600), walk(&same, command, 600));
    // …and a different C_x changes the walk.
    let mut other = unset;
    other.footstep.sagittal_pendulum_constant = 3.0;
    assert_ne!(walk(&unset, command, 600), walk(&other, command, 600));
}

/// Eq. (23) with its own C_x: ṡ_x = C_x·ξ_x·coth(C_x·Ť/2), ξ_x = V̌_x·σ; the lateral
/// state and the step duration keep the lateral C.
#[test]
fn the_reference_uses_each_axis_constant() {
    let mut config = Config::default().footstep;
    let command = Command::new(0.5, 0.0, 0.0);
    let single = reference_trajectory(&config.shape(), &command, Side::Left);
    let cx = 3.7_f64;
    config.sagittal_pendulum_constant = cx as f32;
    let split = reference_trajectory(&config.shape(), &command, Side::Left);
    assert_eq!(split.exchange_state.y, single.exchange_state.y);
    assert_eq!(split.exchange_state.vy, single.exchange_state.vy);
    assert_eq!(split.step_duration, single.step_duration);
    let xi = 0.5 * f64::from(config.sagittal_exchange);
    let half = 0.5 * cx * f64::from(split.step_duration);
    let expected = cx * xi * libm::cosh(half) / libm::sinh(half);
    let got = f64::from(split.exchange_state.vx);
    assert!(
        (got - expected).abs() < 1e-5 * expected.abs(),
        "{got} vs {expected}"
    );
}

#[test]
fn out_of_range_values_are_rejected_by_name() {
    for bad in [-1.0, 0.4, 25.0, f32::NAN, f32::INFINITY, 1.0e-40] {
        let mut config = Config::default();
        config.footstep.sagittal_pendulum_constant = bad;
        let e = Controller::new(&config).expect_err("rejected");
        assert_eq!(
            e.parameter, "footstep.sagittal_pendulum_constant",
            "{bad}: {e}"
        );
    }
}
