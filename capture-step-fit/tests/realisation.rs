//! Issue item 4: the realised footstep per unit amplitude, from the optional
//! `foot_x`, `foot_y`, `foot_yaw` columns.
//!
//! Ground truth: in the undistorted pendulum world the realised footstep is, by
//! construction, what footstep control assumes (2σ per unit A_x, a width of 2δ,
//! 2(ω − δ) per unit |A_y| on the leading step and 0 on the trailing one), with the
//! configured parameters. In the distorted world (the walker's sagittal footstep
//! scaled by 1.3 before the world realises it) the truth is the world's own exact
//! foot positions, regressed in closed form here.

mod common;

use capture_step_core::footstep::FootstepConfig;
use capture_step_fit::{FitOptions, OutputOptions, fit_files, write_outputs};
use common::{COMMANDS, Disturbance, generate_with, relative_error};

fn write(
    dir: &std::path::Path,
    cfg: &FootstepConfig,
    scale: [f64; 2],
    seconds: f64,
) -> Vec<(std::path::PathBuf, common::Generated)> {
    COMMANDS
        .iter()
        .enumerate()
        .map(|(i, cmd)| {
            let g = generate_with(
                cfg,
                *cmd,
                seconds,
                &Disturbance::issue(60 + i as u64, [0.0; 2]),
                scale,
                true,
            );
            let path = dir.join(format!("feet-{i}.csv"));
            std::fs::write(&path, &g.csv).expect("write");
            (path, g)
        })
        .collect()
}

#[test]
fn the_undistorted_world_realises_what_footstep_control_assumes() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cfg = FootstepConfig::default();
    let logs = write(dir.path(), &cfg, [1.0, 1.0], 10.0);
    let paths: Vec<&std::path::Path> = logs.iter().map(|(p, _)| p.as_path()).collect();
    let report = fit_files(&paths, &FitOptions::default()).expect("fit");
    let r = report.realised_footstep.expect("foot columns present");
    let s = r.sagittal.expect("sagittal excited");
    let sigma = cfg.sagittal_exchange as f64;
    let (delta, omega) = (
        cfg.min_lateral_exchange as f64,
        cfg.max_lateral_exchange as f64,
    );
    eprintln!("sagittal {:?}", s);
    assert!(
        relative_error(s.per_unit.value, 2.0 * sigma) < 0.02,
        "{}",
        s.per_unit.value
    );
    assert!(s.intercept.value.abs() < 0.002);
    let l = r.lateral.expect("lateral");
    eprintln!("lateral {:?}", l);
    assert!(
        relative_error(l.width.value, 2.0 * delta) < 0.02,
        "{}",
        l.width.value
    );
    let lead = l.leading_per_unit.expect("leading");
    assert!(
        relative_error(lead.value, 2.0 * (omega - delta)) < 0.05,
        "{}",
        lead.value
    );
    assert!(l.trailing_per_unit.expect("trailing").value.abs() < 0.003);
    // Realised = assumed: the error against the assumption is the reading noise only.
    assert!(s.rms_error_assumed.expect("assumed") < 0.006);
    assert!(l.rms_error_assumed < 0.006);
    // The pendulum world does not turn: no yaw fit.
    assert!(r.yaw.is_none());
}

#[test]
fn a_gait_that_steps_longer_is_measured_and_the_sagittal_gain_is_scaled() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cfg = FootstepConfig::default();
    let logs = write(dir.path(), &cfg, [1.3, 1.0], 10.0);
    for (_, g) in &logs {
        assert!(!g.fell, "the distorted gait must keep walking");
    }
    let paths: Vec<&std::path::Path> = logs.iter().map(|(p, _)| p.as_path()).collect();
    let report = fit_files(&paths, &FitOptions::default()).expect("fit");
    let s = report
        .realised_footstep
        .as_ref()
        .and_then(|r| r.sagittal.clone())
        .expect("sagittal");
    // Truth: the world's exact footsteps against A_x = V̌_x, least squares in closed
    // form (skipping each log's first four steps, as the fit skips unsettled ones).
    let pairs: Vec<(f64, f64)> = logs
        .iter()
        .zip(COMMANDS)
        .flat_map(|((_, g), cmd)| {
            g.footsteps
                .iter()
                .skip(4)
                .map(move |f| (cmd[0] as f64, f.0[0]))
        })
        .collect();
    let n = pairs.len() as f64;
    let (sa, sf) = pairs.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (ma, mf) = (sa / n, sf / n);
    let (sxy, sxx) = pairs.iter().fold((0.0, 0.0), |a, p| {
        (a.0 + (p.0 - ma) * (p.1 - mf), a.1 + (p.0 - ma) * (p.0 - ma))
    });
    let k_true = sxy / sxx;
    eprintln!("realised {:?}, true {k_true}", s.per_unit);
    assert!(relative_error(s.per_unit.value, k_true) < 0.02);
    assert!(
        relative_error(k_true, 2.0 * cfg.sagittal_exchange as f64) > 0.05,
        "the distortion shows"
    );
    // Before: the controller's assumption misses; after: the fitted relation does not.
    let before = s.rms_error_assumed.expect("assumed");
    eprintln!("RMS error assumed {before}, fitted {}", s.rms_error_fitted);
    assert!(s.rms_error_fitted < 0.5 * before);
    // The sagittal swing gain is scaled by assumed / realised.
    let base = capture_step_core::Config::default();
    let written = write_outputs(
        &report,
        &base,
        &OutputOptions {
            scale_swing_gains: true,
            kinematic_footstep_gains: false,
            ..OutputOptions::default()
        },
    )
    .expect("written");
    let expected =
        base.motion.sagittal_swing_gain as f64 * 2.0 * report.sigma.value / s.per_unit.value;
    assert!(
        ((written.config.motion.sagittal_swing_gain as f64) - expected).abs() < 1e-5 * expected
    );
    assert!(!written.gain_changes.is_empty());
}

#[test]
fn turned_footsteps_are_read_back_in_the_old_support_frame() {
    // Known footsteps written into a walking log: step k (support λ_k, rotational
    // amplitude A_k alternating 1, 0.5 from step to step) puts the new foot at
    // (0.05, λ_k·0.2) and yaw 0.3·A_k in the old support frame. Composed in the world:
    // the old foot, seen from the new one, is at R(−ψ)·(−F), heading −ψ — what the
    // log's first rows of step k+1 hold.
    let cfg = FootstepConfig::default();
    let g = common::generate(&cfg, [0.0, 0.0, 0.0], 8.0, &Disturbance::none());
    let mut lines = g.csv.lines();
    let header = lines.next().expect("header");
    let support_col = header
        .split(',')
        .position(|h| h == "support")
        .expect("support");
    let rows: Vec<&str> = lines.collect();
    let supports: Vec<f64> = rows
        .iter()
        .map(|r| {
            r.split(',')
                .nth(support_col)
                .and_then(|c| c.parse().ok())
                .expect("support")
        })
        .collect();
    let mut run = vec![0usize; rows.len()];
    for i in 1..rows.len() {
        run[i] = run[i - 1] + usize::from(supports[i] != supports[i - 1]);
    }
    let amplitude = |r: usize| if r % 2 == 0 { 1.0 } else { 0.5 };
    let k_yaw = 0.3;
    let mut text = format!("{header},foot_x,foot_y,foot_yaw,amp_x,amp_y,amp_yaw\n");
    for (i, row) in rows.iter().enumerate() {
        let r = run[i];
        // The previous step's footstep, seen from the current support.
        let (foot, yaw) = if r == 0 {
            ([0.0, -supports[i] * 0.2], 0.0)
        } else {
            let lambda_prev = -supports[i];
            let f = [0.05, lambda_prev * 0.2];
            let psi = k_yaw * amplitude(r - 1);
            let (s, c) = (libm::sin(-psi), libm::cos(-psi));
            ([c * -f[0] - s * -f[1], s * -f[0] + c * -f[1]], -psi)
        };
        text.push_str(&format!(
            "{row},{},{},{},0,0,{}\n",
            foot[0],
            foot[1],
            yaw,
            amplitude(r)
        ));
    }
    let log = capture_step_fit::read_log_from_reader("turn.csv", text.as_bytes()).expect("log");
    let options = FitOptions {
        min_steps_per_command: 0,
        ..FitOptions::default()
    };
    // Walking in place only: σ and ω are not identifiable, so fit the realisation
    // through the public pipeline with a second, sideways and forward set of logs.
    let dir = tempfile::tempdir().expect("temp dir");
    let others = common::write_logs(dir.path(), "o", &cfg, 6.0, &Disturbance::none());
    let mut logs = vec![log];
    for (p, _) in &others[1..] {
        logs.push(capture_step_fit::read_log(p).expect("log"));
    }
    let report = capture_step_fit::fit_logs(&logs, &options).expect("fit");
    let r = report
        .realised_footstep
        .expect("foot columns in the first log");
    let yaw = r.yaw.expect("yaw excited");
    eprintln!("yaw {:?}", yaw);
    assert!(
        (yaw.per_unit.value - k_yaw).abs() < 1e-6,
        "{}",
        yaw.per_unit.value
    );
    assert!(yaw.intercept.value.abs() < 1e-6);
    let l = r.lateral.expect("lateral");
    assert!((l.width.value - 0.2).abs() < 1e-6, "{}", l.width.value);
    assert!(r.sagittal.is_none(), "A_x = 0 throughout: not excited");
}

/// The leading step's realised widening per unit |V̌_y| from the world's exact
/// footsteps (closed-form least squares of λF_y = w₀ + k_lead·u_lead + k_trail·u_trail
/// over the sideways logs, skipping each log's first four steps), and its intercept.
fn true_lateral_widening(logs: &[(std::path::PathBuf, common::Generated)]) -> f64 {
    // Normal equations of the 3-parameter regression, in closed form via nalgebra.
    let mut rows = Vec::new();
    for ((_, g), cmd) in logs.iter().zip(COMMANDS) {
        let vy = cmd[1] as f64;
        for f in g.footsteps.iter().skip(4) {
            let lambda = f.1;
            let leading = vy != 0.0 && (vy > 0.0) == (lambda > 0.0);
            let (lead, trail) = if leading {
                (vy.abs(), 0.0)
            } else {
                (0.0, vy.abs())
            };
            rows.push(([1.0, lead, trail], lambda * f.0[1]));
        }
    }
    let a = nalgebra::DMatrix::from_fn(rows.len(), 3, |i, j| rows[i].0[j]);
    let b = nalgebra::DVector::from_fn(rows.len(), |i, _| rows[i].1);
    let x = (a.transpose() * &a).try_inverse().expect("regular") * a.transpose() * b;
    x[1]
}

#[test]
fn omega_from_the_footstep_is_delta_plus_half_the_realised_widening() {
    // The undistorted world realises 2(ω − δ) per unit on the leading step, so ω from
    // the footstep is the configured ω; with the lateral footstep scaled by 1.2 it is
    // δ + half the world's own widening (regressed here from the world's footsteps).
    let dir = tempfile::tempdir().expect("temp dir");
    let cfg = FootstepConfig::default();
    let options = FitOptions {
        omega_from_footstep: true,
        ..FitOptions::default()
    };
    let logs = write(dir.path(), &cfg, [1.0, 1.0], 10.0);
    let paths: Vec<&std::path::Path> = logs.iter().map(|(p, _)| p.as_path()).collect();
    let plain = fit_files(&paths, &FitOptions::default()).expect("fit");
    let report = fit_files(&paths, &options).expect("fit");
    let omega = cfg.max_lateral_exchange as f64;
    eprintln!(
        "undistorted: omega from the footstep {:?}, from the exchange {:?}, truth {omega}",
        report.omega, report.omega_from_exchange
    );
    assert!(relative_error(report.omega.value, omega) < 0.02);
    assert!(report.omega.std.is_finite() && report.omega.std > 0.0);
    assert_eq!(report.omega_from_exchange, Some(plain.omega));
    assert_eq!(plain.omega_from_exchange, None);
    // Everything else is the plain fit's.
    assert_eq!(report.delta, plain.delta);
    assert_eq!(report.c, plain.c);
    let json = serde_json::to_value(&report).expect("serialises");
    assert!(json.get("omega_from_exchange").is_some());
    assert!(
        serde_json::to_value(&plain)
            .expect("serialises")
            .get("omega_from_exchange")
            .is_none()
    );

    let dir = tempfile::tempdir().expect("temp dir");
    let logs = write(dir.path(), &cfg, [1.0, 1.2], 10.0);
    for (_, g) in &logs {
        assert!(!g.fell, "the distorted gait must keep walking");
    }
    let paths: Vec<&std::path::Path> = logs.iter().map(|(p, _)| p.as_path()).collect();
    let report = fit_files(&paths, &options).expect("fit");
    let truth = report.delta.value + 0.5 * true_lateral_widening(&logs);
    let from_exchange = report.omega_from_exchange.expect("kept").value;
    eprintln!(
        "lateral ×1.2: omega from the footstep {:?}, truth δ + k/2 = {truth}, from the exchange {from_exchange}",
        report.omega
    );
    assert!(relative_error(report.omega.value, truth) < 0.03);
    // (In the pendulum world the CoM's exchange distance widens with the footstep, so
    // the CoM's ω agrees here too — within 1 % when measured; on the MuJoCo kid robot
    // it does not widen at all: capture-step-sim/README.md.)
    assert!(from_exchange.is_finite());
}

/// `OutputOptions::kinematic_footstep_gains` after `scale_swing_gains`: the divisors of
/// Eqs. (32)–(33) are the closed forms K8·(1 − η)·(thigh + shank)·cos θ₀ and
/// K5·(1 − η)·(thigh + shank)·cos φ₀ of the *scaled* swing gains, computed here in f64
/// from the written configuration's own fields; every fitted key is what the fit
/// writes without the option.
#[test]
fn the_kinematic_divisors_follow_the_scaled_swing_gains_and_leave_the_fit_alone() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cfg = FootstepConfig::default();
    let logs = write(dir.path(), &cfg, [1.3, 1.0], 10.0);
    let paths: Vec<&std::path::Path> = logs.iter().map(|(p, _)| p.as_path()).collect();
    let report = fit_files(&paths, &FitOptions::default()).expect("fit");
    let mut base = capture_step_core::Config::default();
    // A halt pose that leans and rolls, so that both cosines differ from 1.
    base.motion.halt_pose.leg_pitch = 0.2;
    base.motion.halt_pose.leg_roll_outward = 0.15;
    base.motion.halt_pose.leg_extension = 0.08;
    let out = |kinematic: bool| {
        write_outputs(
            &report,
            &base,
            &OutputOptions {
                scale_swing_gains: true,
                kinematic_footstep_gains: kinematic,
                ..OutputOptions::default()
            },
        )
        .expect("written")
    };
    let (plain, kinematic) = (out(false), out(true));
    let c = &kinematic.config;
    assert_eq!(plain.config.footstep.lateral_footstep_gain, 0.0);
    assert_eq!(plain.config.footstep.sagittal_footstep_gain, 0.0);
    assert!(plain.footstep_gain_changes.is_empty());
    assert_eq!(kinematic.footstep_gain_changes.len(), 2);
    // The sagittal swing gain was scaled (the distorted gait steps 1.3 times longer).
    assert!(
        relative_error(
            c.motion.sagittal_swing_gain as f64,
            base.motion.sagittal_swing_gain as f64
        ) > 0.05
    );
    let leg = (1.0 - c.motion.halt_pose.leg_extension as f64)
        * (c.estimation.thigh_length as f64 + c.estimation.shank_length as f64);
    let g_x =
        c.motion.sagittal_swing_gain as f64 * leg * libm::cos(c.motion.halt_pose.leg_pitch as f64);
    let g_y = c.motion.lateral_swing_gain as f64
        * leg
        * libm::cos(c.motion.halt_pose.leg_roll_outward as f64);
    eprintln!(
        "g_x {} (closed form {g_x}), g_y {} ({g_y})",
        c.footstep.sagittal_footstep_gain, c.footstep.lateral_footstep_gain
    );
    assert!(relative_error(c.footstep.sagittal_footstep_gain as f64, g_x) < 1e-5);
    assert!(relative_error(c.footstep.lateral_footstep_gain as f64, g_y) < 1e-5);
    kinematic.validation.expect("valid");
    // Only the two divisors differ from the configuration written without the option.
    let mut undo = *c;
    undo.footstep.lateral_footstep_gain = 0.0;
    undo.footstep.sagittal_footstep_gain = 0.0;
    assert_eq!(undo, plain.config);
}
