//! The push-recovery experiment: for each direction, the largest push Δċ survived at
//! ≥ 95 % of random push phases, for the open-loop gait, the capture-step controller,
//! and the capturability bound of the same pendulum.
//!
//! Optionally ([`Experiment::per_phase`]) also per push phase: the largest push the
//! capture-step walker survives at that phase divided by the capturability bound at that
//! phase (the state at the push), summarised by its median and 5th percentile.
//!
//! The conditions — sensor delay and noise, the controller's latency parameter, the
//! walking command and how the ZMP is realised — are fields of [`Experiment`] and are
//! carried into the [`Report`] and its JSON line ([`Conditions`]).

use super::capturability::CaptureRegions;
use super::walkers::{
    self, CaptureStepWalker, Measurement, OpenLoopWalker, Sensor, Walker, ZmpRealisation,
};
use super::{PendulumWorld, Push, TickReport, WorldLimits};
use capture_step_core::ConfigError;
use capture_step_core::footstep::{FootstepConfig, SagittalStepStrategy, reference};
use capture_step_core::joints::Side;
use capture_step_core::types::Command;
use capture_step_core::types::Exchange;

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
        Self::with_zmp(
            kind,
            config,
            limits,
            command,
            sensor,
            ankle_gain,
            ZmpRealisation::Exact,
        )
    }

    /// [`Simulation::new`] with the capture-step walker's ZMP realised as `zmp` says
    /// (the open-loop walker always uses its ankle law with `ankle_gain`).
    pub fn with_zmp(
        kind: WalkerKind,
        config: &FootstepConfig,
        limits: WorldLimits,
        command: Command,
        sensor: Sensor,
        ankle_gain: f32,
        zmp: ZmpRealisation,
    ) -> Result<Self, ConfigError> {
        let walker = match kind {
            WalkerKind::OpenLoop => {
                Walker::OpenLoop(OpenLoopWalker::new(config, command, ankle_gain)?)
            }
            WalkerKind::CaptureStep => Walker::CaptureStep(CaptureStepWalker::with_zmp(
                config, command, zmp, ankle_gain,
            )?),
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

/// The largest push magnitude in [0, 20] m/s for which `ok` holds, by bisection to
/// 1e-4 m/s (`ok` is monotone: a larger push is never easier); 0 if the unpushed state
/// already fails.
fn bisect_largest(ok: impl Fn(f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (0.0, 20.0);
    if !ok(lo) {
        return 0.0;
    }
    while hi - lo > 1e-4 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) { lo = mid } else { hi = mid }
    }
    lo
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
    /// The open-loop walker's ankle gain (also the capture-step walker's under
    /// [`ZmpRealisation::Ankle`]).
    pub ankle_gain: f32,
    /// How the world realises the capture-step controller's ZMP.
    pub zmp: ZmpRealisation,
    /// Also compute the per-phase ratios (capture steps / bound at each phase) in
    /// [`run`](Self::run): roughly doubles the run time.
    pub per_phase: bool,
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
            zmp: ZmpRealisation::Exact,
            per_phase: false,
        }
    }

    /// The conditions the experiment runs under (for the report).
    pub fn conditions(&self) -> Conditions {
        let dt = self.config.control_period as f64;
        let cmd = self.command.sanitized();
        let noise = self.sensor.noise_std();
        Conditions {
            latency: self.sensor.latency_ticks as f64 * dt,
            controller_latency: self.config.latency as f64,
            noise,
            command: [cmd.x as f64, cmd.y as f64, cmd.yaw as f64],
            zmp: self.zmp,
            foot: [self.limits.foot_half_length, self.limits.foot_half_width],
            phases: self.phases,
            seed: self.seed,
            deadbeat: self.config.sagittal_step == SagittalStepStrategy::NextStepDeadbeat,
            tipping_guard: self.config.lateral_tipping_guard,
            filter_gain: self.config.filter_gain as f64,
        }
    }

    /// The duration of one gait cycle (two nominal steps), s.
    pub fn cycle_duration(&self) -> f64 {
        let shape = self.config.shape();
        let cmd = self.command.sanitized();
        // Both steps of a cycle last the nominal step duration.
        (2.0 * reference::nominal_step_duration(&shape, &cmd)) as f64
    }

    /// The push phases: times into the push window (one gait cycle), s.
    pub fn push_phases(&self) -> Vec<f64> {
        let mut rng = SplitMix64(self.seed);
        let cycle = self.cycle_duration();
        (0..self.phases).map(|_| rng.next_f64() * cycle).collect()
    }

    /// One snapshot per tick over the push window, after settling.
    pub fn snapshots(&self, kind: WalkerKind) -> Result<Vec<Simulation>, ConfigError> {
        let mut sim = Simulation::with_zmp(
            kind,
            &self.config,
            self.limits,
            self.command,
            self.sensor.clone(),
            self.ankle_gain,
            self.zmp,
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
            out.push(bisect_largest(ok));
        }
        Ok(out)
    }

    /// The number of ticks, counted from the one a push happens in, whose commands are
    /// computed without it: the push is in the state measured one tick later, and the
    /// sensor delays that by `latency_ticks`.
    pub fn blind_ticks(&self) -> usize {
        self.sensor.latency_ticks + 1
    }

    /// Per phase, the largest push after which the state is still ∞-step capturable when
    /// the controller sees the state the sensor's delay late (bisection to 1e-4 m/s): the
    /// *delay-aware bound*.
    ///
    /// A push during tick n is in the state measured at tick n + 1 and reaches the
    /// controller k = `latency_ticks` ticks later ([`Sensor::observe`]), so the commands
    /// of ticks n … n + k are computed from the measurements of the unpushed walk: the
    /// same ZMP offsets, step times and footsteps relative to the CoM (the world's
    /// convention: the swing foot is placed relative to the body, so a step in that window
    /// already moves with the push). Only what is physics reacts at once: with
    /// [`ZmpRealisation::Ankle`] the stiff ankle, which sees the true state. So the
    /// capture-step walker is simulated through those k + 1 ticks on the pushed world,
    /// and from tick n + k + 1 on — the first informed command — it may act freely: the
    /// state must lie in the ∞-step capture region of its support then, first step no
    /// earlier than the minimum step duration after its last exchange (Koolen et al.'s
    /// regions, [`CaptureRegions`]).
    ///
    /// It bounds, phase by phase, every controller with this sensor delay whose
    /// undisturbed walk is the capture-step walker's (the same world trajectory, hence the
    /// same commands until the push is seen) — in particular the walker itself: its
    /// world *is* this one until then. A controller walking another gait (for example one
    /// biased toward a known push direction) is bounded only by
    /// [`capturable_push_per_phase`](Self::capturable_push_per_phase). It is conditional
    /// on the unpushed walk's sensor noise, ignores noise after the first informed tick,
    /// and treats each axis on its own. It is ≤ the instant bound; without delay it
    /// still charges the rest of the push's tick.
    pub fn delay_aware_push_per_phase(
        &self,
        direction: Direction,
    ) -> Result<Vec<f64>, ConfigError> {
        let blind_ticks = self.blind_ticks();
        let snapshots = self.snapshots(WalkerKind::CaptureStep)?;
        let regions = CaptureRegions::new(&self.limits);
        let u = direction.unit();
        let mut out = Vec::with_capacity(self.phases);
        for phase in self.push_phases() {
            let dt = snapshots[0].dt;
            let index = ((phase / dt).floor() as usize).min(snapshots.len() - 1);
            let offset = (phase - index as f64 * dt).clamp(0.0, dt);
            let ok = |magnitude: f64| {
                let mut sim = snapshots[index].clone();
                let push = Push {
                    offset,
                    delta_velocity: [u[0] * magnitude, u[1] * magnitude],
                };
                for tick in 0..blind_ticks {
                    sim.tick((tick == 0).then_some(push));
                }
                let world = &sim.world;
                let finite = world
                    .com_position
                    .iter()
                    .chain(&world.com_velocity)
                    .all(|v| v.is_finite());
                let first_step_delay =
                    (self.limits.min_step_duration - world.time_in_step).max(0.0);
                finite && regions.capturable(world.capture_point(), world.support, first_step_delay)
            };
            out.push(bisect_largest(ok));
        }
        Ok(out)
    }

    /// The capturability bound on the grid: the largest grid push that leaves the state
    /// capturable at the required fraction of phases.
    pub fn capturability_limit(&self, direction: Direction) -> Result<f64, ConfigError> {
        Ok(self.limit_on_grid(self.capturable_push_per_phase(direction)?))
    }

    /// The delay-aware bound on the grid: the largest grid push that leaves the state
    /// capturable after the sensor's delay ([`delay_aware_push_per_phase`](Self::delay_aware_push_per_phase))
    /// at the required fraction of phases.
    pub fn delay_aware_limit(&self, direction: Direction) -> Result<f64, ConfigError> {
        Ok(self.limit_on_grid(self.delay_aware_push_per_phase(direction)?))
    }

    /// The largest grid value that the required fraction of `per_phase` reaches.
    fn limit_on_grid(&self, mut per_phase: Vec<f64>) -> f64 {
        per_phase.sort_by(|a, b| b.total_cmp(a));
        let needed = (self.required_fraction * per_phase.len() as f64).ceil() as usize;
        let value = per_phase
            .get(needed.saturating_sub(1))
            .copied()
            .unwrap_or(0.0);
        (value / self.grid_step + 1e-9).floor() * self.grid_step
    }

    /// Per phase, the capture-step walker's limit at that phase: the largest grid push
    /// such that it and every smaller grid push are survived (the first failing grid
    /// push minus one grid step; 0 if the smallest fails). Same phases, snapshots and
    /// fall criterion as [`largest_survived`](Self::largest_survived).
    pub fn capture_step_push_per_phase(
        &self,
        direction: Direction,
    ) -> Result<Vec<f64>, ConfigError> {
        let snapshots = self.snapshots(WalkerKind::CaptureStep)?;
        let max_k = (self.max_push / self.grid_step + 1e-9).floor() as usize;
        Ok(self
            .push_phases()
            .into_iter()
            .map(|phase| {
                let mut k = 0;
                while k < max_k
                    && self.survives(
                        &snapshots,
                        phase,
                        direction,
                        (k + 1) as f64 * self.grid_step,
                    )
                {
                    k += 1;
                }
                k as f64 * self.grid_step
            })
            .collect())
    }

    /// The per-phase records of one direction: the phase, where in its step it falls,
    /// the capture-step limit and the capturability bound at it.
    pub fn phase_records(&self, direction: Direction) -> Result<Vec<PhaseRecord>, ConfigError> {
        let bounds = self.capturable_push_per_phase(direction)?;
        let delay_aware = self.delay_aware_push_per_phase(direction)?;
        self.phase_records_with(direction, bounds, delay_aware)
    }

    /// [`phase_records`](Self::phase_records) with the two bounds per phase already
    /// computed.
    fn phase_records_with(
        &self,
        direction: Direction,
        bounds: Vec<f64>,
        delay_aware: Vec<f64>,
    ) -> Result<Vec<PhaseRecord>, ConfigError> {
        let snapshots = self.snapshots(WalkerKind::CaptureStep)?;
        let limits = self.capture_step_push_per_phase(direction)?;
        let dt = snapshots.first().map_or(0.01, |s| s.dt);
        Ok(self
            .push_phases()
            .into_iter()
            .zip(bounds.into_iter().zip(delay_aware).zip(limits))
            .map(|(phase, ((bound, delay_aware_bound), capture_step))| {
                let index = ((phase / dt).floor() as usize).min(snapshots.len() - 1);
                let w = &snapshots[index].world;
                PhaseRecord {
                    phase,
                    time_in_step: w.time_in_step + (phase - index as f64 * dt).clamp(0.0, dt),
                    support: w.support,
                    capture_step,
                    bound,
                    delay_aware_bound,
                }
            })
            .collect())
    }

    /// Runs everything, in parallel over the directions and walkers.
    pub fn run(&self) -> Result<Report, ConfigError> {
        Ok(self.run_detailed()?.0)
    }

    /// [`run`](Self::run), also returning the per-phase records of every direction
    /// (empty unless [`per_phase`](Self::per_phase) is set).
    pub fn run_detailed(&self) -> Result<(Report, PhaseDetails), ConfigError> {
        type DirectionOutcome = (Direction, DirectionResult, Vec<PhaseRecord>);
        let results: Vec<Result<DirectionOutcome, ConfigError>> = std::thread::scope(|s| {
            let handles: Vec<_> = Direction::ALL
                .iter()
                .map(|&d| {
                    s.spawn(move || -> Result<DirectionOutcome, ConfigError> {
                        // Each bound per phase once: for its limit and the records.
                        let bounds = self.capturable_push_per_phase(d)?;
                        let delay_aware = self.delay_aware_push_per_phase(d)?;
                        let capturability_limit = self.limit_on_grid(bounds.clone());
                        let delay_aware_limit = self.limit_on_grid(delay_aware.clone());
                        let records = if self.per_phase {
                            self.phase_records_with(d, bounds, delay_aware)?
                        } else {
                            Vec::new()
                        };
                        Ok((
                            d,
                            DirectionResult {
                                open_loop: self.largest_survived(WalkerKind::OpenLoop, d)?,
                                capture_step: self.largest_survived(WalkerKind::CaptureStep, d)?,
                                capturability_limit,
                                delay_aware_limit,
                                phase_ratio: PhaseRatioStats::of(&records),
                                delay_aware_ratio: PhaseRatioStats::of_delay_aware(&records),
                            },
                            records,
                        ))
                    })
                })
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|payload| std::panic::resume_unwind(payload))
                })
                .collect()
        });
        let mut report = Report {
            conditions: self.conditions(),
            ..Report::default()
        };
        let mut details = Vec::with_capacity(results.len());
        for r in results {
            let (d, v, records) = r?;
            report.set(d, v);
            details.push((d, records));
        }
        Ok((report, details))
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

/// The per-phase records of every direction, in [`Direction::ALL`] order.
pub type PhaseDetails = Vec<(Direction, Vec<PhaseRecord>)>;

/// One push phase of the per-phase report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseRecord {
    /// Time into the push window, s.
    pub phase: f64,
    /// Time since the last support exchange at the push, s.
    pub time_in_step: f64,
    /// The support foot at the push.
    pub support: Side,
    /// The capture-step walker's limit at this phase
    /// ([`Experiment::capture_step_push_per_phase`]), m/s.
    pub capture_step: f64,
    /// The capturability bound at this phase
    /// ([`Experiment::capturable_push_per_phase`]), m/s.
    pub bound: f64,
    /// The delay-aware bound at this phase
    /// ([`Experiment::delay_aware_push_per_phase`]), m/s.
    pub delay_aware_bound: f64,
}

impl PhaseRecord {
    /// capture_step / bound, or `None` if the bound is not positive (the unpushed
    /// state already outside the capture region).
    pub fn ratio(&self) -> Option<f64> {
        (self.bound > 0.0).then(|| self.capture_step / self.bound)
    }

    /// capture_step / delay-aware bound, or `None` if that bound is not positive.
    pub fn delay_aware_ratio(&self) -> Option<f64> {
        (self.delay_aware_bound > 0.0).then(|| self.capture_step / self.delay_aware_bound)
    }
}

/// Median and 5th percentile of the per-phase ratios capture_step / bound.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseRatioStats {
    /// The median (mean of the two middle values for an even count).
    pub median: f64,
    /// The 5th percentile, nearest rank: the ⌈0.05·n⌉-th smallest ratio.
    pub p5: f64,
    /// The number of phases with a positive bound (the ratios summarised).
    pub phases: usize,
}

impl PhaseRatioStats {
    /// The statistics of `records`' ratios; `None` if none has a positive bound.
    pub fn of(records: &[PhaseRecord]) -> Option<Self> {
        Self::of_ratios(records.iter().filter_map(PhaseRecord::ratio).collect())
    }

    /// The statistics of `records`' ratios to the delay-aware bound.
    pub fn of_delay_aware(records: &[PhaseRecord]) -> Option<Self> {
        Self::of_ratios(
            records
                .iter()
                .filter_map(PhaseRecord::delay_aware_ratio)
                .collect(),
        )
    }

    fn of_ratios(mut ratios: Vec<f64>) -> Option<Self> {
        if ratios.is_empty() {
            return None;
        }
        ratios.sort_by(f64::total_cmp);
        let n = ratios.len();
        let median = if n % 2 == 1 {
            ratios[n / 2]
        } else {
            0.5 * (ratios[n / 2 - 1] + ratios[n / 2])
        };
        let rank = ((0.05 * n as f64).ceil() as usize).max(1);
        Some(PhaseRatioStats {
            median,
            p5: ratios[rank - 1],
            phases: n,
        })
    }
}

/// The three figures of one direction, m/s, and optionally the per-phase ratios.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DirectionResult {
    /// Largest push the open-loop gait survives at ≥ 95 % of phases.
    pub open_loop: f64,
    /// The same for capture steps.
    pub capture_step: f64,
    /// The capturability bound.
    pub capturability_limit: f64,
    /// The delay-aware bound ([`Experiment::delay_aware_limit`]); ≤ the capturability
    /// bound (without delay it charges the rest of the push's tick).
    pub delay_aware_limit: f64,
    /// The per-phase ratios capture_step / bound, if computed
    /// ([`Experiment::per_phase`]).
    pub phase_ratio: Option<PhaseRatioStats>,
    /// The per-phase ratios capture_step / delay-aware bound, if computed.
    pub delay_aware_ratio: Option<PhaseRatioStats>,
}

/// The conditions an experiment ran under.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Conditions {
    /// Delay of the CoM state the controller sees, s (whole control periods).
    pub latency: f64,
    /// The controller's `latency` parameter, s.
    pub controller_latency: f64,
    /// Standard deviations of the measured CoM position (m) and velocity (m/s).
    pub noise: [f64; 2],
    /// The walking command V̌ (x, y, yaw), after sanitising.
    pub command: [f64; 3],
    /// How the world realises the capture-step controller's ZMP.
    pub zmp: ZmpRealisation,
    /// The world's foot: half-length and half-width, m.
    pub foot: [f64; 2],
    /// Number of push phases.
    pub phases: usize,
    /// Seed of the push phases.
    pub seed: u64,
    /// The sagittal deadbeat extension is on.
    pub deadbeat: bool,
    /// The lateral tipping guard is on.
    pub tipping_guard: bool,
    /// The predictive filter's blend gain k of Eq. (26), 1/(m or m/s).
    pub filter_gain: f64,
}

/// A JSON number: up to six decimals, trailing zeros trimmed (one kept); `null` if not
/// finite.
fn json_number(x: f64) -> String {
    if !x.is_finite() {
        return "null".to_string();
    }
    let s = format!("{x:.6}");
    let trimmed = s.trim_end_matches('0');
    let out = if trimmed.ends_with('.') {
        format!("{trimmed}0")
    } else {
        trimmed.to_string()
    };
    if out == "-0.0" {
        "0.0".to_string()
    } else {
        out
    }
}

impl Conditions {
    /// The JSON object of the report's `"conditions"`.
    pub fn to_json(&self) -> String {
        let list = |v: &[f64]| {
            v.iter()
                .map(|&x| json_number(x))
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!(
            "{{\"latency\": {}, \"controller_latency\": {}, \"noise\": [{}], \"command\": [{}], \"zmp\": \"{}\", \"foot\": [{}], \"phases\": {}, \"seed\": {}, \"deadbeat\": {}, \"tipping_guard\": {}, \"filter_gain\": {}}}",
            json_number(self.latency),
            json_number(self.controller_latency),
            list(&self.noise),
            list(&self.command),
            self.zmp.name(),
            list(&self.foot),
            self.phases,
            self.seed,
            self.deadbeat,
            self.tipping_guard,
            json_number(self.filter_gain)
        )
    }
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
    /// The conditions of the run.
    pub conditions: Conditions,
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

    /// The one-line JSON object of the README: per direction the three figures (and
    /// the per-phase ratios' median and 5th percentile if computed), then the
    /// conditions.
    pub fn to_json(&self) -> String {
        let mut parts: Vec<String> = Direction::ALL
            .iter()
            .map(|&d| {
                let r = self.get(d);
                let stats = |key: &str, p: Option<PhaseRatioStats>| {
                    p.map_or(String::new(), |p| {
                        format!(
                            ", \"{key}\": {{\"median\": {:.3}, \"p5\": {:.3}, \"phases\": {}}}",
                            p.median, p.p5, p.phases
                        )
                    })
                };
                format!(
                    "\"{}\": {{\"open_loop\": {:.2}, \"capture_step\": {:.2}, \"capturability_limit\": {:.2}, \"delay_aware_limit\": {:.2}{}{}}}",
                    d.name(),
                    r.open_loop,
                    r.capture_step,
                    r.capturability_limit,
                    r.delay_aware_limit,
                    stats("phase_ratio", r.phase_ratio),
                    stats("delay_aware_ratio", r.delay_aware_ratio),
                )
            })
            .collect();
        parts.push(format!("\"conditions\": {}", self.conditions.to_json()));
        format!("{{{}}}", parts.join(", "))
    }
}
