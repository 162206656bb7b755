//! A Fig. 5-style plot per log (plotters, SVG backend: no system fonts or libraries).
//!
//! Top rows: the observed CoM position and velocity, sagittal (left) and lateral
//! (right), as dots, with the fitted pendulum of every step as a line (the CoM offset
//! included, so both are in the log's frame); rows the robust weighting rejected are
//! drawn in red. Bottom row: histograms of the position and velocity residuals of the
//! whole log (both axes), in units of the fitted noise scale.

use crate::error::FitError;
use crate::log::Log;
use crate::pendulum::lipm;
use crate::{FitReport, StepReport};
use plotters::prelude::*;
use std::path::Path;

const OBSERVED: RGBColor = RGBColor(120, 120, 120);
const FITTED: RGBColor = RGBColor(33, 102, 172);
const REJECTED: RGBColor = RGBColor(214, 40, 40);

/// The fitted pendulum of `step` at time `t`: (x, ẋ, y, ẏ) in the log's frame.
fn model(report: &FitReport, step: &StepReport, t: f64) -> [f64; 4] {
    let c = report.pendulum_constants();
    let s = step.state_at_t_ref;
    let x = lipm(c[0], [s[0], s[1]], t - step.t_ref);
    let y = lipm(c[1], [s[2], s[3]], t - step.t_ref);
    [
        x[0] + report.com_offset.x.value,
        x[1],
        y[0] + report.com_offset.y.value,
        y[1],
    ]
}

fn plot_error(e: impl std::fmt::Display) -> FitError {
    FitError::Output(format!("plot: {e}"))
}

/// Writes the plot of `log` (one of the logs `report` was fitted from) to `path`,
/// showing at most the first `seconds` of its fitted steps.
pub fn plot_log(report: &FitReport, log: &Log, path: &Path, seconds: f64) -> Result<(), FitError> {
    let steps: Vec<&StepReport> = report.steps.iter().filter(|s| s.log == log.name).collect();
    let Some(first) = steps.first() else {
        return Err(FitError::Output(format!(
            "plot: no fitted step in {}",
            log.name
        )));
    };
    let t0 = first.time[0];
    let t1 = t0 + seconds;
    let shown: Vec<&StepReport> = steps.iter().copied().filter(|s| s.time[0] < t1).collect();
    // Observed rows of the shown steps, with the model and whether rejected.
    let mut rows: Vec<(f64, [f64; 4], [f64; 4])> = Vec::new();
    let mut residuals: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let scales = [
        report.noise.com_x,
        report.noise.com_vx,
        report.noise.com_y,
        report.noise.com_vy,
    ];
    for step in &steps {
        for s in log
            .samples
            .iter()
            .filter(|s| s.line >= step.lines[0] && s.line <= step.lines[1])
        {
            let m = model(report, step, s.time);
            for ch in 0..4 {
                residuals[ch % 2].push((s.com[ch] - m[ch]) / scales[ch]);
            }
            if s.time < t1 {
                rows.push((s.time, s.com, m));
            }
        }
    }
    let root = SVGBackend::new(path, (1200, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_error)?;
    let constants = match report.c_x {
        Some(c_x) => format!("C_x = {:.3}, C_y = {:.3} 1/s", c_x.value, report.c.value),
        None => format!("C = {:.3} 1/s", report.c.value),
    };
    let root = root
        .titled(
            &format!("{}: CoM and fitted pendulum ({constants})", log.name),
            ("sans-serif", 20),
        )
        .map_err(plot_error)?;
    let (top, bottom) = root.split_vertically(700);
    let panels = top.split_evenly((2, 2));
    let titles = [
        ("sagittal position c_x", "m"),
        ("lateral position c_y", "m"),
        ("sagittal velocity ċ_x", "m/s"),
        ("lateral velocity ċ_y", "m/s"),
    ];
    // Panel order: x, y (positions), ẋ, ẏ (velocities).
    for (panel, (area, (title, unit))) in panels.iter().zip(titles).enumerate() {
        let ch = [0, 2, 1, 3][panel];
        let values = rows
            .iter()
            .map(|r| r.1[ch])
            .chain(rows.iter().map(|r| r.2[ch]));
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
            (a.0.min(v), a.1.max(v))
        });
        let (lo, hi) = if lo.is_finite() && hi > lo {
            (lo, hi)
        } else {
            (-1.0, 1.0)
        };
        let pad = 0.05 * (hi - lo);
        let t_end = rows.last().map_or(t1, |r| r.0);
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{title} ({unit})"), ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(55)
            .build_cartesian_2d(t0..t_end.max(t0 + 1e-3), (lo - pad)..(hi + pad))
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .light_line_style(WHITE)
            .draw()
            .map_err(plot_error)?;
        chart
            .draw_series(
                rows.iter()
                    .map(|r| Circle::new((r.0, r.1[ch]), 2, OBSERVED.filled())),
            )
            .map_err(plot_error)?;
        // Outliers: beyond the Tukey cut-off of the fitted scale.
        chart
            .draw_series(
                rows.iter()
                    .filter(|r| {
                        ((r.1[ch] - r.2[ch]) / scales[ch]).abs() >= crate::pendulum::TUKEY_C
                    })
                    .map(|r| {
                        Circle::new(
                            (r.0, r.1[ch].clamp(lo - pad, hi + pad)),
                            3,
                            REJECTED.filled(),
                        )
                    }),
            )
            .map_err(plot_error)?;
        for step in &shown {
            let (a, b) = (step.time[0], step.time[1].min(t_end));
            let n = 60;
            let line = (0..=n).map(|i| {
                let t = a + (b - a) * i as f64 / n as f64;
                (t, model(report, step, t)[ch])
            });
            chart
                .draw_series(LineSeries::new(line, FITTED.stroke_width(2)))
                .map_err(plot_error)?;
        }
    }
    let hist_panels = bottom.split_evenly((1, 2));
    for (area, (res, name)) in hist_panels
        .iter()
        .zip(residuals.iter().zip(["position", "velocity"]))
    {
        let bins = 40;
        let width = 8.0 / bins as f64; // −4 … +4 noise scales
        let mut counts = vec![0u32; bins];
        let mut outside = 0usize;
        for r in res {
            let k = ((r + 4.0) / width).floor();
            if k >= 0.0 && (k as usize) < bins {
                counts[k as usize] += 1;
            } else {
                outside += 1;
            }
        }
        let top_count = counts.iter().copied().max().unwrap_or(1).max(1);
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "{name} residuals / noise scale, x and y ({} values, {} beyond ±4)",
                    res.len(),
                    outside
                ),
                ("sans-serif", 15),
            )
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(55)
            .build_cartesian_2d(-4.0f64..4.0, 0u32..(top_count + top_count / 10 + 1))
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc("residual / scale")
            .light_line_style(WHITE)
            .draw()
            .map_err(plot_error)?;
        chart
            .draw_series(counts.iter().enumerate().map(|(k, &n)| {
                let x0 = -4.0 + k as f64 * width;
                Rectangle::new([(x0, 0), (x0 + width, n)], FITTED.mix(0.6).filled())
            }))
            .map_err(plot_error)?;
    }
    root.present().map_err(plot_error)?;
    Ok(())
}
