//! The nominal invariant: undisturbed, the closed loop hands back the open-loop gait —
//! A = V̌ and T = Ť — and stays there for 1000 steps without drift.

use capture_step::pendulum_world::WorldLimits;
use capture_step::pendulum_world::experiment::{Simulation, WalkerKind};
use capture_step::pendulum_world::walkers::Sensor;
use capture_step_core::footstep::{Command, FootstepConfig, SagittalStepStrategy};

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
    let mut exchange_positions = Vec::new();
    while sim.world.steps < start_steps + 1000 {
        let report = sim.tick(None);
        assert!(!sim.world.fallen, "{command:?}: fell");
        let out = *sim.walker.last().unwrap();
        worst_a = worst_a
            .max((out.amplitude.x - command.x).abs())
            .max((out.amplitude.y - command.y).abs())
            .max((out.amplitude.yaw - command.yaw).abs());
        worst_t = worst_t.max((out.step_time - out.nominal_step_time).abs());
        if report.exchanged {
            exchange_positions.push(sim.world.last_exchange_state.unwrap());
        }
    }
    assert!(worst_a < 1e-3, "{command:?}: |A - V| reached {worst_a}");
    assert!(worst_t < 1e-3, "{command:?}: |T - Ť| reached {worst_t}");
    // No drift: the CoM state at the instant of the exchange is the same in step 10 and
    // step 1000 (same support foot: the two steps are an even number apart).
    let late_index = exchange_positions.len() - 1 - ((exchange_positions.len() - 1 - 10) % 2);
    let (early, late) = (exchange_positions[10], exchange_positions[late_index]);
    let drift = early.distance(&late);
    assert!(
        drift < 1e-3,
        "{command:?}: exchange state drifted by {drift}"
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
