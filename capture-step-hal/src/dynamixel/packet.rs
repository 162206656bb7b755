//! Framing of both protocols: building a packet into a caller-provided buffer, and an
//! incremental parser that finds packets in any byte stream.
//!
//! Protocol 2.0: `FF FF FD 00 | ID | LEN_L LEN_H | INST | params… | CRC_L CRC_H`, with
//! [byte stuffing](super::stuffing) from INST to the last parameter.
//! Protocol 1.0: `FF FF | ID | LEN | INST/ERR | params… | CHK`.
//!
//! The parsers keep the raw bytes of at most one packet plus whatever has been fed after
//! it. When a frame fails its check they drop a single byte and search again, so a
//! packet that starts inside a truncated one (a header inside the payload) is still
//! found.

use super::checksum::{checksum1, crc16};
use super::stuffing::{Stuffer, is_validly_stuffed, unstuff_in_place};

/// The Protocol 2.0 header, including the reserved byte.
pub const HEADER2: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// The Protocol 1.0 header.
pub const HEADER1: [u8; 2] = [0xFF, 0xFF];
/// The broadcast ID of both protocols.
pub const BROADCAST_ID: u8 = 0xFE;
/// The highest unicast ID of Protocol 2.0.
pub const MAX_ID2: u8 = 252;
/// The highest unicast ID of Protocol 1.0.
pub const MAX_ID1: u8 = 253;
/// Bytes of a Protocol 2.0 packet before INST (header, ID, LEN).
pub const PREFIX2: usize = 7;
/// Bytes of a Protocol 1.0 packet before INST/ERR (header, ID, LEN).
pub const PREFIX1: usize = 4;

/// Why a packet could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum EncodeError {
    /// The caller's buffer is too short for the packet.
    BufferTooSmall,
    /// The packet is longer than its length field can say.
    TooLong,
    /// An argument is out of range (an ID above the protocol's maximum, a data block of
    /// the wrong length, an empty servo list).
    InvalidArgument,
}

/// Why bytes that looked like a packet were rejected by a parser.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FrameError {
    /// The CRC (Protocol 2.0) or checksum (Protocol 1.0) does not match.
    Checksum,
    /// A header followed by an impossible length, or (Protocol 2.0) a body holding an
    /// unstuffed header.
    Malformed,
}

/// Writes one Protocol 2.0 packet into a buffer, stuffing as it goes.
#[derive(Debug)]
pub struct Packet2Builder<'a> {
    buf: &'a mut [u8],
    pos: usize,
    stuffer: Stuffer,
}

impl<'a> Packet2Builder<'a> {
    /// Starts a packet to `id` with instruction byte `instruction` (0x55 for a status).
    pub fn new(buf: &'a mut [u8], id: u8, instruction: u8) -> Result<Self, EncodeError> {
        if id > MAX_ID2 && id != BROADCAST_ID {
            return Err(EncodeError::InvalidArgument);
        }
        let prefix = buf.get_mut(..PREFIX2).ok_or(EncodeError::BufferTooSmall)?;
        prefix[..4].copy_from_slice(&HEADER2);
        prefix[4] = id;
        prefix[5] = 0;
        prefix[6] = 0;
        let mut builder = Self {
            buf,
            pos: PREFIX2,
            stuffer: Stuffer::new(),
        };
        builder.push(instruction)?;
        Ok(builder)
    }

    fn raw(&mut self, byte: u8) -> Result<(), EncodeError> {
        *self
            .buf
            .get_mut(self.pos)
            .ok_or(EncodeError::BufferTooSmall)? = byte;
        self.pos += 1;
        Ok(())
    }

    /// Appends one parameter byte (and an extra `FD` where stuffing needs one).
    pub fn push(&mut self, byte: u8) -> Result<(), EncodeError> {
        self.raw(byte)?;
        if self.stuffer.push(byte) {
            self.raw(0xFD)?;
        }
        Ok(())
    }

    /// Appends parameter bytes.
    pub fn extend(&mut self, bytes: &[u8]) -> Result<(), EncodeError> {
        bytes.iter().try_for_each(|&b| self.push(b))
    }

    /// Appends a little-endian u16.
    pub fn push_u16(&mut self, value: u16) -> Result<(), EncodeError> {
        self.extend(&value.to_le_bytes())
    }

    /// Writes a provisional LEN field now, for [`Self::push_running_crc`] to cover;
    /// [`Self::finish`] overwrites it with the real one.
    pub fn preset_len(&mut self, len: u16) {
        self.buf[5..7].copy_from_slice(&len.to_le_bytes());
    }

    /// Appends the CRC of everything written so far, as a servo answering a Fast Sync
    /// Read does at the end of its block (after [`Self::preset_len`]).
    pub fn push_running_crc(&mut self) -> Result<(), EncodeError> {
        let crc = crc16(&self.buf[..self.pos]);
        self.push_u16(crc)
    }

    /// The LEN field the packet would have if finished now.
    pub fn body_len(&self) -> Result<u16, EncodeError> {
        u16::try_from(self.pos - PREFIX2 + 2).map_err(|_| EncodeError::TooLong)
    }

    /// Writes LEN and the CRC; the length of the whole packet in bytes.
    pub fn finish(self) -> Result<usize, EncodeError> {
        let len = self.pos - PREFIX2 + 2;
        let len = u16::try_from(len).map_err(|_| EncodeError::TooLong)?;
        self.buf[5..7].copy_from_slice(&len.to_le_bytes());
        let crc = crc16(&self.buf[..self.pos]);
        let end = self.pos + 2;
        self.buf
            .get_mut(self.pos..end)
            .ok_or(EncodeError::BufferTooSmall)?
            .copy_from_slice(&crc.to_le_bytes());
        Ok(end)
    }
}

/// Writes one Protocol 1.0 packet into a buffer.
#[derive(Debug)]
pub struct Packet1Builder<'a> {
    buf: &'a mut [u8],
    pos: usize,
}

impl<'a> Packet1Builder<'a> {
    /// Starts a packet to `id` whose byte after LEN is `code` (INST, or ERR in a status).
    pub fn new(buf: &'a mut [u8], id: u8, code: u8) -> Result<Self, EncodeError> {
        if id > MAX_ID1 && id != BROADCAST_ID {
            return Err(EncodeError::InvalidArgument);
        }
        let prefix = buf.get_mut(..=PREFIX1).ok_or(EncodeError::BufferTooSmall)?;
        prefix[..2].copy_from_slice(&HEADER1);
        prefix[2] = id;
        prefix[3] = 0;
        prefix[4] = code;
        Ok(Self {
            buf,
            pos: PREFIX1 + 1,
        })
    }

    /// Appends one parameter byte.
    pub fn push(&mut self, byte: u8) -> Result<(), EncodeError> {
        *self
            .buf
            .get_mut(self.pos)
            .ok_or(EncodeError::BufferTooSmall)? = byte;
        self.pos += 1;
        Ok(())
    }

    /// Appends parameter bytes.
    pub fn extend(&mut self, bytes: &[u8]) -> Result<(), EncodeError> {
        bytes.iter().try_for_each(|&b| self.push(b))
    }

    /// Writes LEN and the checksum; the length of the whole packet in bytes.
    pub fn finish(self) -> Result<usize, EncodeError> {
        let len = self.pos - PREFIX1 + 1;
        self.buf[3] = u8::try_from(len).map_err(|_| EncodeError::TooLong)?;
        let chk = checksum1(&self.buf[2..self.pos]);
        *self
            .buf
            .get_mut(self.pos)
            .ok_or(EncodeError::BufferTooSmall)? = chk;
        Ok(self.pos + 1)
    }
}

/// One checked and de-stuffed Protocol 2.0 packet, borrowed from its parser.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame2<'a> {
    /// The ID field.
    pub id: u8,
    /// The instruction byte (0x55 for a status packet).
    pub instruction: u8,
    /// The parameters after the instruction byte, de-stuffed (in a status packet the
    /// first one is the ERR byte).
    pub params: &'a [u8],
}

/// One checked Protocol 1.0 packet, borrowed from its parser.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame1<'a> {
    /// The ID field.
    pub id: u8,
    /// The byte after LEN: the instruction of an instruction packet, the ERR byte of a
    /// status packet.
    pub code: u8,
    /// The parameters.
    pub params: &'a [u8],
}

/// What a parser does with its buffered bytes; the protocol-specific part.
trait Framing {
    /// Whether `bytes` (at least one) can be the start of a header.
    fn header_prefix(bytes: &[u8]) -> bool;
    /// Given at least the prefix, the total frame length or a malformed-frame error.
    fn total_len(prefix: &[u8], capacity: usize) -> Result<usize, FrameError>;
    /// Bytes needed before `total_len` can be called.
    const PREFIX: usize;
}

struct P2;
struct P1;

impl Framing for P2 {
    const PREFIX: usize = PREFIX2;
    fn header_prefix(bytes: &[u8]) -> bool {
        let n = bytes.len().min(5);
        bytes[..n.min(4)] == HEADER2[..n.min(4)]
            && (n < 5 || bytes[4] <= MAX_ID2 || bytes[4] == BROADCAST_ID)
    }
    fn total_len(prefix: &[u8], capacity: usize) -> Result<usize, FrameError> {
        let len = u16::from_le_bytes([prefix[5], prefix[6]]) as usize;
        let total = PREFIX2 + len;
        if len < 3 || total > capacity {
            Err(FrameError::Malformed)
        } else {
            Ok(total)
        }
    }
}

impl Framing for P1 {
    const PREFIX: usize = PREFIX1;
    fn header_prefix(bytes: &[u8]) -> bool {
        let n = bytes.len().min(3);
        bytes[..n.min(2)] == HEADER1[..n.min(2)] && (n < 3 || bytes[2] != 0xFF)
    }
    fn total_len(prefix: &[u8], capacity: usize) -> Result<usize, FrameError> {
        let len = prefix[3] as usize;
        let total = PREFIX1 + len;
        if len < 2 || total > capacity {
            Err(FrameError::Malformed)
        } else {
            Ok(total)
        }
    }
}

/// The protocol-independent buffer of a parser.
#[derive(Debug, Clone)]
struct RawBuffer<const N: usize> {
    buf: [u8; N],
    len: usize,
    /// Bytes of the last returned frame, dropped at the next call.
    consumed: usize,
    /// Garbage bytes dropped while searching for a header, since creation.
    discarded: u32,
}

impl<const N: usize> RawBuffer<N> {
    const fn new() -> Self {
        Self {
            buf: [0; N],
            len: 0,
            consumed: 0,
            discarded: 0,
        }
    }

    fn drop_front(&mut self, n: usize) {
        let n = n.min(self.len);
        if n == 0 {
            // Nothing to drop: no move (this runs for every byte fed and every poll).
            return;
        }
        self.buf.copy_within(n..self.len, 0);
        self.len -= n;
    }

    fn settle(&mut self) {
        let n = self.consumed;
        self.consumed = 0;
        self.drop_front(n);
    }

    fn feed(&mut self, data: &[u8]) -> usize {
        self.settle();
        let n = data.len().min(N - self.len);
        self.buf[self.len..self.len + n].copy_from_slice(&data[..n]);
        self.len += n;
        n
    }

    /// Finds the next complete frame: `Ok(total length)` once its bytes are all in,
    /// `Err` for a rejected one (one byte dropped), `None` when more bytes are needed.
    fn next<F: Framing>(
        &mut self,
        check: impl Fn(&[u8]) -> Result<(), FrameError>,
    ) -> Option<Result<usize, FrameError>> {
        self.settle();
        let start = (0..self.len)
            .find(|&i| F::header_prefix(&self.buf[i..self.len]))
            .unwrap_or(self.len);
        self.discarded = self.discarded.saturating_add(start as u32);
        self.drop_front(start);
        if self.len < F::PREFIX {
            return None;
        }
        let total = match F::total_len(&self.buf[..F::PREFIX], N) {
            Ok(total) => total,
            Err(e) => {
                self.drop_front(1);
                return Some(Err(e));
            }
        };
        if self.len < total {
            return None;
        }
        if let Err(e) = check(&self.buf[..total]) {
            self.drop_front(1);
            return Some(Err(e));
        }
        self.consumed = total;
        Some(Ok(total))
    }
}

/// Incremental Protocol 2.0 parser holding at most `N` raw bytes (the longest packet
/// it accepts).
#[derive(Debug, Clone)]
pub struct Parser2<const N: usize> {
    raw: RawBuffer<N>,
}

impl<const N: usize> Default for Parser2<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Parser2<N> {
    /// An empty parser.
    pub const fn new() -> Self {
        Self {
            raw: RawBuffer::new(),
        }
    }

    /// Forgets every buffered byte.
    pub fn reset(&mut self) {
        self.raw.len = 0;
        self.raw.consumed = 0;
    }

    /// Appends bytes; how many fit (call [`Self::next_frame`] until `None`, then feed the
    /// rest).
    pub fn feed(&mut self, data: &[u8]) -> usize {
        self.raw.feed(data)
    }

    /// Bytes buffered and not yet returned as a frame.
    pub fn buffered(&self) -> usize {
        self.raw.len - self.raw.consumed
    }

    /// Garbage bytes skipped while searching for a header, since creation.
    pub fn discarded(&self) -> u32 {
        self.raw.discarded
    }

    /// The next packet in the buffered bytes, a rejected one, or `None` until more bytes
    /// arrive. A returned frame's bytes are dropped at the next call.
    pub fn next_frame(&mut self) -> Option<Result<Frame2<'_>, FrameError>> {
        let total = match self.raw.next::<P2>(|frame| {
            let (body, crc) = frame.split_at(frame.len() - 2);
            if crc16(body) != u16::from_le_bytes([crc[0], crc[1]]) {
                Err(FrameError::Checksum)
            } else if !is_validly_stuffed(&body[PREFIX2..]) {
                // A header inside the body: this frame began in a truncated packet and
                // ran into the next one, and its CRC matched by chance.
                Err(FrameError::Malformed)
            } else {
                Ok(())
            }
        })? {
            Ok(total) => total,
            Err(e) => return Some(Err(e)),
        };
        let buf = &mut self.raw.buf;
        let id = buf[4];
        let body = unstuff_in_place(&mut buf[PREFIX2..total - 2]);
        Some(Ok(Frame2 {
            id,
            instruction: buf[PREFIX2],
            params: &buf[PREFIX2 + 1..PREFIX2 + body],
        }))
    }
}

/// Incremental Protocol 1.0 parser holding at most `N` raw bytes.
#[derive(Debug, Clone)]
pub struct Parser1<const N: usize> {
    raw: RawBuffer<N>,
}

impl<const N: usize> Default for Parser1<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Parser1<N> {
    /// An empty parser.
    pub const fn new() -> Self {
        Self {
            raw: RawBuffer::new(),
        }
    }

    /// Forgets every buffered byte.
    pub fn reset(&mut self) {
        self.raw.len = 0;
        self.raw.consumed = 0;
    }

    /// Appends bytes; how many fit (call [`Self::next_frame`] until `None`, then feed the
    /// rest).
    pub fn feed(&mut self, data: &[u8]) -> usize {
        self.raw.feed(data)
    }

    /// Bytes buffered and not yet returned as a frame.
    pub fn buffered(&self) -> usize {
        self.raw.len - self.raw.consumed
    }

    /// Garbage bytes skipped while searching for a header, since creation.
    pub fn discarded(&self) -> u32 {
        self.raw.discarded
    }

    /// The next packet in the buffered bytes, a rejected one, or `None` until more bytes
    /// arrive. A returned frame's bytes are dropped at the next call.
    pub fn next_frame(&mut self) -> Option<Result<Frame1<'_>, FrameError>> {
        let total = match self.raw.next::<P1>(|frame| {
            let (body, chk) = frame.split_at(frame.len() - 1);
            if checksum1(&body[2..]) == chk[0] {
                Ok(())
            } else {
                Err(FrameError::Checksum)
            }
        })? {
            Ok(total) => total,
            Err(e) => return Some(Err(e)),
        };
        let buf = &self.raw.buf;
        Some(Ok(Frame1 {
            id: buf[2],
            code: buf[PREFIX1],
            params: &buf[PREFIX1 + 1..total - 1],
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PING_STATUS: [u8; 14] = [
        0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D,
    ];

    fn frames2(stream: &[u8], out: &mut [(u8, u8, [u8; 16], usize)]) -> (usize, usize) {
        let mut parser = Parser2::<64>::new();
        let (mut n, mut errors) = (0, 0);
        let mut rest = stream;
        loop {
            let fed = parser.feed(rest);
            rest = &rest[fed..];
            while let Some(r) = parser.next_frame() {
                match r {
                    Ok(f) => {
                        let mut p = [0u8; 16];
                        p[..f.params.len()].copy_from_slice(f.params);
                        out[n] = (f.id, f.instruction, p, f.params.len());
                        n += 1;
                    }
                    Err(_) => errors += 1,
                }
            }
            if rest.is_empty() {
                return (n, errors);
            }
        }
    }

    #[test]
    fn stuffed_status_round_trip() {
        // A status whose parameters contain the header pattern: stuffed on the wire,
        // LEN counts the stuffed byte, the parser gives back the original parameters.
        let params = [0x00, 0xFF, 0xFF, 0xFD, 0x7F];
        let mut buf = [0u8; 32];
        let mut b = Packet2Builder::new(&mut buf, 3, 0x55).unwrap();
        b.extend(&params).unwrap();
        let n = b.finish().unwrap();
        assert_eq!(n, 7 + 1 + params.len() + 1 + 2);
        assert_eq!(&buf[7..14], &[0x55, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0x7F]);
        assert_eq!(u16::from_le_bytes([buf[5], buf[6]]) as usize, 1 + 6 + 2);
        let mut out = [(0, 0, [0; 16], 0); 2];
        assert_eq!(frames2(&buf[..n], &mut out), (1, 0));
        assert_eq!((out[0].0, out[0].1), (3, 0x55));
        assert_eq!(&out[0].2[..out[0].3], &params);
    }

    #[test]
    fn receive_unstuffs_a_hand_stuffed_packet() {
        // Built by hand: WRITE to ID 1 at 0x0000 of FF FF FD, stuffed, CRC over the
        // stuffed bytes.
        let mut pkt = [
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x03, 0x00, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0,
            0,
        ];
        let crc = crc16(&pkt[..14]);
        pkt[14..].copy_from_slice(&crc.to_le_bytes());
        let mut out = [(0, 0, [0; 16], 0); 2];
        assert_eq!(frames2(&pkt, &mut out), (1, 0));
        assert_eq!(&out[0].2[..out[0].3], &[0x00, 0x00, 0xFF, 0xFF, 0xFD]);
    }

    #[test]
    fn garbage_and_truncation_resynchronise() {
        let mut stream = [0u8; 64];
        let mut n = 0;
        for part in [
            &[0x12, 0xFF, 0x00, 0xFF, 0xFF][..],
            &PING_STATUS[..9],               // truncated status
            &PING_STATUS[..],                // a full one starting inside the truncated one
            &[0xFF, 0xFF, 0xFD, 0x00, 0xFF], // header with an invalid ID
            &PING_STATUS[..],
        ] {
            stream[n..n + part.len()].copy_from_slice(part);
            n += part.len();
        }
        let mut out = [(0, 0, [0; 16], 0); 4];
        let (frames, errors) = frames2(&stream[..n], &mut out);
        assert_eq!(frames, 2);
        assert!(errors >= 1);
        for f in &out[..2] {
            assert_eq!(&f.2[..f.3], &[0x00, 0x06, 0x04, 0x26]);
        }
    }

    #[test]
    fn corrupted_crc_is_reported_and_skipped() {
        let mut bad = PING_STATUS;
        bad[9] ^= 0x10;
        let mut stream = [0u8; 28];
        stream[..14].copy_from_slice(&bad);
        stream[14..].copy_from_slice(&PING_STATUS);
        let mut out = [(0, 0, [0; 16], 0); 2];
        assert_eq!(frames2(&stream, &mut out), (1, 1));
    }

    #[test]
    fn too_long_and_too_short_lengths_are_malformed() {
        let mut p = Parser2::<32>::new();
        p.feed(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0xFF, 0x00]);
        assert_eq!(p.next_frame(), Some(Err(FrameError::Malformed)));
        p.reset();
        p.feed(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x02, 0x00]);
        assert_eq!(p.next_frame(), Some(Err(FrameError::Malformed)));
        let mut p1 = Parser1::<32>::new();
        p1.feed(&[0xFF, 0xFF, 0x01, 0x01, 0x00]);
        assert_eq!(p1.next_frame(), Some(Err(FrameError::Malformed)));
    }

    #[test]
    fn header_inside_a_body_is_malformed_even_with_a_matching_crc() {
        // A frame whose body holds an unstuffed FF FF FD 00, with a correct CRC: only a
        // truncated packet running into the next one produces it.
        let mut pkt = [
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x55, 0x00, 0xFF, 0xFF, 0xFD, 0x00, 0, 0, 0,
            0,
        ];
        pkt[5] = 10;
        let crc = crc16(&pkt[..15]);
        pkt[15..].copy_from_slice(&crc.to_le_bytes());
        let mut p = Parser2::<32>::new();
        p.feed(&pkt);
        assert_eq!(p.next_frame(), Some(Err(FrameError::Malformed)));
    }

    #[test]
    fn byte_at_a_time_feeding() {
        let mut p = Parser2::<32>::new();
        let mut found = 0;
        for &b in PING_STATUS.iter().chain(PING_STATUS.iter()) {
            assert_eq!(p.feed(&[b]), 1);
            while let Some(r) = p.next_frame() {
                assert_eq!(r.unwrap().id, 1);
                found += 1;
            }
        }
        assert_eq!(found, 2);
    }

    #[test]
    fn protocol1_resync_on_triple_ff_and_garbage() {
        let stream = [
            0x00, 0xFF, 0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC, 0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20,
            0xDB,
        ];
        let mut p = Parser1::<32>::new();
        p.feed(&stream);
        let f = p.next_frame().unwrap().unwrap();
        assert_eq!((f.id, f.code, f.params), (1, 0, &[][..]));
        let f = p.next_frame().unwrap().unwrap();
        assert_eq!((f.id, f.code, f.params), (1, 0, &[0x20][..]));
        assert_eq!(p.next_frame(), None);
        assert_eq!(p.discarded(), 2);
    }

    #[test]
    fn builders_reject_bad_ids_and_short_buffers() {
        let mut buf = [0u8; 9];
        assert_eq!(
            Packet2Builder::new(&mut buf, 0xFD, 1).err(),
            Some(EncodeError::InvalidArgument)
        );
        let b = Packet2Builder::new(&mut buf, 1, 1).unwrap();
        assert_eq!(b.finish(), Err(EncodeError::BufferTooSmall));
        assert_eq!(
            Packet1Builder::new(&mut buf, 0xFF, 1).err(),
            Some(EncodeError::InvalidArgument)
        );
    }
}
