//! Software in the loop: the NUC binary, started as a user would, drives the servo
//! emulator over a Linux pseudo-terminal for 10 s at 100 Hz, then shuts down cleanly.
//!
//! Checked against the emulator's side (its own count of instruction packets and of
//! goal changes, its torque state), not only against what the NUC binary says. No
//! wall-clock asserts: the machine may be loaded; the number of cycles is set by the
//! schedule (10 s × 100 Hz), the timeouts are bounded loosely, and what depends on
//! the emulator being scheduled in time (timeouts, safe stops) may fail in four of
//! five runs (see the test).

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

fn fields(line: &str) -> HashMap<String, String> {
    line.split_whitespace()
        .filter_map(|kv| kv.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

fn num(map: &HashMap<String, String>, key: &str) -> u64 {
    map.get(key)
        .unwrap_or_else(|| panic!("no {key} in {map:?}"))
        .parse()
        .unwrap()
}

/// One SIL run: the NUC binary against a fresh emulator. Every check that does not
/// depend on how the two processes are scheduled is asserted here; returns `Err` with
/// the reason when only a scheduling-dependent check failed (the emulator was
/// descheduled long enough for a set-up that timed out three times, timeouts, a safe
/// stop or a halted walk).
fn run_once() -> Result<(), String> {
    let mut emu = Command::new(env!("CARGO_BIN_EXE_servo-emulator"))
        .args(["--servos", "20", "--model", "xm430", "--idle-exit", "20"])
        .stdout(Stdio::piped())
        .spawn()
        .expect("start servo-emulator");
    let mut lines = BufReader::new(emu.stdout.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    let path = first.strip_prefix("PTY ").expect("PTY line").to_string();

    let nuc = Command::new(env!("CARGO_BIN_EXE_capture-step-nuc"))
        .args([
            "--port",
            &path,
            "--baud",
            "1000000",
            "--read",
            "sync",
            "--rate",
            "100",
            "--duration",
            "10",
            "--walk",
            "--imu",
            "none",
            "--margin-us",
            "3000",
        ])
        .output()
        .expect("run capture-step-nuc");
    let stdout = String::from_utf8_lossy(&nuc.stdout);
    let stderr = String::from_utf8_lossy(&nuc.stderr);
    println!("nuc stdout: {stdout}\nnuc stderr: {stderr}");
    if !nuc.status.success() && stderr.contains("set-up failed: Timeout") {
        // Every set-up transaction is sent three times; a host too loaded to schedule
        // the emulator within 3 ms three times in a row still fails the set-up.
        let _ = emu.kill();
        let _ = emu.wait();
        return Err(format!("set-up timed out: {}", stderr.trim()));
    }
    assert!(nuc.status.success(), "exit status {:?}", nuc.status);

    let rest: Vec<String> = lines.map(|l| l.unwrap()).collect();
    let status = emu.wait().unwrap();
    println!("emulator: {rest:?}");
    assert!(status.success());

    let summary = stdout
        .lines()
        .find(|l| l.starts_with("SUMMARY"))
        .expect("SUMMARY line");
    let s = fields(summary);
    let cycles = num(&s, "cycles");
    // 10 s at 100 Hz: 1000 periods, each run or (descheduled) skipped.
    assert_eq!(cycles + num(&s, "skipped"), 1000);
    assert!(cycles >= 950, "{cycles} cycles");
    assert_eq!(s["shutdown"], "ok");
    assert_eq!(s["interrupted"], "false");
    assert_eq!(num(&s, "write_errors"), 0);
    assert_eq!(num(&s, "checksum"), 0, "a PTY does not flip bits");

    // The emulator's side: torque came on for all 20 during the set-up and went off for
    // all 20 at the end; it received every instruction the NUC sent, intact.
    assert!(rest.iter().any(|l| l == "TORQUE 20"), "{rest:?}");
    let done = rest.iter().find(|l| l.starts_with("DONE")).expect("DONE");
    let d = fields(done);
    assert_eq!(d["shutdown_seen"], "true");
    assert_eq!(num(&d, "torque_on"), 0);
    assert_eq!(num(&d, "rejected"), 0);
    assert_eq!(num(&d, "instructions"), num(&s, "transactions"));
    // One goal Sync Write per cycle, so never more goal changes than cycles.
    let changes = num(&d, "goal_changes");
    assert!(
        changes <= cycles,
        "{changes} goal changes in {cycles} cycles"
    );

    // Scheduling-dependent: few timeouts (at most 5 % of the cycles), never a safe
    // stop, and the goals changed in most cycles (walking, not halted).
    let timeouts = num(&s, "timeouts");
    let safe_stops = num(&s, "safe_stops");
    if timeouts > cycles / 20 || safe_stops != 0 || changes < cycles * 9 / 10 {
        return Err(format!(
            "{timeouts} timeouts, {safe_stops} safe stops, {changes} goal changes in {cycles} cycles"
        ));
    }
    Ok(())
}

/// A loaded 2-core machine can deschedule the emulator past several 10 ms deadlines in a
/// row; the loop then does what it must (five stale cycles: safe stop), and the run
/// says nothing about the code. So: every run passes every scheduling-independent
/// check, and one of at most [`ATTEMPTS`] runs must also pass the scheduling-dependent
/// ones. A bug in the loop's recovery fails them all. (Five, not three, since a clean
/// CI run on 2026-12-24 had all three of its runs disturbed — 36, 0 (a set-up timeout)
/// and 4 timeouts — and the test alone passed at once on the same clone.)
#[test]
fn nuc_binary_drives_the_emulator_over_a_pty_for_10_s() {
    let mut disturbed = Vec::new();
    for attempt in 1..=ATTEMPTS {
        match run_once() {
            Ok(()) => {
                println!("attempt {attempt}: undisturbed; earlier: {disturbed:?}");
                return;
            }
            Err(e) => {
                println!("attempt {attempt} disturbed: {e}");
                disturbed.push(e);
            }
        }
    }
    panic!("{ATTEMPTS} runs disturbed: {disturbed:?}");
}

/// Runs of the binary, each 10 s, before the test gives up on the scheduling.
const ATTEMPTS: u32 = 5;
