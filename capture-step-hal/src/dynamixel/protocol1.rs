//! Protocol 1.0 instructions and status packets on top of [`packet`](super::packet).

use super::packet::{BROADCAST_ID, EncodeError, Frame1, MAX_ID1, Packet1Builder};

/// Instruction bytes of Protocol 1.0.
pub mod inst {
    /// PING.
    pub const PING: u8 = 0x01;
    /// READ from the control table.
    pub const READ: u8 = 0x02;
    /// WRITE to the control table.
    pub const WRITE: u8 = 0x03;
    /// REG_WRITE: write on ACTION.
    pub const REG_WRITE: u8 = 0x04;
    /// ACTION: apply registered writes.
    pub const ACTION: u8 = 0x05;
    /// RESET to factory settings.
    pub const RESET: u8 = 0x06;
    /// SYNC_WRITE: the same address of many servos.
    pub const SYNC_WRITE: u8 = 0x83;
    /// BULK_READ (MX series): a different address and length per servo.
    pub const BULK_READ: u8 = 0x92;
}

/// Bytes of a status packet around its data: header 2, ID, LEN, ERR, CHK.
pub const STATUS_OVERHEAD: usize = 6;
/// Bytes of an instruction packet around its parameters: header 2, ID, LEN, INST, CHK.
pub const INSTRUCTION_OVERHEAD: usize = 6;

/// One item of a Protocol 1.0 Bulk Read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BulkItem1 {
    /// Servo ID.
    pub id: u8,
    /// Control-table address.
    pub address: u8,
    /// Number of bytes.
    pub length: u8,
}

fn unicast(id: u8) -> Result<u8, EncodeError> {
    if id <= MAX_ID1 && id != BROADCAST_ID {
        Ok(id)
    } else {
        Err(EncodeError::InvalidArgument)
    }
}

/// PING to `id`; packet length.
pub fn ping(buf: &mut [u8], id: u8) -> Result<usize, EncodeError> {
    Packet1Builder::new(buf, id, inst::PING)?.finish()
}

/// READ of `length` bytes at `address` of servo `id`; packet length.
pub fn read(buf: &mut [u8], id: u8, address: u8, length: u8) -> Result<usize, EncodeError> {
    let mut b = Packet1Builder::new(buf, unicast(id)?, inst::READ)?;
    b.push(address)?;
    b.push(length)?;
    b.finish()
}

/// WRITE of `data` at `address` of servo `id` (or broadcast); packet length.
pub fn write(buf: &mut [u8], id: u8, address: u8, data: &[u8]) -> Result<usize, EncodeError> {
    let mut b = Packet1Builder::new(buf, id, inst::WRITE)?;
    b.push(address)?;
    b.extend(data)?;
    b.finish()
}

/// SYNC_WRITE of `length` bytes at `address`: one `(id, data)` per servo, every `data`
/// exactly `length` bytes; packet length.
pub fn sync_write<'d, I>(
    buf: &mut [u8],
    address: u8,
    length: u8,
    items: I,
) -> Result<usize, EncodeError>
where
    I: IntoIterator<Item = (u8, &'d [u8])>,
{
    let mut b = Packet1Builder::new(buf, BROADCAST_ID, inst::SYNC_WRITE)?;
    b.push(address)?;
    b.push(length)?;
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

/// BULK_READ (MX series): parameters `00`, then `[LEN, ID, ADDR]` per servo; packet
/// length. Servos answer in the order given, each with its own status packet.
pub fn bulk_read(buf: &mut [u8], items: &[BulkItem1]) -> Result<usize, EncodeError> {
    if items.is_empty() {
        return Err(EncodeError::InvalidArgument);
    }
    let mut b = Packet1Builder::new(buf, BROADCAST_ID, inst::BULK_READ)?;
    b.push(0x00)?;
    for item in items {
        b.push(item.length)?;
        b.push(unicast(item.id)?)?;
        b.push(item.address)?;
    }
    b.finish()
}

/// A status packet from `id` with error byte `error` and `params` (the device side).
pub fn status(buf: &mut [u8], id: u8, error: u8, params: &[u8]) -> Result<usize, EncodeError> {
    let mut b = Packet1Builder::new(buf, unicast(id)?, error)?;
    b.extend(params)?;
    b.finish()
}

/// The ERR byte of a Protocol 1.0 status packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct StatusError1(pub u8);

impl StatusError1 {
    /// Bit 0: input voltage out of range.
    pub const INPUT_VOLTAGE: u8 = 1 << 0;
    /// Bit 1: goal position outside the angle limits.
    pub const ANGLE_LIMIT: u8 = 1 << 1;
    /// Bit 2: overheating.
    pub const OVERHEATING: u8 = 1 << 2;
    /// Bit 3: a command out of range.
    pub const RANGE: u8 = 1 << 3;
    /// Bit 4: the instruction packet's checksum was wrong.
    pub const CHECKSUM: u8 = 1 << 4;
    /// Bit 5: overload.
    pub const OVERLOAD: u8 = 1 << 5;
    /// Bit 6: undefined instruction.
    pub const INSTRUCTION: u8 = 1 << 6;

    /// Whether every bit of `mask` is set.
    pub fn has(self, mask: u8) -> bool {
        self.0 & mask == mask
    }
}

/// A decoded Protocol 1.0 status packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Status1<'a> {
    /// The answering servo.
    pub id: u8,
    /// The ERR byte.
    pub error: StatusError1,
    /// The data.
    pub params: &'a [u8],
}

/// Reads a checked frame as a status packet (Protocol 1.0 cannot tell a status from an
/// instruction by itself; the caller knows which it expects). Status packets never come
/// from the broadcast ID and have bit 7 of ERR clear.
pub fn parse_status<'a>(frame: &Frame1<'a>) -> Result<Status1<'a>, DecodeError1> {
    if frame.id == BROADCAST_ID || frame.code & 0x80 != 0 {
        return Err(DecodeError1::Unexpected);
    }
    Ok(Status1 {
        id: frame.id,
        error: StatusError1(frame.code),
        params: frame.params,
    })
}

/// Why a checked frame is not the packet expected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DecodeError1 {
    /// Not the kind of packet expected.
    Unexpected,
    /// Parameters of inconsistent length.
    Malformed,
}

/// A decoded Protocol 1.0 instruction packet (what a servo receives).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Instruction1<'a> {
    /// PING.
    Ping,
    /// READ `length` bytes at `address`.
    Read {
        /// Control-table address.
        address: u8,
        /// Number of bytes.
        length: u8,
    },
    /// WRITE `data` at `address`.
    Write {
        /// Control-table address.
        address: u8,
        /// Bytes to write.
        data: &'a [u8],
    },
    /// SYNC_WRITE: `blocks` is `[ID, data × length]` per servo.
    SyncWrite {
        /// Control-table address.
        address: u8,
        /// Bytes per servo.
        length: u8,
        /// The raw per-servo blocks.
        blocks: &'a [u8],
    },
    /// BULK_READ: `items` is `[LEN, ID, ADDR]` per servo.
    BulkRead {
        /// The raw per-servo items.
        items: &'a [u8],
    },
    /// An instruction this crate does not decode.
    Other(u8),
}

/// Decodes a checked frame as an instruction packet.
pub fn parse_instruction<'a>(frame: &Frame1<'a>) -> Result<Instruction1<'a>, DecodeError1> {
    let p = frame.params;
    Ok(match (frame.code, p) {
        (inst::PING, []) => Instruction1::Ping,
        (inst::READ, &[address, length]) => Instruction1::Read { address, length },
        (inst::WRITE, [address, data @ ..]) if !data.is_empty() => Instruction1::Write {
            address: *address,
            data,
        },
        (inst::SYNC_WRITE, [address, length, blocks @ ..])
            if !blocks.is_empty() && blocks.len() % (*length as usize + 1) == 0 =>
        {
            Instruction1::SyncWrite {
                address: *address,
                length: *length,
                blocks,
            }
        }
        (inst::BULK_READ, [0x00, items @ ..]) if !items.is_empty() && items.len() % 3 == 0 => {
            Instruction1::BulkRead { items }
        }
        (inst::PING | inst::READ | inst::WRITE | inst::SYNC_WRITE | inst::BULK_READ, _) => {
            return Err(DecodeError1::Malformed);
        }
        (other, _) => Instruction1::Other(other),
    })
}

#[cfg(test)]
mod tests {
    use super::super::packet::Parser1;
    use super::*;

    fn encoded(f: impl FnOnce(&mut [u8]) -> Result<usize, EncodeError>) -> ([u8; 64], usize) {
        let mut buf = [0u8; 64];
        let n = f(&mut buf).unwrap();
        (buf, n)
    }

    fn parse_one(bytes: &[u8], check: impl FnOnce(Frame1<'_>)) {
        let mut p = Parser1::<64>::new();
        assert_eq!(p.feed(bytes), bytes.len());
        check(p.next_frame().unwrap().unwrap());
        assert!(p.next_frame().is_none());
    }

    #[test]
    fn ping_vectors() {
        let (b, n) = encoded(|b| ping(b, 1));
        assert_eq!(&b[..n], &[0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB]);
        parse_one(&b[..n], |f| {
            assert_eq!(parse_instruction(&f).unwrap(), Instruction1::Ping)
        });
        let reply = [0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC];
        let (b, n) = encoded(|b| status(b, 1, 0, &[]));
        assert_eq!(&b[..n], &reply);
        parse_one(&reply, |f| {
            let s = parse_status(&f).unwrap();
            assert_eq!((s.id, s.error, s.params), (1, StatusError1(0), &[][..]));
        });
    }

    #[test]
    fn read_vectors() {
        let req = [0xFF, 0xFF, 0x01, 0x04, 0x02, 0x2B, 0x01, 0xCC];
        let (b, n) = encoded(|b| read(b, 1, 0x2B, 1));
        assert_eq!(&b[..n], &req);
        parse_one(&req, |f| {
            assert_eq!(
                parse_instruction(&f).unwrap(),
                Instruction1::Read {
                    address: 0x2B,
                    length: 1
                }
            )
        });
        let reply = [0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB];
        let (b, n) = encoded(|b| status(b, 1, 0, &[0x20]));
        assert_eq!(&b[..n], &reply);
        parse_one(&reply, |f| {
            assert_eq!(parse_status(&f).unwrap().params, &[0x20]);
        });
    }

    #[test]
    fn sync_write_vector() {
        let req = [
            0xFF, 0xFF, 0xFE, 0x0E, 0x83, 0x1E, 0x04, 0x00, 0x10, 0x00, 0x50, 0x01, 0x01, 0x20,
            0x02, 0x60, 0x03, 0x67,
        ];
        let a = [0x10, 0x00, 0x50, 0x01];
        let c = [0x20, 0x02, 0x60, 0x03];
        let (b, n) = encoded(|b| sync_write(b, 0x1E, 4, [(0, &a[..]), (1, &c[..])]));
        assert_eq!(&b[..n], &req);
        parse_one(&req, |f| {
            assert_eq!(
                parse_instruction(&f).unwrap(),
                Instruction1::SyncWrite {
                    address: 0x1E,
                    length: 4,
                    blocks: &req[7..17]
                }
            )
        });
    }

    #[test]
    fn bulk_read_layout() {
        let items = [
            BulkItem1 {
                id: 1,
                address: 36,
                length: 2,
            },
            BulkItem1 {
                id: 2,
                address: 36,
                length: 2,
            },
        ];
        let (b, n) = encoded(|b| bulk_read(b, &items));
        // FF FF FE LEN 92 00 [2 1 36] [2 2 36] CHK, LEN = 7 params + 2.
        assert_eq!(
            &b[..n - 1],
            &[0xFF, 0xFF, 0xFE, 9, 0x92, 0, 2, 1, 36, 2, 2, 36]
        );
        assert_eq!(b[n - 1], super::super::checksum::checksum1(&b[2..n - 1]));
        parse_one(&b[..n], |f| {
            assert_eq!(
                parse_instruction(&f).unwrap(),
                Instruction1::BulkRead {
                    items: &[2, 1, 36, 2, 2, 36]
                }
            )
        });
    }

    #[test]
    fn status_error_bits_and_bad_arguments() {
        let e = StatusError1(0x24);
        assert!(e.has(StatusError1::OVERLOAD) && e.has(StatusError1::OVERHEATING));
        assert!(!e.has(StatusError1::CHECKSUM));
        let (mut b, _) = encoded(|_| Ok(0));
        assert_eq!(read(&mut b, 0xFE, 0, 1), Err(EncodeError::InvalidArgument));
        assert_eq!(bulk_read(&mut b, &[]), Err(EncodeError::InvalidArgument));
        let f = Frame1 {
            id: 0xFE,
            code: 0,
            params: &[],
        };
        assert_eq!(parse_status(&f), Err(DecodeError1::Unexpected));
    }
}
