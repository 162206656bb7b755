//! Synthetic open-loop logs from the pendulum world (`capture_step::pendulum_world`).
//!
//! The world walks open loop (A = V̌, T = Ť: the nominal gait of the configured
//! parameters) with a perfect sensor, so its CoM follows the LIPM about the support
//! ankle exactly; the log then gets its own measurement noise, outlier spikes and a
//! constant CoM offset, none of which the walker sees.
//!
//! A configuration with `sagittal_pendulum_constant` ≠ 0 walks a world whose axes have
//! their own pendulum constants ([`SagittalWorld`]): the pendulum world itself has one
//! C for both axes.
#![allow(dead_code)]

use capture_step::pendulum_world::experiment::{Simulation, WalkerKind};
use capture_step::pendulum_world::walkers::{Measurement, OpenLoopWalker, Sensor, Walker};
use capture_step::pendulum_world::{PendulumWorld, TickReport, WorldCommand, WorldLimits};
use capture_step_core::footstep::{FootstepConfig, FootstepInput, lipm};
use capture_step_core::joints::Side;
use capture_step_core::types::{ComState, Command, Zmp};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use std::fmt::Write;

/// What is added to the log (not seen by the walker).
#[derive(Clone, Copy, Debug)]
pub struct Disturbance {
    /// Seed of the noise and spikes.
    pub seed: u64,
    /// Standard deviation of the position noise, m.
    pub position_std: f64,
    /// Standard deviation of the velocity noise, m/s.
    pub velocity_std: f64,
    /// Magnitude of the velocity spikes (random sign, both axes), m/s.
    pub spike: f64,
    /// Rows after each support exchange that get a spike.
    pub spike_rows: usize,
    /// Constant offset added to the logged CoM position (x, y), m.
    pub offset: [f64; 2],
    /// The logged velocity is the true one this many rows ago (a velocity estimator's
    /// lag, e.g. 2 for the core's 5-sample window).
    pub velocity_delay_rows: usize,
    /// A smooth motion that is not the pendulum's (amplitude m, frequency Hz), added to
    /// both positions (x with sin, y with cos) and, differentiated, to the velocities:
    /// a model misfit that is consistent between the channels, like a real robot's
    /// swinging legs, far above the noise when the noise is small.
    pub wobble: [f64; 2],
}

impl Disturbance {
    /// The issue's disturbance: 2 mm, 2 cm/s, ±0.5 m/s on the first three rows.
    pub fn issue(seed: u64, offset: [f64; 2]) -> Self {
        Disturbance {
            seed,
            position_std: 0.002,
            velocity_std: 0.02,
            spike: 0.5,
            spike_rows: 3,
            offset,
            velocity_delay_rows: 0,
            wobble: [0.0, 0.0],
        }
    }

    /// Nothing added.
    pub fn none() -> Self {
        Disturbance {
            seed: 1,
            position_std: 0.0,
            velocity_std: 0.0,
            spike: 0.0,
            spike_rows: 0,
            offset: [0.0, 0.0],
            velocity_delay_rows: 0,
            wobble: [0.0, 0.0],
        }
    }
}

/// A generated log.
pub struct Generated {
    /// The CSV text.
    pub csv: String,
    /// The world's true support-exchange instants, s.
    pub exchange_times: Vec<f64>,
    /// The largest |ZMP offset| the ankle applied, m (≈ 0: the gait is nominal).
    pub max_zmp: f64,
    /// True if the world's fall criterion held at some point.
    pub fell: bool,
    /// The world's true footsteps: the new support foot minus the old (world frame,
    /// m), with the old support's λ.
    pub footsteps: Vec<([f64; 2], f64)>,
    /// The world's true sagittal CoM position relative to the old support foot at
    /// every exchange (the end-of-step location), m.
    pub exchange_x: Vec<f64>,
}

/// The second parameter set of the issue: C = 3.5, α = 0.05, δ = 0.07, ω = 0.12,
/// σ = 0.08 (the smallest step width lowered below 2δ so the config validates).
pub fn far_config() -> FootstepConfig {
    FootstepConfig {
        pendulum_constant: 3.5,
        lateral_apex_distance: 0.05,
        min_lateral_exchange: 0.07,
        max_lateral_exchange: 0.12,
        sagittal_exchange: 0.08,
        min_step_width: 0.10,
        ..FootstepConfig::default()
    }
}

/// The sagittal axis of a world with one pendulum constant per axis.
///
/// The pendulum world has one C for both axes, but its axes never interact: each
/// propagates on its own about its own ZMP coordinate (`propagate_axis`), the
/// footstep is clipped per axis, and the exchange instant depends only on the
/// commanded step time and the time in step. So a second world with C = C_x, driven by
/// the same commands, exchanges on the same ticks, and after every tick the main
/// world (C = C_y) takes over its sagittal state and it takes over the main world's
/// lateral one: the main world is then, tick by tick, a world with C_x on the x axis
/// and C_y on the y axis.
pub struct SagittalWorld {
    /// The world whose x axis is used (`limits.pendulum_constant` = C_x).
    pub world: PendulumWorld,
}

impl SagittalWorld {
    /// A copy of `main` with the pendulum constant `c_x`.
    pub fn new(main: &PendulumWorld, c_x: f64) -> Self {
        let limits = WorldLimits {
            pendulum_constant: c_x,
            ..main.limits
        };
        let mut world = PendulumWorld::new(limits, main.com_in_support_frame(), main.support);
        world.com_position = main.com_position;
        world.com_velocity = main.com_velocity;
        world.support_foot = main.support_foot;
        SagittalWorld { world }
    }

    /// Advances both worlds by one tick under `command` and exchanges their axes; the
    /// report is `main`'s with this world's sagittal ZMP. Each world's fall criterion
    /// judges one axis with the other's C: `main.fallen` is set if either held.
    pub fn advance(
        &mut self,
        main: &mut PendulumWorld,
        command: &WorldCommand,
        dt: f64,
    ) -> TickReport {
        let mut report = main.advance(command, dt, None);
        let sagittal = self.world.advance(command, dt, None);
        assert!(
            self.world.support == main.support && self.world.steps == main.steps,
            "the two worlds exchange support together"
        );
        let (x, y) = (&mut self.world, main);
        y.com_position[0] = x.com_position[0];
        y.com_velocity[0] = x.com_velocity[0];
        y.support_foot[0] = x.support_foot[0];
        x.com_position[1] = y.com_position[1];
        x.com_velocity[1] = y.com_velocity[1];
        x.support_foot[1] = y.support_foot[1];
        if let (Some(state), Some(other)) = (&mut y.last_exchange_state, x.last_exchange_state) {
            state.x = other.x;
            state.vx = other.vx;
        }
        y.fallen |= x.fallen;
        report.zmp[0] = sagittal.zmp[0];
        report
    }
}

/// [`OpenLoopWalker::tick`] with the stiff-ankle law on each axis's own pendulum
/// constant (the walker's law back-predicts the nominal orbit with one C, so for a
/// configuration with a sagittal pendulum constant its sagittal ZMP would not be 0 on
/// the nominal orbit).
fn open_loop_tick_per_axis(
    walker: &mut OpenLoopWalker,
    m: &Measurement,
    ankle: &ComState,
) -> WorldCommand {
    let cfg = walker.config;
    let out = walker.controller.update(
        &cfg,
        &FootstepInput {
            command: walker.command,
            measured: m.com,
            measured_support: m.support,
            dt: cfg.control_period,
            executed_exchange: m.executed_exchange,
            closed_loop: false,
        },
    );
    let constants = cfg.shape().constants();
    let nominal = lipm::predict(
        constants,
        &out.nominal,
        &Zmp::default(),
        -out.nominal_step_time,
    );
    let ex = (ankle.x - nominal.x) + (ankle.vx - nominal.vx) / constants.sagittal;
    let ey = (ankle.y - nominal.y) + (ankle.vy - nominal.vy) / constants.lateral;
    WorldCommand {
        zmp: [
            (walker.ankle_gain * ex) as f64,
            (walker.ankle_gain * ey) as f64,
        ],
        step_time: out.step_time as f64,
        footstep: [out.footstep.x as f64, out.footstep.y as f64],
    }
}

/// The commands of the synthetic logs: in place, forward, backward, sideways both ways.
pub const COMMANDS: [[f32; 3]; 6] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [-0.5, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, -0.6, 0.0],
    [0.6, 0.0, 0.0],
];

/// Walks `seconds` under `command` and writes the log (extra columns, shuffled order).
pub fn generate(
    config: &FootstepConfig,
    command: [f32; 3],
    seconds: f64,
    disturbance: &Disturbance,
) -> Generated {
    generate_with(config, command, seconds, disturbance, [1.0, 1.0], false)
}

/// [`generate`], with the walker's footstep (relative to the CoM) scaled by
/// `footstep_scale` (x, y) before the world realises it — a motion generator that
/// steps differently from what footstep control assumes — and, if `foot_columns`, the
/// swing foot's position in the support frame logged as `foot_x`, `foot_y`,
/// `foot_yaw` (the pendulum world's swing foot rests where it was the support until
/// it lands; position noise as the CoM's).
pub fn generate_with(
    config: &FootstepConfig,
    command: [f32; 3],
    seconds: f64,
    disturbance: &Disturbance,
    footstep_scale: [f64; 2],
    foot_columns: bool,
) -> Generated {
    generate_scheduled(
        config,
        command,
        &[],
        seconds,
        disturbance,
        footstep_scale,
        foot_columns,
    )
}

/// [`generate_with`], with the walker's command changed to `schedule[i].1` from time
/// `schedule[i].0` on (in time order) — within one continuous walk.
pub fn generate_scheduled(
    config: &FootstepConfig,
    command: [f32; 3],
    schedule: &[(f64, [f32; 3])],
    seconds: f64,
    disturbance: &Disturbance,
    footstep_scale: [f64; 2],
    foot_columns: bool,
) -> Generated {
    let mut command = Command::new(command[0], command[1], command[2]);
    let mut pending = schedule.iter().peekable();
    let limits = WorldLimits::matching(config);
    let mut sim = Simulation::new(
        WalkerKind::OpenLoop,
        config,
        limits,
        command,
        Sensor::perfect(),
        OpenLoopWalker::DEFAULT_ANKLE_GAIN,
    )
    .expect("valid test configuration");
    let mut sagittal = (config.sagittal_pendulum_constant != 0.0)
        .then(|| SagittalWorld::new(&sim.world, config.sagittal_pendulum_constant as f64));
    let mut rng = StdRng::seed_from_u64(disturbance.seed);
    let pos = Normal::new(0.0, disturbance.position_std).expect("finite std");
    let vel = Normal::new(0.0, disturbance.velocity_std).expect("finite std");
    let mut csv =
        String::from("cmd_yaw,support,time,zmp_x,com_vy,com_x,note,com_y,cmd_x,com_vx,cmd_y,zmp_y");
    csv.push_str(if foot_columns {
        ",foot_x,foot_y,foot_yaw\n"
    } else {
        "\n"
    });
    let mut footsteps = Vec::new();
    let mut exchange_x = Vec::new();
    // Before the first exchange the swing foot is placed nominally beside the support.
    let mut other_foot = [
        0.0,
        -(sim.world.support.sign() as f64) * 2.0 * config.min_lateral_exchange as f64,
    ];
    let mut exchange_times = Vec::new();
    let mut max_zmp: f64 = 0.0;
    let mut rows_on_support = usize::MAX / 2;
    let mut last_support = sim.world.support;
    let mut last_zmp = [0.0f64; 2];
    let ticks = (seconds / sim.dt) as usize;
    let mut velocities: std::collections::VecDeque<[f64; 2]> = Default::default();
    for _ in 0..ticks {
        while let Some((t, c)) = pending.peek() {
            if sim.world.time + 1e-9 < *t {
                break;
            }
            command = Command::new(c[0], c[1], c[2]);
            if let Walker::OpenLoop(w) = &mut sim.walker {
                w.command = command;
            }
            pending.next();
        }
        let w = &sim.world;
        if w.support != last_support {
            rows_on_support = 0;
            last_support = w.support;
        }
        velocities.push_back(w.com_velocity);
        while velocities.len() > disturbance.velocity_delay_rows + 1 {
            velocities.pop_front();
        }
        let velocity = velocities.front().copied().unwrap_or(w.com_velocity);
        let mut state = [
            w.com_position[0] - w.support_foot[0] + disturbance.offset[0],
            velocity[0],
            w.com_position[1] - w.support_foot[1] + disturbance.offset[1],
            velocity[1],
        ];
        if disturbance.wobble[0] > 0.0 {
            let [a, f] = disturbance.wobble;
            let w = 2.0 * std::f64::consts::PI * f;
            let phase = w * sim.world.time;
            let (s, c) = (libm::sin(phase), libm::cos(phase));
            state[0] += a * s;
            state[1] += a * w * c;
            state[2] += a * c;
            state[3] -= a * w * s;
        }
        if disturbance.position_std > 0.0 {
            state[0] += pos.sample(&mut rng);
            state[2] += pos.sample(&mut rng);
        }
        if disturbance.velocity_std > 0.0 {
            state[1] += vel.sample(&mut rng);
            state[3] += vel.sample(&mut rng);
        }
        if rows_on_support < disturbance.spike_rows {
            for v in [1, 3] {
                let sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
                state[v] += sign * disturbance.spike;
            }
        }
        let support = match w.support {
            Side::Right => 1,
            Side::Left => -1,
        };
        write!(
            csv,
            "{},{},{:.6},{:.6},{:.7},{:.7},x,{:.7},{},{:.7},{},{:.6}",
            command.yaw,
            support,
            w.time,
            last_zmp[0],
            state[3],
            state[0],
            state[2],
            command.x,
            state[1],
            command.y,
            last_zmp[1]
        )
        .expect("write to string");
        if foot_columns {
            let mut foot = [
                other_foot[0] - w.support_foot[0],
                other_foot[1] - w.support_foot[1],
            ];
            if disturbance.position_std > 0.0 {
                foot[0] += pos.sample(&mut rng);
                foot[1] += pos.sample(&mut rng);
            }
            write!(csv, ",{:.7},{:.7},0", foot[0], foot[1]).expect("write to string");
        }
        csv.push('\n');
        rows_on_support += 1;
        let before = (sim.world.support_foot, sim.world.support.sign() as f64);
        let m = sim.measurement();
        let truth = sim.world.com_in_support_frame();
        let mut wc = match (&sagittal, &mut sim.walker) {
            (Some(_), Walker::OpenLoop(walker)) => open_loop_tick_per_axis(walker, &m, &truth),
            _ => sim.walker.tick(&m, &truth),
        };
        wc.footstep[0] *= footstep_scale[0];
        wc.footstep[1] *= footstep_scale[1];
        let report = match sagittal.as_mut() {
            Some(s) => s.advance(&mut sim.world, &wc, sim.dt),
            None => sim.world.advance(&wc, sim.dt, None),
        };
        if report.exchanged {
            other_foot = before.0;
            let after = sim.world.support_foot;
            footsteps.push(([after[0] - before.0[0], after[1] - before.0[1]], before.1));
            if let Some(state) = sim.world.last_exchange_state {
                exchange_x.push(state.x as f64 + after[0] - before.0[0]);
            }
        }
        last_zmp = report.zmp;
        max_zmp = max_zmp.max(report.zmp[0].abs()).max(report.zmp[1].abs());
        if report.exchanged {
            if let Some(age) = sim.world.last_exchange_age {
                exchange_times.push(sim.world.time - age);
            }
        }
    }
    Generated {
        csv,
        exchange_times,
        max_zmp,
        fell: sim.world.fallen,
        footsteps,
        exchange_x,
    }
}

/// Writes the logs of every command in [`COMMANDS`] into `dir`; returns their paths
/// and the generated data.
pub fn write_logs(
    dir: &std::path::Path,
    tag: &str,
    config: &FootstepConfig,
    seconds: f64,
    disturbance: &Disturbance,
) -> Vec<(std::path::PathBuf, Generated)> {
    COMMANDS
        .iter()
        .enumerate()
        .map(|(i, cmd)| {
            let d = Disturbance {
                seed: disturbance.seed.wrapping_mul(31).wrapping_add(i as u64),
                ..*disturbance
            };
            let g = generate(config, *cmd, seconds, &d);
            let path = dir.join(format!("{tag}-{i}.csv"));
            std::fs::write(&path, &g.csv).expect("write the log");
            (path, g)
        })
        .collect()
}

/// Relative error |fit − truth| / |truth|.
pub fn relative_error(fit: f64, truth: f64) -> f64 {
    (fit - truth).abs() / truth.abs()
}
