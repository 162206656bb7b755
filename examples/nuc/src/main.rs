//! capture-step on the robot's PC: the 100 Hz board loop on a serial port (a U2D2 or
//! any USB–Dynamixel adapter, or the servo emulator's pseudo-terminal).
//!
//! ```sh
//! capture-step-nuc --port /dev/ttyUSB0 --baud 1000000 --read fast --walk --duration 10
//! ```
//!
//! Set-up (ping all, Return Delay Time 0, compliant P gain, torque on), then one cycle
//! every period until `--duration` has passed or Ctrl-C / SIGTERM, then torque off
//! (or `--shutdown hold`). The cycles keep to a fixed grid of periods; when the
//! process falls a whole period behind (descheduled), the missed periods are skipped
//! (counted as `skipped`), not run in a burst. Prints one `SUMMARY` line (cycles,
//! skipped periods, faults by kind, bus transactions, wall time) and exits 0; 1 if the
//! port, the set-up or the shutdown fails, 2 for bad arguments.
//!
//! IMU (`--imu`): `none` gives the core `ImuReading::Missing` every cycle: it holds a
//! level attitude, flags `IMU_MISSING` and after 0.2 s walks open loop (no push
//! recovery); `emulated` is the HAL's emulated IMU (level, with a small wobble), for
//! software in the loop; `bno055` / `mpu6050` read an I2C IMU on `--i2c` through
//! linux-embedded-hal's I2cdev (set up at start; a failed read this cycle gives the
//! core `Missing` and flags `IMU_READ_ERROR`). See the crate README.

use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use capture_step_core::{Command, Config, Controller, JointId};
use capture_step_hal::board_loop::{BoardLoop, HAL_FAULT_NAMES, LoopConfig};
use capture_step_hal::dynamixel::bus::{Bus, BusConfig, NoPin, ReadMethod, SetupConfig, Shutdown};
use capture_step_hal::dynamixel::models::Protocol;
use capture_step_nuc::{NucImu, SerialIo, StdClock, default_map, parse_joint_map, parse_model};
use clap::{Parser, ValueEnum};

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Read {
    /// Sync Read (Protocol 2.0).
    Sync,
    /// Fast Sync Read (Protocol 2.0).
    Fast,
    /// Bulk Read (both protocols).
    Bulk,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ImuKind {
    /// No IMU: level-attitude hold, then open loop (flagged IMU_MISSING).
    None,
    /// The emulated IMU (level trunk with a small wobble), for software in the loop.
    Emulated,
    /// BNO055 on `--i2c` (fused attitude).
    Bno055,
    /// MPU-6050 on `--i2c` (raw gyro and accelerometer).
    Mpu6050,
}

impl ImuKind {
    fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Emulated => "emulated",
            Self::Bno055 => "bno055",
            Self::Mpu6050 => "mpu6050",
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Leave {
    /// Torque off: the robot goes limp.
    TorqueOff,
    /// Hold the present position.
    Hold,
}

/// The capture-step board loop on a serial Dynamixel bus.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Serial device (e.g. /dev/ttyUSB0, or the servo emulator's /dev/pts/N).
    #[arg(long)]
    port: PathBuf,
    /// UART rate, bit/s.
    #[arg(long, default_value_t = 1_000_000)]
    baud: u32,
    /// Servo model of the default map: xm430, mx106, mx106p1 (sets the protocol).
    #[arg(long, default_value = "xm430")]
    model: String,
    /// Joint-map file (see the README); default: 20 joints on IDs 1–20.
    #[arg(long)]
    joint_map: Option<PathBuf>,
    /// How present positions are read.
    #[arg(long, value_enum, default_value = "sync")]
    read: Read,
    /// Loop rate, Hz.
    #[arg(long, default_value_t = 100)]
    rate: u32,
    /// Run this long, s (default: until Ctrl-C).
    #[arg(long)]
    duration: Option<f64>,
    /// Walk (with `--command`) instead of standing.
    #[arg(long)]
    walk: bool,
    /// Walking command V̌ = x,y,yaw in [-1, 1].
    #[arg(long, default_value = "0.2,0,0", value_parser = parse_command)]
    command: Command,
    /// IMU. Mount it with its axes along the trunk frame (x forward, y left, z up).
    #[arg(long, value_enum, default_value = "none")]
    imu: ImuKind,
    /// I2C bus of the IMU.
    #[arg(long, default_value = "/dev/i2c-1")]
    i2c: String,
    /// 7-bit I2C address of the IMU (default: BNO055 0x28, MPU-6050 0x68).
    #[arg(long, value_parser = parse_address)]
    imu_address: Option<u8>,
    /// Slack added to every bus deadline, µs (USB adapters: ≥ 1000; set their
    /// latency timer to 1 ms).
    #[arg(long, default_value_t = 2000)]
    margin_us: u32,
    /// Return Delay Time the servos have before the set-up, µs (factory: 500).
    #[arg(long, default_value_t = 500)]
    initial_return_delay_us: u32,
    /// How to leave the servos at the end.
    #[arg(long, value_enum, default_value = "torque-off")]
    shutdown: Leave,
    /// Write one CSV line of telemetry per cycle to this file.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// The controller configuration: a TOML file naming only the parameters that
    /// differ from the core's defaults (the reference robot); the control period is
    /// always `--rate`'s.
    #[arg(long)]
    config: Option<PathBuf>,
}

fn parse_address(s: &str) -> Result<u8, String> {
    let t = s.trim_start_matches("0x");
    u8::from_str_radix(t, if t.len() < s.len() { 16 } else { 10 }).map_err(|e| e.to_string())
}

fn parse_command(s: &str) -> Result<Command, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>().map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, yaw] => Ok(Command::new(x, y, yaw)),
        _ => Err("expected x,y,yaw".into()),
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("capture-step-nuc: {e}");
            ExitCode::from(1)
        }
    }
}

fn run(args: &Args) -> Result<(), String> {
    let model = parse_model(&args.model)?;
    let map = match &args.joint_map {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
            parse_joint_map(&text).map_err(|e| format!("{}: {e}", path.display()))?
        }
        None => default_map(model).map_err(|e| e.to_string())?,
    };
    let protocol = map.protocol();
    let read = match (args.read, protocol) {
        (Read::Sync, Protocol::V2) => ReadMethod::Sync,
        (Read::Fast, Protocol::V2) => ReadMethod::FastSync,
        (Read::Bulk, _) => ReadMethod::Bulk,
        (_, Protocol::V1) => return Err("Protocol 1.0 servos: use --read bulk".into()),
    };
    let imu = NucImu::open(args.imu.name(), &args.i2c, args.imu_address)?;
    if args.rate == 0 {
        return Err("--rate must be positive".into());
    }
    let period = Duration::from_secs_f64(1.0 / args.rate as f64);

    let port = serialport::new(args.port.to_string_lossy(), args.baud)
        .timeout(Duration::from_millis(1))
        .open_native()
        .map_err(|e| format!("{}: {e}", args.port.display()))?;
    let io = SerialIo::new(port, Duration::from_micros(50));
    let mut bus_config = BusConfig::new(protocol, args.baud);
    bus_config.margin_us = args.margin_us;
    bus_config.return_delay_us = args.initial_return_delay_us;
    let bus = Bus::new(io, NoPin, StdClock::new(), bus_config);

    let mut config = match &args.config {
        Some(path) => capture_step_nuc::load_config(path)?,
        None => Config::default(),
    };
    config.footstep.control_period = period.as_secs_f32();
    let controller = Controller::new(&config).map_err(|e| format!("config: {e}"))?;
    let mut loop_config = LoopConfig::new(read);
    loop_config.period_us = period.as_micros() as u32;
    loop_config.retry_window_us = loop_config.period_us * 6 / 10;
    let mut board = BoardLoop::new(bus, imu, map, controller, loop_config);

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .map_err(|e| format!("signal handler: {e}"))?;
    }

    board
        .setup(&SetupConfig::default())
        .map_err(|e| format!("set-up failed: {e:?}"))?;
    eprintln!(
        "capture-step-nuc: {} servos set up on {} at {} bit/s, {:?}, {} Hz",
        board.map().servos().len(),
        args.port.display(),
        args.baud,
        read,
        args.rate
    );
    if args.walk {
        board.controller_mut().set_command(args.command);
        board.set_walking(true);
    }

    let mut csv = match &args.csv {
        Some(path) => {
            let mut w =
                BufWriter::new(File::create(path).map_err(|e| format!("{}: {e}", path.display()))?);
            let mut header = String::from(
                "cycle,t_s,mode,faults,stale_mask,retries,bus_us,imu_us,tick_us,total_us",
            );
            for j in JointId::ALL {
                header.push_str(&format!(",{j}"));
            }
            writeln!(w, "{header}").map_err(|e| e.to_string())?;
            Some(w)
        }
        None => None,
    };

    let start = Instant::now();
    let end = args.duration.map(|d| start + Duration::from_secs_f64(d));
    let mut next = start;
    let mut cycles = 0u64;
    let mut skipped = 0u64;
    let mut max_total_us = 0u32;
    let mut sum_bus_us = 0u64;
    let mut sum_tick_us = 0u64;
    let mut flags = 0u32;
    loop {
        if stop.load(Ordering::SeqCst) || end.is_some_and(|e| next >= e) {
            break;
        }
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        }
        let r = board.cycle();
        cycles += 1;
        max_total_us = max_total_us.max(r.total_us);
        sum_bus_us += r.bus_us as u64;
        sum_tick_us += r.tick_us as u64;
        flags |= r.faults.bits();
        if let Some(w) = csv.as_mut() {
            let mut line = format!(
                "{},{:.4},{:?},{:#x},{:#x},{},{},{},{},{}",
                r.cycle,
                start.elapsed().as_secs_f64(),
                r.mode,
                r.faults.bits(),
                r.stale.0,
                r.retries,
                r.bus_us,
                r.imu_us,
                r.tick_us,
                r.total_us
            );
            for q in r.targets.0 {
                line.push_str(&format!(",{q:.5}"));
            }
            writeln!(w, "{line}").map_err(|e| e.to_string())?;
        }
        next += period;
        // A whole period or more behind (the process was descheduled): skip those
        // periods, on the same grid, rather than burst through them.
        let now = Instant::now();
        if now > next + period {
            let behind = ((now - next).as_secs_f64() / period.as_secs_f64()) as u32;
            skipped += behind as u64;
            next += period * behind;
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let interrupted = stop.load(Ordering::SeqCst);

    let how = match args.shutdown {
        Leave::TorqueOff => Shutdown::TorqueOff,
        Leave::Hold => Shutdown::Hold,
    };
    let shutdown = board.shutdown(how);
    // Keep the port open a moment: closing it at once can drop the last packet still
    // in the adapter's (or the PTY's) buffer.
    std::thread::sleep(Duration::from_millis(20));
    if let Some(mut w) = csv {
        w.flush().map_err(|e| e.to_string())?;
    }
    let c = board.counters();
    let stats = board.bus().stats();
    let names: Vec<&str> = HAL_FAULT_NAMES
        .iter()
        .filter(|(f, _)| flags & f.bits() != 0)
        .map(|(_, n)| *n)
        .collect();
    let core_names: Vec<String> = capture_step_core::Faults::from_bits_truncate(flags)
        .iter_names()
        .map(|(n, _)| n.to_string())
        .collect();
    println!(
        "SUMMARY cycles={cycles} skipped={skipped} wall_s={wall:.3} interrupted={interrupted} \
         transactions={} timeouts={} checksum={} status={} wrong_id={} malformed={} \
         unexpected={} port={} read_errors={} write_errors={} retries={} recovered={} \
         stale_joint_cycles={} imu_errors={} overruns={} safe_stops={} max_cycle_us={} \
         mean_bus_us={:.0} mean_tick_us={:.1} shutdown={} hal_faults={} core_faults={}",
        stats.transactions,
        c.timeouts,
        c.checksum,
        c.status,
        c.wrong_id,
        c.malformed,
        c.unexpected,
        c.port,
        c.read_errors,
        c.write_errors,
        c.retries,
        c.recovered,
        c.stale_joints,
        c.imu_errors,
        c.overruns,
        c.safe_stops,
        max_total_us,
        sum_bus_us as f64 / cycles.max(1) as f64,
        sum_tick_us as f64 / cycles.max(1) as f64,
        if shutdown.is_ok() { "ok" } else { "failed" },
        if names.is_empty() {
            "-".into()
        } else {
            names.join("|")
        },
        if core_names.is_empty() {
            "-".into()
        } else {
            core_names.join("|")
        },
    );
    shutdown.map_err(|e| format!("shutdown failed: {e:?}"))
}
