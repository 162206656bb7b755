//! The nominal invariant: undisturbed, the closed loop hands back the open-loop gait —
//! A = V̌ and T = Ť — and stays there for 1000 steps without drift.

use capture_step::pendulum_world::WorldLimits;
use capture_step::pendulum_world::experiment::{Simulation, WalkerKind};
use capture_step::pendulum_world::walkers::Sensor;
use capture_step_core::footstep::{Command, FootstepConfig, SagittalStepStrategy, reference};

/// The larger of `worst` and `x`, NaN-propagating (`f32::max` would drop a NaN).
fn nan_max(worst: f32, x: f32) -> f32 {
    if x.is_nan() || x > worst { x } else { worst }
}

fn check(config: &FootstepConfig, command: Command) {
    let limits = WorldLimits::matching(config);
    let mut sim = Simulation::new(
        WalkerKind::CaptureStep,
        config,
        limits,
        command,
        Sensor::perfect(),
        2.0,
    )
    .unwrap();
    // Settle: 20 steps (the world starts on the nominal orbit; this proves it stays).
    while sim.world.steps < 20 {
        sim.tick(None);
    }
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
        let support_before = sim.world.support;
        let report = sim.tick(None);
        assert!(!sim.world.fallen, "{command:?}: fell");
        let out = *sim.walker.last().unwrap();
        for (name, x) in [
            ("A_x", out.amplitude.x),
            ("A_y", out.amplitude.y),
            ("A_yaw", out.amplitude.yaw),
            ("T", out.step_time),
            ("Ť", out.nominal_step_time),
        ] {
            assert!(x.is_finite(), "{command:?}: {name} = {x}");
        }
        worst_a = nan_max(worst_a, (out.amplitude.x - command.x).abs());
        worst_a = nan_max(worst_a, (out.amplitude.y - command.y).abs());
        worst_a = nan_max(worst_a, (out.amplitude.yaw - command.yaw).abs());
        worst_t = nan_max(worst_t, (out.step_time - out.nominal_step_time).abs());
        if report.exchanged {
            let w = &sim.world;
            let state = w.last_exchange_state.unwrap();
            assert!(
                [state.x, state.vx, state.y, state.vy]
                    .iter()
                    .all(|v| v.is_finite()),
                "{command:?}: exchange state {state:?}"
            );
            exchange_positions.push(state);
            feet.push(w.support_foot);
            // The world's own step time: exchange to exchange, against the nominal
            // duration of the step that just ended.
            let t = w.time - w.last_exchange_age.unwrap();
            if let Some(previous) = last_exchange_time {
                let nominal =
                    reference::nominal_step_duration(&shape, &clean, support_before) as f64;
                let e = ((t - previous) - nominal).abs();
                assert!(e.is_finite(), "{command:?}: step duration {}", t - previous);
                worst_duration = worst_duration.max(e);
            }
            last_exchange_time = Some(t);
        }
    }
    assert!(worst_a < 1e-3, "{command:?}: |A - V| reached {worst_a}");
    assert!(worst_t < 1e-3, "{command:?}: |T - Ť| reached {worst_t}");
    assert!(
        worst_duration < 1e-3,
        "{command:?}: the world's step duration is off the nominal by {worst_duration} s"
    );
    // No drift: the CoM state at the instant of the exchange is the same in step 10 and
    // step 1000 (same support foot: the two steps are an even number apart).
    let late_index = exchange_positions.len() - 1 - ((exchange_positions.len() - 1 - 10) % 2);
    let (early, late) = (exchange_positions[10], exchange_positions[late_index]);
    let drift = early.distance(&late);
    assert!(
        drift.is_finite() && drift < 1e-3,
        "{command:?}: exchange state drifted by {drift}"
    );
    // The world's footsteps repeat every two steps: the same displacement from foot to
    // foot in step 10 and step 1000.
    let step = |i: usize| [feet[i][0] - feet[i - 1][0], feet[i][1] - feet[i - 1][1]];
    let (a, b) = (step(10), step(late_index));
    let e = libm::hypot(a[0] - b[0], a[1] - b[1]);
    assert!(
        e.is_finite() && e < 1e-3,
        "{command:?}: footstep {a:?} became {b:?}"
    );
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
