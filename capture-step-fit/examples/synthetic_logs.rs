//! Writes synthetic open-loop logs from the pendulum world, for trying the tool:
//!
//! ```text
//! cargo run --release -p capture-step-fit --example synthetic_logs -- OUT_DIR [SECONDS] [far]
//! cargo run --release -p capture-step-fit -- OUT_DIR/*.csv --out fitted.toml --json fit.json
//! ```
//!
//! One log per command (in place, forward, backward, sideways both ways, slow
//! forward), `SECONDS` each (default 10), with 2 mm / 2 cm/s Gaussian noise and
//! ±0.5 m/s spikes on the first three rows after each exchange; `far` uses the
//! parameter set C = 3.5, α = 0.05, δ = 0.07, ω = 0.12, σ = 0.08 instead of the
//! reference robot's.

#[path = "../tests/common/mod.rs"]
mod common;

use capture_step_core::footstep::FootstepConfig;

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(dir) = args.first() else {
        eprintln!("usage: synthetic_logs OUT_DIR [SECONDS] [far]");
        return std::process::ExitCode::FAILURE;
    };
    let seconds = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let far = args.iter().any(|a| a == "far");
    let cfg = if far {
        common::far_config()
    } else {
        FootstepConfig::default()
    };
    if let Err(e) = std::fs::create_dir_all(dir) {
        eprintln!("{dir}: {e}");
        return std::process::ExitCode::FAILURE;
    }
    let tag = if far { "far" } else { "ref" };
    let logs = common::write_logs(
        std::path::Path::new(dir),
        tag,
        &cfg,
        seconds,
        &common::Disturbance::issue(1, [0.0, 0.0]),
    );
    for (path, _) in &logs {
        println!("{}", path.display());
    }
    println!(
        "truth: C = {}, alpha = {}, delta = {}, omega = {}, sigma = {}",
        cfg.pendulum_constant,
        cfg.lateral_apex_distance,
        cfg.min_lateral_exchange,
        cfg.max_lateral_exchange,
        cfg.sagittal_exchange
    );
    std::process::ExitCode::SUCCESS
}
