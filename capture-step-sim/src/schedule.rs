//! Command schedules: a run that starts, walks forward, sideways, turns and stops.
//!
//! A schedule is a list of segments, each from its start time to the next one's (the
//! last to the end of the run). Before the first segment the robot stands in the halt
//! pose. Text form (`walk --schedule`):
//!
//! ```text
//! 1:0,0,0; 5:0.3,0,0; 12:0,0.3,0; 19:0,0,0.3; 26:stop
//! ```
//!
//! `T:VX,VY,VYAW` requests walking at the command V̌ from `T` s on (each component in
//! [−1, 1]); `T:stop` asks the controller to stop (the command ramps to zero, then the
//! gait blends into the halt pose at a support exchange); a later walking segment
//! starts it again. Start times must increase strictly. The same schedule as TOML
//! (`walk --schedule-file FILE`):
//!
//! ```toml
//! [[segment]]
//! start = 1.0
//! command = [0.0, 0.0, 0.0]
//!
//! [[segment]]
//! start = 26.0
//! stop = true
//! ```
//!
//! [`segment_results`] measures each segment from the log: the achieved ground-truth
//! velocity, the step frequency, and whether the robot fell in it.

use crate::error::SimError;
use crate::log::LogRow;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What a segment asks of the controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    /// Walk at this command V̌ = (x, y, yaw), each in [−1, 1].
    Walk([f32; 3]),
    /// Stop walking (command to zero, then the halt pose).
    Stop,
}

/// One segment: from `start` (s, simulated time from the first tick) on, `request`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Start time, s.
    pub start: f64,
    /// What is asked from then on.
    pub request: Request,
}

/// A command schedule (segments in order of strictly increasing start times).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Schedule {
    /// The segments.
    pub segments: Vec<Segment>,
}

fn scenario_err(message: String) -> SimError {
    SimError::Scenario(message)
}

fn parse_number(text: &str, field: &str) -> Result<f64, String> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|e| format!("{field}: `{}` is not a number ({e})", text.trim()))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{field}: `{}` is not finite", text.trim()))
    }
}

fn check_command(c: [f64; 3], field: &str) -> Result<[f32; 3], String> {
    for (v, name) in c.iter().zip(["vx", "vy", "vyaw"]) {
        if !(-1.0..=1.0).contains(v) {
            return Err(format!("{field}.{name} = {v}: must lie within [-1, 1]"));
        }
    }
    Ok([c[0] as f32, c[1] as f32, c[2] as f32])
}

impl Schedule {
    /// The schedule of a plain `walk --command C`: stand until `stand_time`, then walk
    /// at `command`.
    pub fn single(stand_time: f64, command: [f32; 3]) -> Schedule {
        Schedule {
            segments: vec![Segment {
                start: stand_time,
                request: Request::Walk(command),
            }],
        }
    }

    /// Parses the text form `T:VX,VY,VYAW; T:stop; …`. Errors name the segment (by
    /// its number, from 1) and the field (`start`, `vx`, `vy`, `vyaw`).
    pub fn parse(text: &str) -> Result<Schedule, SimError> {
        let mut segments = Vec::new();
        for (i, part) in text.split(';').enumerate() {
            let part = part.trim();
            if part.is_empty() {
                continue;
            }
            let field = format!("schedule segment {} (`{part}`)", i + 1);
            let Some((start, rest)) = part.split_once(':') else {
                return Err(scenario_err(format!(
                    "{field}: expected START:VX,VY,VYAW or START:stop"
                )));
            };
            let start = parse_number(start, &format!("{field}.start")).map_err(scenario_err)?;
            let rest = rest.trim();
            let request = if rest.eq_ignore_ascii_case("stop") {
                Request::Stop
            } else {
                let parts: Vec<&str> = rest.split(',').collect();
                let [x, y, yaw] = parts.as_slice() else {
                    return Err(scenario_err(format!(
                        "{field}: the command must be VX,VY,VYAW (three numbers) or `stop`, not `{rest}`"
                    )));
                };
                let c = [
                    parse_number(x, &format!("{field}.vx")).map_err(scenario_err)?,
                    parse_number(y, &format!("{field}.vy")).map_err(scenario_err)?,
                    parse_number(yaw, &format!("{field}.vyaw")).map_err(scenario_err)?,
                ];
                Request::Walk(check_command(c, &field).map_err(scenario_err)?)
            };
            segments.push(Segment { start, request });
        }
        let schedule = Schedule { segments };
        schedule.validate().map_err(scenario_err)?;
        Ok(schedule)
    }

    /// Reads a TOML schedule file (`[[segment]]` tables with `start` and either
    /// `command = [vx, vy, vyaw]` or `stop = true`). Errors name the file and the field
    /// (`segment[2].command`).
    pub fn load(path: &Path) -> Result<Schedule, SimError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            segment: Vec<Entry>,
        }
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Entry {
            start: f64,
            command: Option<[f64; 3]>,
            #[serde(default)]
            stop: bool,
        }
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file: File = toml::from_str(&text).map_err(|e| SimError::Toml {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let mut segments = Vec::new();
        for (i, e) in file.segment.iter().enumerate() {
            let field = format!("segment[{i}]");
            let request = match (e.command, e.stop) {
                (Some(_), true) => {
                    return Err(SimError::field(
                        path,
                        format!("{field}.stop"),
                        "a segment has either `command` or `stop = true`, not both",
                    ));
                }
                (None, false) => {
                    return Err(SimError::field(
                        path,
                        format!("{field}.command"),
                        "missing: give `command = [vx, vy, vyaw]` or `stop = true`",
                    ));
                }
                (None, true) => Request::Stop,
                (Some(c), false) => Request::Walk(
                    check_command(c, &format!("{field}.command"))
                        .map_err(|m| SimError::field(path, format!("{field}.command"), m))?,
                ),
            };
            if !e.start.is_finite() {
                return Err(SimError::field(
                    path,
                    format!("{field}.start"),
                    "must be finite",
                ));
            }
            segments.push(Segment {
                start: e.start,
                request,
            });
        }
        let schedule = Schedule { segments };
        schedule
            .validate()
            .map_err(|m| SimError::field(path, "segment", m))?;
        Ok(schedule)
    }

    /// Start times within [0, 3600] s and strictly increasing; at least one segment.
    fn validate(&self) -> Result<(), String> {
        if self.segments.is_empty() {
            return Err("the schedule has no segment".into());
        }
        let mut last = f64::NEG_INFINITY;
        for (i, s) in self.segments.iter().enumerate() {
            if !(0.0..=3600.0).contains(&s.start) {
                return Err(format!(
                    "segment {}: start = {} s must lie within [0, 3600]",
                    i + 1,
                    s.start
                ));
            }
            if s.start <= last {
                return Err(format!(
                    "segment {}: start = {} s must be later than the previous segment's {} s",
                    i + 1,
                    s.start,
                    last
                ));
            }
            last = s.start;
        }
        Ok(())
    }

    /// The first walking command (for the run's summary), or zero.
    pub fn first_command(&self) -> [f32; 3] {
        self.segments
            .iter()
            .find_map(|s| match s.request {
                Request::Walk(c) => Some(c),
                Request::Stop => None,
            })
            .unwrap_or([0.0; 3])
    }

    /// The first segment's start time, s.
    pub fn first_start(&self) -> f64 {
        self.segments.first().map_or(0.0, |s| s.start)
    }

    /// The request in force at physics step `step` for a model time step `timestep`
    /// (segment starts rounded to whole steps), or `None` before the first segment.
    pub fn request_at_step(&self, step: u64, timestep: f64) -> Option<Request> {
        self.segments
            .iter()
            .take_while(|s| libm::round(s.start / timestep) as u64 <= step)
            .last()
            .map(|s| s.request)
    }
}

/// What one segment achieved (ground truth, trunk heading frame).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SegmentResult {
    /// Segment start, s.
    pub start_s: f64,
    /// Segment end (the next segment's start, or the end of the run), s.
    pub end_s: f64,
    /// The command V̌, or `null` for a stop.
    pub command: Option<[f32; 3]>,
    /// Whether it is a stop request.
    pub stop: bool,
    /// Start of the averaging window (start + settle time, clipped to the end), s.
    pub measured_from_s: f64,
    /// End of the averaging window (the segment's end, or the fall), s.
    pub measured_to_s: f64,
    /// Mean forward velocity, m/s.
    pub vx: f64,
    /// Mean leftward velocity, m/s.
    pub vy: f64,
    /// Mean turning rate, rad/s.
    pub vyaw: f64,
    /// Ground-truth support exchanges per second in the window.
    pub step_frequency_hz: f64,
    /// The robot fell within this segment.
    pub fell: bool,
    /// The run got to this segment at all (it had not fallen before its start).
    pub reached: bool,
}

/// Per-segment results from a run's log: each segment averaged from `settle` s after
/// its start (the command ramp) to its end or the fall (`fell_at`, the summary's
/// `fell_at_s`).
pub fn segment_results(
    schedule: &Schedule,
    log: &[LogRow],
    settle: f64,
    fell_at: Option<f64>,
) -> Vec<SegmentResult> {
    let run_end = log.last().map_or(0.0, |r| r.time);
    let n = schedule.segments.len();
    let mut out = Vec::with_capacity(n);
    for (i, seg) in schedule.segments.iter().enumerate() {
        let end = schedule
            .segments
            .get(i + 1)
            .map_or(f64::INFINITY, |s| s.start);
        let from = seg.start + settle;
        let rows: Vec<&LogRow> = log
            .iter()
            .filter(|r| r.time >= from.min(end) && r.time < end)
            .collect();
        let (vx, vy, vyaw, freq) = window_velocity(&rows);
        let fell = fell_at.is_some_and(|t| t >= seg.start && t < end);
        let (command, stop) = match seg.request {
            Request::Walk(c) => (Some(c), false),
            Request::Stop => (None, true),
        };
        out.push(SegmentResult {
            start_s: seg.start,
            end_s: end.min(run_end).max(seg.start),
            command,
            stop,
            measured_from_s: rows.first().map_or(from, |r| r.time),
            measured_to_s: rows.last().map_or(from, |r| r.time),
            vx,
            vy,
            vyaw,
            step_frequency_hz: freq,
            fell,
            reached: run_end >= seg.start,
        });
    }
    out
}

/// Mean heading-frame velocity, yaw rate and exchange rate over consecutive log rows.
pub fn window_velocity(rows: &[&LogRow]) -> (f64, f64, f64, f64) {
    let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
        return (0.0, 0.0, 0.0, 0.0);
    };
    let span = last.time - first.time;
    if span <= 0.0 {
        return (0.0, 0.0, 0.0, 0.0);
    }
    let (mut forward, mut left, mut exchanges) = (0.0, 0.0, 0u32);
    for pair in rows.windows(2) {
        let (a, b) = (&pair[0].truth, &pair[1].truth);
        let (dx, dy) = (b.com[0] - a.com[0], b.com[1] - a.com[1]);
        let (s, c) = (libm::sin(b.trunk_rpy[2]), libm::cos(b.trunk_rpy[2]));
        forward += c * dx + s * dy;
        left += -s * dx + c * dy;
        if a.support != b.support {
            exchanges += 1;
        }
    }
    (
        forward / span,
        left / span,
        (last.truth.yaw_unwrapped - first.truth.yaw_unwrapped) / span,
        f64::from(exchanges) / span,
    )
}
