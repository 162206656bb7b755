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
    std::fs::remove_dir_all(&dir).ok();
}
