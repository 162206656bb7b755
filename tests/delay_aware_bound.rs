//! The delay-aware bound (`Experiment::delay_aware_push_per_phase`): what any
//! controller sampled at the control period can still recover when it sees the state
//! the sensor's delay late. Checked three ways: against the capture-step walker, which
//! must never beat it (its survival implies the bound's condition, state for state);
//! against the instant-knowledge bound, which it can never exceed; and against the free
//! pendulum's closed form for the push's deviation where no exchange falls in the blind
//! window (a second derivation of the replay through the world's integrator); and the
//! blind window's length against what the walker actually measures.

use capture_step::pendulum_world::Push;
use capture_step::pendulum_world::capturability::CaptureRegions;
use capture_step::pendulum_world::experiment::{Direction, Experiment, WalkerKind};
use capture_step::pendulum_world::walkers::{Sensor, ZmpRealisation};
use capture_step_core::footstep::{FootstepConfig, SagittalStepStrategy};
use capture_step_core::types::Command;

/// The paper's conditions: the state 50 ms late with the latency matched, 5 mm / 5 cm/s
/// of Gaussian noise.
fn papers_conditions(command: Command, deadbeat: bool, phases: usize) -> Experiment {
    let mut config = FootstepConfig {
        latency: 0.05,
        ..FootstepConfig::default()
    };
    if deadbeat {
        config.sagittal_step = SagittalStepStrategy::NextStepDeadbeat;
    }
    let mut e = Experiment::standard(config);
    e.sensor = Sensor::gaussian(5, 0.005, 0.05, 7);
    e.command = command;
    e.phases = phases;
    e
}

#[test]
fn capture_steps_never_beat_the_delay_aware_bound_and_it_never_beats_the_instant_one() {
    // In place with Eq. (30) and walking forward with the deadbeat step; 24 phases each.
    for (command, deadbeat) in [
        (Command::default(), false),
        (Command::new(0.5, 0.0, 0.0), true),
    ] {
        let e = papers_conditions(command, deadbeat, 24);
        for d in Direction::ALL {
            let instant = e.capturable_push_per_phase(d).unwrap();
            let delayed = e.delay_aware_push_per_phase(d).unwrap();
            let capture_step = e.capture_step_push_per_phase(d).unwrap();
            assert_eq!(delayed.len(), 24);
            let mut strictly_below = 0;
            for ((&i, &l), &cs) in instant.iter().zip(&delayed).zip(&capture_step) {
                assert!(i.is_finite() && l.is_finite() && cs.is_finite());
                // Both are bisected to 1e-4 m/s below their exact edges.
                assert!(
                    l <= i + 1e-4,
                    "{command:?} {d:?}: delayed {l} > instant {i}"
                );
                assert!(
                    cs <= l + 1e-4,
                    "{command:?} {d:?}: capture steps {cs} > delay-aware bound {l}"
                );
                if l < i - 0.05 {
                    strictly_below += 1;
                }
            }
            // The delay costs something at some phase of every direction.
            assert!(
                strictly_below > 0,
                "{command:?} {d:?}: {delayed:?} vs {instant:?}"
            );
        }
    }
}

#[test]
fn without_an_exchange_in_the_blind_window_the_replay_is_the_free_pendulums_closed_form() {
    // No exchange between the push and the first informed tick: the pushed state is the
    // unpushed one plus the free pendulum's response, Δξ = Δv·e^{Ct}/C after t.
    let e = papers_conditions(Command::new(0.3, 0.2, 0.0), false, 60);
    let snapshots = e.snapshots(WalkerKind::CaptureStep).unwrap();
    let regions = CaptureRegions::new(&e.limits);
    let c = e.limits.pendulum_constant;
    let dt = snapshots[0].dt;
    let blind = e.sensor.latency_ticks + 1;
    let phases = e.push_phases();
    let mut checked = 0;
    for d in [Direction::Forward, Direction::Left, Direction::Right] {
        let delayed = e.delay_aware_push_per_phase(d).unwrap();
        for (&phase, &l) in phases.iter().zip(&delayed) {
            let index = ((phase / dt).floor() as usize).min(snapshots.len() - 1);
            let offset = phase - index as f64 * dt;
            let mut unpushed = snapshots[index].clone();
            let steps = unpushed.world.steps;
            for _ in 0..blind {
                unpushed.tick(None);
            }
            if unpushed.world.steps != steps {
                continue;
            }
            let w = &unpushed.world;
            let xi = w.capture_point();
            let growth = libm::exp(c * (blind as f64 * dt - offset)) / c;
            let first_step_delay = (e.limits.min_step_duration - w.time_in_step).max(0.0);
            let u = d.unit();
            let ok = |m: f64| {
                regions.capturable(
                    [xi[0] + u[0] * m * growth, xi[1] + u[1] * m * growth],
                    w.support,
                    first_step_delay,
                )
            };
            let (mut lo, mut hi) = (0.0, 20.0);
            while hi - lo > 1e-6 {
                let mid = 0.5 * (lo + hi);
                if ok(mid) { lo = mid } else { hi = mid }
            }
            assert!(
                (l - lo).abs() < 2e-4,
                "{d:?} phase {phase}: replay {l}, closed form {lo}"
            );
            checked += 1;
        }
    }
    assert!(checked > 100, "only {checked} phases without an exchange");
}

#[test]
fn under_the_papers_conditions_capture_steps_reach_the_delay_aware_bound() {
    // The README's run `-- --latency 0.05 --noise 0.005,0.05 --deadbeat --filter-gain 1`
    // (200 phases, in place): with the sagittal deadbeat step (N3) and the filter's
    // blend gain k = 1 instead of the paper's 0.5 (N14), capture steps come within one
    // grid step of the delay-aware bound in every direction and reach ≥ 0.7 of it at
    // the 5th-percentile phase — while no sampled controller with this delay can reach
    // 0.7 of the instant-knowledge bound there (the ceiling: the delay-aware bound's own
    // 5th-percentile ratio to it).
    let mut e = papers_conditions(Command::default(), true, 200);
    e.config.filter_gain = 1.0;
    e.per_phase = true;
    let (report, details) = e.run_detailed().unwrap();
    let grid = |v: f64| libm::round(v / e.grid_step) as i64;
    for (d, records) in &details {
        let r = report.get(*d);
        let (cs, delayed, instant) = (
            grid(r.capture_step),
            grid(r.delay_aware_limit),
            grid(r.capturability_limit),
        );
        assert!(cs <= delayed && delayed <= instant, "{d:?}: {r:?}");
        assert!(cs + 1 >= delayed, "{d:?}: {r:?}");
        let stats = r.delay_aware_ratio.unwrap();
        assert!(stats.p5 >= 0.7, "{d:?}: {stats:?}");
        let mut ceiling: Vec<f64> = records
            .iter()
            .filter(|p| p.bound > 0.0)
            .map(|p| p.delay_aware_bound / p.bound)
            .collect();
        ceiling.sort_by(f64::total_cmp);
        let p5 = ceiling[(0.05 * ceiling.len() as f64).ceil() as usize - 1];
        assert!(p5.is_finite() && p5 < 0.7, "{d:?}: ceiling {p5}");
        assert!(r.phase_ratio.unwrap().p5 <= p5 + 1e-9, "{d:?}");
    }
}

#[test]
fn the_blind_window_is_exactly_the_ticks_whose_measurements_do_not_show_the_push() {
    // Pushed and unpushed copies of the walk, side by side: the measurements and the
    // commands agree for `blind_ticks()` ticks from the push's, and the next
    // measurement differs.
    for delay in [0, 1, 5] {
        let mut e = papers_conditions(Command::new(0.3, 0.0, 0.0), false, 8);
        e.sensor = Sensor::gaussian(delay, 0.005, 0.05, 3);
        e.config.latency = 0.01 * delay as f32;
        assert_eq!(e.blind_ticks(), delay + 1);
        let snapshots = e.snapshots(WalkerKind::CaptureStep).unwrap();
        for index in [7, 33, 61] {
            let mut pushed = snapshots[index].clone();
            let mut unpushed = snapshots[index].clone();
            let push = Push {
                offset: 0.004,
                delta_velocity: [0.2, -0.1],
            };
            for tick in 0..=e.blind_ticks() {
                let (mp, mu) = (pushed.measurement(), unpushed.measurement());
                if tick < e.blind_ticks() {
                    assert_eq!(mp, mu, "delay {delay}, index {index}, tick {tick}");
                } else {
                    assert_ne!(mp, mu, "delay {delay}, index {index}: the push is seen");
                    break;
                }
                let (tp, tu) = (
                    pushed.world.com_in_support_frame(),
                    unpushed.world.com_in_support_frame(),
                );
                let (cp, cu) = (pushed.walker.tick(&mp, &tp), unpushed.walker.tick(&mu, &tu));
                assert_eq!(cp, cu, "delay {delay}, index {index}, tick {tick}");
                pushed
                    .world
                    .advance(&cp, pushed.dt, (tick == 0).then_some(push));
                unpushed.world.advance(&cu, unpushed.dt, None);
            }
        }
    }
}

#[test]
fn with_the_ankle_realising_the_zmp_the_bound_still_holds() {
    // The stiff ankle is physics and reacts to the push at once, inside the blind window:
    // the bound simulates it there, so capture steps with the ankle still never beat it.
    let mut e = papers_conditions(Command::default(), false, 16);
    e.zmp = ZmpRealisation::Ankle;
    for d in [Direction::Forward, Direction::Left] {
        let delayed = e.delay_aware_push_per_phase(d).unwrap();
        let capture_step = e.capture_step_push_per_phase(d).unwrap();
        for (&l, &cs) in delayed.iter().zip(&capture_step) {
            assert!(l.is_finite() && cs <= l + 1e-4, "{d:?}: {cs} > {l}");
        }
    }
}
