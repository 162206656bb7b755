//! A chain of emulated Dynamixel servos (capture-step-hal's `emulator`) served on a
//! Linux pseudo-terminal, for running `capture-step-nuc` as on the robot.
//!
//! ```sh
//! servo-emulator --servos 20 --model xm430 &      # prints "PTY /dev/pts/N"
//! capture-step-nuc --port /dev/pts/N --walk --duration 10
//! ```
//!
//! Bytes from the PTY go to the emulator as they arrive; its replies go back at once
//! (the emulator's own time is simulated: its byte timing and Return Delay Times only
//! order the replies, the PTY delivers them without wire delay). Output on stdout, one
//! line each, flushed at once:
//! - `PTY <path>` first: the device to open;
//! - `TORQUE <n>` whenever the number of servos with torque on changes;
//! - `DONE shutdown_seen=<bool> instructions=<n> rejected=<n> torque_on=<n>
//!   goal_changes=<n>` when the master closes the port (after it had sent something),
//!   or after `--idle-exit` seconds without a byte; then it exits 0. `shutdown_seen`:
//!   torque went off on every servo after having been on for all of them.

use std::io::{Read as _, Write as _};
use std::time::{Duration, Instant};

use capture_step_hal::emulator::{EmuServo, Emulator, SimClock};
use capture_step_nuc::parse_model;
use clap::Parser;
use embedded_io::{Read, Write};
use serialport::{SerialPort, TTYPort};

/// Emulated Dynamixel servos on a pseudo-terminal.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Servos with IDs 1..=N.
    #[arg(long, default_value_t = 20)]
    servos: u8,
    /// Their model: xm430, mx106, mx106p1 (sets the protocol).
    #[arg(long, default_value = "xm430")]
    model: String,
    /// The emulator's simulated UART rate, bit/s.
    #[arg(long, default_value_t = 1_000_000)]
    baud: u32,
    /// Exit after this many seconds without a byte from the master.
    #[arg(long, default_value_t = 30.0)]
    idle_exit: f64,
}

fn main() -> Result<(), String> {
    let args = Args::parse();
    let model = parse_model(&args.model)?;
    let clock = SimClock::new();
    let mut emu = Emulator::new(&clock, model.protocol(), args.baud, false);
    for id in 1..=args.servos {
        emu.add(EmuServo::new(id, model));
    }
    let (mut master, slave) = TTYPort::pair().map_err(|e| format!("openpty: {e}"))?;
    let mut slave = Some(slave);
    master
        .set_timeout(Duration::from_millis(5))
        .map_err(|e| e.to_string())?;
    let path = slave
        .as_ref()
        .and_then(|s| s.name())
        .ok_or("the PTY has no name")?;
    let mut out = std::io::stdout().lock();
    let say = |out: &mut std::io::StdoutLock<'_>, line: String| {
        let _ = writeln!(out, "{line}");
        let _ = out.flush();
    };
    say(&mut out, format!("PTY {path}"));

    let torque_on = |emu: &Emulator<'_>| {
        (1..=args.servos)
            .filter(|&id| emu.servo(id).is_some_and(|s| s.torque_on()))
            .count()
    };
    let goals = |emu: &Emulator<'_>| -> Vec<i32> {
        (1..=args.servos)
            .filter_map(|id| emu.servo(id).map(|s| s.goal_counts()))
            .collect()
    };
    let mut on = 0usize;
    let mut was_on = false;
    let mut shut_down = false;
    let mut goal_changes = 0u64;
    let mut last_goals = goals(&emu);
    let mut buf = [0u8; 512];
    let mut reply = [0u8; 512];
    let mut last_byte = Instant::now();
    let idle = Duration::from_secs_f64(args.idle_exit);
    loop {
        let n = match master.read(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => 0,
            // After the master came, an error (EIO, or a hang-up the port reports
            // as a broken pipe) means it has closed the port: the session is over.
            Err(_) if slave.is_none() => break,
            // Before: no one has the slave open yet (EIO); wait.
            Err(e) if e.raw_os_error() == Some(5) => {
                std::thread::sleep(Duration::from_millis(1));
                0
            }
            Err(e) => return Err(format!("read: {e}")),
        };
        if n == 0 {
            if last_byte.elapsed() > idle {
                break;
            }
            continue;
        }
        last_byte = Instant::now();
        // The master has the slave open: let go of ours, so that its close shows.
        slave = None;
        emu.write(&buf[..n]).map_err(|e| e.to_string())?;
        while emu.pending() > 0 {
            let k = emu.read(&mut reply).map_err(|e| e.to_string())?;
            master
                .write_all(&reply[..k])
                .map_err(|e| format!("write: {e}"))?;
        }
        let g = goals(&emu);
        if g != last_goals {
            goal_changes += 1;
            last_goals = g;
        }
        let now_on = torque_on(&emu);
        if now_on != on {
            on = now_on;
            say(&mut out, format!("TORQUE {on}"));
            if on == args.servos as usize {
                was_on = true;
            }
            if on == 0 && was_on {
                shut_down = true;
            }
        }
    }
    say(
        &mut out,
        format!(
            "DONE shutdown_seen={shut_down} instructions={} rejected={} torque_on={} \
             goal_changes={goal_changes}",
            emu.instructions(),
            emu.rejected(),
            torque_on(&emu)
        ),
    );
    Ok(())
}
