//! `capture-step-sim`: the command-line front end of the MuJoCo world.
//!
//! ```text
//! capture-step-sim walk --robot capture-step-sim/robots/nimbro-op2-class \
//!     --command 0.3,0,0 --duration 20 --json out/walk.json --csv out/walk.csv --seed 1
//! capture-step-sim walk --schedule "1:0,0,0;5:0.3,0,0;12:0,0.3,0;19:0,0,0.3;26:stop" \
//!     --duration 30 --plot out/sim/plots
//! capture-step-sim survey --commands "0,0,0;0.3,0,0" --seeds 1..20 --duration 30
//! capture-step-sim push --direction front --impulse 2 --phase 0 --after 5 --json out/push.json
//! capture-step-sim sweep --phases 20 --json out/sim/sweep.json --plot out/sim/plots
//! capture-step-sim push-stats --pushes 200 --impulse-range 0,10 --plot out/sim/plots
//! capture-step-sim tune --generations 10 --out out/sim/tuned.toml
//! capture-step-sim walk --robot capture-step-sim/robots/kid-size --duration 60 \
//!     --noise-scale 2 --latency 0.054 --imu-bias-deg 2 --weak-servo left_knee:0.5
//! ```
use capture_step_sim::analysis::{
    FootstepError, StateError, ZmpRealisation, footstep_error, footsteps, state_error,
    zmp_realisation,
};
use capture_step_sim::faults::{
    EncoderGlitch, FaultConfig, ServoDropout, WeakServo, parse_encoder_glitch, parse_imu_bias,
    parse_servo_dropout, parse_weak_servo,
};
use capture_step_sim::log::write_csv;
use capture_step_sim::plot::{
    write_push_traces, write_stability_map, write_survival_plot, write_walk_plots,
};
use capture_step_sim::push::{
    Provenance, Push, PushOutcome, StatsSettings, SweepSettings, Trigger, push_run, push_stats,
    sweep, sweep_summary,
};
use capture_step_sim::schedule::{Schedule, SegmentResult, segment_results};
use capture_step_sim::sim::{Scenario, run_schedule};
use capture_step_sim::survey::{parse_commands, parse_seeds, survey, table, thread_pool};
use capture_step_sim::tune::{
    DEFAULT_PARAMETERS, PushScoring, TuneSettings, apply_override_files, best_config_toml,
    parse_parameters, tune,
};
use capture_step_sim::{Robot, SimError};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "capture-step-sim",
    version,
    about = "MuJoCo worlds for the capture-step controller"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Fit the pendulum (C, α, δ, ω, σ, CoM offset) to open-loop CSV logs (`walk
    /// --open-loop --csv`) and write a controller configuration with the fitted values:
    /// the `capture-step-fit` tool (issue 9), the same arguments.
    Fit(capture_step_fit::cli::FitArgs),
    /// Stand for a second, then walk at a command; print and write the summary.
    Walk {
        /// The robot folder (robot.xml, joints.toml, config.toml).
        #[arg(long, default_value = "capture-step-sim/robots/nimbro-op2-class")]
        robot: PathBuf,
        /// The command V̌ as VX,VY,VYAW, each in [-1, 1].
        #[arg(long, default_value = "0,0,0", value_parser = parse_command, allow_hyphen_values = true)]
        command: [f32; 3],
        /// Simulated time, s.
        #[arg(long, default_value_t = 20.0)]
        duration: f64,
        /// Write the one-line JSON summary here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write the per-tick CSV log here.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Seed of the sensor noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Walk on the open-loop gait (capture steps off).
        #[arg(long)]
        open_loop: bool,
        /// Only stand in the halt pose (no walking request).
        #[arg(long)]
        stand: bool,
        /// Write a video of the run here (.mp4, or .gif); needs the `video` feature and ffmpeg.
        #[arg(long)]
        video: Option<PathBuf>,
        /// A command schedule instead of --command: `T:VX,VY,VYAW;T:stop;…` (start times
        /// in s; the robot stands before the first).
        #[arg(long, conflicts_with_all = ["command", "stand", "schedule_file"], allow_hyphen_values = true)]
        schedule: Option<String>,
        /// A command schedule as a TOML file (`[[segment]]` with `start` and `command` or
        /// `stop = true`).
        #[arg(long, conflicts_with_all = ["command", "stand"])]
        schedule_file: Option<PathBuf>,
        /// Settling time after each schedule segment's start before its velocity is
        /// averaged, s.
        #[arg(long, default_value_t = 2.0)]
        settle: f64,
        /// Write SVG plots (top view, time traces, Fig. 5-style CoM) into this folder.
        #[arg(long)]
        plot: Option<PathBuf>,
        #[command(flatten)]
        overrides: Overrides,
        #[command(flatten)]
        faults: FaultArgs,
    },
    /// Seeds × commands on all cores; prints a summary table, writes every run as JSON.
    Survey {
        /// The robot folder (robot.xml, joints.toml, config.toml).
        #[arg(long, default_value = "capture-step-sim/robots/nimbro-op2-class")]
        robot: PathBuf,
        /// Commands `VX,VY,VYAW;VX,VY,VYAW;…`.
        #[arg(long, default_value = "0,0,0", allow_hyphen_values = true)]
        commands: String,
        /// Seeds: `A..B` (inclusive) and/or a list, e.g. `1..20` or `1,4,9`.
        #[arg(long, default_value = "1..5")]
        seeds: String,
        /// Simulated time per run, s.
        #[arg(long, default_value_t = 20.0)]
        duration: f64,
        /// Walk on the open-loop gait (capture steps off).
        #[arg(long)]
        open_loop: bool,
        /// Threads (0: one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Write the survey (summary + every run) as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        #[command(flatten)]
        overrides: Overrides,
        #[command(flatten)]
        faults: FaultArgs,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Walk at a command and push the trunk once (a force pulse at its CoM); report
    /// the push, the CoM state at it, the fall and the recovery.
    Push {
        /// The robot folder (robot.xml, joints.toml, config.toml).
        #[arg(long, default_value = "capture-step-sim/robots/nimbro-op2-class")]
        robot: PathBuf,
        /// The command V̌ as VX,VY,VYAW, each in [-1, 1].
        #[arg(long, default_value = "0,0,0", value_parser = parse_command, allow_hyphen_values = true)]
        command: [f32; 3],
        /// Where the push points: front, back, left, right, or degrees counter-clockwise
        /// from world +x (the robot starts facing +x).
        #[arg(long, value_parser = parse_direction_arg, allow_hyphen_values = true)]
        direction: f64,
        /// Impulse, N·s (force = impulse / duration).
        #[arg(long)]
        impulse: f64,
        /// Pulse duration, s.
        #[arg(long, default_value_t = 0.1)]
        duration: f64,
        /// Push at this simulated time, s.
        #[arg(long, conflicts_with = "phase", required_unless_present = "phase")]
        at: Option<f64>,
        /// Push when the gait phase (telemetry `phase`, rad in [-π, π]) crosses this.
        #[arg(long, allow_hyphen_values = true)]
        phase: Option<f64>,
        /// With --phase: not before this time, s.
        #[arg(long, default_value_t = 5.0, requires = "phase")]
        after: f64,
        /// Observation window after the push, s.
        #[arg(long, default_value_t = capture_step_sim::push::OBSERVE)]
        observe: f64,
        /// Walk on the open-loop gait (capture steps off).
        #[arg(long)]
        open_loop: bool,
        /// Seed of the sensor noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Write the result as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write the per-tick CSV log here.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Write the walk plots of the pushed run into this folder.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Write a video of the pushed run here (.mp4, or .gif); needs the `video`
        /// feature and ffmpeg.
        #[arg(long)]
        video: Option<PathBuf>,
        /// The video's first frame at this simulated time, s (with --phase, e.g. a
        /// little before --after; the run before it is simulated but not rendered).
        #[arg(long, default_value_t = 0.0, requires = "video")]
        video_from: f64,
        #[command(flatten)]
        overrides: Overrides,
        #[command(flatten)]
        faults: FaultArgs,
    },
    /// Per direction, the largest impulse survived at ≥ 90 % of N gait phases, open
    /// loop and with capture steps (all cores, deterministic for a seed).
    Sweep {
        /// The robot folder (robot.xml, joints.toml, config.toml).
        #[arg(long, default_value = "capture-step-sim/robots/nimbro-op2-class")]
        robot: PathBuf,
        /// The command V̌ as VX,VY,VYAW, each in [-1, 1].
        #[arg(long, default_value = "0,0,0", value_parser = parse_command, allow_hyphen_values = true)]
        command: [f32; 3],
        /// Evenly spread gait phases per impulse.
        #[arg(long, default_value_t = 20)]
        phases: usize,
        /// Pulse duration, s.
        #[arg(long, default_value_t = 0.1)]
        duration: f64,
        /// Impulse step of the scan, N·s.
        #[arg(long, default_value_t = 0.25)]
        resolution: f64,
        /// Impulse step of the scan's coarse stage, N·s: a whole multiple of
        /// --resolution; the fine steps then search between the last passing coarse
        /// level and the first failing one (= --resolution: every level is scanned).
        /// Default: the smallest multiple of --resolution that is at least 1 N·s.
        #[arg(long)]
        coarse_resolution: Option<f64>,
        /// The scan stops here, N·s.
        #[arg(long, default_value_t = 20.0)]
        max_impulse: f64,
        /// Pushes only after this time, s.
        #[arg(long, default_value_t = 5.0)]
        after: f64,
        /// Observation window after each push, s.
        #[arg(long, default_value_t = capture_step_sim::push::OBSERVE)]
        observe: f64,
        /// Fraction of the counted phases that must survive.
        #[arg(long, default_value_t = 0.9)]
        survival: f64,
        /// Seed of the sensor noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Threads (0: one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Write the summary JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write every level of every curve and the undisturbed runs as JSON here.
        #[arg(long)]
        details: Option<PathBuf>,
        /// Write survival against impulse per direction (SVG) into this folder.
        #[arg(long)]
        plot: Option<PathBuf>,
        #[command(flatten)]
        overrides: Overrides,
        #[command(flatten)]
        faults: FaultArgs,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// N random pushes (direction, phase, impulse), open loop and with capture steps;
    /// falls counted; Fig. 12-style stability maps.
    PushStats {
        /// The robot folder (robot.xml, joints.toml, config.toml).
        #[arg(long, default_value = "capture-step-sim/robots/nimbro-op2-class")]
        robot: PathBuf,
        /// The command V̌ as VX,VY,VYAW, each in [-1, 1].
        #[arg(long, default_value = "0,0,0", value_parser = parse_command, allow_hyphen_values = true)]
        command: [f32; 3],
        /// Random pushes.
        #[arg(long, default_value_t = 200)]
        pushes: usize,
        /// Impulse range MIN,MAX, N·s.
        #[arg(long, default_value = "0,10", value_parser = parse_range)]
        impulse_range: [f64; 2],
        /// Pulse duration, s.
        #[arg(long, default_value_t = 0.1)]
        duration: f64,
        /// Pushes only after this time, s.
        #[arg(long, default_value_t = 5.0)]
        after: f64,
        /// Observation window after each push, s.
        #[arg(long, default_value_t = capture_step_sim::push::OBSERVE)]
        observe: f64,
        /// Seed of the draws (push i uses noise seed SEED + i).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Threads (0: one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Write every push as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write the stability maps (SVG) into this folder.
        #[arg(long)]
        plot: Option<PathBuf>,
        #[command(flatten)]
        overrides: Overrides,
        #[command(flatten)]
        faults: FaultArgs,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Search gait parameters with CMA-ES against falls and velocity error.
    Tune {
        /// The robot folder (robot.xml, joints.toml, config.toml).
        #[arg(long, default_value = "capture-step-sim/robots/nimbro-op2-class")]
        robot: PathBuf,
        /// Parameters to tune, `name[:scale[:min:max]]` (TOML paths of the controller
        /// config; a bounded one stays within [min, max], `name::min:max` keeps the default
        /// scale); repeat the flag. Default: the halt pose and swing shape (see the README).
        #[arg(long = "param")]
        params: Vec<String>,
        /// Commands to score on, `VX,VY,VYAW;…`.
        #[arg(long, default_value = "0,0,0;0.3,0,0", allow_hyphen_values = true)]
        commands: String,
        /// Seeds of the sensor noise to score on (`A..B` and/or a list).
        #[arg(long, default_value = "1..3")]
        seeds: String,
        /// Simulated time per rollout, s.
        #[arg(long, default_value_t = 15.0)]
        duration: f64,
        /// Score closed loop (default: the open-loop gait, as the paper tunes the CPG).
        #[arg(long)]
        closed_loop: bool,
        /// CMA-ES generations.
        #[arg(long, default_value_t = 10)]
        generations: usize,
        /// CMA-ES population (default 4 + 3 ln n).
        #[arg(long)]
        population: Option<usize>,
        /// Initial CMA-ES step size (normalised units).
        #[arg(long, default_value_t = 0.5)]
        sigma: f64,
        /// Weight of the velocity error in the score, s/m.
        #[arg(long, default_value_t = 5.0)]
        velocity_weight: f64,
        /// Weight of the relative step-frequency error in the score.
        #[arg(long, default_value_t = 1.0)]
        step_weight: f64,
        /// CMA-ES seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Threads (0: one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Write the best parameters (only those) as a partial config.toml here.
        #[arg(long, default_value = "out/sim/tuned.toml")]
        out: PathBuf,
        /// Write the whole result (settings, baseline, best, history) as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        #[command(flatten)]
        overrides: Overrides,
        /// Also score pushes of these impulses, N·s (`I` or `I,I,…`): per seed ×
        /// command, each impulse in the four directions at `--push-phases` gait phases;
        /// the score adds `--push-weight` × the fraction that fell.
        #[arg(long, value_delimiter = ',')]
        push_impulse: Option<Vec<f64>>,
        /// Evenly spread gait phases per direction of the scored pushes.
        #[arg(long, default_value_t = 4, requires = "push_impulse")]
        push_phases: usize,
        /// Weight of the fraction of scored pushes that fell.
        #[arg(long, default_value_t = 1.0, requires = "push_impulse")]
        push_weight: f64,
        /// The scored pushes come only after this time, s (as `sweep --after`).
        #[arg(long, default_value_t = 5.0, requires = "push_impulse")]
        push_after: f64,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Faults every rollout runs with (e.g. `--servo-gain-scale 2`).
        #[command(flatten)]
        faults: FaultArgs,
    },
}

/// The `--overrides` files: partial config.toml files applied on top of the robot's, in
/// the order given (e.g. what `fit`, then `tune`, wrote).
#[derive(Args, Debug, Clone, Default)]
struct Overrides {
    /// A partial config.toml applied on top of the robot's (e.g. what `tune` or `fit`
    /// wrote); repeat the flag to layer several, each on top of the one before.
    #[arg(long = "overrides", value_name = "FILE")]
    files: Vec<PathBuf>,
}

/// Fault injection (see the README's "Fault injection"): a `--faults` file, and flags
/// that override its fields.
#[derive(Args, Debug, Clone, Default)]
struct FaultArgs {
    /// A TOML file with a `[faults]` table (see the README); the flags below override it.
    #[arg(long = "faults")]
    faults_file: Option<PathBuf>,
    /// Multiply every sensor white-noise σ (gyro, accelerometer, attitude) by this.
    #[arg(long, allow_hyphen_values = true)]
    noise_scale: Option<f64>,
    /// Total loop latency, s (split in the robot's observation/actuation ratio).
    #[arg(long, allow_hyphen_values = true)]
    latency: Option<f64>,
    /// IMU mounting bias, degrees: PITCH, or ROLL,PITCH.
    #[arg(long, value_parser = parse_imu_bias, allow_hyphen_values = true)]
    imu_bias_deg: Option<[f64; 2]>,
    /// Multiply every position servo's P gain (MJCF kp) by this (MX-106 P = 64 instead
    /// of 32: 2); the torque limit is not changed.
    #[arg(long)]
    servo_gain_scale: Option<f64>,
    /// One servo at a fraction of its torque limit: JOINT:FRACTION (e.g. left_knee:0.5).
    #[arg(long, value_parser = parse_weak_servo)]
    weak_servo: Option<WeakServo>,
    /// A servo that stops answering: JOINT:START_S:TICKS (e.g. left_knee:5:50).
    #[arg(long, value_parser = parse_servo_dropout)]
    servo_dropout: Option<ServoDropout>,
    /// Encoder glitches: PROBABILITY:COUNTS per tick and joint (e.g. 0.01:20).
    #[arg(long, value_parser = parse_encoder_glitch)]
    encoder_glitch: Option<EncoderGlitch>,
    /// The dropped-out servo still receives goals (only its replies are lost); default:
    /// it holds its last goal while silent.
    #[arg(long)]
    dropout_receives_goals: bool,
    /// Consecutive ticks with a stale leg joint before walking stops (0: never; the
    /// HAL's default, 5).
    #[arg(long)]
    safe_stop_after: Option<u32>,
    /// A study: footstep control runs on the ground-truth CoM state and support foot,
    /// as old as the sensors, instead of state estimation's (what estimation costs).
    #[arg(long)]
    truth_estimate: bool,
}

impl FaultArgs {
    /// The file's faults (or none) with the flags on top, validated.
    fn resolve(&self) -> Result<FaultConfig, SimError> {
        let mut f = match &self.faults_file {
            Some(path) => FaultConfig::load(path)?,
            None => FaultConfig::default(),
        };
        if let Some(v) = self.noise_scale {
            f.noise_scale = v;
        }
        if let Some(v) = self.latency {
            f.latency = Some(v);
        }
        if let Some([r, p]) = self.imu_bias_deg {
            f.imu_bias_roll_deg = r;
            f.imu_bias_pitch_deg = p;
        }
        if let Some(v) = self.servo_gain_scale {
            f.servo_gain_scale = v;
        }
        if let Some(v) = &self.weak_servo {
            f.weak_servo = Some(v.clone());
        }
        if let Some(v) = &self.servo_dropout {
            f.servo_dropout = Some(v.clone());
        }
        if self.dropout_receives_goals {
            match f.servo_dropout.as_mut() {
                Some(d) => d.holds_goal = false,
                None => {
                    return Err(SimError::fault(
                        "faults.servo_dropout.holds_goal",
                        "--dropout-receives-goals needs a servo dropout (--servo-dropout or the file's)",
                    ));
                }
            }
        }
        if let Some(v) = &self.encoder_glitch {
            f.encoder_glitch = Some(v.clone());
        }
        if let Some(v) = self.safe_stop_after {
            f.safe_stop_after = v;
        }
        if self.truth_estimate {
            f.truth_estimate = true;
        }
        f.validate()
            .map_err(|(field, message)| SimError::fault(format!("faults.{field}"), message))?;
        Ok(f)
    }
}

fn parse_command(text: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y, yaw] = parts.as_slice() else {
        return Err(format!("expected VX,VY,VYAW (three numbers), got `{text}`"));
    };
    let num = |s: &str| {
        s.parse::<f32>()
            .map_err(|e| format!("`{s}` is not a number: {e}"))
    };
    let c = [num(x)?, num(y)?, num(yaw)?];
    if c.iter().all(|v| v.is_finite() && (-1.0..=1.0).contains(v)) {
        Ok(c)
    } else {
        Err(format!(
            "every component must lie within [-1, 1], got `{text}`"
        ))
    }
}

fn parse_direction_arg(text: &str) -> Result<f64, String> {
    capture_step_sim::push::parse_direction(text)
}

fn parse_range(text: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [a, b] = parts.as_slice() else {
        return Err(format!("expected MIN,MAX (two numbers), got `{text}`"));
    };
    let num = |s: &str| {
        s.parse::<f64>()
            .map_err(|e| format!("`{s}` is not a number: {e}"))
    };
    Ok([num(a)?, num(b)?])
}

/// Creates the folder `path` lies in (nothing for a bare file name).
fn create_parent_dir(path: &std::path::Path) -> Result<(), SimError> {
    match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) => std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
            path: dir.to_path_buf(),
            source,
        }),
        None => Ok(()),
    }
}

fn write(path: &PathBuf, text: &str) -> Result<(), SimError> {
    create_parent_dir(path)?;
    std::fs::write(path, text).map_err(|source| SimError::Io {
        path: path.clone(),
        source,
    })
}

fn encode<T: serde::Serialize>(value: &T) -> Result<String, SimError> {
    serde_json::to_string(value)
        .map_err(|e| SimError::Scenario(format!("cannot encode the result: {e}")))
}

fn load_robot(
    dir: &std::path::Path,
    overrides: &Overrides,
    faults: &FaultArgs,
) -> Result<Robot, SimError> {
    let faults = faults.resolve()?;
    let robot = apply_override_files(&Robot::load(dir)?, &overrides.files)?;
    robot.with_faults(&faults)
}

/// The `walk` JSON: the summary, and the per-segment results of a schedule.
#[derive(serde::Serialize)]
struct WalkOutput<'a> {
    #[serde(flatten)]
    summary: &'a capture_step_sim::WalkSummary,
    #[serde(skip_serializing_if = "Option::is_none")]
    segments: Option<Vec<SegmentResult>>,
    footstep_error: FootstepError,
    state_error: StateError,
    /// Footstep control's ZMP offset against the true centre of pressure.
    zmp_realisation: ZmpRealisation,
    /// Where the controller's parameters came from (the robot's config, the override
    /// layers, whether the pendulum is fitted), as a sweep's `conditions.parameters`.
    parameters: &'a Provenance,
}

/// The `survey` JSON: the survey and its parameters' provenance.
#[derive(serde::Serialize)]
struct SurveyOutput<'a> {
    #[serde(flatten)]
    survey: &'a capture_step_sim::survey::Survey,
    parameters: &'a Provenance,
}

/// The `push` JSON.
#[derive(serde::Serialize)]
struct PushOutput<'a> {
    robot: &'a str,
    command: [f32; 3],
    #[serde(flatten)]
    outcome: &'a capture_step_sim::push::PushOutcome,
    faults: &'a FaultConfig,
    fault_report: &'a capture_step_sim::faults::FaultReport,
}

fn run(cli: Cli) -> Result<(), SimError> {
    match cli.command {
        Cmd::Fit(args) => match capture_step_fit::cli::run(&args) {
            Ok(true) => Ok(()),
            Ok(false) => Err(SimError::Scenario(
                "the fitted configuration does not validate (written anyway, see the warning)"
                    .into(),
            )),
            Err(e) => Err(SimError::Scenario(e.to_string())),
        },
        Cmd::Walk {
            robot,
            command,
            duration,
            json,
            csv,
            seed,
            open_loop,
            stand,
            video,
            schedule,
            schedule_file,
            settle,
            plot,
            overrides,
            faults,
        } => {
            let provenance = Provenance::of(&robot.join("config.toml"), &overrides.files);
            let robot = load_robot(&robot, &overrides, &faults)?;
            let schedule = match (&schedule, &schedule_file) {
                (Some(text), _) => Some(Schedule::parse(text)?),
                (None, Some(path)) => Some(Schedule::load(path)?),
                (None, None) => None,
            };
            if !(settle.is_finite() && settle >= 0.0) {
                return Err(SimError::Scenario(format!(
                    "--settle must be a non-negative number of seconds, not {settle}"
                )));
            }
            let mut scenario = if stand {
                Scenario::stand(duration)
            } else if let Some(s) = &schedule {
                let mut sc = Scenario::walk(s.first_command(), duration);
                sc.stand_time = s.first_start().min(duration);
                sc
            } else {
                Scenario::walk(command, duration)
            };
            scenario.closed_loop = !open_loop;
            let run_schedule_of = schedule.clone().or_else(|| {
                scenario
                    .walk
                    .then(|| Schedule::single(scenario.stand_time, scenario.command))
            });
            let result = run_with_video(
                &robot,
                &scenario,
                run_schedule_of.as_ref(),
                seed,
                video.as_deref(),
            )?;
            let segments = schedule
                .as_ref()
                .map(|s| segment_results(s, &result.log, settle, result.summary.fell_at_s));
            let steps = footsteps(&result.log, &robot.config.footstep);
            let output = WalkOutput {
                summary: &result.summary,
                segments,
                footstep_error: footstep_error(&steps),
                state_error: state_error(
                    &result.log,
                    robot.sensors.observation_delay,
                    robot.sensors.actuation_delay,
                ),
                zmp_realisation: zmp_realisation(&result.log),
                parameters: &provenance,
            };
            let line = encode(&output)?;
            if let Some(path) = &csv {
                create_parent_dir(path)?;
                write_csv(path, &result.log)?;
                eprintln!("wrote {}", path.display());
            }
            if let Some(dir) = &plot {
                let what = match (&schedule, stand) {
                    (_, true) => "standing".to_string(),
                    (Some(_), _) => "schedule".to_string(),
                    (None, _) => format!(
                        "command ({}, {}, {})",
                        scenario.command[0], scenario.command[1], scenario.command[2]
                    ),
                };
                let title = format!(
                    "{}, {}, {}, seed {}",
                    robot.name,
                    what,
                    if open_loop {
                        "open loop"
                    } else {
                        "closed loop"
                    },
                    seed
                );
                for path in write_walk_plots(
                    dir,
                    &result.log,
                    &title,
                    robot.config.footstep.pendulum_constant,
                )? {
                    eprintln!("wrote {}", path.display());
                }
            }
            if let Some(path) = &json {
                write(path, &format!("{line}\n"))?;
                eprintln!("wrote {}", path.display());
            }
            println!("{line}");
            Ok(())
        }
        Cmd::Survey {
            robot,
            commands,
            seeds,
            duration,
            open_loop,
            threads,
            json,
            overrides,
            faults,
            quiet,
        } => {
            let provenance = Provenance::of(&robot.join("config.toml"), &overrides.files);
            let robot = load_robot(&robot, &overrides, &faults)?;
            let commands = parse_commands(&commands).map_err(SimError::Scenario)?;
            let seeds = parse_seeds(&seeds).map_err(SimError::Scenario)?;
            let pool = thread_pool(threads)?;
            let wall = std::time::Instant::now();
            let result = survey(
                &robot, &commands, &seeds, duration, !open_loop, &pool, !quiet,
            )?;
            let wall = wall.elapsed().as_secs_f64();
            print!("{}", table(&result));
            let simulated: f64 = result
                .runs
                .iter()
                .map(|r| r.fell_at_s.unwrap_or(duration))
                .sum();
            println!(
                "\n{} runs, {:.0} s simulated in {:.1} s wall on {} threads",
                result.runs.len(),
                simulated,
                wall,
                pool.current_num_threads()
            );
            if let Some(path) = &json {
                let output = SurveyOutput {
                    survey: &result,
                    parameters: &provenance,
                };
                write(path, &format!("{}\n", encode(&output)?))?;
                eprintln!("wrote {}", path.display());
            }
            Ok(())
        }
        Cmd::Push {
            robot,
            command,
            direction,
            impulse,
            duration,
            at,
            phase,
            after,
            observe,
            open_loop,
            seed,
            json,
            csv,
            plot,
            video,
            video_from,
            overrides,
            faults,
        } => {
            let robot_dir = robot;
            let robot = load_robot(&robot_dir, &overrides, &faults)?;
            if !(video_from.is_finite() && video_from >= 0.0) {
                return Err(SimError::Scenario(format!(
                    "--video-from must be a time ≥ 0 s, not {video_from}"
                )));
            }
            let trigger = match (at, phase) {
                (Some(t), _) => Trigger::At(t),
                (None, Some(phase)) => Trigger::Phase { phase, after },
                (None, None) => {
                    return Err(SimError::Scenario("give --at S or --phase RAD".into()));
                }
            };
            let push = Push {
                direction_deg: direction,
                impulse,
                duration,
                trigger,
                observe,
            };
            let (outcome, result) = push_with_video(
                &robot,
                command,
                !open_loop,
                &push,
                seed,
                video.as_deref().map(|path| (path, video_from)),
            )?;
            let line = encode(&PushOutput {
                robot: &robot.name,
                command,
                outcome: &outcome,
                faults: &robot.faults,
                fault_report: &result.summary.fault_report,
            })?;
            if let Some(path) = &csv {
                create_parent_dir(path)?;
                write_csv(path, &result.log)?;
                eprintln!("wrote {}", path.display());
            }
            if let Some(dir) = &plot {
                let title = format!(
                    "{}, push {:.2} N·s at {:.0}°, {}, seed {}",
                    robot.name,
                    impulse,
                    direction,
                    if open_loop {
                        "open loop"
                    } else {
                        "closed loop"
                    },
                    seed
                );
                for path in write_walk_plots(
                    dir,
                    &result.log,
                    &title,
                    robot.config.footstep.pendulum_constant,
                )? {
                    eprintln!("wrote {}", path.display());
                }
                if let Some(applied) = &outcome.applied {
                    let path = dir.join("push_traces.svg");
                    write_push_traces(&path, &result.log, &title, applied)?;
                    eprintln!("wrote {}", path.display());
                }
            }
            if let Some(path) = &json {
                write(path, &format!("{line}\n"))?;
                eprintln!("wrote {}", path.display());
            }
            println!("{line}");
            Ok(())
        }
        Cmd::Sweep {
            robot,
            command,
            phases,
            duration,
            resolution,
            coarse_resolution,
            max_impulse,
            after,
            observe,
            survival,
            seed,
            threads,
            json,
            details,
            plot,
            overrides,
            faults,
            quiet,
        } => {
            let robot_dir = robot;
            let robot = load_robot(&robot_dir, &overrides, &faults)?;
            let settings = SweepSettings {
                command,
                phases,
                duration,
                resolution,
                coarse_resolution: coarse_resolution
                    .unwrap_or_else(|| resolution * libm::ceil(1.0 / resolution).max(1.0)),
                max_impulse,
                after,
                observe,
                threshold: survival,
                seed,
            };
            let pool = thread_pool(threads)?;
            let wall = std::time::Instant::now();
            let result = sweep(&robot, &settings, &pool, !quiet)?;
            let wall = wall.elapsed().as_secs_f64();
            let provenance = Provenance::of(&robot_dir.join("config.toml"), &overrides.files);
            let summary = sweep_summary(&robot.name, &result, &provenance);
            let line = serde_json::to_string_pretty(&summary)
                .map_err(|e| SimError::Scenario(format!("cannot encode the result: {e}")))?;
            println!("{line}");
            println!(
                "{} runs (undisturbed included) in {:.1} s wall on {} threads",
                result.runs,
                wall,
                pool.current_num_threads()
            );
            if let Some(path) = &json {
                write(path, &format!("{line}\n"))?;
                eprintln!("wrote {}", path.display());
            }
            if let Some(path) = &details {
                write(path, &format!("{}\n", encode(&result)?))?;
                eprintln!("wrote {}", path.display());
            }
            if let Some(dir) = &plot {
                let path = dir.join("survival.svg");
                write_survival_plot(&path, &result, &robot.name)?;
                eprintln!("wrote {}", path.display());
            }
            Ok(())
        }
        Cmd::PushStats {
            robot,
            command,
            pushes,
            impulse_range,
            duration,
            after,
            observe,
            seed,
            threads,
            json,
            plot,
            overrides,
            faults,
            quiet,
        } => {
            let robot = load_robot(&robot, &overrides, &faults)?;
            let settings = StatsSettings {
                command,
                pushes,
                impulse_range,
                duration,
                after,
                observe,
                seed,
            };
            let pool = thread_pool(threads)?;
            let wall = std::time::Instant::now();
            let result = push_stats(&robot, &settings, &pool, !quiet)?;
            let wall = wall.elapsed().as_secs_f64();
            for (name, c) in [
                ("open loop", &result.open_loop),
                ("capture steps", &result.capture_step),
            ] {
                println!(
                    "{name}: {} falls in {} pushes ({} of them also fell undisturbed); {} recovered",
                    c.falls, c.applied, c.falls_also_undisturbed, c.recovered
                );
            }
            println!(
                "{} pushes × 2 modes × (pushed, undisturbed) in {:.1} s wall on {} threads",
                result.entries.len(),
                wall,
                pool.current_num_threads()
            );
            if let Some(path) = &json {
                write(path, &format!("{}\n", encode(&result)?))?;
                eprintln!("wrote {}", path.display());
            }
            if let Some(dir) = &plot {
                let path = dir.join("stability_map.svg");
                write_stability_map(&path, &result, &robot.name)?;
                eprintln!("wrote {}", path.display());
            }
            Ok(())
        }
        Cmd::Tune {
            robot,
            params,
            commands,
            seeds,
            duration,
            closed_loop,
            generations,
            population,
            sigma,
            velocity_weight,
            step_weight,
            seed,
            threads,
            out,
            json,
            overrides,
            push_impulse,
            push_phases,
            push_weight,
            push_after,
            quiet,
            faults,
        } => {
            let robot = load_robot(&robot, &overrides, &faults)?;
            let params = if params.is_empty() {
                DEFAULT_PARAMETERS
                    .iter()
                    .map(|s| (*s).to_string())
                    .collect()
            } else {
                params
            };
            let parameters =
                parse_parameters(&robot.config, &params).map_err(SimError::Scenario)?;
            if !(sigma.is_finite() && sigma > 0.0) {
                return Err(SimError::Scenario(format!(
                    "--sigma must be positive, not {sigma}"
                )));
            }
            for (flag, w) in [
                ("--velocity-weight", velocity_weight),
                ("--step-weight", step_weight),
            ] {
                if !(w.is_finite() && w >= 0.0) {
                    return Err(SimError::Scenario(format!(
                        "{flag} must be non-negative, not {w}"
                    )));
                }
            }
            if generations == 0 {
                return Err(SimError::Scenario(
                    "--generations must be at least 1".into(),
                ));
            }
            if population.is_some_and(|p| p < 2) {
                return Err(SimError::Scenario("--population must be at least 2".into()));
            }
            let settings = TuneSettings {
                parameters,
                commands: parse_commands(&commands).map_err(SimError::Scenario)?,
                seeds: parse_seeds(&seeds).map_err(SimError::Scenario)?,
                duration,
                closed_loop,
                generations,
                population,
                sigma,
                velocity_weight,
                step_weight,
                seed,
                pushes: push_impulse.map(|impulses| PushScoring {
                    impulses,
                    phases: push_phases,
                    weight: push_weight,
                    after: push_after,
                }),
            };
            let pool = thread_pool(threads)?;
            let result = tune(&robot, &settings, &pool, !quiet)?;
            // Quoted for a POSIX shell where needed (`--commands '0,0,0;0.3,0,0'`).
            let args: Vec<String> = std::env::args()
                .skip(1)
                .map(|a| {
                    if a.chars().any(|c| " ;|&()<>*?$'\"\\".contains(c)) {
                        format!("'{}'", a.replace('\'', "'\\''"))
                    } else {
                        a
                    }
                })
                .collect();
            let command_line = format!("capture-step-sim {}", args.join(" "));
            write(&out, &best_config_toml(&result, &command_line))?;
            eprintln!("wrote {}", out.display());
            let line = encode(&result)?;
            if let Some(path) = &json {
                write(path, &format!("{line}\n"))?;
                eprintln!("wrote {}", path.display());
            }
            println!(
                "best score {:.4} ({} of {} runs survived) vs the robot's own {:.4} ({} of {}); {} rollouts",
                result.best.score,
                result.best.survived,
                result.best.runs,
                result.baseline.score,
                result.baseline.survived,
                result.baseline.runs,
                result.evaluations * (result.best.runs as u64)
            );
            if settings.pushes.is_some() {
                println!(
                    "pushes survived: best {} of {} vs the robot's own {} of {}",
                    result.best.pushes_survived,
                    result.best.pushes,
                    result.baseline.pushes_survived,
                    result.baseline.pushes
                );
            }
            for (p, v) in result.settings.parameters.iter().zip(&result.best.values) {
                println!("  {} = {} (was {})", p.name, *v as f32, p.start as f32);
            }
            Ok(())
        }
    }
}

/// A video writer for `path` (its folder created), 25 frames/s.
#[cfg(feature = "video")]
fn open_video(
    robot: &Robot,
    path: &std::path::Path,
) -> Result<capture_step_sim::video::VideoWriter, SimError> {
    create_parent_dir(path)?;
    capture_step_sim::video::VideoWriter::new(&robot.model, path, 25)
}

#[cfg(feature = "video")]
fn run_with_video(
    robot: &Robot,
    scenario: &Scenario,
    schedule: Option<&Schedule>,
    seed: u64,
    video: Option<&std::path::Path>,
) -> Result<capture_step_sim::WalkResult, SimError> {
    let Some(path) = video else {
        return run_schedule(robot, scenario, schedule, seed, |_, _| Ok(()));
    };
    create_parent_dir(path)?;
    let mut writer = open_video(robot, path)?;
    let result = run_schedule(robot, scenario, schedule, seed, |data, time| {
        writer.frame(data, time)
    })?;
    let frames = writer.finish()?;
    eprintln!("wrote {} ({frames} frames)", path.display());
    Ok(result)
}

/// A push run, with a video into `video.0` from simulated time `video.1` s.
#[cfg(feature = "video")]
fn push_with_video(
    robot: &Robot,
    command: [f32; 3],
    closed_loop: bool,
    push: &Push,
    seed: u64,
    video: Option<(&std::path::Path, f64)>,
) -> Result<(PushOutcome, capture_step_sim::WalkResult), SimError> {
    let Some((path, from)) = video else {
        return push_run(robot, command, closed_loop, push, seed);
    };
    create_parent_dir(path)?;
    let mut writer = open_video(robot, path)?.starting_at(from);
    let result = capture_step_sim::push::push_run_with(
        robot,
        command,
        closed_loop,
        push,
        seed,
        |data, time| writer.frame(data, time),
    )?;
    let frames = writer.finish()?;
    eprintln!("wrote {} ({frames} frames)", path.display());
    Ok(result)
}

#[cfg(not(feature = "video"))]
fn push_with_video(
    robot: &Robot,
    command: [f32; 3],
    closed_loop: bool,
    push: &Push,
    seed: u64,
    video: Option<(&std::path::Path, f64)>,
) -> Result<(PushOutcome, capture_step_sim::WalkResult), SimError> {
    if video.is_some() {
        return Err(video_not_built());
    }
    push_run(robot, command, closed_loop, push, seed)
}

/// The error of `--video` in a build without the `video` feature.
#[cfg(not(feature = "video"))]
fn video_not_built() -> SimError {
    SimError::Scenario("--video needs a build with `--features video` (and ffmpeg)".into())
}

#[cfg(not(feature = "video"))]
fn run_with_video(
    robot: &Robot,
    scenario: &Scenario,
    schedule: Option<&Schedule>,
    seed: u64,
    video: Option<&std::path::Path>,
) -> Result<capture_step_sim::WalkResult, SimError> {
    if video.is_some() {
        return Err(video_not_built());
    }
    run_schedule(robot, scenario, schedule, seed, |_, _| Ok(()))
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
