//! `push`, `sweep` and `push-stats` on the command line: the files are written, the
//! sweep's JSON has exactly its keys, and bad input is a clear error naming the flag,
//! never a panic.
#![cfg(feature = "mujoco")]

mod common;

use std::process::Command;

fn sim() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_capture-step-sim"));
    c.env("NO_COLOR", "1");
    c
}

fn robot() -> String {
    common::robot_dir().display().to_string()
}

#[test]
fn push_writes_json_csv_and_plots() {
    let dir = tempfile::tempdir().expect("temporary folder");
    let json = dir.path().join("push.json");
    let csv = dir.path().join("push.csv");
    let plots = dir.path().join("plots");
    let out = sim()
        .args([
            "push",
            "--robot",
            &robot(),
            "--command",
            "0,0,0",
            "--direction",
            "left",
        ])
        .args([
            "--impulse",
            "1",
            "--phase",
            "0",
            "--after",
            "3",
            "--observe",
            "1",
        ])
        .args(["--seed", "3", "--json"])
        .arg(&json)
        .arg("--csv")
        .arg(&csv)
        .arg("--plot")
        .arg(&plots)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parses");
    assert_eq!(v["push"]["direction_deg"], 90.0);
    assert!(v["applied"]["com_truth"]["vy"].is_f64(), "{v}");
    assert!(v["applied"]["com_telemetry"]["vy"].is_f64(), "{v}");
    assert!(v["fell_after_push"].is_boolean(), "{v}");
    assert!(std::fs::metadata(&csv).expect("csv").len() > 1000);
    assert!(plots.join("time_traces.svg").exists());
    let svg = std::fs::read_to_string(plots.join("push_traces.svg")).expect("push traces");
    assert!(svg.contains("Through the push") && svg.contains("true trunk tilt"));
    assert!(svg.contains("the true centre of pressure"));
}

#[test]
fn sweep_json_has_exactly_the_keys_and_the_plot_is_written() {
    let dir = tempfile::tempdir().expect("temporary folder");
    let json = dir.path().join("sweep.json");
    let out = sim()
        .args([
            "sweep",
            "--robot",
            &robot(),
            "--phases",
            "1",
            "--resolution",
            "2",
        ])
        .args([
            "--max-impulse",
            "2",
            "--after",
            "3",
            "--observe",
            "1",
            "--quiet",
        ])
        .args(["--threads", "2", "--json"])
        .arg(&json)
        .arg("--plot")
        .arg(dir.path())
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parses");
    let mut keys: Vec<&str> = v
        .as_object()
        .expect("object")
        .keys()
        .map(String::as_str)
        .collect();
    keys.sort_unstable();
    assert_eq!(keys, ["back", "conditions", "front", "left", "right"]);
    assert_eq!(v["conditions"]["phases"], 1);
    let svg = std::fs::read_to_string(dir.path().join("survival.svg")).expect("svg");
    assert!(svg.contains("Survival vs impulse") && svg.contains("impulse (N·s)"));
}

#[test]
fn push_stats_writes_the_stability_map() {
    let dir = tempfile::tempdir().expect("temporary folder");
    let out = sim()
        .args([
            "push-stats",
            "--robot",
            &robot(),
            "--pushes",
            "1",
            "--impulse-range",
            "0,2",
        ])
        .args(["--after", "3", "--observe", "1", "--quiet", "--plot"])
        .arg(dir.path())
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("open loop:") && text.contains("capture steps:"),
        "{text}"
    );
    let svg = std::fs::read_to_string(dir.path().join("stability_map.svg")).expect("svg");
    assert!(svg.contains("sagittal") && svg.contains("lateral") && svg.contains("CoM vx (m/s)"));
}

#[test]
fn bad_input_is_a_clear_error_naming_the_flag() {
    let r = robot();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "push",
                "--robot",
                &r,
                "--direction",
                "up",
                "--impulse",
                "1",
                "--at",
                "3",
            ],
            "--direction",
        ),
        (
            vec![
                "push",
                "--robot",
                &r,
                "--direction",
                "front",
                "--impulse",
                "x",
                "--at",
                "3",
            ],
            "--impulse",
        ),
        (
            vec![
                "push",
                "--robot",
                &r,
                "--direction",
                "front",
                "--impulse",
                "1",
            ],
            "--at",
        ),
        (
            vec![
                "push",
                "--robot",
                &r,
                "--direction",
                "front",
                "--impulse",
                "-2",
                "--at",
                "3",
            ],
            "impulse",
        ),
        (
            vec![
                "push",
                "--robot",
                &r,
                "--direction",
                "front",
                "--impulse",
                "1",
                "--phase",
                "9",
            ],
            "phase",
        ),
        (
            vec![
                "push",
                "--robot",
                &r,
                "--direction",
                "front",
                "--impulse",
                "1",
                "--at",
                "3",
                "--duration",
                "0",
            ],
            "duration",
        ),
        (
            vec![
                "push",
                "--robot",
                &r,
                "--direction",
                "front",
                "--impulse",
                "1",
                "--at",
                "3",
                "--phase",
                "0",
            ],
            "--at",
        ),
        (
            vec![
                "push",
                "--robot",
                "/nonexistent",
                "--direction",
                "front",
                "--impulse",
                "1",
                "--at",
                "3",
            ],
            "/nonexistent",
        ),
        (vec!["sweep", "--robot", &r, "--phases", "0"], "--phases"),
        (
            vec!["sweep", "--robot", &r, "--resolution=-1"],
            "--resolution",
        ),
        (
            vec!["sweep", "--robot", &r, "--coarse-resolution", "0.3"],
            "--coarse-resolution",
        ),
        (
            vec!["sweep", "--robot", &r, "--command", "0,3,0"],
            "--command",
        ),
        (
            vec!["push-stats", "--robot", &r, "--impulse-range", "5,1"],
            "--impulse-range",
        ),
        (
            vec!["push-stats", "--robot", &r, "--impulse-range", "5"],
            "--impulse-range",
        ),
        (
            vec!["push-stats", "--robot", &r, "--pushes", "0"],
            "--pushes",
        ),
    ];
    let mut failures = Vec::new();
    for (args, needle) in cases {
        let out = sim().args(&args).output().expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        if out.status.success() || err.contains("panicked") || !err.contains(needle) {
            failures.push(format!("{args:?}: `{needle}` expected in: {err}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn repeated_overrides_are_layered_in_order() {
    // δ = 0.15 m is valid only on top of a layer that raises ω above it: alone it is an
    // error naming its file and the field; after the layer that sets ω = 0.2 m it walks.
    let dir = tempfile::tempdir().expect("temporary folder");
    let omega = dir.path().join("omega.toml");
    let delta = dir.path().join("delta.toml");
    std::fs::write(&omega, "[footstep]\nmax_lateral_exchange = 0.2\n").expect("write");
    std::fs::write(&delta, "[footstep]\nmin_lateral_exchange = 0.15\n").expect("write");
    let walk = |layers: &[&std::path::Path]| {
        let mut c = sim();
        c.args(["walk", "--robot", &robot(), "--duration", "0.2"]);
        for layer in layers {
            c.arg("--overrides").arg(layer);
        }
        c.output().expect("runs")
    };
    let out = walk(&[&delta]);
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains(&delta.display().to_string()) && e.contains("min_lateral_exchange"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    let out = walk(&[&delta, &omega]);
    assert!(
        !out.status.success(),
        "the first layer alone is already invalid"
    );
    let out = walk(&[&omega, &delta]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn walk_and_survey_json_state_the_parameters_provenance() {
    // As a sweep's `conditions.parameters`: the config, the layers in order, and whether
    // the pendulum is fitted (a layer `fit` wrote, no later layer setting a fitted key).
    let dir = tempfile::tempdir().expect("temporary folder");
    let fitted = dir.path().join("fitted.toml");
    common::write_fitted_layer(&fitted, &common::robot_dir().join("config.toml"));
    let by_hand = dir.path().join("by-hand.toml");
    std::fs::write(&by_hand, "[footstep]\npendulum_constant = 12.0\n").expect("write");
    let parameters = |subcommand: &str, layers: &[&std::path::Path]| {
        let json = dir.path().join(format!("{subcommand}.json"));
        let mut c = sim();
        c.args([
            subcommand,
            "--robot",
            &robot(),
            "--duration",
            "0.2",
            "--json",
        ])
        .arg(&json);
        if subcommand == "survey" {
            c.args(["--commands", "0,0,0", "--seeds", "1..1", "--quiet"]);
        }
        for layer in layers {
            c.arg("--overrides").arg(layer);
        }
        let out = c.output().expect("runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parses");
        v["parameters"].clone()
    };
    for subcommand in ["walk", "survey"] {
        let p = parameters(subcommand, &[]);
        assert_eq!(p["fitted"], false, "{subcommand}: {p}");
        assert!(p["overrides"].is_null(), "{subcommand}: {p}");
        assert!(
            p["config"]
                .as_str()
                .expect("config")
                .ends_with("config.toml"),
            "{p}"
        );
        let p = parameters(subcommand, &[&fitted]);
        assert_eq!(p["fitted"], true, "{subcommand}: {p}");
        assert_eq!(p["fitted_from"], "logs/in-place.csv", "{subcommand}: {p}");
        let p = parameters(subcommand, &[&fitted, &by_hand]);
        assert_eq!(
            p["fitted"], false,
            "{subcommand}: a later layer sets C: {p}"
        );
        let named = p["overrides"].as_str().expect("overrides");
        assert!(
            named.contains("fitted.toml") && named.contains("by-hand.toml"),
            "{named}"
        );
    }
}
