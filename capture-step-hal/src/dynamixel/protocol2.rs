//! Protocol 2.0 instructions and status packets on top of [`packet`](super::packet).

use super::packet::{BROADCAST_ID, EncodeError, Frame2, MAX_ID2, Packet2Builder};

/// Instruction bytes of Protocol 2.0.
pub mod inst {
    /// PING: model number and firmware version.
    pub const PING: u8 = 0x01;
    /// READ from the control table.
    pub const READ: u8 = 0x02;
    /// WRITE to the control table.
    pub const WRITE: u8 = 0x03;
    /// REG_WRITE: write on ACTION.
    pub const REG_WRITE: u8 = 0x04;
    /// ACTION: apply registered writes.
    pub const ACTION: u8 = 0x05;
    /// FACTORY_RESET.
    pub const FACTORY_RESET: u8 = 0x06;
    /// REBOOT.
    pub const REBOOT: u8 = 0x08;
    /// CLEAR.
    pub const CLEAR: u8 = 0x10;
    /// The instruction byte of every status packet.
    pub const STATUS: u8 = 0x55;
    /// SYNC_READ: the same address of many servos, one status each.
    pub const SYNC_READ: u8 = 0x82;
    /// SYNC_WRITE: the same address of many servos.
    pub const SYNC_WRITE: u8 = 0x83;
    /// FAST_SYNC_READ: as SYNC_READ, answered by one packet for all servos.
    pub const FAST_SYNC_READ: u8 = 0x8A;
    /// BULK_READ: a different address and length per servo.
    pub const BULK_READ: u8 = 0x92;
    /// BULK_WRITE.
    pub const BULK_WRITE: u8 = 0x93;
    /// FAST_BULK_READ.
    pub const FAST_BULK_READ: u8 = 0x9A;
}

/// Bytes of a status packet around its data: header 4, ID, LEN 2, INST, ERR, CRC 2.
pub const STATUS_OVERHEAD: usize = 11;
/// Bytes of an instruction packet around its parameters: header 4, ID, LEN 2, INST, CRC 2.
pub const INSTRUCTION_OVERHEAD: usize = 10;

/// One item of a Bulk Read: which servo, from where, how many bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BulkItem {
    /// Servo ID.
    pub id: u8,
    /// Control-table address.
    pub address: u16,
    /// Number of bytes.
    pub length: u16,
}

fn unicast(id: u8) -> Result<u8, EncodeError> {
    if id <= MAX_ID2 {
        Ok(id)
    } else {
        Err(EncodeError::InvalidArgument)
    }
}

/// PING to `id` (or broadcast); packet length.
pub fn ping(buf: &mut [u8], id: u8) -> Result<usize, EncodeError> {
    Packet2Builder::new(buf, id, inst::PING)?.finish()
}

/// READ of `length` bytes at `address` of servo `id`; packet length.
pub fn read(buf: &mut [u8], id: u8, address: u16, length: u16) -> Result<usize, EncodeError> {
    let mut b = Packet2Builder::new(buf, unicast(id)?, inst::READ)?;
    b.push_u16(address)?;
    b.push_u16(length)?;
    b.finish()
}

/// WRITE of `data` at `address` of servo `id` (or broadcast); packet length.
pub fn write(buf: &mut [u8], id: u8, address: u16, data: &[u8]) -> Result<usize, EncodeError> {
    let mut b = Packet2Builder::new(buf, id, inst::WRITE)?;
    b.push_u16(address)?;
    b.extend(data)?;
    b.finish()
}

fn sync_read_like(
    buf: &mut [u8],
    instruction: u8,
    address: u16,
    length: u16,
    ids: &[u8],
) -> Result<usize, EncodeError> {
    if ids.is_empty() {
        return Err(EncodeError::InvalidArgument);
    }
    let mut b = Packet2Builder::new(buf, BROADCAST_ID, instruction)?;
    b.push_u16(address)?;
    b.push_u16(length)?;
    for &id in ids {
        b.push(unicast(id)?)?;
    }
    b.finish()
}

/// SYNC_READ of `length` bytes at `address` of every servo in `ids`; packet length.
pub fn sync_read(
    buf: &mut [u8],
    address: u16,
    length: u16,
    ids: &[u8],
) -> Result<usize, EncodeError> {
    sync_read_like(buf, inst::SYNC_READ, address, length, ids)
}

/// FAST_SYNC_READ of `length` bytes at `address` of every servo in `ids`; packet length.
pub fn fast_sync_read(
    buf: &mut [u8],
    address: u16,
    length: u16,
    ids: &[u8],
) -> Result<usize, EncodeError> {
    sync_read_like(buf, inst::FAST_SYNC_READ, address, length, ids)
}

/// SYNC_WRITE of `length` bytes at `address`: one `(id, data)` per servo, every `data`
/// exactly `length` bytes; packet length.
pub fn sync_write<'d, I>(
    buf: &mut [u8],
    address: u16,
    length: u16,
    items: I,
) -> Result<usize, EncodeError>
where
    I: IntoIterator<Item = (u8, &'d [u8])>,
{
    let mut b = Packet2Builder::new(buf, BROADCAST_ID, inst::SYNC_WRITE)?;
    b.push_u16(address)?;
    b.push_u16(length)?;
    let mut any = false;
    for (id, data) in items {
        if data.len() != length as usize {
            return Err(EncodeError::InvalidArgument);
        }
        b.push(unicast(id)?)?;
        b.extend(data)?;
        any = true;
    }
    if !any {
        return Err(EncodeError::InvalidArgument);
    }
    b.finish()
}

/// BULK_READ of one item per servo; packet length.
pub fn bulk_read(buf: &mut [u8], items: &[BulkItem]) -> Result<usize, EncodeError> {
    if items.is_empty() {
        return Err(EncodeError::InvalidArgument);
    }
    let mut b = Packet2Builder::new(buf, BROADCAST_ID, inst::BULK_READ)?;
    for item in items {
        b.push(unicast(item.id)?)?;
        b.push_u16(item.address)?;
        b.push_u16(item.length)?;
    }
    b.finish()
}

/// A status packet from `id` with error byte `error` and `params` (the device side).
pub fn status(buf: &mut [u8], id: u8, error: u8, params: &[u8]) -> Result<usize, EncodeError> {
    let mut b = Packet2Builder::new(buf, id, inst::STATUS)?;
    b.push(error)?;
    b.extend(params)?;
    b.finish()
}

/// A Fast Sync Read reply (the device side, all servos at once): one packet from the
/// broadcast ID whose parameters are, per servo, `[ERR, ID, data…, CRC_L, CRC_H]`, the
/// last CRC being the packet's own. `blocks` gives `(error, id, data)` per servo; packet
/// length.
///
/// Each intermediate CRC covers the packet up to the end of its servo's data, taken with
/// the LEN field a servo can know from the request: the unstuffed length
/// `1 + n × (data + 4)`. (Taking the final, stuffed LEN would be circular: the CRC bytes
/// themselves may need stuffing.) The header carries the real, stuffed LEN, and the
/// packet's own CRC covers every byte as sent; a master checks only that one.
pub fn fast_sync_status(buf: &mut [u8], blocks: &[(u8, u8, &[u8])]) -> Result<usize, EncodeError> {
    let nominal: usize = 1 + blocks.iter().map(|b| b.2.len() + 4).sum::<usize>();
    let nominal = u16::try_from(nominal).map_err(|_| EncodeError::TooLong)?;
    if blocks.is_empty() {
        return Err(EncodeError::InvalidArgument);
    }
    let mut b = Packet2Builder::new(buf, BROADCAST_ID, inst::STATUS)?;
    b.preset_len(nominal);
    for (i, &(error, id, data)) in blocks.iter().enumerate() {
        if i > 0 {
            b.push_running_crc()?;
        }
        b.push(error)?;
        b.push(unicast(id)?)?;
        b.extend(data)?;
    }
    b.finish()
}

/// Why a checked frame is not the packet expected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DecodeError {
    /// Not a status packet where one was expected, or an instruction packet of an
    /// unknown kind.
    Unexpected,
    /// Parameters too short or of inconsistent length.
    Malformed,
}

/// The ERR byte of a Protocol 2.0 status packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StatusError2(pub u8);

impl StatusError2 {
    /// Bit 7: the servo has a hardware error (read Hardware Error Status, address 70).
    pub fn hardware_alert(self) -> bool {
        self.0 & 0x80 != 0
    }
    /// Bits 0–6: 0 none, 1 result fail, 2 instruction, 3 CRC, 4 data range, 5 data
    /// length, 6 data limit, 7 access.
    pub fn code(self) -> u8 {
        self.0 & 0x7F
    }
}

/// A decoded status packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Status2<'a> {
    /// The answering servo.
    pub id: u8,
    /// The ERR byte.
    pub error: StatusError2,
    /// The data after the ERR byte.
    pub params: &'a [u8],
}

/// Reads a checked frame as a status packet.
pub fn parse_status<'a>(frame: &Frame2<'a>) -> Result<Status2<'a>, DecodeError> {
    if frame.instruction != inst::STATUS {
        return Err(DecodeError::Unexpected);
    }
    let (&error, params) = frame.params.split_first().ok_or(DecodeError::Malformed)?;
    Ok(Status2 {
        id: frame.id,
        error: StatusError2(error),
        params,
    })
}

/// Model number and firmware version from a PING status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PingInfo {
    /// Model number (e.g. 1020 for the XM430-W350, 321 for the MX-106(2.0)).
    pub model: u16,
    /// Firmware version.
    pub firmware: u8,
}

/// The model and firmware in the parameters of a PING status.
pub fn parse_ping(params: &[u8]) -> Result<PingInfo, DecodeError> {
    match params {
        [lo, hi, fw] => Ok(PingInfo {
            model: u16::from_le_bytes([*lo, *hi]),
            firmware: *fw,
        }),
        _ => Err(DecodeError::Malformed),
    }
}

/// One servo's block of a Fast Sync Read reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FastBlock<'a> {
    /// The servo's ERR byte.
    pub error: StatusError2,
    /// The servo's ID.
    pub id: u8,
    /// Its `length` data bytes.
    pub data: &'a [u8],
}

/// The `index`-th servo block of a Fast Sync Read reply whose status parameters
/// (including the first ERR byte) are `params` and whose data are `length` bytes per
/// servo. The intermediate CRCs are covered by the packet's own CRC, which the parser
/// has checked already.
pub fn fast_sync_block(params: &[u8], length: usize, index: usize) -> Option<FastBlock<'_>> {
    let stride = length + 4;
    let start = index.checked_mul(stride)?;
    let block = params.get(start..start.checked_add(length + 2)?)?;
    Some(FastBlock {
        error: StatusError2(block[0]),
        id: block[1],
        data: &block[2..],
    })
}

/// The number of servo blocks in Fast Sync Read reply parameters, or `None` when their
/// length does not fit whole blocks of `length` data bytes.
pub fn fast_sync_count(params: &[u8], length: usize) -> Option<usize> {
    let stride = length + 4;
    // The last block's CRC is the packet CRC, outside `params`.
    let n = params.len() + 2;
    (n % stride == 0 && n > 0).then_some(n / stride)
}

/// A decoded instruction packet (what a servo receives).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Instruction<'a> {
    /// PING.
    Ping,
    /// READ `length` bytes at `address`.
    Read {
        /// Control-table address.
        address: u16,
        /// Number of bytes.
        length: u16,
    },
    /// WRITE `data` at `address`.
    Write {
        /// Control-table address.
        address: u16,
        /// Bytes to write.
        data: &'a [u8],
    },
    /// SYNC_READ or FAST_SYNC_READ.
    SyncRead {
        /// Whether it is the fast variant (0x8A).
        fast: bool,
        /// Control-table address.
        address: u16,
        /// Bytes per servo.
        length: u16,
        /// The servos, in answering order.
        ids: &'a [u8],
    },
    /// SYNC_WRITE: `blocks` is `[ID, data × length]` per servo.
    SyncWrite {
        /// Control-table address.
        address: u16,
        /// Bytes per servo.
        length: u16,
        /// The raw per-servo blocks.
        blocks: &'a [u8],
    },
    /// BULK_READ: `items` is `[ID, ADDR_L, ADDR_H, LEN_L, LEN_H]` per servo.
    BulkRead {
        /// The raw per-servo items.
        items: &'a [u8],
    },
    /// An instruction this crate does not decode.
    Other(u8),
}

fn u16_at(p: &[u8], i: usize) -> Result<u16, DecodeError> {
    match p.get(i..i + 2) {
        Some(&[lo, hi]) => Ok(u16::from_le_bytes([lo, hi])),
        _ => Err(DecodeError::Malformed),
    }
}

/// Decodes a checked frame as an instruction packet.
pub fn parse_instruction<'a>(frame: &Frame2<'a>) -> Result<Instruction<'a>, DecodeError> {
    let p = frame.params;
    Ok(match frame.instruction {
        inst::PING if p.is_empty() => Instruction::Ping,
        inst::READ if p.len() == 4 => Instruction::Read {
            address: u16_at(p, 0)?,
            length: u16_at(p, 2)?,
        },
        inst::WRITE if p.len() >= 2 => Instruction::Write {
            address: u16_at(p, 0)?,
            data: &p[2..],
        },
        inst::SYNC_READ | inst::FAST_SYNC_READ if p.len() >= 5 => Instruction::SyncRead {
            fast: frame.instruction == inst::FAST_SYNC_READ,
            address: u16_at(p, 0)?,
            length: u16_at(p, 2)?,
            ids: &p[4..],
        },
        inst::SYNC_WRITE if p.len() >= 4 => {
            let length = u16_at(p, 2)?;
            let blocks = &p[4..];
            if blocks.is_empty() || blocks.len() % (length as usize + 1) != 0 {
                return Err(DecodeError::Malformed);
            }
            Instruction::SyncWrite {
                address: u16_at(p, 0)?,
                length,
                blocks,
            }
        }
        inst::BULK_READ if !p.is_empty() && p.len() % 5 == 0 => Instruction::BulkRead { items: p },
        inst::PING
        | inst::READ
        | inst::WRITE
        | inst::SYNC_READ
        | inst::FAST_SYNC_READ
        | inst::SYNC_WRITE
        | inst::BULK_READ => return Err(DecodeError::Malformed),
        inst::STATUS => return Err(DecodeError::Unexpected),
        other => Instruction::Other(other),
    })
}

#[cfg(test)]
mod tests {
    use super::super::packet::Parser2;
    use super::*;

    fn encoded(f: impl FnOnce(&mut [u8]) -> Result<usize, EncodeError>) -> ([u8; 64], usize) {
        let mut buf = [0u8; 64];
        let n = f(&mut buf).unwrap();
        (buf, n)
    }

    fn parse_one<const N: usize>(bytes: &[u8], check: impl FnOnce(Frame2<'_>)) {
        let mut p = Parser2::<N>::new();
        assert_eq!(p.feed(bytes), bytes.len());
        check(p.next_frame().unwrap().unwrap());
        assert!(p.next_frame().is_none());
        assert_eq!(p.discarded(), 0);
    }

    #[test]
    fn ping_vectors() {
        let (b, n) = encoded(|b| ping(b, 1));
        assert_eq!(
            &b[..n],
            &[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]
        );
        let (b, n) = encoded(|b| ping(b, BROADCAST_ID));
        assert_eq!(
            &b[..n],
            &[0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x03, 0x00, 0x01, 0x31, 0x42]
        );
        let reply = [
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D,
        ];
        let (b, n) = encoded(|b| status(b, 1, 0, &[0x06, 0x04, 0x26]));
        assert_eq!(&b[..n], &reply);
        parse_one::<32>(&reply, |f| {
            let s = parse_status(&f).unwrap();
            assert_eq!((s.id, s.error), (1, StatusError2(0)));
            assert_eq!(
                parse_ping(s.params).unwrap(),
                PingInfo {
                    model: 1030,
                    firmware: 38
                }
            );
        });
    }

    #[test]
    fn read_vectors() {
        let req = [
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x02, 0x84, 0x00, 0x04, 0x00, 0x1D, 0x15,
        ];
        let (b, n) = encoded(|b| read(b, 1, 132, 4));
        assert_eq!(&b[..n], &req);
        parse_one::<32>(&req, |f| {
            assert_eq!(
                parse_instruction(&f).unwrap(),
                Instruction::Read {
                    address: 132,
                    length: 4
                }
            );
        });
        let reply = [
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x08, 0x00, 0x55, 0x00, 0xA6, 0x00, 0x00, 0x00, 0x8C,
            0xC0,
        ];
        let (b, n) = encoded(|b| status(b, 1, 0, &166i32.to_le_bytes()));
        assert_eq!(&b[..n], &reply);
        parse_one::<32>(&reply, |f| {
            let s = parse_status(&f).unwrap();
            assert_eq!(s.params, &166i32.to_le_bytes());
        });
    }

    #[test]
    fn write_vectors() {
        let req = [
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x03, 0x74, 0x00, 0x00, 0x02, 0x00, 0x00,
            0xCA, 0x89,
        ];
        let (b, n) = encoded(|b| write(b, 1, 116, &512i32.to_le_bytes()));
        assert_eq!(&b[..n], &req);
        parse_one::<32>(&req, |f| {
            assert_eq!(
                parse_instruction(&f).unwrap(),
                Instruction::Write {
                    address: 116,
                    data: &[0x00, 0x02, 0x00, 0x00]
                }
            );
        });
        let reply = [
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x04, 0x00, 0x55, 0x00, 0xA1, 0x0C,
        ];
        let (b, n) = encoded(|b| status(b, 1, 0, &[]));
        assert_eq!(&b[..n], &reply);
    }

    #[test]
    fn sync_read_vectors() {
        let req = [
            0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x09, 0x00, 0x82, 0x84, 0x00, 0x04, 0x00, 0x01, 0x02,
            0xCE, 0xFA,
        ];
        let (b, n) = encoded(|b| sync_read(b, 132, 4, &[1, 2]));
        assert_eq!(&b[..n], &req);
        parse_one::<32>(&req, |f| {
            assert_eq!(
                parse_instruction(&f).unwrap(),
                Instruction::SyncRead {
                    fast: false,
                    address: 132,
                    length: 4,
                    ids: &[1, 2]
                }
            );
        });
        let reply = [
            0xFF, 0xFF, 0xFD, 0x00, 0x02, 0x08, 0x00, 0x55, 0x00, 0x1F, 0x08, 0x00, 0x00, 0xBA,
            0xBE,
        ];
        let (b, n) = encoded(|b| status(b, 2, 0, &2079i32.to_le_bytes()));
        assert_eq!(&b[..n], &reply);
        // The fast variant differs only in the instruction byte (and so the CRC).
        let (b, n) = encoded(|b| fast_sync_read(b, 132, 4, &[1, 2]));
        assert_eq!(&b[..7], &req[..7]);
        assert_eq!(b[7], inst::FAST_SYNC_READ);
        assert_eq!(&b[8..14], &req[8..14]);
        assert_eq!(n, req.len());
    }

    #[test]
    fn sync_write_vector() {
        let req = [
            0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x11, 0x00, 0x83, 0x74, 0x00, 0x04, 0x00, 0x01, 0x96,
            0x00, 0x00, 0x00, 0x02, 0xAA, 0x00, 0x00, 0x00, 0x82, 0x87,
        ];
        let a = 150i32.to_le_bytes();
        let c = 170i32.to_le_bytes();
        let (b, n) = encoded(|b| sync_write(b, 116, 4, [(1, &a[..]), (2, &c[..])]));
        assert_eq!(&b[..n], &req);
        parse_one::<32>(&req, |f| match parse_instruction(&f).unwrap() {
            Instruction::SyncWrite {
                address,
                length,
                blocks,
            } => {
                assert_eq!((address, length), (116, 4));
                assert_eq!(blocks, &req[12..22]);
            }
            other => panic!("{other:?}"),
        });
        let (mut b, _) = encoded(|_| Ok(0));
        assert_eq!(
            sync_write(&mut b, 116, 4, [(1, &a[..2])]),
            Err(EncodeError::InvalidArgument)
        );
    }

    #[test]
    fn bulk_read_vector() {
        let req = [
            0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x0D, 0x00, 0x92, 0x01, 0x90, 0x00, 0x02, 0x00, 0x02,
            0x92, 0x00, 0x01, 0x00, 0x1A, 0x05,
        ];
        let items = [
            BulkItem {
                id: 1,
                address: 144,
                length: 2,
            },
            BulkItem {
                id: 2,
                address: 146,
                length: 1,
            },
        ];
        let (b, n) = encoded(|b| bulk_read(b, &items));
        assert_eq!(&b[..n], &req);
        parse_one::<32>(&req, |f| {
            assert_eq!(
                parse_instruction(&f).unwrap(),
                Instruction::BulkRead { items: &req[8..18] }
            );
        });
    }

    #[test]
    fn fast_sync_reply_round_trip() {
        let d1 = 2048i32.to_le_bytes();
        let d2 = (-5i32).to_le_bytes();
        let (b, n) = encoded(|b| fast_sync_status(b, &[(0, 1, &d1[..]), (0x80, 2, &d2[..])]));
        // One packet: 7 prefix + INST + 2 blocks of (ERR ID 4 data CRC 2), no stuffing.
        assert_eq!(n, 8 + 2 * 8);
        assert_eq!(b[4], BROADCAST_ID);
        // The first block's CRC is the running CRC of the packet so far (here no
        // stuffing: nominal and real LEN agree).
        let crc = super::super::checksum::crc16(&b[..14]);
        assert_eq!(&b[14..16], &crc.to_le_bytes());
        parse_one::<64>(&b[..n], |f| {
            let s = parse_status(&f).unwrap();
            assert_eq!(fast_sync_count(f.params, 4), Some(2));
            let b0 = fast_sync_block(f.params, 4, 0).unwrap();
            assert_eq!((b0.error, b0.id, b0.data), (s.error, 1, &d1[..]));
            let b1 = fast_sync_block(f.params, 4, 1).unwrap();
            assert_eq!(
                (b1.error.hardware_alert(), b1.id, b1.data),
                (true, 2, &d2[..])
            );
            assert!(fast_sync_block(f.params, 4, 2).is_none());
        });
    }

    #[test]
    fn status_with_header_pattern_is_stuffed_both_ways() {
        // Present Position bytes FF FF FD 7F: stuffed on transmit, removed on receive.
        let data = [0xFF, 0xFF, 0xFD, 0x7F];
        let (b, n) = encoded(|b| status(b, 5, 0, &data));
        assert_eq!(n, 16);
        assert_eq!(&b[7..14], &[0x55, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0x7F]);
        parse_one::<32>(&b[..n], |f| {
            assert_eq!(parse_status(&f).unwrap().params, &data);
        });
    }

    #[test]
    fn decode_rejects_wrong_kinds() {
        let f = Frame2 {
            id: 1,
            instruction: inst::READ,
            params: &[0],
        };
        assert_eq!(parse_status(&f), Err(DecodeError::Unexpected));
        assert_eq!(parse_instruction(&f), Err(DecodeError::Malformed));
        let f = Frame2 {
            id: 1,
            instruction: inst::STATUS,
            params: &[],
        };
        assert_eq!(parse_status(&f), Err(DecodeError::Malformed));
        assert_eq!(parse_ping(&[1, 2]), Err(DecodeError::Malformed));
        assert_eq!(fast_sync_count(&[0; 5], 4), None);
    }
}
