//! The binary end to end, and the Fig. 5-style plot.

mod common;

use capture_step_core::footstep::FootstepConfig;
use common::{COMMANDS, Disturbance, generate_with, write_logs};

#[test]
fn the_binary_writes_a_loadable_config_a_report_and_plots() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cfg = FootstepConfig::default();
    let logs = write_logs(
        dir.path(),
        "cli",
        &cfg,
        8.0,
        &Disturbance::issue(5, [0.0, 0.0]),
    );
    let out = dir.path().join("fitted.toml");
    let json = dir.path().join("fit.json");
    let plots = dir.path().join("plots");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_capture-step-fit"))
        .args(logs.iter().map(|(p, _)| p.as_os_str()))
        .arg("--out")
        .arg(&out)
        .arg("--json")
        .arg(&json)
        .arg("--plot")
        .arg(&plots)
        .status()
        .expect("run the binary");
    assert!(status.success(), "{status:?}");
    let config: capture_step_core::Config =
        toml::from_str(&std::fs::read_to_string(&out).expect("toml")).expect("a Config");
    config.validate().expect("valid");
    let c = config.footstep.pendulum_constant as f64;
    assert!((c - cfg.pendulum_constant as f64).abs() < 0.02 * c);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("json");
    assert!((report["C"]["value"].as_f64().expect("C") - c).abs() < 1e-5);
    // One SVG per log, each with the fitted pendulum of every shown step drawn in the
    // four panels.
    for (path, _) in &logs {
        let stem = path
            .file_stem()
            .expect("stem")
            .to_string_lossy()
            .to_string();
        let svg = std::fs::read_to_string(plots.join(format!("{stem}.svg"))).expect("svg");
        assert!(svg.starts_with("<svg"));
        let shown = report["steps"]
            .as_array()
            .expect("steps")
            .iter()
            .filter(|s| s["log"].as_str() == path.to_str())
            .filter(|s| {
                let t = s["time"][0].as_f64().unwrap_or(f64::INFINITY);
                let t0 = report["steps"]
                    .as_array()
                    .and_then(|a| a.iter().find(|x| x["log"].as_str() == path.to_str()))
                    .and_then(|x| x["time"][0].as_f64())
                    .unwrap_or(0.0);
                t < t0 + 5.0
            })
            .count();
        assert!(shown >= 8, "{shown} steps in 5 s");
        let lines = svg.matches("<polyline").count();
        assert!(lines >= 4 * shown, "{lines} polylines for {shown} steps");
    }
}

#[test]
fn the_binary_reports_a_bad_file_with_its_line_and_column() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("bad.csv");
    std::fs::write(
        &path,
        "time,com_x,com_vx,com_y,com_vy,support,cmd_x,cmd_y,cmd_yaw\n0,0,0,0.1,0.1,1,0,0,0\n0.01,0,0,nan,0.1,1,0,0,0\n",
    )
    .expect("write");
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_capture-step-fit"))
        .arg(&path)
        .output()
        .expect("run the binary");
    assert_eq!(output.status.code(), Some(1));
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        err.contains("bad.csv") && err.contains("line 3") && err.contains("`com_y`"),
        "{err}"
    );
}

#[test]
fn configuration_layers_merge_in_order_and_an_error_names_the_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    let robot = dir.path().join("config.toml");
    let gait = dir.path().join("gait.toml");
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &robot,
        "[footstep]\npendulum_constant = 5.0\nlatency = 0.03\n[motion]\nswing_lift_height = 0.04\n",
    )
    .expect("write");
    std::fs::write(&gait, "[motion]\nswing_lift_height = 0.02\n").expect("write");
    std::fs::write(&bad, "[motion]\nno_such_gain = 1.0\n").expect("write");
    let c = capture_step_fit::read_config_layers(&[&robot, &gait]).expect("merges");
    assert_eq!(c.footstep.pendulum_constant, 5.0);
    assert_eq!(c.footstep.latency, 0.03);
    assert_eq!(c.motion.swing_lift_height, 0.02, "the later layer wins");
    let d = capture_step_core::Config::default();
    assert_eq!(
        c.footstep.zmp_bounds, d.footstep.zmp_bounds,
        "untouched: the defaults"
    );
    let err = capture_step_fit::read_config_layers(&[&robot, &bad])
        .expect_err("unknown key")
        .to_string();
    assert!(
        err.contains("bad.toml") && err.contains("no_such_gain"),
        "{err}"
    );
}

#[test]
fn the_binary_takes_the_gait_options_and_a_layered_base() {
    // Logs with the feet's poses; a base in three layers (a robot's config, a gait's
    // overrides and one more on top); C from the step time, ω and σ from the footstep.
    let dir = tempfile::tempdir().expect("temp dir");
    let cfg = FootstepConfig::default();
    let mut args = Vec::new();
    for (i, cmd) in COMMANDS.iter().enumerate() {
        let g = generate_with(
            &cfg,
            *cmd,
            10.0,
            &Disturbance::issue(70 + i as u64, [0.0; 2]),
            [1.0, 1.0],
            true,
        );
        let path = dir.path().join(format!("feet-{i}.csv"));
        std::fs::write(&path, &g.csv).expect("write");
        args.push(path.into_os_string());
    }
    let robot = dir.path().join("config.toml");
    let gait = dir.path().join("gait.toml");
    std::fs::write(&robot, "[footstep]\nlatency = 0.02\n").expect("write");
    std::fs::write(&gait, "[motion]\nswing_lift_height = 0.037\n").expect("write");
    // A third layer on top of the second: the flag repeats, later files win.
    let third = dir.path().join("third.toml");
    std::fs::write(
        &third,
        "[motion]\nswing_lift_height = 0.041\narm_swing_gain = 0.31\n",
    )
    .expect("write");
    let (out, json) = (dir.path().join("fitted.toml"), dir.path().join("fit.json"));
    // The fit of these logs on the three-layer base, writing its config to `out`.
    let fit = |out: &std::path::Path| {
        let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_capture-step-fit"));
        command
            .args(&args)
            .arg("--base")
            .arg(&robot)
            .arg("--base-overrides")
            .arg(&gait)
            .arg("--base-overrides")
            .arg(&third)
            .args([
                "--c-from-step-time",
                "--omega-from-footstep",
                "--sigma-from-footstep",
            ])
            .arg("--out")
            .arg(out);
        command
    };
    let status = fit(&out)
        .arg("--json")
        .arg(&json)
        .status()
        .expect("run the binary");
    assert!(status.success(), "{status:?}");
    let text = std::fs::read_to_string(&out).expect("toml");
    assert!(capture_step_fit::fitted_from(&text).is_some());
    let config: capture_step_core::Config = toml::from_str(&text).expect("a Config");
    config.validate().expect("valid");
    // Every layer of the base is kept, in order.
    assert_eq!(config.footstep.latency, 0.02);
    assert_eq!(config.motion.swing_lift_height, 0.041);
    assert_eq!(config.motion.arm_swing_gain, 0.31);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("json");
    for key in [
        "c_from_trajectory",
        "sigma_from_exchange",
        "omega_from_exchange",
        "step_time",
    ] {
        assert!(report.get(key).is_some(), "{key} missing");
    }
    let c = report["C"]["value"].as_f64().expect("C");
    assert!((c - config.footstep.pendulum_constant as f64).abs() < 1e-5 * c);
    assert!((c - cfg.pendulum_constant as f64).abs() < 0.02 * c, "{c}");
    assert_eq!(config.footstep.lateral_footstep_gain, 0.0);

    // The same fit with `--kinematic-footstep-gains`: the file says which two values are
    // not fitted, holds the gait's kinematic divisors of Eqs. (32)–(33), and is still
    // a fitted file (the first line) that loads and validates.
    let kinematic = dir.path().join("kinematic.toml");
    let output = fit(&kinematic)
        .arg("--kinematic-footstep-gains")
        .output()
        .expect("run the binary");
    assert!(output.status.success(), "{output:?}");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("footstep.lateral_footstep_gain = "),
        "{stdout}"
    );
    assert!(
        stdout.contains("footstep.sagittal_footstep_gain = "),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&kinematic).expect("toml");
    assert!(capture_step_fit::fitted_from(&text).is_some());
    assert_eq!(text.matches("# Not fitted: footstep.").count(), 2, "{text}");
    let with: capture_step_core::Config = toml::from_str(&text).expect("a Config");
    with.validate().expect("valid");
    let leg = (1.0 - with.motion.halt_pose.leg_extension as f64)
        * (with.estimation.thigh_length as f64 + with.estimation.shank_length as f64);
    let g_y = with.motion.lateral_swing_gain as f64
        * leg
        * libm::cos(with.motion.halt_pose.leg_roll_outward as f64);
    let g_x = with.motion.sagittal_swing_gain as f64
        * leg
        * libm::cos(with.motion.halt_pose.leg_pitch as f64);
    assert!(
        (with.footstep.lateral_footstep_gain as f64 - g_y).abs() < 1e-6,
        "{g_y}"
    );
    assert!(
        (with.footstep.sagittal_footstep_gain as f64 - g_x).abs() < 1e-6,
        "{g_x}"
    );
    assert_eq!(
        with.footstep.pendulum_constant,
        config.footstep.pendulum_constant
    );
    assert_eq!(
        with.footstep.sagittal_exchange,
        config.footstep.sagittal_exchange
    );
}
