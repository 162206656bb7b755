//! The pendulum world: a 2-D linear-inverted-pendulum biped, simulated exactly.
//!
//! Between events the CoM follows the LIPM in closed form about the ZMP (`f64`
//! throughout, independent of the controller's `f32` code). The events are control
//! ticks (a new command), support exchanges and pushes:
//! - the ZMP is the commanded offset from the support foot, **clipped to the foot**;
//! - at the commanded step time the support moves to the commanded footstep (placed
//!   relative to the CoM at that instant, as a stepping gait places its swing foot
//!   relative to the trunk), clipped to the step-length and step-width limits;
//! - a step lasts at least [`WorldLimits::min_step_duration`]: a step commanded
//!   earlier happens at that time (the motion generator's maximum step frequency);
//! - a push is an instantaneous change Δċ of the CoM velocity at any instant.
//!
//! **Fall criterion**: the state is *not capturable* — outside the ∞-step capture
//! region of the same pendulum with the same foot, step limits and minimum step time
//! ([`capturability`]). From such a state no controller whatsoever can avoid falling.
//! As a backstop, a CoM more than [`FALL_DISTANCE`] from the support foot has fallen.

pub mod capturability;
pub mod experiment;
pub mod plot;
pub mod walkers;

use capture_step_core::joints::Side;
use capture_step_core::types::ComState;

/// A CoM further than this from the support foot (m) has fallen, whatever else holds.
pub const FALL_DISTANCE: f64 = 1.5;

/// The physical limits of the pendulum biped. SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldLimits {
    /// C of ẍ = C²x, 1/s.
    pub pendulum_constant: f64,
    /// Half the foot's length: the ZMP stays within ±this of the ankle, m.
    pub foot_half_length: f64,
    /// Half the foot's width, m.
    pub foot_half_width: f64,
    /// Largest sagittal distance between the feet, m.
    pub max_sagittal_step: f64,
    /// Smallest lateral distance between the feet (no leg crossing), m.
    pub min_step_width: f64,
    /// Largest lateral distance between the feet, m.
    pub max_step_width: f64,
    /// Shortest step, exchange to exchange, s.
    pub min_step_duration: f64,
}

impl WorldLimits {
    /// The world that matches the default controller configuration.
    pub fn reference() -> Self {
        Self::matching(&capture_step_core::footstep::FootstepConfig::default())
    }

    /// The world that matches a controller configuration: its pendulum constant and
    /// step limits, an effective foot equal to its ZMP bounds (the part of the sole
    /// the robot can load — the same foot for the capture-step controller and for the
    /// open-loop ankle, so neither gets more support than the other; the half-ranges
    /// are the larger of |min| and max), and the minimum step duration of a motion
    /// generator limited to 2.4 steps/s (the reference robot's maximum).
    pub fn matching(cfg: &capture_step_core::footstep::FootstepConfig) -> Self {
        let z = cfg.zmp_bounds;
        WorldLimits {
            pendulum_constant: cfg.pendulum_constant as f64,
            foot_half_length: (-z.x_min).max(z.x_max) as f64,
            foot_half_width: (-z.y_min).max(z.y_max) as f64,
            max_sagittal_step: cfg.max_sagittal_step as f64,
            min_step_width: cfg.min_step_width as f64,
            max_step_width: cfg.max_step_width as f64,
            min_step_duration: 1.0 / 2.4,
        }
    }
}

/// What a walker tells the world each control tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WorldCommand {
    /// ZMP offset from the support foot (m, x then y); the world clips it to the foot.
    pub zmp: [f64; 2],
    /// Time from now until the support exchange, s.
    pub step_time: f64,
    /// The next footstep relative to the CoM at the exchange (m, x then y).
    pub footstep: [f64; 2],
}

/// An instantaneous push: Δċ (m/s, x then y) applied `offset` seconds into the tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Push {
    /// Seconds into the tick, in [0, dt).
    pub offset: f64,
    /// Velocity change, m/s (x forward, y left).
    pub delta_velocity: [f64; 2],
}

/// The world's state. World frame: x forward, y left, origin where the walk began.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PendulumWorld {
    /// The limits in force.
    pub limits: WorldLimits,
    /// CoM position (m) in the world frame.
    pub com_position: [f64; 2],
    /// CoM velocity (m/s).
    pub com_velocity: [f64; 2],
    /// Support foot (ankle) position in the world frame, m.
    pub support_foot: [f64; 2],
    /// Which foot supports.
    pub support: Side,
    /// Time since the last support exchange, s.
    pub time_in_step: f64,
    /// Time since the start, s.
    pub time: f64,
    /// Number of support exchanges so far.
    pub steps: u64,
    /// Time of the last support exchange within the last tick, measured back from the
    /// end of the tick (s), if one happened.
    pub last_exchange_age: Option<f64>,
    /// The CoM state relative to the new support foot at the instant of the last
    /// support exchange.
    pub last_exchange_state: Option<ComState>,
    /// Set once the fall criterion held.
    pub fallen: bool,
    regions: capturability::CaptureRegions,
}

/// What happened during one tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TickReport {
    /// The ZMP offset that acted (after clipping to the foot) before any exchange, m.
    pub zmp: [f64; 2],
    /// True if the support changed during the tick.
    pub exchanged: bool,
    /// True if the footstep was clipped by the step limits.
    pub footstep_clipped: bool,
}

fn propagate_axis(c: f64, position: f64, velocity: f64, pivot: f64, t: f64) -> (f64, f64) {
    let (ch, sh) = (libm::cosh(c * t), libm::sinh(c * t));
    let p = position - pivot;
    (
        p * ch + velocity / c * sh + pivot,
        p * c * sh + velocity * ch,
    )
}

impl PendulumWorld {
    /// A world whose CoM is at `com` (support frame, relative to a support foot at the
    /// origin) on `support`, at the start of a step.
    pub fn new(limits: WorldLimits, com: ComState, support: Side) -> Self {
        PendulumWorld {
            limits,
            com_position: [com.x as f64, com.y as f64],
            com_velocity: [com.vx as f64, com.vy as f64],
            support_foot: [0.0, 0.0],
            support,
            time_in_step: 0.0,
            time: 0.0,
            steps: 0,
            last_exchange_age: None,
            last_exchange_state: None,
            fallen: false,
            regions: capturability::CaptureRegions::new(&limits),
        }
    }

    /// The CoM state in the support-foot frame (what a perfect state estimator reports).
    pub fn com_in_support_frame(&self) -> ComState {
        ComState {
            x: (self.com_position[0] - self.support_foot[0]) as f32,
            vx: self.com_velocity[0] as f32,
            y: (self.com_position[1] - self.support_foot[1]) as f32,
            vy: self.com_velocity[1] as f32,
        }
    }

    /// The capture point (x + ẋ/C) relative to the support foot, m.
    pub fn capture_point(&self) -> [f64; 2] {
        let c = self.limits.pendulum_constant;
        [
            self.com_position[0] - self.support_foot[0] + self.com_velocity[0] / c,
            self.com_position[1] - self.support_foot[1] + self.com_velocity[1] / c,
        ]
    }

    fn propagate(&mut self, zmp_world: [f64; 2], t: f64) {
        if t <= 0.0 {
            return;
        }
        let c = self.limits.pendulum_constant;
        for axis in [0, 1] {
            let (p, v) = propagate_axis(
                c,
                self.com_position[axis],
                self.com_velocity[axis],
                zmp_world[axis],
                t,
            );
            self.com_position[axis] = p;
            self.com_velocity[axis] = v;
        }
        self.time_in_step += t;
        self.time += t;
    }

    fn clipped_zmp(&self, offset: [f64; 2]) -> [f64; 2] {
        let l = &self.limits;
        let ox = if offset[0].is_finite() {
            offset[0].clamp(-l.foot_half_length, l.foot_half_length)
        } else {
            0.0
        };
        let oy = if offset[1].is_finite() {
            offset[1].clamp(-l.foot_half_width, l.foot_half_width)
        } else {
            0.0
        };
        [self.support_foot[0] + ox, self.support_foot[1] + oy]
    }

    /// Moves the support to the footstep (relative to the CoM now), within the limits.
    /// Returns true if the limits clipped it.
    fn exchange(&mut self, footstep: [f64; 2]) -> bool {
        let l = self.limits;
        let lambda = self.support.sign() as f64;
        let fs = [
            if footstep[0].is_finite() {
                footstep[0]
            } else {
                0.0
            },
            if footstep[1].is_finite() {
                footstep[1]
            } else {
                lambda * l.min_step_width
            },
        ];
        let wanted = [
            self.com_position[0] + fs[0] - self.support_foot[0],
            self.com_position[1] + fs[1] - self.support_foot[1],
        ];
        let dx = wanted[0].clamp(-l.max_sagittal_step, l.max_sagittal_step);
        let dy = lambda * (lambda * wanted[1]).clamp(l.min_step_width, l.max_step_width);
        self.support_foot = [self.support_foot[0] + dx, self.support_foot[1] + dy];
        self.support = self.support.other();
        self.time_in_step = 0.0;
        self.steps += 1;
        dx != wanted[0] || dy != wanted[1]
    }

    /// One control tick of `dt` seconds under `command`, with an optional push.
    pub fn advance(&mut self, command: &WorldCommand, dt: f64, push: Option<Push>) -> TickReport {
        let mut report = TickReport::default();
        self.last_exchange_age = None;
        let zmp_world = self.clipped_zmp(command.zmp);
        report.zmp = [
            zmp_world[0] - self.support_foot[0],
            zmp_world[1] - self.support_foot[1],
        ];
        let step_time = if command.step_time.is_finite() {
            command.step_time.max(0.0)
        } else {
            f64::INFINITY
        };
        let exchange_at = step_time.max(self.limits.min_step_duration - self.time_in_step);
        // Events within this tick, in time order: the push and the exchange.
        let push_at = push.map(|p| p.offset.clamp(0.0, dt));
        let mut now = 0.0;
        let mut zmp = zmp_world;
        let mut exchanged = false;
        let mut pushed = false;
        loop {
            let next_exchange = if !exchanged && exchange_at < dt {
                Some(exchange_at)
            } else {
                None
            };
            let next_push = if !pushed { push_at } else { None };
            let next = match (next_exchange, next_push) {
                (Some(e), Some(p)) => Some(e.min(p)),
                (e, p) => e.or(p),
            };
            let Some(t) = next else { break };
            self.propagate(zmp, t - now);
            now = t;
            if next_push == Some(t) && !pushed {
                pushed = true;
                if let Some(p) = push {
                    self.com_velocity[0] += p.delta_velocity[0];
                    self.com_velocity[1] += p.delta_velocity[1];
                }
            } else {
                exchanged = true;
                report.footstep_clipped = self.exchange(command.footstep);
                // After the exchange the ZMP sits at the new foot's centre until the next command.
                zmp = self.support_foot;
                self.last_exchange_age = Some(dt - t);
                self.last_exchange_state = Some(self.com_in_support_frame());
            }
        }
        self.propagate(zmp, dt - now);
        report.exchanged = exchanged;
        if !self.fallen && self.check_fall() {
            self.fallen = true;
        }
        report
    }

    /// The fall criterion (see the module docs).
    pub fn check_fall(&self) -> bool {
        let d = [
            self.com_position[0] - self.support_foot[0],
            self.com_position[1] - self.support_foot[1],
        ];
        let distance = libm::hypot(d[0], d[1]);
        if distance.is_nan()
            || distance >= FALL_DISTANCE
            || !self.com_velocity[0].is_finite()
            || !self.com_velocity[1].is_finite()
        {
            return true;
        }
        let first_step_delay = (self.limits.min_step_duration - self.time_in_step).max(0.0);
        !self
            .regions
            .capturable(self.capture_point(), self.support, first_step_delay)
    }
}
