//! Pushes (issue 11): a force pulse at the trunk's centre of mass while walking, whether
//! the robot falls within the observation window after it, and whether and when it
//! returns to the commanded walk.
//!
//! - The force is horizontal, in the **world** frame: `direction` is the angle from
//!   world +x counter-clockwise (the robot starts facing +x, so `front` = 0°, `left` =
//!   90°, `back` = 180°, `right` = 270°; it is where the push *points*). Its magnitude
//!   is `impulse / duration`; MuJoCo applies `xfrc_applied` at the body's centre of mass
//!   (`xipos`), so the pulse has no torque about the trunk's CoM. It acts on the physics
//!   steps from the trigger tick's on for `round(duration / timestep)` steps and is
//!   then zeroed.
//! - Trigger: at a time (the first control tick at or after it), or at a gait phase
//!   (the first tick at or after `after` s at which the controller's telemetry `phase`
//!   crosses the value, in the wrapped sense on [−π, π]).
//! - Fall: the simulator's own fall detection (trunk origin below half its start height
//!   or trunk tilt > 45°) within `observe` s (5 by default) of the push's start.
//! - Recovery ("returned to the commanded walk"): the first time `t` after the pulse's
//!   end such that for every tick in [t, t + 1 s] the true trunk attitude is within
//!   [`RECOVERY_TILT`] rad of the walk's own before the push ([`attitude_deviation`]:
//!   roll and pitch against their means over the [`RECOVERY_HOLD`] s before the push's
//!   start; a gait may lean, the NimbRo-class omnidirectional stack walks at 0.11–0.16
//!   rad of pitch unpushed), and the mean over those ticks of footstep control's
//!   amplitude A minus the (acceleration-limited) command V̌ is within
//!   [`RECOVERY_AMPLITUDE`] in each component (a mean, because closed loop A alternates
//!   by ±0.5–1 from step to step even unpushed). In open loop A = V̌, so there only the
//!   tilt counts. `recovered_after_s` is `t` minus the push's
//!   start; a run that falls, or has no such second left in the window, did not recover.

use crate::error::SimError;
use crate::level_scan::{LevelScan, level_impulse};
use crate::log::LogRow;
pub use crate::pulse::{AppliedPush, CoM, OBSERVE, PHASE_WAIT, Push, Trigger, parse_direction};
use crate::robot::Robot;
use crate::schedule::Schedule;
use crate::sim::{Scenario, WalkResult, run_pushed};
use crate::survey::progress_bar;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::Serialize;

/// How far (rad) the trunk's roll and pitch may be from the walk's own before the
/// push for a tick to count towards recovery ([`attitude_deviation`]).
pub const RECOVERY_TILT: f64 = 0.1;
/// Largest |A − V̌| (each of x, y, yaw) at which a tick counts towards recovery.
pub const RECOVERY_AMPLITUDE: f32 = 0.3;
/// How long both must hold, s.
pub const RECOVERY_HOLD: f64 = 1.0;
/// The result of one pushed run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PushOutcome {
    /// The push asked for.
    pub push: Push,
    /// Capture steps on.
    pub closed_loop: bool,
    /// The seed of the sensor noise.
    pub seed: u64,
    /// How it was applied (`null`: its trigger never came, e.g. the robot fell first).
    pub applied: Option<AppliedPush>,
    /// The robot fell during the run (before or after the push).
    pub fell: bool,
    /// When, s.
    pub fell_at_s: Option<f64>,
    /// It fell before the push started (so the push never came).
    pub fell_before_push: bool,
    /// It fell within the observation window after the push's start.
    pub fell_after_push: bool,
    /// Seconds from the push's start to the fall.
    pub fall_after_s: Option<f64>,
    /// It returned to the commanded walk (see the module's definition).
    pub recovered: bool,
    /// Seconds from the push's start to the start of the recovered second.
    pub recovered_after_s: Option<f64>,
}

/// The walk's own attitude before the push: the mean true trunk roll and pitch (rad)
/// over the ticks in the [`RECOVERY_HOLD`] s before the push's start (0, 0 if there
/// are none).
pub fn attitude_before(log: &[LogRow], applied: &AppliedPush) -> [f64; 2] {
    let before: Vec<&LogRow> = log
        .iter()
        .filter(|r| r.time < applied.time_s && r.time >= applied.time_s - RECOVERY_HOLD - 1e-9)
        .collect();
    if before.is_empty() {
        return [0.0, 0.0];
    }
    let n = before.len() as f64;
    let mean = |i: usize| before.iter().map(|r| r.truth.trunk_rpy[i]).sum::<f64>() / n;
    [mean(0), mean(1)]
}

/// How far the trunk's true roll and pitch are from `reference` (rad): the length of
/// the (roll, pitch) difference.
pub fn attitude_deviation(row: &LogRow, reference: [f64; 2]) -> f64 {
    libm::hypot(
        row.truth.trunk_rpy[0] - reference[0],
        row.truth.trunk_rpy[1] - reference[1],
    )
}

/// The first time after the pulse from which the walk is back for [`RECOVERY_HOLD`] s
/// (every tick's attitude within [`RECOVERY_TILT`] of the walk's own before the push,
/// [`attitude_before`], and the window's mean of A − V̌ within [`RECOVERY_AMPLITUDE`]
/// in each component), as seconds after the push's start.
pub fn recovery_time(log: &[LogRow], applied: &AppliedPush) -> Option<f64> {
    let reference = attitude_before(log, applied);
    let rows: Vec<&LogRow> = log
        .iter()
        .filter(|r| r.time >= applied.end_s - 1e-9)
        .collect();
    for (i, first) in rows.iter().enumerate() {
        let window: Vec<&&LogRow> = rows[i..]
            .iter()
            .take_while(|r| r.time <= first.time + RECOVERY_HOLD + 1e-9)
            .collect();
        let Some(last) = window.last() else { break };
        if last.time - first.time < RECOVERY_HOLD - 1e-9 {
            break;
        }
        let off_the_walk = |r: &&&LogRow| {
            let deviation = attitude_deviation(r, reference);
            !deviation.is_finite() || deviation >= RECOVERY_TILT
        };
        if window.iter().any(off_the_walk) {
            continue;
        }
        let n = window.len() as f32;
        let mean = |f: fn(&LogRow) -> f32| window.iter().map(|r| f(r)).sum::<f32>() / n;
        let dx = mean(|r| r.telemetry.amplitude.x - r.telemetry.command.x);
        let dy = mean(|r| r.telemetry.amplitude.y - r.telemetry.command.y);
        let dyaw = mean(|r| r.telemetry.amplitude.yaw - r.telemetry.command.yaw);
        if [dx, dy, dyaw].iter().all(|d| d.abs() <= RECOVERY_AMPLITUDE) {
            return Some(first.time - applied.time_s);
        }
    }
    None
}

/// Walks at `command` (after the simulator's 1 s of standing) and applies `push`.
pub fn push_run(
    robot: &Robot,
    command: [f32; 3],
    closed_loop: bool,
    push: &Push,
    seed: u64,
) -> Result<(PushOutcome, crate::sim::WalkResult), SimError> {
    push_run_with(robot, command, closed_loop, push, seed, |_, _| Ok(()))
}

/// [`push_run`], calling `on_tick` with the physics state and the time after every
/// control tick (the video writer's hook).
pub fn push_run_with(
    robot: &Robot,
    command: [f32; 3],
    closed_loop: bool,
    push: &Push,
    seed: u64,
    on_tick: impl FnMut(
        &mut mujoco_rs::prelude::MjData<std::sync::Arc<mujoco_rs::prelude::MjModel>>,
        f64,
    ) -> Result<(), SimError>,
) -> Result<(PushOutcome, crate::sim::WalkResult), SimError> {
    push.validate()?;
    let (scenario, schedule) = push_scenario(command, closed_loop, push);
    let result = run_pushed(robot, &scenario, Some(&schedule), Some(push), seed, on_tick)?;
    let outcome = outcome_of(push, closed_loop, seed, &result);
    Ok((outcome, result))
}

/// The scenario and schedule of a push run: walk at `command` for the push's
/// [`Push::run_duration`].
fn push_scenario(command: [f32; 3], closed_loop: bool, push: &Push) -> (Scenario, Schedule) {
    let mut scenario = Scenario::walk(command, push.run_duration());
    scenario.closed_loop = closed_loop;
    let schedule = Schedule::single(scenario.stand_time, command);
    (scenario, schedule)
}

/// What became of `push` in a finished run.
fn outcome_of(push: &Push, closed_loop: bool, seed: u64, result: &WalkResult) -> PushOutcome {
    let applied = result.push;
    let fell_at = result.summary.fell_at_s;
    let fell_after_push = match (applied, fell_at) {
        (Some(a), Some(t)) => t >= a.time_s && t <= a.time_s + push.observe + 1e-9,
        _ => false,
    };
    let recovered_after_s = match applied {
        Some(a) if fell_at.is_none() => recovery_time(&result.log, &a),
        _ => None,
    };
    PushOutcome {
        push: *push,
        closed_loop,
        seed,
        applied,
        fell: fell_at.is_some(),
        fell_at_s: fell_at,
        fell_before_push: fell_at.is_some() && applied.is_none_or(|a| fell_at < Some(a.time_s)),
        fell_after_push,
        fall_after_s: match (applied, fell_at) {
            (Some(a), Some(t)) if fell_after_push => Some(t - a.time_s),
            _ => None,
        },
        recovered: recovered_after_s.is_some(),
        recovered_after_s,
    }
}

/// A push run simulated up to its trigger tick and paused there, before the force
/// acts: [`Self::finish`] continues a copy of it with any direction and impulse. Up to
/// the trigger a push run does not depend on either (the pulse only waits for its
/// time or phase), so every continuation is bit-identical to [`push_run`] with that
/// push (tested in `tests/push.rs`); a sweep simulates the walk to each phase's
/// trigger once instead of once per level and direction.
#[derive(Clone)]
pub struct PausedPush<'r> {
    run: crate::sim::Run<'r>,
    push: Push,
    closed_loop: bool,
    seed: u64,
    /// The run ended before the trigger came (a fall, a gait that stopped).
    over: bool,
}

impl<'r> PausedPush<'r> {
    /// Walks at `command` until `push`'s trigger (its direction and impulse are only
    /// the defaults of [`Self::finish`]'s continuation).
    pub fn new(
        robot: &'r Robot,
        command: [f32; 3],
        closed_loop: bool,
        push: &Push,
        seed: u64,
    ) -> Result<Self, SimError> {
        push.validate()?;
        let (scenario, schedule) = push_scenario(command, closed_loop, push);
        let mut run = crate::sim::Run::new(robot, &scenario, Some(&schedule), Some(push), seed)?;
        let pause = run.advance(true, &mut |_, _| Ok(()))?;
        Ok(PausedPush {
            run,
            push: *push,
            closed_loop,
            seed,
            over: pause == crate::sim::Pause::Done,
        })
    }

    /// Whether the trigger came (otherwise every continuation is the same run, no
    /// push applied).
    pub fn triggered(&self) -> bool {
        !self.over
    }

    /// Continues a copy with the push pointing `direction_deg` at `impulse` N·s.
    pub fn finish(
        &self,
        direction_deg: f64,
        impulse: f64,
    ) -> Result<(PushOutcome, WalkResult), SimError> {
        let push = Push {
            direction_deg,
            impulse,
            ..self.push
        };
        push.validate()?;
        let mut run = self.run.clone();
        run.set_push_force(direction_deg, impulse);
        run.advance(false, &mut |_, _| Ok(()))?;
        let result = run.finish();
        Ok((
            outcome_of(&push, self.closed_loop, self.seed, &result),
            result,
        ))
    }
}

/// The four named directions, in the JSON's order: (name, degrees).
pub const DIRECTIONS: [(&str, f64); 4] = [
    ("front", 0.0),
    ("back", 180.0),
    ("left", 90.0),
    ("right", 270.0),
];

/// What a sweep runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepSettings {
    /// The command V̌.
    pub command: [f32; 3],
    /// Evenly spread gait phases per impulse: −π + 2πk/N, k = 0…N−1.
    pub phases: usize,
    /// Pulse duration, s.
    pub duration: f64,
    /// Impulse step of the search, N·s.
    pub resolution: f64,
    /// Impulse step of the search's coarse stage, N·s: a whole multiple of
    /// `resolution` (equal to it: every level up to the first failing one is scanned).
    pub coarse_resolution: f64,
    /// The search stops here, N·s.
    pub max_impulse: f64,
    /// Pushes only after this time, s (the gait's start-up).
    pub after: f64,
    /// Observation window, s.
    pub observe: f64,
    /// A level passes if at least this fraction of the counted phases survive.
    pub threshold: f64,
    /// Seed of the sensor noise (the same for every run).
    pub seed: u64,
}

/// One impulse level of one direction and loop mode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepLevel {
    /// Impulse, N·s.
    pub impulse_ns: f64,
    /// Counted phases (those whose undisturbed run survived the window).
    pub counted: usize,
    /// Counted phases that survived the push.
    pub survived: usize,
    /// survived / counted.
    pub fraction: f64,
    /// Per phase k (the phase −π + 2πk/N, k = 0…N−1): `true` survived the push, `false`
    /// fell within the window, `None` not counted (its undisturbed run fell).
    pub per_phase: Vec<Option<bool>>,
}

/// One direction × loop mode of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepCurve {
    /// The largest impulse of the scan below which every level passed, N·s (0 if the
    /// first level failed; `None` if no phase could be counted: every undisturbed run
    /// fell).
    pub threshold_ns: Option<f64>,
    /// The levels scanned, in order.
    pub levels: Vec<SweepLevel>,
}

/// The undisturbed runs of one loop mode (impulse 0 at each phase).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Baseline {
    /// Phases whose undisturbed run reached its trigger and survived the window.
    pub survived: usize,
    /// Phases.
    pub phases: usize,
    /// Per phase, whether it survived.
    pub per_phase: Vec<bool>,
}

/// A whole sweep (the detail behind the `--json` summary).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sweep {
    /// What was run.
    pub settings: SweepSettings,
    /// Undisturbed survival, open loop.
    pub baseline_open_loop: Baseline,
    /// Undisturbed survival, capture steps.
    pub baseline_capture_step: Baseline,
    /// Per direction (in [`DIRECTIONS`] order): open loop, capture steps.
    pub curves: Vec<(String, SweepCurve, SweepCurve)>,
    /// Runs simulated (the undisturbed ones included).
    pub runs: usize,
    /// The injected faults every run had (the default: none).
    pub faults: crate::faults::FaultConfig,
}

/// The gait phase of index `k` of `n` evenly spread ones: −π + 2πk/n, rad.
pub fn phase_of(k: usize, n: usize) -> f64 {
    -core::f64::consts::PI + core::f64::consts::TAU * k as f64 / n as f64
}

fn check_settings(s: &SweepSettings) -> Result<(), SimError> {
    let bad = |m: String| Err(SimError::Scenario(m));
    if !(1..=1000).contains(&s.phases) {
        return bad(format!(
            "--phases = {}: must lie within [1, 1000]",
            s.phases
        ));
    }
    if !(s.resolution.is_finite() && s.resolution > 0.0) {
        return bad(format!("--resolution = {}: must be positive", s.resolution));
    }
    let coarse_steps = s.coarse_resolution / s.resolution;
    if !(s.coarse_resolution.is_finite()
        && s.coarse_resolution <= 1000.0
        && coarse_steps >= 1.0 - 1e-9
        && (coarse_steps - libm::round(coarse_steps)).abs() < 1e-6)
    {
        return bad(format!(
            "--coarse-resolution = {}: must be a whole multiple of --resolution = {} within [--resolution, 1000] N·s",
            s.coarse_resolution, s.resolution
        ));
    }
    if !(s.max_impulse.is_finite() && s.max_impulse >= s.resolution && s.max_impulse <= 1000.0) {
        return bad(format!(
            "--max-impulse = {}: must lie within [--resolution, 1000] N·s",
            s.max_impulse
        ));
    }
    if s.max_impulse / s.resolution > 10_000.0 {
        return bad(format!(
            "--resolution = {}: more than 10,000 levels up to --max-impulse = {} N·s",
            s.resolution, s.max_impulse
        ));
    }
    if !(s.threshold.is_finite() && s.threshold > 0.0 && s.threshold <= 1.0) {
        return bad(format!(
            "threshold = {}: must lie within (0, 1]",
            s.threshold
        ));
    }
    Push {
        direction_deg: 0.0,
        impulse: 0.0,
        duration: s.duration,
        trigger: Trigger::Phase {
            phase: 0.0,
            after: s.after,
        },
        observe: s.observe,
    }
    .validate()
}

/// The sweep: per direction and loop mode, impulses are scanned on the grid
/// `resolution, 2·resolution, …, max_impulse` at every phase, first upwards in steps of
/// `coarse_resolution` until a level fails (fewer than `threshold` of the counted phases
/// survive), then in `resolution` steps from the last passing coarse level until one
/// fails ([`LevelScan`]; with `coarse_resolution = resolution` that is every level up to
/// the first failing one). Survival need not be monotonic in the impulse, so the
/// threshold is the largest impulse *below which every scanned level passed*, and the
/// level above it was scanned and failed; every scanned level is reported, in impulse
/// order. A phase whose undisturbed run (impulse 0, same seed) falls within the
/// window is not counted at any level. The undisturbed run of each phase and mode pauses
/// at its trigger ([`PausedPush`]); every level and direction of it continues a copy
/// from there, bit-identical to a [`push_run`] from t = 0, so the walk to the trigger is
/// simulated once per phase and mode (the paused runs are held for the whole sweep:
/// 57 MB peak resident for 20 phases on the NimbRo-class robot, most of it MuJoCo's
/// data). Runs of a level go in parallel on `pool`; each
/// depends only on its push and the seed, so the result is the same on any number of
/// threads.
pub fn sweep(
    robot: &Robot,
    settings: &SweepSettings,
    pool: &rayon::ThreadPool,
    show_progress: bool,
) -> Result<Sweep, SimError> {
    check_settings(settings)?;
    let n = settings.phases;
    let push_at = |dir: f64, impulse: f64, k: usize| Push {
        direction_deg: dir,
        impulse,
        duration: settings.duration,
        trigger: Trigger::Phase {
            phase: phase_of(k, n),
            after: settings.after,
        },
        observe: settings.observe,
    };
    let levels = libm::floor(settings.max_impulse / settings.resolution + 1e-9) as u64;
    let coarse_step = libm::round(settings.coarse_resolution / settings.resolution) as u64;
    let fresh_scan = LevelScan::new(coarse_step, levels);
    let planned = fresh_scan.max_levels();
    let bar = progress_bar(
        (2 * n as u64) * (1 + 4 * planned),
        show_progress,
        "push sweep",
    );
    // Survived: the push came (a phase trigger may never come if the gait stops) and
    // the robot did not fall.
    let survived = |o: &PushOutcome| o.applied.is_some() && !o.fell;
    // Undisturbed: impulse 0 at each phase, both modes. Each run pauses at its trigger;
    // every level and direction of that phase and mode continues a copy of it.
    let base_jobs: Vec<(bool, f64, f64, usize)> = [false, true]
        .iter()
        .flat_map(|c| (0..n).map(move |k| (*c, 0.0, 0.0, k)))
        .collect();
    let paused: Vec<(PausedPush<'_>, bool)> = pool.install(|| {
        base_jobs
            .par_iter()
            .map(|(closed, _, _, k)| {
                let p = PausedPush::new(
                    robot,
                    settings.command,
                    *closed,
                    &push_at(0.0, 0.0, *k),
                    settings.seed,
                )?;
                let (o, _) = p.finish(0.0, 0.0)?;
                bar.inc(1);
                Ok((p, survived(&o)))
            })
            .collect::<Result<Vec<_>, SimError>>()
    })?;
    let base: Vec<bool> = paused.iter().map(|(_, ok)| *ok).collect();
    let run_jobs = |jobs: &[(bool, f64, f64, usize)]| -> Result<Vec<bool>, SimError> {
        pool.install(|| {
            jobs.par_iter()
                .map(|(closed, dir, impulse, k)| {
                    let (p, _) = &paused[usize::from(*closed) * n + *k];
                    let r = p.finish(*dir, *impulse).map(|(o, _)| survived(&o));
                    bar.inc(1);
                    r
                })
                .collect()
        })
    };
    let baseline = |closed: bool| {
        let per_phase: Vec<bool> = base_jobs
            .iter()
            .zip(&base)
            .filter(|((c, ..), _)| *c == closed)
            .map(|(_, ok)| *ok)
            .collect();
        Baseline {
            survived: per_phase.iter().filter(|b| **b).count(),
            phases: n,
            per_phase,
        }
    };
    let (base_open, base_closed) = (baseline(false), baseline(true));
    // Curves: index = direction * 2 + closed; each scans its own levels
    // ([`LevelScan`]), and the runs of every curve's next level go in parallel together.
    let mut curves: Vec<SweepCurve> = (0..8)
        .map(|_| SweepCurve {
            threshold_ns: None,
            levels: Vec::new(),
        })
        .collect();
    let mut scans: Vec<LevelScan> = vec![fresh_scan; 8];
    let mut runs = base_jobs.len();
    // The phases counted per loop mode (index: closed).
    let counted_phases: [Vec<usize>; 2] =
        [&base_open, &base_closed].map(|b| (0..n).filter(|k| b.per_phase[*k]).collect());
    for (ci, scan) in scans.iter_mut().enumerate() {
        if counted_phases[ci % 2].is_empty() {
            // No phase to count (every undisturbed run fell): no level, no threshold.
            *scan = LevelScan::new(1, 0);
            bar.inc(n as u64 * planned);
        }
    }
    loop {
        let mut jobs = Vec::new();
        let mut owners = Vec::new();
        for (ci, scan) in scans.iter().enumerate() {
            let Some(level) = scan.next() else { continue };
            let (dir, closed) = (DIRECTIONS[ci / 2].1, ci % 2 == 1);
            let impulse = level_impulse(level, settings.resolution);
            for &k in &counted_phases[usize::from(closed)] {
                jobs.push((closed, dir, impulse, k));
                owners.push(ci);
            }
        }
        if jobs.is_empty() {
            break;
        }
        let ok = run_jobs(&jobs)?;
        runs += jobs.len();
        for (ci, scan) in scans.iter_mut().enumerate() {
            let Some(level) = scan.next() else { continue };
            let mut per_phase = vec![None; n];
            for ((o, job), ok) in owners.iter().zip(&jobs).zip(&ok) {
                if *o == ci {
                    per_phase[job.3] = Some(*ok);
                }
            }
            let counted = per_phase.iter().flatten().count();
            let survived = per_phase.iter().flatten().filter(|s| **s).count();
            let fraction = survived as f64 / counted as f64;
            curves[ci].levels.push(SweepLevel {
                impulse_ns: level_impulse(level, settings.resolution),
                counted,
                survived,
                fraction,
                per_phase,
            });
            // The uncounted phases of this level do not run.
            bar.inc((n - counted) as u64);
            scan.record(fraction >= settings.threshold - 1e-12);
            if scan.next().is_none() {
                let curve = &mut curves[ci];
                curve.threshold_ns = Some(level_impulse(scan.threshold(), settings.resolution));
                curve
                    .levels
                    .sort_by(|a, b| a.impulse_ns.total_cmp(&b.impulse_ns));
                // The levels this curve did not need will not run.
                bar.inc(n as u64 * planned.saturating_sub(curve.levels.len() as u64));
            }
        }
    }
    bar.finish_and_clear();
    let mut it = curves.into_iter();
    let mut out = Vec::new();
    for (name, _) in DIRECTIONS {
        if let (Some(open), Some(closed)) = (it.next(), it.next()) {
            out.push((name.to_string(), open, closed));
        }
    }
    Ok(Sweep {
        settings: settings.clone(),
        baseline_open_loop: base_open,
        baseline_capture_step: base_closed,
        curves: out,
        runs,
        faults: robot.faults.clone(),
    })
}

/// Random pushes: what to draw.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StatsSettings {
    /// The command V̌.
    pub command: [f32; 3],
    /// Pushes (each run open loop and with capture steps).
    pub pushes: usize,
    /// Impulse range, N·s (uniform).
    pub impulse_range: [f64; 2],
    /// Pulse duration, s.
    pub duration: f64,
    /// Pushes only after this time, s.
    pub after: f64,
    /// Observation window, s.
    pub observe: f64,
    /// Seed of the draws; push i uses sensor-noise seed `seed + i`.
    pub seed: u64,
}

/// One random push, both ways, and its undisturbed runs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StatsEntry {
    /// Open loop.
    pub open_loop: PushOutcome,
    /// Capture steps.
    pub capture_step: PushOutcome,
    /// The same run without the push fell within the window, open loop.
    pub undisturbed_fell_open_loop: bool,
    /// … with capture steps.
    pub undisturbed_fell_capture_step: bool,
}

/// Counts of one loop mode.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StatsCount {
    /// Pushes applied (the robot had not fallen before the trigger).
    pub applied: usize,
    /// Of those, falls within the window.
    pub falls: usize,
    /// Falls whose undisturbed run also fell in the window (not the push's fault).
    pub falls_also_undisturbed: usize,
    /// Survived and returned to the commanded walk.
    pub recovered: usize,
}

/// The random pushes' result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stats {
    /// What was drawn.
    pub settings: StatsSettings,
    /// Open loop.
    pub open_loop: StatsCount,
    /// Capture steps.
    pub capture_step: StatsCount,
    /// Every push.
    pub entries: Vec<StatsEntry>,
    /// The injected faults every run had (the default: none).
    pub faults: crate::faults::FaultConfig,
}

/// `pushes` random pushes (direction uniform in [0°, 360°), phase uniform in [−π, π),
/// impulse uniform over the range, drawn from a ChaCha8 generator seeded with `seed`),
/// each run open loop and with capture steps, and each also unpushed (impulse 0) to
/// tell the push's falls from the gait's own. Deterministic for a seed on any number of
/// threads.
pub fn push_stats(
    robot: &Robot,
    settings: &StatsSettings,
    pool: &rayon::ThreadPool,
    show_progress: bool,
) -> Result<Stats, SimError> {
    let [lo, hi] = settings.impulse_range;
    if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi && hi <= 1000.0) {
        return Err(SimError::Scenario(format!(
            "--impulse-range = {lo},{hi}: must be 0 ≤ MIN ≤ MAX ≤ 1000 N·s"
        )));
    }
    if !(1..=100_000).contains(&settings.pushes) {
        return Err(SimError::Scenario(format!(
            "--pushes = {}: must lie within [1, 100000]",
            settings.pushes
        )));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(settings.seed);
    let pushes: Vec<Push> = (0..settings.pushes)
        .map(|_| {
            let direction_deg = rng.random_range(0.0..360.0);
            let phase = rng.random_range(-core::f64::consts::PI..core::f64::consts::PI);
            let impulse = if hi > lo {
                rng.random_range(lo..hi)
            } else {
                lo
            };
            Push {
                direction_deg,
                impulse,
                duration: settings.duration,
                trigger: Trigger::Phase {
                    phase,
                    after: settings.after,
                },
                observe: settings.observe,
            }
        })
        .collect();
    for p in &pushes {
        p.validate()?;
    }
    let jobs: Vec<(usize, bool, bool)> = (0..pushes.len())
        .flat_map(|i| {
            [
                (i, false, false),
                (i, true, false),
                (i, false, true),
                (i, true, true),
            ]
        })
        .collect();
    let bar = progress_bar(jobs.len() as u64, show_progress, "push stats");
    let outcomes: Result<Vec<PushOutcome>, SimError> = pool.install(|| {
        jobs.par_iter()
            .map(|(i, closed, undisturbed)| {
                let mut p = pushes[*i];
                if *undisturbed {
                    p.impulse = 0.0;
                }
                let r = push_run(
                    robot,
                    settings.command,
                    *closed,
                    &p,
                    settings.seed.wrapping_add(*i as u64),
                )
                .map(|(o, _)| o);
                bar.inc(1);
                r
            })
            .collect()
    });
    bar.finish_and_clear();
    let outcomes = outcomes?;
    let mut entries = Vec::with_capacity(pushes.len());
    let (mut open, mut closed) = (StatsCount::default(), StatsCount::default());
    for chunk in outcomes.chunks(4) {
        let [o, c, uo, uc] = chunk else { continue };
        let entry = StatsEntry {
            open_loop: o.clone(),
            capture_step: c.clone(),
            undisturbed_fell_open_loop: uo.fell_after_push,
            undisturbed_fell_capture_step: uc.fell_after_push,
        };
        for (count, out, und) in [
            (&mut open, o, uo.fell_after_push),
            (&mut closed, c, uc.fell_after_push),
        ] {
            if out.applied.is_some() {
                count.applied += 1;
                if out.fell_after_push {
                    count.falls += 1;
                    if und {
                        count.falls_also_undisturbed += 1;
                    }
                }
                if out.recovered {
                    count.recovered += 1;
                }
            }
        }
        entries.push(entry);
    }
    Ok(Stats {
        settings: settings.clone(),
        open_loop: open,
        capture_step: closed,
        entries,
        faults: robot.faults.clone(),
    })
}

/// Where the controller parameters came from (the sweep's `conditions.parameters`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Provenance {
    /// The robot's configuration file.
    pub config: String,
    /// The overrides applied on top of it, in order, joined by `" + "`; `None` if none.
    pub overrides: Option<String>,
    /// Whether the pendulum parameters are fitted: the last layer (the configuration,
    /// then each override) written by `capture-step-sim fit`, as its first line says
    /// ([`capture_step_fit::fitted_from`]), and no layer after it sets one of the
    /// fitted keys ([`capture_step_fit::FITTED_KEYS`]). The shipped robots' are
    /// hand-tuned.
    pub fitted: bool,
    /// The logs they were fitted from, as that line names them.
    pub fitted_from: Option<String>,
}

impl Provenance {
    /// The provenance of a robot's `config` file with `overrides` layered on top, in
    /// order, from the files' first lines and keys. A fitted layer makes the pendulum
    /// fitted; a later layer that sets a fitted key (or that cannot be read or parsed,
    /// although it was loaded once, so unlikely) makes it hand-set again.
    pub fn of(config: &std::path::Path, overrides: &[std::path::PathBuf]) -> Self {
        let mut from: Option<String> = None;
        for path in std::iter::once(config).chain(overrides.iter().map(|p| p.as_path())) {
            let text = std::fs::read_to_string(path).ok();
            if let Some(logs) = text.as_deref().and_then(capture_step_fit::fitted_from) {
                from = Some(logs.to_owned());
            } else if text.as_deref().is_none_or(sets_fitted_key) {
                from = None;
            }
        }
        let overrides = (!overrides.is_empty()).then(|| {
            overrides
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(" + ")
        });
        Provenance {
            config: config.display().to_string(),
            overrides,
            fitted: from.is_some(),
            fitted_from: from,
        }
    }
}

/// Whether a configuration file's text sets one of [`capture_step_fit::FITTED_KEYS`]
/// (text that is not TOML counts as setting them).
fn sets_fitted_key(text: &str) -> bool {
    let Ok(table) = text.parse::<toml::Table>() else {
        return true;
    };
    let root = toml::Value::Table(table);
    capture_step_fit::FITTED_KEYS.iter().any(|key| {
        key.split('.')
            .try_fold(&root, |value, part| value.get(part))
            .is_some()
    })
}

/// The `sweep --json` summary: exactly the keys `front`, `back`, `left`, `right` (each
/// `{"open_loop_ns": F, "capture_step_ns": F}`, `null` where no phase could be counted)
/// and `conditions`.
pub fn sweep_summary(robot: &str, s: &Sweep, provenance: &Provenance) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    for (name, open, closed) in &s.curves {
        map.insert(
            name.clone(),
            serde_json::json!({
                "open_loop_ns": open.threshold_ns,
                "capture_step_ns": closed.threshold_ns,
            }),
        );
    }
    let st = &s.settings;
    map.insert(
        "conditions".into(),
        serde_json::json!({
            "robot": robot,
            "command": st.command,
            "phases": st.phases,
            "duration_s": st.duration,
            "resolution_ns": st.resolution,
            "coarse_resolution_ns": st.coarse_resolution,
            "max_impulse_ns": st.max_impulse,
            "after_s": st.after,
            "observe_s": st.observe,
            "seed": st.seed,
            "parameters": provenance,
            "faults": s.faults,
            "survival_threshold": st.threshold,
            "search": "upward scan in coarse_resolution steps until a level fails, then in resolution steps from the last passing coarse level until one fails; the threshold is the largest level below which every scanned level passed (0: the first scanned failed)",
            "counting": "a phase whose undisturbed run (impulse 0, same seed) falls within the window is counted at no level; null: no phase counted",
            "undisturbed_survived": {
                "open_loop": s.baseline_open_loop.survived,
                "capture_step": s.baseline_capture_step.survived,
                "of": st.phases,
            },
            "runs": s.runs,
        }),
    );
    serde_json::Value::Object(map)
}

#[cfg(test)]
mod tests {
    use super::{AppliedPush, CoM, recovery_time};
    use crate::log::{LogRow, TruthState};

    const PUSH: f64 = 5.0;

    /// 8 s of ticks every 10 ms, the command and A both 0, the trunk at `roll` and at a
    /// pitch of `lean` rad, except that from the pulse's end (5.1 s) the pitch starts
    /// `lean` + 0.22 and returns linearly to `lean` at 6.0 s.
    fn log(lean: f64, roll: f64) -> Vec<LogRow> {
        (0..800)
            .map(|k| {
                let t = k as f64 * 0.01;
                let pitch = if (5.1..6.0).contains(&t) {
                    lean + 0.22 - 0.22 * (t - 5.1) / 0.9
                } else {
                    lean
                };
                let truth = TruthState {
                    trunk_rpy: [roll, pitch, 0.0],
                    tilt: libm::hypot(roll, pitch),
                    ..TruthState::default()
                };
                LogRow::with_truth(t, &truth)
            })
            .collect()
    }

    fn applied() -> AppliedPush {
        AppliedPush {
            time_s: PUSH,
            end_s: PUSH + 0.1,
            force_n: [20.0, 0.0, 0.0],
            phase: 0.0,
            support: 1.0,
            support_truth: 1.0,
            com_telemetry: CoM::default(),
            com_truth: CoM::default(),
        }
    }

    /// The pitch is back within 0.1 rad of the lean once lean + 0.22 − 0.22·(t − 5.1)/0.9
    /// < lean + 0.1, i.e. t > 5.1 + 0.9·0.12/0.22 = 5.591 s: the first tick is 5.60 s,
    /// 0.60 s after the push, whatever the walk's own lean and roll.
    #[test]
    fn recovery_is_measured_against_the_walks_own_lean() {
        for (lean, roll) in [(0.0, 0.0), (0.13, 0.0), (0.13, -0.06), (-0.2, 0.04)] {
            let t = recovery_time(&log(lean, roll), &applied());
            assert!(
                t.is_some_and(|t| (t - 0.60).abs() < 1e-9),
                "lean {lean}, roll {roll}: {t:?}"
            );
        }
        // The window must fit: the last tick is 7.99 s, so a recovery has to start by
        // 6.99 s; a pitch held 0.22 rad off to the end never recovers.
        let mut held = log(0.13, 0.0);
        for row in held.iter_mut().filter(|r| r.time >= 5.1) {
            row.truth.trunk_rpy[1] = 0.35;
        }
        assert_eq!(recovery_time(&held, &applied()), None);
    }

    /// A non-finite attitude never counts towards recovery (it is not within the bound).
    #[test]
    fn a_nan_attitude_does_not_count_as_recovered() {
        let mut rows = log(0.13, 0.0);
        for row in rows.iter_mut().filter(|r| r.time >= 5.1) {
            row.truth.trunk_rpy[0] = f64::NAN;
        }
        assert_eq!(recovery_time(&rows, &applied()), None);
    }
}
