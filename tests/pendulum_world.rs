//! The pendulum world itself: exact dynamics, events, limits and the fall criterion.

use capture_step::pendulum_world::{PendulumWorld, Push, WorldCommand, WorldLimits};
use capture_step_core::joints::Side;
use capture_step_core::types::ComState;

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

/// An independent capturability oracle for one axis: the pendulum simulated in closed
/// form (its own code, not the world's), and a brute-force depth-first search over step
/// times, ZMP positions and footsteps within the world's limits, for up to `depth`
/// steps. It shares nothing with `capturability.rs` (no region intervals, no
/// recursion formula): a state counts as captured only if a concrete sequence of steps
/// is found after which holding the ZMP still brings the CoM to rest.
#[derive(Clone, Copy, Debug)]
struct BruteForce {
    c: f64,
    /// ZMP half-range of the foot.
    r: f64,
    /// Where the next foot may go relative to the support foot, on right support.
    steps_on_right: (f64, f64),
    /// The same on left support.
    steps_on_left: (f64, f64),
    t_min: f64,
    /// Number of footsteps tried, spread evenly over the step interval (ends included).
    footsteps: usize,
    /// Extra waiting times after the earliest possible step, s.
    waits: &'static [f64],
    depth: usize,
}

const WAITS: &[f64] = &[0.0, 0.03, 0.07, 0.12, 0.2, 0.35];

impl BruteForce {
    fn sagittal(l: &WorldLimits) -> Self {
        BruteForce {
            c: l.pendulum_constant,
            r: l.foot_half_length,
            steps_on_right: (-l.max_sagittal_step, l.max_sagittal_step),
            steps_on_left: (-l.max_sagittal_step, l.max_sagittal_step),
            t_min: l.min_step_duration,
            footsteps: 7,
            waits: WAITS,
            depth: 6,
        }
    }

    fn lateral(l: &WorldLimits) -> Self {
        BruteForce {
            c: l.pendulum_constant,
            r: l.foot_half_width,
            // On right support the left foot steps to +y, without crossing the legs.
            steps_on_right: (l.min_step_width, l.max_step_width),
            steps_on_left: (-l.max_step_width, -l.min_step_width),
            t_min: l.min_step_duration,
            footsteps: 9,
            waits: WAITS,
            depth: 6,
        }
    }

    fn propagate(&self, x: f64, v: f64, zmp: f64, t: f64) -> (f64, f64) {
        let (ch, sh) = (libm::cosh(self.c * t), libm::sinh(self.c * t));
        (
            (x - zmp) * ch + v / self.c * sh + zmp,
            (x - zmp) * self.c * sh + v * ch,
        )
    }

    /// Without another step: hold the ZMP under where the CoM is heading (clipped to
    /// the foot) for 5 s and see whether the CoM comes to rest over it.
    fn stands(&self, x: f64, v: f64) -> bool {
        let zmp = (x + v / self.c).clamp(-self.r, self.r);
        let (x5, v5) = self.propagate(x, v, zmp, 5.0);
        (x5 - zmp).abs() < 1e-3 && v5.abs() < 1e-3
    }

    /// Whether some sequence of at most `depth` steps, the first no earlier than
    /// `delay`, captures the state (x, v) relative to the `support` foot. `budget`
    /// counts the search nodes left.
    fn captures(
        &self,
        x: f64,
        v: f64,
        support: Side,
        delay: f64,
        depth: usize,
        budget: &mut u64,
    ) -> bool {
        assert!(*budget > 0, "brute-force search budget exhausted");
        *budget -= 1;
        if self.stands(x, v) {
            return true;
        }
        if depth == 0 {
            return false;
        }
        // Sound pruning, from the dynamics alone: a capture point beyond the foot's edge
        // by e grows to at least e·exp(C·t) before the step (t >= t_min) and a step moves
        // it back by at most the longest step ℓ; if e·(exp(C·t_min) − 1) > ℓ it moves
        // further out with every step and never returns over the foot.
        let xi = x + v / self.c;
        let longest = [self.steps_on_right, self.steps_on_left]
            .iter()
            .flat_map(|&(lo, hi)| [lo.abs(), hi.abs()])
            .fold(0.0, f64::max);
        if delay >= self.t_min
            && (xi.abs() - self.r) * (libm::exp(self.c * self.t_min) - 1.0) > longest
        {
            return false;
        }
        let (lo, hi) = match support {
            Side::Right => self.steps_on_right,
            Side::Left => self.steps_on_left,
        };
        for &wait in self.waits {
            for zmp in [self.r, -self.r, 0.0] {
                let (x1, v1) = self.propagate(x, v, zmp, delay.max(0.0) + wait);
                for j in 0..self.footsteps {
                    let d = lo + (hi - lo) * j as f64 / (self.footsteps - 1) as f64;
                    if self.captures(x1 - d, v1, support.other(), self.t_min, depth - 1, budget) {
                        return true;
                    }
                }
            }
        }
        false
    }

    fn captures_state(&self, x: f64, v: f64, support: Side, time_in_step: f64) -> bool {
        let mut budget = 200_000_000;
        self.captures(
            x,
            v,
            support,
            self.t_min - time_in_step,
            self.depth,
            &mut budget,
        )
    }
}

/// The world's fall criterion for a CoM state (support frame) on the right foot,
/// `time_in_step` after the exchange.
fn world_falls(com: ComState, time_in_step: f64) -> bool {
    let mut w = PendulumWorld::new(limits(), com, Side::Right);
    w.time_in_step = time_in_step;
    w.check_fall()
}

/// The velocity (m/s) where the world's fall criterion flips along `axis` (0: x,
/// 1: y), searching outward from `v_inside` in the direction `sign` (bisection to
/// 1e-7 m/s).
fn criterion_edge(com: ComState, axis: usize, v_inside: f64, sign: f64, time_in_step: f64) -> f64 {
    let with = |v: f64| {
        let mut s = com;
        if axis == 0 {
            s.vx = v as f32
        } else {
            s.vy = v as f32
        }
        s
    };
    assert!(!world_falls(with(v_inside), time_in_step));
    let (mut inside, mut outside) = (v_inside, v_inside + sign * 10.0);
    assert!(world_falls(with(outside), time_in_step));
    while (outside - inside).abs() > 1e-7 {
        let mid = 0.5 * (inside + outside);
        if world_falls(with(mid), time_in_step) {
            outside = mid
        } else {
            inside = mid
        }
    }
    0.5 * (inside + outside)
}

/// Along one axis, at each edge of the criterion (both directions of the velocity):
/// every state the brute force captures is one the criterion calls capturable
/// (soundness: beyond the edge no strategy at all is found), and the brute force
/// captures everything from the centre to within `tightness` m/s of the edge (the
/// criterion is not much larger than what concrete step sequences achieve).
fn check_axis(
    axis: usize,
    brute: &BruteForce,
    positions: &[f64],
    v_centre: impl Fn(f64) -> f64,
    tightness: f64,
) {
    for &time_in_step in &[0.0, 0.2, 0.5] {
        for &p in positions {
            let com = if axis == 0 {
                ComState {
                    x: p as f32,
                    vx: 0.0,
                    y: 0.19,
                    vy: 0.0,
                }
            } else {
                ComState {
                    x: 0.0,
                    vx: 0.0,
                    y: p as f32,
                    vy: 0.0,
                }
            };
            let centre = v_centre(p);
            for sign in [1.0, -1.0] {
                let edge = criterion_edge(com, axis, centre, sign, time_in_step);
                // The oracle works on the f32 state the world was built from.
                let state = |v: f64| (p as f32 as f64, v as f32 as f64);
                for beyond in [0.002, 0.01, 0.05, 0.2] {
                    let (x, v) = state(edge + sign * beyond);
                    assert!(
                        !brute.captures_state(x, v, Side::Right, time_in_step),
                        "axis {axis}, t {time_in_step}, p {p}: the brute force captures v = {v}, {beyond} m/s beyond the criterion's edge {edge}"
                    );
                }
                for k in 0..=10 {
                    let v_in = centre + (edge - sign * tightness - centre) * k as f64 / 10.0;
                    let (x, v) = state(v_in);
                    assert!(
                        brute.captures_state(x, v, Side::Right, time_in_step),
                        "axis {axis}, t {time_in_step}, p {p}: v = {v} is within the criterion (edge {edge}) but the brute force finds no capture"
                    );
                }
            }
        }
    }
}

#[test]
fn sagittal_fall_criterion_matches_a_brute_force_search() {
    let l = limits();
    let brute = BruteForce::sagittal(&l);
    // Centre: the velocity that puts the capture point over the ankle.
    check_axis(
        0,
        &brute,
        &[-0.05, 0.0, 0.05],
        |x| -x * l.pendulum_constant,
        0.02,
    );
}

#[test]
fn lateral_fall_criterion_matches_a_brute_force_search() {
    let l = limits();
    let brute = BruteForce::lateral(&l);
    // On the right foot, the CoM to its left; centre: capture point over the ankle.
    check_axis(
        1,
        &brute,
        &[0.05, 0.15, 0.19, 0.25],
        |y| -y * l.pendulum_constant,
        0.02,
    );
}

#[test]
fn fall_criterion_backstops() {
    let l = limits();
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
    // Not finite: fallen.
    let mut w = PendulumWorld::new(l, ComState::default(), Side::Right);
    w.com_velocity[0] = f64::NAN;
    assert!(w.check_fall());
}
