//! Cutting logs into steps at the support exchanges.

use crate::FitOptions;
use crate::log::Log;

/// One step: a maximal run of rows on the same support foot, without the first and
/// last run of a log (they are cut off by the log's start and end).
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// Index of the log in the input.
    pub log: usize,
    /// Index of the run within its log (0 = the log's first, incomplete run).
    pub run: usize,
    /// λ: +1 right, −1 left.
    pub support: i8,
    /// The command on the step's last row.
    pub command: [f64; 3],
    /// True if the command did not change during the step.
    pub command_constant: bool,
    /// True if this step and the `settle_steps` before it ran under one command.
    pub settled: bool,
    /// Row indices (into the log's samples) used for the fit: the run without its
    /// first `skip_after_exchange` rows.
    pub rows: std::ops::Range<usize>,
    /// The whole run's row indices.
    pub run_rows: std::ops::Range<usize>,
    /// The time origin of the step's pendulum parameters: the mean time of its rows, s.
    pub t_ref: f64,
    /// Index (into the step list) of the step that directly follows in the same log.
    pub next: Option<usize>,
}

/// The runs of constant support in one log, as row ranges.
fn runs(log: &Log) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=log.samples.len() {
        if i == log.samples.len() || log.samples[i].support != log.samples[start].support {
            out.push(start..i);
            start = i;
        }
    }
    out
}

/// Cuts every log into steps.
pub fn segment(logs: &[Log], options: &FitOptions) -> Vec<Step> {
    let mut steps: Vec<Step> = Vec::new();
    for (log_index, log) in logs.iter().enumerate() {
        let runs = runs(log);
        let constant: Vec<bool> = runs
            .iter()
            .map(|r| {
                let first = log.samples[r.start].command;
                log.samples[r.clone()].iter().all(|s| s.command == first)
            })
            .collect();
        let mut previous_kept: Option<(usize, usize)> = None; // (run, step index)
        if runs.len() < 3 {
            continue;
        }
        for (run_index, run) in runs.iter().enumerate().take(runs.len() - 1).skip(1) {
            let rows = (run.start + options.skip_after_exchange).min(run.end)..run.end;
            if rows.len() < options.min_samples_per_step.max(3) {
                previous_kept = None;
                continue;
            }
            let command = log.samples[run.end - 1].command;
            let settled = run_index >= options.settle_steps
                && (run_index - options.settle_steps..=run_index)
                    .all(|r| constant[r] && log.samples[runs[r].start].command == command);
            let t_ref = log.samples[rows.clone()]
                .iter()
                .map(|s| s.time)
                .sum::<f64>()
                / rows.len() as f64;
            let index = steps.len();
            if let Some((prev_run, prev_index)) = previous_kept {
                if prev_run + 1 == run_index {
                    steps[prev_index].next = Some(index);
                }
            }
            steps.push(Step {
                log: log_index,
                run: run_index,
                support: log.samples[run.start].support,
                command,
                command_constant: constant[run_index],
                settled,
                rows,
                run_rows: run.clone(),
                t_ref,
                next: None,
            });
            previous_kept = Some((run_index, index));
        }
    }
    steps
}
