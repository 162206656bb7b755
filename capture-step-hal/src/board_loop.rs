//! The board loop: one control cycle reads the servos and the IMU, calls the core's
//! [`Controller::tick`] and writes the goals.
//!
//! One [`BoardLoop::cycle`]:
//! 1. **read** every servo's Present Position with the configured [`ReadMethod`] (one
//!    group transaction); servos whose position did not arrive (missing, corrupt reply,
//!    wrong ID …) are **retried** (a single READ of the first, a group read of the
//!    others) while the cycle is younger than [`LoopConfig::retry_window_us`], at most
//!    [`LoopConfig::max_retries`] transactions per cycle; a servo that failed its single
//!    READ is left out of the group read from then on and probed alone each cycle
//!    until it answers (see `read_servos`);
//! 2. convert through the [`JointMap`]: a joint none of whose servos answered is
//!    passed to the core **stale** (`Sensors::joint_valid` false, its last good angle
//!    in `joint_angles`), so the core raises `Faults::JOINT_STALE` and uses its last
//!    good value; it is fresh again as soon as its servo answers;
//! 3. read the **IMU**; on an error the core gets `ImuReading::Missing` (flag
//!    [`IMU_READ_ERROR`] and the core's `IMU_MISSING`): the core's documented policy
//!    holds the attitude and, after `controller.imu_fault_timeout` (0.2 s by default),
//!    falls back to the open-loop gait, which needs no CoM state;
//! 4. `Controller::tick` with `dt` measured on the bus's clock (the nominal period on
//!    the first cycle);
//! 5. **write** the goals with one Sync Write, clamped to the joint limits (a
//!    non-finite target is replaced by the one sent last cycle: no NaN reaches the
//!    wire).
//!
//! **Repeated failures**: after [`LoopConfig::safe_stop_after`] consecutive cycles with
//! a stale leg joint the loop stops walking (`Controller::safe_stop`: the core stops
//! stepping at once and blends to its halt pose at `motion.safe_stop_blend_rate`, solved
//! around the silent joint at the goal it holds: `capture_step_core::motion::held_joints`) and
//! latches [`SAFE_STOP`] until [`BoardLoop::clear_safe_stop`].
//!
//! Every cycle returns a [`CycleReport`]: the core's `Faults` with the HAL's own bits
//! (16 and up) merged in, the bus errors as [`BusFault`] (no type parameters: log it as
//! it is), which joints were stale, and the time spent in the bus, the IMU and the tick
//! (µs on the bus's [`Clock`]). [`BoardLoop::counters`] counts every kind of fault
//! since creation. The loop does not pace itself: call `cycle` every period (the NUC
//! example sleeps to the next 10 ms; firmware waits for a timer).

use core::convert::Infallible;

use capture_step_core::joints::{JOINT_COUNT, LEG_JOINTS};
use capture_step_core::{
    Controller, Faults, ImuReading, JointArray, JointId, JointTargets, Mode, Sensors,
};
use embedded_hal::digital::OutputPin;
use embedded_hal::i2c::{I2c, SevenBitAddress};
use embedded_io::{Read, ReadReady, Write};

use crate::dynamixel::bus::{Bus, Error, MAX_SERVOS, ReadMethod, SetupConfig, Shutdown};
use crate::dynamixel::models::Protocol;
use crate::imu::ImuError;
use crate::imu::bno055::Bno055;
use crate::imu::mpu6050::Mpu6050;
use crate::joint_map::{JointMap, JointMask};
use crate::time::Clock;

/// HAL fault: a read of present positions failed this cycle — the group read, or the
/// single READ of a servo left out of it after failing before (see
/// [`BoardLoop::cycle`]); what it missed was retried.
pub const BUS_READ_ERROR: Faults = Faults::from_bits_retain(1 << 16);
/// HAL fault: the Sync Write of goal positions failed.
pub const BUS_WRITE_ERROR: Faults = Faults::from_bits_retain(1 << 17);
/// HAL fault: a servo answered with a non-zero error byte (overload, overheating,
/// voltage …); its data was still used.
pub const SERVO_STATUS_ERROR: Faults = Faults::from_bits_retain(1 << 18);
/// HAL fault: the IMU read failed; the core got `ImuReading::Missing`.
pub const IMU_READ_ERROR: Faults = Faults::from_bits_retain(1 << 19);
/// HAL fault: the two servos of a paired joint disagree beyond the map's tolerance.
pub const JOINT_PAIR_MISMATCH: Faults = Faults::from_bits_retain(1 << 20);
/// HAL fault: a non-finite target was replaced by the previous one.
pub const TARGET_NON_FINITE: Faults = Faults::from_bits_retain(1 << 21);
/// HAL fault: a target beyond its joint's limits was clamped.
pub const TARGET_CLAMPED: Faults = Faults::from_bits_retain(1 << 22);
/// HAL fault: repeated stale leg joints stopped walking (latched).
pub const SAFE_STOP: Faults = Faults::from_bits_retain(1 << 23);
/// HAL fault: the cycle took longer than the period.
pub const CYCLE_OVERRUN: Faults = Faults::from_bits_retain(1 << 24);

/// The HAL's fault bits, with their names (for logs).
pub const HAL_FAULT_NAMES: [(Faults, &str); 9] = [
    (BUS_READ_ERROR, "BUS_READ_ERROR"),
    (BUS_WRITE_ERROR, "BUS_WRITE_ERROR"),
    (SERVO_STATUS_ERROR, "SERVO_STATUS_ERROR"),
    (IMU_READ_ERROR, "IMU_READ_ERROR"),
    (JOINT_PAIR_MISMATCH, "JOINT_PAIR_MISMATCH"),
    (TARGET_NON_FINITE, "TARGET_NON_FINITE"),
    (TARGET_CLAMPED, "TARGET_CLAMPED"),
    (SAFE_STOP, "SAFE_STOP"),
    (CYCLE_OVERRUN, "CYCLE_OVERRUN"),
];

/// An IMU the board loop reads once a cycle.
pub trait Imu {
    /// What can go wrong.
    type Error;
    /// This cycle's reading in the trunk frame (x forward, y left, z up; see
    /// `capture_step_core::ImuReading`).
    fn read(&mut self) -> Result<ImuReading, Self::Error>;
}

/// No IMU: every reading is `ImuReading::Missing`. The core holds a level attitude,
/// raises `IMU_MISSING` and, after `imu_fault_timeout`, walks open loop (no push
/// recovery).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoImu;

impl Imu for NoImu {
    type Error = Infallible;
    fn read(&mut self) -> Result<ImuReading, Infallible> {
        Ok(ImuReading::Missing)
    }
}

/// The BNO055's fused attitude: Euler roll and pitch (rad) as they come. Mount it with
/// its axes along the trunk frame (x forward, y left, z up) or wrap it to remap.
impl<I, E> Imu for Bno055<I>
where
    I: I2c<SevenBitAddress, Error = E>,
{
    type Error = ImuError<E>;
    fn read(&mut self) -> Result<ImuReading, ImuError<E>> {
        let e = self.euler()?;
        Ok(ImuReading::Attitude {
            roll: e.roll,
            pitch: e.pitch,
        })
    }
}

/// The MPU-6050's raw sample (m/s², rad/s) for the core's attitude filter. Mount it
/// with its axes along the trunk frame or wrap it to remap.
impl<I, E> Imu for Mpu6050<I>
where
    I: I2c<SevenBitAddress, Error = E>,
{
    type Error = ImuError<E>;
    fn read(&mut self) -> Result<ImuReading, ImuError<E>> {
        let s = Mpu6050::read(self)?;
        Ok(ImuReading::Raw {
            gyro: s.gyro,
            accel: s.accel,
        })
    }
}

/// A bus error without type parameters, for logs and reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum BusFault {
    /// No (complete) status from servo `id` before the deadline.
    Timeout {
        /// The servo.
        id: u8,
    },
    /// A CRC / checksum failed.
    Checksum,
    /// A servo reported an error byte.
    Status {
        /// The servo.
        id: u8,
        /// Its ERR byte.
        error: u8,
    },
    /// A packet of impossible length or layout.
    Malformed,
    /// A valid packet that is not the status expected.
    Unexpected,
    /// A status from a servo not asked.
    WrongId {
        /// The servo expected.
        expected: u8,
        /// The servo that answered.
        got: u8,
    },
    /// The echo differed.
    Echo,
    /// The port accepted no bytes.
    TxStalled,
    /// The UART failed.
    Serial(embedded_io::ErrorKind),
    /// The direction pin failed.
    Pin,
    /// An instruction could not be encoded.
    Encode,
    /// An instruction the protocol lacks.
    Unsupported,
}

impl<S: embedded_io::Error, P> From<&Error<S, P>> for BusFault {
    fn from(e: &Error<S, P>) -> Self {
        match *e {
            Error::Serial(ref s) => Self::Serial(s.kind()),
            Error::Pin(_) => Self::Pin,
            Error::Timeout { id } => Self::Timeout { id },
            Error::Checksum => Self::Checksum,
            Error::Status { id, error } => Self::Status { id, error },
            Error::Malformed => Self::Malformed,
            Error::Unexpected => Self::Unexpected,
            Error::WrongId { expected, got } => Self::WrongId { expected, got },
            Error::Echo => Self::Echo,
            Error::TxStalled => Self::TxStalled,
            Error::Encode(_) => Self::Encode,
            Error::Unsupported => Self::Unsupported,
        }
    }
}

/// Board-loop settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LoopConfig {
    /// How present positions are read.
    pub read: ReadMethod,
    /// The control period, µs (10 000 for 100 Hz): `dt` of the first cycle, and the
    /// overrun threshold.
    pub period_us: u32,
    /// Retries of servos the group read missed start only while the cycle is younger
    /// than this, µs.
    pub retry_window_us: u32,
    /// At most this many single-servo retries per cycle.
    pub max_retries: u8,
    /// Consecutive cycles with a stale leg joint before walking stops
    /// (`Controller::safe_stop`). Default 5 (50 ms at 100 Hz): a leg servo that
    /// freezes mid-step fells the robot if it keeps stepping; on the simulated kid-size
    /// robot a knee frozen for 0.5 s was survived in 27 of 32 runs stopping after 5
    /// cycles and 17 of 32 after 50 (`capture-step-sim/README.md`, "Fault injection").
    pub safe_stop_after: u32,
}

impl LoopConfig {
    /// 100 Hz, `read`, retries within the first 6 ms (at most 6 transactions), safe stop after
    /// 50 ms (5 cycles) of a stale leg joint.
    pub const fn new(read: ReadMethod) -> Self {
        Self {
            read,
            period_us: 10_000,
            retry_window_us: 6_000,
            max_retries: 6,
            safe_stop_after: 5,
        }
    }
}

/// Every kind of fault, counted since the loop was created.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FaultCounters {
    /// Cycles run.
    pub cycles: u32,
    /// Bus errors by kind (group reads, retries, writes): timeouts.
    pub timeouts: u32,
    /// … CRC / checksum failures.
    pub checksum: u32,
    /// … servo error bytes.
    pub status: u32,
    /// … malformed packets.
    pub malformed: u32,
    /// … unexpected packets.
    pub unexpected: u32,
    /// … replies from a wrong ID.
    pub wrong_id: u32,
    /// … UART, pin, echo, stall, encoding and protocol errors.
    pub port: u32,
    /// Cycles whose group read failed.
    pub read_errors: u32,
    /// Cycles whose goal write failed.
    pub write_errors: u32,
    /// Retry transactions.
    pub retries: u32,
    /// Servo positions a retry got.
    pub recovered: u32,
    /// Joint-cycles passed to the core stale.
    pub stale_joints: u32,
    /// IMU read errors.
    pub imu_errors: u32,
    /// Joint-cycles of paired servos disagreeing.
    pub pair_mismatches: u32,
    /// Non-finite targets replaced.
    pub non_finite_targets: u32,
    /// Targets clamped to their limits.
    pub clamped_targets: u32,
    /// Cycles longer than the period.
    pub overruns: u32,
    /// Times the loop stopped walking for repeated failures.
    pub safe_stops: u32,
}

impl FaultCounters {
    fn count(&mut self, f: &BusFault) {
        let c = match f {
            BusFault::Timeout { .. } => &mut self.timeouts,
            BusFault::Checksum => &mut self.checksum,
            BusFault::Status { .. } => &mut self.status,
            BusFault::Malformed => &mut self.malformed,
            BusFault::Unexpected => &mut self.unexpected,
            BusFault::WrongId { .. } => &mut self.wrong_id,
            _ => &mut self.port,
        };
        *c = c.saturating_add(1);
    }
}

/// What one cycle did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleReport {
    /// Cycle number, from 0.
    pub cycle: u32,
    /// The core's faults of this tick with the HAL's bits ([`BUS_READ_ERROR`] …).
    pub faults: Faults,
    /// The group read's error, if it failed.
    pub read_error: Option<BusFault>,
    /// The last failed retry's error.
    pub retry_error: Option<BusFault>,
    /// The goal write's error, if it failed.
    pub write_error: Option<BusFault>,
    /// Retry transactions this cycle (single READs and group reads).
    pub retries: u8,
    /// Servos whose position a retry got.
    pub recovered: u8,
    /// Joints passed to the core stale.
    pub stale: JointMask,
    /// The core's mode after the tick.
    pub mode: Mode,
    /// The targets sent, generic rad (clamped to the limits).
    pub targets: JointTargets,
    /// Time in bus transactions (read, retries, write), µs.
    pub bus_us: u32,
    /// Time reading the IMU, µs.
    pub imu_us: u32,
    /// Time in `Controller::tick`, µs.
    pub tick_us: u32,
    /// The whole cycle, µs.
    pub total_us: u32,
}

type LoopError<P, D> =
    Error<<P as embedded_io::ErrorType>::Error, <D as embedded_hal::digital::ErrorType>::Error>;

/// The 100 Hz board loop over a servo bus `Bus<P, D, C>` and an IMU `I`.
pub struct BoardLoop<P, D, C, I> {
    bus: Bus<P, D, C>,
    imu: I,
    map: JointMap,
    controller: Controller,
    config: LoopConfig,
    counts: [i32; MAX_SERVOS],
    fallback: JointArray<f32>,
    last_targets: JointArray<f32>,
    last_start: Option<u64>,
    stale_cycles: u32,
    suspect: u64,
    safe_stopped: bool,
    counters: FaultCounters,
    cycle: u32,
}

fn elapsed(from: u64, to: u64) -> u32 {
    u32::try_from(to.saturating_sub(from)).unwrap_or(u32::MAX)
}

impl<P, D, C, I> BoardLoop<P, D, C, I>
where
    P: Read + Write + ReadReady,
    D: OutputPin,
    C: Clock,
    I: Imu,
{
    /// A loop driving the servos of `map` on `bus`. The bus's protocol must be the
    /// map's (otherwise every transaction fails with `Unsupported`).
    pub fn new(
        bus: Bus<P, D, C>,
        imu: I,
        map: JointMap,
        controller: Controller,
        config: LoopConfig,
    ) -> Self {
        Self {
            bus,
            imu,
            map,
            controller,
            config,
            counts: [0; MAX_SERVOS],
            fallback: JointArray::splat(0.0),
            last_targets: JointArray::splat(0.0),
            last_start: None,
            stale_cycles: 0,
            suspect: 0,
            safe_stopped: false,
            counters: FaultCounters::default(),
            cycle: 0,
        }
    }

    /// The set-up sequence on every servo of the map ([`Bus::setup`]: ping, Return
    /// Delay Time, compliant P gain, torque on), then one read of the present positions
    /// as the starting "last good" angles and hold targets. A servo that fails the
    /// set-up stops it with its error.
    pub fn setup(&mut self, setup: &SetupConfig) -> Result<(), LoopError<P, D>> {
        self.bus.setup(self.map.servos(), setup)?;
        let n = self.map.servos().len();
        let mut received = 0u64;
        let r = self.bus.read_present_counts(
            self.map.servos(),
            self.config.read,
            &mut self.counts[..n],
            &mut received,
        );
        let reading = self
            .map
            .reading(&self.counts[..n], received, &self.fallback);
        for j in JointId::ALL {
            if self.map.is_mapped(j) && reading.valid[j] {
                self.fallback[j] = reading.angles[j];
                self.last_targets[j] = reading.angles[j];
            }
        }
        match r {
            Ok(()) | Err(Error::Status { .. }) => Ok(()),
            Err(e) => Err(e),
        }
    }

    /// Safe shutdown of every servo of the map ([`Bus::shutdown`]).
    pub fn shutdown(&mut self, how: Shutdown) -> Result<(), LoopError<P, D>> {
        self.bus.shutdown(self.map.servos(), how)
    }

    /// Walking on or off (refused while [`SAFE_STOP`] is latched: returns whether it
    /// took effect).
    pub fn set_walking(&mut self, walking: bool) -> bool {
        if walking && self.safe_stopped {
            return false;
        }
        self.controller.set_walking(walking);
        true
    }

    /// Clears a latched [`SAFE_STOP`] (walking stays off until [`Self::set_walking`]).
    pub fn clear_safe_stop(&mut self) {
        self.safe_stopped = false;
        self.stale_cycles = 0;
    }

    /// The controller (command, closed loop, telemetry).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The controller, to change its command.
    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.controller
    }

    /// The bus (its counters, its port for fault injection).
    pub fn bus(&self) -> &Bus<P, D, C> {
        &self.bus
    }

    /// The bus, mutably.
    pub fn bus_mut(&mut self) -> &mut Bus<P, D, C> {
        &mut self.bus
    }

    /// The IMU, mutably.
    pub fn imu_mut(&mut self) -> &mut I {
        &mut self.imu
    }

    /// The joint map.
    pub fn map(&self) -> &JointMap {
        &self.map
    }

    /// Fault counters since creation.
    pub fn counters(&self) -> FaultCounters {
        self.counters
    }

    /// Gives back the bus and the IMU.
    pub fn release(self) -> (Bus<P, D, C>, I) {
        (self.bus, self.imu)
    }

    fn now(&self) -> u64 {
        self.bus.clock().now_us()
    }

    fn note_retry_error(&mut self, e: &LoopError<P, D>, report: &mut CycleReport) {
        let f = BusFault::from(e);
        self.counters.count(&f);
        if matches!(f, BusFault::Status { .. }) {
            report.faults |= SERVO_STATUS_ERROR;
        }
        report.retry_error = Some(f);
    }

    fn retry_allowed(&self, start: u64, report: &CycleReport) -> bool {
        report.retries < self.config.max_retries
            && elapsed(start, self.now()) < self.config.retry_window_us
    }

    /// A group read of the servos in `mask` with `method`; returns the servos (bits in
    /// map order) whose positions arrived, and the transaction's result.
    fn group_read(&mut self, mask: u64, method: ReadMethod) -> (u64, Result<(), LoopError<P, D>>) {
        let n = self.map.servos().len();
        let mut servos = [self.map.servos()[0]; MAX_SERVOS];
        let mut index = [0usize; MAX_SERVOS];
        let mut k = 0;
        for i in 0..n {
            if mask & (1 << i) != 0 {
                servos[k] = self.map.servos()[i];
                index[k] = i;
                k += 1;
            }
        }
        let mut counts = [0i32; MAX_SERVOS];
        let mut got = 0u64;
        let r = self
            .bus
            .read_present_counts(&servos[..k], method, &mut counts[..k], &mut got);
        let mut received = 0u64;
        for j in 0..k {
            if got & (1 << j) != 0 {
                self.counts[index[j]] = counts[j];
                received |= 1 << index[j];
            }
        }
        (received, r)
    }

    /// After a Sync or Bulk Read failed: the servo the error names (the first whose
    /// status is missing, or the one a wrong ID stood in for) becomes suspect.
    fn suspect_culprit(&mut self, e: &LoopError<P, D>) {
        let id = match *e {
            Error::Timeout { id } => id,
            Error::WrongId { expected, .. } => expected,
            _ => return,
        };
        if let Some(i) = self.map.servos().iter().position(|s| s.id == id) {
            self.suspect |= 1 << i;
        }
    }

    /// A single READ of servo `i`; whether it got the position.
    fn probe(&mut self, i: usize, report: &mut CycleReport) -> bool {
        report.retries += 1;
        let servo = self.map.servos()[i];
        match self.bus.read_present_count(&servo) {
            Ok(c) => {
                self.counts[i] = c;
                report.recovered += 1;
                true
            }
            Err(e) => {
                self.note_retry_error(&e, report);
                false
            }
        }
    }

    /// Reads every servo; returns the received mask.
    ///
    /// 1. One group read (the configured method) of every servo not *suspect*: a servo
    ///    is suspect from the cycle its single READ failed, or a Sync/Bulk Read named
    ///    it (timeout, wrong ID), until a single READ succeeds; so a silent servo costs
    ///    one short timeout a cycle, not a broken group read.
    /// 2. A single READ of each suspect servo (it rejoins the group when it answers).
    /// 3. Retries of servos the group read missed: a single READ of the first (on Sync
    ///    and Bulk Read the one that broke the chain: the servos after it wait for its
    ///    status), then a group read (Sync Read on Protocol 2.0, Bulk Read on 1.0, which
    ///    name the servo that fails) of the others; a servo whose READ failed becomes
    ///    suspect and is not asked again this cycle.
    ///
    /// Steps 2–3 run only while the cycle is younger than `retry_window_us`, at most
    /// `max_retries` transactions; every transaction of them counts as one retry.
    fn read_servos(&mut self, start: u64, report: &mut CycleReport) -> u64 {
        let n = self.map.servos().len();
        let all = (1u64 << n) - 1;
        let mut received = 0u64;
        let first = all & !self.suspect;
        if first != 0 {
            let (got, r) = self.group_read(first, self.config.read);
            received |= got;
            if let Err(e) = r {
                if self.config.read != ReadMethod::FastSync {
                    self.suspect_culprit(&e);
                }
                let f = BusFault::from(&e);
                self.counters.count(&f);
                if matches!(f, BusFault::Status { .. }) {
                    report.faults |= SERVO_STATUS_ERROR;
                } else {
                    report.faults |= BUS_READ_ERROR;
                    self.counters.read_errors = self.counters.read_errors.saturating_add(1);
                }
                report.read_error = Some(f);
            }
        }
        let mut given_up = 0u64;
        for i in 0..n {
            if self.suspect & (1 << i) == 0 || !self.retry_allowed(start, report) {
                continue;
            }
            if self.probe(i, report) {
                received |= 1 << i;
                self.suspect &= !(1 << i);
            } else {
                report.faults |= BUS_READ_ERROR;
                given_up |= 1 << i;
            }
        }
        let group = match self.map.protocol() {
            Protocol::V1 => ReadMethod::Bulk,
            Protocol::V2 => ReadMethod::Sync,
        };
        loop {
            let open = all & !received & !given_up & !self.suspect;
            if open == 0 || !self.retry_allowed(start, report) {
                break;
            }
            let i = open.trailing_zeros() as usize;
            if self.probe(i, report) {
                received |= 1 << i;
            } else {
                given_up |= 1 << i;
                self.suspect |= 1 << i;
            }
            let rest = all & !received & !given_up & !self.suspect;
            if rest == 0 || !self.retry_allowed(start, report) {
                break;
            }
            report.retries += 1;
            let (got, r) = self.group_read(rest, group);
            received |= got;
            report.recovered += got.count_ones() as u8;
            if let Err(e) = r {
                self.suspect_culprit(&e);
                self.note_retry_error(&e, report);
            }
        }
        self.counters.retries = self.counters.retries.saturating_add(report.retries as u32);
        self.counters.recovered = self
            .counters
            .recovered
            .saturating_add(report.recovered as u32);
        received
    }

    /// One control cycle (see the module docs).
    pub fn cycle(&mut self) -> CycleReport {
        self.cycle_with(Controller::tick)
    }

    /// One control cycle that calls the controller through `tick` (which must call
    /// `Controller::tick` once and return its targets): for instrumenting the tick
    /// apart from the rest of the cycle (the QEMU firmware brackets it with markers).
    pub fn cycle_with<F>(&mut self, tick: F) -> CycleReport
    where
        F: FnOnce(&mut Controller, &Sensors) -> JointTargets,
    {
        let start = self.now();
        let dt = match self.last_start {
            Some(t) => elapsed(t, start) as f32 * 1e-6,
            None => self.config.period_us as f32 * 1e-6,
        };
        self.last_start = Some(start);
        let mut report = CycleReport {
            cycle: self.cycle,
            faults: Faults::NONE,
            read_error: None,
            retry_error: None,
            write_error: None,
            retries: 0,
            recovered: 0,
            stale: JointMask::EMPTY,
            mode: self.controller.mode(),
            targets: self.last_targets,
            bus_us: 0,
            imu_us: 0,
            tick_us: 0,
            total_us: 0,
        };
        self.cycle = self.cycle.wrapping_add(1);
        self.counters.cycles = self.counters.cycles.saturating_add(1);

        // 1–2. Servos.
        let received = self.read_servos(start, &mut report);
        let n = self.map.servos().len();
        let reading = self
            .map
            .reading(&self.counts[..n], received, &self.fallback);
        for (k, valid) in reading.valid.0.iter().enumerate() {
            if *valid {
                self.fallback.0[k] = reading.angles.0[k];
            }
        }
        report.stale = reading.stale;
        self.counters.stale_joints = self
            .counters
            .stale_joints
            .saturating_add(reading.stale.len());
        if !reading.pair_mismatch.is_empty() {
            report.faults |= JOINT_PAIR_MISMATCH;
            self.counters.pair_mismatches = self
                .counters
                .pair_mismatches
                .saturating_add(reading.pair_mismatch.len());
        }
        let read_done = self.now();

        // 3. IMU.
        let imu = match self.imu.read() {
            Ok(r) => r,
            Err(_) => {
                report.faults |= IMU_READ_ERROR;
                self.counters.imu_errors = self.counters.imu_errors.saturating_add(1);
                ImuReading::Missing
            }
        };
        let imu_done = self.now();

        // Repeated failures: stop walking.
        if LEG_JOINTS.iter().any(|&j| reading.stale.contains(j)) {
            self.stale_cycles = self.stale_cycles.saturating_add(1);
        } else {
            self.stale_cycles = 0;
        }
        if self.stale_cycles >= self.config.safe_stop_after && !self.safe_stopped {
            self.safe_stopped = true;
            self.controller.safe_stop();
            self.counters.safe_stops = self.counters.safe_stops.saturating_add(1);
        }
        if self.safe_stopped {
            report.faults |= SAFE_STOP;
        }

        // 4. Tick.
        let sensors = Sensors {
            joint_angles: reading.angles,
            imu,
            joint_valid: reading.valid,
            dt,
        };
        let targets = tick(&mut self.controller, &sensors);
        let tick_done = self.now();

        // 5. Goals.
        let goals = self.map.goals(&targets, &self.last_targets);
        self.last_targets = goals.targets;
        for j in JointId::ALL {
            if !self.map.is_mapped(j) {
                // Unmapped joints: as if an ideal servo followed its target.
                self.fallback[j] = goals.targets[j];
            }
        }
        if !goals.non_finite.is_empty() {
            report.faults |= TARGET_NON_FINITE;
            self.counters.non_finite_targets = self
                .counters
                .non_finite_targets
                .saturating_add(goals.non_finite.len());
        }
        if !goals.clamped.is_empty() {
            report.faults |= TARGET_CLAMPED;
            self.counters.clamped_targets = self
                .counters
                .clamped_targets
                .saturating_add(goals.clamped.len());
        }
        if let Err(e) = self.bus.write_goal_counts(self.map.servos(), &goals.counts) {
            let f = BusFault::from(&e);
            self.counters.count(&f);
            self.counters.write_errors = self.counters.write_errors.saturating_add(1);
            report.faults |= BUS_WRITE_ERROR;
            report.write_error = Some(f);
        }
        let end = self.now();

        report.faults |= self.controller.telemetry().faults;
        report.mode = self.controller.mode();
        report.targets = goals.targets;
        report.bus_us = elapsed(start, read_done).saturating_add(elapsed(tick_done, end));
        report.imu_us = elapsed(read_done, imu_done);
        report.tick_us = elapsed(imu_done, tick_done);
        report.total_us = elapsed(start, end);
        if report.total_us > self.config.period_us {
            report.faults |= CYCLE_OVERRUN;
            self.counters.overruns = self.counters.overruns.saturating_add(1);
        }
        report
    }
}

const _: () = assert!(JOINT_COUNT <= 32, "JointMask holds one bit per joint");
