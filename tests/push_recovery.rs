//! The mission in the pendulum world: capture steps more than double the pushes the
//! open-loop gait survives, in every direction, and come within reach of the
//! capturability bound. Runs the README's experiment (200 phases) in full.

use capture_step::pendulum_world::experiment::{Direction, Experiment, Simulation, WalkerKind};
use capture_step::pendulum_world::walkers::Sensor;
use capture_step::pendulum_world::{Push, WorldLimits};
use capture_step_core::footstep::{Command, FootstepConfig, SagittalStepStrategy};

fn config() -> FootstepConfig {
    FootstepConfig {
        latency: 0.0,
        ..FootstepConfig::default()
    }
}

#[test]
fn capture_steps_double_the_open_loop_and_approach_capturability() {
    let report = Experiment::standard(config()).run().unwrap();
    for d in Direction::ALL {
        let r = report.get(d);
        assert!(
            r.open_loop > 0.0,
            "{d:?}: the open-loop gait survives small pushes"
        );
        assert!(r.capture_step >= 2.0 * r.open_loop - 1e-9, "{d:?}: {r:?}");
        assert!(
            r.capture_step >= 0.7 * r.capturability_limit,
            "{d:?}: {r:?}"
        );
        // Capturability is an upper bound for every controller.
        assert!(
            r.capture_step <= r.capturability_limit + 1e-9
                && r.open_loop <= r.capturability_limit + 1e-9,
            "{d:?}: {r:?}"
        );
    }
    // The pendulum is symmetric fore/aft.
    assert_eq!(report.forward, report.backward);
}

fn velocity_error_after_push(strategy: SagittalStepStrategy) -> (f32, bool) {
    let config = FootstepConfig {
        sagittal_step: strategy,
        ..config()
    };
    let mut sim = Simulation::new(
        WalkerKind::CaptureStep,
        &config,
        WorldLimits::matching(&config),
        Command::default(),
        Sensor::perfect(),
        2.0,
    )
    .unwrap();
    for _ in 0..300 {
        sim.tick(None);
    }
    sim.tick(Some(Push {
        offset: 0.003,
        delta_velocity: [0.3, 0.0],
    }));
    for _ in 0..1500 {
        sim.tick(None);
    }
    // Walking in place: the sagittal velocity at the exchange should be back to zero.
    let mut worst = 0.0f32;
    for _ in 0..200 {
        if sim.tick(None).exchanged {
            worst = worst.max(sim.world.last_exchange_state.unwrap().vx.abs());
        }
    }
    (worst, sim.world.fallen)
}

#[test]
fn eq30_leaves_a_push_in_the_gait_and_the_deadbeat_extension_removes_it() {
    // Documented finding (docs/paper-notes.md): with S'_x = c'_x and Eq. (29), the
    // sagittal velocity at the exchange is only marginally stable; a forward push while
    // walking in place leaves the robot walking forward. The extension converges.
    let (symmetric, fell_s) = velocity_error_after_push(SagittalStepStrategy::Symmetric);
    let (deadbeat, fell_d) = velocity_error_after_push(SagittalStepStrategy::NextStepDeadbeat);
    assert!(!fell_s && !fell_d);
    assert!(symmetric > 0.1, "Eq. 30 keeps {symmetric} m/s");
    assert!(deadbeat < 1e-3, "the deadbeat step leaves {deadbeat} m/s");
}

#[test]
fn noise_and_latency_degrade_gracefully() {
    // 3 ticks of sensor delay compensated by l = 0.03 s, ±5 mm / ±5 cm/s noise: still
    // walks for a minute without falling and tracks the command on average.
    let config = FootstepConfig {
        latency: 0.03,
        ..FootstepConfig::default()
    };
    let command = Command::new(0.5, 0.0, 0.0);
    let sensor = Sensor::new(3, 0.005, 0.05, 7);
    let mut sim = Simulation::new(
        WalkerKind::CaptureStep,
        &config,
        WorldLimits::matching(&config),
        command,
        sensor,
        2.0,
    )
    .unwrap();
    let mut sum = 0.0f64;
    let ticks = 6000;
    for _ in 0..ticks {
        sim.tick(None);
        assert!(!sim.world.fallen);
        sum += sim.walker.last().unwrap().amplitude.x as f64;
    }
    let mean = sum / ticks as f64;
    assert!((mean - 0.5).abs() < 0.1, "mean A_x {mean}");
}
