//! The mission in the pendulum world: capture steps more than double the pushes the
//! open-loop gait survives, in every direction, and come within reach of the
//! capturability bound. Runs the README's experiment (200 phases) in full.

use capture_step::pendulum_world::experiment::{
    Direction, Experiment, Simulation, SplitMix64, WalkerKind,
};
use capture_step::pendulum_world::walkers::{Sensor, ZmpRealisation};
use capture_step::pendulum_world::{Push, WorldLimits};
use capture_step_core::footstep::{FootstepConfig, SagittalStepStrategy};
use capture_step_core::types::Command;

fn config() -> FootstepConfig {
    FootstepConfig {
        latency: 0.0,
        ..FootstepConfig::default()
    }
}

/// A figure of the experiment as a whole number of grid steps. Every figure the search
/// reports is k·grid for an integer k; anything else is a bug in the search, so this
/// fails instead of rounding.
fn grid_steps(value: f64, grid: f64) -> i64 {
    let k = libm::round(value / grid);
    assert!(
        (value - k * grid).abs() < 1e-9,
        "{value} is not on the {grid} m/s grid"
    );
    k as i64
}

#[test]
fn capture_steps_double_the_open_loop_and_approach_capturability() {
    let experiment = Experiment::standard(config());
    let report = experiment.run().unwrap();
    let grid = experiment.grid_step;
    for d in Direction::ALL {
        let r = report.get(d);
        // Compared on exact grid integers (k·0.01 m/s), not floats with a tolerance: a
        // ratio that reaches its target only after rounding fails. Equality in grid
        // steps is exactly the target ratio and passes.
        let open_loop = grid_steps(r.open_loop, grid);
        let capture_step = grid_steps(r.capture_step, grid);
        let bound = grid_steps(r.capturability_limit, grid);
        assert!(
            open_loop > 0,
            "{d:?}: the open-loop gait survives small pushes"
        );
        assert!(capture_step >= 2 * open_loop, "{d:?}: {r:?}");
        assert!(10 * capture_step >= 7 * bound, "{d:?}: {r:?}");
        // Capturability is an upper bound for every controller.
        assert!(capture_step <= bound && open_loop <= bound, "{d:?}: {r:?}");
    }
    // The pendulum is symmetric fore/aft.
    assert_eq!(report.forward, report.backward);
    // The report states the conditions it ran under.
    let c = report.conditions;
    assert_eq!(
        (c.latency, c.controller_latency, c.noise),
        (0.0, 0.0, [0.0, 0.0])
    );
    assert_eq!(c.command, [0.0, 0.0, 0.0]);
    assert_eq!(c.zmp, ZmpRealisation::Exact);
    assert_eq!(c.phases, 200);
}

#[test]
fn grid_comparison_rejects_off_grid_figures() {
    assert_eq!(grid_steps(0.26, 0.01), 26);
    assert_eq!(grid_steps(2.0 * 0.13, 0.01), 26);
    // 2 × 0.13 = 0.26 on the grid passes `>=`; 0.259 would have passed a float
    // comparison with a 1e-3 margin, and is rejected here.
    assert!(std::panic::catch_unwind(|| grid_steps(0.259, 0.01)).is_err());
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
    // With the horizon floor of Eqs. (27)/(29) (N9) the kept velocity is smaller than
    // with the printed equations (0.066 against 0.18 m/s, 18 s after a 0.3 m/s push)
    // but it stays (docs/paper-notes.md, N3).
    assert!(symmetric > 0.03, "Eq. 30 keeps {symmetric} m/s");
    assert!(deadbeat < 1e-3, "the deadbeat step leaves {deadbeat} m/s");
}

/// Pushes every 2.5 s, cycling forward, left, backward, right, each at a random
/// instant of its 2.5 s slot (SplitMix64, seeded): `(tick, push)`.
fn push_schedule(ticks: usize, dt: f64, sagittal: f64, lateral: f64) -> Vec<(usize, Push)> {
    let mut rng = SplitMix64(0x0bad_5eed);
    let slot = (2.5 / dt).round() as usize;
    let directions = [
        Direction::Forward,
        Direction::Left,
        Direction::Backward,
        Direction::Right,
    ];
    (1..ticks / slot)
        .map(|i| {
            let d = directions[(i - 1) % 4];
            let magnitude = if d.unit()[0] != 0.0 {
                sagittal
            } else {
                lateral
            };
            let u = d.unit();
            let t = (i as f64 + 0.2 + 0.6 * rng.next_f64()) * slot as f64;
            (
                t.floor() as usize,
                Push {
                    offset: (t - t.floor()) * dt,
                    delta_velocity: [u[0] * magnitude, u[1] * magnitude],
                },
            )
        })
        .collect()
}

/// Walks `ticks` ticks with the pushes of `schedule`; returns whether it fell, the mean
/// A_x and the CoM's forward travel (m).
fn walk_with_pushes(
    kind: WalkerKind,
    config: &FootstepConfig,
    command: Command,
    sensor: Sensor,
    ticks: usize,
    schedule: &[(usize, Push)],
) -> (bool, f64, f64) {
    let mut sim = Simulation::new(
        kind,
        config,
        WorldLimits::matching(config),
        command,
        sensor,
        2.0,
    )
    .unwrap();
    let start = sim.world.com_position[0];
    let mut sum = 0.0f64;
    for tick in 0..ticks {
        let push = schedule.iter().find(|(t, _)| *t == tick).map(|&(_, p)| p);
        sim.tick(push);
        if sim.world.fallen {
            return (true, f64::NAN, f64::NAN);
        }
        let out = *sim.walker.last().unwrap();
        let a = out.amplitude.x as f64;
        assert!(
            a.is_finite()
                && a.abs() <= config.max_sagittal_amplitude() as f64
                && out.step_time.is_finite()
                && out.step_time >= 0.0
                && out.step_time <= config.max_step_time,
            "tick {tick}: {out:?}"
        );
        sum += a;
    }
    (false, sum / ticks as f64, sim.world.com_position[0] - start)
}

#[test]
fn noise_and_latency_degrade_gracefully() {
    // 3 ticks of sensor delay compensated by l = 0.03 s, ±5 mm / ±5 cm/s noise, walking
    // at V̌x = 0.5 for a minute, pushed every 2.5 s (forward, left, backward, right in
    // turn) by more than the open-loop gait survives without delay or noise (0.26 and
    // 0.13 m/s): capture steps never fall, every output stays finite and within its
    // limits, and the gait keeps walking forward.
    let config = FootstepConfig {
        latency: 0.03,
        ..FootstepConfig::default()
    };
    let command = Command::new(0.5, 0.0, 0.0);
    let sensor = Sensor::new(3, 0.005, 0.05, 7);
    let ticks = 6000;
    let dt = config.control_period as f64;
    let schedule = push_schedule(ticks, dt, 0.28, 0.15);
    assert_eq!(schedule.len(), 23);
    let (fell, mean_a, travel) = walk_with_pushes(
        WalkerKind::CaptureStep,
        &config,
        command,
        sensor.clone(),
        ticks,
        &schedule,
    );
    assert!(!fell, "capture steps fell under the pushes");
    // Undisturbed under the same sensor: the pushes cost little forward travel.
    let (fell_quiet, quiet_mean_a, quiet_travel) = walk_with_pushes(
        WalkerKind::CaptureStep,
        &config,
        command,
        sensor.clone(),
        ticks,
        &[],
    );
    assert!(!fell_quiet);
    assert!(
        (quiet_mean_a - 0.5).abs() < 0.1,
        "undisturbed mean A_x {quiet_mean_a}"
    );
    // Pushed, it keeps walking forward, though not at the commanded speed: with the
    // paper's sagittal step (Eq. 30) each push leaves its velocity change in the gait
    // (finding N3, `eq30_leaves_a_push_in_the_gait_…` above), so the mean A_x wanders.
    assert!(
        quiet_travel > 5.0 && travel > 0.25 * quiet_travel && mean_a > 0.0,
        "pushed: mean A_x {mean_a}, travel {travel} m; undisturbed: travel {quiet_travel} m"
    );
    // The pushes are not harmless: the open-loop gait under the same conditions falls.
    let (open_loop_fell, _, _) = walk_with_pushes(
        WalkerKind::OpenLoop,
        &config,
        command,
        sensor,
        ticks,
        &schedule,
    );
    assert!(
        open_loop_fell,
        "the open-loop gait survived the same pushes"
    );
}
