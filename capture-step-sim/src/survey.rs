//! Independent rollouts on all cores: seeds × commands, each one [`run_robot`] run.
//!
//! Every run depends only on its robot, scenario and seed, and the results are
//! collected in job order, so a survey gives the same results on any number of threads
//! (tested: 1 thread against 2).

use crate::analysis::{
    ComStateError, FootstepError, StateError, ZmpRealisation, footstep_error, footsteps,
    state_error, zmp_realisation,
};
use crate::error::SimError;
use crate::robot::Robot;
use crate::sim::{Achieved, Scenario, run_robot};
use capture_step_core::Config;
use capture_step_core::footstep::reference;
use capture_step_core::types::Command;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

/// One rollout's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunResult {
    /// The command V̌.
    pub command: [f32; 3],
    /// The seed of the sensor noise.
    pub seed: u64,
    /// Capture steps on.
    pub closed_loop: bool,
    /// The robot fell.
    pub fell: bool,
    /// When, s.
    pub fell_at_s: Option<f64>,
    /// Achieved ground-truth velocities after the start-up.
    pub achieved: Achieved,
    /// Ground-truth support exchanges per second.
    pub step_frequency_hz: f64,
    /// Commanded vs realised footsteps.
    pub footstep_error: FootstepError,
    /// How well footstep control knew the CoM state (against ground truth).
    pub state_error: StateError,
    /// Footstep control's ZMP offset against the true centre of pressure.
    pub zmp_realisation: ZmpRealisation,
}

/// One command's aggregate over the seeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CommandSummary {
    /// The command V̌.
    pub command: [f32; 3],
    /// Capture steps on.
    pub closed_loop: bool,
    /// Runs.
    pub runs: usize,
    /// Runs that did not fall.
    pub survived: usize,
    /// Mean achieved velocity of the survivors (`null` if none survived).
    pub survivors_mean: Option<Achieved>,
    /// Mean step frequency of the survivors, Hz.
    pub survivors_step_frequency_hz: Option<f64>,
    /// The reference gait's velocity for this command (m/s; yaw not modelled: 0), see
    /// [`reference_velocity`].
    pub reference_velocity: [f64; 2],
    /// Fall times of the others, s, ascending.
    pub fall_times_s: Vec<f64>,
    /// Mean commanded-vs-realised footstep distance over all steps of all runs, m.
    pub mean_footstep_error_m: f64,
    /// Steps in that mean.
    pub footstep_steps: usize,
    /// Root mean square error of the latency-compensated state tx on which balance
    /// control acts (telemetry `com_predicted` against the truth when the tick's targets
    /// act), over every compared tick of every run: x (m), ẋ (m/s), y (m), ẏ (m/s).
    pub predicted_state_rms: [f64; 4],
    /// The same for state estimation's measurement rx against the truth of its instant.
    pub measured_state_rms: [f64; 4],
    /// The same for rx taken as the state when the targets act (uncompensated).
    pub uncompensated_state_rms: [f64; 4],
}

/// A whole survey.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Survey {
    /// The robot's name.
    pub robot: String,
    /// Simulated time per run, s.
    pub duration_s: f64,
    /// Seeds, in order.
    pub seeds: Vec<u64>,
    /// Per command.
    pub summary: Vec<CommandSummary>,
    /// Every run, commands outer, seeds inner.
    pub runs: Vec<RunResult>,
    /// The injected faults every run had (the default: none).
    pub faults: crate::faults::FaultConfig,
}

/// The mean ground-truth velocity the controller's reference gait implies for
/// `command` (m/s, forward and leftward): the CoM travels 2ξ_x = 2σV̌_x per step
/// (Eq. 22), and sideways 2(ω − δ)V̌_y per cycle of a leading and a trailing step
/// (Eq. 21, the open loop A = V̌), over the nominal step durations Ť (Eq. 23).
pub fn reference_velocity(config: &Config, command: [f32; 3]) -> [f64; 2] {
    let shape = config.footstep.shape();
    let cmd = Command::new(command[0], command[1], command[2]);
    // Ť is the same on either foot (τ of the leading plus τ of the trailing side).
    let cycle = 2.0 * f64::from(reference::nominal_step_duration(&shape, &cmd));
    if !(cycle.is_finite() && cycle > 0.0) {
        return [0.0; 2];
    }
    let xi_x = f64::from(reference::sagittal_support_exchange_location(
        &shape, command[0],
    ));
    let lateral = f64::from(shape.max_lateral_exchange - shape.min_lateral_exchange);
    [
        4.0 * xi_x / cycle,
        2.0 * lateral * f64::from(command[1]) / cycle,
    ]
}

/// The reference gait's step frequency for `command`: two steps per nominal cycle
/// Ť_left + Ť_right (Eq. 23), Hz (0 if the reference is degenerate).
pub fn reference_step_frequency(config: &Config, command: [f32; 3]) -> f64 {
    let shape = config.footstep.shape();
    let cmd = Command::new(command[0], command[1], command[2]);
    let cycle = 2.0 * f64::from(reference::nominal_step_duration(&shape, &cmd));
    if cycle.is_finite() && cycle > 0.0 {
        2.0 / cycle
    } else {
        0.0
    }
}

/// A progress bar of `n` steps on stderr, hidden when stderr is not a terminal or
/// `visible` is false.
pub fn progress_bar(n: u64, visible: bool, message: &str) -> ProgressBar {
    let bar = if visible {
        ProgressBar::with_draw_target(Some(n), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    if let Ok(style) =
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed_precise} (eta {eta})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(message.to_string());
    bar
}

/// A rayon pool of `threads` threads (0: one per core).
pub fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, SimError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SimError::Scenario(format!("cannot start {threads} threads: {e}")))
}

/// Runs one scenario and condenses it into a [`RunResult`].
pub fn rollout(robot: &Robot, scenario: &Scenario, seed: u64) -> Result<RunResult, SimError> {
    let result = run_robot(robot, scenario, seed, |_, _| Ok(()))?;
    let steps = footsteps(&result.log, &robot.config.footstep);
    Ok(RunResult {
        command: scenario.command,
        seed,
        closed_loop: scenario.closed_loop,
        fell: result.summary.fell,
        fell_at_s: result.summary.fell_at_s,
        achieved: result.summary.achieved,
        step_frequency_hz: result.summary.step_frequency_hz,
        footstep_error: footstep_error(&steps),
        state_error: state_error(
            &result.log,
            robot.sensors.observation_delay,
            robot.sensors.actuation_delay,
        ),
        zmp_realisation: zmp_realisation(&result.log),
    })
}

/// Runs every command × seed for `duration` s on `pool`, with a progress bar.
pub fn survey(
    robot: &Robot,
    commands: &[[f32; 3]],
    seeds: &[u64],
    duration: f64,
    closed_loop: bool,
    pool: &rayon::ThreadPool,
    show_progress: bool,
) -> Result<Survey, SimError> {
    let jobs: Vec<([f32; 3], u64)> = commands
        .iter()
        .flat_map(|c| seeds.iter().map(move |s| (*c, *s)))
        .collect();
    let bar = progress_bar(jobs.len() as u64, show_progress, "survey");
    let runs: Result<Vec<RunResult>, SimError> = pool.install(|| {
        jobs.par_iter()
            .map(|(command, seed)| {
                let mut scenario = Scenario::walk(*command, duration);
                scenario.closed_loop = closed_loop;
                let r = rollout(robot, &scenario, *seed);
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    let runs = runs?;
    let summary = commands
        .iter()
        .map(|c| summarise(robot, *c, closed_loop, &runs))
        .collect();
    Ok(Survey {
        robot: robot.name.clone(),
        duration_s: duration,
        seeds: seeds.to_vec(),
        summary,
        runs,
        faults: robot.faults.clone(),
    })
}

fn summarise(
    robot: &Robot,
    command: [f32; 3],
    closed_loop: bool,
    runs: &[RunResult],
) -> CommandSummary {
    let mine: Vec<&RunResult> = runs.iter().filter(|r| r.command == command).collect();
    let alive: Vec<&&RunResult> = mine.iter().filter(|r| !r.fell).collect();
    let n = alive.len() as f64;
    let survivors_mean = (!alive.is_empty()).then(|| Achieved {
        vx: alive.iter().map(|r| r.achieved.vx).sum::<f64>() / n,
        vy: alive.iter().map(|r| r.achieved.vy).sum::<f64>() / n,
        vyaw: alive.iter().map(|r| r.achieved.vyaw).sum::<f64>() / n,
    });
    let survivors_step_frequency_hz =
        (!alive.is_empty()).then(|| alive.iter().map(|r| r.step_frequency_hz).sum::<f64>() / n);
    let mut fall_times_s: Vec<f64> = mine.iter().filter_map(|r| r.fell_at_s).collect();
    fall_times_s.sort_by(f64::total_cmp);
    let footstep_steps: usize = mine.iter().map(|r| r.footstep_error.steps).sum();
    let weighted: f64 = mine
        .iter()
        .map(|r| r.footstep_error.mean_m * r.footstep_error.steps as f64)
        .sum();
    // The rms over every compared tick of every run.
    let pooled = |pick: fn(&StateError) -> &ComStateError| {
        let samples: usize = mine.iter().map(|r| r.state_error.samples).sum();
        let mut out = [0.0; 4];
        if samples > 0 {
            for r in &mine {
                for (slot, e) in out.iter_mut().zip(pick(&r.state_error).rms()) {
                    *slot += r.state_error.samples as f64 * e * e;
                }
            }
            for slot in &mut out {
                *slot = libm::sqrt(*slot / samples as f64);
            }
        }
        out
    };
    CommandSummary {
        predicted_state_rms: pooled(|s| &s.predicted),
        measured_state_rms: pooled(|s| &s.measured),
        uncompensated_state_rms: pooled(|s| &s.measured_uncompensated),
        command,
        closed_loop,
        runs: mine.len(),
        survived: alive.len(),
        survivors_mean,
        survivors_step_frequency_hz,
        reference_velocity: reference_velocity(&robot.config, command),
        fall_times_s,
        mean_footstep_error_m: if footstep_steps > 0 {
            weighted / footstep_steps as f64
        } else {
            0.0
        },
        footstep_steps,
    }
}

/// The survey's summary as a Markdown table.
pub fn table(survey: &Survey) -> String {
    let mut s = format!(
        "{} · {} s per run · seeds {:?}\n\n| command | loop | survived | survivors' vx, vy, vyaw | reference vx, vy | steps/s | footstep error (m, steps) | fall times (s) | state error rms, rx / rx late / tx: x, y (mm); ẋ, ẏ (m/s) |\n|---|---|---|---|---|---|---|---|---|\n",
        survey.robot, survey.duration_s, survey.seeds
    );
    for c in &survey.summary {
        let v = c.survivors_mean.map_or("–".to_string(), |a| {
            format!("{:.3}, {:.3}, {:.3}", a.vx, a.vy, a.vyaw)
        });
        let f = c
            .survivors_step_frequency_hz
            .map_or("–".to_string(), |f| format!("{f:.2}"));
        let falls: Vec<String> = c.fall_times_s.iter().map(|t| format!("{t:.1}")).collect();
        s.push_str(&format!(
            "| {}, {}, {} | {} | {} of {} | {} | {:.3}, {:.3} | {} | {:.3} ({}) | {} | {} |\n",
            c.command[0],
            c.command[1],
            c.command[2],
            if c.closed_loop { "closed" } else { "open" },
            c.survived,
            c.runs,
            v,
            c.reference_velocity[0],
            c.reference_velocity[1],
            f,
            c.mean_footstep_error_m,
            c.footstep_steps,
            if falls.is_empty() {
                "–".to_string()
            } else {
                falls.join(" ")
            },
            state_cell(
                &c.measured_state_rms,
                &c.uncompensated_state_rms,
                &c.predicted_state_rms
            ),
        ));
    }
    s
}

/// "rx / rx late / tx", each "x, y; ẋ, ẏ" with positions in mm, velocities in m/s:
/// the measurement against the truth of its instant, the measurement against the truth
/// when the targets act, and the latency-compensated state against that truth.
fn state_cell(measured: &[f64; 4], late: &[f64; 4], predicted: &[f64; 4]) -> String {
    let one = |e: &[f64; 4]| {
        format!(
            "{:.1}, {:.1}; {:.3}, {:.3}",
            1e3 * e[0],
            1e3 * e[2],
            e[1],
            e[3]
        )
    };
    format!("{} / {} / {}", one(measured), one(late), one(predicted))
}

/// Parses seeds: `A..B` (inclusive), or a comma-separated list, or a mix
/// (`1..5,9`).
pub fn parse_seeds(text: &str) -> Result<Vec<u64>, String> {
    let mut out = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let num = |s: &str| {
            s.trim().parse::<u64>().map_err(|e| {
                format!(
                    "seeds: `{}` is not a seed (a whole number ≥ 0): {e}",
                    s.trim()
                )
            })
        };
        if let Some((a, b)) = part.split_once("..") {
            let (a, b) = (num(a)?, num(b.trim_start_matches('='))?);
            if b < a {
                return Err(format!("seeds: the range `{part}` is empty"));
            }
            if b - a >= 100_000 {
                return Err(format!(
                    "seeds: the range `{part}` has more than 100000 seeds"
                ));
            }
            out.extend(a..=b);
        } else {
            out.push(num(part)?);
        }
    }
    if out.is_empty() {
        return Err(format!("seeds: no seed in `{text}`"));
    }
    Ok(out)
}

/// Parses commands `VX,VY,VYAW;VX,VY,VYAW;…`, each component in [−1, 1].
pub fn parse_commands(text: &str) -> Result<Vec<[f32; 3]>, String> {
    let mut out = Vec::new();
    for (i, part) in text.split(';').map(str::trim).enumerate() {
        if part.is_empty() {
            continue;
        }
        let parts: Vec<&str> = part.split(',').map(str::trim).collect();
        let [x, y, yaw] = parts.as_slice() else {
            return Err(format!(
                "commands: entry {} `{part}`: expected VX,VY,VYAW (three numbers)",
                i + 1
            ));
        };
        let mut c = [0.0f32; 3];
        for ((slot, s), name) in c.iter_mut().zip([x, y, yaw]).zip(["vx", "vy", "vyaw"]) {
            let v: f32 = s.parse().map_err(|e| {
                format!(
                    "commands: entry {} `{part}`, {name}: `{s}` is not a number: {e}",
                    i + 1
                )
            })?;
            if !(v.is_finite() && (-1.0..=1.0).contains(&v)) {
                return Err(format!(
                    "commands: entry {} `{part}`, {name} = {v}: must lie within [-1, 1]",
                    i + 1
                ));
            }
            *slot = v;
        }
        out.push(c);
    }
    if out.is_empty() {
        return Err(format!("commands: no command in `{text}`"));
    }
    Ok(out)
}
