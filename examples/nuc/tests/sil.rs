//! Software in the loop: the NUC binary, started as a user would, drives the servo
//! emulator over a Linux pseudo-terminal for 10 s at 100 Hz, then shuts down cleanly.
//!
//! Checked against the emulator's side (its own count of instruction packets and of
//! goal changes, its torque state), not only against what the NUC binary says. No
//! wall-clock asserts: the machine may be loaded; the number of cycles is set by the
//! schedule (10 s × 100 Hz), the timeouts are bounded loosely.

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

#[test]
fn nuc_binary_drives_the_emulator_over_a_pty_for_10_s() {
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
    // Few timeouts: at most 5 % of the cycles (a loaded 2-core machine can deschedule
    // the emulator past a deadline now and then), and never a safe stop.
    let timeouts = num(&s, "timeouts");
    assert!(
        timeouts <= cycles / 20,
        "{timeouts} timeouts in {cycles} cycles"
    );
    assert_eq!(num(&s, "safe_stops"), 0);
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
    // One goal Sync Write per cycle: the goals changed in most cycles (walking).
    let changes = num(&d, "goal_changes");
    assert!(changes >= cycles * 9 / 10 && changes <= cycles, "{changes}");
}
