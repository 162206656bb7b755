//! The loop: MuJoCo physics at the model's time step (1 ms), `Controller::tick` every
//! control period (`footstep.control_period`, 10 ms), the targets applied as position
//! actuator goals after the actuation delay.
//!
//! Faults ([`crate::faults`]): a servo that does not answer (the dropout) is passed to
//! the controller stale, and the goals of the ticks it misses never reach it (it keeps
//! its last goal). As the HAL's board loop, `safe_stop_after` consecutive ticks with a
//! stale leg joint stop walking (`Controller::set_walking(false)`: the core blends to
//! its halt pose, mode `Stopping` → `Halt`), latched for the rest of the run: later
//! walking requests are ignored. The core itself only holds the joint's last good
//! value and raises `JOINT_STALE`; the safe stop is the HAL's policy, mirrored here.

use crate::error::SimError;
use crate::faults::{FaultConfig, FaultReport};
use crate::log::LogRow;
pub use crate::log::TruthState;
use crate::robot::{Robot, config_error};
use crate::schedule::{Request, Schedule};
use crate::sensors::{SensorModel, Snapshot, TruthSnapshot};
use capture_step_core::estimation::attitude::STANDARD_GRAVITY;
use capture_step_core::estimation::support::SupportDetector;
use capture_step_core::joints::{JOINT_COUNT, LEG_JOINTS};
use capture_step_core::types::{ComState, ImuReading};
use capture_step_core::{Command, Controller, ExternalEstimate, JointArray, Sensors, Side};
use mujoco_rs::prelude::*;
use serde::Serialize;
use std::collections::VecDeque;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// What to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scenario {
    /// The walking command V̌ = (x, y, yaw), each in [−1, 1].
    pub command: [f32; 3],
    /// Simulated time, s, from the first tick.
    pub duration: f64,
    /// Capture steps (`true`) or the open-loop gait.
    pub closed_loop: bool,
    /// Whether to walk at all (`false`: stand in the halt pose).
    pub walk: bool,
    /// How long to stand in the halt pose before walking is requested, s.
    pub stand_time: f64,
    /// How long after walking is requested the averages start, s (the halt → gait blend
    /// and the command ramp).
    pub startup_time: f64,
}

impl Scenario {
    /// Walking at `command` for `duration` s, closed loop, after 1 s of standing;
    /// averages from 3 s after the walking request.
    pub fn walk(command: [f32; 3], duration: f64) -> Scenario {
        Scenario {
            command,
            duration,
            closed_loop: true,
            walk: true,
            stand_time: 1.0,
            startup_time: 3.0,
        }
    }

    /// Standing in the halt pose for `duration` s.
    pub fn stand(duration: f64) -> Scenario {
        Scenario {
            command: [0.0; 3],
            duration,
            closed_loop: true,
            walk: false,
            stand_time: duration,
            startup_time: 0.0,
        }
    }

    fn validate(&self) -> Result<(), SimError> {
        if !self
            .command
            .iter()
            .all(|c| c.is_finite() && (-1.0..=1.0).contains(c))
        {
            return Err(SimError::Scenario(format!(
                "every command component must lie within [-1, 1], not {:?}",
                self.command
            )));
        }
        for (name, v, max) in [
            ("duration", self.duration, 3600.0),
            ("stand time", self.stand_time, 3600.0),
            ("startup time", self.startup_time, 3600.0),
        ] {
            if !v.is_finite() || !(0.0..=max).contains(&v) {
                return Err(SimError::Scenario(format!(
                    "the {name} must lie within [0, {max}] s, not {v}"
                )));
            }
        }
        if self.duration < 0.05 {
            return Err(SimError::Scenario(format!(
                "the duration must be at least 0.05 s, not {}",
                self.duration
            )));
        }
        Ok(())
    }
}

/// Achieved velocities, ground truth, in the trunk's heading frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Achieved {
    /// Forward, m/s.
    pub vx: f64,
    /// Leftward, m/s.
    pub vy: f64,
    /// Turning (counter-clockwise), rad/s.
    pub vyaw: f64,
}

/// The one-line summary of a run (the `--json` file).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WalkSummary {
    /// The robot's name.
    pub robot: String,
    /// The command V̌.
    pub command: [f32; 3],
    /// Requested simulated time, s.
    pub duration_s: f64,
    /// Capture steps on.
    pub closed_loop: bool,
    /// The robot fell (trunk below half its start height, or tilted beyond 45°).
    pub fell: bool,
    /// Simulated time of the fall, s (none if it did not fall).
    pub fell_at_s: Option<f64>,
    /// Mean ground-truth velocities after the start-up (zero if the window is empty).
    pub achieved: Achieved,
    /// Ground-truth support exchanges per second in the same window.
    pub step_frequency_hz: f64,
    /// Simulated seconds per wall-clock second.
    pub real_time_factor: f64,
    /// The seed of the sensor noise.
    pub seed: u64,
    /// The injected faults (the default: none).
    pub faults: FaultConfig,
    /// What they did.
    pub fault_report: FaultReport,
}

/// A finished run: the summary and one log row per tick.
#[derive(Clone, Debug)]
pub struct WalkResult {
    /// The summary.
    pub summary: WalkSummary,
    /// One row per control tick.
    pub log: Vec<LogRow>,
    /// When and how the push of [`run_pushed`] was applied (`None`: no push asked, or
    /// its trigger never came).
    pub push: Option<crate::pulse::AppliedPush>,
}

/// Trunk tilt beyond which the robot counts as fallen, rad (45°).
pub const FALL_TILT: f64 = core::f64::consts::FRAC_PI_4;

/// Loads the robot in `robot_dir` and runs `scenario` on it with sensor noise from `seed`.
pub fn run_walk(
    robot_dir: impl AsRef<Path>,
    scenario: &Scenario,
    seed: u64,
) -> Result<WalkResult, SimError> {
    let robot = Robot::load(robot_dir)?;
    run_robot(&robot, scenario, seed, |_, _| Ok(()))
}

/// Runs `scenario` on a loaded robot. `on_tick(data, time)` is called after every control
/// tick, for observers such as the video writer; it must only read `data` (the `&mut`
/// is what MuJoCo's scene update asks for), and an error it returns ends the run.
pub fn run_robot(
    robot: &Robot,
    scenario: &Scenario,
    seed: u64,
    on_tick: impl FnMut(&mut MjData<Arc<MjModel>>, f64) -> Result<(), SimError>,
) -> Result<WalkResult, SimError> {
    let schedule = scenario
        .walk
        .then(|| Schedule::single(scenario.stand_time, scenario.command));
    run_schedule(robot, scenario, schedule.as_ref(), seed, on_tick)
}

/// Like [`run_robot`], but the walking requests come from `schedule` (`None`: stand
/// throughout) instead of `scenario.command` and `scenario.walk`; the scenario still
/// gives the duration, the loop mode and the summary's averaging window.
pub fn run_schedule(
    robot: &Robot,
    scenario: &Scenario,
    schedule: Option<&Schedule>,
    seed: u64,
    on_tick: impl FnMut(&mut MjData<Arc<MjModel>>, f64) -> Result<(), SimError>,
) -> Result<WalkResult, SimError> {
    run_pushed(robot, scenario, schedule, None, seed, on_tick)
}

/// Like [`run_schedule`], with an optional push: a force pulse at the trunk's centre of
/// mass through MuJoCo's `xfrc_applied`, acting from the physics step of its trigger
/// tick on for `push.duration`, then zeroed (see [`crate::push`]). Once the push has
/// started, the run ends `push.observe` s later at the latest. A push of 0 N·s leaves
/// the run bit-identical to no push (tested).
pub fn run_pushed(
    robot: &Robot,
    scenario: &Scenario,
    schedule: Option<&Schedule>,
    push: Option<&crate::pulse::Push>,
    seed: u64,
    mut on_tick: impl FnMut(&mut MjData<Arc<MjModel>>, f64) -> Result<(), SimError>,
) -> Result<WalkResult, SimError> {
    let mut run = Run::new(robot, scenario, schedule, push, seed)?;
    run.advance(false, &mut on_tick)?;
    Ok(run.finish())
}

/// Where [`Run::advance`] stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Pause {
    /// The run is over (its duration, a fall, or the push's observation window).
    Done,
    /// The push's trigger tick has just fired; its force has not acted yet.
    Triggered,
}

/// The state of one run of [`run_pushed`], between physics steps: cloned at a push's
/// trigger, it continues bit-identically to the run it was cloned from (tested in
/// `tests/push.rs`), so a sweep simulates the walk up to a trigger once for every
/// impulse of that phase.
#[derive(Clone)]
pub(crate) struct Run<'r> {
    robot: &'r Robot,
    scenario: Scenario,
    schedule: Option<Schedule>,
    seed: u64,
    period: f64,
    steps_per_tick: u64,
    observation_steps: u64,
    actuation_steps: u64,
    total_steps: u64,
    average_from: f64,
    start_trunk_z: f64,
    controller: Controller,
    sensors: SensorModel,
    stale_leg_ticks: u32,
    safe_stop_at: Option<f64>,
    /// The true support foot behind `truth_estimate` (as old as the sensors).
    truth_support: SupportDetector,
    data: MjData<Arc<MjModel>>,
    history: VecDeque<Snapshot>,
    /// Due step, targets, and which servos received them (a silent servo does not).
    pending: VecDeque<(u64, JointArray<f32>, JointArray<bool>)>,
    log: Vec<LogRow>,
    truth: GroundTruth,
    window: Window,
    fell_at: Option<f64>,
    last_tick_time: Option<f64>,
    pulse: Option<crate::pulse::Pulse>,
    /// The next physics step.
    step: u64,
    /// The control tick of `step` (if it has one) has run; its physics step has not.
    ticked: bool,
    done: bool,
    /// Wall-clock seconds spent in `advance`, for the real-time factor.
    wall_s: f64,
}

impl<'r> Run<'r> {
    pub(crate) fn new(
        robot: &'r Robot,
        scenario: &Scenario,
        schedule: Option<&Schedule>,
        push: Option<&crate::pulse::Push>,
        seed: u64,
    ) -> Result<Self, SimError> {
        scenario.validate()?;
        if let Some(p) = push {
            p.validate()?;
        }
        let config = robot.config;
        let model = Arc::clone(&robot.model);
        let timestep = model.ffi().opt.timestep;
        let period = f64::from(config.footstep.control_period);
        let ratio = period / timestep;
        let steps_per_tick = libm::round(ratio);
        if timestep.is_nan()
            || timestep <= 0.0
            || steps_per_tick < 1.0
            || (ratio - steps_per_tick).abs() > 1e-6
        {
            return Err(SimError::field(
                robot.dir.join(crate::robot::CONFIG_FILE),
                "footstep.control_period",
                format!(
                    "must be a whole multiple of the model's time step {timestep} s, not {period} s"
                ),
            ));
        }
        let steps_per_tick = steps_per_tick as u64;
        let delay_steps = |d: f64| libm::round(d / timestep) as u64;
        let observation_steps = delay_steps(robot.sensors.observation_delay);
        let actuation_steps = delay_steps(robot.sensors.actuation_delay);

        let config_path = robot.dir.join(crate::robot::CONFIG_FILE);
        let mut controller =
            Controller::new(&config).map_err(|e| config_error(&config_path, &e))?;
        controller.set_closed_loop(scenario.closed_loop);
        let sensors = SensorModel::with_faults(robot.sensors, &robot.faults, seed);

        let mut data = MjData::new(Arc::clone(&model));
        let halt = halt_targets(robot)?;
        place_in_pose(robot, &mut data, &halt);
        let start_trunk_z = data.xpos().get(robot.trunk_body).map_or(0.0, |p| p[2]);
        apply_targets(robot, &mut data, &halt, &JointArray::splat(true));

        let total_steps = libm::ceil(scenario.duration / timestep) as u64;
        let truth = GroundTruth::new(robot, &data);
        Ok(Run {
            robot,
            scenario: *scenario,
            schedule: schedule.cloned(),
            seed,
            period,
            steps_per_tick,
            observation_steps,
            actuation_steps,
            total_steps,
            average_from: scenario.stand_time + scenario.startup_time,
            start_trunk_z,
            controller,
            sensors,
            stale_leg_ticks: 0,
            safe_stop_at: None,
            truth_support: SupportDetector::new(Side::Right),
            data,
            history: VecDeque::with_capacity(observation_steps as usize + 2),
            pending: VecDeque::new(),
            log: Vec::with_capacity((total_steps / steps_per_tick) as usize + 1),
            truth,
            window: Window::new(),
            fell_at: None,
            last_tick_time: None,
            pulse: push.map(|p| crate::pulse::Pulse::new(p, timestep)),
            step: 0,
            ticked: false,
            done: false,
            wall_s: 0.0,
        })
    }

    /// Gives the push (not yet acting, or the run paused at its trigger) another
    /// direction (degrees) and impulse (N·s); its trigger, duration and window stay.
    pub(crate) fn set_push_force(&mut self, direction_deg: f64, impulse: f64) {
        if let Some(p) = self.pulse.as_mut() {
            p.set_force(direction_deg, impulse);
        }
    }

    /// Steps the run until it is over or, with `pause_at_trigger`, until the push's
    /// trigger tick has fired (before its force acts); call again to go on.
    pub(crate) fn advance(
        &mut self,
        pause_at_trigger: bool,
        on_tick: &mut impl FnMut(&mut MjData<Arc<MjModel>>, f64) -> Result<(), SimError>,
    ) -> Result<Pause, SimError> {
        let wall = Instant::now();
        let r = self.advance_inner(pause_at_trigger, on_tick);
        self.wall_s += wall.elapsed().as_secs_f64();
        r
    }

    fn advance_inner(
        &mut self,
        pause_at_trigger: bool,
        on_tick: &mut impl FnMut(&mut MjData<Arc<MjModel>>, f64) -> Result<(), SimError>,
    ) -> Result<Pause, SimError> {
        let robot = self.robot;
        while !self.done && self.step < self.total_steps {
            let step = self.step;
            if !self.ticked {
                self.ticked = true;
                self.history.push_back(snapshot(robot, &self.data));
                while self.history.len() > self.observation_steps as usize + 1 {
                    self.history.pop_front();
                }
                if step % self.steps_per_tick == 0 {
                    let triggered_before = self.push_applied();
                    if self.tick(on_tick)? {
                        self.done = true;
                        break;
                    }
                    if pause_at_trigger && !triggered_before && self.push_applied() {
                        return Ok(Pause::Triggered);
                    }
                }
            }
            if let Some(p) = self.pulse.as_mut() {
                p.apply(step, robot.trunk_body, &mut self.data);
            }
            while self.pending.front().is_some_and(|(due, _, _)| *due <= step) {
                if let Some((_, targets, received)) = self.pending.pop_front() {
                    apply_targets(robot, &mut self.data, &targets, &received);
                }
            }
            self.data.step();
            if !self.data.qpos().iter().all(|q| q.is_finite()) {
                return Err(SimError::Diverged {
                    time: self.data.ffi().time,
                    message: "qpos is not finite".into(),
                });
            }
            self.step += 1;
            self.ticked = false;
        }
        self.done = true;
        Ok(Pause::Done)
    }

    fn push_applied(&self) -> bool {
        self.pulse.as_ref().is_some_and(|p| p.applied().is_some())
    }

    /// The control tick of the current step; `true` ends the run (a fall, or the
    /// push's observation window is over).
    fn tick(
        &mut self,
        on_tick: &mut impl FnMut(&mut MjData<Arc<MjModel>>, f64) -> Result<(), SimError>,
    ) -> Result<bool, SimError> {
        let robot = self.robot;
        let step = self.step;
        let time = self.data.ffi().time;
        let timestep = self.robot.model.ffi().opt.timestep;
        match self
            .schedule
            .as_ref()
            .and_then(|s| s.request_at_step(step, timestep))
        {
            Some(Request::Walk(_)) if self.safe_stop_at.is_some() => {}
            Some(Request::Walk(c)) => {
                self.controller.set_walking(true);
                self.controller.set_command(Command::new(c[0], c[1], c[2]));
            }
            Some(Request::Stop) => {
                self.controller.set_walking(false);
                self.controller.set_command(Command::default());
            }
            None => {}
        }
        let observed = self
            .history
            .front()
            .copied()
            .unwrap_or_else(|| snapshot(robot, &self.data));
        let dt = self.last_tick_time.map_or(self.period, |t| time - t) as f32;
        self.last_tick_time = Some(time);
        let input: Sensors = self
            .sensors
            .build_sensors(&robot.joints, &observed, time, dt);
        if LEG_JOINTS.iter().any(|&j| !input.joint_valid[j]) {
            self.stale_leg_ticks = self.stale_leg_ticks.saturating_add(1);
        } else {
            self.stale_leg_ticks = 0;
        }
        let limit = robot.faults.safe_stop_after;
        if limit > 0 && self.stale_leg_ticks >= limit && self.safe_stop_at.is_none() {
            self.safe_stop_at = Some(time);
            self.controller.safe_stop();
        }
        let targets = if robot.faults.truth_estimate {
            let external = truth_estimate(&observed.truth, &mut self.truth_support);
            self.controller
                .tick_with_external_estimate(&input, &external)
        } else {
            self.controller.tick(&input)
        };
        let received = if robot.faults.dropout_holds_goal() {
            input.joint_valid
        } else {
            JointArray::splat(true)
        };
        self.pending
            .push_back((step + self.actuation_steps, targets, received));
        let state = self.truth.update(
            robot,
            &self.data,
            self.period,
            self.controller.telemetry().support,
        );
        if time >= self.average_from {
            self.window.update(time, &state);
        }
        self.log.push(LogRow::new(
            time,
            &self.controller.telemetry(),
            &input,
            &targets,
            &state,
        ));
        on_tick(&mut self.data, time)?;
        if state.fallen(self.start_trunk_z) {
            self.fell_at = Some(time);
            return Ok(true);
        }
        if let Some(p) = self.pulse.as_mut() {
            if p.observation_over(time) {
                return Ok(true);
            }
            p.on_tick(step, time, &self.controller.telemetry(), &state);
        }
        Ok(false)
    }

    /// The run's result (call once [`Self::advance`] returned [`Pause::Done`]).
    pub(crate) fn finish(self) -> WalkResult {
        let sim_time = self.data.ffi().time;
        let (achieved, step_frequency_hz) = self.window.result();
        let scenario = self.scenario;
        WalkResult {
            summary: WalkSummary {
                robot: self.robot.name.clone(),
                command: scenario.command,
                duration_s: scenario.duration,
                closed_loop: scenario.closed_loop,
                fell: self.fell_at.is_some(),
                fell_at_s: self.fell_at,
                achieved,
                step_frequency_hz,
                real_time_factor: if self.wall_s > 0.0 {
                    sim_time / self.wall_s
                } else {
                    0.0
                },
                seed: self.seed,
                faults: self.robot.faults.clone(),
                fault_report: FaultReport {
                    dropout_ticks: self.sensors.dropout_ticks(),
                    glitched_readings: self.sensors.glitched_readings(),
                    safe_stop_at_s: self.safe_stop_at,
                },
            },
            log: self.log,
            push: self.pulse.and_then(|p| p.applied()),
        }
    }
}

/// The controller's halt pose: the targets of a fresh controller's first tick on an
/// upright, resting robot (a throwaway controller, so the run's own one starts fresh).
fn halt_targets(robot: &Robot) -> Result<JointArray<f32>, SimError> {
    let mut probe = Controller::new(&robot.config)
        .map_err(|e| config_error(&robot.dir.join(crate::robot::CONFIG_FILE), &e))?;
    let imu = match robot.sensors.imu {
        crate::sensors::ImuKind::Raw => ImuReading::Raw {
            gyro: [0.0; 3],
            accel: [0.0, 0.0, STANDARD_GRAVITY],
        },
        crate::sensors::ImuKind::Attitude => ImuReading::Attitude {
            roll: 0.0,
            pitch: 0.0,
        },
    };
    Ok(probe.tick(&Sensors {
        joint_angles: JointArray::splat(0.0),
        imu,
        dt: robot.config.footstep.control_period,
        joint_valid: JointArray::splat(true),
    }))
}

/// Sets the joints to `pose` and lowers the trunk so the lowest sole point touches z = 0.
fn place_in_pose(robot: &Robot, data: &mut MjData<Arc<MjModel>>, pose: &JointArray<f32>) {
    {
        let qpos = data.qpos_mut();
        for j in &robot.joints {
            if let Some(q) = qpos.get_mut(j.qpos_adr) {
                *q = j.to_mjcf(f64::from(pose[j.id]));
            }
        }
    }
    data.forward();
    // Pitch the trunk so that the soles are level (the halt pose's foot pitch is
    // relative to the trunk): the mean sole pitch of both feet, undone about +y.
    let sole_pitch = |body: usize| {
        data.xmat()
            .get(body)
            .map_or(0.0, |m| libm::atan2(-m[6], m[8]))
    };
    let pitch = 0.5 * (sole_pitch(robot.left_foot_body) + sole_pitch(robot.right_foot_body));
    if let Some(quat) = data
        .qpos_mut()
        .get_mut(robot.trunk_qpos_adr + 3..robot.trunk_qpos_adr + 7)
    {
        // Rotation by −pitch about +y: (cos(−p/2), 0, sin(−p/2), 0).
        quat.copy_from_slice(&[libm::cos(-0.5 * pitch), 0.0, libm::sin(-0.5 * pitch), 0.0]);
    }
    data.forward();
    let lowest = lowest_sole_point(robot, data);
    if let Some(z) = data.qpos_mut().get_mut(robot.trunk_qpos_adr + 2) {
        *z -= lowest;
    }
    data.forward();
}

/// The lowest z of the feet's geoms (boxes by their corners, others by their bounding
/// sphere), m.
fn lowest_sole_point(robot: &Robot, data: &MjData<Arc<MjModel>>) -> f64 {
    let model = &robot.model;
    let mut lowest = f64::INFINITY;
    for (g, &body) in model.geom_bodyid().iter().enumerate() {
        let body = usize::try_from(body).unwrap_or(usize::MAX);
        if body != robot.left_foot_body && body != robot.right_foot_body {
            continue;
        }
        let (Some(pos), Some(mat), Some(size), Some(kind), Some(rbound)) = (
            data.geom_xpos().get(g),
            data.geom_xmat().get(g),
            model.geom_size().get(g),
            model.geom_type().get(g),
            model.geom_rbound().get(g),
        ) else {
            continue;
        };
        if *kind == MjtGeomBase::mjGEOM_BOX {
            for corner in 0..8u8 {
                let s = |bit: u8| if corner & bit != 0 { 1.0 } else { -1.0 };
                let local = [s(1) * size[0], s(2) * size[1], s(4) * size[2]];
                let z = pos[2] + mat[6] * local[0] + mat[7] * local[1] + mat[8] * local[2];
                lowest = lowest.min(z);
            }
        } else {
            lowest = lowest.min(pos[2] - rbound);
        }
    }
    if lowest.is_finite() { lowest } else { 0.0 }
}

/// Writes core-convention joint targets as position goals of every actuator of each joint
/// whose servo `received` them (the others keep their goal).
fn apply_targets(
    robot: &Robot,
    data: &mut MjData<Arc<MjModel>>,
    targets: &JointArray<f32>,
    received: &JointArray<bool>,
) {
    let ctrl = data.ctrl_mut();
    for j in robot.joints.iter().filter(|j| received[j.id]) {
        let goal = j.to_mjcf(f64::from(targets[j.id]));
        for &a in &j.actuators {
            if let Some(c) = ctrl.get_mut(a) {
                *c = goal;
            }
        }
    }
}

fn snapshot(robot: &Robot, data: &MjData<Arc<MjModel>>) -> Snapshot {
    let qpos = data.qpos();
    let mut joint_angles = [0.0; JOINT_COUNT];
    for (slot, j) in joint_angles.iter_mut().zip(&robot.joints) {
        *slot = qpos.get(j.qpos_adr).copied().unwrap_or(0.0);
    }
    let s = data.sensordata();
    let three = |adr: usize| {
        [
            s.get(adr).copied().unwrap_or(0.0),
            s.get(adr + 1).copied().unwrap_or(0.0),
            s.get(adr + 2).copied().unwrap_or(0.0),
        ]
    };
    let (roll, pitch, _) = trunk_euler(robot, data);
    Snapshot {
        joint_angles,
        gyro: three(robot.gyro_adr),
        accel: three(robot.accel_adr),
        roll,
        pitch,
        // Only a run that hands the truth to the controller needs it.
        truth: if robot.faults.truth_estimate {
            truth_snapshot(robot, data)
        } else {
            TruthSnapshot::default()
        },
    }
}

/// The true state behind a snapshot ([`TruthSnapshot`]). The tracked point's velocity is
/// exact, from the trunk's free joint: its `qvel` holds the origin's linear velocity in
/// world axes and the angular velocity in the trunk's own axes.
fn truth_snapshot(robot: &Robot, data: &MjData<Arc<MjModel>>) -> TruthSnapshot {
    let e = &robot.config.estimation;
    let offset = [
        f64::from(e.com_offset_x),
        f64::from(e.com_offset_y),
        -f64::from(e.hip_offset_below_trunk),
    ];
    let origin = body_pos(data, robot.trunk_body);
    let m = data
        .xmat()
        .get(robot.trunk_body)
        .copied()
        .unwrap_or([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    let rotate = |v: [f64; 3]| {
        [
            m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
            m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
            m[6] * v[0] + m[7] * v[1] + m[8] * v[2],
        ]
    };
    let r = rotate(offset);
    let qvel = data.qvel();
    let q = |i: usize| qvel.get(robot.trunk_dof_adr + i).copied().unwrap_or(0.0);
    let w = rotate([q(3), q(4), q(5)]);
    let foot_height = f64::from(e.foot_height);
    TruthSnapshot {
        tracked_point: [origin[0] + r[0], origin[1] + r[1], origin[2] + r[2]],
        tracked_velocity: [
            q(0) + w[1] * r[2] - w[2] * r[1],
            q(1) + w[2] * r[0] - w[0] * r[2],
            q(2) + w[0] * r[1] - w[1] * r[0],
        ],
        soles: [
            sole_pose(data, robot.left_foot_body, foot_height),
            sole_pose(data, robot.right_foot_body, foot_height),
        ],
        ankle_z: [
            body_pos(data, robot.left_foot_body)[2],
            body_pos(data, robot.right_foot_body)[2],
        ],
    }
}

/// The controller's [`ExternalEstimate`] from an observed [`TruthSnapshot`]: the
/// tracked point in the footstep frame of the lower foot (`support`, updated here with
/// 5 mm of hysteresis on the ankle heights, as the ground truth's support).
fn truth_estimate(truth: &TruthSnapshot, support: &mut SupportDetector) -> ExternalEstimate {
    support.update(truth.ankle_z[0] as f32, truth.ankle_z[1] as f32, 0.005);
    let side = support.support();
    let (sole, yaw) = match side {
        Side::Left => truth.soles[0],
        Side::Right => truth.soles[1],
    };
    let c = in_heading_frame(truth.tracked_point, truth.tracked_velocity, sole, yaw);
    ExternalEstimate {
        com: ComState {
            x: c[0] as f32,
            vx: c[1] as f32,
            y: c[2] as f32,
            vy: c[3] as f32,
        },
        support: side,
    }
}

/// Trunk Z-Y-X Euler angles (roll, pitch, yaw) from its world rotation, rad.
fn trunk_euler(robot: &Robot, data: &MjData<Arc<MjModel>>) -> (f64, f64, f64) {
    let Some(m) = data.xmat().get(robot.trunk_body) else {
        return (0.0, 0.0, 0.0);
    };
    let pitch = libm::asin((-m[6]).clamp(-1.0, 1.0));
    let roll = libm::atan2(m[7], m[8]);
    let yaw = libm::atan2(m[3], m[0]);
    (roll, pitch, yaw)
}

impl TruthState {
    fn fallen(&self, start_trunk_z: f64) -> bool {
        self.trunk[2] < 0.5 * start_trunk_z || self.tilt > FALL_TILT
    }
}

#[derive(Clone)]
struct GroundTruth {
    last_com: [f64; 3],
    last_yaw: f64,
    yaw_unwrapped: f64,
    support: SupportDetector,
}

/// A foot's sole centre (world, m: `foot_height` below the ankle along the foot's −z)
/// and its heading (yaw of its x axis, rad).
fn sole_pose(data: &MjData<Arc<MjModel>>, body: usize, foot_height: f64) -> ([f64; 3], f64) {
    let p = body_pos(data, body);
    let Some(m) = data.xmat().get(body) else {
        return (p, 0.0);
    };
    (
        [
            p[0] - m[2] * foot_height,
            p[1] - m[5] * foot_height,
            p[2] - m[8] * foot_height,
        ],
        libm::atan2(m[3], m[0]),
    )
}

/// The centre of pressure of the ground reaction (world x, y, m): the points of the
/// contacts with the world body (the floor) weighted by their normal force
/// (`mj_contactForce`, valid after a step). `None` when they carry less than 1 N.
fn centre_of_pressure(data: &MjData<Arc<MjModel>>) -> Option<[f64; 2]> {
    let body_of = data.model().geom_bodyid();
    let on_floor = |geom: i32| {
        usize::try_from(geom)
            .ok()
            .and_then(|g| body_of.get(g))
            .is_some_and(|&b| b == 0)
    };
    let (mut load, mut x, mut y) = (0.0, 0.0, 0.0);
    for (i, contact) in data.contact().iter().enumerate() {
        if !(on_floor(contact.geom1) || on_floor(contact.geom2)) {
            continue;
        }
        let Ok(force) = data.try_contact_force(i) else {
            continue;
        };
        // The contact frame's first axis is the normal and force[0] the force along it;
        // its vertical part weighs the point (a NaN force counts as none).
        let normal = force[0].max(0.0) * contact.frame[2].abs();
        load += normal;
        x += normal * contact.pos[0];
        y += normal * contact.pos[1];
    }
    (load >= 1.0).then(|| [x / load, y / load])
}

/// A point and its velocity (world, m and m/s) in the horizontal frame with origin
/// `origin` and x axis at heading `yaw` (rad, counter-clockwise from world x), as
/// (x, ẋ, y, ẏ).
fn in_heading_frame(point: [f64; 3], velocity: [f64; 3], origin: [f64; 3], yaw: f64) -> [f64; 4] {
    let (s, c) = (libm::sin(yaw), libm::cos(yaw));
    let (dx, dy) = (point[0] - origin[0], point[1] - origin[1]);
    let (vx, vy) = (velocity[0], velocity[1]);
    [
        c * dx + s * dy,
        c * vx + s * vy,
        -s * dx + c * dy,
        -s * vx + c * vy,
    ]
}

fn body_pos(data: &MjData<Arc<MjModel>>, body: usize) -> [f64; 3] {
    data.xpos().get(body).copied().unwrap_or([0.0; 3])
}

impl GroundTruth {
    fn new(robot: &Robot, data: &MjData<Arc<MjModel>>) -> GroundTruth {
        let (_, _, yaw) = trunk_euler(robot, data);
        GroundTruth {
            last_com: data
                .subtree_com()
                .get(robot.trunk_body)
                .copied()
                .unwrap_or([0.0; 3]),
            last_yaw: yaw,
            yaw_unwrapped: yaw,
            support: SupportDetector::new(Side::Right),
        }
    }

    fn update(
        &mut self,
        robot: &Robot,
        data: &MjData<Arc<MjModel>>,
        period: f64,
        estimated_support: Side,
    ) -> TruthState {
        let com = data
            .subtree_com()
            .get(robot.trunk_body)
            .copied()
            .unwrap_or([0.0; 3]);
        let com_velocity = [
            (com[0] - self.last_com[0]) / period,
            (com[1] - self.last_com[1]) / period,
            (com[2] - self.last_com[2]) / period,
        ];
        self.last_com = com;
        let (roll, pitch, yaw) = trunk_euler(robot, data);
        let mut d = yaw - self.last_yaw;
        while d > core::f64::consts::PI {
            d -= core::f64::consts::TAU;
        }
        while d < -core::f64::consts::PI {
            d += core::f64::consts::TAU;
        }
        self.yaw_unwrapped += d;
        self.last_yaw = yaw;
        let tilt = data
            .xmat()
            .get(robot.trunk_body)
            .map_or(0.0, |m| libm::acos(m[8].clamp(-1.0, 1.0)));
        let left = body_pos(data, robot.left_foot_body);
        let right = body_pos(data, robot.right_foot_body);
        let foot_z = [left[2], right[2]];
        self.support
            .update(foot_z[0] as f32, foot_z[1] as f32, 0.005);
        let core = robot.core_angles(data.qpos());
        let foot_height = f64::from(robot.config.estimation.foot_height);
        let (support_body, swing_body) = match estimated_support {
            Side::Left => (robot.left_foot_body, robot.right_foot_body),
            Side::Right => (robot.right_foot_body, robot.left_foot_body),
        };
        let (sp, syaw) = sole_pose(data, support_body, foot_height);
        let (wp, wyaw) = sole_pose(data, swing_body, foot_height);
        let (s, c) = (libm::sin(syaw), libm::cos(syaw));
        let (dx, dy) = (wp[0] - sp[0], wp[1] - sp[1]);
        let mut dyaw = wyaw - syaw;
        while dyaw > core::f64::consts::PI {
            dyaw -= core::f64::consts::TAU;
        }
        while dyaw < -core::f64::consts::PI {
            dyaw += core::f64::consts::TAU;
        }
        let swing_foot = [c * dx + s * dy, -s * dx + c * dy, dyaw];
        let com_in_support = in_heading_frame(com, com_velocity, sp, syaw);
        let cop_in_support = centre_of_pressure(data).map(|cop| {
            let f = in_heading_frame([cop[0], cop[1], 0.0], [0.0; 3], sp, syaw);
            [f[0], f[2]]
        });
        TruthState {
            com,
            com_velocity,
            trunk: body_pos(data, robot.trunk_body),
            trunk_rpy: [roll, pitch, yaw],
            yaw_unwrapped: self.yaw_unwrapped,
            tilt,
            foot_z,
            foot_xy: [[left[0], left[1]], [right[0], right[1]]],
            support: self.support.support().sign(),
            swing_foot,
            com_in_support,
            joints: core.0,
            cop_in_support,
        }
    }
}

/// Averages of the ground truth after the start-up.
#[derive(Clone)]
struct Window {
    started: bool,
    start_time: f64,
    end_time: f64,
    start_yaw: f64,
    end_yaw: f64,
    last_com: [f64; 3],
    forward: f64,
    left: f64,
    exchanges: u32,
    last_support: f32,
}

impl Window {
    fn new() -> Window {
        Window {
            started: false,
            start_time: 0.0,
            end_time: 0.0,
            start_yaw: 0.0,
            end_yaw: 0.0,
            last_com: [0.0; 3],
            forward: 0.0,
            left: 0.0,
            exchanges: 0,
            last_support: 0.0,
        }
    }

    fn update(&mut self, time: f64, state: &TruthState) {
        if !self.started {
            self.started = true;
            self.start_time = time;
            self.start_yaw = state.yaw_unwrapped;
            self.last_com = state.com;
            self.last_support = state.support;
        }
        let dx = state.com[0] - self.last_com[0];
        let dy = state.com[1] - self.last_com[1];
        let (s, c) = (libm::sin(state.trunk_rpy[2]), libm::cos(state.trunk_rpy[2]));
        // The step of the CoM in the trunk's heading frame.
        self.forward += c * dx + s * dy;
        self.left += -s * dx + c * dy;
        self.last_com = state.com;
        if state.support != self.last_support {
            self.exchanges += 1;
            self.last_support = state.support;
        }
        self.end_time = time;
        self.end_yaw = state.yaw_unwrapped;
    }

    fn result(&self) -> (Achieved, f64) {
        let span = self.end_time - self.start_time;
        if !self.started || span <= 0.0 {
            return (Achieved::default(), 0.0);
        }
        (
            Achieved {
                vx: self.forward / span,
                vy: self.left / span,
                vyaw: (self.end_yaw - self.start_yaw) / span,
            },
            f64::from(self.exchanges) / span,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::in_heading_frame;

    #[test]
    fn a_point_ahead_and_left_of_a_foot_facing_world_y_is_expressed_in_its_heading() {
        // A foot at (1, 2) facing world +y (yaw π/2): a point 0.3 further along +y is
        // 0.3 ahead of it; 0.1 along world −x is 0.1 to its left. A velocity along
        // world +y is forward, along world +x is to its right.
        let e = in_heading_frame(
            [0.9, 2.3, 0.5],
            [0.2, 0.4, 0.0],
            [1.0, 2.0, 0.0],
            core::f64::consts::FRAC_PI_2,
        );
        let want = [0.3, 0.4, 0.1, -0.2];
        for (got, want) in e.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{e:?}");
        }
        // Heading 0: the world frame, shifted.
        let e = in_heading_frame([0.9, 2.3, 0.0], [0.2, 0.4, 0.0], [1.0, 2.0, 0.0], 0.0);
        for (got, want) in e.iter().zip([-0.1, 0.2, 0.3, 0.4]) {
            assert!((got - want).abs() < 1e-12, "{e:?}");
        }
    }
}
