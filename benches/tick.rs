//! Host timing of one control cycle. Budget: ≤ 2 µs per tick on the host.
//!
//! `cargo bench --bench tick`
//! - `tick/steady_walk`: walking at V̌ = (0.4, 0.1, 0.2), tick after tick;
//! - `tick/after_push`: the tick right after a push (the balance controller's busiest
//!   case: the predictive filter blends a large deviation, the step time and footstep
//!   are recomputed from a disturbed state), from the same snapshot each time;
//! - `footstep/update`: Footstep Control (Algorithm 6.1) alone.

use capture_step::synthetic::{SyntheticRobot, TiltBump};
use capture_step_core::footstep::{FootstepConfig, FootstepController, FootstepInput};
use capture_step_core::types::ComState;
use capture_step_core::{Command, Config, Controller, Side};
use criterion::{BatchSize, Criterion, black_box, criterion_group, criterion_main};

fn walking(ticks: usize, bump: Option<TiltBump>) -> (Controller, SyntheticRobot) {
    let mut controller = Controller::new(&Config::default()).expect("default config is valid");
    let mut robot = SyntheticRobot::new(0.01, 7);
    robot.bump = bump;
    controller.set_walking(true);
    controller.set_command(Command::new(0.4, 0.1, 0.2));
    for _ in 0..ticks {
        let s = robot.sensors();
        let t = controller.tick(&s);
        robot.actuate(&t);
    }
    (controller, robot)
}

fn tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("tick");
    let (mut controller, mut robot) = walking(500, None);
    group.bench_function("steady_walk", |b| {
        b.iter(|| {
            let s = robot.sensors();
            let t = controller.tick(black_box(&s));
            robot.actuate(&t);
            t
        })
    });
    // Snapshot just before the peak of a strong tilt bump.
    let bump = TiltBump {
        start: 5.0,
        duration: 0.2,
        roll: 0.08,
        pitch: 0.1,
    };
    let (pushed, mut robot) = walking(508, Some(bump));
    let sensors = robot.sensors();
    group.bench_function("after_push", |b| {
        b.iter_batched(
            || pushed.clone(),
            |mut c| c.tick(black_box(&sensors)),
            BatchSize::SmallInput,
        )
    });
    group.finish();

    let footstep_config = FootstepConfig::default();
    let mut footstep = FootstepController::new(&footstep_config).expect("default config is valid");
    let com = ComState {
        x: 0.02,
        vx: 0.25,
        y: 0.18,
        vy: -0.12,
    };
    c.bench_function("footstep/update", |b| {
        b.iter(|| {
            footstep.update(
                &footstep_config,
                &FootstepInput {
                    command: Command::new(0.5, 0.0, 0.0),
                    measured: *black_box(&com),
                    measured_support: Side::Right,
                    dt: 0.01,
                    executed_exchange: None,
                    closed_loop: true,
                },
            )
        })
    });
}

criterion_group!(benches, tick);
criterion_main!(benches);
