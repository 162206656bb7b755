//! The walkers that drive the pendulum world, and the sensor between them.
//!
//! - [`CaptureStepWalker`]: the crate's footstep controller (Algorithm 6.1). Its
//!   amplitude A is realised as a footstep by the inverse of Eqs. (32)–(33) — exactly
//!   what a motion generator does with A — and its ZMP offset Z is applied.
//! - [`OpenLoopWalker`]: the same world stepping with nominal, unmodified steps
//!   (A = V̌, T = Ť), plus the passive stability of a stiff ankle and a finite foot:
//!   the ZMP is pushed against the deviation of the capture point from the nominal
//!   trajectory, `Z = gain·((c − c_nom) + (ċ − ċ_nom)/C)`, clipped to the foot by the
//!   world. A fair baseline, not a straw man: the ankle uses the whole foot, while the
//!   capture-step controller keeps its ZMP within its configured bounds.

use super::WorldCommand;
use capture_step_core::ConfigError;
use capture_step_core::footstep::{
    self, ComState, Command, Exchange, FootstepConfig, FootstepController, FootstepInput,
    FootstepOutput, Zmp, balance, lipm,
};
use capture_step_core::joints::Side;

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

/// A sensor with optional latency (whole ticks) and deterministic uniform noise.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensor {
    /// Delay in ticks (0 = the current state).
    pub latency_ticks: usize,
    /// Half-range of the uniform position noise, m.
    pub position_noise: f32,
    /// Half-range of the uniform velocity noise, m/s.
    pub velocity_noise: f32,
    rng: u64,
    queue: std::collections::VecDeque<Measurement>,
}

impl Sensor {
    /// A perfect sensor.
    pub fn perfect() -> Self {
        Sensor::new(0, 0.0, 0.0, 1)
    }

    /// A sensor with `latency_ticks` of delay and the given noise, seeded.
    pub fn new(latency_ticks: usize, position_noise: f32, velocity_noise: f32, seed: u64) -> Self {
        Sensor {
            latency_ticks,
            position_noise,
            velocity_noise,
            rng: seed | 1,
            queue: Default::default(),
        }
    }

    fn uniform(&mut self) -> f32 {
        // xorshift64*: deterministic, good enough for sensor noise.
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        let bits = self.rng.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40;
        (bits as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }

    /// Takes the true measurement now and returns the one the controller sees.
    pub fn observe(&mut self, truth: Measurement) -> Measurement {
        let mut m = truth;
        if self.position_noise > 0.0 || self.velocity_noise > 0.0 {
            m.com.x += self.position_noise * self.uniform();
            m.com.y += self.position_noise * self.uniform();
            m.com.vx += self.velocity_noise * self.uniform();
            m.com.vy += self.velocity_noise * self.uniform();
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

fn input(command: Command, m: &Measurement, dt: f32) -> FootstepInput {
    FootstepInput {
        command,
        measured: m.com,
        measured_support: m.support,
        dt,
        executed_exchange: m.executed_exchange,
    }
}

/// The capture-step controller driving the world.
#[derive(Clone, Debug)]
pub struct CaptureStepWalker {
    /// The footstep controller.
    pub controller: FootstepController,
    /// The walking command V̌.
    pub command: Command,
}

impl CaptureStepWalker {
    /// A walker with controller configuration `config` (closed loop forced on).
    pub fn new(config: &FootstepConfig, command: Command) -> Result<Self, ConfigError> {
        let mut controller = FootstepController::new(config)?;
        controller.set_closed_loop(true);
        Ok(CaptureStepWalker {
            controller,
            command,
        })
    }

    /// One tick.
    pub fn tick(&mut self, m: &Measurement) -> WorldCommand {
        let out = self.controller.update(&input(
            self.command,
            m,
            self.controller.config().control_period,
        ));
        let cfg = self.controller.config();
        // The footstep the amplitude realises, on the support foot footstep control
        // commanded for (the world's, not the delayed measurement's).
        let step = balance::footstep_from_amplitude(
            &cfg.shape(),
            &self.command.sanitized(),
            out.support,
            &out.amplitude,
        );
        WorldCommand {
            zmp: [out.zmp.x as f64, out.zmp.y as f64],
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
        let mut controller = FootstepController::new(config)?;
        controller.set_closed_loop(false);
        Ok(OpenLoopWalker {
            controller,
            command,
            ankle_gain,
        })
    }

    /// One tick. `ankle` is the true CoM state in the frame of the world's support
    /// foot: the stiff ankle is part of the world's physics and reacts without the
    /// sensor's latency or noise.
    pub fn tick(&mut self, m: &Measurement, ankle: &ComState) -> WorldCommand {
        let out = self.controller.update(&input(
            self.command,
            m,
            self.controller.config().control_period,
        ));
        let c = self.controller.config().pendulum_constant;
        // Where the nominal orbit is now: the exchange state s, Ť back in time.
        let nominal_now = lipm::predict(c, &out.nominal, &Zmp::default(), -out.nominal_step_time);
        let com = ankle;
        let ex = (com.x - nominal_now.x) + (com.vx - nominal_now.vx) / c;
        let ey = (com.y - nominal_now.y) + (com.vy - nominal_now.vy) / c;
        WorldCommand {
            zmp: [(self.ankle_gain * ex) as f64, (self.ankle_gain * ey) as f64],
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
            Walker::CaptureStep(w) => w.tick(m),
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
        config.pendulum_constant,
        &n.exchange_state,
        &Zmp::default(),
        -n.step_duration,
    )
}
