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
//! | a joint marked stale in `Sensors::joint_valid` (its servo did not answer) | its angle is ignored, the last good value used; a stale **leg** joint is taken as held at its last target, and as the gait weight falls (a stop, a [`safe_stop`](Controller::safe_stop), a fall) the halt pose is solved around it with the soles flat, the feet under the hips and the other leg at the same extension (`motion::held_joints`), let go at `motion.gait_blend_rate` once it answers again | `JOINT_STALE` |
//! | IMU missing, non-finite, absurd, or repeating the same bits for `stale_tick_limit` ticks (1 s) | the attitude holds (or coasts on the gyro); after `imu_fault_timeout` footstep control falls back to the open-loop gait (A = V̌, T = Ť), which needs no CoM state | `IMU_*`, `OPEN_LOOP_FALLBACK` |
//! | `dt` NaN, below `estimation.min_dt` or above `estimation.max_dt` | the CoM differentiator restarts; the motion phase, the filter's model and Ť advance by one nominal period ρ | `TIME_JUMP` |
//! | CoM state non-finite or implausible | the predictive filter coasts on its model, or clamps it | `COM_REJECTED`, `COM_CLAMPED` |
//! | command non-finite or outside [−1, 1]³ | NaN → 0, clamped | `COMMAND_SANITIZED` |
//! | trunk tilt beyond `fall_tilt` | stop stepping, blend to the halt pose, mode `Fallen` until the trunk is upright again for `fall_recovery_time` | `FALLEN` |
//!
//! A simulator that reports a perfectly constant attitude trips `IMU_STALE` after a
//! second: give simulated IMUs their sensor noise.
//!
//! Every flag clears as soon as its cause is gone. No input makes `tick` panic or
//! return a NaN or out-of-limit target: the motion generator's hard joint limits are the
//! last step of every tick.

use crate::config::{Config, ControllerConfig, StepClock};
use crate::config_error::ConfigError;
use crate::estimation::{EstimationConfig, EstimationInput, StateEstimator};
use crate::faults::Faults;
use crate::footstep::{FootstepController, FootstepInput, FootstepOutput};
use crate::joints::Side;
use crate::math;
use crate::motion::ankle_feedback::TrunkTilt;
use crate::motion::phase::StepRequest;
use crate::motion::{MotionGenerator, MotionInput};
use crate::telemetry::Telemetry;
use crate::types::{Amplitude, ComState, Command, Exchange, JointTargets, Mode, Sensors, Zmp};

/// A CoM state and support foot from outside the controller, for
/// [`Controller::tick_with_external_estimate`]: the same quantities state estimation
/// reports, in the same conventions (paper, Section 5.2).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ExternalEstimate {
    /// The tracked point's state (m, m/s): the hip midpoint plus
    /// `estimation.com_offset_x/y` (trunk frame), in the footstep frame of `support`
    /// (origin the ground projection of its sole centre, x along its heading, y to the
    /// left), describing the robot `footstep.latency` ago as a measured state does.
    pub com: ComState,
    /// The support foot the state belongs to.
    pub support: Side,
}

/// The Capture Step controller: one [`tick`](Controller::tick) per control cycle.
///
/// ```
/// use capture_step_core::{Command, Config, Controller, ImuReading, JointArray, Mode, Sensors};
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
///         joint_valid: JointArray::splat(true),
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
    /// A safe stop is under way ([`Controller::safe_stop`]) until the halt pose.
    safe_stopping: bool,
    /// The support foot of the last tick's [`ExternalEstimate`] (`None` after a tick on
    /// state estimation's own): an external exchange is a change of it.
    external_support: Option<Side>,
    telemetry: Telemetry,
}

impl Controller {
    /// A controller for `config`, validated once here: an invalid configuration gives
    /// the [`ConfigError`] that names the parameter and the reason.
    pub fn new(config: &Config) -> Result<Controller, ConfigError> {
        config.validate()?;
        Ok(Controller {
            config: *config,
            estimator: StateEstimator::new(&config.estimation)?,
            footstep: FootstepController::new(&config.footstep)?,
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
            safe_stopping: false,
            external_support: None,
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
    /// During a [`safe_stop`](Self::safe_stop) the request is ignored.
    pub fn set_walking(&mut self, walking: bool) {
        if !self.safe_stopping {
            self.walking_requested = walking;
        }
    }

    /// Stops stepping now, for a fault (a servo that stopped answering): unlike
    /// `set_walking(false)` it does not wait for the command to ramp down and for a
    /// support exchange, and the gait blends out at `motion.safe_stop_blend_rate`
    /// (default 10/s: 0.1 s) instead of `motion.gait_blend_rate`. Mode `Stopping`, then
    /// `Halt`; requests to walk are ignored until `Halt` is reached. Nothing happens in
    /// `Halt` or `Fallen`. The policy that calls it (how many stale cycles) is the
    /// caller's: `capture-step-hal`'s board loop after `safe_stop_after` cycles.
    pub fn safe_stop(&mut self) {
        self.walking_requested = false;
        self.safe_stopping = matches!(self.mode, Mode::Starting | Mode::Walking | Mode::Stopping);
    }

    /// True from [`safe_stop`](Self::safe_stop) until the halt pose is reached.
    pub fn safe_stopping(&self) -> bool {
        self.safe_stopping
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
        self.cycle(sensors, None)
    }

    /// One control cycle in which footstep control runs on a CoM state and support
    /// foot from outside instead of state estimation's (an [`ExternalEstimate`]: a
    /// motion-capture system, an estimator of the robot's own, or a simulator's ground
    /// truth to measure what state estimation costs). Everything else is [`tick`]: state
    /// estimation still runs for the attitude (ankle feedback, fall detection, the IMU
    /// fallback) and its flags, and the external state passes footstep control's
    /// plausibility checks like a measured one (non-finite: coast, `COM_REJECTED`).
    /// Telemetry reports the external support foot, and an exchange whenever it differs
    /// from the previous tick's external one.
    ///
    /// [`tick`]: Controller::tick
    pub fn tick_with_external_estimate(
        &mut self,
        sensors: &Sensors,
        external: &ExternalEstimate,
    ) -> JointTargets {
        self.cycle(sensors, Some(*external))
    }

    // Inlined into both entry points, so that `tick` is compiled with `external` known
    // to be `None`: not inlined, the Option costs `tick` 89 instructions at the maximum
    // and 85 on average on the M4F (`bash scripts/mcu-instructions.sh`: 11,387 / 10,490.7
    // against 11,300 / 10,409.2 inlined), for the price of a second copy of the loop in
    // flash.
    #[inline(always)]
    fn cycle(&mut self, sensors: &Sensors, external: Option<ExternalEstimate>) -> JointTargets {
        let limits = self.config.controller;
        let period = self.config.footstep.control_period;
        let mut faults = Faults::NONE;

        // State estimation; the attitude filter on its stepping gains while the gait
        // steps (this tick's mode is last tick's until the transitions below).
        let stepping_now = matches!(self.mode, Mode::Starting | Mode::Walking | Mode::Stopping);
        let stepping_config;
        let estimation_config =
            if stepping_now && self.config.estimation.attitude.has_stepping_gains() {
                stepping_config = EstimationConfig {
                    attitude: self.config.estimation.attitude.while_stepping(),
                    ..self.config.estimation
                };
                &stepping_config
            } else {
                &self.config.estimation
            };
        let estimate = self.estimator.update(
            estimation_config,
            &EstimationInput {
                joint_angles: &sensors.joint_angles,
                imu: sensors.imu,
                dt: sensors.dt,
                joint_valid: &sensors.joint_valid,
            },
        );
        // State estimation's flags, as they are.
        let ef = estimate.faults;
        faults |= ef;
        let time_jump = ef.contains(Faults::TIME_JUMP);
        // A usable dt, or at most one nominal period for the motion phase.
        let dt = if time_jump { period } else { sensors.dt };
        self.time_us = self.time_us.saturating_add((dt * 1.0e6) as u64);

        let imu_fault =
            ef.intersects(Faults::IMU_INVALID | Faults::IMU_STALE | Faults::IMU_MISSING);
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
        let stepping = matches!(self.mode, Mode::Starting | Mode::Walking | Mode::Stopping);
        // The motion generator's crossing last tick is footstep control's clock for the
        // step: it happened `age` before the last tick, i.e. `age + dt` before this one.
        let executed_exchange = self
            .executed_exchange
            .take()
            .filter(|_| limits.step_clock == StepClock::MotionPhase)
            .map(|e| e.aged(dt));
        let (measured, measured_support, support_exchanged) = match external {
            Some(e) => (
                e.com,
                e.support,
                self.external_support.is_some_and(|last| last != e.support),
            ),
            None => (estimate.com, estimate.support, estimate.support_exchanged),
        };
        self.external_support = external.map(|e| e.support);
        let out: FootstepOutput = self.footstep.update(
            &self.config.footstep,
            &FootstepInput {
                command: self.command,
                measured,
                measured_support,
                dt,
                executed_exchange,
                closed_loop: self.closed_loop_requested && !open_loop_fallback,
            },
        );
        // Footstep control's own flags (its command is already sanitised here).
        faults |= out.faults;

        // Motion generation.
        let amplitude = if stepping {
            out.amplitude
        } else {
            Amplitude::ZERO
        };
        let gait_active = matches!(self.mode, Mode::Starting | Mode::Walking);
        // The phase resynchronises with footstep control (motion/phase.rs) and hands
        // back the exchange it executes.
        let step_time = self.motion.step_time_for(&StepRequest {
            support: out.support,
            step_time: out.step_time,
            nominal_step_duration: out.nominal_step_duration,
            open_loop: out.open_loop,
        });
        let motion = self.motion.update(
            &self.config.motion,
            &MotionInput {
                amplitude,
                step_time,
                dt,
                gait_active,
                safe_stop: self.safe_stopping,
                joint_valid: sensors.joint_valid,
                trunk_tilt: (!imu_fault).then_some(TrunkTilt {
                    roll: estimate.trunk_roll,
                    pitch: estimate.trunk_pitch,
                }),
                // Z fed forward to the ankles (`motion.ankle_feedback.zmp_gain`) only
                // while footstep control steps closed loop.
                zmp: if stepping && !out.open_loop {
                    out.zmp
                } else {
                    Zmp::default()
                },
            },
        );
        self.executed_exchange = motion.executed_exchange;

        // Mode transitions that depend on this tick's motion.
        self.mode = match self.mode {
            // A safe stop does not wait for an exchange.
            Mode::Starting | Mode::Walking if self.safe_stopping => Mode::Stopping,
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
        if matches!(self.mode, Mode::Halt | Mode::Fallen) {
            self.safe_stopping = false;
        }

        self.telemetry = Telemetry {
            time: self.time_us as f32 * 1.0e-6,
            mode: self.mode,
            faults,
            command: self.command,
            support: measured_support,
            support_exchanged,
            phase: motion.phase,
            gait_weight: motion.gait_weight,
            trunk_roll: estimate.trunk_roll,
            trunk_pitch: estimate.trunk_pitch,
            foot_height_difference: estimate.foot_height_difference,
            foot_correction_roll: motion.foot_correction.roll,
            foot_correction_pitch: motion.foot_correction.pitch,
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
        // The actuator model: gravity compensation of the compliant servos (off by
        // default), not while fallen; the tilt feedback only with a trusted IMU.
        let mut joints = motion.joints;
        let actuation = &self.config.actuation;
        if actuation.gravity_compensation && self.mode != Mode::Fallen {
            let tilt = (actuation.tilt_feedback > 0.0 && !imu_fault).then_some((
                actuation.tilt_feedback * estimate.trunk_roll,
                actuation.tilt_feedback * estimate.trunk_pitch,
            ));
            crate::actuation::compensate(
                actuation,
                &self.config.estimation.kinematic_model(),
                &mut joints,
                motion.phase,
                tilt,
            );
            self.config.motion.joint_limits.apply(&mut joints);
        }
        joints
    }

    fn update_fall(&mut self, tilt: f32, dt: f32) {
        let limits = &self.config.controller;
        if self.mode == Mode::Fallen {
            self.upright_time = if tilt < limits.fall_recovery_tilt {
                self.upright_time + dt
            } else {
                0.0
            };
            if self.upright_time >= limits.fall_recovery_time {
                self.mode = Mode::Halt;
                self.walking_requested = false;
                self.upright_time = 0.0;
            }
        } else if tilt > limits.fall_tilt {
            self.mode = Mode::Fallen;
            self.upright_time = 0.0;
            self.command = Command::default();
        }
    }
}

/// The trunk's tilt from vertical (rad) for roll and pitch (Z-Y-X Euler): the angle
/// between the trunk's z axis and the vertical, acos(cos roll · cos pitch).
pub fn trunk_tilt(roll: f32, pitch: f32) -> f32 {
    let cos_tilt = math::cos(roll) * math::cos(pitch);
    math::acos(math::clamp(cos_tilt, -1.0, 1.0))
}

fn command_is_zero(command: &Command, threshold: f32) -> bool {
    math::abs(command.x) <= threshold
        && math::abs(command.y) <= threshold
        && math::abs(command.yaw) <= threshold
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
fn ramp_command(current: Command, target: Command, limits: &ControllerConfig, dt: f32) -> Command {
    let step = |from: f32, to: f32, rate: f32| math::approach(from, to, rate * dt);
    // The forward limit applies while walking forward (or starting to), the backward
    // limit while walking backward (or starting to).
    let forward = current.x > 0.0 || (current.x == 0.0 && target.x > 0.0);
    let rate_x = if forward {
        limits.forward_acceleration
    } else {
        limits.backward_acceleration
    };
    Command {
        x: step(current.x, target.x, rate_x),
        y: step(current.y, target.y, limits.lateral_acceleration),
        yaw: step(current.yaw, target.yaw, limits.rotational_acceleration),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trunk_tilt_combines_roll_and_pitch() {
        assert!(trunk_tilt(0.0, 0.0).abs() < 1e-3);
        assert!((trunk_tilt(0.5, 0.0) - 0.5).abs() < 1e-4);
        assert!((trunk_tilt(0.0, -0.6) - 0.6).abs() < 1e-4);
        assert!(trunk_tilt(0.5, 0.5) > 0.5);
    }

    #[test]
    fn command_ramp_and_norm() {
        let limits = ControllerConfig::default();
        let r = ramp_command(
            Command::default(),
            Command::new(1.0, -1.0, 1.0),
            &limits,
            0.01,
        );
        assert!(
            (r.x - 0.006).abs() < 1e-7
                && (r.y + 0.006).abs() < 1e-7
                && (r.yaw - 0.008).abs() < 1e-7
        );
        let r = ramp_command(
            Command::default(),
            Command::new(-1.0, 0.0, 0.0),
            &limits,
            0.01,
        );
        assert!((r.x + 0.004).abs() < 1e-7);
        let (n, changed) = limit_norm(Command::new(1.0, 1.0, 0.0), 1.0);
        assert!(!changed && (n.x * n.x + n.y * n.y - 1.0).abs() < 1e-6);
        let (n, changed) = limit_norm(Command::new(f32::NAN, 3.0, 0.0), 1.0);
        assert!(changed && n.x == 0.0 && n.y == 1.0);
    }
}
