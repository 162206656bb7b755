//! `capture-step-fit LOG.csv [LOG.csv …] --out fitted.toml --json fit.json`

use capture_step_fit::cli::{FitArgs, run};
use clap::Parser;
use std::process::ExitCode;

/// Fit the capture-step pendulum (C, α, δ, ω, σ and the CoM offset) to CSV logs of a
/// robot walking open loop, and write a controller configuration with the fitted values.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Cli {
    #[command(flatten)]
    args: FitArgs,
}

fn main() -> ExitCode {
    match run(&Cli::parse().args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(2),
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
