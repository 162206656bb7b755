//! SVG plots of a MuJoCo run (plotters' SVG backend: text is written as SVG `<text>`,
//! so no system fonts are needed — the pendulum world's plots do the same).
//!
//! [`write_walk_plots`] writes three files into a folder:
//! - `top_view.svg`: the true CoM path and the footsteps (true ankle positions of the
//!   new support foot at every ground-truth support exchange), world frame;
//! - `time_traces.svg`: over time, the lateral and sagittal CoM (measured, filtered,
//!   support-foot frame), the ZMP offset Z, Z_x against the true centre of pressure,
//!   the swing amplitude A, and the command;
//!   thin grey lines mark the support exchanges state estimation reported;
//! - `com_lateral.svg`: a Fig. 5-style lateral CoM trajectory over a few steps: measured
//!   and filtered against the LIPM reference (the nominal orbit through the nominal
//!   exchange state s, `telemetry.nominal`, at the nominal step time left).

use crate::error::SimError;
use crate::log::LogRow;
use capture_step_core::Mode;
use capture_step_core::footstep::lipm;
use capture_step_core::types::Zmp;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::ops::Range;
use std::path::{Path, PathBuf};

const BLUE: RGBColor = RGBColor(33, 102, 172);
const RED: RGBColor = RGBColor(214, 96, 77);
const GREEN: RGBColor = RGBColor(27, 158, 119);
const GREY: RGBColor = RGBColor(150, 150, 150);
const DARK: RGBColor = RGBColor(60, 60, 60);
const ORANGE: RGBColor = RGBColor(230, 145, 30);

fn plot_error(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(format!("plotting failed: {e}")),
    }
}

/// The range of `values` with a margin (at least `min_span` wide).
fn span(values: impl Iterator<Item = f64>, min_span: f64) -> Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return -min_span / 2.0..min_span / 2.0;
    }
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo)).max(0.5 * min_span) * 1.08;
    mid - half..mid + half
}

/// Writes the three plots of `log` into `dir` (created if missing); `title` heads each
/// (robot, command, seed). Returns the files written.
pub fn write_walk_plots(
    dir: &Path,
    log: &[LogRow],
    title: &str,
    pendulum_constant: f32,
) -> Result<Vec<PathBuf>, SimError> {
    std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    if log.len() < 2 {
        return Err(SimError::Scenario(
            "the run has fewer than two ticks: nothing to plot".into(),
        ));
    }
    let top = dir.join("top_view.svg");
    top_view(&top, log, title).map_err(|e| plot_error(&top, e))?;
    let traces = dir.join("time_traces.svg");
    time_traces(&traces, log, title).map_err(|e| plot_error(&traces, e))?;
    let lateral = dir.join("com_lateral.svg");
    com_lateral(&lateral, log, title, pendulum_constant).map_err(|e| plot_error(&lateral, e))?;
    Ok(vec![top, traces, lateral])
}

type PlotResult = Result<(), Box<dyn std::error::Error>>;

fn legend_line(color: RGBColor, width: u32) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(width))
}

fn top_view(path: &Path, log: &[LogRow], title: &str) -> PlotResult {
    let root = SVGBackend::new(path, (900, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(&format!("Top view — {title}"), ("sans-serif", 20))?;
    // Footsteps: the new support foot at each ground-truth exchange (and the start).
    let mut steps: Vec<(f64, f64, bool)> = Vec::new();
    for (i, pair) in log.windows(2).enumerate() {
        if i == 0 || pair[0].truth.support != pair[1].truth.support {
            let t = &pair[1].truth;
            let right = t.support > 0.0;
            let xy = t.foot_xy[usize::from(right)];
            steps.push((xy[0], xy[1], right));
        }
    }
    let xs = log
        .iter()
        .map(|r| r.truth.com[0])
        .chain(steps.iter().map(|s| s.0));
    let ys = log
        .iter()
        .map(|r| r.truth.com[1])
        .chain(steps.iter().map(|s| s.1));
    let (mut x, mut y) = (span(xs, 0.4), span(ys, 0.4));
    // Equal scales on both axes (the plot area is about square).
    let (wx, wy) = (x.end - x.start, y.end - y.start);
    if wx > wy {
        let m = 0.5 * (y.start + y.end);
        y = m - wx / 2.0..m + wx / 2.0;
    } else {
        let m = 0.5 * (x.start + x.end);
        x = m - wy / 2.0..m + wy / 2.0;
    }
    let mut chart = ChartBuilder::on(&root)
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc("world x (m)")
        .y_desc("world y (m)")
        .draw()?;
    chart
        .draw_series(LineSeries::new(
            log.iter().map(|r| (r.truth.com[0], r.truth.com[1])),
            BLUE.stroke_width(2),
        ))?
        .label("CoM (ground truth)")
        .legend(legend_line(BLUE, 2));
    chart
        .draw_series(
            steps
                .iter()
                .filter(|s| !s.2)
                .map(|s| Circle::new((s.0, s.1), 4, GREEN.filled())),
        )?
        .label("left footstep (ankle at exchange)")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, GREEN.filled()));
    chart
        .draw_series(
            steps
                .iter()
                .filter(|s| s.2)
                .map(|s| Circle::new((s.0, s.1), 4, RED.filled())),
        )?
        .label("right footstep (ankle at exchange)")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, RED.filled()));
    if let (Some(first), Some(last)) = (log.first(), log.last()) {
        chart
            .draw_series(std::iter::once(TriangleMarker::new(
                (first.truth.com[0], first.truth.com[1]),
                7,
                DARK.filled(),
            )))?
            .label("start")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, DARK.filled()));
        chart
            .draw_series(std::iter::once(Cross::new(
                (last.truth.com[0], last.truth.com[1]),
                7,
                DARK.stroke_width(2),
            )))?
            .label("end")
            .legend(|(x, y)| Cross::new((x + 10, y), 6, DARK.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(GREY)
        .draw()?;
    root.present()?;
    Ok(())
}

/// The times at which state estimation reported a support exchange.
fn estimated_exchanges(log: &[LogRow]) -> Vec<f64> {
    log.windows(2)
        .filter(|p| p[0].telemetry.support != p[1].telemetry.support)
        .map(|p| p[1].time)
        .collect()
}

type Series<'a> = (&'a str, RGBColor, Box<dyn Fn(&LogRow) -> f64 + 'a>);

fn panel(
    area: &DrawingArea<SVGBackend, Shift>,
    log: &[LogRow],
    exchanges: &[f64],
    y_desc: &str,
    series: Vec<Series>,
    min_span: f64,
    mark: Option<(f64, f64)>,
) -> PlotResult {
    let t = span(log.iter().map(|r| r.time), 1.0);
    let t = log.first().map_or(t.start, |r| r.time)..log.last().map_or(t.end, |r| r.time);
    let y = span(
        series.iter().flat_map(|(_, _, f)| log.iter().map(f)),
        min_span,
    );
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(64)
        .build_cartesian_2d(t, y.clone())?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_desc)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    if let Some((t0, t1)) = mark {
        chart.draw_series(std::iter::once(Rectangle::new(
            [(t0, y.start), (t1, y.end)],
            RED.mix(0.25).filled(),
        )))?;
    }
    if exchanges.len() < 400 {
        chart.draw_series(exchanges.iter().map(|&te| {
            PathElement::new(
                vec![(te, y.start), (te, y.end)],
                GREY.mix(0.35).stroke_width(1),
            )
        }))?;
    }
    for (label, color, f) in series {
        chart
            .draw_series(LineSeries::new(
                log.iter()
                    .map(|r| (r.time, f(r)))
                    .filter(|(_, v)| v.is_finite()),
                color.stroke_width(1),
            ))?
            .label(label)
            .legend(legend_line(color, 2));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(GREY)
        .draw()?;
    Ok(())
}

fn time_traces(path: &Path, log: &[LogRow], title: &str) -> PlotResult {
    let root = SVGBackend::new(path, (1200, 1500)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!("Time traces — {title} (grey lines: support exchanges, state estimation)"),
        ("sans-serif", 18),
    )?;
    let panels = root.split_evenly((6, 1));
    let ex = estimated_exchanges(log);
    let f = |g: fn(&LogRow) -> f32| -> Box<dyn Fn(&LogRow) -> f64> {
        Box::new(move |r| f64::from(g(r)))
    };
    let rows: [(&str, Vec<Series>, f64); 6] = [
        (
            "lateral CoM y (m, support frame)",
            vec![
                ("measured", BLUE, f(|r| r.telemetry.com_measured.y)),
                ("filtered", RED, f(|r| r.telemetry.com_filtered.y)),
            ],
            0.1,
        ),
        (
            "sagittal CoM x (m, support frame)",
            vec![
                ("measured", BLUE, f(|r| r.telemetry.com_measured.x)),
                ("filtered", RED, f(|r| r.telemetry.com_filtered.x)),
            ],
            0.1,
        ),
        (
            "ZMP offset Z (m, support frame)",
            vec![
                ("Z_x", BLUE, f(|r| r.telemetry.zmp.x)),
                ("Z_y", RED, f(|r| r.telemetry.zmp.y)),
            ],
            0.02,
        ),
        (
            "sagittal: Z_x and the true CoP (m, support frame)",
            vec![
                ("Z_x (the model's)", BLUE, f(|r| r.telemetry.zmp.x)),
                (
                    "true centre of pressure x",
                    DARK,
                    Box::new(|r: &LogRow| r.truth.cop_in_support.map_or(f64::NAN, |c| c[0])),
                ),
            ],
            0.02,
        ),
        (
            "swing amplitude A (1)",
            vec![
                ("A_x", BLUE, f(|r| r.telemetry.amplitude.x)),
                ("A_y", RED, f(|r| r.telemetry.amplitude.y)),
                ("A_yaw", GREEN, f(|r| r.telemetry.amplitude.yaw)),
            ],
            0.5,
        ),
        (
            "command V (1) and support (±1)",
            vec![
                ("V_x", BLUE, f(|r| r.telemetry.command.x)),
                ("V_y", RED, f(|r| r.telemetry.command.y)),
                ("V_yaw", GREEN, f(|r| r.telemetry.command.yaw)),
                (
                    "true support ×0.2 (+ right)",
                    ORANGE,
                    Box::new(|r: &LogRow| 0.2 * f64::from(r.truth.support)),
                ),
            ],
            0.5,
        ),
    ];
    for (area, (desc, series, min_span)) in panels.iter().zip(rows) {
        panel(area, log, &ex, desc, series, min_span, None)?;
    }
    root.present()?;
    Ok(())
}

/// Fig. 14-style traces through a push: from 1 s before it to the end of the run, the
/// lateral and sagittal CoM (measured, filtered; support frame), the ZMP offset Z, the
/// true centre of pressure, the swing amplitude A and the true trunk tilt, with the pulse shaded red and the support
/// exchanges state estimation reported as grey lines.
pub fn write_push_traces(
    path: &Path,
    log: &[LogRow],
    title: &str,
    applied: &crate::push::AppliedPush,
) -> Result<(), SimError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let window: Vec<LogRow> = log
        .iter()
        .filter(|r| r.time >= applied.time_s - 1.0)
        .copied()
        .collect();
    if window.len() < 2 {
        return Err(SimError::Scenario(
            "the run has fewer than two ticks around the push: nothing to plot".into(),
        ));
    }
    push_traces(path, &window, title, applied).map_err(|e| plot_error(path, e))
}

fn push_traces(
    path: &Path,
    log: &[LogRow],
    title: &str,
    applied: &crate::push::AppliedPush,
) -> PlotResult {
    let root = SVGBackend::new(path, (1200, 1500)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!("Through the push — {title} (red: the pulse; grey: support exchanges)"),
        ("sans-serif", 18),
    )?;
    let panels = root.split_evenly((6, 1));
    let ex = estimated_exchanges(log);
    let f = |g: fn(&LogRow) -> f32| -> Box<dyn Fn(&LogRow) -> f64> {
        Box::new(move |r| f64::from(g(r)))
    };
    let rows: [(&str, Vec<Series>, f64); 6] = [
        (
            "lateral CoM y (m, support frame)",
            vec![
                ("measured", BLUE, f(|r| r.telemetry.com_measured.y)),
                ("filtered", RED, f(|r| r.telemetry.com_filtered.y)),
            ],
            0.1,
        ),
        (
            "sagittal CoM x (m, support frame)",
            vec![
                ("measured", BLUE, f(|r| r.telemetry.com_measured.x)),
                ("filtered", RED, f(|r| r.telemetry.com_filtered.x)),
            ],
            0.1,
        ),
        (
            "ZMP offset Z (m, support frame)",
            vec![
                ("Z_x", BLUE, f(|r| r.telemetry.zmp.x)),
                ("Z_y", RED, f(|r| r.telemetry.zmp.y)),
            ],
            0.02,
        ),
        (
            "the true centre of pressure (m, support frame)",
            vec![
                (
                    "CoP x",
                    BLUE,
                    Box::new(|r: &LogRow| r.truth.cop_in_support.map_or(f64::NAN, |c| c[0])),
                ),
                (
                    "CoP y",
                    RED,
                    Box::new(|r: &LogRow| r.truth.cop_in_support.map_or(f64::NAN, |c| c[1])),
                ),
            ],
            0.02,
        ),
        (
            "swing amplitude A (1)",
            vec![
                ("A_x", BLUE, f(|r| r.telemetry.amplitude.x)),
                ("A_y", RED, f(|r| r.telemetry.amplitude.y)),
                ("A_yaw", GREEN, f(|r| r.telemetry.amplitude.yaw)),
            ],
            0.5,
        ),
        (
            "true trunk tilt (rad) and support (±1)",
            vec![
                ("tilt", DARK, Box::new(|r: &LogRow| r.truth.tilt)),
                (
                    "true support ×0.05 (+ right)",
                    ORANGE,
                    Box::new(|r: &LogRow| 0.05 * f64::from(r.truth.support)),
                ),
            ],
            0.2,
        ),
    ];
    let mark = Some((applied.time_s, applied.end_s));
    for (area, (desc, series, min_span)) in panels.iter().zip(rows) {
        panel(area, log, &ex, desc, series, min_span, mark)?;
    }
    root.present()?;
    Ok(())
}

/// The Fig. 5-style window: 4 s from 2 s after the gait first reaches mode `walking`
/// (or the whole run if it never does or is shorter).
fn fig5_window(log: &[LogRow]) -> &[LogRow] {
    let Some(start) = log.iter().position(|r| r.telemetry.mode == Mode::Walking) else {
        return log;
    };
    let t0 = log[start].time + 2.0;
    let from = log.iter().position(|r| r.time >= t0).unwrap_or(start);
    let to = log
        .iter()
        .position(|r| r.time >= log[from].time + 4.0)
        .unwrap_or(log.len());
    if to - from < 2 {
        &log[start..]
    } else {
        &log[from..to]
    }
}

fn com_lateral(path: &Path, log: &[LogRow], title: &str, c: f32) -> PlotResult {
    let window = fig5_window(log);
    let root = SVGBackend::new(path, (1100, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!("Lateral CoM trajectory (cf. paper Fig. 5) — {title}"),
        ("sans-serif", 18),
    )?;
    // The LIPM reference: the nominal orbit through the nominal exchange state s at the
    // nominal step time left r, evaluated now: predict(C, s, Z = 0, −r).
    let reference = |r: &LogRow| -> f64 {
        let t = &r.telemetry;
        f64::from(
            lipm::predict(
                lipm::PendulumConstants::uniform(c),
                &t.nominal,
                &Zmp::default(),
                -t.nominal_step_time,
            )
            .y,
        )
    };
    let measured = |r: &LogRow| f64::from(r.telemetry.com_measured.y);
    let filtered = |r: &LogRow| f64::from(r.telemetry.com_filtered.y);
    let ys = window
        .iter()
        .flat_map(|r| [measured(r), filtered(r), reference(r)]);
    let y = span(ys, 0.1);
    let t = window.first().map_or(0.0, |r| r.time)..window.last().map_or(1.0, |r| r.time);
    let mut chart = ChartBuilder::on(&root)
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(t, y.clone())?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("lateral CoM y in the support-foot frame (m)")
        .draw()?;
    // One polyline per step (the support frame jumps at an exchange).
    let mut steps: Vec<&[LogRow]> = Vec::new();
    let mut begin = 0;
    for i in 1..=window.len() {
        if i == window.len() || window[i].telemetry.support != window[i - 1].telemetry.support {
            steps.push(&window[begin..i]);
            begin = i;
        }
    }
    type Line<'a> = (&'a str, RGBColor, u32, &'a dyn Fn(&LogRow) -> f64);
    let lines: [Line; 3] = [
        ("LIPM reference (nominal orbit)", DARK, 2, &reference),
        ("measured (state estimation)", BLUE, 2, &measured),
        ("filtered", RED, 1, &filtered),
    ];
    for (label, color, width, f) in lines {
        for (k, step) in steps.iter().enumerate() {
            let s = chart.draw_series(LineSeries::new(
                step.iter().map(|r| (r.time, f(r))),
                color.stroke_width(width),
            ))?;
            if k == 0 {
                s.label(label).legend(legend_line(color, width));
            }
        }
    }
    for w in window.windows(2) {
        if w[0].telemetry.support != w[1].telemetry.support {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(w[1].time, y.start), (w[1].time, y.end)],
                GREY.mix(0.4).stroke_width(1),
            )))?;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(GREY)
        .draw()?;
    root.present()?;
    Ok(())
}

/// Fig. 12-style stability maps from random pushes: the CoM state at each push
/// (ground truth relative to the support ankle, trunk heading frame), sagittal
/// (x, ẋ) and lateral (y, ẏ), open loop and capture steps side by side; filled circles
/// survived the window, crosses fell.
pub fn write_stability_map(
    path: &Path,
    stats: &crate::push::Stats,
    robot: &str,
) -> Result<(), SimError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    stability_map(path, stats, robot).map_err(|e| plot_error(path, e))
}

type OutcomeOf = fn(&crate::push::StatsEntry) -> &crate::push::PushOutcome;

fn stability_map(path: &Path, stats: &crate::push::Stats, robot: &str) -> PlotResult {
    let root = SVGBackend::new(path, (1200, 1000)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!(
            "CoM state at the push (ground truth, support-ankle frame) — {robot}, {} random pushes, seed {}",
            stats.entries.len(),
            stats.settings.seed
        ),
        ("sans-serif", 18),
    )?;
    let areas = root.split_evenly((2, 2));
    let modes: [(&str, OutcomeOf); 2] = [
        ("open loop", |e| &e.open_loop),
        ("capture steps", |e| &e.capture_step),
    ];
    for (row, axis) in ["sagittal", "lateral"].iter().enumerate() {
        let pick = |c: &crate::push::CoM| {
            if row == 0 { (c.x, c.vx) } else { (c.y, c.vy) }
        };
        let all: Vec<(f64, f64)> = stats
            .entries
            .iter()
            .flat_map(|e| [&e.open_loop, &e.capture_step])
            .filter_map(|o| o.applied.map(|a| pick(&a.com_truth)))
            .collect();
        let xr = span(all.iter().map(|p| p.0), 0.1);
        let yr = span(all.iter().map(|p| p.1), 0.2);
        for (col, (name, get)) in modes.iter().enumerate() {
            let outcomes: Vec<&crate::push::PushOutcome> = stats.entries.iter().map(get).collect();
            let applied = outcomes.iter().filter(|o| o.applied.is_some()).count();
            let falls = outcomes.iter().filter(|o| o.fell_after_push).count();
            let Some(area) = areas.get(row * 2 + col) else {
                continue;
            };
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("{axis}, {name}: {falls} falls in {applied} pushes"),
                    ("sans-serif", 16),
                )
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(56)
                .build_cartesian_2d(xr.clone(), yr.clone())?;
            let (xd, yd) = if row == 0 {
                ("CoM x (m)", "CoM vx (m/s)")
            } else {
                ("CoM y (m)", "CoM vy (m/s)")
            };
            chart.configure_mesh().x_desc(xd).y_desc(yd).draw()?;
            let points = |fell: bool| {
                outcomes
                    .iter()
                    .filter(move |o| o.fell_after_push == fell)
                    .filter_map(|o| o.applied.map(|a| pick(&a.com_truth)))
                    .collect::<Vec<_>>()
            };
            chart
                .draw_series(
                    points(false)
                        .into_iter()
                        .map(|p| Circle::new(p, 3, GREEN.filled())),
                )?
                .label("survived")
                .legend(|(x, y)| Circle::new((x + 10, y), 3, GREEN.filled()));
            chart
                .draw_series(
                    points(true)
                        .into_iter()
                        .map(|p| Cross::new(p, 4, RED.stroke_width(2))),
                )?
                .label("fell")
                .legend(|(x, y)| Cross::new((x + 10, y), 4, RED.stroke_width(2)));
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(GREY)
                .draw()?;
        }
    }
    root.present()?;
    Ok(())
}

fn threshold_text(t: Option<f64>) -> String {
    t.map_or("– (undisturbed runs all fell)".to_string(), |v| {
        format!("{v:.2} N·s")
    })
}

/// Survival against impulse per direction from a sweep: the fraction of the counted
/// phases that survived at each scanned level, open loop and capture steps, with the
/// survival threshold as a grey line.
pub fn write_survival_plot(
    path: &Path,
    sweep: &crate::push::Sweep,
    robot: &str,
) -> Result<(), SimError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    survival_plot(path, sweep, robot).map_err(|e| plot_error(path, e))
}

fn survival_plot(path: &Path, sweep: &crate::push::Sweep, robot: &str) -> PlotResult {
    let root = SVGBackend::new(path, (1100, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let s = &sweep.settings;
    let root = root.titled(
        &format!(
            "Survival vs impulse — {robot}, command ({}, {}, {}), {} phases, seed {}",
            s.command[0], s.command[1], s.command[2], s.phases, s.seed
        ),
        ("sans-serif", 18),
    )?;
    let areas = root.split_evenly((2, 2));
    let max_i = sweep
        .curves
        .iter()
        .flat_map(|(_, a, b)| a.levels.iter().chain(b.levels.iter()))
        .map(|l| l.impulse_ns)
        .fold(s.resolution, f64::max);
    for ((name, open, closed), area) in sweep.curves.iter().zip(areas.iter()) {
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "push {name}: open loop {}, capture steps {}",
                    threshold_text(open.threshold_ns),
                    threshold_text(closed.threshold_ns)
                ),
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..max_i * 1.05, 0.0..1.05)?;
        chart
            .configure_mesh()
            .x_desc("impulse (N·s)")
            .y_desc("fraction of phases survived")
            .draw()?;
        chart.draw_series(LineSeries::new(
            [(0.0, s.threshold), (max_i * 1.05, s.threshold)],
            GREY.stroke_width(1),
        ))?;
        for (curve, color, label) in [(open, ORANGE, "open loop"), (closed, BLUE, "capture steps")]
        {
            let pts: Vec<(f64, f64)> = curve
                .levels
                .iter()
                .map(|l| (l.impulse_ns, l.fraction))
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))?
                .label(label)
                .legend(legend_line(color, 2));
            chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 3, color.filled())))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(GREY)
            .draw()?;
    }
    root.present()?;
    Ok(())
}
