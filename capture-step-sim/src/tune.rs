//! `tune`: search gait (CPG) parameters with CMA-ES (`cmaes` crate) against falls and
//! velocity error, over a few seeds and commands, reproducibly from a seed.
//!
//! The parameters are any numeric fields of the controller [`Config`], named by their
//! TOML path (`motion.halt_pose.foot_pitch`); the default set is
//! [`DEFAULT_PARAMETERS`], the motion generator's halt pose and swing shape. CMA-ES
//! works in normalised coordinates: parameter i is `start_i + z_i·scale_i`, with the
//! robot's configured value as `start_i` and `scale_i = max(0.2·|start_i|, 0.01)` unless
//! given (`name:scale`). A parameter may be bounded (`name:scale:min:max`, the scale
//! may be left empty: `name::min:max`): a candidate outside the box is evaluated at its
//! projection into it (each value clamped) and its score raised by
//! [`BOUND_PENALTY`] × Σ ((value − clamped)/scale)², so the search is pulled back inside
//! and every value it reports lies within the bounds. CMA-ES (`cmaes` 0.2) has no box
//! constraints of its own; projection plus a quadratic penalty is the usual repair.
//! A candidate the core's validation rejects scores [`INVALID_SCORE`].
//!
//! **Score** (lower is better), the mean over the seeds × commands of
//! `(1 − t_survived / D) + w_v·‖v − v_ref‖ + w_f·|f − f_ref| / f_ref`: the fraction of
//! the run lost to a fall; `w_v` (default 5 s/m) times the planar distance (m/s)
//! between the achieved ground-truth velocity and the reference gait's
//! ([`crate::survey::reference_velocity`]); `w_f` (default 1) times the relative error
//! of the ground-truth step frequency against the reference's (2 steps per nominal
//! cycle) — without it a gait that shuffles without lifting its feet "survives"
//! (found by the first tuning run). Turning is not in the score (the reference has no
//! yaw speed model).
//!
//! **Pushes** (`--push-impulse`, optional; [`PushScoring`]): every seed × command is
//! also pushed, one run per push, in the four directions of a sweep
//! ([`crate::push::DIRECTIONS`]) at N evenly spread gait phases (the sweep's phases,
//! −π + 2πk/N), at each of the given impulses, and the score adds `w_p` (default 1) times the
//! fraction of those runs that fell (before or within the observation window after
//! the push, or never reached the trigger). The walk to each phase's trigger is
//! simulated once and continued per impulse and direction ([`crate::push::PausedPush`]).
//! This is what tunes the controller *for* push recovery; it is a search, not the
//! paper's fit, and what it returns is reported as tuned.
//!
//! Reproducibility: CMA-ES samples serially from `cmaes`' seeded generator; the
//! rollouts of a generation run in parallel (rayon) and each depends only on its
//! candidate and seed, so a seed gives the same result on any number of threads.

use crate::error::SimError;
use crate::pulse::{Push, Trigger};
use crate::push::{DIRECTIONS, PausedPush};
use crate::robot::Robot;
use crate::sim::Scenario;
use crate::survey::{progress_bar, reference_step_frequency, reference_velocity, rollout};
use capture_step_core::{Config, Controller};
use cmaes::{CMAESOptions, DVector};
use serde::Serialize;
use std::sync::atomic::{AtomicU64, Ordering};

/// The default parameter set: the halt pose the gait swings about and the swing's
/// shape (all in `[motion]`).
pub const DEFAULT_PARAMETERS: [&str; 6] = [
    "motion.halt_pose.foot_pitch",
    "motion.halt_pose.leg_pitch",
    "motion.halt_pose.leg_roll_outward",
    "motion.swing_lift_height",
    "motion.sagittal_swing_gain",
    "motion.lateral_pushout_gain",
];

/// The score of a candidate the core's validation rejects.
pub const INVALID_SCORE: f64 = 10.0;

/// Score added per squared scale unit that a candidate lies outside a parameter's
/// bounds (see the module docs).
pub const BOUND_PENALTY: f64 = 1.0;

/// One tuned parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameter {
    /// TOML path in the controller configuration.
    pub name: String,
    /// Its value in the robot's configuration.
    pub start: f64,
    /// One unit of the normalised search coordinate.
    pub scale: f64,
    /// The values the search may report, `[min, max]` (none: unbounded).
    pub bounds: Option<[f64; 2]>,
}

impl Parameter {
    /// The value at normalised coordinate `z`, projected into the bounds, and the
    /// distance (in scale units) the projection moved it.
    pub fn value_at(&self, z: f64) -> (f64, f64) {
        let raw = self.start + z * self.scale;
        match self.bounds {
            Some([lo, hi]) => {
                let clamped = raw.clamp(lo, hi);
                (clamped, (raw - clamped).abs() / self.scale)
            }
            None => (raw, 0.0),
        }
    }
}

/// What to tune and how.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TuneSettings {
    /// The parameters.
    pub parameters: Vec<Parameter>,
    /// Commands to score on.
    pub commands: Vec<[f32; 3]>,
    /// Seeds to score on.
    pub seeds: Vec<u64>,
    /// Simulated time per rollout, s.
    pub duration: f64,
    /// Capture steps on (`false`: the open-loop gait, the paper's first stage).
    pub closed_loop: bool,
    /// CMA-ES generations.
    pub generations: usize,
    /// CMA-ES population (`None`: its default, 4 + ⌊3 ln n⌋).
    pub population: Option<usize>,
    /// Initial step size in normalised coordinates.
    pub sigma: f64,
    /// Weight of the velocity error, s/m.
    pub velocity_weight: f64,
    /// Weight of the relative step-frequency error.
    pub step_weight: f64,
    /// CMA-ES seed.
    pub seed: u64,
    /// Pushes every candidate is also scored on (`None`: undisturbed walking only).
    pub pushes: Option<PushScoring>,
}

/// The pushes of a tuning score (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PushScoring {
    /// The impulses, N·s: every direction × phase is pushed at each (a pulse of 0.1 s,
    /// observed 5 s: [`Push::new`]).
    pub impulses: Vec<f64>,
    /// Evenly spread gait phases per direction.
    pub phases: usize,
    /// Weight of the fraction of pushed runs that fell.
    pub weight: f64,
    /// Pushes only after this time, s (as a sweep's `--after`).
    pub after: f64,
}

impl PushScoring {
    /// Checks the values a command line gives; the error names the flag.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::Scenario(m));
        if self.impulses.is_empty() || self.impulses.len() > 100 {
            return bad(format!(
                "--push-impulse: {} impulses, must be 1 to 100",
                self.impulses.len()
            ));
        }
        for impulse in &self.impulses {
            if !(impulse.is_finite() && *impulse > 0.0 && *impulse <= 1000.0) {
                return bad(format!(
                    "--push-impulse = {impulse}: must lie within (0, 1000] N·s"
                ));
            }
        }
        if !(1..=100).contains(&self.phases) {
            return bad(format!(
                "--push-phases = {}: must lie within [1, 100]",
                self.phases
            ));
        }
        if !(self.weight.is_finite() && (0.0..=1000.0).contains(&self.weight)) {
            return bad(format!(
                "--push-weight = {}: must lie within [0, 1000]",
                self.weight
            ));
        }
        self.push(0.0, self.impulses[0], 0).validate()
    }

    /// Pushed runs per seed × command.
    pub fn runs(&self) -> usize {
        self.impulses.len() * self.phases * DIRECTIONS.len()
    }

    /// The push pointing `direction_deg` at `impulse` N·s at phase `k` of
    /// [`Self::phases`].
    pub fn push(&self, direction_deg: f64, impulse: f64, k: usize) -> Push {
        Push::new(
            direction_deg,
            impulse,
            Trigger::Phase {
                phase: crate::push::phase_of(k, self.phases),
                after: self.after,
            },
        )
    }
}

/// A scored candidate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// Parameter values, in the order of [`TuneSettings::parameters`].
    pub values: Vec<f64>,
    /// Its score.
    pub score: f64,
    /// Runs (of seeds × commands) that did not fall.
    pub survived: usize,
    /// Runs.
    pub runs: usize,
    /// Pushed runs that did not fall (0 without [`TuneSettings::pushes`]).
    pub pushes_survived: usize,
    /// Pushed runs.
    pub pushes: usize,
}

/// One generation's best.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Generation {
    /// Generation number, from 1.
    pub generation: usize,
    /// The best score so far.
    pub best_score: f64,
}

/// The outcome.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TuneResult {
    /// The robot's name.
    pub robot: String,
    /// The faults every rollout ran with (default: none).
    pub faults: crate::faults::FaultConfig,
    /// The settings.
    pub settings: TuneSettings,
    /// The robot's configured values, scored the same way.
    pub baseline: Candidate,
    /// The best candidate found (the baseline if nothing beat it).
    pub best: Candidate,
    /// Best score per generation.
    pub history: Vec<Generation>,
    /// Rollouts run.
    pub evaluations: u64,
    /// Why CMA-ES stopped.
    pub termination: Vec<String>,
}

/// A TOML path's numeric value in `config`, if there is one.
pub fn get_parameter(config: &Config, name: &str) -> Option<f64> {
    let table = toml::Table::try_from(config).ok()?;
    let mut value = toml::Value::Table(table);
    for key in name.split('.') {
        value = value.as_table()?.get(key)?.clone();
    }
    value
        .as_float()
        .or_else(|| value.as_integer().map(|i| i as f64))
}

/// `config` with the TOML paths `names` set to `values`, validated by the core.
/// Errors name the parameter.
pub fn with_parameters(
    config: &Config,
    names: &[String],
    values: &[f64],
) -> Result<Config, String> {
    let mut table = toml::Table::try_from(config).map_err(|e| e.to_string())?;
    for (name, v) in names.iter().zip(values) {
        let mut slot = &mut table;
        let keys: Vec<&str> = name.split('.').collect();
        let Some((last, path)) = keys.split_last() else {
            return Err(format!("`{name}`: empty parameter name"));
        };
        for key in path {
            slot = slot
                .get_mut(*key)
                .and_then(toml::Value::as_table_mut)
                .ok_or_else(|| {
                    format!("`{name}`: no table `{key}` in the controller configuration")
                })?;
        }
        match slot.get_mut(*last) {
            Some(toml::Value::Float(f)) => *f = *v,
            Some(_) => return Err(format!("`{name}`: not a numeric parameter")),
            None => {
                return Err(format!(
                    "`{name}`: no such parameter in the controller configuration"
                ));
            }
        }
    }
    let new: Config = toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| e.to_string())?;
    Controller::new(&new).map_err(|e| format!("`{}` = {}: {}", e.parameter, e.value, e.reason))?;
    Ok(new)
}

/// Parses `name[:scale[:min:max]]` entries against `config` (the start is the
/// configured value; an empty scale is the default one).
pub fn parse_parameters(config: &Config, entries: &[String]) -> Result<Vec<Parameter>, String> {
    let number = |e: &str, what: &str, s: &str| -> Result<f64, String> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|err| format!("--param `{e}`: {what} `{s}` is not a number: {err}"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("--param `{e}`: {what} must be finite"))
        }
    };
    let mut out: Vec<Parameter> = Vec::new();
    for e in entries {
        let parts: Vec<&str> = e.split(':').collect();
        let (name, scale, bounds) = match parts.as_slice() {
            [n] => (n.trim(), None, None),
            [n, s] => (n.trim(), Some(*s), None),
            [n, s, lo, hi] => (
                n.trim(),
                Some(*s).filter(|s| !s.trim().is_empty()),
                Some([number(e, "min", lo)?, number(e, "max", hi)?]),
            ),
            _ => {
                return Err(format!(
                    "--param `{e}`: expected `name`, `name:scale` or `name:scale:min:max`"
                ));
            }
        };
        let scale = match scale {
            Some(s) => {
                let s = number(e, "scale", s)?;
                if s <= 0.0 {
                    return Err(format!("--param `{e}`: the scale must be positive"));
                }
                Some(s)
            }
            None => None,
        };
        let start = get_parameter(config, name).ok_or_else(|| {
            format!("--param `{name}`: not a numeric parameter of capture_step_core::Config")
        })?;
        if let Some([lo, hi]) = bounds {
            if lo >= hi {
                return Err(format!("--param `{e}`: min {lo} must be below max {hi}"));
            }
            if !(lo..=hi).contains(&start) {
                return Err(format!(
                    "--param `{e}`: the start value {start} (the robot's configuration) lies outside [{lo}, {hi}]"
                ));
            }
        }
        if out.iter().any(|p| p.name == name) {
            return Err(format!("--param `{name}`: given twice"));
        }
        out.push(Parameter {
            name: name.to_string(),
            start,
            scale: scale.unwrap_or((0.2 * start.abs()).max(0.01)),
            bounds,
        });
    }
    if out.is_empty() {
        return Err("--param: no parameter to tune".into());
    }
    Ok(out)
}

/// `robot` with the partial controller configurations in `paths` applied in order
/// ([`apply_overrides`] each), and the result checked against the robot's IMU, as when
/// the robot is loaded: the attitude source must match `sensors.imu` in `joints.toml`
/// (a mismatch would reject every IMU reading). Only the layered result counts, so one
/// layer may set what a later one changes back. The error names the last file that set
/// the source.
pub fn apply_override_files(
    robot: &Robot,
    paths: &[std::path::PathBuf],
) -> Result<Robot, SimError> {
    let mut out = robot.clone();
    let mut source_set_by = None;
    for path in paths {
        let before = out.config.estimation.attitude.source;
        out = apply_overrides(&out, path)?;
        if out.config.estimation.attitude.source != before {
            source_set_by = Some(path);
        }
    }
    if let Some(path) = source_set_by {
        out.sensors
            .check_against(&out.config)
            .map_err(|(field, message)| SimError::field(path, field, message))?;
    }
    Ok(out)
}

/// `robot` with the partial controller configuration in `path` (a file `tune` wrote,
/// or any `config.toml` fragment) applied on top of its own, then validated by the core
/// (`Controller::new`). Errors name the file and the field. Layers of files:
/// [`apply_override_files`], which also checks the result against the robot's IMU.
pub fn apply_overrides(robot: &Robot, path: &std::path::Path) -> Result<Robot, SimError> {
    let toml_error = |e: &dyn std::fmt::Display| SimError::Toml {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let user: toml::Table = text.parse().map_err(|e| toml_error(&e))?;
    let mut merged = toml::Table::try_from(robot.config).map_err(|e| toml_error(&e))?;
    crate::robot::merge(&mut merged, user, "", path)?;
    let config: Config = toml::Value::Table(merged)
        .try_into()
        .map_err(|e: toml::de::Error| toml_error(&e))?;
    Controller::new(&config).map_err(|e| crate::robot::config_error(path, &e))?;
    let mut out = robot.clone();
    out.config = config;
    Ok(out)
}

/// A CMA-ES point `z` (normalised coordinates) as parameter values, each projected into
/// its bounds, and the score penalty for lying outside them: [`BOUND_PENALTY`] ×
/// Σ ((value − projected)/scale)² ([`INVALID_SCORE`] for a non-finite point).
pub fn candidate_values(parameters: &[Parameter], z: &[f64]) -> (Vec<f64>, f64) {
    let mut outside = 0.0;
    let values = parameters
        .iter()
        .zip(z)
        .map(|(p, zi)| {
            let (v, d) = p.value_at(*zi);
            outside += d * d;
            v
        })
        .collect();
    // A non-finite point (its values fail validation and score INVALID_SCORE) gets a
    // finite penalty, so the sum CMA-ES sees stays finite.
    let penalty = BOUND_PENALTY * outside;
    (
        values,
        if penalty.is_finite() {
            penalty
        } else {
            INVALID_SCORE
        },
    )
}

/// Scores parameter values on every seed × command (serially: the candidates of a
/// generation run in parallel).
pub fn score(robot: &Robot, settings: &TuneSettings, values: &[f64]) -> Candidate {
    let names: Vec<String> = settings.parameters.iter().map(|p| p.name.clone()).collect();
    let runs = settings.seeds.len() * settings.commands.len();
    let pushes = settings.pushes.as_ref().map_or(0, |p| p.runs() * runs);
    let invalid = Candidate {
        values: values.to_vec(),
        score: INVALID_SCORE,
        survived: 0,
        runs,
        pushes_survived: 0,
        pushes,
    };
    let Ok(config) = with_parameters(&robot.config, &names, values) else {
        return invalid;
    };
    let mut candidate = robot.clone();
    candidate.config = config;
    let (mut total, mut survived, mut pushes_survived) = (0.0, 0, 0);
    for command in &settings.commands {
        let reference = reference_velocity(&candidate.config, *command);
        let f_ref = reference_step_frequency(&candidate.config, *command);
        for seed in &settings.seeds {
            let mut scenario = Scenario::walk(*command, settings.duration);
            scenario.closed_loop = settings.closed_loop;
            let Ok(r) = rollout(&candidate, &scenario, *seed) else {
                return invalid;
            };
            let alive = r.fell_at_s.unwrap_or(settings.duration);
            let (ex, ey) = (r.achieved.vx - reference[0], r.achieved.vy - reference[1]);
            let step_error = if f_ref > 0.0 {
                (r.step_frequency_hz - f_ref).abs() / f_ref
            } else {
                0.0
            };
            total += (1.0 - alive / settings.duration).max(0.0)
                + settings.velocity_weight * libm::sqrt(ex * ex + ey * ey)
                + settings.step_weight * step_error;
            survived += usize::from(!r.fell);
            if let Some(p) = &settings.pushes {
                let Ok(n) = pushed_survivors(&candidate, p, *command, settings.closed_loop, *seed)
                else {
                    return invalid;
                };
                pushes_survived += n;
            }
        }
    }
    let mut score = total / runs.max(1) as f64;
    if let Some(p) = &settings.pushes {
        score += p.weight * (pushes - pushes_survived) as f64 / pushes.max(1) as f64;
    }
    Candidate {
        values: values.to_vec(),
        score: if score.is_finite() {
            score
        } else {
            INVALID_SCORE
        },
        survived,
        runs,
        pushes_survived,
        pushes,
    }
}

/// How many of the pushes of `scoring` (every impulse × direction × phase) `robot` survives
/// walking at `command`: a run that falls at any time, or whose trigger never comes,
/// counts as fallen.
pub fn pushed_survivors(
    robot: &Robot,
    scoring: &PushScoring,
    command: [f32; 3],
    closed_loop: bool,
    seed: u64,
) -> Result<usize, SimError> {
    let mut survivors = 0;
    for k in 0..scoring.phases {
        let paused = PausedPush::new(
            robot,
            command,
            closed_loop,
            &scoring.push(0.0, scoring.impulses[0], k),
            seed,
        )?;
        if !paused.triggered() {
            continue;
        }
        for impulse in &scoring.impulses {
            for (_, direction) in DIRECTIONS {
                let (outcome, _) = paused.finish(direction, *impulse)?;
                survivors += usize::from(!outcome.fell);
            }
        }
    }
    Ok(survivors)
}

/// Runs CMA-ES on `pool`.
pub fn tune(
    robot: &Robot,
    settings: &TuneSettings,
    pool: &rayon::ThreadPool,
    show_progress: bool,
) -> Result<TuneResult, SimError> {
    let walk = Scenario::walk([0.0; 3], settings.duration);
    if !(settings.duration.is_finite()
        && settings.duration >= walk.stand_time + walk.startup_time + 1.0
        && settings.duration <= 3600.0)
    {
        return Err(SimError::Scenario(format!(
            "tune: the rollout duration must lie within [{}, 3600] s (the velocity is averaged from {} s on), not {}",
            walk.stand_time + walk.startup_time + 1.0,
            walk.stand_time + walk.startup_time,
            settings.duration
        )));
    }
    if let Some(p) = &settings.pushes {
        p.validate()?;
    }
    if settings.seeds.is_empty() || settings.commands.is_empty() || settings.parameters.is_empty() {
        return Err(SimError::Scenario(
            "tune: needs at least one seed, one command and one parameter".into(),
        ));
    }
    let n = settings.parameters.len();
    let starts: Vec<f64> = settings.parameters.iter().map(|p| p.start).collect();
    let evaluations = AtomicU64::new(0);
    let population = settings
        .population
        .unwrap_or(4 + (3.0 * libm::log(n as f64)) as usize);
    let bar = progress_bar(
        (settings.generations * population + 1) as u64,
        show_progress,
        "tune (candidates)",
    );
    let baseline = pool.install(|| score(robot, settings, &starts));
    bar.inc(1);
    let objective = |z: &DVector<f64>| -> f64 {
        let (values, penalty) = candidate_values(&settings.parameters, z.as_slice());
        let c = score(robot, settings, &values);
        evaluations.fetch_add(1, Ordering::Relaxed);
        bar.inc(1);
        c.score + penalty
    };
    let mut options = CMAESOptions::new(vec![0.0; n], settings.sigma)
        .seed(settings.seed)
        .parallel_update(false)
        .max_generations(settings.generations);
    if let Some(p) = settings.population {
        options = options.population_size(p);
    }
    let mut cmaes = options
        .build(objective)
        .map_err(|e| SimError::Scenario(format!("CMA-ES options: {e:?}")))?;
    let mut history = Vec::new();
    let mut best_score = baseline.score;
    let termination = pool.install(|| {
        loop {
            let done = cmaes.next_parallel();
            if let Some(b) = cmaes.overall_best_individual() {
                best_score = best_score.min(b.value);
            }
            history.push(Generation {
                generation: cmaes.generation(),
                best_score,
            });
            if let Some(data) = done {
                break data;
            }
        }
    });
    bar.finish_and_clear();
    let best = match termination.overall_best {
        Some(b) if b.value < baseline.score => {
            // Re-score for the survival count (deterministic: the same value, less the
            // bound penalty if the best point lay outside the box).
            let (values, _) = candidate_values(&settings.parameters, b.point.as_slice());
            pool.install(|| score(robot, settings, &values))
        }
        _ => baseline.clone(),
    };
    Ok(TuneResult {
        robot: robot.name.clone(),
        faults: robot.faults.clone(),
        settings: settings.clone(),
        baseline,
        best,
        history,
        evaluations: evaluations.load(Ordering::Relaxed) + 1,
        termination: termination
            .reasons
            .iter()
            .map(|r| format!("{r:?}"))
            .collect(),
    })
}

/// The best candidate as a partial `config.toml`: only the parameters it changes
/// (at `f32` precision, what the controller keeps), headed by comments naming `tune`,
/// the command line, the score and the previous values.
pub fn best_config_toml(result: &TuneResult, command_line: &str) -> String {
    // Grouped by table (`motion.halt_pose`), in the order the parameters were given.
    let mut tables: Vec<(String, Vec<String>)> = Vec::new();
    let mut changed = 0;
    for (p, v) in result.settings.parameters.iter().zip(&result.best.values) {
        if *v as f32 == p.start as f32 {
            continue;
        }
        changed += 1;
        let (table, key) = p.name.rsplit_once('.').unwrap_or(("", p.name.as_str()));
        // f32 precision is what the controller keeps; `{:?}` keeps the decimal point.
        let line = format!("{key} = {:?}", *v as f32);
        match tables.iter_mut().find(|(t, _)| t == table) {
            Some((_, lines)) => lines.push(line),
            None => tables.push((table.to_string(), vec![line])),
        }
    }
    // Top-level keys must come before the first table header.
    tables.sort_by_key(|(t, _)| !t.is_empty());
    let mut body = String::new();
    for (table, lines) in &tables {
        if !table.is_empty() {
            body.push_str(&format!("[{table}]\n"));
        }
        for l in lines {
            body.push_str(l);
            body.push('\n');
        }
        body.push('\n');
    }
    let mut head = format!(
        "# Tuned by `capture-step-sim tune` (CMA-ES, seed {}), robot `{}`.\n# Command: {}\n# Score (lower is better; mean over seeds {:?} x commands {:?}, {} s each, {}): best {:.4} ({} of {} runs survived), the robot's own values {:.4} ({} of {}).\n# Only the tuned parameters; apply on top of the robot's config.toml and the command's --overrides, if any (`walk [--overrides THOSE] --overrides FILE`), or copy them into it.\n# Previous values:",
        result.settings.seed,
        result.robot,
        command_line,
        result.settings.seeds,
        result.settings.commands,
        result.settings.duration,
        if result.settings.closed_loop {
            "closed loop"
        } else {
            "open loop"
        },
        result.best.score,
        result.best.survived,
        result.best.runs,
        result.baseline.score,
        result.baseline.survived,
        result.baseline.runs,
    );
    for p in &result.settings.parameters {
        head.push_str(&format!(" {} = {};", p.name, p.start as f32));
    }
    head.push('\n');
    if let Some(p) = &result.settings.pushes {
        head.push_str(&format!(
            "# Pushes (weight {}): {:?} N·s in 4 directions x {} phases after {} s per run; survived: best {} of {}, the robot's own values {} of {}.\n",
            p.weight,
            p.impulses,
            p.phases,
            p.after,
            result.best.pushes_survived,
            result.best.pushes,
            result.baseline.pushes_survived,
            result.baseline.pushes,
        ));
    }
    if changed == 0 {
        head.push_str(
            "# No candidate scored better than the robot's own values: nothing to change.\n",
        );
    }
    format!("{head}\n{body}")
}
