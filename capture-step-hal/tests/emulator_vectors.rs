//! The device side answers the instruction vectors of dynamixel.md with their status
//! vectors, byte for byte, on the in-memory stream.

use capture_step_hal::dynamixel::models::{Model, Protocol};
use capture_step_hal::emulator::{EmuServo, Emulator, SimClock};
use embedded_io::{Read, ReadReady, Write};

/// Sends `request`, then reads everything the chain answers.
fn exchange(emu: &mut Emulator<'_>, request: &[u8]) -> Vec<u8> {
    assert_eq!(emu.write(request).unwrap(), request.len());
    let mut got = Vec::new();
    let mut buf = [0u8; 64];
    while emu.pending() > 0 {
        if emu.read_ready().unwrap() {
            let n = emu.read(&mut buf).unwrap();
            got.extend_from_slice(&buf[..n]);
        }
    }
    got
}

fn chain2<'c>(clock: &'c SimClock, ids: &[u8]) -> Emulator<'c> {
    let mut emu = Emulator::new(clock, Protocol::V2, 1_000_000, false);
    for &id in ids {
        let mut s = EmuServo::new(id, Model::Xm430W350);
        s.table[9] = 0;
        assert!(emu.add(s));
    }
    emu
}

#[test]
fn protocol2_read_write_and_sync_read_vectors() {
    let clock = SimClock::new();
    let mut emu = chain2(&clock, &[1, 2]);
    emu.servo_mut(1).unwrap().set_present_counts(166);
    emu.servo_mut(2).unwrap().set_present_counts(2079);
    let read = [
        0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x02, 0x84, 0x00, 0x04, 0x00, 0x1D, 0x15,
    ];
    assert_eq!(
        exchange(&mut emu, &read),
        [
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x08, 0x00, 0x55, 0x00, 0xA6, 0x00, 0x00, 0x00, 0x8C,
            0xC0
        ]
    );
    let write = [
        0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x03, 0x74, 0x00, 0x00, 0x02, 0x00, 0x00, 0xCA,
        0x89,
    ];
    assert_eq!(
        exchange(&mut emu, &write),
        [
            0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x04, 0x00, 0x55, 0x00, 0xA1, 0x0C
        ]
    );
    assert_eq!(emu.servo(1).unwrap().goal_counts(), 512);
    let sync_read = [
        0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x09, 0x00, 0x82, 0x84, 0x00, 0x04, 0x00, 0x01, 0x02, 0xCE,
        0xFA,
    ];
    let got = exchange(&mut emu, &sync_read);
    assert_eq!(
        &got[15..],
        [
            0xFF, 0xFF, 0xFD, 0x00, 0x02, 0x08, 0x00, 0x55, 0x00, 0x1F, 0x08, 0x00, 0x00, 0xBA,
            0xBE
        ]
    );
    // Sync Write vector: ID 1 = 150, ID 2 = 170, no reply.
    let sync_write = [
        0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x11, 0x00, 0x83, 0x74, 0x00, 0x04, 0x00, 0x01, 0x96, 0x00,
        0x00, 0x00, 0x02, 0xAA, 0x00, 0x00, 0x00, 0x82, 0x87,
    ];
    assert!(exchange(&mut emu, &sync_write).is_empty());
    assert_eq!(
        (
            emu.servo(1).unwrap().goal_counts(),
            emu.servo(2).unwrap().goal_counts()
        ),
        (150, 170)
    );
    // A corrupted instruction is ignored (and counted), as a servo does.
    let mut bad = read;
    bad[12] ^= 1;
    assert!(exchange(&mut emu, &bad).is_empty());
    assert_eq!((emu.instructions(), emu.rejected()), (4, 1));
}

#[test]
fn protocol1_vectors() {
    let clock = SimClock::new();
    let mut emu = Emulator::new(&clock, Protocol::V1, 1_000_000, false);
    let mut s = EmuServo::new(1, Model::Mx106P1);
    s.table[5] = 0;
    s.table[0x2B] = 0x20; // Present Temperature 32 °C
    assert!(emu.add(s));
    assert!(emu.add(EmuServo::new(0, Model::Mx106P1)));
    assert_eq!(
        exchange(&mut emu, &[0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB]),
        [0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC]
    );
    assert_eq!(
        exchange(&mut emu, &[0xFF, 0xFF, 0x01, 0x04, 0x02, 0x2B, 0x01, 0xCC]),
        [0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB]
    );
    // Sync Write vector: address 0x1E, ID 0 ← 0x010 / speed 0x150, ID 1 ← 0x220 / 0x360.
    let sync_write = [
        0xFF, 0xFF, 0xFE, 0x0E, 0x83, 0x1E, 0x04, 0x00, 0x10, 0x00, 0x50, 0x01, 0x01, 0x20, 0x02,
        0x60, 0x03, 0x67,
    ];
    assert!(exchange(&mut emu, &sync_write).is_empty());
    assert_eq!(emu.servo(0).unwrap().goal_counts(), 0x010);
    assert_eq!(emu.servo(1).unwrap().goal_counts(), 0x220);
    assert_eq!(emu.servo(1).unwrap().get(32, 2), 0x360);
}

#[test]
fn a_protocol1_servo_cannot_join_a_protocol2_chain() {
    let clock = SimClock::new();
    let mut emu = chain2(&clock, &[1]);
    assert!(!emu.add(EmuServo::new(2, Model::Mx106P1)));
    assert!(!emu.add(EmuServo::new(1, Model::Xm430W350)));
}
