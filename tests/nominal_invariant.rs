//! The nominal invariant: undisturbed, the closed loop hands back the open-loop gait —
//! A = V̌ and T = Ť — and stays there for 1000 steps without drift.

use capture_step::pendulum_world::WorldLimits;
use capture_step::pendulum_world::experiment::{Simulation, WalkerKind};
use capture_step::pendulum_world::walkers::Sensor;
use capture_step_core::footstep::{FootstepConfig, SagittalStepStrategy, reference};
use capture_step_core::types::Command;

/// The larger of `worst` and `x`, NaN-propagating (`f32::max` would drop a NaN).
fn nan_max(worst: f32, x: f32) -> f32 {
    if x.is_nan() || x > worst { x } else { worst }
}

/// Walks undisturbed with the CoM state and support foot `delay` ticks late; from the
/// 10th step on, for 1000 steps: A = V̌ and T = Ť within 1e-3, |Z| ≤ 5 mm, the world's own
/// step durations nominal within 1 ms, and no drift of the exchange state or the
/// footsteps.
fn check_delayed(config: &FootstepConfig, command: Command, delay: usize) {
    let limits = WorldLimits::matching(config);
    let mut sim = Simulation::new(
        WalkerKind::CaptureStep,
        config,
        limits,
        command,
        Sensor::new(delay, 0.0, 0.0, 1),
        2.0,
    )
    .unwrap();
    // Settle: 10 steps (the world starts on the nominal orbit; with a delay the first
    // measurements are not yet late, which the loop must absorb).
    while sim.world.steps < 10 {
        sim.tick(None);
    }
    let label = format!(
        "{command:?} with {delay} ticks of delay, latency {}",
        config.latency
    );
    let mut worst_z = 0.0f32;
    let start_steps = sim.world.steps;
    let mut worst_a = 0.0f32;
    let mut worst_t = 0.0f32;
    let mut worst_duration = 0.0f64;
    let mut exchange_positions = Vec::new();
    let mut feet = Vec::new();
    let mut last_exchange_time: Option<f64> = None;
    let shape = config.shape();
    let clean = command.sanitized();
    while sim.world.steps < start_steps + 1000 {
        let report = sim.tick(None);
        assert!(!sim.world.fallen, "{label}: fell");
        let out = *sim.walker.last().unwrap();
        for (name, x) in [
            ("A_x", out.amplitude.x),
            ("A_y", out.amplitude.y),
            ("A_yaw", out.amplitude.yaw),
            ("T", out.step_time),
            ("Ť", out.nominal_step_time),
        ] {
            assert!(x.is_finite(), "{label}: {name} = {x}");
        }
        worst_a = nan_max(worst_a, (out.amplitude.x - command.x).abs());
        worst_a = nan_max(worst_a, (out.amplitude.y - command.y).abs());
        worst_a = nan_max(worst_a, (out.amplitude.yaw - command.yaw).abs());
        worst_t = nan_max(worst_t, (out.step_time - out.nominal_step_time).abs());
        worst_z = nan_max(worst_z, out.zmp.x.abs());
        worst_z = nan_max(worst_z, out.zmp.y.abs());
        if report.exchanged {
            let w = &sim.world;
            let state = w.last_exchange_state.unwrap();
            assert!(
                [state.x, state.vx, state.y, state.vy]
                    .iter()
                    .all(|v| v.is_finite()),
                "{label}: exchange state {state:?}"
            );
            exchange_positions.push(state);
            feet.push(w.support_foot);
            // The world's own step time: exchange to exchange, against the nominal
            // duration of the step that just ended.
            let t = w.time - w.last_exchange_age.unwrap();
            if let Some(previous) = last_exchange_time {
                let nominal = reference::nominal_step_duration(&shape, &clean) as f64;
                let e = ((t - previous) - nominal).abs();
                assert!(e.is_finite(), "{label}: step duration {}", t - previous);
                worst_duration = worst_duration.max(e);
            }
            last_exchange_time = Some(t);
        }
    }
    assert!(worst_a < 1e-3, "{label}: |A - V| reached {worst_a}");
    assert!(worst_t < 1e-3, "{label}: |T - Ť| reached {worst_t}");
    assert!(worst_z <= 0.005, "{label}: |Z| reached {worst_z}");
    assert!(
        worst_duration < 1e-3,
        "{label}: the world's step duration is off the nominal by {worst_duration} s"
    );
    // No drift: the CoM state at the instant of the exchange is the same in step 10 and
    // step 1000 (same support foot: the two steps are an even number apart).
    let late_index = exchange_positions.len() - 1 - ((exchange_positions.len() - 1 - 10) % 2);
    let (early, late) = (exchange_positions[10], exchange_positions[late_index]);
    let drift = early.distance(&late);
    assert!(
        drift.is_finite() && drift < 1e-3,
        "{label}: exchange state drifted by {drift}"
    );
    // The world's footsteps repeat every two steps: the same displacement from foot to
    // foot in step 10 and step 1000.
    let step = |i: usize| [feet[i][0] - feet[i - 1][0], feet[i][1] - feet[i - 1][1]];
    let (a, b) = (step(10), step(late_index));
    let e = libm::hypot(a[0] - b[0], a[1] - b[1]);
    assert!(
        e.is_finite() && e < 1e-3,
        "{label}: footstep {a:?} became {b:?}"
    );
}

fn check(config: &FootstepConfig, command: Command) {
    check_delayed(config, command, 0);
}

fn grid() -> Vec<Command> {
    let values = [-1.0f32, -0.5, 0.0, 0.5, 1.0];
    let mut out = Vec::new();
    for &x in &values {
        for &y in &values {
            for &yaw in &[-1.0f32, 0.0, 1.0] {
                out.push(Command::new(x, y, yaw));
            }
        }
    }
    out
}

/// Issue "Footstep control under a real robot's conditions", item 1: the state delayed by
/// k = 0…6 control periods (0–60 ms) with `latency` matched, over the x–y command grid
/// (yaw is covered at k = 0 by `nominal_invariant_over_a_command_grid`: the pendulum
/// world ignores it, only A_ψ = V̌_ψ is checked there).
#[test]
fn nominal_invariant_under_latency() {
    let values = [-1.0f32, -0.5, 0.0, 0.5, 1.0];
    let mut runs = Vec::new();
    for k in 0..=6usize {
        for &x in &values {
            for &y in &values {
                runs.push((k, Command::new(x, y, 0.0)));
            }
        }
    }
    // Two threads: the grid is 175 runs of 1010 steps.
    std::thread::scope(|scope| {
        for half in runs.chunks(runs.len().div_ceil(2)) {
            scope.spawn(move || {
                for &(k, command) in half {
                    let config = FootstepConfig {
                        latency: k as f32 * 0.01,
                        ..FootstepConfig::default()
                    };
                    check_delayed(&config, command, k);
                }
            });
        }
    });
}

#[test]
fn nan_max_keeps_a_nan() {
    assert!(nan_max(0.0, f32::NAN).is_nan());
    assert!(nan_max(f32::NAN, 1.0).is_nan());
    assert_eq!(nan_max(0.5, 0.25), 0.5);
    // What the old accumulation did: f32::max drops the NaN.
    assert_eq!(0.0f32.max(f32::NAN), 0.0);
}

#[test]
fn nominal_invariant_over_a_command_grid() {
    let config = FootstepConfig {
        latency: 0.0,
        ..FootstepConfig::default()
    };
    for command in grid() {
        check(&config, command);
    }
}

#[test]
fn nominal_invariant_with_the_deadbeat_option() {
    // The sagittal extension is identical to Eq. (30) on the nominal orbit.
    let config = FootstepConfig {
        latency: 0.0,
        sagittal_step: SagittalStepStrategy::NextStepDeadbeat,
        ..FootstepConfig::default()
    };
    for command in [
        Command::new(1.0, 1.0, 0.0),
        Command::new(-1.0, -0.5, 1.0),
        Command::new(0.0, 0.0, 0.0),
        Command::new(0.5, -1.0, -1.0),
    ] {
        check(&config, command);
    }
}

/// A latency that does not match the delay (the default 10 ms with an undelayed state,
/// or 10 ms off either way) is not nominal: footstep control's actions are timed from
/// now, and a state whose time is off by δ asks for steps δ early or late every step
/// (`docs/paper-notes.md`, N11). It must stay bounded, stable and upright: no fall in
/// 1000 steps, |A − V̌| within 0.4, and no growth from the first to the second half.
#[test]
fn a_mismatched_latency_is_bounded_and_does_not_grow() {
    for (delay, latency) in [(0usize, 0.01f32), (3, 0.02), (3, 0.04), (1, 0.0)] {
        for command in [
            Command::new(0.0, 0.0, 0.0),
            Command::new(0.5, 0.0, 0.0),
            Command::new(0.0, -0.5, 0.0),
        ] {
            let config = FootstepConfig {
                latency,
                ..FootstepConfig::default()
            };
            let mut sim = Simulation::new(
                WalkerKind::CaptureStep,
                &config,
                WorldLimits::matching(&config),
                command,
                Sensor::new(delay, 0.0, 0.0, 1),
                2.0,
            )
            .unwrap();
            let mut halves = [0.0f32; 2];
            while sim.world.steps < 1010 {
                sim.tick(None);
                assert!(
                    !sim.world.fallen,
                    "{command:?}, delay {delay}, latency {latency}: fell"
                );
                let out = *sim.walker.last().unwrap();
                assert!(out.zmp.x.is_finite() && out.zmp.y.is_finite());
                if sim.world.steps >= 10 {
                    let e = (out.amplitude.x - command.x)
                        .abs()
                        .max((out.amplitude.y - command.y).abs());
                    let half = usize::from(sim.world.steps >= 510);
                    halves[half] = nan_max(halves[half], e);
                }
            }
            let label = format!("{command:?}, delay {delay}, latency {latency}");
            assert!(
                halves[0] <= 0.4 && halves[1] <= 0.4,
                "{label}: |A - V| {halves:?}"
            );
            assert!(
                halves[1] <= 1.1 * halves[0] + 0.01,
                "{label}: grows {halves:?}"
            );
        }
    }
}
