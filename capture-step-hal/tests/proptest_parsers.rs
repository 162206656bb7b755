//! Property tests of both parsers and of encode → parse round trips.
//!
//! Short run (CI): 2,000 cases per property. Long run: set `PROPTEST_CASES`, e.g.
//! `PROPTEST_CASES=1000000 cargo test -p capture-step-hal --test proptest_parsers`.

use capture_step_hal::dynamixel::checksum::{checksum1, crc16};
use capture_step_hal::dynamixel::packet::{Packet1Builder, Packet2Builder, Parser1, Parser2};
use capture_step_hal::dynamixel::stuffing::{stuff, stuffed_len, unstuff_in_place};
use capture_step_hal::dynamixel::{protocol1 as p1, protocol2 as p2};
use proptest::prelude::*;

fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2_000);
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Bytes biased towards the ones that matter to framing and stuffing.
fn wire_byte() -> impl Strategy<Value = u8> {
    prop_oneof![
        3 => Just(0xFFu8),
        2 => Just(0xFDu8),
        1 => Just(0x00u8),
        1 => Just(0x55u8),
        4 => any::<u8>(),
    ]
}

/// Bytes that cannot start a header (garbage that must be skipped, never a frame).
fn garbage_byte() -> impl Strategy<Value = u8> {
    (0u8..0xFF).prop_map(|b| b)
}

const CAP: usize = 256;

/// Feeds `stream` in chunks of the given sizes to a Protocol 2.0 parser; every frame.
fn frames2(stream: &[u8], chunks: &[usize]) -> (Vec<(u8, u8, Vec<u8>)>, usize) {
    let mut p = Parser2::<CAP>::new();
    let mut out = Vec::new();
    let mut errors = 0;
    let mut rest = stream;
    let mut k = 0;
    while !rest.is_empty() {
        let size = chunks
            .get(k % chunks.len().max(1))
            .copied()
            .unwrap_or(1)
            .max(1);
        k += 1;
        let fed = p.feed(&rest[..size.min(rest.len())]);
        rest = &rest[fed..];
        while let Some(r) = p.next_frame() {
            match r {
                Ok(f) => out.push((f.id, f.instruction, f.params.to_vec())),
                Err(_) => errors += 1,
            }
        }
        assert!(p.buffered() <= CAP);
    }
    (out, errors)
}

fn frames1(stream: &[u8], chunks: &[usize]) -> (Vec<(u8, u8, Vec<u8>)>, usize) {
    let mut p = Parser1::<CAP>::new();
    let mut out = Vec::new();
    let mut errors = 0;
    let mut rest = stream;
    let mut k = 0;
    while !rest.is_empty() {
        let size = chunks
            .get(k % chunks.len().max(1))
            .copied()
            .unwrap_or(1)
            .max(1);
        k += 1;
        let fed = p.feed(&rest[..size.min(rest.len())]);
        rest = &rest[fed..];
        while let Some(r) = p.next_frame() {
            match r {
                Ok(f) => out.push((f.id, f.code, f.params.to_vec())),
                Err(_) => errors += 1,
            }
        }
        assert!(p.buffered() <= CAP);
    }
    (out, errors)
}

fn encode2(id: u8, inst: u8, params: &[u8]) -> Vec<u8> {
    let mut buf = vec![0u8; 2 * params.len() + 16];
    let mut b = Packet2Builder::new(&mut buf, id, inst).unwrap();
    b.extend(params).unwrap();
    let n = b.finish().unwrap();
    buf.truncate(n);
    buf
}

fn encode1(id: u8, code: u8, params: &[u8]) -> Vec<u8> {
    let mut buf = vec![0u8; params.len() + 8];
    let mut b = Packet1Builder::new(&mut buf, id, code).unwrap();
    b.extend(params).unwrap();
    let n = b.finish().unwrap();
    buf.truncate(n);
    buf
}

fn id2() -> impl Strategy<Value = u8> {
    prop_oneof![0u8..=252, Just(0xFEu8)]
}

fn id1() -> impl Strategy<Value = u8> {
    0u8..=0xFE
}

proptest! {
    #![proptest_config(config())]

    /// Any byte stream, fed in any chunks: no panic, a bounded buffer, and every frame
    /// the Protocol 2.0 parser returns is one the encoder produces byte for byte (so
    /// its CRC and length are right and its de-stuffing is exact).
    #[test]
    fn parser2_on_arbitrary_streams(
        stream in prop::collection::vec(wire_byte(), 0..1024),
        chunks in prop::collection::vec(1usize..64, 1..8),
    ) {
        let (frames, _) = frames2(&stream, &chunks);
        for (id, inst, params) in frames {
            let bytes = encode2(id, inst, &params);
            let (again, errors) = frames2(&bytes, &[bytes.len()]);
            prop_assert_eq!(errors, 0);
            prop_assert_eq!(again, vec![(id, inst, params)]);
        }
    }

    /// The same for Protocol 1.0.
    #[test]
    fn parser1_on_arbitrary_streams(
        stream in prop::collection::vec(wire_byte(), 0..1024),
        chunks in prop::collection::vec(1usize..64, 1..8),
    ) {
        let (frames, _) = frames1(&stream, &chunks);
        for (id, code, params) in frames {
            let bytes = encode1(id, code, &params);
            prop_assert_eq!(checksum1(&bytes[2..bytes.len() - 1]), bytes[bytes.len() - 1]);
            let (again, errors) = frames1(&bytes, &[bytes.len()]);
            prop_assert_eq!(errors, 0);
            prop_assert_eq!(again, vec![(id, code, params)]);
        }
    }

    /// Encode → garbage before, between and after, truncated copies in front → parse,
    /// in any chunks: exactly the packets sent come out, in order.
    #[test]
    fn round_trip2_through_garbage_and_truncation(
        packets in prop::collection::vec((id2(), any::<u8>(), prop::collection::vec(wire_byte(), 0..48)), 1..5),
        garbage in prop::collection::vec(prop::collection::vec(garbage_byte(), 0..16), 5),
        cut in prop::collection::vec(0usize..64, 5),
        chunks in prop::collection::vec(1usize..64, 1..8),
    ) {
        let mut stream = Vec::new();
        for (i, (id, inst, params)) in packets.iter().enumerate() {
            let bytes = encode2(*id, *inst, params);
            stream.extend_from_slice(&garbage[i]);
            // A truncated copy (a header whose packet never ends) before the real one.
            // Cut at least 7 bytes short so that the real header falls inside the
            // false frame's stuffed body, where the parser spots it: a cut within the
            // last 6 bytes leaves the protocol's 2^-16 chance of a CRC collision.
            let c = cut[i] % (bytes.len() - 6);
            stream.extend_from_slice(&bytes[..c]);
            stream.extend_from_slice(&bytes);
        }
        stream.extend_from_slice(&garbage[4]);
        let (frames, _) = frames2(&stream, &chunks);
        let want: Vec<_> = packets.iter().map(|(i, n, p)| (*i, *n, p.clone())).collect();
        prop_assert_eq!(frames, want);
    }

    /// The same for Protocol 1.0.
    #[test]
    fn round_trip1_through_garbage_and_truncation(
        packets in prop::collection::vec((id1(), any::<u8>(), prop::collection::vec(wire_byte(), 0..48)), 1..5),
        garbage in prop::collection::vec(prop::collection::vec(garbage_byte(), 0..16), 5),
        cut in prop::collection::vec(0usize..64, 5),
        chunks in prop::collection::vec(1usize..64, 1..8),
    ) {
        let mut stream = Vec::new();
        for (i, (id, code, params)) in packets.iter().enumerate() {
            let bytes = encode1(*id, *code, params);
            stream.extend_from_slice(&garbage[i]);
            let c = cut[i] % bytes.len();
            // Protocol 1.0 has no stuffing: a truncated copy can be mistaken for a frame
            // only if its checksum happens to match; only cut inside the header there.
            stream.extend_from_slice(&bytes[..c.min(3)]);
            stream.extend_from_slice(&bytes);
        }
        stream.extend_from_slice(&garbage[4]);
        let (frames, _) = frames1(&stream, &chunks);
        let want: Vec<_> = packets.iter().map(|(i, n, p)| (*i, *n, p.clone())).collect();
        prop_assert_eq!(frames, want);
    }

    /// Stuffing: lengths agree, removal restores the input, and no header pattern
    /// survives unstuffed in the output.
    #[test]
    fn stuffing_round_trip(data in prop::collection::vec(wire_byte(), 0..256)) {
        let mut out = vec![0u8; 2 * data.len()];
        let n = stuff(&data, &mut out).unwrap();
        prop_assert_eq!(n, stuffed_len(&data));
        for w in out[..n].windows(4) {
            if w[..3] == [0xFF, 0xFF, 0xFD] {
                prop_assert_eq!(w[3], 0xFD);
            }
        }
        let m = unstuff_in_place(&mut out[..n]);
        prop_assert_eq!(&out[..m], &data[..]);
    }

    /// Instruction encoders → parser → instruction decoders give back the arguments;
    /// the CRC of every encoded packet checks.
    #[test]
    fn instruction_round_trips2(
        address in any::<u16>(),
        ids in prop::collection::vec(0u8..=252, 1..20),
        data in prop::collection::vec(wire_byte(), 4),
    ) {
        let mut buf = [0u8; 512];
        let items: Vec<(u8, &[u8])> = ids.iter().map(|&id| (id, &data[..])).collect();
        let n = p2::sync_write(&mut buf, address, 4, items.iter().copied()).unwrap();
        prop_assert_eq!(crc16(&buf[..n - 2]).to_le_bytes(), [buf[n - 2], buf[n - 1]]);
        let mut p = Parser2::<512>::new();
        p.feed(&buf[..n]);
        let f = p.next_frame().unwrap().unwrap();
        match p2::parse_instruction(&f).unwrap() {
            p2::Instruction::SyncWrite { address: a, length, blocks } => {
                prop_assert_eq!((a, length), (address, 4));
                for (block, &id) in blocks.chunks(5).zip(&ids) {
                    prop_assert_eq!(block[0], id);
                    prop_assert_eq!(&block[1..], &data[..]);
                }
            }
            other => prop_assert!(false, "{:?}", other),
        }
        let n = p2::fast_sync_read(&mut buf, address, 4, &ids).unwrap();
        let mut p = Parser2::<512>::new();
        p.feed(&buf[..n]);
        let f = p.next_frame().unwrap().unwrap();
        prop_assert_eq!(
            p2::parse_instruction(&f).unwrap(),
            p2::Instruction::SyncRead { fast: true, address, length: 4, ids: &ids[..] }
        );
    }

    /// Fast Sync Read replies with any data (stuffing included) decode block by block.
    #[test]
    fn fast_sync_reply_round_trip(
        blocks in prop::collection::vec((any::<u8>(), 0u8..=252, prop::collection::vec(wire_byte(), 4)), 1..20),
    ) {
        let mut buf = [0u8; 1024];
        let refs: Vec<(u8, u8, &[u8])> = blocks.iter().map(|(e, i, d)| (*e, *i, &d[..])).collect();
        let n = p2::fast_sync_status(&mut buf, &refs).unwrap();
        let mut p = Parser2::<1024>::new();
        p.feed(&buf[..n]);
        let f = p.next_frame().unwrap().unwrap();
        prop_assert_eq!(p2::fast_sync_count(f.params, 4), Some(blocks.len()));
        for (i, (e, id, d)) in blocks.iter().enumerate() {
            let b = p2::fast_sync_block(f.params, 4, i).unwrap();
            prop_assert_eq!((b.error.0, b.id, b.data), (*e, *id, &d[..]));
        }
    }

    /// Protocol 1.0 sync write and bulk read round trips.
    #[test]
    fn instruction_round_trips1(
        address in any::<u8>(),
        ids in prop::collection::vec(0u8..=253, 1..20),
        data in prop::collection::vec(any::<u8>(), 2),
    ) {
        let mut buf = [0u8; 256];
        let items: Vec<(u8, &[u8])> = ids.iter().map(|&id| (id, &data[..])).collect();
        let n = p1::sync_write(&mut buf, address, 2, items.iter().copied()).unwrap();
        let mut p = Parser1::<256>::new();
        p.feed(&buf[..n]);
        let f = p.next_frame().unwrap().unwrap();
        match p1::parse_instruction(&f).unwrap() {
            p1::Instruction1::SyncWrite { address: a, length, blocks } => {
                prop_assert_eq!((a, length, blocks.len()), (address, 2, 3 * ids.len()));
            }
            other => prop_assert!(false, "{:?}", other),
        }
        let bulk: Vec<p1::BulkItem1> = ids.iter().map(|&id| p1::BulkItem1 { id, address, length: 2 }).collect();
        let n = p1::bulk_read(&mut buf, &bulk).unwrap();
        let mut p = Parser1::<256>::new();
        p.feed(&buf[..n]);
        let f = p.next_frame().unwrap().unwrap();
        match p1::parse_instruction(&f).unwrap() {
            p1::Instruction1::BulkRead { items } => {
                for (item, b) in items.chunks(3).zip(&bulk) {
                    prop_assert_eq!(item, &[b.length, b.id, b.address][..]);
                }
            }
            other => prop_assert!(false, "{:?}", other),
        }
    }
}
