//! The experiment's conditions as a user sets them (the example's flags): sensor delay
//! and Gaussian noise, the walking command, how the ZMP is realised; the per-phase
//! report; and the conditions carried into the JSON line.

use capture_step::pendulum_world::experiment::{
    Conditions, Direction, Experiment, PhaseRatioStats, PhaseRecord, Report, Simulation, WalkerKind,
};
use capture_step::pendulum_world::walkers::{Measurement, Sensor, ZmpRealisation};
use capture_step::pendulum_world::{Push, WorldLimits};
use capture_step_core::footstep::FootstepConfig;
use capture_step_core::joints::Side;
use capture_step_core::types::{ComState, Command};

fn truth(i: usize) -> Measurement {
    Measurement {
        com: ComState {
            x: i as f32 * 1e-3,
            vx: 0.0,
            y: 0.1,
            vy: 0.0,
        },
        support: if i % 7 < 3 { Side::Left } else { Side::Right },
        executed_exchange: None,
    }
}

#[test]
fn sensor_delays_by_whole_ticks_state_and_support_alike() {
    let mut s = Sensor::gaussian(3, 0.0, 0.0, 1);
    for i in 0..50 {
        let m = s.observe(truth(i));
        assert_eq!(m, truth(i.saturating_sub(3)), "tick {i}");
    }
}

#[test]
fn gaussian_noise_has_the_requested_standard_deviations() {
    let (sp, sv) = (0.005f64, 0.05f64);
    let mut s = Sensor::gaussian(0, sp as f32, sv as f32, 11);
    assert_eq!(s.noise_std(), [sp as f32 as f64, sv as f32 as f64]);
    let n = 40_000;
    let (mut sum, mut sum2, mut vsum2) = (0.0f64, 0.0f64, 0.0f64);
    let mut beyond_3_sigma = 0;
    for i in 0..n {
        let t = truth(i);
        let m = s.observe(t);
        let e = (m.com.x - t.com.x) as f64;
        let ev = (m.com.vy - t.com.vy) as f64;
        assert!(e.is_finite() && ev.is_finite());
        sum += e;
        sum2 += e * e;
        vsum2 += ev * ev;
        if e.abs() > 3.0 * sp {
            beyond_3_sigma += 1;
        }
    }
    let mean = sum / n as f64;
    let std = libm::sqrt(sum2 / n as f64 - mean * mean);
    let vstd = libm::sqrt(vsum2 / n as f64);
    // Standard error of the std estimate ≈ σ/√(2n) ≈ 0.35 %: 3 % is > 8 of them.
    assert!((std / sp - 1.0).abs() < 0.03, "position std {std}");
    assert!((vstd / sv - 1.0).abs() < 0.03, "velocity std {vstd}");
    assert!(mean.abs() < 4.0 * sp / libm::sqrt(n as f64), "mean {mean}");
    // Normal, not uniform: a uniform of the same σ never exceeds √3 σ; the normal
    // exceeds 3σ with probability 0.27 %.
    assert!(
        (40..=180).contains(&beyond_3_sigma),
        "{beyond_3_sigma} beyond 3σ"
    );
    // The uniform sensor's σ is its half-range / √3.
    let u = Sensor::new(0, 0.01, 0.1, 3);
    let [p, v] = u.noise_std();
    assert!((p - 0.01f32 as f64 / libm::sqrt(3.0)).abs() < 1e-12);
    assert!((v - 0.1f32 as f64 / libm::sqrt(3.0)).abs() < 1e-12);
}

fn config() -> FootstepConfig {
    FootstepConfig {
        latency: 0.0,
        ..FootstepConfig::default()
    }
}

fn simulation(zmp: ZmpRealisation) -> Simulation {
    let config = config();
    Simulation::with_zmp(
        WalkerKind::CaptureStep,
        &config,
        WorldLimits::matching(&config),
        Command::default(),
        Sensor::perfect(),
        2.0,
        zmp,
    )
    .unwrap()
}

#[test]
fn zmp_realisations() {
    let push = Push {
        offset: 0.0,
        delta_velocity: [0.2, 0.0],
    };
    // Exact: the world applies the controller's Z (within the foot); `new` is exact.
    let mut exact = simulation(ZmpRealisation::Exact);
    let mut default = {
        let config = config();
        Simulation::new(
            WalkerKind::CaptureStep,
            &config,
            WorldLimits::matching(&config),
            Command::default(),
            Sensor::perfect(),
            2.0,
        )
        .unwrap()
    };
    let mut centre = simulation(ZmpRealisation::Centre);
    let mut ankle = simulation(ZmpRealisation::Ankle);
    let mut exact_moved = false;
    let mut ankle_forward = false;
    for tick in 0..400 {
        let p = (tick == 200).then_some(push);
        let re = exact.tick(p);
        let rd = default.tick(p);
        assert_eq!(
            re, rd,
            "tick {tick}: Simulation::new is ZmpRealisation::Exact"
        );
        let z = exact.walker.last().unwrap().zmp;
        let l = exact.world.limits;
        assert!(
            (re.zmp[0] - (z.x as f64).clamp(-l.foot_half_length, l.foot_half_length)).abs() < 1e-12
        );
        exact_moved |= re.zmp[0].abs() > 1e-3;
        // Centre: the ZMP never leaves the ankle.
        let rc = centre.tick(p);
        assert_eq!(rc.zmp, [0.0, 0.0], "tick {tick}");
        // Ankle: on the nominal orbit the ankle does nothing; after a forward push it
        // pushes the ZMP forward, against the capture point's deviation.
        let ra = ankle.tick(p);
        if tick < 200 {
            assert!(ra.zmp[0].abs() < 1e-4, "tick {tick}: {:?}", ra.zmp);
        } else if tick < 210 {
            ankle_forward |= ra.zmp[0] > 0.01;
        }
    }
    assert!(exact_moved && ankle_forward);
    assert!(!exact.world.fallen && !centre.world.fallen && !ankle.world.fallen);
}

#[test]
fn phase_ratio_statistics() {
    let record = |capture_step: f64, bound: f64| PhaseRecord {
        phase: 0.0,
        time_in_step: 0.0,
        support: Side::Right,
        capture_step,
        bound,
        delay_aware_bound: bound / 2.0,
    };
    // Ratios 0.1 … 2.0 in steps of 0.1 (20 values) plus one with no bound.
    let mut records: Vec<PhaseRecord> = (1..=20).map(|k| record(k as f64, 10.0)).collect();
    records.push(record(0.0, 0.0));
    let s = PhaseRatioStats::of(&records).unwrap();
    assert_eq!(s.phases, 20);
    // Nearest rank: ⌈0.05·20⌉ = 1st smallest.
    assert_eq!(s.p5, 0.1);
    assert!((s.median - 1.05).abs() < 1e-12);
    assert_eq!(PhaseRatioStats::of(&[record(1.0, 0.0)]), None);
    // Against the delay-aware bound (half the bound here): twice the ratios.
    let d = PhaseRatioStats::of_delay_aware(&records).unwrap();
    assert_eq!((d.phases, d.p5), (20, 0.2));
    assert!((d.median - 2.1).abs() < 1e-12);
}

#[test]
fn conditions_are_in_the_json_line() {
    let mut config = config();
    config.latency = 0.05;
    let mut e = Experiment::standard(config);
    e.sensor = Sensor::gaussian(5, 0.005, 0.05, 7);
    e.command = Command::new(0.5, 0.0, 0.0);
    e.zmp = ZmpRealisation::Ankle;
    let c = e.conditions();
    assert!((c.latency - 0.05).abs() < 1e-6 && (c.controller_latency - 0.05).abs() < 1e-6);
    assert_eq!(c.command, [0.5, 0.0, 0.0]);
    let report = Report {
        conditions: c,
        ..Report::default()
    };
    let json = report.to_json();
    assert!(
        json.contains(
            "\"conditions\": {\"latency\": 0.05, \"controller_latency\": 0.05, \"noise\": [0.005, 0.05], \"command\": [0.5, 0.0, 0.0], \"zmp\": \"ankle\""
        ),
        "{json}"
    );
    assert!(json.ends_with('}') && !json.contains("NaN") && !json.contains("inf"));
    assert_eq!(Conditions::default().zmp, ZmpRealisation::Exact);
}

#[test]
fn per_phase_limits_stay_within_the_per_phase_bound_while_walking() {
    // Walking forward under delay and noise, a few phases: the per-phase capture-step
    // limit never exceeds the capturability bound of the state at the push (the bound
    // is computed for that state, walking or not), and the summary is consistent.
    let mut config = config();
    config.latency = 0.03;
    let mut e = Experiment::standard(config);
    e.sensor = Sensor::gaussian(3, 0.002, 0.02, 5);
    e.command = Command::new(0.5, 0.0, 0.0);
    e.phases = 8;
    e.per_phase = true;
    let (report, details) = e.run_detailed().unwrap();
    assert_eq!(details.len(), 4);
    for (d, records) in &details {
        assert_eq!(records.len(), 8);
        for r in records {
            assert!(r.bound.is_finite() && r.bound > 0.0, "{d:?}: {r:?}");
            // The bound is bisected to 1e-4 m/s below the exact edge.
            assert!(r.capture_step <= r.bound + 1e-4 + 1e-9, "{d:?}: {r:?}");
            assert!(
                (0.0..e.config.max_step_time as f64).contains(&r.time_in_step),
                "{d:?}: {r:?}"
            );
        }
        let stats = report.get(*d).phase_ratio.unwrap();
        assert_eq!(stats, PhaseRatioStats::of(records).unwrap());
        assert!(
            stats.p5 <= stats.median && stats.median <= 1.0 + 1e-3,
            "{stats:?}"
        );
    }
    // Forward and backward differ when walking forward (the bound alone shows it).
    let bound = |d: Direction| {
        details
            .iter()
            .find(|(x, _)| *x == d)
            .map(|(_, r)| r.iter().map(|p| p.bound).sum::<f64>())
            .unwrap()
    };
    assert!(bound(Direction::Backward) > bound(Direction::Forward));
    assert_eq!(report.conditions.command, [0.5, 0.0, 0.0]);
}
