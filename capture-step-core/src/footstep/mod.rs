//! Section 6: Footstep Control (Algorithm 6.1).
//!
//! ```text
//! FOOTSTEPCONTROL(V̌, c, λ):
//!   s       ← REFERENCETRAJECTORY(V̌, λ)      reference.rs  Eqs. 21–23
//!   (c, λ)  ← PREDICTIVEFILTER(c, λ)         filter.rs     Eqs. 24–26
//!   (Z,A,T) ← BALANCECONTROL(s, c, λ)        balance.rs    Eqs. 27–34
//!   return (A, T)
//! ```
//! [`FootstepController`] runs it once per control period; `lipm.rs` holds the pendulum
//! (Eqs. 13–20) the three steps are built on.

pub mod balance;
pub(crate) mod config;
pub mod filter;
pub mod lipm;
pub mod reference;
pub(crate) mod timeline;

pub use config::{FootstepConfig, SagittalStepStrategy, ZmpBounds};

use crate::config_error::ConfigError;
use crate::faults::Faults;
use crate::joints::Side;
use crate::math;
use crate::types::{Amplitude, ComState, Command, Exchange, StepTimeCase, Zmp};
use balance::Offset2;
use filter::PredictiveFilter;
use lipm::PendulumConstants;
use reference::NominalStepTimer;
use timeline::{FramedState, Period, StepLimits, Timeline};

/// Everything Footstep Control computed in one tick (its result and the intermediates
/// that the paper's Figs. 12 and 14 plot).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FootstepOutput {
    /// A: swing amplitude for the motion generator.
    pub amplitude: Amplitude,
    /// T: time left until the next support exchange, s, in [0, T_max].
    pub step_time: f32,
    /// Z: the ZMP offset balance control expects (support frame), m.
    pub zmp: Zmp,
    /// S': the next footstep relative to the end-of-step CoM, m.
    pub footstep: Offset2,
    /// The next footstep relative to the support foot, m.
    pub footstep_location: Offset2,
    /// s: the nominal exchange state (support frame).
    pub nominal: ComState,
    /// Ť: the nominal time left in this step, s.
    pub nominal_step_time: f32,
    /// The nominal duration of a whole step on this support foot (τ_prev + τ), s.
    pub nominal_step_duration: f32,
    /// λ: the support foot this output was computed for.
    pub support: Side,
    /// True on the tick a support exchange was seen.
    pub support_exchanged: bool,
    /// rx: the measured CoM state (after range clamping).
    pub measured: ComState,
    /// mx: the filter's model state.
    pub filtered: ComState,
    /// tx: the latency-compensated state used by balance control.
    pub predicted: ComState,
    /// c': the achievable end-of-step state.
    pub achievable: ComState,
    /// Which case of Eq. (28) chose T.
    pub step_time_case: StepTimeCase,
    /// The predictive filter's blend factor b this tick.
    pub blend: f32,
    /// True if the step limits changed the footstep.
    pub footstep_limited: bool,
    /// True if this output is open loop (A = V̌, T = Ť).
    pub open_loop: bool,
    /// Faults raised this tick.
    pub faults: Faults,
}

impl FootstepOutput {
    /// Checks the guarantee of [`FootstepController::update`] under `cfg`: every state
    /// within [`PLAUSIBLE_POSITION`] / [`PLAUSIBLE_VELOCITY`], every other value finite,
    /// T ∈ [0, T_max], |A_x| ≤ [`FootstepConfig::max_sagittal_amplitude`],
    /// |A_y| ≤ 1 + max_step_width/g_y (g_y = ω − δ unless
    /// [`FootstepConfig::lateral_footstep_gain`] is set), |A_ψ| ≤ 1 and Z within
    /// `zmp_bounds` (the amplitude bounds up to 10⁻³ of rounding). Returns the first broken clause. The
    /// tests check every output with it; a robot may too.
    pub fn check(&self, cfg: &FootstepConfig) -> Result<(), &'static str> {
        let states = [
            self.measured,
            self.filtered,
            self.predicted,
            self.achievable,
            self.nominal,
        ];
        if !states.iter().all(plausible) {
            return Err("a CoM state beyond the plausible range");
        }
        let values = [
            self.amplitude.x,
            self.amplitude.y,
            self.amplitude.yaw,
            self.step_time,
            self.zmp.x,
            self.zmp.y,
            self.footstep.x,
            self.footstep.y,
            self.footstep_location.x,
            self.footstep_location.y,
            self.nominal_step_time,
            self.nominal_step_duration,
            self.blend,
        ];
        if !values.iter().all(|v| v.is_finite()) {
            return Err("a non-finite output");
        }
        if !(self.step_time >= 0.0 && self.step_time <= cfg.max_step_time) {
            return Err("T outside [0, max_step_time]");
        }
        if math::abs(self.amplitude.x) > cfg.max_sagittal_amplitude() + 1e-3 {
            return Err("|A_x| above max_sagittal_step / sagittal_exchange");
        }
        let lateral_gain = cfg.shape().lateral_footstep_gain;
        if math::abs(self.amplitude.y) > 1.0 + cfg.max_step_width / lateral_gain + 1e-3 {
            return Err("|A_y| above 1 + max_step_width / g_y");
        }
        if math::abs(self.amplitude.yaw) > 1.0 {
            return Err("|A_ψ| above 1");
        }
        let z = &cfg.zmp_bounds;
        if !(self.zmp.x >= z.x_min
            && self.zmp.x <= z.x_max
            && self.zmp.y >= z.y_min
            && self.zmp.y <= z.y_max)
        {
            return Err("Z outside zmp_bounds");
        }
        Ok(())
    }
}

/// Plausible CoM positions (m) and velocities (m/s); beyond them a measurement is
/// clamped (and flagged), and a filter model beyond them is reset to the measurement
/// (and flagged), so that no later arithmetic can overflow.
pub const PLAUSIBLE_POSITION: f32 = 5.0;
/// See [`PLAUSIBLE_POSITION`].
pub const PLAUSIBLE_VELOCITY: f32 = 20.0;

/// What footstep control gets each control period.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FootstepInput {
    /// V̌, the walking command (sanitised here: NaN → 0, clamped to [−1, 1]³).
    pub command: Command,
    /// rx: the CoM state from state estimation, in the frame of `measured_support`.
    /// It describes the robot `latency` seconds ago (the configured l).
    pub measured: ComState,
    /// The support foot state estimation reports with `measured` (as old as it).
    pub measured_support: Side,
    /// Time since the previous period, s; not finite or outside (0, 10ρ] counts as ρ.
    pub dt: f32,
    /// The support exchange the motion side executed since the previous period, if any.
    /// `None` when the caller has no motion-side clock: the exchange is then taken
    /// from the measurement (at the instant it describes), as in the paper.
    pub executed_exchange: Option<Exchange>,
    /// Capture steps (`true`, balance control) or the open-loop gait (`false`: A = V̌,
    /// T = Ť). The [`Controller`](crate::Controller) decides it each tick (its
    /// run-time switch, initially `FootstepConfig::closed_loop`, and the IMU fallback).
    pub closed_loop: bool,
}

/// Algorithm 6.1, once per control period, with its state: the predictive filter's
/// model, the commanded past (the last 32 commanded periods), the nominal step timer Ť, and the support
/// foot on footstep control's own clock.
///
/// # Latency and the support exchange
/// The step has one clock: footstep control's own. Its support foot λ changes when the
/// motion side executes the exchange it commanded ([`FootstepInput::executed_exchange`]),
/// Ť restarts then, and balance control runs for λ on the state predicted to *now*.
/// The measurement is l old: the filter's model mx lives at the measurement's instant
/// and is carried along the commanded periods by the LIPM, relocated at each executed
/// exchange to where that step's footstep lands (the CoM then plus S', within the step
/// limits, bounded). The measured support foot reconciles the two: it may show the
/// exchange earlier (the model is relocated then), or later (the model coasts without
/// blending for up to `exchange_tolerance`, then is reset to the measurement, flagged).
/// A measured exchange with no executed one (a caller without a motion-side clock, or a
/// foot that came down unasked) moves λ too. tx is mx carried from the measurement's
/// instant to now along the same timeline. See `docs/paper-notes.md`, "Latency and
/// the support exchange".
///
/// ```
/// use capture_step_core::footstep::{FootstepConfig, FootstepController, FootstepInput};
/// use capture_step_core::types::{ComState, Command};
/// use capture_step_core::Side;
///
/// let config = FootstepConfig::default();
/// let mut controller = FootstepController::new(&config)?;
/// // Every control period: the CoM state in the support-foot frame, and the support foot.
/// let out = controller.update(&config, &FootstepInput {
///     command: Command::new(0.5, 0.0, 0.0),
///     measured: ComState { x: 0.0, vx: 0.0, y: 0.19, vy: -0.1 },
///     measured_support: Side::Right,
///     dt: 0.01,
///     executed_exchange: None,
///     closed_loop: true,
/// });
/// // A and T go to the motion generator.
/// assert!(out.step_time >= 0.0 && out.amplitude.x.is_finite());
/// # Ok::<(), capture_step_core::ConfigError>(())
/// ```
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FootstepController {
    filter: PredictiveFilter,
    timer: NominalStepTimer,
    timeline: Timeline,
    /// λ on footstep control's clock.
    support: Side,
    /// The support foot of the model mx (the measurement's instant).
    model_support: Side,
    /// The measured support foot of the previous period.
    measured_support: Side,
    /// How far back the model state lies, s (l once running).
    model_age: f32,
    /// How long the model has been on another foot than the measurement, s.
    mismatch_time: f32,
    /// The landing the model was relocated by at its last exchange, until the measured
    /// support foot confirms the exchange (then it is corrected by the measurement).
    unconfirmed_landing: Option<Offset2>,
    /// The previous period's measurement (clamped), in its support frame.
    previous_measurement: ComState,
    last: Option<FootstepOutput>,
}

impl FootstepController {
    /// A controller for `config`, validated here; every [`update`](Self::update) takes
    /// the same configuration (the caller owns it: the [`Controller`](crate::Controller)
    /// owns the one `Config`).
    pub fn new(config: &FootstepConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(FootstepController {
            filter: PredictiveFilter::new(),
            timer: NominalStepTimer::default(),
            timeline: Timeline::default(),
            support: Side::Right,
            model_support: Side::Right,
            measured_support: Side::Right,
            model_age: 0.0,
            mismatch_time: 0.0,
            unconfirmed_landing: None,
            previous_measurement: ComState::default(),
            last: None,
        })
    }

    /// Forgets all state (filter, timeline, timer, support); the next tick starts afresh.
    pub fn reset(&mut self) {
        self.filter.reset();
        self.timeline.clear();
        self.timer = NominalStepTimer::default();
        self.last = None;
        self.mismatch_time = 0.0;
        self.model_age = 0.0;
        self.unconfirmed_landing = None;
    }

    /// The last output, if any.
    pub fn last_output(&self) -> Option<&FootstepOutput> {
        self.last.as_ref()
    }

    /// FOOTSTEPCONTROL(V̌, c, λ): one control period under `cfg` (the configuration the
    /// controller was built with; see the type's docs for how the latency and the
    /// support exchange are handled).
    ///
    /// Never panics; every output is finite, T ∈ [0, T_max],
    /// |A_x| ≤ [`FootstepConfig::max_sagittal_amplitude`], and the filter's model stays
    /// within [`PLAUSIBLE_POSITION`] / [`PLAUSIBLE_VELOCITY`].
    pub fn update(&mut self, cfg: &FootstepConfig, input: &FootstepInput) -> FootstepOutput {
        let shape = cfg.shape();
        let filter_params = cfg.filter_params();
        let constants = shape.constants(); // C_x, C_y
        let limits = StepLimits::of(cfg);
        let latency = cfg.latency;
        let dt = if input.dt > 0.0 && input.dt <= 10.0 * cfg.control_period {
            input.dt
        } else {
            cfg.control_period
        };
        let mut faults = Faults::NONE;
        let command = input.command.sanitized();
        faults.set_if(Faults::COMMAND_SANITIZED, command != input.command);
        let (rx, clamped) = clamp_measurement(&input.measured);
        faults.set_if(Faults::COM_CLAMPED, clamped);
        let measured_support = input.measured_support;
        // The command's nominal gait, once per period (Eqs. 21–23).
        let gait = reference::NominalGait::new(&shape, &command);

        let mut exchanged = false;
        match self.last {
            None => {
                // Start: the measurement's foot supports, the model is the measurement.
                self.filter.reset();
                self.timeline.clear();
                self.support = measured_support;
                self.model_support = measured_support;
                self.measured_support = measured_support;
                self.model_age = latency;
                self.mismatch_time = 0.0;
                // A step is taken to start now (the start of a walk, as in the paper).
                self.timer.restart(gait.step_duration);
                exchanged = true;
            }
            Some(last) => {
                // The period that just ended, as commanded.
                self.timeline.push(Period {
                    duration: dt,
                    support: last.support,
                    zmp: last.zmp,
                    footstep: last.footstep,
                    exchange_after: None,
                });
                self.timer.decrement(dt);
                // Footstep control's clock: the exchange the motion side executed.
                if let Some(e) = input.executed_exchange {
                    if e.support != self.support {
                        let age = if e.age.is_finite() {
                            math::clamp(e.age, 0.0, 2.0 * dt)
                        } else {
                            0.0
                        };
                        self.timeline.record_exchange(age, self.support);
                        self.support = e.support;
                        self.timer.restart(gait.step_duration - age);
                        exchanged = true;
                    }
                }
                // Carry the model from its instant to the new measurement's instant.
                let from = self.model_age + dt;
                let mut state = FramedState {
                    com: *self.filter.model(),
                    support: self.model_support,
                };
                let crossed = self
                    .timeline
                    .integrate(constants, &limits, &mut state, from, latency);
                self.filter.set_model(state.com);
                self.filter.advance_clock(from - latency);
                if crossed.is_some() {
                    self.filter.restart_clock();
                    self.unconfirmed_landing = crossed;
                }
                self.model_support = state.support;
                self.model_age = latency;
            }
        }

        // Reconcile the model's support foot with the measured one.
        let measured_flipped = measured_support != self.measured_support;
        self.measured_support = measured_support;
        let mut blend_allowed = true;
        if self.model_support != measured_support {
            if measured_flipped {
                // The measurement shows an exchange the model has not reached: it came
                // earlier than executed, or without an executed one.
                let pending = self
                    .timeline
                    .take_exchange_younger_than(latency, measured_support);
                let footstep = pending
                    .or_else(|| self.timeline.latest_footstep_off(self.model_support))
                    .or(self.last.map(|l| l.footstep))
                    .unwrap_or_default();
                let landing = limits.landing(self.filter.model(), &footstep, self.model_support);
                self.filter.relocate(landing.x, landing.y);
                self.unconfirmed_landing = Some(landing);
                self.model_support = measured_support;
                if pending.is_none() && self.support != measured_support {
                    // Nothing was executed: the step ended at the measurement's instant.
                    self.support = measured_support;
                    self.timer.restart(gait.step_duration - latency);
                    exchanged = true;
                }
                self.mismatch_time = 0.0;
            } else {
                // The model crossed an executed exchange the measurement does not show
                // yet: coast, and after the tolerance believe the measurement.
                self.mismatch_time += dt;
                blend_allowed = false;
                if self.mismatch_time > cfg.exchange_tolerance {
                    faults.insert(Faults::EXCHANGE_MISMATCH);
                    self.filter.reset();
                    self.model_support = measured_support;
                    self.timeline.clear();
                    self.unconfirmed_landing = None;
                    if self.support != measured_support {
                        self.support = measured_support;
                        exchanged = true;
                    }
                    self.mismatch_time = 0.0;
                    blend_allowed = true;
                }
            }
        } else {
            self.mismatch_time = 0.0;
        }

        // Where the foot actually went: at the measured exchange the measurement jumps
        // from the old foot's frame to the new one's; the jump (one period apart, carried
        // by the free pendulum) is the new foot's position in the old frame. The model's
        // landing is moved toward it by `measured_landing_weight`.
        let landing = self.unconfirmed_landing.take_if(|_| measured_flipped);
        let w = cfg.measured_landing_weight;
        if self.model_support == measured_support && w > 0.0 {
            if let Some(landing) = landing {
                // The exchange fell τ before this measurement's instant: the previous
                // measurement moved about the old foot (under the ZMP commanded then)
                // for dt − τ, and about the new one for τ.
                let (tau, zmp_before) = match self.timeline.latest_exchange() {
                    Some((age, zmp)) => (math::clamp(age - latency, 0.0, dt), zmp),
                    None => (0.5 * dt, Zmp::default()),
                };
                let measured_landing = measured_landing(
                    constants,
                    &self.previous_measurement,
                    &zmp_before,
                    dt - tau,
                    &rx,
                    tau,
                );
                if measured_landing.x.is_finite() && measured_landing.y.is_finite() {
                    let measured_landing =
                        limits.clamp(&measured_landing, measured_support.other());
                    self.filter.relocate_model_only(
                        w * (measured_landing.x - landing.x),
                        w * (measured_landing.y - landing.y),
                    );
                }
            }
        }
        if rx.is_finite() {
            self.previous_measurement = rx;
        }

        // PREDICTIVEFILTER: blend rx into mx (Eqs. 24–26), keep mx plausible.
        let (blend, rejected) = if blend_allowed {
            self.filter.correct(&filter_params, &rx)
        } else {
            (0.0, false)
        };
        faults.set_if(Faults::COM_REJECTED, rejected);
        if !plausible(self.filter.model()) {
            faults.insert(Faults::MODEL_RESET);
            self.filter.reset();
            let _ = self.filter.correct(&filter_params, &rx);
        }
        // tx: mx carried from the measurement's instant to now.
        let mut predicted = FramedState {
            com: *self.filter.model(),
            support: self.model_support,
        };
        self.timeline
            .integrate(constants, &limits, &mut predicted, latency, 0.0);
        if predicted.support != self.support {
            // The timeline does not reach back far enough (after a reset): take the
            // step at once with the newest footstep.
            let footstep = self
                .timeline
                .latest_footstep_off(predicted.support)
                .unwrap_or_default();
            let landing = limits.landing(&predicted.com, &footstep, predicted.support);
            predicted.com.x -= landing.x;
            predicted.com.y -= landing.y;
        }
        let predicted = if plausible(&predicted.com) {
            predicted.com
        } else {
            faults.insert(Faults::MODEL_RESET);
            clamp_measurement(&predicted.com).0
        };
        let predicted = if predicted.is_finite() {
            predicted
        } else {
            ComState::default()
        };

        let support = self.support;
        let nominal = gait.step(&shape, support);
        let nominal_step_time = self.timer.remaining;
        let common = FootstepOutput {
            nominal: nominal.exchange_state,
            nominal_step_duration: nominal.step_duration,
            nominal_step_time,
            support,
            support_exchanged: exchanged,
            // A rejected (non-finite) measurement is reported as the last good one, so
            // that no output or telemetry value is ever NaN.
            measured: if rx.is_finite() {
                rx
            } else {
                self.previous_measurement
            },
            filtered: *self.filter.model(),
            predicted,
            blend,
            faults,
            ..FootstepOutput::default()
        };
        let output = if input.closed_loop {
            // BALANCECONTROL.
            let b = balance::balance_control(
                &cfg.balance_params(),
                &command,
                &nominal,
                nominal_step_time,
                &predicted,
            );
            FootstepOutput {
                amplitude: b.amplitude,
                step_time: b.step_time,
                zmp: b.zmp,
                footstep: b.footstep,
                footstep_location: b.footstep_location,
                // c' is predicted over T (up to T_max, cosh(C·T_max)-fold): reported
                // within the plausible range like every other state.
                achievable: clamp_measurement(&b.achievable).0,
                step_time_case: b.step_time_case,
                footstep_limited: b.footstep_limited,
                open_loop: false,
                ..common
            }
        } else {
            let amplitude = Amplitude {
                x: command.x,
                y: command.y,
                yaw: command.yaw,
            };
            let footstep = balance::footstep_from_amplitude(&shape, &command, &nominal, &amplitude);
            let step_time = math::clamp(nominal_step_time, 0.0, cfg.max_step_time);
            // The open-loop gait commands no ZMP; predict the exchange state with Z = 0.
            let achievable = lipm::predict(constants, &predicted, &Zmp::default(), step_time);
            FootstepOutput {
                amplitude,
                step_time,
                zmp: Zmp::default(),
                footstep,
                footstep_location: limits.landing(&achievable, &footstep, support),
                achievable: clamp_measurement(&achievable).0,
                step_time_case: StepTimeCase::LateralExchange,
                footstep_limited: false,
                open_loop: true,
                ..common
            }
        };
        self.last = Some(output);
        output
    }
}

/// Where the new support foot is, in the old foot's frame, from the measurements on
/// either side of a support exchange: `before` (old frame) moved `before_time` s about
/// the old foot under `zmp_before`, then the exchange, then `after_time` s about the new
/// foot (Z = 0) to `after` (new frame). Solves
/// after.x = (b.x − F.x)·cosh(Cτ) + b.ẋ/C·sinh(Cτ) for F (per axis), b the state at the
/// exchange.
fn measured_landing(
    constants: PendulumConstants,
    before: &ComState,
    zmp_before: &Zmp,
    before_time: f32,
    after: &ComState,
    after_time: f32,
) -> Offset2 {
    let b = lipm::predict(constants, before, zmp_before, before_time);
    let axis = |k: f32, position: f32, velocity: f32, after: f32| {
        let kt = k * after_time;
        position + velocity / k * math::tanh(kt) - after / math::cosh(kt)
    };
    Offset2 {
        x: axis(constants.sagittal, b.x, b.vx, after.x),
        y: axis(constants.lateral, b.y, b.vy, after.y),
    }
}

/// True if every component is finite and within the plausible ranges.
fn plausible(s: &ComState) -> bool {
    s.is_finite()
        && math::abs(s.x) <= PLAUSIBLE_POSITION
        && math::abs(s.y) <= PLAUSIBLE_POSITION
        && math::abs(s.vx) <= PLAUSIBLE_VELOCITY
        && math::abs(s.vy) <= PLAUSIBLE_VELOCITY
}

/// Clamps a measured state into the plausible range; NaN stays NaN (the filter rejects
/// it). Returns the state and whether anything was clamped.
fn clamp_measurement(m: &ComState) -> (ComState, bool) {
    let f = |v: f32, limit: f32| {
        if v.is_nan() {
            v
        } else {
            math::clamp(v, -limit, limit)
        }
    };
    let c = ComState {
        x: f(m.x, PLAUSIBLE_POSITION),
        vx: f(m.vx, PLAUSIBLE_VELOCITY),
        y: f(m.y, PLAUSIBLE_POSITION),
        vy: f(m.vy, PLAUSIBLE_VELOCITY),
    };
    let changed = c.x.to_bits() != m.x.to_bits()
        || c.vx.to_bits() != m.vx.to_bits()
        || c.y.to_bits() != m.y.to_bits()
        || c.vy.to_bits() != m.vy.to_bits();
    (c, changed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::AxisState;
    use capture_step_testkit::strategies::wild_f32;
    use proptest::prelude::*;

    fn check_output(cfg: &FootstepConfig, out: &FootstepOutput) -> Result<(), TestCaseError> {
        out.check(cfg)
            .map_err(|e| TestCaseError::fail(test_std::format!("{e} in {out:?}")))
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]
        #[test]
        fn adversarial_input_never_panics_nor_yields_nan(
            inputs in proptest::collection::vec((wild_f32(10.0), wild_f32(10.0), wild_f32(10.0), wild_f32(10.0), wild_f32(10.0), wild_f32(10.0), wild_f32(10.0), any::<bool>(), wild_f32(10.0)), 1..40),
            closed_loop in any::<bool>(),
            lateral_footstep_gain in prop_oneof![Just(0.0f32), 0.005f32..0.5],
            sagittal_footstep_gain in prop_oneof![Just(0.0f32), 0.005f32..0.5],
        ) {
            // The paper's divisors of Eqs. (32)–(33), σ and ω − δ (0), or any valid
            // g_x, g_y: the bounds on A follow them.
            let cfg = FootstepConfig { lateral_footstep_gain, sagittal_footstep_gain, ..FootstepConfig::default() };
            let mut ctl = FootstepController::new(&cfg).unwrap();
            for (x, vx, y, vy, cx, cy, cyaw, right, hint) in inputs {
                let support = if right { Side::Right } else { Side::Left };
                let out = ctl.update(&cfg, &FootstepInput { command: Command::new(cx, cy, cyaw), measured: ComState { x, vx, y, vy }, measured_support: support, dt: 0.01, executed_exchange: Some(Exchange { support: support.other(), age: hint }), closed_loop });
                check_output(&cfg, &out)?;
            }
        }

        #[test]
        fn a_support_sign_that_contradicts_the_state_is_survived(y in 0.05f32..0.4, vy in -1.0f32..1.0, vx in -1.0f32..1.0) {
            // The CoM on the right of the right foot (λ = +1 says it should be on the left).
            let cfg = FootstepConfig::default();
            let mut ctl = FootstepController::new(&cfg).unwrap();
            for _ in 0..50 {
                let out = ctl.update(&cfg, &FootstepInput { command: Command::new(0.5, 0.0, 0.0), measured: ComState { x: 0.0, vx, y: -y, vy }, measured_support: Side::Right, dt: 0.01, executed_exchange: None, closed_loop: true });
                check_output(&cfg, &out)?;
            }
        }
    }

    #[test]
    fn faults_are_flagged_and_clear_when_data_is_good_again() {
        let cfg = FootstepConfig::default();
        let mut ctl = FootstepController::new(&cfg).unwrap();
        let good = ComState {
            x: 0.0,
            vx: 0.0,
            y: 0.19,
            vy: -0.1,
        };
        assert!(
            ctl.update(
                &cfg,
                &FootstepInput {
                    command: Command::default(),
                    measured: good,
                    measured_support: Side::Right,
                    dt: 0.01,
                    executed_exchange: None,
                    closed_loop: true
                }
            )
            .faults
            .is_empty()
        );
        let bad = ComState {
            x: f32::NAN,
            ..good
        };
        let out = ctl.update(
            &cfg,
            &FootstepInput {
                command: Command::default(),
                measured: bad,
                measured_support: Side::Right,
                dt: 0.01,
                executed_exchange: None,
                closed_loop: true,
            },
        );
        assert!(out.faults.contains(Faults::COM_REJECTED));
        let out = ctl.update(
            &cfg,
            &FootstepInput {
                command: Command::default(),
                measured: ComState { vx: 1e30, ..good },
                measured_support: Side::Right,
                dt: 0.01,
                executed_exchange: None,
                closed_loop: true,
            },
        );
        assert!(
            out.faults.contains(Faults::COM_CLAMPED) && !out.faults.contains(Faults::COM_REJECTED)
        );
        let out = ctl.update(
            &cfg,
            &FootstepInput {
                command: Command::new(f32::NAN, 2.0, 0.0),
                measured: good,
                measured_support: Side::Right,
                dt: 0.01,
                executed_exchange: None,
                closed_loop: true,
            },
        );
        assert!(out.faults.contains(Faults::COMMAND_SANITIZED));
        let out = ctl.update(
            &cfg,
            &FootstepInput {
                command: Command::default(),
                measured: good,
                measured_support: Side::Right,
                dt: 0.01,
                executed_exchange: None,
                closed_loop: true,
            },
        );
        assert!(out.faults.is_empty());
    }

    #[test]
    fn invalid_configurations_are_rejected_with_the_parameter_named() {
        let base = FootstepConfig::default();
        let cases: [(FootstepConfig, &str); 8] = [
            (
                FootstepConfig {
                    pendulum_constant: f32::NAN,
                    ..base
                },
                "footstep.pendulum_constant",
            ),
            (
                FootstepConfig {
                    pendulum_constant: 0.0,
                    ..base
                },
                "footstep.pendulum_constant",
            ),
            (
                FootstepConfig {
                    min_lateral_exchange: 0.1,
                    ..base
                },
                "footstep.min_lateral_exchange",
            ),
            (
                FootstepConfig {
                    max_lateral_exchange: 0.19,
                    ..base
                },
                "footstep.max_lateral_exchange",
            ),
            (
                FootstepConfig {
                    zmp_bounds: ZmpBounds {
                        x_min: 0.01,
                        ..base.zmp_bounds
                    },
                    ..base
                },
                "footstep.zmp_bounds.x_min",
            ),
            (
                FootstepConfig {
                    tipping_step_time: 3.0,
                    ..base
                },
                "footstep.tipping_step_time",
            ),
            (
                FootstepConfig {
                    max_sagittal_step: 0.1,
                    ..base
                },
                "footstep.max_sagittal_step",
            ),
            (
                FootstepConfig {
                    filter_min_blend: 1.5,
                    ..base
                },
                "footstep.filter_min_blend",
            ),
        ];
        for (cfg, name) in cases {
            let err = FootstepController::new(&cfg).err().unwrap();
            assert_eq!(err.parameter, name, "{err}");
        }
        assert!(FootstepController::new(&base).is_ok());
    }

    #[test]
    fn open_loop_returns_the_command_and_the_nominal_time() {
        let cfg = FootstepConfig::default();
        let mut ctl = FootstepController::new(&cfg).unwrap();
        let cmd = Command::new(0.3, -0.2, 0.1);
        // Far off the nominal orbit: open loop ignores it.
        let out = ctl.update(
            &cfg,
            &FootstepInput {
                command: cmd,
                measured: ComState {
                    x: 0.1,
                    vx: 0.5,
                    y: 0.1,
                    vy: 0.3,
                },
                measured_support: Side::Left,
                dt: 0.01,
                executed_exchange: None,
                closed_loop: false,
            },
        );
        assert!(out.open_loop);
        assert_eq!(
            out.amplitude,
            Amplitude {
                x: 0.3,
                y: -0.2,
                yaw: 0.1
            }
        );
        assert_eq!(out.step_time, out.nominal_step_time);
        let out2 = ctl.update(
            &cfg,
            &FootstepInput {
                command: cmd,
                measured: ComState {
                    x: 0.1,
                    vx: 0.5,
                    y: 0.1,
                    vy: 0.3,
                },
                measured_support: Side::Left,
                dt: 0.01,
                executed_exchange: None,
                closed_loop: false,
            },
        );
        assert!((out.step_time - out2.step_time - cfg.control_period).abs() < 1e-6);
        // And back to capture steps at run time.
        assert!(
            !ctl.update(
                &cfg,
                &FootstepInput {
                    command: cmd,
                    measured: ComState {
                        x: 0.0,
                        vx: 0.1,
                        y: -0.2,
                        vy: 0.0
                    },
                    measured_support: Side::Left,
                    dt: 0.01,
                    executed_exchange: None,
                    closed_loop: true
                }
            )
            .open_loop
        );
    }

    #[test]
    fn default_sigma_is_the_converted_reference_value() {
        // cap_gait: apex velocity 0.25 m/s at V̌_x = 1; the symmetric step with apex
        // velocity v reaches v·sinh(Cτ)/C at τ.
        let cfg = FootstepConfig::default();
        let tau = math::acosh(cfg.min_lateral_exchange / cfg.lateral_apex_distance)
            / cfg.pendulum_constant;
        let apex = lipm::predict_axis(
            cfg.pendulum_constant,
            tau,
            AxisState {
                position: 0.0,
                velocity: 0.25,
            },
        );
        assert!((apex.position - cfg.sagittal_exchange).abs() < 1e-6);
        assert!((cfg.pendulum_constant * cfg.pendulum_constant - 3.98).abs() < 1e-5);
    }
}
