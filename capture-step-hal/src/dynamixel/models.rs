//! Servo models: control-table addresses and unit conversions for the MX-106 (Protocol
//! 1.0 firmware), the MX-106(2.0) and the XM430-W350 (ROBOTIS e-manual; gains as in
//! `servo-model.md`).

use core::f32::consts::PI;

/// The protocol a servo speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Protocol {
    /// Protocol 1.0 (checksum, one-byte addresses).
    V1,
    /// Protocol 2.0 (CRC-16, byte stuffing, two-byte addresses).
    V2,
}

/// One control-table entry: address and size in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Register {
    /// Control-table address.
    pub address: u16,
    /// Size in bytes (1, 2 or 4), little-endian.
    pub size: u8,
}

const fn reg(address: u16, size: u8) -> Register {
    Register { address, size }
}

/// The registers this crate uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Registers {
    /// Model Number (read only).
    pub model_number: Register,
    /// Firmware Version (read only).
    pub firmware: Register,
    /// ID.
    pub id: Register,
    /// Baud Rate code.
    pub baud_rate: Register,
    /// Return Delay Time, in units of 2 µs.
    pub return_delay: Register,
    /// Torque Enable (0 off, 1 on).
    pub torque_enable: Register,
    /// Position D gain.
    pub d_gain: Register,
    /// Position I gain.
    pub i_gain: Register,
    /// Position P gain.
    pub p_gain: Register,
    /// Goal Position, in counts.
    pub goal_position: Register,
    /// Present Position, in counts (read only).
    pub present_position: Register,
}

/// Protocol 2.0 X-series / MX(2.0) control table (MX-106(2.0) and XM430-W350 share it).
const REGS_P2: Registers = Registers {
    model_number: reg(0, 2),
    firmware: reg(6, 1),
    id: reg(7, 1),
    baud_rate: reg(8, 1),
    return_delay: reg(9, 1),
    torque_enable: reg(64, 1),
    d_gain: reg(80, 2),
    i_gain: reg(82, 2),
    p_gain: reg(84, 2),
    goal_position: reg(116, 4),
    present_position: reg(132, 4),
};

/// MX-106 with Protocol 1.0 firmware.
const REGS_P1_MX: Registers = Registers {
    model_number: reg(0, 2),
    firmware: reg(2, 1),
    id: reg(3, 1),
    baud_rate: reg(4, 1),
    return_delay: reg(5, 1),
    torque_enable: reg(24, 1),
    d_gain: reg(26, 1),
    i_gain: reg(27, 1),
    p_gain: reg(28, 1),
    goal_position: reg(30, 2),
    present_position: reg(36, 2),
};

/// Encoder counts per revolution of every model here.
pub const COUNTS_PER_REV: i32 = 4096;
/// The count at the centre of the range (180°), taken as 0 rad.
pub const CENTER_COUNT: i32 = 2048;
/// Unit of Return Delay Time, in µs.
pub const RETURN_DELAY_UNIT_US: u32 = 2;
/// PWM Limit default of the Protocol 2.0 models (885 = 100 % duty).
pub const PWM_LIMIT_P2: f32 = 885.0;
/// BAM's measured duty per rad per unit of Protocol 1.0 MX P gain.
pub const P1_DUTY_PER_RAD_PER_GAIN: f32 = 0.158;

/// A servo model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Model {
    /// MX-106 with the Protocol 1.0 firmware (model number 320).
    Mx106P1,
    /// MX-106(2.0), Protocol 2.0 firmware (model number 321).
    Mx106P2,
    /// XM430-W350 (model number 1020).
    Xm430W350,
}

impl Model {
    /// The protocol its firmware speaks.
    pub const fn protocol(self) -> Protocol {
        match self {
            Self::Mx106P1 => Protocol::V1,
            Self::Mx106P2 | Self::Xm430W350 => Protocol::V2,
        }
    }

    /// The Model Number register's value.
    pub const fn model_number(self) -> u16 {
        match self {
            Self::Mx106P1 => 320,
            Self::Mx106P2 => 321,
            Self::Xm430W350 => 1020,
        }
    }

    /// The model with this Model Number in the protocol `protocol`.
    pub const fn from_model_number(protocol: Protocol, number: u16) -> Option<Self> {
        match (protocol, number) {
            (Protocol::V1, 320) => Some(Self::Mx106P1),
            (Protocol::V2, 321) => Some(Self::Mx106P2),
            (Protocol::V2, 1020) => Some(Self::Xm430W350),
            _ => None,
        }
    }

    /// Its control-table addresses.
    pub const fn registers(self) -> Registers {
        match self {
            Self::Mx106P1 => REGS_P1_MX,
            Self::Mx106P2 | Self::Xm430W350 => REGS_P2,
        }
    }

    /// The factory Position P gain (raw register value).
    pub const fn default_p_gain(self) -> u16 {
        match self {
            Self::Mx106P1 => 32,
            Self::Mx106P2 => 850,
            Self::Xm430W350 => 800,
        }
    }

    /// The largest raw Position P gain.
    pub const fn max_p_gain(self) -> u16 {
        match self {
            Self::Mx106P1 => 254,
            Self::Mx106P2 | Self::Xm430W350 => 16383,
        }
    }

    /// Stall torque at 12 V from the data sheet, in N·m.
    pub const fn stall_torque_12v(self) -> f32 {
        match self {
            Self::Mx106P1 | Self::Mx106P2 => 8.4,
            Self::Xm430W350 => 4.1,
        }
    }

    /// Goal Position counts (0–4095, position mode) for an angle in rad, 0 rad at the
    /// centre count 2048; rounded and clamped to the range.
    pub fn rad_to_counts(self, rad: f32) -> i32 {
        let counts = libm::roundf(rad * (COUNTS_PER_REV as f32) / (2.0 * PI));
        let counts = if counts.is_nan() { 0.0 } else { counts };
        let counts = (counts as i32).saturating_add(CENTER_COUNT);
        counts.clamp(0, COUNTS_PER_REV - 1)
    }

    /// The angle in rad of a position in counts (0 rad at 2048).
    pub fn counts_to_rad(self, counts: i32) -> f32 {
        (counts as i64 - CENTER_COUNT as i64) as f32 * (2.0 * PI) / (COUNTS_PER_REV as f32)
    }

    /// Goal Position bytes (little-endian, the register's size) for an angle in rad.
    pub fn encode_goal(self, rad: f32) -> ([u8; 4], usize) {
        let counts = self.rad_to_counts(rad);
        let size = self.registers().goal_position.size as usize;
        (counts.to_le_bytes(), size)
    }

    /// The angle in rad in Present Position bytes, or `None` if they are not the
    /// register's size.
    pub fn decode_position(self, bytes: &[u8]) -> Option<f32> {
        Some(self.counts_to_rad(self.decode_counts(bytes)?))
    }

    /// The counts in Present Position bytes (little-endian; 2 bytes on Protocol 1.0,
    /// 4 signed on 2.0), or `None` if they are not the register's size.
    pub fn decode_counts(self, bytes: &[u8]) -> Option<i32> {
        match bytes {
            [a, b] if self.protocol() == Protocol::V1 => Some(u16::from_le_bytes([*a, *b]) as i32),
            [a, b, c, d] if self.protocol() == Protocol::V2 => {
                Some(i32::from_le_bytes([*a, *b, *c, *d]))
            }
            _ => None,
        }
    }

    /// The smallest and largest angle a Goal Position can reach in position mode, in
    /// rad (counts 0 and 4095, 0 rad at the centre count 2048).
    pub fn angle_range(self) -> (f32, f32) {
        (
            self.counts_to_rad(0),
            self.counts_to_rad(COUNTS_PER_REV - 1),
        )
    }

    /// PWM duty (fraction of full scale) per rad of position error at raw P gain `raw`:
    /// Protocol 1.0 `0.158 × P` (BAM's measurement), Protocol 2.0
    /// `KPP/128 × (4096/2π) / 885` (ROBOTIS: KPP = KPP(TBL)/128, PWM Limit 885 = 100 %).
    pub fn duty_per_rad(self, raw: u16) -> f32 {
        match self.protocol() {
            Protocol::V1 => P1_DUTY_PER_RAD_PER_GAIN * raw as f32,
            Protocol::V2 => {
                raw as f32 / 128.0 * (COUNTS_PER_REV as f32 / (2.0 * PI)) / PWM_LIMIT_P2
            }
        }
    }

    /// The raw P gain closest to `duty_per_rad`, clamped to the register's range.
    pub fn p_gain_for_duty_per_rad(self, duty_per_rad: f32) -> u16 {
        let per_unit = self.duty_per_rad(1);
        let raw = libm::roundf(duty_per_rad / per_unit);
        if raw.is_nan() || raw <= 0.0 {
            0
        } else if raw >= self.max_p_gain() as f32 {
            self.max_p_gain()
        } else {
            raw as u16
        }
    }

    /// Stiffness at zero speed in N·m/rad at 12 V for raw P gain `raw`:
    /// duty per rad × stall torque.
    pub fn stiffness_12v(self, raw: u16) -> f32 {
        self.duty_per_rad(raw) * self.stall_torque_12v()
    }

    /// The register bytes of a P gain (little-endian, the register's size).
    pub fn encode_p_gain(self, raw: u16) -> ([u8; 2], usize) {
        (raw.to_le_bytes(), self.registers().p_gain.size as usize)
    }
}

/// Return Delay Time in µs for a raw register value (unit 2 µs).
pub const fn return_delay_us(raw: u8) -> u32 {
    raw as u32 * RETURN_DELAY_UNIT_US
}

/// UART rate in bit/s of a Baud Rate register value, or `None` for an unknown code.
pub const fn baud_rate(protocol: Protocol, code: u8) -> Option<u32> {
    match protocol {
        Protocol::V1 => Some(2_000_000 / (code as u32 + 1)),
        Protocol::V2 => match code {
            0 => Some(9_600),
            1 => Some(57_600),
            2 => Some(115_200),
            3 => Some(1_000_000),
            4 => Some(2_000_000),
            5 => Some(3_000_000),
            6 => Some(4_000_000),
            7 => Some(4_500_000),
            _ => None,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32, tol: f32) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn control_table_addresses_match_the_data_sheets() {
        let p2 = Model::Xm430W350.registers();
        assert_eq!(p2, Model::Mx106P2.registers());
        assert_eq!(
            [
                p2.baud_rate.address,
                p2.return_delay.address,
                p2.torque_enable.address,
                p2.d_gain.address,
                p2.i_gain.address,
                p2.p_gain.address,
                p2.goal_position.address,
                p2.present_position.address
            ],
            [8, 9, 64, 80, 82, 84, 116, 132]
        );
        assert_eq!(
            (
                p2.goal_position.size,
                p2.present_position.size,
                p2.p_gain.size
            ),
            (4, 4, 2)
        );
        let p1 = Model::Mx106P1.registers();
        assert_eq!(
            [
                p1.baud_rate.address,
                p1.return_delay.address,
                p1.torque_enable.address,
                p1.d_gain.address,
                p1.i_gain.address,
                p1.p_gain.address,
                p1.goal_position.address,
                p1.present_position.address
            ],
            [4, 5, 24, 26, 27, 28, 30, 36]
        );
        assert_eq!(
            (
                p1.goal_position.size,
                p1.present_position.size,
                p1.p_gain.size
            ),
            (2, 2, 1)
        );
        assert_eq!(
            [Model::Mx106P1, Model::Mx106P2, Model::Xm430W350].map(Model::model_number),
            [320, 321, 1020]
        );
        assert_eq!(
            Model::from_model_number(Protocol::V2, 1020),
            Some(Model::Xm430W350)
        );
        assert_eq!(Model::from_model_number(Protocol::V1, 321), None);
    }

    #[test]
    fn position_conversion() {
        let m = Model::Xm430W350;
        assert_eq!(m.rad_to_counts(0.0), 2048);
        assert!(close(m.counts_to_rad(2048), 0.0, 1e-9));
        assert!(close(m.counts_to_rad(3072), PI / 2.0, 1e-6));
        assert!(close(m.counts_to_rad(0), -PI, 1e-6));
        assert_eq!(m.rad_to_counts(PI / 2.0), 3072);
        // 651.9 counts per rad (servo-model.md).
        assert_eq!(m.rad_to_counts(1.0) - 2048, 652);
        assert_eq!(m.rad_to_counts(10.0), 4095);
        assert_eq!(m.rad_to_counts(-10.0), 0);
        assert_eq!(m.rad_to_counts(f32::NAN), 2048);
        assert_eq!(Model::Mx106P1.encode_goal(0.0), ([0x00, 0x08, 0, 0], 2));
        assert_eq!(m.encode_goal(0.0), ([0x00, 0x08, 0, 0], 4));
        // The Present Position vectors of dynamixel.md: 166 and 2079 counts.
        assert!(close(
            m.decode_position(&166i32.to_le_bytes()).unwrap(),
            (166 - 2048) as f32 * 2.0 * PI / 4096.0,
            1e-6
        ));
        assert!(close(
            m.decode_position(&[0x1F, 0x08, 0, 0]).unwrap(),
            31.0 * 2.0 * PI / 4096.0,
            1e-6
        ));
        assert_eq!(m.decode_position(&[0, 8]), None);
        // Any 4 bytes decode without overflow.
        assert!(m.decode_position(&i32::MIN.to_le_bytes()).unwrap() < -3.0e6);
        assert!(close(
            Model::Mx106P1.decode_position(&[0x00, 0x0C]).unwrap(),
            PI / 2.0,
            1e-6
        ));
    }

    #[test]
    fn p_gain_matches_servo_model_tables() {
        // servo-model.md §2: P1 duty/rad = 0.158·P; K@12 V = 8.4·d.
        assert!(close(Model::Mx106P1.duty_per_rad(32), 5.06, 0.005));
        assert!(close(Model::Mx106P1.stiffness_12v(32), 42.5, 0.05));
        assert!(close(Model::Mx106P1.duty_per_rad(16), 2.53, 0.005));
        assert!(close(Model::Mx106P1.stiffness_12v(8), 10.6, 0.05));
        // P2: XM430 800 → 4.60/rad, 18.9 N·m/rad; 400 → 2.30, 9.4.
        assert!(close(Model::Xm430W350.duty_per_rad(800), 4.60, 0.005));
        assert!(close(Model::Xm430W350.stiffness_12v(800), 18.9, 0.05));
        assert!(close(Model::Xm430W350.duty_per_rad(400), 2.30, 0.005));
        assert!(close(Model::Xm430W350.stiffness_12v(400), 9.4, 0.05));
        // MX-106(2.0) 850 → 4.89/rad, 41.1 N·m/rad.
        assert!(close(Model::Mx106P2.duty_per_rad(850), 4.89, 0.005));
        assert!(close(Model::Mx106P2.stiffness_12v(850), 41.1, 0.05));
        assert_eq!(Model::Xm430W350.p_gain_for_duty_per_rad(2.30), 400);
        assert_eq!(Model::Mx106P1.p_gain_for_duty_per_rad(5.06), 32);
        assert_eq!(Model::Mx106P1.p_gain_for_duty_per_rad(1e6), 254);
        assert_eq!(Model::Mx106P1.p_gain_for_duty_per_rad(-1.0), 0);
        assert_eq!(
            [Model::Mx106P1, Model::Mx106P2, Model::Xm430W350].map(Model::default_p_gain),
            [32, 850, 800]
        );
        assert_eq!(Model::Mx106P1.encode_p_gain(16), ([16, 0], 1));
    }

    #[test]
    fn return_delay_and_baud_codes() {
        assert_eq!(return_delay_us(250), 500);
        assert_eq!(return_delay_us(0), 0);
        assert_eq!(baud_rate(Protocol::V2, 1), Some(57_600));
        assert_eq!(baud_rate(Protocol::V2, 3), Some(1_000_000));
        assert_eq!(baud_rate(Protocol::V2, 6), Some(4_000_000));
        assert_eq!(baud_rate(Protocol::V2, 8), None);
        assert_eq!(baud_rate(Protocol::V1, 1), Some(1_000_000));
        assert_eq!(baud_rate(Protocol::V1, 34), Some(57_142));
    }
}
