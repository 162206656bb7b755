//! `capture-step-sim`: the command-line front end of the MuJoCo world.
//!
//! ```text
//! capture-step-sim walk --robot capture-step-sim/robots/nimbro-op2-class \
//!     --command 0.3,0,0 --duration 20 --json out/walk.json --csv out/walk.csv --seed 1
//! ```
use capture_step_sim::log::write_csv;
use capture_step_sim::sim::{Scenario, run_robot};
use capture_step_sim::{Robot, SimError};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "capture-step-sim",
    version,
    about = "MuJoCo worlds for the capture-step controller"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Stand for a second, then walk at a command; print and write the summary.
    Walk {
        /// The robot folder (robot.xml, joints.toml, config.toml).
        #[arg(long, default_value = "capture-step-sim/robots/nimbro-op2-class")]
        robot: PathBuf,
        /// The command V̌ as VX,VY,VYAW, each in [-1, 1].
        #[arg(long, default_value = "0,0,0", value_parser = parse_command, allow_hyphen_values = true)]
        command: [f32; 3],
        /// Simulated time, s.
        #[arg(long, default_value_t = 20.0)]
        duration: f64,
        /// Write the one-line JSON summary here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Write the per-tick CSV log here.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Seed of the sensor noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Walk on the open-loop gait (capture steps off).
        #[arg(long)]
        open_loop: bool,
        /// Only stand in the halt pose (no walking request).
        #[arg(long)]
        stand: bool,
        /// Write a video of the run here (.mp4, or .gif); needs the `video` feature and ffmpeg.
        #[arg(long)]
        video: Option<PathBuf>,
    },
}

fn parse_command(text: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y, yaw] = parts.as_slice() else {
        return Err(format!("expected VX,VY,VYAW (three numbers), got `{text}`"));
    };
    let num = |s: &str| {
        s.parse::<f32>()
            .map_err(|e| format!("`{s}` is not a number: {e}"))
    };
    let c = [num(x)?, num(y)?, num(yaw)?];
    if c.iter().all(|v| v.is_finite() && (-1.0..=1.0).contains(v)) {
        Ok(c)
    } else {
        Err(format!(
            "every component must lie within [-1, 1], got `{text}`"
        ))
    }
}

fn write(path: &PathBuf, text: &str) -> Result<(), SimError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::write(path, text).map_err(|source| SimError::Io {
        path: path.clone(),
        source,
    })
}

fn run(cli: Cli) -> Result<(), SimError> {
    match cli.command {
        Cmd::Walk {
            robot,
            command,
            duration,
            json,
            csv,
            seed,
            open_loop,
            stand,
            video,
        } => {
            let robot = Robot::load(&robot)?;
            let mut scenario = if stand {
                Scenario::stand(duration)
            } else {
                Scenario::walk(command, duration)
            };
            scenario.closed_loop = !open_loop;
            let result = run_with_video(&robot, &scenario, seed, video.as_deref())?;
            let line = serde_json::to_string(&result.summary)
                .map_err(|e| SimError::Scenario(format!("cannot encode the summary: {e}")))?;
            if let Some(path) = &csv {
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
                        path: dir.to_path_buf(),
                        source,
                    })?;
                }
                write_csv(path, &result.log)?;
                eprintln!("wrote {}", path.display());
            }
            if let Some(path) = &json {
                write(path, &format!("{line}\n"))?;
                eprintln!("wrote {}", path.display());
            }
            println!("{line}");
            Ok(())
        }
    }
}

#[cfg(feature = "video")]
fn run_with_video(
    robot: &Robot,
    scenario: &Scenario,
    seed: u64,
    video: Option<&std::path::Path>,
) -> Result<capture_step_sim::WalkResult, SimError> {
    let Some(path) = video else {
        return run_robot(robot, scenario, seed, |_, _| Ok(()));
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let mut writer = capture_step_sim::video::VideoWriter::new(&robot.model, path, 25)?;
    let result = run_robot(robot, scenario, seed, |data, time| writer.frame(data, time))?;
    let frames = writer.finish()?;
    eprintln!("wrote {} ({frames} frames)", path.display());
    Ok(result)
}

#[cfg(not(feature = "video"))]
fn run_with_video(
    robot: &Robot,
    scenario: &Scenario,
    seed: u64,
    video: Option<&std::path::Path>,
) -> Result<capture_step_sim::WalkResult, SimError> {
    if video.is_some() {
        return Err(SimError::Scenario(
            "--video needs a build with `--features video` (and ffmpeg)".into(),
        ));
    }
    run_robot(robot, scenario, seed, |_, _| Ok(()))
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
