//! How long fitting a 60 s, 100 Hz log takes: six commands of 10 s each (in place,
//! forward, backward, sideways both ways, slow forward) from the pendulum world, with
//! the issue's noise and spikes.
//!
//! `CARGO_TARGET_DIR=/work/tgt-fit cargo bench -p capture-step-fit --bench fit`

#[path = "../tests/common/mod.rs"]
mod common;

use capture_step_core::footstep::FootstepConfig;
use capture_step_fit::{FitOptions, Log, fit_logs, read_log_from_reader};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn logs() -> (Vec<String>, Vec<Log>) {
    let cfg = FootstepConfig::default();
    let texts: Vec<String> = common::COMMANDS
        .iter()
        .enumerate()
        .map(|(i, cmd)| {
            common::generate(
                &cfg,
                *cmd,
                10.0,
                &common::Disturbance::issue(40 + i as u64, [0.0; 2]),
            )
            .csv
        })
        .collect();
    let logs = texts
        .iter()
        .enumerate()
        .map(|(i, t)| {
            read_log_from_reader(&format!("bench-{i}.csv"), t.as_bytes()).expect("valid log")
        })
        .collect();
    (texts, logs)
}

fn bench(c: &mut Criterion) {
    let (texts, logs) = logs();
    let rows: usize = logs.iter().map(|l| l.samples.len()).sum();
    assert!(rows >= 5990, "{rows} rows");
    let options = FitOptions::default();
    let mut group = c.benchmark_group("fit_60s_100Hz");
    group.sample_size(10);
    group.bench_function("fit_logs", |b| {
        b.iter(|| fit_logs(black_box(&logs), &options).expect("fit"))
    });
    group.bench_function("read_and_fit", |b| {
        b.iter(|| {
            let logs: Vec<Log> = texts
                .iter()
                .enumerate()
                .map(|(i, t)| {
                    read_log_from_reader(&format!("bench-{i}.csv"), t.as_bytes()).expect("valid")
                })
                .collect();
            fit_logs(black_box(&logs), &options).expect("fit")
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
