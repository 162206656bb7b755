//! The capture-step board loop on ROBOTIS OpenCR 1.0 (STM32F746, the OP3's motion
//! board): 20 XM430-W350 on the Dynamixel TTL port at 1 Mbit/s, Protocol 2.0, Fast
//! Sync Read, 100 Hz, defmt logging over RTT.
//!
//! Board wiring (ROBOTIS' OpenCR Arduino variant; not yet tried on a board): the
//! Dynamixel port is USART3 (TX PC10, RX PC11, AF7) behind a half-duplex transceiver
//! whose direction pin is PC9 (high = transmit); PF15 switches the Dynamixel power
//! (`BDPIN_DXL_PWR_EN`, high = on). Clocks: embassy's defaults (16 MHz HSI; the USART
//! divides it exactly to 1 Mbit/s).
//!
//! IMU: none yet (`NoImu`: the core holds a level attitude, flags `IMU_MISSING` and
//! walks open loop). The joint map is the example one (IDs 1–20 in `JointId` order,
//! identity calibration, the core's default limits): set the robot's own before
//! connecting servos.

#![no_std]
#![no_main]

use capture_step_core::{Config, Controller, JointId};
use capture_step_hal::board_loop::{BoardLoop, LoopConfig, NoImu};
use capture_step_hal::dynamixel::bus::{Bus, BusConfig, ReadMethod, SetupConfig, Shutdown};
use capture_step_hal::dynamixel::models::{Model, Protocol};
use capture_step_hal::joint_map::{JointBinding, JointLimits, JointMap, ServoBinding};
use capture_step_hal::time::Clock;
use defmt_rtt as _;
use embassy_stm32::gpio::{Level, Output, Speed};
use embassy_stm32::usart::{self, BufferedUart};
use embassy_stm32::{bind_interrupts, peripherals};
use embassy_time::{Duration, Instant};
use panic_probe as _;

bind_interrupts!(struct Irqs {
    USART3 => usart::BufferedInterruptHandler<peripherals::USART3>;
});

/// UART rate of the Dynamixel bus, bit/s.
const BAUD: u32 = 1_000_000;
/// Control period.
const PERIOD: Duration = Duration::from_millis(10);

/// embassy-time's monotonic clock (1 MHz ticks) as the HAL's µs clock.
struct EmbassyClock;

impl Clock for EmbassyClock {
    fn now_us(&self) -> u64 {
        Instant::now().as_micros()
    }
}

/// The interrupt-driven buffered USART as the bus's port: `ReadReady` from a
/// non-blocking read of one byte (kept for the next `read`).
struct DxlUart<'d> {
    uart: BufferedUart<'d>,
    peeked: Option<u8>,
}

impl embedded_io::ErrorType for DxlUart<'_> {
    type Error = usart::Error;
}

impl embedded_io::ReadReady for DxlUart<'_> {
    fn read_ready(&mut self) -> Result<bool, usart::Error> {
        if self.peeked.is_some() {
            return Ok(true);
        }
        match embedded_hal_nb::serial::Read::read(&mut self.uart) {
            Ok(b) => {
                self.peeked = Some(b);
                Ok(true)
            }
            Err(nb::Error::WouldBlock) => Ok(false),
            Err(nb::Error::Other(e)) => Err(e),
        }
    }
}

impl embedded_io::Read for DxlUart<'_> {
    /// What has arrived, without blocking (0 bytes if nothing: the bus then polls
    /// again until its deadline).
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, usart::Error> {
        let mut n = 0;
        if let (Some(b), Some(slot)) = (self.peeked, buf.first_mut()) {
            *slot = b;
            self.peeked = None;
            n = 1;
        }
        while n < buf.len() {
            match embedded_hal_nb::serial::Read::read(&mut self.uart) {
                Ok(b) => {
                    buf[n] = b;
                    n += 1;
                }
                Err(nb::Error::WouldBlock) => break,
                Err(nb::Error::Other(e)) => return Err(e),
            }
        }
        Ok(n)
    }
}

impl embedded_io::Write for DxlUart<'_> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, usart::Error> {
        embedded_io::Write::write(&mut self.uart, buf)
    }
    /// Waits until the last byte has left the shift register, so the bus releases the
    /// direction pin only after it.
    fn flush(&mut self) -> Result<(), usart::Error> {
        embedded_io::Write::flush(&mut self.uart)
    }
}

fn joint_map() -> Option<JointMap> {
    let limits = Config::default().motion.joint_limits;
    let mut b = [JointBinding::new(
        JointId::LeftHipYaw,
        ServoBinding::new(1, Model::Xm430W350),
        JointLimits::new(-1.0, 1.0),
    ); 20];
    for (b, j) in b.iter_mut().zip(JointId::ALL) {
        *b = JointBinding::new(
            j,
            ServoBinding::new(j.index() as u8 + 1, Model::Xm430W350),
            JointLimits::new(limits.min[j], limits.max[j]),
        );
    }
    match JointMap::new(&b) {
        Ok(m) => Some(m),
        Err(e) => {
            defmt::error!("joint map: {} {}", e.joint, e.reason);
            None
        }
    }
}

fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}

#[cortex_m_rt::entry]
fn main() -> ! {
    let p = embassy_stm32::init(embassy_stm32::Config::default());
    let _dxl_power = Output::new(p.PF15, Level::High, Speed::Low);
    let dir = Output::new(p.PC9, Level::Low, Speed::VeryHigh);
    let Some(tx_buf) = cortex_m::singleton!(: [u8; 512] = [0; 512]) else {
        halt()
    };
    let Some(rx_buf) = cortex_m::singleton!(: [u8; 1024] = [0; 1024]) else {
        halt()
    };
    let mut uart_config = usart::Config::default();
    uart_config.baudrate = BAUD;
    let uart = match BufferedUart::new(p.USART3, p.PC11, p.PC10, tx_buf, rx_buf, Irqs, uart_config)
    {
        Ok(u) => u,
        Err(_) => {
            defmt::error!("USART3 configuration rejected");
            halt()
        }
    };
    let mut bus_config = BusConfig::new(Protocol::V2, BAUD);
    // The servos' factory Return Delay Time (500 µs) until the set-up sets it to 0.
    bus_config.return_delay_us = 500;
    let port = DxlUart { uart, peeked: None };
    let bus = Bus::new(port, dir, EmbassyClock, bus_config);

    let Some(map) = joint_map() else { halt() };
    let Ok(controller) = Controller::new(&Config::default()) else {
        defmt::error!("Config::default() rejected");
        halt()
    };
    let mut board = BoardLoop::new(
        bus,
        NoImu,
        map,
        controller,
        LoopConfig::new(ReadMethod::FastSync),
    );
    if let Err(e) = board.setup(&SetupConfig::default()) {
        defmt::error!("set-up failed: {}", e);
        let _ = board.shutdown(Shutdown::TorqueOff);
        halt()
    }
    defmt::info!("set-up done: {} servos", board.map().servos().len());

    let mut next = Instant::now();
    loop {
        let r = board.cycle();
        if r.cycle % 100 == 0 {
            defmt::info!(
                "cycle {} mode {} faults {=u32:#x} stale {=u32:#x} bus {} us tick {} us",
                r.cycle,
                r.mode,
                r.faults.bits(),
                r.stale.0,
                r.bus_us,
                r.tick_us
            );
        }
        next += PERIOD;
        while Instant::now() < next {}
    }
}
