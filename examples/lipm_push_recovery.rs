//! Push recovery in the pendulum world: open loop vs capture steps vs the
//! capturability bound. Prints a table, then one JSON object as its last line.
//!
//! `cargo run --release --example lipm_push_recovery [-- --deadbeat] [--no-tipping-guard] [--phases N] [--seed S] [--foot L,W] [--no-plot]`
use capture_step::pendulum_world::experiment::{Direction, Experiment};
use capture_step::pendulum_world::plot;
use capture_step_core::footstep::{FootstepConfig, SagittalStepStrategy, ZmpBounds};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    // The pendulum world measures the CoM state exactly and without delay: l = 0.
    let mut config = FootstepConfig {
        latency: 0.0,
        ..FootstepConfig::default()
    };
    if args.iter().any(|a| a == "--no-tipping-guard") {
        config.lateral_tipping_guard = false;
    }
    if args.iter().any(|a| a == "--deadbeat") {
        config.sagittal_step = SagittalStepStrategy::NextStepDeadbeat;
    }
    if let Some(i) = args.iter().position(|a| a == "--foot") {
        // Half-length,half-width of the world's foot (m), e.g. `--foot 0.10,0.05`.
        let parsed: Option<Vec<f64>> = args
            .get(i + 1)
            .map(|s| s.split(',').filter_map(|v| v.parse().ok()).collect());
        match parsed.as_deref() {
            Some([l, w]) if *l > 0.0 && *w > 0.0 => {
                // The same foot for the controller's ZMP bounds and the world.
                config.zmp_bounds = ZmpBounds {
                    x_min: -*l as f32,
                    x_max: *l as f32,
                    y_min: -*w as f32,
                    y_max: *w as f32,
                };
            }
            _ => {
                eprintln!("error: --foot takes HALF_LENGTH,HALF_WIDTH in metres, both positive");
                std::process::exit(2);
            }
        }
    }
    let mut experiment = Experiment::standard(config);
    if let Some(i) = args.iter().position(|a| a == "--seed") {
        if let Some(n) = args.get(i + 1).and_then(|s| s.parse().ok()) {
            experiment.seed = n;
        }
    }
    if let Some(i) = args.iter().position(|a| a == "--phases") {
        if let Some(n) = args.get(i + 1).and_then(|s| s.parse().ok()) {
            experiment.phases = n;
        }
    }
    eprintln!(
        "pendulum world: foot ±{:.3} m × ±{:.3} m, {} push phases over a {:.2} s gait cycle, walking in place, grid {:.2} m/s, survival >= {:.0} % for {:.1} s",
        experiment.limits.foot_half_length,
        experiment.limits.foot_half_width,
        experiment.phases,
        experiment.cycle_duration(),
        experiment.grid_step,
        experiment.required_fraction * 100.0,
        experiment.horizon
    );
    let start = std::time::Instant::now();
    let report = match experiment.run() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    println!(
        "{:<10} {:>10} {:>13} {:>15} {:>8} {:>8}",
        "direction", "open_loop", "capture_step", "capturability", "CS/OL", "CS/cap"
    );
    for d in Direction::ALL {
        let r = report.get(d);
        println!(
            "{:<10} {:>10.2} {:>13.2} {:>15.2} {:>8.2} {:>8.2}",
            d.name(),
            r.open_loop,
            r.capture_step,
            r.capturability_limit,
            r.capture_step / r.open_loop.max(1e-9),
            r.capture_step / r.capturability_limit.max(1e-9)
        );
    }
    if !args.iter().any(|a| a == "--no-plot") {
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
