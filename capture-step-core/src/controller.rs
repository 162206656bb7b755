//! The whole Fig. 1 loop behind one call: [`Controller::tick`].
//!
//! ```text
//! Sensors (joint angles, IMU, dt)
//!   → estimation   attitude → tilted pose → support λ, footstep frame → CoM state c
//!   → footstep     reference s(V̌, λ); predictive filter; balance control → (A, T)
//!   → motion       phase += dt·ν/T; primitives(A, phase) → leg/arm interface → limits
//!   → JointTargets (+ a Telemetry snapshot of every intermediate)
//! ```
//!
//! The controller owns one of each block plus the mode machine
//! `Halt → Starting → Walking → Stopping → Halt`, and `Fallen`; it does nothing else.
//!
//! # Bad input: the policy
//! | input | what happens | flag |
//! |---|---|---|
//! | a joint angle NaN, ±inf or beyond ±`joint_angle_limit` | state estimation uses that joint's last good value (0 if none) | `JOINT_ANGLE_INVALID` |
//! | IMU missing, non-finite, absurd, or repeating the same bits for `stale_tick_limit` ticks (1 s) | the attitude holds (or coasts on the gyro); after `imu_fault_timeout` footstep control falls back to the open-loop gait (A = V̌, T = Ť), which needs no CoM state | `IMU_*`, `OPEN_LOOP_FALLBACK` |
//!
//! A simulator that reports a perfectly constant attitude trips `IMU_STALE` after a
//! second: give simulated IMUs their sensor noise.
//! | `dt` NaN, below `estimation.min_dt` or above `estimation.max_dt` | the CoM differentiator restarts; the motion phase, the filter's model and Ť advance by one nominal period ρ | `TIME_JUMP` |
//! | CoM state non-finite or implausible | the predictive filter coasts on its model, or clamps it | `COM_REJECTED`, `COM_CLAMPED` |
//! | command non-finite or outside [−1, 1]³ | NaN → 0, clamped | `COMMAND_SANITIZED` |
//! | trunk tilt beyond `fall_tilt` | stop stepping, blend to the halt pose, mode `Fallen` until the trunk is upright again for `fall_recovery_time` | `FALLEN` |
//!
//! Every flag clears as soon as its cause is gone. No input makes `tick` panic or
//! return a NaN or out-of-limit target: the motion generator's hard joint limits are the
//! last step of every tick.

use crate::config::Config;
use crate::config_error::{ConfigError, check};
use crate::estimation::{EstimationInput, ImuReading, StateEstimator};
use crate::footstep::{
    Amplitude, ComState, Command, Exchange, FootstepController, FootstepInput, FootstepOutput,
    StepTimeCase, Zmp,
};
use crate::joints::{JointArray, Side};
use crate::math;
use crate::motion::primitives::SwingAmplitude;
use crate::motion::{MotionGenerator, MotionInput};

/// What the robot reports each control cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Sensors {
    /// Measured joint angles q̂, rad, in the conventions of [`crate::joints`].
    pub joint_angles: JointArray<f32>,
    /// The IMU's reading this cycle.
    pub imu: ImuReading,
    /// Time since the previous tick, s (nominally the control period). State estimation
    /// and the motion phase use it; footstep control assumes the configured period ρ
    /// (`footstep.control_period`), so jitter is tolerated but a different loop rate
    /// needs ρ configured to match.
    pub dt: f32,
}

/// Joint position targets q, rad: finite and within the configured joint limits.
pub type JointTargets = JointArray<f32>;

/// The controller's mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Mode {
    /// Standing in the halt pose.
    #[default]
    Halt,
    /// Blending from the halt pose into stepping in place.
    Starting,
    /// Walking: the command is followed, capture steps (or the open loop) active.
    Walking,
    /// Blending from stepping back to the halt pose (entered from `Walking` at a support
    /// exchange, or from `Starting` at once when walking is no longer requested).
    Stopping,
    /// The trunk tilted beyond the fall threshold: no stepping, halt pose.
    Fallen,
}

/// Fault flags of one tick (a bit set; see the module docs for the policy).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Faults(pub u16);

impl Faults {
    /// No fault.
    pub const NONE: Faults = Faults(0);
    /// A joint angle was invalid and replaced.
    pub const JOINT_ANGLE_INVALID: Faults = Faults(1 << 0);
    /// The IMU reading was invalid (non-finite or implausible).
    pub const IMU_INVALID: Faults = Faults(1 << 1);
    /// The IMU repeated the same reading for too long.
    pub const IMU_STALE: Faults = Faults(1 << 2);
    /// No IMU reading this tick.
    pub const IMU_MISSING: Faults = Faults(1 << 3);
    /// `dt` was not usable.
    pub const TIME_JUMP: Faults = Faults(1 << 4);
    /// The CoM state was not finite; the filter coasted.
    pub const COM_REJECTED: Faults = Faults(1 << 5);
    /// The CoM state was implausible and clamped.
    pub const COM_CLAMPED: Faults = Faults(1 << 6);
    /// The command was sanitised.
    pub const COMMAND_SANITIZED: Faults = Faults(1 << 7);
    /// The robot is considered fallen.
    pub const FALLEN: Faults = Faults(1 << 8);
    /// Footstep control fell back to the open-loop gait because of IMU faults.
    pub const OPEN_LOOP_FALLBACK: Faults = Faults(1 << 9);

    /// True if every flag of `other` is set.
    pub const fn contains(self, other: Faults) -> bool {
        self.0 & other.0 == other.0
    }

    /// True if no flag is set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    fn set_if(&mut self, flag: Faults, condition: bool) {
        if condition {
            self.0 |= flag.0;
        }
    }
}

/// Parameters of the controller's own logic (the blocks have their own configs).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ControllerConfig {
    /// Largest change of V̌_x per second while walking forward (V̌_x > 0, or starting
    /// from 0 toward positive), speeding up or slowing down, 1/s.
    pub forward_acceleration: f32,
    /// Largest change of V̌_x per second while walking backward (V̌_x < 0, or starting
    /// from 0 toward negative), 1/s.
    pub backward_acceleration: f32,
    /// Largest change of V̌_y per second, 1/s.
    pub lateral_acceleration: f32,
    /// Largest change of V̌_ψ per second, 1/s.
    pub rotational_acceleration: f32,
    /// The command vector is scaled down to at most this Euclidean norm, 1.
    pub command_norm_limit: f32,
    /// A command whose components are all below this is "about zero" (stopping), 1.
    pub stop_threshold: f32,
    /// Trunk tilt (rad, from vertical) beyond which the robot is fallen.
    pub fall_tilt: f32,
    /// Trunk tilt (rad) below which a fallen robot counts as upright again.
    pub fall_recovery_tilt: f32,
    /// How long (s) it must stay upright before `Fallen` returns to `Halt`.
    pub fall_recovery_time: f32,
    /// How long (s) IMU faults may last before footstep control falls back to open loop.
    pub imu_fault_timeout: f32,
    /// Which event ends a step for footstep control (its support foot and Ť).
    pub step_clock: StepClock,
}

/// Which event ends a step for footstep control (`docs/paper-notes.md`, "Latency and
/// the support exchange").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum StepClock {
    /// The support foot state estimation measures (the paper): the exchange is taken
    /// at the instant the delayed measurement describes, and the filter carries the
    /// state from there to now. Right for compliant servos, whose foot lands well after
    /// the motion phase switched legs.
    #[default]
    MeasuredSupport,
    /// The motion generator's phase crossing: exact when the legs follow the phase
    /// without lag (stiff servos; the pendulum world realises its steps this way).
    MotionPhase,
}

impl Default for ControllerConfig {
    /// The reference robot's values (command acceleration limits, fall trigger 0.7 rad).
    fn default() -> Self {
        ControllerConfig {
            forward_acceleration: 0.6,
            backward_acceleration: 0.4,
            lateral_acceleration: 0.6,
            rotational_acceleration: 0.8,
            command_norm_limit: 1.0,
            stop_threshold: 0.02,
            fall_tilt: 0.7,
            fall_recovery_tilt: 0.3,
            fall_recovery_time: 1.0,
            imu_fault_timeout: 0.2,
            step_clock: StepClock::MeasuredSupport,
        }
    }
}

impl ControllerConfig {
    /// Checks every parameter; the error names the first offending one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        // From 0 to full command in 100 s at the slowest, in 10 ms at the fastest.
        let (slow, fast) = (0.01, 100.0);
        check::range(
            "controller.forward_acceleration",
            self.forward_acceleration,
            slow,
            fast,
        )?;
        check::range(
            "controller.backward_acceleration",
            self.backward_acceleration,
            slow,
            fast,
        )?;
        check::range(
            "controller.lateral_acceleration",
            self.lateral_acceleration,
            slow,
            fast,
        )?;
        check::range(
            "controller.rotational_acceleration",
            self.rotational_acceleration,
            slow,
            fast,
        )?;
        // Up to the norm of (1, 1, 1).
        check::range(
            "controller.command_norm_limit",
            self.command_norm_limit,
            0.01,
            1.75,
        )?;
        check::range("controller.stop_threshold", self.stop_threshold, 0.0, 0.5)?;
        check::range("controller.fall_tilt", self.fall_tilt, 0.05, 1.5)?;
        // Above about 1°: a real IMU never reads exactly upright, so a smaller threshold
        // would make `Fallen` permanent.
        check::range(
            "controller.fall_recovery_tilt",
            self.fall_recovery_tilt,
            0.02,
            1.5,
        )?;
        check::exceeds(
            "controller.fall_tilt",
            self.fall_tilt,
            "controller.fall_recovery_tilt",
            self.fall_recovery_tilt,
        )?;
        check::range(
            "controller.fall_recovery_time",
            self.fall_recovery_time,
            0.0,
            60.0,
        )?;
        check::range(
            "controller.imu_fault_timeout",
            self.imu_fault_timeout,
            0.0,
            10.0,
        )?;
        Ok(())
    }
}

/// Everything needed to plot the paper's Figs. 5, 12 and 14 for one tick. `Copy`, small.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Telemetry {
    /// Controller time: the sum of the usable `dt`s, s (accumulated in whole
    /// microseconds, so it does not stall; the `f32` shown here resolves 1 ms up to
    /// about 4.6 h and 0.03 s at 73 h).
    pub time: f32,
    /// The mode after this tick.
    pub mode: Mode,
    /// Faults of this tick.
    pub faults: Faults,
    /// The acceleration-limited command V̌ used this tick.
    pub command: Command,
    /// The support foot λ from state estimation.
    pub support: Side,
    /// True if state estimation saw a support exchange this tick.
    pub support_exchanged: bool,
    /// Motion phase μ, rad.
    pub phase: f32,
    /// Gait weight (0 = halt pose, 1 = full gait).
    pub gait_weight: f32,
    /// Trunk roll and pitch used for the tilted pose, rad.
    pub trunk_roll: f32,
    /// Trunk pitch, rad.
    pub trunk_pitch: f32,
    /// Swing minus support sole height, m.
    pub foot_height_difference: f32,
    /// rx: raw CoM state from state estimation (footstep frame).
    pub com_measured: ComState,
    /// mx: the predictive filter's model state.
    pub com_filtered: ComState,
    /// tx: the latency-compensated state balance control used.
    pub com_predicted: ComState,
    /// s: the nominal exchange state.
    pub nominal: ComState,
    /// Z: ZMP offset, m.
    pub zmp: Zmp,
    /// A: swing amplitude from footstep control.
    pub amplitude: Amplitude,
    /// T: step time from footstep control, s.
    pub step_time: f32,
    /// The step time actually handed to the motion generator (T resynchronised with the
    /// motion phase, see [`motion_step_time`]), s.
    pub motion_step_time: f32,
    /// Ť: nominal step time left, s.
    pub nominal_step_time: f32,
    /// The case of Eq. (28) that chose T.
    pub step_time_case: StepTimeCase,
    /// True if capture steps were active (not open loop) this tick.
    pub closed_loop: bool,
}

/// The Capture Step controller: one [`tick`](Controller::tick) per control cycle.
///
/// ```
/// use capture_step_core::{Config, Controller, Command, Sensors, JointArray, Mode};
/// use capture_step_core::estimation::ImuReading;
///
/// let mut controller = Controller::new(&Config::default())?;
/// controller.set_walking(true);
/// controller.set_command(Command::new(0.3, 0.0, 0.0));
/// let mut measured = JointArray::splat(0.0);
/// for i in 0..300 {
///     // A real IMU is never bit-identical from one cycle to the next.
///     let wobble = 1e-4 * (i % 7) as f32;
///     let sensors = Sensors {
///         joint_angles: measured,
///         imu: ImuReading::Attitude { roll: wobble, pitch: -wobble },
///         dt: 0.01,
///     };
///     let targets = controller.tick(&sensors);
///     assert!(targets.0.iter().all(|q| q.is_finite()));
///     measured = targets; // a perfectly tracking servo, for the example
/// }
/// assert_eq!(controller.telemetry().mode, Mode::Walking);
/// assert!(controller.telemetry().closed_loop);
/// # Ok::<(), capture_step_core::ConfigError>(())
/// ```
#[derive(Clone, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Controller {
    config: Config,
    estimator: StateEstimator,
    footstep: FootstepController,
    motion: MotionGenerator,
    mode: Mode,
    walking_requested: bool,
    closed_loop_requested: bool,
    target_command: Command,
    command: Command,
    upright_time: f32,
    imu_fault_time: f32,
    time_us: u64,
    /// The support exchange the motion generator executed last tick (its age then).
    executed_exchange: Option<Exchange>,
    telemetry: Telemetry,
}

impl Controller {
    /// A controller for `config`, validated once here: an invalid configuration gives
    /// the [`ConfigError`] that names the parameter and the reason.
    pub fn new(config: &Config) -> Result<Controller, ConfigError> {
        config.validate()?;
        let mut footstep = FootstepController::new(&config.footstep)?;
        footstep.set_closed_loop(config.footstep.closed_loop);
        Ok(Controller {
            config: *config,
            estimator: StateEstimator::new(&config.estimation)?,
            footstep,
            motion: MotionGenerator::new(&config.motion)?,
            mode: Mode::Halt,
            walking_requested: false,
            closed_loop_requested: config.footstep.closed_loop,
            target_command: Command::default(),
            command: Command::default(),
            upright_time: 0.0,
            imu_fault_time: 0.0,
            time_us: 0,
            executed_exchange: None,
            telemetry: Telemetry::default(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Sets the walking command V̌ ∈ [−1, 1]³ (sagittal, lateral, rotational). It is
    /// approached within the acceleration limits; non-finite components count as 0.
    pub fn set_command(&mut self, command: Command) {
        self.target_command = command;
    }

    /// Asks to walk (`true`) or to stand (`false`). Walking starts from the halt pose
    /// with a blend; stopping waits until the command has ramped to about zero and a
    /// support exchange happens.
    pub fn set_walking(&mut self, walking: bool) {
        self.walking_requested = walking;
    }

    /// Capture steps (`true`) or the open-loop gait (`false`), switchable at run time.
    pub fn set_closed_loop(&mut self, closed_loop: bool) {
        self.closed_loop_requested = closed_loop;
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The telemetry of the last tick.
    pub fn telemetry(&self) -> Telemetry {
        self.telemetry
    }

    /// One control cycle: the whole Fig. 1 loop.
    pub fn tick(&mut self, sensors: &Sensors) -> JointTargets {
        let limits = self.config.controller;
        let period = self.config.footstep.control_period;
        let mut faults = Faults::NONE;

        // State estimation.
        let estimate = self.estimator.update(
            &self.config.estimation,
            &EstimationInput {
                joint_angles: &sensors.joint_angles,
                imu: sensors.imu,
                dt: sensors.dt,
            },
        );
        let ef = estimate.faults;
        use crate::estimation::EstimationFaults as E;
        faults.set_if(
            Faults::JOINT_ANGLE_INVALID,
            ef.contains(E::JOINT_ANGLE_INVALID),
        );
        faults.set_if(Faults::IMU_INVALID, ef.contains(E::IMU_INVALID));
        faults.set_if(Faults::IMU_STALE, ef.contains(E::IMU_STALE));
        faults.set_if(Faults::IMU_MISSING, ef.contains(E::IMU_MISSING));
        let time_jump = ef.contains(E::TIME_JUMP);
        faults.set_if(Faults::TIME_JUMP, time_jump);
        // A usable dt, or at most one nominal period for the motion phase.
        let dt = if time_jump { period } else { sensors.dt };
        self.time_us = self.time_us.saturating_add((dt * 1.0e6) as u64);

        let imu_fault =
            ef.contains(E::IMU_INVALID) || ef.contains(E::IMU_STALE) || ef.contains(E::IMU_MISSING);
        self.imu_fault_time = if imu_fault {
            (self.imu_fault_time + dt).min(1.0e3)
        } else {
            0.0
        };
        let open_loop_fallback = self.imu_fault_time > limits.imu_fault_timeout;
        faults.set_if(Faults::OPEN_LOOP_FALLBACK, open_loop_fallback);

        // Fall detection from the trunk tilt.
        let tilt = trunk_tilt(estimate.trunk_roll, estimate.trunk_pitch);
        self.update_fall(tilt, dt);

        // Command: acceleration-limited toward the target (zero while not walking).
        let wanted = if self.walking_requested && self.mode == Mode::Walking {
            self.target_command
        } else {
            Command::default()
        };
        let (wanted, sanitized) = limit_norm(wanted, limits.command_norm_limit);
        faults.set_if(
            Faults::COMMAND_SANITIZED,
            sanitized && self.walking_requested,
        );
        // The per-axis ramp can leave the norm limit between two limited commands (from
        // (1, 0, 0) toward (0, 1, 0) it passes (0.994, 0.006, 0)…), so the limit applies
        // again after it: the applied command never exceeds `command_norm_limit`.
        let ramped = ramp_command(self.command, wanted, &limits, dt);
        self.command = limit_norm(ramped, limits.command_norm_limit).0;

        // Footstep control.
        self.footstep
            .set_closed_loop(self.closed_loop_requested && !open_loop_fallback);
        let stepping = matches!(self.mode, Mode::Starting | Mode::Walking | Mode::Stopping);
        // The motion generator's crossing last tick is footstep control's clock for the
        // step: it happened `age` before the last tick, i.e. `age + dt` before this one.
        let executed_exchange = self
            .executed_exchange
            .take()
            .filter(|_| limits.step_clock == StepClock::MotionPhase)
            .map(|e| Exchange {
                support: e.support,
                age: e.age + dt,
            });
        let out: FootstepOutput = self.footstep.update(&FootstepInput {
            command: self.command,
            measured: estimate.com,
            measured_support: estimate.support,
            dt,
            executed_exchange,
        });
        faults.set_if(Faults::COM_REJECTED, out.faults.measurement_rejected);
        faults.set_if(Faults::COM_CLAMPED, out.faults.measurement_clamped);

        // Motion generation.
        let amplitude = if stepping {
            SwingAmplitude {
                sagittal: out.amplitude.x,
                lateral: out.amplitude.y,
                rotational: out.amplitude.yaw,
            }
        } else {
            SwingAmplitude::ZERO
        };
        let gait_active = matches!(self.mode, Mode::Starting | Mode::Walking);
        let step_time = motion_step_time(
            &out,
            self.motion.upcoming_support_side(),
            self.motion.time_since_exchange(),
        );
        let motion = self.motion.update(&MotionInput {
            amplitude,
            step_time,
            dt,
            gait_active,
        });
        if motion.crossed_exchange {
            self.executed_exchange = Some(Exchange {
                support: self.motion.upcoming_support_side(),
                age: motion.time_since_exchange,
            });
        }

        // Mode transitions that depend on this tick's motion.
        self.mode = match self.mode {
            Mode::Halt if self.walking_requested => {
                self.footstep.reset();
                Mode::Starting
            }
            Mode::Starting if !self.walking_requested => Mode::Stopping,
            Mode::Starting if motion.gait_weight >= 1.0 => Mode::Walking,
            Mode::Walking
                if !self.walking_requested
                    && command_is_zero(&self.command, limits.stop_threshold)
                    && motion.crossed_exchange =>
            {
                Mode::Stopping
            }
            Mode::Stopping if motion.gait_weight <= 0.0 => Mode::Halt,
            Mode::Stopping if self.walking_requested && motion.gait_weight > 0.0 => Mode::Starting,
            other => other,
        };
        faults.set_if(Faults::FALLEN, self.mode == Mode::Fallen);

        self.telemetry = Telemetry {
            time: self.time_us as f32 * 1.0e-6,
            mode: self.mode,
            faults,
            command: self.command,
            support: estimate.support,
            support_exchanged: estimate.support_exchanged,
            phase: motion.phase,
            gait_weight: motion.gait_weight,
            trunk_roll: estimate.trunk_roll,
            trunk_pitch: estimate.trunk_pitch,
            foot_height_difference: estimate.foot_height_difference,
            com_measured: out.measured,
            com_filtered: out.filtered,
            com_predicted: out.predicted,
            nominal: out.nominal,
            zmp: out.zmp,
            amplitude: out.amplitude,
            step_time: out.step_time,
            motion_step_time: step_time,
            nominal_step_time: out.nominal_step_time,
            step_time_case: out.step_time_case,
            closed_loop: !out.open_loop,
        };
        motion.joints
    }

    fn update_fall(&mut self, tilt: f32, dt: f32) {
        let c = &self.config.controller;
        if self.mode == Mode::Fallen {
            self.upright_time = if tilt < c.fall_recovery_tilt {
                self.upright_time + dt
            } else {
                0.0
            };
            if self.upright_time >= c.fall_recovery_time {
                self.mode = Mode::Halt;
                self.walking_requested = false;
                self.upright_time = 0.0;
            }
        } else if tilt > c.fall_tilt {
            self.mode = Mode::Fallen;
            self.upright_time = 0.0;
            self.command = Command::default();
        }
    }
}

/// The step time handed to the motion generator: footstep control's T, or 0 when the
/// two disagree about the support foot.
///
/// T is the time left until the exchange that ends the step on footstep control's
/// support foot λ; the motion phase implies its own support foot for the half-cycle it
/// runs next (`upcoming_support`). Around an exchange the two can disagree for a few
/// ticks: with the measured support foot as the step clock
/// ([`StepClock::MeasuredSupport`]) after the phase has crossed and before the
/// measurement shows the touchdown; with either clock when the measured foot came down
/// before the phase crossed. T then refers to another step than the phase, and the
/// half-cycle the phase runs is finished at once (T = 0, at the maximum step frequency)
/// until they agree again. (Running the new half-cycle on its nominal duration instead
/// was measured on the MuJoCo robot: in place, 8 seeds of 20 s, 0 survived against 6
/// with T = 0; `docs/paper-notes.md`, C6.)
///
/// In open loop (A = V̌, T = Ť) the phase always runs on its own clock, the nominal
/// duration minus the time since it crossed.
pub fn motion_step_time(
    out: &FootstepOutput,
    upcoming_support: Side,
    motion_time_since_exchange: f32,
) -> f32 {
    if out.open_loop {
        return (out.nominal_step_duration - motion_time_since_exchange).max(0.0);
    }
    if upcoming_support == out.support {
        out.step_time
    } else {
        0.0
    }
}

/// The trunk's tilt from vertical (rad) for roll and pitch (Z-Y-X Euler): the angle
/// between the trunk's z axis and the vertical, acos(cos roll · cos pitch).
pub fn trunk_tilt(roll: f32, pitch: f32) -> f32 {
    let c = math::cos(roll) * math::cos(pitch);
    math::acos(math::clamp(c, -1.0, 1.0))
}

fn command_is_zero(c: &Command, threshold: f32) -> bool {
    math::abs(c.x) <= threshold && math::abs(c.y) <= threshold && math::abs(c.yaw) <= threshold
}

/// Sanitises a command (NaN → 0, each component into [−1, 1]) and scales it to at most
/// `norm_limit`. Returns it and whether sanitising changed it.
fn limit_norm(command: Command, norm_limit: f32) -> (Command, bool) {
    let clean = command.sanitized();
    let changed = clean != command;
    let norm = math::sqrt(clean.x * clean.x + clean.y * clean.y + clean.yaw * clean.yaw);
    if norm > norm_limit && norm > 0.0 {
        let s = norm_limit / norm;
        (
            Command::new(clean.x * s, clean.y * s, clean.yaw * s),
            changed,
        )
    } else {
        (clean, changed)
    }
}

/// Moves `current` toward `target` by at most the acceleration limits times `dt`.
fn ramp_command(current: Command, target: Command, c: &ControllerConfig, dt: f32) -> Command {
    let step = |from: f32, to: f32, rate: f32| {
        let max = rate * dt;
        from + math::clamp(to - from, -max, max)
    };
    // The forward limit applies while walking forward (or starting to), the backward
    // limit while walking backward (or starting to).
    let forward = current.x > 0.0 || (current.x == 0.0 && target.x > 0.0);
    let rate_x = if forward {
        c.forward_acceleration
    } else {
        c.backward_acceleration
    };
    Command {
        x: step(current.x, target.x, rate_x),
        y: step(current.y, target.y, c.lateral_acceleration),
        yaw: step(current.yaw, target.yaw, c.rotational_acceleration),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn output(support: Side, step_time: f32, since: f32, open_loop: bool) -> FootstepOutput {
        FootstepOutput {
            support,
            step_time,
            nominal_step_duration: 0.5,
            nominal_step_time: 0.5 - since,
            open_loop,
            ..FootstepOutput::default()
        }
    }

    #[test]
    fn motion_step_time_resynchronises_the_phase_with_footstep_control() {
        // Agreement: footstep control's T.
        assert_eq!(
            motion_step_time(&output(Side::Left, 0.321, 0.1, false), Side::Left, 0.1),
            0.321
        );
        // The foot came down early (footstep control switched 20 ms ago, the phase
        // crossed 180 ms ago and still runs the old half-cycle): finish it now.
        assert_eq!(
            motion_step_time(&output(Side::Left, 0.321, 0.02, false), Side::Right, 0.18),
            0.0
        );
        // The phase crossed 10 ms ago, footstep control has not seen the touchdown: the
        // two disagree, the half-cycle is hurried until they agree.
        assert_eq!(
            motion_step_time(&output(Side::Left, 0.0, 0.45, false), Side::Right, 0.01),
            0.0
        );
        // Open loop: always the phase's own clock.
        assert!(
            (motion_step_time(&output(Side::Left, 0.3, 0.1, true), Side::Left, 0.2) - 0.3).abs()
                < 1e-6
        );
        assert_eq!(
            motion_step_time(&output(Side::Left, 0.3, 0.1, true), Side::Left, 0.7),
            0.0
        );
    }

    #[test]
    fn trunk_tilt_combines_roll_and_pitch() {
        assert!(trunk_tilt(0.0, 0.0).abs() < 1e-3);
        assert!((trunk_tilt(0.5, 0.0) - 0.5).abs() < 1e-4);
        assert!((trunk_tilt(0.0, -0.6) - 0.6).abs() < 1e-4);
        assert!(trunk_tilt(0.5, 0.5) > 0.5);
    }

    #[test]
    fn command_ramp_and_norm() {
        let c = ControllerConfig::default();
        let r = ramp_command(Command::default(), Command::new(1.0, -1.0, 1.0), &c, 0.01);
        assert!(
            (r.x - 0.006).abs() < 1e-7
                && (r.y + 0.006).abs() < 1e-7
                && (r.yaw - 0.008).abs() < 1e-7
        );
        let r = ramp_command(Command::default(), Command::new(-1.0, 0.0, 0.0), &c, 0.01);
        assert!((r.x + 0.004).abs() < 1e-7);
        let (n, changed) = limit_norm(Command::new(1.0, 1.0, 0.0), 1.0);
        assert!(!changed && (n.x * n.x + n.y * n.y - 1.0).abs() < 1e-6);
        let (n, changed) = limit_norm(Command::new(f32::NAN, 3.0, 0.0), 1.0);
        assert!(changed && n.x == 0.0 && n.y == 1.0);
    }
}
