//! The pendulum world itself: exact dynamics, events, limits and the fall criterion.

use capture_step::pendulum_world::capturability::CaptureRegions;
use capture_step::pendulum_world::{PendulumWorld, Push, WorldCommand, WorldLimits};
use capture_step_core::footstep::ComState;
use capture_step_core::joints::Side;

fn limits() -> WorldLimits {
    WorldLimits::reference()
}

/// Semi-implicit Euler at 1 µs as an independent reference for the closed form.
fn integrate(c: f64, x: f64, v: f64, pivot: f64, t: f64) -> (f64, f64) {
    let (mut x, mut v) = (x, v);
    let h = 1e-6;
    let n = (t / h).round() as usize;
    for _ in 0..n {
        v += c * c * (x - pivot) * h;
        x += v * h;
    }
    (x, v)
}

#[test]
fn closed_form_matches_numerical_integration_with_clipped_zmp() {
    let l = limits();
    let com = ComState {
        x: 0.02,
        vx: 0.3,
        y: 0.18,
        vy: -0.1,
    };
    let mut w = PendulumWorld::new(l, com, Side::Right);
    // Ask for a ZMP beyond the foot: the world clips it to the foot's edge.
    let cmd = WorldCommand {
        zmp: [0.5, -0.5],
        step_time: 10.0,
        footstep: [0.0, 0.3],
    };
    w.advance(&cmd, 0.05, None);
    let c = l.pendulum_constant;
    let (x, vx) = integrate(c, 0.02, 0.3, l.foot_half_length, 0.05);
    let (y, vy) = integrate(c, 0.18, -0.1, -l.foot_half_width, 0.05);
    assert!((w.com_position[0] - x).abs() < 1e-6 && (w.com_velocity[0] - vx).abs() < 1e-5);
    assert!((w.com_position[1] - y).abs() < 1e-6 && (w.com_velocity[1] - vy).abs() < 1e-5);
}

#[test]
fn exchange_happens_at_the_commanded_time_at_the_commanded_footstep() {
    let l = limits();
    let mut w = PendulumWorld::new(
        l,
        ComState {
            x: 0.0,
            vx: 0.1,
            y: 0.19,
            vy: 0.1,
        },
        Side::Right,
    );
    w.time_in_step = 1.0; // past the minimum step duration
    let cmd = WorldCommand {
        zmp: [0.0, 0.0],
        step_time: 0.004,
        footstep: [0.05, 0.2],
    };
    let com_before = w.com_position;
    let r = w.advance(&cmd, 0.01, None);
    assert!(r.exchanged && !r.footstep_clipped);
    assert_eq!(w.support, Side::Left);
    assert!((w.last_exchange_age.unwrap() - 0.006).abs() < 1e-12);
    // The new foot is where the CoM was at t = 4 ms plus the footstep.
    let c = l.pendulum_constant;
    let (x4, _) = integrate(c, com_before[0], 0.1, 0.0, 0.004);
    let (y4, _) = integrate(c, com_before[1], 0.1, 0.0, 0.004);
    assert!((w.support_foot[0] - (x4 + 0.05)).abs() < 1e-6);
    assert!((w.support_foot[1] - (y4 + 0.2)).abs() < 1e-6);
    assert!((w.time_in_step - 0.006).abs() < 1e-12);
}

#[test]
fn steps_respect_the_minimum_duration_and_the_step_limits() {
    let l = limits();
    let mut w = PendulumWorld::new(
        l,
        ComState {
            x: 0.0,
            vx: 0.0,
            y: 0.19,
            vy: 0.0,
        },
        Side::Right,
    );
    // "Step now" every tick: the first exchange comes at the minimum step duration.
    let cmd = WorldCommand {
        zmp: [0.0, 0.0],
        step_time: 0.0,
        footstep: [5.0, -5.0],
    };
    let mut t = 0.0;
    loop {
        let r = w.advance(&cmd, 0.01, None);
        t += 0.01;
        if r.exchanged {
            assert!(r.footstep_clipped);
            break;
        }
    }
    let exchange_time = t - w.last_exchange_age.unwrap();
    assert!(
        (exchange_time - l.min_step_duration).abs() < 1e-9,
        "{exchange_time}"
    );
    // A footstep 5 m ahead and to the wrong side is clipped: max length, min width.
    assert!((w.support_foot[0] - l.max_sagittal_step).abs() < 1e-12);
    assert!((w.support_foot[1] - l.min_step_width).abs() < 1e-12);
}

#[test]
fn a_push_changes_the_velocity_at_its_instant() {
    let l = limits();
    let start = ComState {
        x: 0.0,
        vx: 0.0,
        y: 0.19,
        vy: 0.0,
    };
    let cmd = WorldCommand {
        zmp: [0.0, 0.0],
        step_time: 10.0,
        footstep: [0.0, 0.3],
    };
    let mut a = PendulumWorld::new(l, start, Side::Right);
    a.advance(
        &cmd,
        0.01,
        Some(Push {
            offset: 0.004,
            delta_velocity: [0.2, 0.0],
        }),
    );
    // Equivalent: 4 ms, a jump, 6 ms.
    let mut b = PendulumWorld::new(l, start, Side::Right);
    b.advance(&cmd, 0.004, None);
    b.com_velocity[0] += 0.2;
    b.advance(&cmd, 0.006, None);
    assert!((a.com_position[0] - b.com_position[0]).abs() < 1e-12);
    assert!((a.com_velocity[0] - b.com_velocity[0]).abs() < 1e-12);
}

#[test]
fn fall_criterion_is_capturability() {
    let l = limits();
    let regions = CaptureRegions::new(&l);
    let c = l.pendulum_constant;
    // Standing on the right foot right after an exchange (no step possible for T_min).
    let [sag, _] = regions.regions(Side::Right, l.min_step_duration);
    // Just inside the sagittal capture region: not fallen; just outside: fallen.
    for (capture_point, fallen) in [(sag.hi - 1e-3, false), (sag.hi + 1e-3, true)] {
        let w = PendulumWorld::new(
            l,
            ComState {
                x: 0.0,
                vx: (capture_point * c) as f32,
                y: 0.19,
                vy: 0.0,
            },
            Side::Right,
        );
        assert_eq!(w.check_fall(), fallen, "capture point {capture_point}");
    }
    // The lateral tipping side: a CoM rushing over the support foot is lost.
    let w = PendulumWorld::new(
        l,
        ComState {
            x: 0.0,
            vx: 0.0,
            y: 0.05,
            vy: -1.5,
        },
        Side::Right,
    );
    assert!(w.check_fall());
    // Far away: fallen whatever.
    let w = PendulumWorld::new(
        l,
        ComState {
            x: 2.0,
            vx: -4.0,
            y: 0.0,
            vy: 0.0,
        },
        Side::Right,
    );
    assert!(w.check_fall());
}
