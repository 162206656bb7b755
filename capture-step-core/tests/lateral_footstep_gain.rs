//! The divisors of Eqs. (33) and (32) (`footstep.lateral_footstep_gain`,
//! `footstep.sagittal_footstep_gain`, `docs/paper-notes.md` N16). Lateral:
//! 0 (unset) is the paper's ω − δ, bit for bit; set, a lateral footstep that deviates
//! outward by d from the nominal one maps to A_y = V̌_y + λd/g_y, the nominal step still maps
//! to A = V̌, and every amplitude the controller returns stays within
//! 1 + max_step_width/g_y; out of range it is rejected by name. Sagittal, the same
//! with A_x = V̌_x + (S'_x − V̌_x·σ)/g_x. Both kinematic values against the forward
//! kinematics.

use capture_step_core::footstep::balance::Offset2;
use capture_step_core::footstep::balance::{amplitude_from_footstep, footstep_from_amplitude};
use capture_step_core::footstep::reference::reference_trajectory;
use capture_step_core::types::Amplitude;
use capture_step_core::{Command, Config, Controller, Side};
use capture_step_testkit::synthetic::{SyntheticRobot, TiltBump};

const DT: f32 = 0.01;

/// Walks the kinematic robot for `ticks` at `command`; every tick's joint targets and
/// amplitude, as bits.
fn walk(config: &Config, command: Command, ticks: usize) -> Vec<(Vec<u32>, [u32; 3])> {
    let mut controller = Controller::new(config).expect("valid");
    let mut robot = SyntheticRobot::new(DT, 5);
    controller.set_walking(true);
    controller.set_command(command);
    (0..ticks)
        .map(|_| {
            let targets = controller.tick(&robot.sensors());
            robot.actuate(&targets);
            let a = controller.telemetry().amplitude;
            (
                targets.0.iter().map(|v| v.to_bits()).collect(),
                [a.x.to_bits(), a.y.to_bits(), a.yaw.to_bits()],
            )
        })
        .collect()
}

#[test]
fn unset_is_omega_minus_delta_bit_for_bit() {
    let unset = Config::default();
    assert_eq!(unset.footstep.lateral_footstep_gain, 0.0);
    let mut same = unset;
    same.footstep.lateral_footstep_gain =
        unset.footstep.max_lateral_exchange - unset.footstep.min_lateral_exchange;
    let command = Command::new(0.3, 0.4, 0.1);
    let reference = walk(&unset, command, 600);
    assert_eq!(reference, walk(&same, command, 600));
    // …and another g_y changes the lateral amplitude the controller asks for.
    let mut other = unset;
    other.footstep.lateral_footstep_gain = 0.08;
    assert_ne!(reference, walk(&other, command, 600));
}

/// Eq. (33) with the divisor g_y, against its closed form in f64: the footstep
/// S'_y = λ(|ξ_y| + d) (d outward from the nominal one, λ = +1 on the right foot, so
/// outward is +y, to the left) is A_y = V̌_y + λd/g_y, on a
/// leading and a trailing step, for small and large g_y; the inverse map places the
/// foot back at S'_y; A_x does not depend on g_y.
#[test]
fn a_lateral_deviation_maps_to_d_over_the_gain() {
    let base = Config::default().footstep;
    for gain in [0.005_f32, 0.0058, 0.03, 0.2, 0.5] {
        let config = capture_step_core::footstep::FootstepConfig {
            lateral_footstep_gain: gain,
            ..base
        };
        let shape = config.shape();
        for command in [
            Command::new(0.0, 0.0, 0.0),
            Command::new(0.2, 0.5, 0.0),
            Command::new(-0.4, -0.7, 0.3),
        ] {
            for support in [Side::Left, Side::Right] {
                let lambda = support.sign();
                let nominal = reference_trajectory(&shape, &command, support);
                let xi = f64::from(nominal.exchange_state.y.abs());
                for d in [-0.03_f64, -0.004, 0.0, 0.01, 0.05] {
                    let footstep = Offset2 {
                        x: 0.02,
                        y: (f64::from(lambda) * (xi + d)) as f32,
                    };
                    let a = amplitude_from_footstep(&shape, &command, &nominal, &footstep);
                    let expected = f64::from(command.y) + f64::from(lambda) * d / f64::from(gain);
                    assert!(
                        (f64::from(a.y) - expected).abs() < 2e-6 * (1.0 + 0.1 / f64::from(gain)),
                        "g {gain}, {command:?} {support:?}, d {d}: A_y {} vs {expected}",
                        a.y
                    );
                    let expected_x = 0.02 / f64::from(shape.sagittal_exchange);
                    assert!((f64::from(a.x) - expected_x).abs() < 1e-5);
                    let back = footstep_from_amplitude(&shape, &command, &nominal, &a);
                    assert!(
                        (back.y - footstep.y).abs() < 1e-6,
                        "{back:?} vs {footstep:?}"
                    );
                }
                // The nominal footstep (d = 0) is A = V̌ whatever g_y.
                let nominal_step = footstep_from_amplitude(
                    &shape,
                    &command,
                    &nominal,
                    &Amplitude {
                        x: command.x,
                        y: command.y,
                        yaw: command.yaw,
                    },
                );
                assert!((f64::from(nominal_step.y) - f64::from(lambda) * xi).abs() < 1e-7);
            }
        }
    }
}

/// Whatever the robot does, |A_y| stays within 1 + max_step_width/g_y (the reach limit,
/// N7): walked through `Controller::tick` with the kinematic robot tipped sideways.
#[test]
fn the_amplitude_bound_follows_the_gain() {
    for gain in [0.005_f32, 0.05, 0.5] {
        let mut config = Config::default();
        config.footstep.lateral_footstep_gain = gain;
        let bound = 1.0 + config.footstep.max_step_width / gain + 1e-3;
        let mut controller = Controller::new(&config).expect("valid");
        let mut robot = SyntheticRobot::new(DT, 5);
        // A lateral tilt the CoM estimate reads as a large lateral error.
        robot.bump = Some(TiltBump {
            start: 3.0,
            duration: 0.3,
            roll: 0.4,
            pitch: 0.0,
        });
        controller.set_walking(true);
        controller.set_command(Command::new(0.0, 0.5, 0.0));
        let mut largest = 0.0_f32;
        for tick in 0..1500 {
            let targets = controller.tick(&robot.sensors());
            robot.actuate(&targets);
            let t = controller.telemetry();
            assert!(t.amplitude.y.is_finite(), "tick {tick}: {:?}", t.amplitude);
            largest = largest.max(t.amplitude.y.abs());
            assert!(
                t.amplitude.y.abs() <= bound,
                "g {gain}, tick {tick}: {:?}",
                t.amplitude
            );
            assert!(targets.0.iter().all(|v| v.is_finite()));
        }
        // The tilt drives A_y well into the bound's range (measured: 60.1, 6.28, 1.08 of
        // 101, 11, 2), so the bound is exercised, not merely distant.
        assert!(
            largest > 0.4 * (bound - 1.0),
            "g {gain}: largest |A_y| {largest}"
        );
    }
}

#[test]
fn out_of_range_values_are_rejected_by_name() {
    for bad in [-0.01, 0.004, 0.6, f32::NAN, f32::INFINITY, 1.0e-40] {
        let mut config = Config::default();
        config.footstep.lateral_footstep_gain = bad;
        let e = Controller::new(&config).expect_err("rejected");
        assert_eq!(e.parameter, "footstep.lateral_footstep_gain", "{bad}: {e}");
    }
    for good in [0.0, 0.005, 0.05, 0.5] {
        let mut config = Config::default();
        config.footstep.lateral_footstep_gain = good;
        assert!(Controller::new(&config).is_ok(), "{good}");
    }
}

/// The sole centre (trunk frame, m) of `side`'s leg in `config`'s halt pose with the leg
/// roll and pitch set to `roll`, `pitch` (rad, not mirrored): the leg interface
/// (Eqs. 1–5) and state estimation's forward kinematics, an independent path from the
/// closed forms of `Config::kinematic_*_footstep_gain`.
fn halt_sole(config: &Config, side: Side, roll: f64, pitch: f64) -> [f64; 3] {
    use capture_step_core::estimation::kinematics::leg_forward_kinematics;
    use capture_step_core::motion::leg_interface::{LegInterface, leg_joints_from_interface};
    let halt = config.motion.halt_pose;
    let leg = LegInterface {
        extension: halt.leg_extension,
        leg_roll: roll as f32,
        leg_pitch: pitch as f32,
        leg_yaw: 0.0,
        foot_roll: -side.sign() * halt.foot_roll_outward,
        foot_pitch: halt.foot_pitch,
    };
    let joints = leg_joints_from_interface(&leg);
    let p =
        leg_forward_kinematics(&config.estimation.kinematic_model(), side, &joints).sole_position;
    [f64::from(p.x), f64::from(p.y), f64::from(p.z)]
}

/// `Config::kinematic_lateral_footstep_gain` against a second derivation: the leg
/// interface (Eqs. 1–5) and the forward kinematics of state estimation, differentiated
/// numerically in the leg roll at the halt pose. For the default robot, for the
/// NimbRo-class model's gait (K5 0.1535, η 0.03, φ₀ 0.071) and for a kid-size leg.
#[test]
fn the_kinematic_gain_is_the_feet_lateral_rate() {
    let mut nimbro = Config::default();
    nimbro.motion.lateral_swing_gain = 0.153_496_53;
    nimbro.motion.halt_pose.leg_extension = 0.03;
    nimbro.motion.halt_pose.leg_roll_outward = 0.070_992_13;
    nimbro.estimation.thigh_length = 0.335_59;
    nimbro.estimation.shank_length = 0.335_59;
    let mut kid = nimbro;
    kid.motion.lateral_swing_gain = 0.09;
    kid.motion.halt_pose.leg_extension = 0.12;
    kid.motion.halt_pose.leg_roll_outward = 0.02;
    kid.estimation.thigh_length = 0.16;
    kid.estimation.shank_length = 0.16;
    for config in [Config::default(), nimbro, kid] {
        let halt = config.motion.halt_pose;
        let k5 = f64::from(config.motion.lateral_swing_gain);
        for side in [Side::Left, Side::Right] {
            let outward = -side.sign() * halt.leg_roll_outward;
            let pitch = f64::from(halt.leg_pitch);
            let sole_y = |roll: f64| halt_sole(&config, side, roll, pitch)[1];
            let h = 0.02;
            let rate =
                (sole_y(f64::from(outward) + h) - sole_y(f64::from(outward) - h)) / (2.0 * h);
            let numeric = k5 * rate;
            let closed = f64::from(config.kinematic_lateral_footstep_gain());
            assert!(
                (numeric - closed).abs() < 2e-3 * closed,
                "{side:?}: forward kinematics {numeric} vs closed form {closed}"
            );
        }
    }
    // The NimbRo-class gait: 0.0997 m per unit A_y, against its fit's ω − δ of 5.8 mm.
    assert!((nimbro.kinematic_lateral_footstep_gain() - 0.09968).abs() < 1e-4);
}

// ---- The sagittal divisor of Eq. (32), `footstep.sagittal_footstep_gain` (N16). ----

/// Eq. (32) with the divisor g_x against its closed form in f64: a sagittal footstep
/// S'_x = V̌_x·σ + d is A_x = V̌_x + d/g_x; the inverse map places the foot back; with
/// g_x = σ it is the printed S'_x/σ up to rounding; A_y does not depend on g_x.
#[test]
fn a_sagittal_deviation_maps_to_d_over_the_gain() {
    let base = Config::default().footstep;
    let sigma = f64::from(base.sagittal_exchange);
    for gain in [0.005_f32, base.sagittal_exchange, 0.0668, 0.5] {
        let config = capture_step_core::footstep::FootstepConfig {
            sagittal_footstep_gain: gain,
            ..base
        };
        let printed = base.shape();
        let shape = config.shape();
        for command in [
            Command::new(0.0, 0.0, 0.0),
            Command::new(0.5, 0.2, 0.0),
            Command::new(-0.7, -0.4, 0.3),
        ] {
            for support in [Side::Left, Side::Right] {
                let nominal = reference_trajectory(&shape, &command, support);
                for d in [-0.05_f64, -0.004, 0.0, 0.01, 0.08] {
                    let footstep = Offset2 {
                        x: (f64::from(command.x) * sigma + d) as f32,
                        y: nominal.exchange_state.y,
                    };
                    let a = amplitude_from_footstep(&shape, &command, &nominal, &footstep);
                    let expected = f64::from(command.x) + d / f64::from(gain);
                    assert!(
                        (f64::from(a.x) - expected).abs() < 2e-6 * (1.0 + 0.1 / f64::from(gain)),
                        "g {gain}, {command:?} {support:?}, d {d}: A_x {} vs {expected}",
                        a.x
                    );
                    let unset = amplitude_from_footstep(&printed, &command, &nominal, &footstep);
                    assert_eq!(a.y, unset.y, "A_y does not depend on g_x");
                    if gain == base.sagittal_exchange {
                        assert!((a.x - unset.x).abs() < 1e-5, "{} vs {}", a.x, unset.x);
                    }
                    let back = footstep_from_amplitude(&shape, &command, &nominal, &a);
                    assert!(
                        (back.x - footstep.x).abs() < 1e-6,
                        "{back:?} vs {footstep:?}"
                    );
                }
            }
        }
    }
}

/// Whatever the robot does, |A_x| stays within `max_sagittal_amplitude()`, which with
/// g_x set is 1 + (max step + σ)/g_x: walked through `Controller::tick` with the
/// kinematic robot tipped forward.
#[test]
fn the_sagittal_amplitude_bound_follows_the_gain() {
    for gain in [0.005_f32, 0.05, 0.5] {
        let mut config = Config::default();
        config.footstep.sagittal_footstep_gain = gain;
        let bound = config.footstep.max_sagittal_amplitude() + 1e-3;
        let closed_form =
            1.0 + (config.footstep.max_sagittal_step + config.footstep.sagittal_exchange) / gain;
        assert!((bound - 1e-3 - closed_form).abs() < 1e-4 * closed_form);
        let mut controller = Controller::new(&config).expect("valid");
        let mut robot = SyntheticRobot::new(DT, 5);
        robot.bump = Some(TiltBump {
            start: 3.0,
            duration: 0.3,
            roll: 0.0,
            pitch: 0.4,
        });
        controller.set_walking(true);
        controller.set_command(Command::new(0.5, 0.0, 0.0));
        let mut largest = 0.0_f32;
        for tick in 0..1500 {
            let targets = controller.tick(&robot.sensors());
            robot.actuate(&targets);
            let a = controller.telemetry().amplitude;
            assert!(a.x.is_finite(), "tick {tick}: {a:?}");
            largest = largest.max(a.x.abs());
            assert!(
                a.x.abs() <= bound,
                "g {gain}, tick {tick}: {a:?} above {bound}"
            );
            assert!(targets.0.iter().all(|v| v.is_finite()));
        }
        // Measured: 35.9, 6.15, 0.73 against bounds of 74.1, 8.31, 1.73: the bound is
        // exercised, not merely distant.
        assert!(
            largest > 0.4 * (bound - 1.0),
            "g {gain}: largest |A_x| {largest}"
        );
    }
}

#[test]
fn out_of_range_sagittal_values_are_rejected_by_name() {
    for bad in [-0.01, 0.004, 0.6, f32::NAN, f32::INFINITY, 1.0e-40] {
        let mut config = Config::default();
        config.footstep.sagittal_footstep_gain = bad;
        let e = Controller::new(&config).expect_err("rejected");
        assert_eq!(e.parameter, "footstep.sagittal_footstep_gain", "{bad}: {e}");
    }
}

/// `Config::kinematic_sagittal_footstep_gain` against the leg interface and the forward
/// kinematics: −K8 times the sole's forward rate in the leg pitch, at the halt pose.
#[test]
fn the_kinematic_sagittal_gain_is_the_feet_forward_rate() {
    let mut lift = Config::default();
    lift.motion.sagittal_swing_gain = 0.102_669_22;
    lift.motion.halt_pose.leg_extension = 0.03;
    lift.motion.halt_pose.leg_pitch = -0.010_017_858;
    lift.motion.halt_pose.foot_pitch = -0.055_927_828;
    lift.estimation.thigh_length = 0.335_59;
    lift.estimation.shank_length = 0.335_59;
    let mut leaning = lift;
    leaning.motion.halt_pose.leg_pitch = 0.2;
    leaning.motion.halt_pose.leg_extension = 0.15;
    for config in [Config::default(), lift, leaning] {
        let halt = config.motion.halt_pose;
        let k8 = f64::from(config.motion.sagittal_swing_gain);
        for side in [Side::Left, Side::Right] {
            let roll = f64::from(-side.sign() * halt.leg_roll_outward);
            let sole_x = |pitch: f64| halt_sole(&config, side, roll, pitch)[0];
            let (p0, h) = (f64::from(halt.leg_pitch), 0.02);
            // Eq. (11) at the swing's end: pitch = −K8·A_x, so the foot's forward rate
            // per unit A_x is −K8·dx/dθ.
            let numeric = -k8 * (sole_x(p0 + h) - sole_x(p0 - h)) / (2.0 * h);
            let closed = f64::from(config.kinematic_sagittal_footstep_gain());
            assert!(
                (numeric - closed).abs() < 3e-3 * closed,
                "{side:?}: forward kinematics {numeric} vs closed form {closed}"
            );
        }
    }
    assert!((lift.kinematic_sagittal_footstep_gain() - 0.06684).abs() < 2e-4);
}
