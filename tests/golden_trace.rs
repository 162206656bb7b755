//! Golden trace (`capture_step::golden`): 2400 ticks of generated sensor data (standing,
//! starting, walking, a push, stopping, standing) through `Controller::tick`. The output
//! bits hash to the value stored in `tests/golden/tick_trace.fnv64`; debug and release
//! builds must agree (`scripts/test.sh` runs this test in both, and the same trace on the
//! emulated Cortex-M4F). Regenerate deliberately with
//! `UPDATE_GOLDEN=1 cargo test --test golden_trace`.

use capture_step::golden;

const GOLDEN: &str = "tests/golden/tick_trace.fnv64";

#[test]
fn golden_trace_is_reproduced_bit_for_bit() {
    let mut modes = Vec::new();
    let outcome = golden::run(|c, s| c.tick(s), |_, m| modes.push(m)).unwrap();
    // The trace exercises what it claims to.
    assert!(outcome.all_finite);
    assert!(outcome.modes_as_expected, "{modes:?}");
    assert_eq!(modes, golden::EXPECTED_MODES.to_vec());
    assert!(
        outcome.exchanges > 20,
        "{} support exchanges",
        outcome.exchanges
    );

    let value = format!("{:016x}", outcome.hash);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(GOLDEN);
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::write(&path, format!("{value}\n")).unwrap();
    }
    let stored = std::fs::read_to_string(&path)
        .expect("golden hash file missing (UPDATE_GOLDEN=1 writes it)");
    assert_eq!(
        stored.trim(),
        value,
        "the tick trace changed: if deliberate, regenerate it (see the module docs)"
    );
}
