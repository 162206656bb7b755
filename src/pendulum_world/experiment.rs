//! The push-recovery experiment: for each direction, the largest push Δċ survived at
//! ≥ 95 % of random push phases, for the open-loop gait, the capture-step controller,
//! and the capturability bound of the same pendulum.

use super::capturability::CaptureRegions;
use super::walkers::{self, CaptureStepWalker, Measurement, OpenLoopWalker, Sensor, Walker};
use super::{PendulumWorld, Push, TickReport, WorldLimits};
use capture_step_core::ConfigError;
use capture_step_core::footstep::{Command, Exchange, FootstepConfig, reference};
use capture_step_core::joints::Side;

/// A push direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Direction {
    /// +x.
    Forward,
    /// −x.
    Backward,
    /// +y.
    Left,
    /// −y.
    Right,
}

impl Direction {
    /// All four, in report order.
    pub const ALL: [Direction; 4] = [
        Direction::Forward,
        Direction::Backward,
        Direction::Left,
        Direction::Right,
    ];

    /// The unit vector (x, y).
    pub fn unit(self) -> [f64; 2] {
        match self {
            Direction::Forward => [1.0, 0.0],
            Direction::Backward => [-1.0, 0.0],
            Direction::Left => [0.0, 1.0],
            Direction::Right => [0.0, -1.0],
        }
    }

    /// Lower-case name, as in the JSON report.
    pub fn name(self) -> &'static str {
        match self {
            Direction::Forward => "forward",
            Direction::Backward => "backward",
            Direction::Left => "left",
            Direction::Right => "right",
        }
    }
}

/// Which walker.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WalkerKind {
    /// Nominal steps with a stiff ankle.
    OpenLoop,
    /// The capture-step controller.
    CaptureStep,
}

/// A world, a walker and the sensor between them.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The world.
    pub world: PendulumWorld,
    /// The walker.
    pub walker: Walker,
    /// The sensor.
    pub sensor: Sensor,
    /// The control period, s.
    pub dt: f64,
}

impl Simulation {
    /// A simulation starting at the nominal start of a step on the right foot.
    pub fn new(
        kind: WalkerKind,
        config: &FootstepConfig,
        limits: WorldLimits,
        command: Command,
        sensor: Sensor,
        ankle_gain: f32,
    ) -> Result<Self, ConfigError> {
        let walker = match kind {
            WalkerKind::OpenLoop => {
                Walker::OpenLoop(OpenLoopWalker::new(config, command, ankle_gain)?)
            }
            WalkerKind::CaptureStep => {
                Walker::CaptureStep(CaptureStepWalker::new(config, command)?)
            }
        };
        let start = walkers::nominal_step_start(config, &command.sanitized(), Side::Right);
        Ok(Simulation {
            world: PendulumWorld::new(limits, start, Side::Right),
            walker,
            sensor,
            dt: config.control_period as f64,
        })
    }

    /// What the controller sees now.
    pub fn measurement(&mut self) -> Measurement {
        let truth = Measurement {
            com: self.world.com_in_support_frame(),
            support: self.world.support,
            executed_exchange: self.world.last_exchange_age.map(|age| Exchange {
                support: self.world.support,
                age: age as f32,
            }),
        };
        self.sensor.observe(truth)
    }

    /// One control tick: measure, command, advance the world (with an optional push).
    pub fn tick(&mut self, push: Option<Push>) -> TickReport {
        let m = self.measurement();
        let truth = self.world.com_in_support_frame();
        let command = self.walker.tick(&m, &truth);
        self.world.advance(&command, self.dt, push)
    }
}

/// SplitMix64, for reproducible push phases.
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next number in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The experiment's settings.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// Controller configuration (both walkers).
    pub config: FootstepConfig,
    /// The world.
    pub limits: WorldLimits,
    /// The walking command during the pushes.
    pub command: Command,
    /// Number of random push phases.
    pub phases: usize,
    /// Seed of the push phases.
    pub seed: u64,
    /// Walking time before the push window, s.
    pub settle_time: f64,
    /// Time after the push that must pass without a fall, s.
    pub horizon: f64,
    /// Grid of the push search, m/s.
    pub grid_step: f64,
    /// Largest push tried, m/s.
    pub max_push: f64,
    /// Survival fraction required.
    pub required_fraction: f64,
    /// The sensor.
    pub sensor: Sensor,
    /// The open-loop walker's ankle gain.
    pub ankle_gain: f32,
}

impl Experiment {
    /// The experiment of the README: walking in place, 200 phases over a gait cycle,
    /// 0.01 m/s grid, 95 %, 4 s without a fall.
    pub fn standard(config: FootstepConfig) -> Self {
        Experiment {
            limits: WorldLimits::matching(&config),
            config,
            command: Command::default(),
            phases: 200,
            seed: 0x5eed_2020,
            settle_time: 3.0,
            horizon: 4.0,
            grid_step: 0.01,
            max_push: 3.0,
            required_fraction: 0.95,
            sensor: Sensor::perfect(),
            ankle_gain: OpenLoopWalker::DEFAULT_ANKLE_GAIN,
        }
    }

    /// The duration of one gait cycle (two nominal steps), s.
    pub fn cycle_duration(&self) -> f64 {
        let shape = self.config.shape();
        let cmd = self.command.sanitized();
        (reference::nominal_step_duration(&shape, &cmd, Side::Left)
            + reference::nominal_step_duration(&shape, &cmd, Side::Right)) as f64
    }

    /// The push phases: times into the push window (one gait cycle), s.
    pub fn push_phases(&self) -> Vec<f64> {
        let mut rng = SplitMix64(self.seed);
        let cycle = self.cycle_duration();
        (0..self.phases).map(|_| rng.next_f64() * cycle).collect()
    }

    /// One snapshot per tick over the push window, after settling.
    pub fn snapshots(&self, kind: WalkerKind) -> Result<Vec<Simulation>, ConfigError> {
        let mut sim = Simulation::new(
            kind,
            &self.config,
            self.limits,
            self.command,
            self.sensor.clone(),
            self.ankle_gain,
        )?;
        let dt = sim.dt;
        let settle_ticks = (self.settle_time / dt).round() as usize;
        for _ in 0..settle_ticks {
            sim.tick(None);
        }
        let window = (self.cycle_duration() / dt).ceil() as usize + 1;
        let mut out = Vec::with_capacity(window);
        for _ in 0..window {
            out.push(sim.clone());
            sim.tick(None);
        }
        Ok(out)
    }

    /// Whether `snapshot`, pushed by `magnitude` m/s in `direction` at `phase` s into the
    /// window, walks for the horizon without falling.
    pub fn survives(
        &self,
        snapshots: &[Simulation],
        phase: f64,
        direction: Direction,
        magnitude: f64,
    ) -> bool {
        let Some(first) = snapshots.first() else {
            return false;
        };
        let dt = first.dt;
        let index = ((phase / dt).floor() as usize).min(snapshots.len() - 1);
        let mut sim = snapshots[index].clone();
        if sim.world.fallen {
            return false;
        }
        let u = direction.unit();
        let push = Push {
            offset: (phase - index as f64 * dt).clamp(0.0, dt),
            delta_velocity: [u[0] * magnitude, u[1] * magnitude],
        };
        sim.tick(Some(push));
        let ticks = (self.horizon / dt).round() as usize;
        for _ in 0..ticks {
            if sim.world.fallen {
                return false;
            }
            sim.tick(None);
        }
        !sim.world.fallen
    }

    /// Whether the fraction of phases that survive a push reaches the required
    /// fraction. Stops as soon as too many phases have failed.
    pub fn passes(
        &self,
        snapshots: &[Simulation],
        phases: &[f64],
        direction: Direction,
        magnitude: f64,
    ) -> bool {
        let allowed_failures =
            ((1.0 - self.required_fraction) * phases.len() as f64).floor() as usize;
        let mut failures = 0;
        for &p in phases {
            if !self.survives(snapshots, p, direction, magnitude) {
                failures += 1;
                if failures > allowed_failures {
                    return false;
                }
            }
        }
        true
    }

    /// The exact fraction of phases that survive a push (every phase simulated).
    pub fn survival_fraction(
        &self,
        snapshots: &[Simulation],
        phases: &[f64],
        direction: Direction,
        magnitude: f64,
    ) -> f64 {
        let survived = phases
            .iter()
            .filter(|&&p| self.survives(snapshots, p, direction, magnitude))
            .count();
        survived as f64 / phases.len().max(1) as f64
    }

    /// The survival fraction against push magnitude, every `step` m/s from `step` to
    /// `max` (for the plots).
    pub fn survival_curve(
        &self,
        kind: WalkerKind,
        direction: Direction,
        step: f64,
        max: f64,
    ) -> Result<Vec<(f64, f64)>, ConfigError> {
        let snapshots = self.snapshots(kind)?;
        let phases = self.push_phases();
        let mut out = vec![(0.0, 1.0)];
        let mut k = 1;
        while k as f64 * step <= max + 1e-9 {
            let magnitude = k as f64 * step;
            let fraction = self.survival_fraction(&snapshots, &phases, direction, magnitude);
            out.push((magnitude, fraction));
            k += 1;
            if fraction == 0.0 {
                break;
            }
        }
        Ok(out)
    }

    /// The CoM and feet over time around one push at `phase` s into the push window
    /// (for the plots): one sample per tick from the start of the window until
    /// `duration` s after the push.
    pub fn push_trace(
        &self,
        kind: WalkerKind,
        direction: Direction,
        magnitude: f64,
        phase: f64,
        duration: f64,
    ) -> Result<Vec<TraceSample>, ConfigError> {
        let snapshots = self.snapshots(kind)?;
        let Some(first) = snapshots.first() else {
            return Ok(Vec::new());
        };
        let dt = first.dt;
        let index = ((phase / dt).floor() as usize).min(snapshots.len() - 1);
        let mut sim = snapshots[0].clone();
        let push_tick = index;
        let u = direction.unit();
        let ticks = push_tick + (duration / dt).round() as usize;
        let mut out = Vec::with_capacity(ticks);
        for tick in 0..ticks {
            let push = (tick == push_tick).then(|| Push {
                offset: (phase - index as f64 * dt).clamp(0.0, dt),
                delta_velocity: [u[0] * magnitude, u[1] * magnitude],
            });
            if !sim.world.fallen {
                sim.tick(push);
            }
            let w = &sim.world;
            out.push(TraceSample {
                time: (tick + 1) as f64 * dt - phase,
                com_position: w.com_position,
                com_velocity: w.com_velocity,
                support_foot: w.support_foot,
                fallen: w.fallen,
            });
        }
        Ok(out)
    }

    /// The largest push on the grid survived at the required fraction of phases. The
    /// search walks up the grid and stops after five failing grid points in a row.
    pub fn largest_survived(
        &self,
        kind: WalkerKind,
        direction: Direction,
    ) -> Result<f64, ConfigError> {
        let snapshots = self.snapshots(kind)?;
        let phases = self.push_phases();
        let mut best = 0.0;
        let mut failing_in_a_row = 0;
        let mut k = 1;
        while k as f64 * self.grid_step <= self.max_push + 1e-9 {
            let magnitude = k as f64 * self.grid_step;
            if self.passes(&snapshots, &phases, direction, magnitude) {
                best = magnitude;
                failing_in_a_row = 0;
            } else {
                failing_in_a_row += 1;
                if failing_in_a_row >= 5 {
                    break;
                }
            }
            k += 1;
        }
        Ok(best)
    }

    /// Per phase, the largest push after which the state is still ∞-step capturable
    /// (bisection to 1e-4 m/s), from the capture-step walker's undisturbed gait.
    pub fn capturable_push_per_phase(&self, direction: Direction) -> Result<Vec<f64>, ConfigError> {
        let snapshots = self.snapshots(WalkerKind::CaptureStep)?;
        let regions = CaptureRegions::new(&self.limits);
        let c = self.limits.pendulum_constant;
        let mut out = Vec::with_capacity(self.phases);
        for phase in self.push_phases() {
            let dt = snapshots[0].dt;
            let index = ((phase / dt).floor() as usize).min(snapshots.len() - 1);
            let mut sim = snapshots[index].clone();
            let offset = (phase - index as f64 * dt).clamp(0.0, dt);
            let m = sim.measurement();
            let truth = sim.world.com_in_support_frame();
            let command = sim.walker.tick(&m, &truth);
            sim.world.advance(&command, offset, None);
            let w = &sim.world;
            let xi = w.capture_point();
            let delay = (self.limits.min_step_duration - w.time_in_step).max(0.0);
            let u = direction.unit();
            let ok = |mag: f64| {
                regions.capturable(
                    [xi[0] + u[0] * mag / c, xi[1] + u[1] * mag / c],
                    w.support,
                    delay,
                )
            };
            let (mut lo, mut hi) = (0.0, 20.0);
            if !ok(lo) {
                out.push(0.0);
                continue;
            }
            while hi - lo > 1e-4 {
                let mid = 0.5 * (lo + hi);
                if ok(mid) { lo = mid } else { hi = mid }
            }
            out.push(lo);
        }
        Ok(out)
    }

    /// The capturability bound on the grid: the largest grid push that leaves the state
    /// capturable at the required fraction of phases.
    pub fn capturability_limit(&self, direction: Direction) -> Result<f64, ConfigError> {
        let mut per_phase = self.capturable_push_per_phase(direction)?;
        per_phase.sort_by(|a, b| b.total_cmp(a));
        let needed = (self.required_fraction * per_phase.len() as f64).ceil() as usize;
        let value = per_phase
            .get(needed.saturating_sub(1))
            .copied()
            .unwrap_or(0.0);
        Ok((value / self.grid_step + 1e-9).floor() * self.grid_step)
    }

    /// Runs everything, in parallel over the directions and walkers.
    pub fn run(&self) -> Result<Report, ConfigError> {
        let results: Vec<Result<(Direction, DirectionResult), ConfigError>> =
            std::thread::scope(|s| {
                let handles: Vec<_> = Direction::ALL
                    .iter()
                    .map(|&d| {
                        s.spawn(
                            move || -> Result<(Direction, DirectionResult), ConfigError> {
                                Ok((
                                    d,
                                    DirectionResult {
                                        open_loop: self
                                            .largest_survived(WalkerKind::OpenLoop, d)?,
                                        capture_step: self
                                            .largest_survived(WalkerKind::CaptureStep, d)?,
                                        capturability_limit: self.capturability_limit(d)?,
                                    },
                                ))
                            },
                        )
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| {
                        h.join()
                            .unwrap_or_else(|_| panic!("experiment thread panicked"))
                    })
                    .collect()
            });
        let mut report = Report::default();
        for r in results {
            let (d, v) = r?;
            report.set(d, v);
        }
        Ok(report)
    }
}

/// One tick of a push trace (world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceSample {
    /// Time since the push, s (negative before it).
    pub time: f64,
    /// CoM position, m.
    pub com_position: [f64; 2],
    /// CoM velocity, m/s.
    pub com_velocity: [f64; 2],
    /// Support foot position, m.
    pub support_foot: [f64; 2],
    /// True once the fall criterion held (the trace then stops moving).
    pub fallen: bool,
}

/// The three figures of one direction, m/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DirectionResult {
    /// Largest push the open-loop gait survives at ≥ 95 % of phases.
    pub open_loop: f64,
    /// The same for capture steps.
    pub capture_step: f64,
    /// The capturability bound.
    pub capturability_limit: f64,
}

/// The report of the whole experiment.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Report {
    /// Forward pushes.
    pub forward: DirectionResult,
    /// Backward pushes.
    pub backward: DirectionResult,
    /// Pushes to the left.
    pub left: DirectionResult,
    /// Pushes to the right.
    pub right: DirectionResult,
}

impl Report {
    /// The result of one direction.
    pub fn get(&self, d: Direction) -> DirectionResult {
        match d {
            Direction::Forward => self.forward,
            Direction::Backward => self.backward,
            Direction::Left => self.left,
            Direction::Right => self.right,
        }
    }

    fn set(&mut self, d: Direction, v: DirectionResult) {
        match d {
            Direction::Forward => self.forward = v,
            Direction::Backward => self.backward = v,
            Direction::Left => self.left = v,
            Direction::Right => self.right = v,
        }
    }

    /// The one-line JSON object of the README.
    pub fn to_json(&self) -> String {
        let parts: Vec<String> = Direction::ALL
            .iter()
            .map(|&d| {
                let r = self.get(d);
                format!(
                    "\"{}\": {{\"open_loop\": {:.2}, \"capture_step\": {:.2}, \"capturability_limit\": {:.2}}}",
                    d.name(),
                    r.open_loop,
                    r.capture_step,
                    r.capturability_limit
                )
            })
            .collect();
        format!("{{{}}}", parts.join(", "))
    }
}
