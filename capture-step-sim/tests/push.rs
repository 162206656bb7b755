//! Pushes (issue 11): a zero push changes nothing, a push delivers its impulse (checked
//! through MuJoCo's own momentum), a huge push fells the robot, the sweep and the random
//! pushes are deterministic across thread counts, the sweep JSON has exactly its keys,
//! a run paused at its trigger and continued is the run simulated in one go, and a
//! sweep's levels, counts and thresholds recount with plain push runs.
#![cfg(feature = "mujoco")]

mod common;

use capture_step_sim::Robot;
use capture_step_sim::push::{
    PausedPush, Provenance, Push, StatsSettings, SweepSettings, Trigger, push_run, push_stats,
    sweep, sweep_summary,
};
use capture_step_sim::schedule::Schedule;
use capture_step_sim::sim::{Scenario, run_pushed, run_schedule};
use capture_step_sim::survey::thread_pool;

fn robot() -> Robot {
    Robot::load(common::robot_dir()).expect("loads")
}

#[test]
fn a_push_of_zero_changes_nothing() {
    let robot = robot();
    let scenario = Scenario::walk([0.0, 0.0, 0.0], 5.0);
    let schedule = Schedule::single(scenario.stand_time, scenario.command);
    let plain = run_schedule(&robot, &scenario, Some(&schedule), 3, |_, _| Ok(())).expect("runs");
    // Backwards (a negative cosine: −0.0 force components) and observed past the end.
    let mut push = Push::new(180.0, 0.0, Trigger::At(3.0));
    push.observe = 10.0;
    let pushed = run_pushed(
        &robot,
        &scenario,
        Some(&schedule),
        Some(&push),
        3,
        |_, _| Ok(()),
    )
    .expect("runs");
    let applied = pushed.push.expect("the push was applied");
    assert!((applied.time_s - 3.0).abs() < 1e-9, "{applied:?}");
    assert_eq!(plain.log.len(), pushed.log.len());
    for (a, b) in plain.log.iter().zip(&pushed.log) {
        assert_eq!(a.record(), b.record(), "at t = {}", a.time);
    }
}

/// The whole robot's linear momentum (MuJoCo's subtree CoM velocity of the world body
/// times the total mass) at every tick.
fn momentum_trace(robot: &Robot, push: Option<&Push>) -> Vec<(f64, [f64; 3])> {
    let mass = robot.model.body_subtreemass()[0];
    let mut trace = Vec::new();
    let scenario = Scenario::stand(2.5);
    run_pushed(robot, &scenario, None, push, 1, |data, time| {
        data.subtree_vel();
        let v = data.subtree_linvel()[0];
        trace.push((time, [mass * v[0], mass * v[1], mass * v[2]]));
        Ok(())
    })
    .expect("runs");
    trace
}

#[test]
fn a_push_delivers_its_impulse() {
    // Standing (both feet on the ground, so the ground's friction also acts: the check
    // is the momentum change relative to the same run unpushed, over the pulse).
    let robot = robot();
    // Measured (relative error): 0.1 s pulses 3 %, 21 %, 18 % (front, left, 225°: the
    // wide stance's feet resist sideways most); 20 ms pulses 4 %, 7 %, 6 %. The ground
    // only ever takes momentum away (|Δp| ≤ the impulse), and less the shorter the pulse.
    let cases = [
        (0.0, 3.0, 0.1, 0.3),
        (90.0, 3.0, 0.1, 0.3),
        (225.0, 2.0, 0.1, 0.3),
        (0.0, 3.0, 0.02, 0.1),
        (90.0, 3.0, 0.02, 0.1),
        (225.0, 2.0, 0.02, 0.1),
    ];
    for (direction, impulse, duration, tolerance) in cases {
        let push = Push {
            duration,
            ..Push::new(direction, impulse, Trigger::At(2.0))
        };
        let pushed = momentum_trace(&robot, Some(&push));
        let plain = momentum_trace(&robot, None);
        let at = |trace: &[(f64, [f64; 3])], t: f64| {
            trace
                .iter()
                .find(|(time, _)| (time - t).abs() < 1e-6)
                .map(|(_, p)| *p)
                .expect("a tick at that time")
        };
        let delta = |trace: &[(f64, [f64; 3])]| {
            let (a, b) = (at(trace, 2.0), at(trace, 2.0 + duration));
            [b[0] - a[0], b[1] - a[1]]
        };
        let (dp, d0) = (delta(&pushed), delta(&plain));
        let measured = [dp[0] - d0[0], dp[1] - d0[1]];
        let a = f64::to_radians(direction);
        let expected = [impulse * libm::cos(a), impulse * libm::sin(a)];
        let error = libm::hypot(measured[0] - expected[0], measured[1] - expected[1]);
        let along = (measured[0] * expected[0] + measured[1] * expected[1]) / impulse;
        assert!(
            error < tolerance * impulse && along <= 1.02 * impulse,
            "push {direction}°, {impulse} N·s over {duration} s: momentum change {measured:?}, expected {expected:?}"
        );
    }
}

#[test]
fn a_huge_push_fells_the_robot_and_is_reported_as_a_fall() {
    let robot = robot();
    let push = Push::new(0.0, 40.0, Trigger::At(3.0));
    let (outcome, _) = push_run(&robot, [0.0, 0.0, 0.0], true, &push, 3).expect("runs");
    assert!(outcome.applied.is_some());
    assert!(outcome.fell && outcome.fell_after_push, "{outcome:?}");
    assert!(!outcome.fell_before_push && !outcome.recovered);
    let after = outcome.fall_after_s.expect("fall time");
    assert!(after > 0.0 && after < 2.0, "{outcome:?}");
}

#[test]
fn a_phase_trigger_pushes_at_that_phase() {
    let robot = robot();
    let push = Push::new(
        90.0,
        0.0,
        Trigger::Phase {
            phase: 1.0,
            after: 3.0,
        },
    );
    let (outcome, _) = push_run(&robot, [0.0, 0.0, 0.0], true, &push, 3).expect("runs");
    let a = outcome.applied.expect("applied");
    assert!(a.time_s >= 3.0 && a.time_s < 3.0 + 2.0, "{a:?}");
    // The first tick past the crossing: within one tick's phase advance (< 0.2 rad).
    assert!(a.phase >= 1.0 && a.phase < 1.2, "{a:?}");
}

/// The sweep's shortcut against the plain run: a push run paused at its trigger tick
/// (MuJoCo's data copied with `mj_copyData`, the controller, sensor noise, delays and
/// logs cloned) and continued with a direction and impulse gives the same outcome and
/// the same log, bit for bit, as `push_run` with that push from t = 0 — open loop and
/// capture steps, four directions, impulses that are survived and one that fells the
/// robot, and a paused run continued twice (the copy leaves the original untouched).
#[test]
fn a_paused_push_continues_as_the_run_in_one_go() {
    let robot = robot();
    let trigger = Trigger::Phase {
        phase: 0.5,
        after: 2.0,
    };
    let mut template = Push::new(0.0, 0.0, trigger);
    template.observe = 1.5;
    let mut fell = 0;
    for closed in [false, true] {
        let paused = PausedPush::new(&robot, [0.2, 0.0, 0.0], closed, &template, 4).expect("runs");
        assert!(paused.triggered());
        for (direction, impulse) in [
            (0.0, 0.0),
            (90.0, 1.0),
            (180.0, 2.5),
            (270.0, 30.0),
            (90.0, 1.0),
        ] {
            let push = Push {
                direction_deg: direction,
                impulse,
                ..template
            };
            let (a, ra) = paused.finish(direction, impulse).expect("continues");
            let (b, rb) = push_run(&robot, [0.2, 0.0, 0.0], closed, &push, 4).expect("runs");
            assert_eq!(a, b, "closed {closed}, {direction}°, {impulse} N·s");
            assert_eq!(ra.push, rb.push);
            assert_eq!(ra.log.len(), rb.log.len());
            for (x, y) in ra.log.iter().zip(&rb.log) {
                assert_eq!(x.record(), y.record(), "at t = {}", x.time);
            }
            fell += usize::from(a.fell);
        }
    }
    // The 30 N·s push fells both (so a fall's path is compared too); the others not all.
    assert!((2..10).contains(&fell), "{fell} falls");
}

fn tiny_sweep() -> SweepSettings {
    SweepSettings {
        command: [0.0, 0.0, 0.0],
        phases: 2,
        duration: 0.1,
        resolution: 1.5,
        coarse_resolution: 1.5,
        max_impulse: 3.0,
        after: 3.0,
        observe: 1.0,
        threshold: 0.9,
        seed: 3,
    }
}

#[test]
fn a_sweep_is_the_same_on_one_and_two_threads_and_its_json_has_exactly_the_keys() {
    let robot = robot();
    let settings = tiny_sweep();
    let one = sweep(&robot, &settings, &thread_pool(1).expect("pool"), false).expect("runs");
    let two = sweep(&robot, &settings, &thread_pool(2).expect("pool"), false).expect("runs");
    assert_eq!(one, two);
    let provenance = Provenance {
        config: "config.toml".into(),
        overrides: None,
        fitted: false,
        fitted_from: None,
    };
    let a = serde_json::to_string(&sweep_summary("r", &one, &provenance)).expect("json");
    let b = serde_json::to_string(&sweep_summary("r", &two, &provenance)).expect("json");
    assert_eq!(a, b);
    let value: serde_json::Value = serde_json::from_str(&a).expect("parses");
    let object = value.as_object().expect("an object");
    let mut keys: Vec<&str> = object.keys().map(String::as_str).collect();
    keys.sort_unstable();
    assert_eq!(keys, ["back", "conditions", "front", "left", "right"]);
    for d in ["front", "back", "left", "right"] {
        let inner = object[d].as_object().expect("direction object");
        let mut k: Vec<&str> = inner.keys().map(String::as_str).collect();
        k.sort_unstable();
        assert_eq!(k, ["capture_step_ns", "open_loop_ns"], "{d}");
        for v in inner.values() {
            assert!(
                v.is_null() || v.as_f64().is_some_and(|f| f >= 0.0),
                "{d}: {v}"
            );
        }
    }
    let c = &object["conditions"];
    for k in [
        "robot",
        "command",
        "phases",
        "duration_s",
        "resolution_ns",
        "seed",
        "parameters",
        "survival_threshold",
        "undisturbed_survived",
    ] {
        assert!(c.get(k).is_some(), "conditions.{k} missing: {c}");
    }
    assert_eq!(one.curves.len(), 4);
}

/// The sweep's bookkeeping against brute force: every scanned level of every curve
/// recounted with `push_run` from t = 0 at the documented phases −π + 2πk/N (a phase
/// counts when its undisturbed run got the push and did not fall), and each threshold
/// checked for what the docs promise of the coarse-then-fine scan: every scanned level
/// at or below it passed, every coarse level at or below it was scanned, and the level
/// just above it was scanned and failed (or it is the top of the grid).
#[test]
fn a_sweep_recounts_with_plain_push_runs() {
    let robot = robot();
    // Fine levels 1.5 … 9 N·s, coarse 3, 6, 9, with a 2.5 s window: on the shipped robot
    // some levels pass, some fail, some phases survive and others not, the two modes
    // differ in some direction, and a fine level between coarse ones is scanned.
    let settings = SweepSettings {
        resolution: 1.5,
        coarse_resolution: 3.0,
        max_impulse: 9.0,
        observe: 2.5,
        ..tiny_sweep()
    };
    let result = sweep(&robot, &settings, &thread_pool(2).expect("pool"), false).expect("runs");
    let n = settings.phases;
    let push_at = |direction: f64, impulse: f64, k: usize| Push {
        direction_deg: direction,
        impulse,
        duration: settings.duration,
        trigger: Trigger::Phase {
            phase: -std::f64::consts::PI + std::f64::consts::TAU * k as f64 / n as f64,
            after: settings.after,
        },
        observe: settings.observe,
    };
    let survives = |closed: bool, direction: f64, impulse: f64, k: usize| {
        let (o, _) = push_run(
            &robot,
            settings.command,
            closed,
            &push_at(direction, impulse, k),
            settings.seed,
        )
        .expect("runs");
        o.applied.is_some() && !o.fell
    };
    let grid: Vec<f64> = (1..=6).map(|i| i as f64 * 1.5).collect();
    let coarse = |impulse: f64| ((impulse / 3.0).round() * 3.0 - impulse).abs() < 1e-9;
    let (mut levels_checked, mut fine_levels) = (0, 0);
    for (closed, baseline) in [
        (false, &result.baseline_open_loop),
        (true, &result.baseline_capture_step),
    ] {
        let counted: Vec<usize> = (0..n).filter(|&k| survives(closed, 0.0, 0.0, k)).collect();
        let want: Vec<bool> = (0..n).map(|k| counted.contains(&k)).collect();
        assert_eq!(baseline.per_phase, want, "closed {closed}");
        for (d, (name, open, capture)) in result.curves.iter().enumerate() {
            let direction = [0.0, 180.0, 90.0, 270.0][d];
            let curve = if closed { capture } else { open };
            if counted.is_empty() {
                assert!(curve.levels.is_empty() && curve.threshold_ns.is_none());
                continue;
            }
            let mut passed = Vec::new();
            for level in &curve.levels {
                let impulse = level.impulse_ns;
                assert!(
                    grid.iter().any(|g| (g - impulse).abs() < 1e-9),
                    "{name}: {impulse} off the grid"
                );
                // Every phase's outcome, recounted from t = 0 (None: not counted).
                let per_phase: Vec<Option<bool>> = (0..n)
                    .map(|k| {
                        counted
                            .contains(&k)
                            .then(|| survives(closed, direction, impulse, k))
                    })
                    .collect();
                assert_eq!(
                    level.per_phase, per_phase,
                    "{name}, closed {closed}, {impulse} N·s: per phase"
                );
                let survived = per_phase.iter().filter(|o| **o == Some(true)).count();
                assert_eq!(
                    (level.counted, level.survived),
                    (counted.len(), survived),
                    "{name}, closed {closed}, {impulse} N·s"
                );
                levels_checked += 1;
                fine_levels += usize::from(!coarse(impulse));
                passed.push((
                    impulse,
                    survived as f64 >= settings.threshold * counted.len() as f64 - 1e-9,
                ));
            }
            assert!(
                passed.windows(2).all(|w| w[0].0 < w[1].0),
                "{name}: levels not in impulse order, or repeated"
            );
            let threshold = curve.threshold_ns.expect("phases were counted");
            for (impulse, ok) in &passed {
                if *impulse <= threshold + 1e-9 {
                    assert!(
                        ok,
                        "{name}, closed {closed}: {impulse} ≤ {threshold} failed"
                    );
                }
            }
            for c in grid
                .iter()
                .filter(|g| coarse(**g) && **g <= threshold + 1e-9)
            {
                assert!(
                    passed.iter().any(|(i, _)| (i - c).abs() < 1e-9),
                    "{name}, closed {closed}: coarse level {c} not scanned"
                );
            }
            let above = threshold + settings.resolution;
            if above <= settings.max_impulse + 1e-9 {
                let scanned = passed.iter().find(|(i, _)| (i - above).abs() < 1e-9);
                assert_eq!(
                    scanned.map(|(_, ok)| *ok),
                    Some(false),
                    "{name}, closed {closed}: {above} above the threshold {threshold}"
                );
            }
        }
    }
    assert!(levels_checked >= 12, "{levels_checked} levels");
    // The fine stage ran: some level between coarse ones was scanned.
    assert!(fine_levels >= 1, "no fine level scanned");
    // Not a vacuous comparison: the modes' thresholds differ in some direction.
    let thresholds: Vec<_> = result
        .curves
        .iter()
        .map(|(direction, open, capture)| (direction, open.threshold_ns, capture.threshold_ns))
        .collect();
    assert!(
        thresholds.iter().any(|(_, open, capture)| open != capture),
        "{thresholds:?}"
    );
}

#[test]
fn random_pushes_are_the_same_on_one_and_two_threads() {
    let robot = robot();
    let settings = StatsSettings {
        command: [0.0, 0.0, 0.0],
        pushes: 2,
        impulse_range: [0.0, 4.0],
        duration: 0.1,
        after: 3.0,
        observe: 1.0,
        seed: 7,
    };
    let one = push_stats(&robot, &settings, &thread_pool(1).expect("pool"), false).expect("runs");
    let two = push_stats(&robot, &settings, &thread_pool(2).expect("pool"), false).expect("runs");
    assert_eq!(
        serde_json::to_string(&one).expect("json"),
        serde_json::to_string(&two).expect("json")
    );
    assert_eq!(one.entries.len(), 2);
    // Paired: the same push open loop and with capture steps.
    for e in &one.entries {
        assert_eq!(e.open_loop.push, e.capture_step.push);
    }
}

#[test]
fn bad_push_settings_are_errors_naming_the_field() {
    let robot = robot();
    let bad = [
        (Push::new(0.0, -1.0, Trigger::At(3.0)), "impulse"),
        (Push::new(f64::NAN, 1.0, Trigger::At(3.0)), "direction"),
        (
            Push::new(
                0.0,
                1.0,
                Trigger::Phase {
                    phase: 4.0,
                    after: 3.0,
                },
            ),
            "phase",
        ),
        (
            Push {
                duration: 0.0,
                ..Push::new(0.0, 1.0, Trigger::At(3.0))
            },
            "duration",
        ),
    ];
    for (push, field) in bad {
        let e = push_run(&robot, [0.0; 3], true, &push, 1)
            .expect_err("an error")
            .to_string();
        assert!(e.contains(field), "{field}: {e}");
    }
    type Spoil = fn(&mut SweepSettings);
    let bad_sweeps: [(Spoil, &str); 6] = [
        (|s| s.phases = 0, "--phases"),
        (|s| s.coarse_resolution = 2.0, "--coarse-resolution"),
        (|s| s.coarse_resolution = 0.75, "--coarse-resolution"),
        (|s| s.coarse_resolution = f64::NAN, "--coarse-resolution"),
        (|s| s.resolution = 1e-4, "10,000 levels"),
        (|s| s.max_impulse = f64::INFINITY, "--max-impulse"),
    ];
    for (spoil, field) in bad_sweeps {
        let mut s = tiny_sweep();
        spoil(&mut s);
        let e = sweep(&robot, &s, &thread_pool(1).expect("pool"), false)
            .expect_err("an error")
            .to_string();
        assert!(e.contains(field), "{field}: {e}");
    }
}

#[test]
fn the_parameters_provenance_is_read_from_the_files_first_lines() {
    let dir = tempfile::tempdir().expect("temp dir");
    let config = dir.path().join("config.toml");
    let fitted = dir.path().join("fitted.toml");
    let by_hand = dir.path().join("by-hand.toml");
    std::fs::write(&config, "[footstep]\npendulum_constant = 5.0\n").expect("write");
    std::fs::write(
        &fitted,
        format!(
            "{}logs/a.csv, logs/b.csv.\n# C = …\n[footstep]\npendulum_constant = 7.0\n",
            capture_step_fit::FITTED_HEADER
        ),
    )
    .expect("write");
    std::fs::write(&by_hand, "# Fitted values, edited by hand\n[footstep]\n").expect("write");
    let p = Provenance::of(&config, &[]);
    assert!(!p.fitted && p.fitted_from.is_none() && p.overrides.is_none());
    let p = Provenance::of(&config, std::slice::from_ref(&fitted));
    assert!(p.fitted);
    assert_eq!(p.fitted_from.as_deref(), Some("logs/a.csv, logs/b.csv"));
    assert_eq!(
        p.overrides.as_deref(),
        Some(fitted.display().to_string().as_str())
    );
    // A hand-written file is not fitted, whatever its comment says; a fitted robot
    // configuration without overrides is.
    assert!(!Provenance::of(&config, std::slice::from_ref(&by_hand)).fitted);
    assert!(Provenance::of(&fitted, &[]).fitted);
    // Layers: a file on top of the fitted one that sets none of the fitted keys (here
    // footstep-control values, as `tune` writes them) keeps the pendulum fitted; one
    // that sets a fitted key, in any section, makes it hand-set again; a fitted layer
    // after it makes it fitted again.
    let footstep_only = dir.path().join("footstep-only.toml");
    std::fs::write(
        &footstep_only,
        "# Tuned by `capture-step-sim tune`\n[footstep]\nlatency = 0.04\n\n[footstep.zmp_bounds]\ny_min = -0.02\n",
    )
    .expect("write");
    let p = Provenance::of(&config, &[fitted.clone(), footstep_only.clone()]);
    assert!(p.fitted);
    assert_eq!(
        p.overrides,
        Some(format!(
            "{} + {}",
            fitted.display(),
            footstep_only.display()
        ))
    );
    for (name, text) in [
        ("sets-c.toml", "[footstep]\npendulum_constant = 9.0\n"),
        ("sets-offset.toml", "[estimation]\ncom_offset_x = 0.01\n"),
        ("sets-gain.toml", "[motion]\nlateral_swing_gain = 1.1\n"),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, text).expect("write");
        assert!(
            !Provenance::of(&config, &[fitted.clone(), path.clone()]).fitted,
            "{name}"
        );
        assert!(
            Provenance::of(&config, &[path, fitted.clone()]).fitted,
            "{name}"
        );
    }
}
