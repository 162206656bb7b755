//! Push recovery in the pendulum world: open loop vs capture steps vs the
//! capturability bound. Prints a table, the per-phase report, then one JSON object as
//! its last line.
//!
//! `cargo run --release --example lipm_push_recovery -- [--latency S] [--controller-latency S]
//! [--noise POS,VEL] [--command VX,VY,VYAW] [--zmp exact|ankle|centre] [--deadbeat]
//! [--no-tipping-guard] [--phases N] [--seed S] [--noise-seed S] [--foot L,W]
//! [--no-per-phase] [--no-plot]` (`--help` describes each). An unknown or malformed
//! flag is an error (exit status 2).
use capture_step::pendulum_world::experiment::{Direction, Experiment, PhaseRecord, Report};
use capture_step::pendulum_world::plot;
use capture_step::pendulum_world::walkers::{Sensor, ZmpRealisation};
use capture_step_core::footstep::{FootstepConfig, SagittalStepStrategy, ZmpBounds};
use capture_step_core::joints::Side;
use capture_step_core::types::Command;
use clap::{Parser, ValueEnum};

/// How the world realises the capture-step controller's ZMP.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ZmpArg {
    /// Exactly as commanded (clipped to the foot).
    Exact,
    /// By the open loop's stiff-ankle law instead of the controller's ZMP.
    Ankle,
    /// Not at all: the ZMP stays at the foot's centre.
    #[value(alias = "center")]
    Centre,
}

impl From<ZmpArg> for ZmpRealisation {
    fn from(z: ZmpArg) -> Self {
        match z {
            ZmpArg::Exact => ZmpRealisation::Exact,
            ZmpArg::Ankle => ZmpRealisation::Ankle,
            ZmpArg::Centre => ZmpRealisation::Centre,
        }
    }
}

/// Push recovery in the pendulum world: for each push direction the largest push
/// (m/s) survived at >= 95 % of random push phases by the open-loop gait and by capture
/// steps, against the capturability bound of the same pendulum.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Delay of the CoM state (and support foot) the controller sees, s; a whole
    /// number of control periods (0.01 s). Also sets the controller's `latency`
    /// parameter unless --controller-latency is given.
    #[arg(long, value_name = "S", default_value_t = 0.0, value_parser = seconds)]
    latency: f64,
    /// The controller's `latency` parameter, s (default: the value of --latency).
    #[arg(long, value_name = "S", value_parser = seconds)]
    controller_latency: Option<f64>,
    /// Standard deviations of the measured CoM position (m) and velocity (m/s):
    /// zero-mean Gaussian, independent per axis and tick, seeded by --noise-seed.
    #[arg(long, value_name = "POS,VEL", value_parser = noise_pair)]
    noise: Option<[f64; 2]>,
    /// Seed of the sensor noise.
    #[arg(long, value_name = "S", default_value_t = 7)]
    noise_seed: u64,
    /// Walk at this command V̌ (each in [-1, 1]) instead of in place; the pushes then
    /// happen while walking.
    #[arg(long, value_name = "VX,VY,VYAW", value_parser = command_triple, allow_hyphen_values = true)]
    command: Option<[f64; 3]>,
    /// How the world realises the capture-step controller's ZMP.
    #[arg(long, value_enum, default_value_t = ZmpArg::Exact)]
    zmp: ZmpArg,
    /// Turn on the sagittal deadbeat step extension (docs/paper-notes.md, N3).
    #[arg(long)]
    deadbeat: bool,
    /// Turn off the lateral tipping guard (Eq. 27 as printed).
    #[arg(long)]
    no_tipping_guard: bool,
    /// The predictive filter's blend gain k of Eq. (26), 1/(m or m/s) (default: the
    /// controller's, the paper's 0.5).
    #[arg(long, value_name = "K")]
    filter_gain: Option<f64>,
    /// Number of random push phases.
    #[arg(long, value_name = "N", default_value_t = 200, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    phases: u32,
    /// Seed of the push phases.
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// Half-length,half-width of the foot (m), for the world and the controller's ZMP
    /// bounds alike, e.g. 0.10,0.05.
    #[arg(long, value_name = "L,W", value_parser = foot_pair)]
    foot: Option<[f64; 2]>,
    /// Skip the per-phase report (capture-step limit / capturability bound per phase).
    #[arg(long)]
    no_per_phase: bool,
    /// Skip the plots and out/pendulum/summary.json.
    #[arg(long)]
    no_plot: bool,
}

fn finite_number(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("`{s}` is not finite"))
    }
}

fn seconds(s: &str) -> Result<f64, String> {
    let v = finite_number(s)?;
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} is outside [0, 1] s"))
    }
}

fn list<const N: usize>(s: &str, what: &str) -> Result<[f64; N], String> {
    let values = s
        .split(',')
        .map(finite_number)
        .collect::<Result<Vec<f64>, String>>()?;
    values
        .try_into()
        .map_err(|_| format!("expected {N} comma-separated numbers ({what}), got `{s}`"))
}

fn noise_pair(s: &str) -> Result<[f64; 2], String> {
    let v = list::<2>(s, "POS,VEL")?;
    if v.iter().all(|&x| (0.0..=1.0).contains(&x)) {
        Ok(v)
    } else {
        Err("noise standard deviations must be in [0, 1]".to_string())
    }
}

fn command_triple(s: &str) -> Result<[f64; 3], String> {
    let v = list::<3>(s, "VX,VY,VYAW")?;
    if v.iter().all(|&x| (-1.0..=1.0).contains(&x)) {
        Ok(v)
    } else {
        Err("each command component must be in [-1, 1]".to_string())
    }
}

fn foot_pair(s: &str) -> Result<[f64; 2], String> {
    let v = list::<2>(s, "HALF_LENGTH,HALF_WIDTH")?;
    if v.iter().all(|&x| x > 0.0 && x <= 0.5) {
        Ok(v)
    } else {
        Err("foot half-length and half-width must be in (0, 0.5] m".to_string())
    }
}

fn fail(message: &str) -> ! {
    eprintln!("error: {message}");
    std::process::exit(2);
}

/// The experiment the flags describe.
fn experiment(args: &Args) -> Result<Experiment, String> {
    let mut config = FootstepConfig {
        latency: args.controller_latency.unwrap_or(args.latency) as f32,
        ..FootstepConfig::default()
    };
    config.lateral_tipping_guard = !args.no_tipping_guard;
    if let Some(k) = args.filter_gain {
        config.filter_gain = k as f32;
    }
    if args.deadbeat {
        config.sagittal_step = SagittalStepStrategy::NextStepDeadbeat;
    }
    if let Some([l, w]) = args.foot {
        // The same foot for the controller's ZMP bounds and the world.
        config.zmp_bounds = ZmpBounds {
            x_min: -l as f32,
            x_max: l as f32,
            y_min: -w as f32,
            y_max: w as f32,
        };
    }
    config.validate().map_err(|e| e.to_string())?;
    let period = config.control_period as f64;
    let ticks = libm::round(args.latency / period);
    if libm::fabs(ticks * period - args.latency) > 1e-6 {
        return Err(format!(
            "--latency {} is not a whole number of control periods ({period:.3} s)",
            args.latency
        ));
    }
    let mut e = Experiment::standard(config);
    if let Some([x, y, yaw]) = args.command {
        e.command = Command::new(x as f32, y as f32, yaw as f32);
    }
    let [pos, vel] = args.noise.unwrap_or([0.0, 0.0]);
    e.sensor = Sensor::gaussian(ticks as usize, pos as f32, vel as f32, args.noise_seed);
    e.zmp = args.zmp.into();
    e.phases = args.phases as usize;
    if let Some(seed) = args.seed {
        e.seed = seed;
    }
    e.per_phase = !args.no_per_phase;
    Ok(e)
}

/// The nearest-rank q-quantile of `v` (sorted in place); NaN if `v` is empty.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len().max(1));
    v.get(rank - 1).copied().unwrap_or(f64::NAN)
}

/// The phases with a positive bound, worst ratio first, and how many make up 5 %.
fn worst_phases(records: &[PhaseRecord]) -> (Vec<&PhaseRecord>, usize) {
    let mut worst: Vec<&PhaseRecord> = records.iter().filter(|r| r.ratio().is_some()).collect();
    worst.sort_by(|a, b| {
        a.ratio()
            .unwrap_or(0.0)
            .total_cmp(&b.ratio().unwrap_or(0.0))
    });
    let n = (0.05 * worst.len() as f64).ceil() as usize;
    (worst, n)
}

fn print_phase_report(e: &Experiment, report: &Report, details: &[(Direction, Vec<PhaseRecord>)]) {
    println!();
    println!(
        "per phase: capture-step limit / capturability bound at that phase ({} phases; limit = largest grid push with every smaller grid push survived)",
        e.phases
    );
    println!(
        "{:<10} {:>8} {:>8} {:>8} {:>8} {:>10} {:>10} {:>10} {:>12} {:>12}",
        "direction",
        "median",
        "p5",
        "min",
        "max",
        "CS med",
        "bound med",
        "bound p5",
        "delay med",
        "delay p5"
    );
    for (d, records) in details {
        let Some(stats) = report.get(*d).phase_ratio else {
            println!("{:<10} (no phase with a positive bound)", d.name());
            continue;
        };
        let (worst, _) = worst_phases(records);
        let ratio = |r: Option<&&PhaseRecord>| r.and_then(|r| r.ratio()).unwrap_or(f64::NAN);
        let mut bounds: Vec<f64> = records.iter().map(|r| r.bound).collect();
        let mut limits: Vec<f64> = records.iter().map(|r| r.capture_step).collect();
        let delay = report.get(*d).delay_aware_ratio;
        println!(
            "{:<10} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>10.2} {:>10.3} {:>10.3} {:>12.3} {:>12.3}",
            d.name(),
            stats.median,
            stats.p5,
            ratio(worst.first()),
            ratio(worst.last()),
            quantile(&mut limits, 0.5),
            quantile(&mut bounds.clone(), 0.5),
            quantile(&mut bounds, 0.05),
            delay.map_or(f64::NAN, |s| s.median),
            delay.map_or(f64::NAN, |s| s.p5),
        );
    }
    println!(
        "(delay med / delay p5: the same ratios to the delay-aware bound, what a controller sampled every period that walks this gait can recover seeing the state the sensor's delay late)"
    );
    let ceilings: Vec<String> = details
        .iter()
        .map(|(d, records)| {
            let mut r: Vec<f64> = records
                .iter()
                .filter(|r| r.bound > 0.0)
                .map(|r| r.delay_aware_bound / r.bound)
                .collect();
            format!("{} {:.3}", d.name(), quantile(&mut r, 0.05))
        })
        .collect();
    println!(
        "ceiling: p5 of delay-aware bound / bound, the best p5 such a controller could reach: {}",
        ceilings.join(", ")
    );
    for (d, records) in details {
        let (worst, n) = worst_phases(records);
        let rows: Vec<String> = worst
            .iter()
            .take(n)
            .map(|r| {
                format!(
                    "{:.2}s/{}: {:.2}/{:.3}/{:.3}",
                    r.time_in_step,
                    match r.support {
                        Side::Left => "L",
                        Side::Right => "R",
                    },
                    r.capture_step,
                    r.bound,
                    r.delay_aware_bound
                )
            })
            .collect();
        println!(
            "worst 5 % {:<8} (time in step/support: CS/bound/delay-aware bound) {}",
            d.name(),
            rows.join(", ")
        );
    }
}

fn main() {
    let args = Args::parse();
    let experiment = experiment(&args).unwrap_or_else(|m| fail(&m));
    let c = experiment.conditions();
    let walking = if c.command.iter().all(|&v| v == 0.0) {
        "walking in place".to_string()
    } else {
        format!(
            "walking at V = ({}, {}, {})",
            c.command[0], c.command[1], c.command[2]
        )
    };
    eprintln!(
        "pendulum world: foot ±{:.3} m × ±{:.3} m, {} push phases over a {:.2} s gait cycle, {walking}, grid {:.2} m/s, survival >= {:.0} % for {:.1} s",
        experiment.limits.foot_half_length,
        experiment.limits.foot_half_width,
        experiment.phases,
        experiment.cycle_duration(),
        experiment.grid_step,
        experiment.required_fraction * 100.0,
        experiment.horizon
    );
    eprintln!(
        "conditions: state delay {:.3} s, controller latency {:.3} s, noise σ {:.4} m / {:.4} m/s (seed {}), ZMP {}",
        c.latency,
        c.controller_latency,
        c.noise[0],
        c.noise[1],
        args.noise_seed,
        c.zmp.name()
    );
    let start = std::time::Instant::now();
    let (report, details) = match experiment.run_detailed() {
        Ok(r) => r,
        Err(e) => fail(&e.to_string()),
    };
    println!(
        "{:<10} {:>10} {:>13} {:>15} {:>12} {:>8} {:>8} {:>8}",
        "direction",
        "open_loop",
        "capture_step",
        "capturability",
        "delay-aware",
        "CS/OL",
        "CS/cap",
        "CS/delay"
    );
    for d in Direction::ALL {
        let r = report.get(d);
        println!(
            "{:<10} {:>10.2} {:>13.2} {:>15.2} {:>12.2} {:>8.2} {:>8.2} {:>8.2}",
            d.name(),
            r.open_loop,
            r.capture_step,
            r.capturability_limit,
            r.delay_aware_limit,
            r.capture_step / r.open_loop.max(1e-9),
            r.capture_step / r.capturability_limit.max(1e-9),
            r.capture_step / r.delay_aware_limit.max(1e-9)
        );
    }
    if experiment.per_phase {
        print_phase_report(&experiment, &report, &details);
    }
    if !args.no_plot {
        let dir = std::path::Path::new("out/pendulum");
        match plot::write_all(&experiment, &report, dir) {
            Ok(()) => eprintln!(
                "plots and summary in {}/ (survival.svg, recovery_forward.svg, recovery_left.svg, summary.json)",
                dir.display()
            ),
            Err(e) => {
                eprintln!("error: writing the plots failed: {e}");
                std::process::exit(1);
            }
        }
    }
    eprintln!("({:.1} s)", start.elapsed().as_secs_f64());
    println!("{}", report.to_json());
}
