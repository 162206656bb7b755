//! σ and C from the gait instead of from the CoM (`FitOptions::sigma_from_footstep`,
//! `FitOptions::c_from_step_time`).
//!
//! Ground truth: the pendulum world is a pendulum, so its realised footstep is 2σ per
//! unit A_x and its steps last the nominal 2·acosh(δ/α)/C of the parameters it was
//! configured with; both options must then return those parameters. With the walker's
//! sagittal footstep scaled before the world realises it (a motion generator that steps
//! differently from what footstep control assumes), σ from the footstep is half the
//! world's own realised step per unit A_x, regressed here from the true foot positions.

mod common;

use capture_step_core::footstep::FootstepConfig;
use capture_step_fit::{FitError, FitOptions, fit_files};
use common::{COMMANDS, Disturbance, far_config, generate_with, relative_error};

fn logs(
    dir: &std::path::Path,
    cfg: &FootstepConfig,
    scale: [f64; 2],
    commands: &[[f32; 3]],
) -> Vec<std::path::PathBuf> {
    generated(dir, cfg, scale, commands)
        .into_iter()
        .map(|(p, _)| p)
        .collect()
}

fn generated(
    dir: &std::path::Path,
    cfg: &FootstepConfig,
    scale: [f64; 2],
    commands: &[[f32; 3]],
) -> Vec<(std::path::PathBuf, common::Generated)> {
    commands
        .iter()
        .enumerate()
        .map(|(i, cmd)| {
            let g = generate_with(
                cfg,
                *cmd,
                12.0,
                &Disturbance::issue(90 + i as u64, [0.0; 2]),
                scale,
                true,
            );
            let path = dir.join(format!("gait-{i}.csv"));
            std::fs::write(&path, &g.csv).expect("write");
            (path, g)
        })
        .collect()
}

fn fit(
    paths: &[std::path::PathBuf],
    options: &FitOptions,
) -> Result<capture_step_fit::FitReport, FitError> {
    let paths: Vec<&std::path::Path> = paths.iter().map(|p| p.as_path()).collect();
    fit_files(&paths, options)
}

fn both() -> FitOptions {
    FitOptions {
        sigma_from_footstep: true,
        c_from_step_time: true,
        ..FitOptions::default()
    }
}

#[test]
fn on_a_pendulum_both_return_the_pendulums_own_parameters() {
    for (label, cfg) in [
        ("reference", FootstepConfig::default()),
        ("far", far_config()),
    ] {
        let dir = tempfile::tempdir().expect("temp dir");
        let paths = logs(dir.path(), &cfg, [1.0, 1.0], &COMMANDS);
        let plain = fit(&paths, &FitOptions::default()).expect("fit");
        let r = fit(&paths, &both()).expect("fit");
        let (c, sigma) = (cfg.pendulum_constant as f64, cfg.sagittal_exchange as f64);
        assert!(
            relative_error(r.c.value, c) < 0.02,
            "{label}: C {} vs {c}",
            r.c.value
        );
        assert!(
            relative_error(r.sigma.value, sigma) < 0.02,
            "{label}: sigma {} vs {sigma}",
            r.sigma.value
        );
        // The step time is the configured nominal one: 2·acosh(δ/α)/C.
        let nominal = 2.0
            * libm::acosh(cfg.min_lateral_exchange as f64 / cfg.lateral_apex_distance as f64)
            / c;
        let t = r.step_time.expect("reported");
        eprintln!(
            "{label}: C {:.5} (truth {c}, trajectory {:.5}), sigma {:.5} (truth {sigma}), step {:.4} s (nominal {nominal:.4}) over {}",
            r.c.value, plain.c.value, r.sigma.value, t.duration.value, t.steps
        );
        assert!(t.steps >= 10, "{label}: {t:?}");
        assert!(
            relative_error(t.duration.value, nominal) < 0.02,
            "{label}: step {} vs {nominal}",
            t.duration.value
        );
        assert!(t.duration.std.is_finite() && r.c.std.is_finite() && r.c.std > 0.0);
        // The CoM's values are kept, and are what the fit without the options gives.
        assert_eq!(r.c_from_trajectory, Some(plain.c));
        assert_eq!(r.sigma_from_exchange, Some(plain.sigma));
        assert_eq!(
            (r.alpha, r.delta, r.omega),
            (plain.alpha, plain.delta, plain.omega)
        );
        assert!(plain.c_from_trajectory.is_none() && plain.step_time.is_none());
        // The written C is the one the prediction error is for.
        assert_eq!(r.prediction.pendulum_constant, r.c.value);
    }
}

#[test]
fn sigma_from_the_footstep_is_half_the_realised_step_when_the_gait_steps_longer() {
    // The walker's sagittal footstep scaled by 1.3: the world steps longer than 2σ per
    // unit A_x. The truth is the world's own footsteps (new support foot minus old, in
    // the world frame; no yaw here), regressed in closed form on V̌_x (A = V̌: open
    // loop), after the first 2 s of each log.
    let cfg = FootstepConfig::default();
    let dir = tempfile::tempdir().expect("temp dir");
    let commands = [
        [0.0, 0.0, 0.0],
        [0.6, 0.0, 0.0],
        [-0.5, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 0.6, 0.0],
        [0.0, -0.6, 0.0],
    ];
    let logs = generated(dir.path(), &cfg, [1.3, 1.0], &commands);
    let paths: Vec<std::path::PathBuf> = logs.iter().map(|(p, _)| p.clone()).collect();
    let r = fit(&paths, &both()).expect("fit");
    let (mut sxx, mut sx, mut sxy, mut sy, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for ((_, g), cmd) in logs.iter().zip(&commands) {
        for (footstep, time) in g.footsteps.iter().zip(&g.exchange_times) {
            if *time > 2.0 {
                let (x, y) = (cmd[0] as f64, footstep.0[0]);
                (sxx, sx, sxy, sy, n) = (sxx + x * x, sx + x, sxy + x * y, sy + y, n + 1.0);
            }
        }
    }
    let k = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    eprintln!(
        "scaled 1.3: sigma {:.5}, half the realised step {:.5}, CoM's {:.5}",
        r.sigma.value,
        0.5 * k,
        r.sigma_from_exchange.map_or(f64::NAN, |e| e.value)
    );
    assert!(
        relative_error(r.sigma.value, 0.5 * k) < 0.03,
        "sigma {} vs half the realised step {}",
        r.sigma.value,
        0.5 * k
    );
    // Longer than the pendulum's 2σ per unit: the option moved σ, and the CoM's σ (kept
    // in the report) did not follow it.
    let sigma = cfg.sagittal_exchange as f64;
    assert!(r.sigma.value > 1.03 * sigma, "{} vs {sigma}", r.sigma.value);
    let from_exchange = r.sigma_from_exchange.expect("kept").value;
    assert!(r.sigma.value > from_exchange + 5.0 * r.sigma.std, "{r:?}");
}

#[test]
fn without_the_gait_they_need_both_options_say_what_is_missing() {
    let cfg = FootstepConfig::default();
    let dir = tempfile::tempdir().expect("temp dir");
    // No in-place log: no step time.
    let paths = logs(dir.path(), &cfg, [1.0, 1.0], &COMMANDS[1..]);
    let only_c = FitOptions {
        c_from_step_time: true,
        ..FitOptions::default()
    };
    match fit(&paths, &only_c) {
        Err(FitError::NotIdentifiable {
            parameter: "C",
            reason,
        }) => {
            assert!(reason.contains("in-place"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    // Closed-loop logs (amplitudes other than the command): the per-unit relations the
    // options read hold for A = V̌ only.
    let paths = logs(dir.path(), &cfg, [1.0, 1.0], &COMMANDS);
    for path in &paths {
        let text = std::fs::read_to_string(path).expect("read");
        let mut lines = text.lines();
        let header = lines.next().expect("header");
        let names: Vec<&str> = header.split(',').collect();
        let col = |n: &str| names.iter().position(|h| *h == n).expect("column");
        let (cx, cy, cz) = (col("cmd_x"), col("cmd_y"), col("cmd_yaw"));
        let mut out = format!("{header},amp_x,amp_y,amp_yaw\n");
        for line in lines {
            let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap_or(0.0)).collect();
            out.push_str(&format!("{line},{},{},{}\n", v[cx] + 0.1, v[cy], v[cz]));
        }
        std::fs::write(path, out).expect("write");
    }
    let only_sigma = FitOptions {
        sigma_from_footstep: true,
        ..FitOptions::default()
    };
    match fit(&paths, &only_sigma) {
        Err(FitError::NotIdentifiable {
            parameter: "sigma",
            reason,
        }) => assert!(reason.contains("open-loop"), "{reason}"),
        other => panic!("{other:?}"),
    }
    // Without the options the same logs fit.
    assert!(fit(&paths, &FitOptions::default()).is_ok());
    // No forward or backward walking: no sagittal realisation.
    let sideways = [[0.0, 0.0, 0.0], [0.0, 0.6, 0.0], [0.0, -0.6, 0.0]];
    let paths = logs(dir.path(), &cfg, [1.0, 1.0], &sideways);
    match fit(&paths, &only_sigma) {
        Err(FitError::NotIdentifiable {
            parameter: "sigma",
            reason,
        }) => assert!(reason.contains("forward"), "{reason}"),
        other => panic!("{other:?}"),
    }
}
