//! The walkers that drive the pendulum world, and the sensor between them.
//!
//! - [`CaptureStepWalker`]: the crate's footstep controller (Algorithm 6.1). Its
//!   amplitude A is realised as a footstep by the inverse of Eqs. (32)–(33) — exactly
//!   what a motion generator does with A — and its ZMP offset Z is applied (or, by
//!   [`ZmpRealisation`], replaced by the stiff-ankle law below, or not realised at all).
//! - [`OpenLoopWalker`]: the same world stepping with nominal, unmodified steps
//!   (A = V̌, T = Ť), plus the passive stability of a stiff ankle and a finite foot:
//!   the ZMP is pushed against the deviation of the capture point from the nominal
//!   trajectory, `Z = gain·((c − c_nom) + (ċ − ċ_nom)/C)`, clipped to the foot by the
//!   world. A fair baseline, not a straw man: the ankle uses the whole foot, while the
//!   capture-step controller keeps its ZMP within its configured bounds.

use super::WorldCommand;
use capture_step_core::ConfigError;
use capture_step_core::footstep::{
    self, FootstepConfig, FootstepController, FootstepInput, FootstepOutput, balance, lipm,
};
use capture_step_core::joints::Side;
use capture_step_core::types::{ComState, Command, Exchange, Zmp};

/// What the controller is told each tick: the CoM state and the support foot (as
/// state estimation would report them, possibly delayed and noisy), and the support
/// exchange the world executed for it last tick (the motion side's own clock, never
/// delayed: the world realises the commanded steps as a motion generator does).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measurement {
    /// CoM state in the support frame (as state estimation would report it).
    pub com: ComState,
    /// Support foot.
    pub support: Side,
    /// The support exchange the world executed during the last tick, if any.
    pub executed_exchange: Option<Exchange>,
}

/// The distribution of the sensor's noise.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NoiseDistribution {
    /// Uniform in [−a, a]: [`Sensor::position_noise`] and [`Sensor::velocity_noise`]
    /// are the half-ranges a (standard deviation a/√3).
    #[default]
    Uniform,
    /// Normal with zero mean: [`Sensor::position_noise`] and
    /// [`Sensor::velocity_noise`] are the standard deviations.
    Gaussian,
}

/// A sensor with optional latency (whole ticks) and deterministic, seeded noise.
///
/// Noise is drawn independently for x, y, ẋ and ẏ every tick, then the noisy
/// measurement joins the delay line: what the controller sees is the noisy state of
/// `latency_ticks` ticks ago — its CoM state *and* its support foot, so a support
/// exchange is seen that much late too.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensor {
    /// Delay in ticks (0 = the current state).
    pub latency_ticks: usize,
    /// Position noise, m: half-range (uniform) or standard deviation (Gaussian).
    pub position_noise: f32,
    /// Velocity noise, m/s: half-range (uniform) or standard deviation (Gaussian).
    pub velocity_noise: f32,
    /// How the noise is distributed.
    pub distribution: NoiseDistribution,
    rng: u64,
    queue: std::collections::VecDeque<Measurement>,
}

impl Sensor {
    /// A perfect sensor.
    pub fn perfect() -> Self {
        Sensor::new(0, 0.0, 0.0, 1)
    }

    /// A sensor with `latency_ticks` of delay and uniform noise of the given
    /// half-ranges, seeded.
    pub fn new(latency_ticks: usize, position_noise: f32, velocity_noise: f32, seed: u64) -> Self {
        Sensor {
            latency_ticks,
            position_noise,
            velocity_noise,
            distribution: NoiseDistribution::Uniform,
            rng: seed | 1,
            queue: Default::default(),
        }
    }

    /// A sensor with `latency_ticks` of delay and zero-mean Gaussian noise of standard
    /// deviations `position_std` (m) and `velocity_std` (m/s), seeded.
    pub fn gaussian(latency_ticks: usize, position_std: f32, velocity_std: f32, seed: u64) -> Self {
        Sensor {
            distribution: NoiseDistribution::Gaussian,
            ..Sensor::new(latency_ticks, position_std, velocity_std, seed)
        }
    }

    /// The standard deviations of the position (m) and velocity (m/s) noise.
    pub fn noise_std(&self) -> [f64; 2] {
        let scale = match self.distribution {
            NoiseDistribution::Uniform => 1.0 / libm::sqrt(3.0),
            NoiseDistribution::Gaussian => 1.0,
        };
        [
            self.position_noise as f64 * scale,
            self.velocity_noise as f64 * scale,
        ]
    }

    fn next_bits(&mut self) -> u64 {
        // xorshift64*: deterministic, good enough for sensor noise.
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        self.rng.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn uniform(&mut self) -> f32 {
        let bits = self.next_bits() >> 40;
        (bits as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }

    /// A standard normal sample (Box–Muller on two uniforms in (0, 1]).
    fn standard_normal(&mut self) -> f32 {
        let u1 = ((self.next_bits() >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
        let u2 = (self.next_bits() >> 11) as f64 / (1u64 << 53) as f64;
        (libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * core::f64::consts::PI * u2)) as f32
    }

    fn sample(&mut self) -> f32 {
        match self.distribution {
            NoiseDistribution::Uniform => self.uniform(),
            NoiseDistribution::Gaussian => self.standard_normal(),
        }
    }

    /// Takes the true measurement now and returns the one the controller sees.
    pub fn observe(&mut self, truth: Measurement) -> Measurement {
        let mut m = truth;
        if self.position_noise > 0.0 || self.velocity_noise > 0.0 {
            m.com.x += self.position_noise * self.sample();
            m.com.y += self.position_noise * self.sample();
            m.com.vx += self.velocity_noise * self.sample();
            m.com.vy += self.velocity_noise * self.sample();
        }
        self.queue.push_back(m);
        while self.queue.len() > self.latency_ticks + 1 {
            self.queue.pop_front();
        }
        let delayed = *self.queue.front().unwrap_or(&m);
        Measurement {
            executed_exchange: truth.executed_exchange,
            ..delayed
        }
    }
}

fn input(command: Command, m: &Measurement, dt: f32, closed_loop: bool) -> FootstepInput {
    FootstepInput {
        command,
        measured: m.com,
        measured_support: m.support,
        dt,
        executed_exchange: m.executed_exchange,
        closed_loop,
    }
}

/// How the world realises the capture-step controller's ZMP offset Z.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ZmpRealisation {
    /// Exactly as commanded (clipped to the foot by the world).
    #[default]
    Exact,
    /// Not the controller's Z but the open-loop walker's stiff-ankle law
    /// `gain·((c − c_nom) + (ċ − ċ_nom)/C)` on the true state and the controller's
    /// nominal orbit (a robot whose ankle is position-controlled and ignores Z).
    Ankle,
    /// Not at all: the ZMP stays at the centre of the support foot.
    Centre,
}

impl ZmpRealisation {
    /// The name used by the example's `--zmp` flag and the JSON report.
    pub fn name(self) -> &'static str {
        match self {
            ZmpRealisation::Exact => "exact",
            ZmpRealisation::Ankle => "ankle",
            ZmpRealisation::Centre => "centre",
        }
    }
}

/// The stiff-ankle ZMP law: `gain` times the deviation of the measured capture point
/// from the nominal orbit of `out` (the nominal exchange state, Ť back in time).
fn ankle_zmp(pendulum_constant: f32, gain: f32, com: &ComState, out: &FootstepOutput) -> [f64; 2] {
    let nominal_now = lipm::predict(
        lipm::PendulumConstants::uniform(pendulum_constant),
        &out.nominal,
        &Zmp::default(),
        -out.nominal_step_time,
    );
    let ex = (com.x - nominal_now.x) + (com.vx - nominal_now.vx) / pendulum_constant;
    let ey = (com.y - nominal_now.y) + (com.vy - nominal_now.vy) / pendulum_constant;
    [(gain * ex) as f64, (gain * ey) as f64]
}

/// The capture-step controller driving the world.
#[derive(Clone, Debug)]
pub struct CaptureStepWalker {
    /// The footstep controller.
    pub controller: FootstepController,
    /// Its configuration.
    pub config: FootstepConfig,
    /// The walking command V̌.
    pub command: Command,
    /// How the world realises the controller's ZMP offset.
    pub zmp: ZmpRealisation,
    /// The ankle gain of [`ZmpRealisation::Ankle`], 1.
    pub ankle_gain: f32,
}

impl CaptureStepWalker {
    /// A walker with controller configuration `config` (closed loop forced on).
    pub fn new(config: &FootstepConfig, command: Command) -> Result<Self, ConfigError> {
        Self::with_zmp(
            config,
            command,
            ZmpRealisation::Exact,
            OpenLoopWalker::DEFAULT_ANKLE_GAIN,
        )
    }

    /// A walker whose ZMP the world realises as `zmp` says (`ankle_gain` is used by
    /// [`ZmpRealisation::Ankle`] only).
    pub fn with_zmp(
        config: &FootstepConfig,
        command: Command,
        zmp: ZmpRealisation,
        ankle_gain: f32,
    ) -> Result<Self, ConfigError> {
        Ok(CaptureStepWalker {
            controller: FootstepController::new(config)?,
            config: *config,
            command,
            zmp,
            ankle_gain,
        })
    }

    /// One tick. `ankle` is the true CoM state in the frame of the world's support
    /// foot, for [`ZmpRealisation::Ankle`] (a stiff ankle is physics: no sensor
    /// latency or noise).
    pub fn tick(&mut self, m: &Measurement, ankle: &ComState) -> WorldCommand {
        let cfg = &self.config;
        let out = self
            .controller
            .update(cfg, &input(self.command, m, cfg.control_period, true));
        // The footstep the amplitude realises, on the support foot footstep control
        // commanded for (the world's, not the delayed measurement's).
        let shape = cfg.shape();
        let command = self.command.sanitized();
        let nominal = footstep::reference::reference_trajectory(&shape, &command, out.support);
        let step = balance::footstep_from_amplitude(&shape, &command, &nominal, &out.amplitude);
        let zmp = match self.zmp {
            ZmpRealisation::Exact => [out.zmp.x as f64, out.zmp.y as f64],
            ZmpRealisation::Ankle => ankle_zmp(cfg.pendulum_constant, self.ankle_gain, ankle, &out),
            ZmpRealisation::Centre => [0.0, 0.0],
        };
        WorldCommand {
            zmp,
            step_time: out.step_time as f64,
            footstep: [step.x as f64, step.y as f64],
        }
    }
}

/// The open-loop gait with a stiff ankle (see the module docs).
#[derive(Clone, Debug)]
pub struct OpenLoopWalker {
    /// The footstep controller in open-loop mode (it supplies Ť and the nominal step).
    pub controller: FootstepController,
    /// Its configuration.
    pub config: FootstepConfig,
    /// The walking command V̌.
    pub command: Command,
    /// The ankle's gain on the capture-point deviation, 1.
    pub ankle_gain: f32,
}

impl OpenLoopWalker {
    /// The default ankle gain: the ZMP moves by twice the capture-point error, the
    /// usual proportional capture-point law (p = ξ + k(ξ − ξ_ref) with k = 1), which
    /// halves a divergent deviation's growth rate.
    pub const DEFAULT_ANKLE_GAIN: f32 = 2.0;

    /// An open-loop walker.
    pub fn new(
        config: &FootstepConfig,
        command: Command,
        ankle_gain: f32,
    ) -> Result<Self, ConfigError> {
        Ok(OpenLoopWalker {
            controller: FootstepController::new(config)?,
            config: *config,
            command,
            ankle_gain,
        })
    }

    /// One tick. `ankle` is the true CoM state in the frame of the world's support
    /// foot: the stiff ankle is part of the world's physics and reacts without the
    /// sensor's latency or noise.
    pub fn tick(&mut self, m: &Measurement, ankle: &ComState) -> WorldCommand {
        let cfg = &self.config;
        let out = self
            .controller
            .update(cfg, &input(self.command, m, cfg.control_period, false));
        WorldCommand {
            zmp: ankle_zmp(cfg.pendulum_constant, self.ankle_gain, ankle, &out),
            step_time: out.step_time as f64,
            footstep: [out.footstep.x as f64, out.footstep.y as f64],
        }
    }
}

/// Either walker, so experiments can hold both in one collection.
#[derive(Clone, Debug)]
pub enum Walker {
    /// Open loop with a stiff ankle.
    OpenLoop(OpenLoopWalker),
    /// Capture steps.
    CaptureStep(CaptureStepWalker),
}

impl Walker {
    /// One tick; `ankle` is the true CoM state (see [`OpenLoopWalker::tick`]).
    pub fn tick(&mut self, m: &Measurement, ankle: &ComState) -> WorldCommand {
        match self {
            Walker::OpenLoop(w) => w.tick(m, ankle),
            Walker::CaptureStep(w) => w.tick(m, ankle),
        }
    }

    /// The last footstep-controller output.
    pub fn last(&self) -> Option<&FootstepOutput> {
        match self {
            Walker::OpenLoop(w) => w.controller.last_output(),
            Walker::CaptureStep(w) => w.controller.last_output(),
        }
    }
}

/// The CoM state at the start of a nominal step on `support` under `command`: the
/// previous step's exchange state re-expressed relative to the new foot.
pub fn nominal_step_start(config: &FootstepConfig, command: &Command, support: Side) -> ComState {
    let shape = config.shape();
    let n = footstep::reference::reference_trajectory(&shape, command, support);
    lipm::predict(
        shape.constants(),
        &n.exchange_state,
        &Zmp::default(),
        -n.step_duration,
    )
}
