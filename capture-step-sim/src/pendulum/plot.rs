//! SVG plots of the push experiment (plotters, SVG backend: no system fonts needed).

use super::experiment::{Conditions, Direction, Experiment, Report, TraceSample, WalkerKind};
use capture_step_core::footstep::SagittalStepStrategy;
use plotters::prelude::*;
use std::path::Path;

/// Survival curves of one direction: open loop and capture steps, (push m/s, fraction).
#[derive(Clone, Debug, Default)]
pub struct SurvivalCurves {
    /// Open-loop gait.
    pub open_loop: Vec<(f64, f64)>,
    /// Capture steps.
    pub capture_step: Vec<(f64, f64)>,
    /// The fraction of phases still capturable after the push: the bound for any
    /// controller.
    pub capturable: Vec<(f64, f64)>,
    /// The fraction still capturable by a controller that sees the push only after the
    /// sensor's delay and walks the same gait
    /// ([`Experiment::delay_aware_push_per_phase`]); empty without delay (it would lie
    /// on the capturable curve, one tick apart).
    pub delay_aware: Vec<(f64, f64)>,
}

/// "walking in place" or "walking at V = (x, y, yaw)", with the sensor conditions if
/// any.
fn walking(c: &Conditions) -> String {
    let mut s = if c.command.iter().all(|&v| v == 0.0) {
        "walking in place".to_string()
    } else {
        format!(
            "walking at V = ({}, {}, {})",
            c.command[0], c.command[1], c.command[2]
        )
    };
    if c.latency > 0.0 || c.noise.iter().any(|&n| n > 0.0) {
        s.push_str(&format!(
            ", delay {:.2} s, noise σ {}/{}",
            c.latency, c.noise[0], c.noise[1]
        ));
    }
    s
}

type PlotResult = Result<(), Box<dyn std::error::Error>>;

const OPEN_LOOP: RGBColor = RGBColor(214, 96, 77);
const CAPTURE_STEP: RGBColor = RGBColor(33, 102, 172);
const LIMIT: RGBColor = RGBColor(90, 90, 90);
const DEADBEAT: RGBColor = RGBColor(27, 158, 119);
const DELAY: RGBColor = RGBColor(152, 78, 163);

/// Four panels (forward, backward, left, right): the fraction of the random push phases
/// survived against the push, for both walkers; dashed: the fraction still capturable
/// (no controller can do better), the 95 % line, and where the capturable fraction
/// crosses it (the reported bound); dotted, with sensor delay: the fraction still
/// capturable by a controller with that delay walking the same gait.
pub fn survival(
    path: &Path,
    report: &Report,
    curves: &[(Direction, SurvivalCurves)],
) -> PlotResult {
    let root = SVGBackend::new(path, (1100, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!(
            "Pendulum world: pushes survived ({} random phases, {})",
            report.conditions.phases,
            walking(&report.conditions)
        ),
        ("sans-serif", 22),
    )?;
    let panels = root.split_evenly((2, 2));
    for ((direction, c), area) in curves.iter().zip(panels.iter()) {
        let r = report.get(*direction);
        let x_max = (r.capturability_limit * 1.25).max(0.1);
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "{}: open loop {:.2}, capture steps {:.2}, bound {:.2} m/s",
                    direction.name(),
                    r.open_loop,
                    r.capture_step,
                    r.capturability_limit
                ),
                ("sans-serif", 16),
            )
            .margin(12)
            .x_label_area_size(38)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..x_max, 0.0..1.05)?;
        chart
            .configure_mesh()
            .x_desc("push Δċ (m/s)")
            .y_desc("phases survived")
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        chart.draw_series(DashedLineSeries::new(
            [(0.0, 0.95), (x_max, 0.95)],
            6,
            4,
            LIMIT.stroke_width(1),
        ))?;
        chart.draw_series(DashedLineSeries::new(
            [(r.capturability_limit, 0.0), (r.capturability_limit, 1.05)],
            3,
            5,
            LIMIT.stroke_width(1),
        ))?;
        chart
            .draw_series(DashedLineSeries::new(
                c.capturable.iter().copied(),
                8,
                4,
                LIMIT.stroke_width(2),
            ))?
            .label("still capturable (bound)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], LIMIT.stroke_width(2)));
        if !c.delay_aware.is_empty() {
            chart
                .draw_series(DashedLineSeries::new(
                    c.delay_aware.iter().copied(),
                    2,
                    4,
                    DELAY.stroke_width(2),
                ))?
                .label(format!(
                    "still capturable {:.0} ms late (delay-aware bound {:.2})",
                    report.conditions.latency * 1e3,
                    r.delay_aware_limit
                ))
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], DELAY.stroke_width(2))
                });
        }
        chart
            .draw_series(LineSeries::new(
                c.open_loop.iter().copied(),
                OPEN_LOOP.stroke_width(3),
            ))?
            .label("open loop")
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], OPEN_LOOP.stroke_width(3))
            });
        chart
            .draw_series(LineSeries::new(
                c.capture_step.iter().copied(),
                CAPTURE_STEP.stroke_width(3),
            ))?
            .label("capture steps")
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], CAPTURE_STEP.stroke_width(3))
            });
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(LIMIT)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// One push, up to three walkers: the CoM velocity along the push and the CoM and support
/// foot positions across it, against time. A cross marks a fall.
pub fn recovery(
    path: &Path,
    title: &str,
    axis: usize,
    traces: &[(&str, &[TraceSample])],
) -> PlotResult {
    let root = SVGBackend::new(path, (1100, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    let (top, bottom) = root.split_vertically(340);
    let colors = [OPEN_LOOP, CAPTURE_STEP, DEADBEAT];
    let all = traces.iter().flat_map(|(_, t)| t.iter());
    let (t_min, t_max) = all.clone().fold((f64::MAX, f64::MIN), |(a, b), s| {
        (a.min(s.time), b.max(s.time))
    });
    let (v_min, v_max) = all.clone().fold((f64::MAX, f64::MIN), |(a, b), s| {
        (a.min(s.com_velocity[axis]), b.max(s.com_velocity[axis]))
    });
    let (p_min, p_max) = all.fold((f64::MAX, f64::MIN), |(a, b), s| {
        (
            a.min(s.com_position[axis]).min(s.support_foot[axis]),
            b.max(s.com_position[axis]).max(s.support_foot[axis]),
        )
    });
    let name = if axis == 0 { "sagittal" } else { "lateral" };

    let mut v = ChartBuilder::on(&top)
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(t_min..t_max, (v_min - 0.05)..(v_max + 0.05))?;
    v.configure_mesh()
        .x_desc("time since the push (s)")
        .y_desc(format!("{name} CoM velocity (m/s)"))
        .draw()?;
    let mut p = ChartBuilder::on(&bottom)
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(t_min..t_max, (p_min - 0.05)..(p_max + 0.05))?;
    p.configure_mesh()
        .x_desc("time since the push (s)")
        .y_desc(format!("{name} position (m)"))
        .draw()?;

    for ((label, trace), color) in traces.iter().zip(colors) {
        let alive: Vec<&TraceSample> = trace.iter().take_while(|s| !s.fallen).collect();
        v.draw_series(LineSeries::new(
            alive.iter().map(|s| (s.time, s.com_velocity[axis])),
            color.stroke_width(2),
        ))?
        .label(*label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        p.draw_series(LineSeries::new(
            alive.iter().map(|s| (s.time, s.com_position[axis])),
            color.stroke_width(2),
        ))?
        .label(format!("{label}: CoM"))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        p.draw_series(LineSeries::new(
            alive.iter().map(|s| (s.time, s.support_foot[axis])),
            color.mix(0.6).stroke_width(1),
        ))?
        .label(format!("{label}: support foot"))
        .legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 20, y)], color.mix(0.6).stroke_width(1))
        });
        if let Some(last) = alive.last()
            && trace.iter().any(|s| s.fallen)
        {
            v.draw_series(std::iter::once(Cross::new(
                (last.time, last.com_velocity[axis]),
                8,
                color.stroke_width(3),
            )))?;
            p.draw_series(std::iter::once(Cross::new(
                (last.time, last.com_position[axis]),
                8,
                color.stroke_width(3),
            )))?;
        }
    }
    v.draw_series(DashedLineSeries::new(
        [(0.0, v_min - 0.05), (0.0, v_max + 0.05)],
        4,
        4,
        LIMIT.stroke_width(1),
    ))?;
    v.configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(LIMIT)
        .draw()?;
    p.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(LIMIT)
        .draw()?;
    root.present()?;
    Ok(())
}

/// Writes the main job's outputs into `dir`: `summary.json` (the report's JSON line),
/// `survival.svg` (exact survival fractions every 0.02 m/s, and the capturable fraction),
/// and `recovery_forward.svg` / `recovery_left.svg` (one push between the two walkers'
/// limits, a quarter into a step, also with the sagittal deadbeat extension).
pub fn write_all(e: &Experiment, report: &Report, dir: &Path) -> PlotResult {
    std::fs::create_dir_all(dir)?;
    std::fs::write(dir.join("summary.json"), format!("{}\n", report.to_json()))?;
    let curves: Vec<(Direction, SurvivalCurves)> = std::thread::scope(|s| {
        let handles: Vec<_> = Direction::ALL
            .iter()
            .map(|&d| {
                s.spawn(move || {
                    let max = report.get(d).capturability_limit * 1.25;
                    let curve = |k| e.survival_curve(k, d, 0.02, max).unwrap_or_default();
                    let fraction = |per_phase: &[f64]| -> Vec<(f64, f64)> {
                        let n = per_phase.len().max(1) as f64;
                        (0..=(max / 0.005) as usize)
                            .map(|k| {
                                let m = k as f64 * 0.005;
                                (m, per_phase.iter().filter(|&&p| p >= m).count() as f64 / n)
                            })
                            .collect()
                    };
                    let capturable = fraction(&e.capturable_push_per_phase(d).unwrap_or_default());
                    let delay_aware = if e.sensor.latency_ticks > 0 {
                        fraction(&e.delay_aware_push_per_phase(d).unwrap_or_default())
                    } else {
                        Vec::new()
                    };
                    (
                        d,
                        SurvivalCurves {
                            open_loop: curve(WalkerKind::OpenLoop),
                            capture_step: curve(WalkerKind::CaptureStep),
                            capturable,
                            delay_aware,
                        },
                    )
                })
            })
            .collect();
        handles.into_iter().filter_map(|h| h.join().ok()).collect()
    });
    survival(&dir.join("survival.svg"), report, &curves)?;
    // One push between the two walkers' limits, a quarter into a step.
    let phase = 0.25 * e.cycle_duration() / 2.0;
    for (direction, axis, file) in [
        (Direction::Forward, 0, "recovery_forward.svg"),
        (Direction::Left, 1, "recovery_left.svg"),
    ] {
        let r = report.get(direction);
        let magnitude = 0.5 * (r.open_loop + r.capture_step);
        let open = e.push_trace(WalkerKind::OpenLoop, direction, magnitude, phase, 4.0)?;
        let capture = e.push_trace(WalkerKind::CaptureStep, direction, magnitude, phase, 4.0)?;
        // The same push with the sagittal deadbeat extension (docs/paper-notes.md, N3).
        let mut deadbeat_experiment = e.clone();
        deadbeat_experiment.config.sagittal_step = SagittalStepStrategy::NextStepDeadbeat;
        let deadbeat = deadbeat_experiment.push_trace(
            WalkerKind::CaptureStep,
            direction,
            magnitude,
            phase,
            4.0,
        )?;
        let title = format!(
            "A {magnitude:.2} m/s push {} while {} (x marks a fall)",
            direction.name(),
            walking(&report.conditions)
        );
        recovery(
            &dir.join(file),
            &title,
            axis,
            &[
                ("open loop", &open),
                ("capture steps (Eq. 30)", &capture),
                ("capture steps + deadbeat extension", &deadbeat),
            ],
        )?;
    }
    Ok(())
}
