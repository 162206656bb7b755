//! What the NUC binary and the servo emulator share: a host serial port behind
//! `embedded_io`, a monotonic clock, the default joint map and the joint-map file.

use std::io;
use std::time::{Duration, Instant};

use capture_step_core::{Config, ImuReading, JointId};
use capture_step_hal::board_loop::{Imu, NoImu};
use capture_step_hal::dynamixel::models::Model;
use capture_step_hal::emulator::EmuImu;
use capture_step_hal::imu::bno055::{Bno055, Bno055Address};
use capture_step_hal::imu::mpu6050::{Mpu6050, Mpu6050Config};
use capture_step_hal::joint_map::{
    JointBinding, JointLimits, JointMap, JointMapError, ServoBinding,
};
use capture_step_hal::time::Clock;
use linux_embedded_hal::{Delay, I2cdev};
use serialport::{SerialPort, TTYPort};

/// A host serial port as an `embedded_io` UART: `Read`/`Write` through `std::io` (a read
/// with nothing waiting returns after the port's timeout with kind `TimedOut`, which
/// the bus treats as "no data yet"), `ReadReady` from the driver's bytes-to-read count.
/// When nothing is waiting, `read_ready` sleeps `idle` first so the bus's polling
/// does not spin a core.
pub struct SerialIo {
    port: TTYPort,
    idle: Duration,
}

impl SerialIo {
    /// Wraps `port`; `idle` is the pause of a `read_ready` that finds nothing.
    pub fn new(port: TTYPort, idle: Duration) -> Self {
        Self { port, idle }
    }
}

impl embedded_io::ErrorType for SerialIo {
    type Error = io::Error;
}

impl embedded_io::Read for SerialIo {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, io::Error> {
        io::Read::read(&mut self.port, buf)
    }
}

impl embedded_io::Write for SerialIo {
    fn write(&mut self, buf: &[u8]) -> Result<usize, io::Error> {
        io::Write::write(&mut self.port, buf)
    }
    fn flush(&mut self) -> Result<(), io::Error> {
        io::Write::flush(&mut self.port)
    }
}

impl embedded_io::ReadReady for SerialIo {
    fn read_ready(&mut self) -> Result<bool, io::Error> {
        if self.port.bytes_to_read()? > 0 {
            return Ok(true);
        }
        std::thread::sleep(self.idle);
        Ok(self.port.bytes_to_read()? > 0)
    }
}

/// `std::time::Instant` as the HAL's µs clock (epoch: creation).
#[derive(Debug, Clone, Copy)]
pub struct StdClock(Instant);

impl StdClock {
    /// A clock starting at 0 now.
    pub fn new() -> Self {
        Self(Instant::now())
    }
}

impl Default for StdClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for StdClock {
    fn now_us(&self) -> u64 {
        self.0.elapsed().as_micros() as u64
    }
}

/// Parses a model name: `xm430` (XM430-W350), `mx106` (MX-106(2.0)), `mx106p1`
/// (MX-106 with the Protocol 1.0 firmware).
pub fn parse_model(s: &str) -> Result<Model, String> {
    match s {
        "xm430" | "xm430-w350" => Ok(Model::Xm430W350),
        "mx106" | "mx106-2.0" => Ok(Model::Mx106P2),
        "mx106p1" => Ok(Model::Mx106P1),
        _ => Err(format!("unknown model {s:?} (xm430, mx106, mx106p1)")),
    }
}

/// The default map: all 20 joints, servo ID = joint index + 1 (`left_hip_yaw` = 1 …
/// `head_pitch` = 20), identity calibration, the core's default hard joint limits.
pub fn default_map(model: Model) -> Result<JointMap, JointMapError> {
    let limits = Config::default().motion.joint_limits;
    let bindings: Vec<JointBinding> = JointId::ALL
        .iter()
        .map(|&j| {
            JointBinding::new(
                j,
                ServoBinding::new(j.index() as u8 + 1, model),
                JointLimits::new(limits.min[j], limits.max[j]),
            )
        })
        .collect();
    JointMap::new(&bindings)
}

/// Parses a joint-map file: one joint a line,
///
/// ```text
/// # joint         id  model  sign  offset_rad  min_rad  max_rad  [id2 sign2 offset2_rad]
/// left_hip_yaw    1   xm430  1     0.0         -1.0     1.0
/// left_knee       4   xm430  -1    0.1         0.0      2.4      21 1 0.0
/// ```
///
/// `#` starts a comment. Limits are generic rad (the core's frame), the offset is the
/// servo's angle (rad, 0 at count 2048) at the generic zero. The map is validated by
/// [`JointMap::new`]; errors name the line or the joint.
pub fn parse_joint_map(text: &str) -> Result<JointMap, String> {
    let mut bindings = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let at = |what: &str| format!("line {}: {what}", n + 1);
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() != 7 && f.len() != 10 {
            return Err(at("expected 7 or 10 fields"));
        }
        let joint: JointId = f[0]
            .parse()
            .map_err(|_| at(&format!("{:?} is not a joint name", f[0])))?;
        let num = |i: usize| -> Result<f32, String> {
            f[i].parse::<f32>()
                .map_err(|_| at(&format!("{:?} is not a number", f[i])))
        };
        let id = |i: usize| -> Result<u8, String> {
            f[i].parse::<u8>()
                .map_err(|_| at(&format!("{:?} is not a servo ID", f[i])))
        };
        let model = parse_model(f[2]).map_err(|e| at(&e))?;
        let mut b = JointBinding::new(
            joint,
            ServoBinding::new(id(1)?, model).calibrated(num(3)?, num(4)?),
            JointLimits::new(num(5)?, num(6)?),
        );
        if f.len() == 10 {
            b = b.paired(ServoBinding::new(id(7)?, model).calibrated(num(8)?, num(9)?));
        }
        bindings.push(b);
    }
    JointMap::new(&bindings).map_err(|e| e.to_string())
}

/// The IMUs the NUC binary can use.
pub enum NucImu {
    /// None: the core gets `ImuReading::Missing` (level attitude held, `IMU_MISSING`,
    /// open loop after 0.2 s).
    None(NoImu),
    /// The emulated IMU: a level trunk with a small wobble (for software in the loop:
    /// the core walks closed loop on it).
    Emulated(EmuImu),
    /// A BNO055 on an I2C bus (fused roll/pitch).
    Bno055(Bno055<I2cdev>),
    /// An MPU-6050 on an I2C bus (raw gyro and accelerometer).
    Mpu6050(Mpu6050<I2cdev>),
}

impl NucImu {
    /// Opens and sets up the IMU `kind` (`none`, `emulated`, `bno055`, `mpu6050`); the
    /// I2C ones on `i2c` (e.g. `/dev/i2c-1`) at `address` (default: BNO055 0x28, the
    /// breakout boards' COM3-low address; MPU-6050 0x68).
    pub fn open(kind: &str, i2c: &str, address: Option<u8>) -> Result<Self, String> {
        let dev = || I2cdev::new(i2c).map_err(|e| format!("{i2c}: {e}"));
        match kind {
            "none" => Ok(Self::None(NoImu)),
            "emulated" => Ok(Self::Emulated(EmuImu::new())),
            "bno055" => {
                let address = match address {
                    None | Some(0x28) => Bno055Address::Alternative,
                    Some(0x29) => Bno055Address::Default,
                    Some(a) => return Err(format!("BNO055 address {a:#x}: 0x28 or 0x29")),
                };
                let mut imu = Bno055::new(dev()?, address);
                imu.setup(&mut Delay)
                    .map_err(|e| format!("BNO055 set-up: {e:?}"))?;
                Ok(Self::Bno055(imu))
            }
            "mpu6050" => {
                let mut imu = Mpu6050::new(dev()?, address.unwrap_or(0x68));
                imu.setup(&mut Delay, Mpu6050Config::default())
                    .map_err(|e| format!("MPU-6050 set-up: {e:?}"))?;
                Ok(Self::Mpu6050(imu))
            }
            _ => Err(format!(
                "unknown IMU {kind:?} (none, emulated, bno055, mpu6050)"
            )),
        }
    }
}

impl Imu for NucImu {
    type Error = String;
    fn read(&mut self) -> Result<ImuReading, String> {
        match self {
            Self::None(i) => i.read().map_err(|e| match e {}),
            Self::Emulated(i) => i.read().map_err(|_| "emulated IMU failure".into()),
            Self::Bno055(i) => Imu::read(i).map_err(|e| format!("{e:?}")),
            Self::Mpu6050(i) => Imu::read(i).map_err(|e| format!("{e:?}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_map_file_parses_and_validates() {
        let mut text = String::from("# a comment\n");
        for j in JointId::ALL.iter().take(12) {
            text.push_str(&format!("{j} {} xm430 1 0.0 -0.5 0.5\n", j.index() + 1));
        }
        text.push_str("head_yaw 30 xm430 -1 0.2 -1 1 31 1 0   # paired\n");
        let map = parse_joint_map(&text).unwrap();
        assert_eq!(map.servos().len(), 14);
        let b = map.binding(JointId::HeadYaw).unwrap();
        assert_eq!((b.servo.id, b.servo.calibration.sign), (30, -1.0));
        assert_eq!(b.second.unwrap().id, 31);
        assert!(
            parse_joint_map("left_hip_yaw 1 xm430 1 0\n")
                .unwrap_err()
                .contains("line 1")
        );
        let dup = text.replace("head_yaw 30", "head_yaw 3");
        assert_eq!(
            parse_joint_map(&dup).unwrap_err(),
            "head_yaw: servo ID 3 is used twice"
        );
        assert!(default_map(Model::Xm430W350).is_ok());
    }

    #[test]
    fn imu_choices_open_or_say_why_not() {
        assert!(matches!(
            NucImu::open("none", "", None),
            Ok(NucImu::None(_))
        ));
        let mut emu = NucImu::open("emulated", "", None).unwrap();
        assert!(matches!(emu.read(), Ok(ImuReading::Attitude { .. })));
        let e = NucImu::open("bno055", "/dev/no-such-i2c", None)
            .err()
            .unwrap();
        assert!(e.starts_with("/dev/no-such-i2c:"), "{e}");
        assert!(NucImu::open("bno055", "/dev/no-such-i2c", Some(0x30)).is_err());
        let e = NucImu::open("lsm6", "", None).err().unwrap();
        assert!(e.contains("unknown IMU"), "{e}");
    }
}

/// Reads a controller configuration from a TOML file that names only the parameters it
/// changes (`[footstep]`, `[motion.halt_pose]`, … as in `capture_step_core::Config`,
/// the same files the simulator's robots use): the file is merged onto
/// [`Config::default`], an unknown key is an error naming its path, and the result is
/// validated by the core, whose error names the parameter and the reason.
pub fn load_config(path: &std::path::Path) -> Result<Config, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let user: toml::Table = text
        .parse()
        .map_err(|e| format!("{}: not TOML: {e}", path.display()))?;
    let mut merged =
        toml::Table::try_from(Config::default()).map_err(|e| format!("{}: {e}", path.display()))?;
    merge_table(&mut merged, user, "").map_err(|e| format!("{}: {e}", path.display()))?;
    let config: Config = toml::Value::Table(merged)
        .try_into()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    config
        .validate()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(config)
}

/// Merges `user` onto `base` key by key; a key `base` does not have is an error. The
/// same merge as `capture_step_fit::merge_partial_config` (the NUC does not depend on
/// the fitting tool and its plotting stack for these lines).
fn merge_table(base: &mut toml::Table, user: toml::Table, prefix: &str) -> Result<(), String> {
    for (key, value) in user {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match (base.get_mut(&key), value) {
            (None, _) => return Err(format!("unknown parameter `{path}`")),
            (Some(toml::Value::Table(b)), toml::Value::Table(u)) => merge_table(b, u, &path)?,
            (Some(toml::Value::Table(_)), _) => {
                return Err(format!("`{path}` is a section, not a value"));
            }
            (Some(slot), v) => *slot = v,
        }
    }
    Ok(())
}

#[cfg(test)]
mod config_file_tests {
    use super::load_config;

    fn write(text: &str) -> tempfile_path::TempFile {
        tempfile_path::TempFile::new(text)
    }

    /// A tiny temporary file (no tempfile dependency for three tests).
    mod tempfile_path {
        pub struct TempFile(pub std::path::PathBuf);
        impl TempFile {
            pub fn new(text: &str) -> TempFile {
                use std::sync::atomic::{AtomicU32, Ordering};
                static N: AtomicU32 = AtomicU32::new(0);
                let path = std::env::temp_dir().join(format!(
                    "capture-step-nuc-{}-{}.toml",
                    std::process::id(),
                    N.fetch_add(1, Ordering::Relaxed)
                ));
                std::fs::write(&path, text).expect("write");
                TempFile(path)
            }
        }
        impl Drop for TempFile {
            fn drop(&mut self) {
                let _ = std::fs::remove_file(&self.0);
            }
        }
    }

    #[test]
    fn a_partial_file_changes_only_its_parameters() {
        let f = write("[footstep]\nlatency = 0.054\n[motion.halt_pose]\nfoot_pitch = -0.02\n");
        let c = load_config(&f.0).expect("loads");
        let d = capture_step_core::Config::default();
        assert_eq!(c.footstep.latency, 0.054);
        assert_eq!(c.motion.halt_pose.foot_pitch, -0.02);
        assert_eq!(c.estimation, d.estimation);
        assert_eq!(c.footstep.pendulum_constant, d.footstep.pendulum_constant);
    }

    #[test]
    fn an_unknown_key_is_named() {
        let f = write("[footstep]\nlatencyy = 0.05\n");
        let e = load_config(&f.0).expect_err("rejected");
        assert!(e.contains("footstep.latencyy"), "{e}");
    }

    #[test]
    fn an_invalid_value_is_named() {
        let f = write("[footstep]\nlatency = -1\n");
        let e = load_config(&f.0).expect_err("rejected");
        assert!(e.contains("footstep.latency"), "{e}");
    }
}
