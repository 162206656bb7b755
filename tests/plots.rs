//! The main job's plots and summary are written and are well-formed SVG/JSON.

use capture_step::pendulum_world::experiment::Experiment;
use capture_step::pendulum_world::plot;
use capture_step_core::footstep::FootstepConfig;

#[test]
fn plots_and_summary_are_written() {
    let mut e = Experiment::standard(FootstepConfig {
        latency: 0.0,
        ..FootstepConfig::default()
    });
    e.phases = 20;
    let report = e.run().unwrap();
    let dir = std::env::temp_dir().join(format!("capture-step-plots-{}", std::process::id()));
    plot::write_all(&e, &report, &dir).unwrap();
    for f in ["survival.svg", "recovery_forward.svg", "recovery_left.svg"] {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(
            text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
            "{f}"
        );
        assert!(text.contains("capture steps"), "{f} has a legend");
        assert!(text.matches("<polyline").count() >= 2, "{f} has curves");
    }
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert_eq!(summary.trim(), report.to_json());
    // Without delay there is no delay-aware curve (it would lie on the capturable one).
    let survival = std::fs::read_to_string(dir.join("survival.svg")).unwrap();
    assert!(!survival.contains("delay-aware bound"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn with_sensor_delay_the_survival_plot_draws_the_delay_aware_bound() {
    let mut e = Experiment::standard(FootstepConfig {
        latency: 0.03,
        ..FootstepConfig::default()
    });
    e.sensor = capture_step::pendulum_world::walkers::Sensor::gaussian(3, 0.0, 0.0, 1);
    e.phases = 12;
    let report = e.run().unwrap();
    let dir = std::env::temp_dir().join(format!("capture-step-plots-delay-{}", std::process::id()));
    plot::write_all(&e, &report, &dir).unwrap();
    let survival = std::fs::read_to_string(dir.join("survival.svg")).unwrap();
    // One legend entry per panel, with the panel's figure.
    assert_eq!(survival.matches("still capturable 30 ms late").count(), 4);
    for d in capture_step::pendulum_world::experiment::Direction::ALL {
        let r = report.get(d);
        assert!(
            r.delay_aware_limit <= r.capturability_limit + 1e-9,
            "{d:?}: {r:?}"
        );
        assert!(
            survival.contains(&format!("(delay-aware bound {:.2})", r.delay_aware_limit)),
            "{d:?}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
