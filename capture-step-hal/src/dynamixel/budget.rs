//! The bus budget: bytes on the wire and time per control cycle for a servo set.
//!
//! One cycle is a Sync Write of the goal positions plus one group read of the present
//! positions. Byte counts follow the packet layouts (Protocol 2.0: 10 bytes around an
//! instruction's parameters, 11 around a status's data; Protocol 1.0: 6 and 6); time is
//! 10 bits a byte (start, 8 data, stop) plus each status's Return Delay Time. Adapter
//! latency (USB: ≥ 1 ms per turnaround unless the latency timer is set to 1 ms) is not
//! included.

use super::bus::ReadMethod;
use super::models::Protocol;
use super::{protocol1 as p1, protocol2 as p2};

/// The budget of one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CycleBudget {
    /// Bytes of the Sync Write of goals.
    pub write_bytes: usize,
    /// Bytes of the read instruction.
    pub read_request_bytes: usize,
    /// Bytes of the status packet(s) answering it.
    pub read_reply_bytes: usize,
    /// Status packets whose Return Delay Time is waited for.
    pub return_delays: usize,
    /// Time of all bytes on the wire, in µs (rounded up).
    pub wire_us: u64,
    /// Time spent in Return Delay Times, in µs.
    pub return_delay_us: u64,
}

impl CycleBudget {
    /// Every byte of the cycle.
    pub const fn total_bytes(&self) -> usize {
        self.write_bytes + self.read_request_bytes + self.read_reply_bytes
    }

    /// The whole cycle on the bus, in µs.
    pub const fn total_us(&self) -> u64 {
        self.wire_us + self.return_delay_us
    }

    /// Whether the cycle fits in `cycle_us` µs.
    pub const fn fits(&self, cycle_us: u64) -> bool {
        self.total_us() <= cycle_us
    }
}

/// The budget of one cycle for `servos` servos: goals of `goal_len` bytes, present
/// positions of `read_len` bytes read with `method`, at `baud` bit/s, each status
/// after `return_delay_us`. `None` where the protocol lacks the method (Sync and Fast
/// Sync Read on Protocol 1.0) or for zero servos or baud.
///
/// A Fast Sync Read is one packet: its servos answer back to back, so one Return Delay
/// Time is counted for it, not one per servo.
pub fn cycle_budget(
    protocol: Protocol,
    method: ReadMethod,
    servos: usize,
    goal_len: usize,
    read_len: usize,
    baud: u32,
    return_delay_us: u32,
) -> Option<CycleBudget> {
    if servos == 0 || baud == 0 {
        return None;
    }
    let n = servos;
    let (write_bytes, read_request_bytes, read_reply_bytes, return_delays) =
        match (protocol, method) {
            // SYNC_WRITE params: ADDR(2) LEN(2) then ID + data per servo.
            (Protocol::V2, _) => {
                let write = p2::INSTRUCTION_OVERHEAD + 4 + n * (1 + goal_len);
                match method {
                    // SYNC_READ params: ADDR(2) LEN(2) then one ID per servo.
                    ReadMethod::Sync => (
                        write,
                        p2::INSTRUCTION_OVERHEAD + 4 + n,
                        n * (p2::STATUS_OVERHEAD + read_len),
                        n,
                    ),
                    // One status: header, ID, LEN, INST, then ERR ID data CRC per servo
                    // (the last CRC is the packet's).
                    ReadMethod::FastSync => (
                        write,
                        p2::INSTRUCTION_OVERHEAD + 4 + n,
                        8 + n * (read_len + 4),
                        1,
                    ),
                    // BULK_READ params: ID ADDR(2) LEN(2) per servo.
                    ReadMethod::Bulk => (
                        write,
                        p2::INSTRUCTION_OVERHEAD + 5 * n,
                        n * (p2::STATUS_OVERHEAD + read_len),
                        n,
                    ),
                }
            }
            // SYNC_WRITE params: ADDR LEN then ID + data; BULK_READ params: 00 then
            // LEN ID ADDR per servo.
            (Protocol::V1, ReadMethod::Bulk) => (
                p1::INSTRUCTION_OVERHEAD + 2 + n * (1 + goal_len),
                p1::INSTRUCTION_OVERHEAD + 1 + 3 * n,
                n * (p1::STATUS_OVERHEAD + read_len),
                n,
            ),
            (Protocol::V1, _) => return None,
        };
    let bytes = (write_bytes + read_request_bytes + read_reply_bytes) as u64;
    Some(CycleBudget {
        write_bytes,
        read_request_bytes,
        read_reply_bytes,
        return_delays,
        wire_us: (bytes * 10 * 1_000_000).div_ceil(baud as u64),
        return_delay_us: return_delays as u64 * return_delay_us as u64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p2(method: ReadMethod, baud: u32, rd: u32) -> CycleBudget {
        cycle_budget(Protocol::V2, method, 20, 4, 4, baud, rd).unwrap()
    }

    /// Hand arithmetic, 20 servos, 4-byte goals and positions, Protocol 2.0:
    /// sync write 10 + 4 + 20·5 = 114 bytes (servo-model.md: 1.14 ms at 1 Mbit/s);
    /// sync read 10 + 4 + 20 = 34 + 20·15 = 300 (3.3 ms, dynamixel.md);
    /// fast sync read 34 + 8 + 20·8 = 168 (2.0 ms, dynamixel.md);
    /// bulk read 10 + 100 = 110 + 300.
    #[test]
    fn protocol2_twenty_servos_byte_counts() {
        let s = p2(ReadMethod::Sync, 1_000_000, 0);
        assert_eq!(
            (s.write_bytes, s.read_request_bytes, s.read_reply_bytes),
            (114, 34, 300)
        );
        assert_eq!(s.total_bytes(), 448);
        let f = p2(ReadMethod::FastSync, 1_000_000, 0);
        assert_eq!(
            (f.write_bytes, f.read_request_bytes, f.read_reply_bytes),
            (114, 34, 168)
        );
        assert_eq!(f.total_bytes(), 316);
        let b = p2(ReadMethod::Bulk, 1_000_000, 0);
        assert_eq!(
            (b.write_bytes, b.read_request_bytes, b.read_reply_bytes),
            (114, 110, 300)
        );
        assert_eq!(b.total_bytes(), 524);
    }

    /// Time: bytes × 10 bit / baud, rounded up to the µs.
    #[test]
    fn protocol2_times_at_1_to_4_mbps() {
        let cases = [
            (ReadMethod::Sync, [4480, 2240, 1494, 1120]),
            (ReadMethod::FastSync, [3160, 1580, 1054, 790]),
            (ReadMethod::Bulk, [5240, 2620, 1747, 1310]),
        ];
        for (method, times) in cases {
            for (mbps, want) in (1..=4u32).zip(times) {
                let b = p2(method, mbps * 1_000_000, 0);
                assert_eq!(b.total_us(), want, "{method:?} at {mbps} Mbit/s");
                assert!(b.fits(10_000));
            }
        }
    }

    /// The factory Return Delay Time (250 × 2 µs) adds 20 × 500 µs = 10 ms to a sync or
    /// bulk read of 20 servos: no 10 ms cycle at any baud rate. Fast sync waits once.
    #[test]
    fn factory_return_delay_breaks_the_cycle() {
        let s = p2(ReadMethod::Sync, 4_000_000, 500);
        assert_eq!(s.return_delay_us, 10_000);
        assert_eq!(s.total_us(), 11_120);
        assert!(!s.fits(10_000));
        let f = p2(ReadMethod::FastSync, 1_000_000, 500);
        assert_eq!(f.total_us(), 3_660);
        assert!(f.fits(10_000));
    }

    /// Protocol 1.0 (MX-106): 2-byte goals and positions, bulk read only:
    /// sync write 6 + 2 + 20·3 = 68; bulk read 6 + 1 + 60 = 67 + 20·8 = 160.
    #[test]
    fn protocol1_twenty_servos() {
        let b = cycle_budget(Protocol::V1, ReadMethod::Bulk, 20, 2, 2, 1_000_000, 0).unwrap();
        assert_eq!(
            (b.write_bytes, b.read_request_bytes, b.read_reply_bytes),
            (68, 67, 160)
        );
        assert_eq!(b.total_us(), 2950);
        assert_eq!(
            cycle_budget(Protocol::V1, ReadMethod::Sync, 20, 2, 2, 1_000_000, 0),
            None
        );
        assert_eq!(
            cycle_budget(Protocol::V1, ReadMethod::FastSync, 20, 2, 2, 1_000_000, 0),
            None
        );
        assert_eq!(
            cycle_budget(Protocol::V2, ReadMethod::Sync, 0, 4, 4, 1_000_000, 0),
            None
        );
    }
}
