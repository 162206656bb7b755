//! The async bus (feature `async`) against the emulated chain, run with
//! `embassy_futures::block_on`: every operation under every injected fault gives the
//! same result, data, simulated time, statistics and servo state as the blocking bus
//! on an identical chain; and the clean reads return the emulator's own registers.

use capture_step_hal::dynamixel::bus::{
    Bus, BusConfig, BusStats, Error, NoPin, ReadMethod, Servo, SetupConfig, Shutdown,
};
use capture_step_hal::dynamixel::bus_async::AsyncBus;
use capture_step_hal::dynamixel::models::{Model, Protocol};
use capture_step_hal::dynamixel::protocol2::BulkItem;
use capture_step_hal::emulator::{EmuServo, EmuTimeout, Emulator, Faults, SimClock};
use capture_step_hal::time::Clock;
use core::convert::Infallible;
use embassy_futures::block_on;

type E = Error<EmuTimeout, Infallible>;

const BAUD: u32 = 1_000_000;
const IDS: [u8; 4] = [1, 2, 3, 4];

#[derive(Debug, Clone, Copy)]
enum Op {
    Ping,
    Read,
    Write,
    SyncRead,
    FastSyncRead,
    BulkRead,
    Present(ReadMethod),
    Goals,
    Setup,
    Hold,
    TorqueOff,
}

#[derive(Debug, Clone, Copy)]
enum Fault {
    None,
    Drop(usize),
    Flip(usize),
    Delay,
    Missing,
    ErrorStatus,
    WrongId,
}

/// What an operation left behind, to compare.
#[derive(Debug, PartialEq)]
struct Outcome {
    result: Result<(), E>,
    data: Vec<i64>,
    elapsed_us: u64,
    stats: BusStats,
    goals: Vec<i32>,
    torque: Vec<bool>,
    instructions: u32,
}

fn chain(clock: &SimClock, model: Model, fault: Fault) -> Emulator<'_> {
    let mut emu = Emulator::new(clock, model.protocol(), BAUD, false);
    for &id in &IDS {
        let mut s = EmuServo::new(id, model);
        s.table[model.registers().return_delay.address as usize] = 0;
        // Distinct positions, so a mix-up would show.
        s.set_present_counts(1000 + 100 * id as i32);
        match (fault, id) {
            (Fault::Missing, 2) => s.present = false,
            (Fault::ErrorStatus, 2) => s.error = 0x20,
            (Fault::WrongId, 2) => s.reply_id = Some(9),
            _ => {}
        }
        assert!(emu.add(s));
    }
    emu.faults = match fault {
        Fault::Drop(i) => Faults {
            drop_byte: Some(i),
            ..Faults::default()
        },
        Fault::Flip(i) => Faults {
            flip_bit: Some((i, 0x04)),
            ..Faults::default()
        },
        Fault::Delay => Faults {
            extra_delay_us: 3000,
            ..Faults::default()
        },
        _ => Faults::default(),
    };
    emu
}

fn servos(model: Model) -> Vec<Servo> {
    IDS.iter().map(|&id| Servo { id, model }).collect()
}

fn config(model: Model) -> BusConfig {
    BusConfig::new(model.protocol(), BAUD)
}

fn finish(
    emu: &Emulator<'_>,
    result: Result<(), E>,
    data: Vec<i64>,
    t0: u64,
    clock: &SimClock,
    stats: BusStats,
) -> Outcome {
    Outcome {
        result,
        data,
        elapsed_us: clock.now_us() - t0,
        stats,
        goals: IDS
            .iter()
            .map(|&id| emu.servo(id).unwrap().goal_counts())
            .collect(),
        torque: IDS
            .iter()
            .map(|&id| emu.servo(id).unwrap().torque_on())
            .collect(),
        instructions: emu.instructions(),
    }
}

fn bytes(v: &[u8]) -> Vec<i64> {
    v.iter().map(|&b| b as i64).collect()
}

fn run_sync(model: Model, op: Op, fault: Fault) -> Outcome {
    let clock = SimClock::new();
    let mut bus = Bus::new(chain(&clock, model, fault), NoPin, &clock, config(model));
    let s = servos(model);
    let reg = model.registers().present_position;
    let size = reg.size as usize;
    let t0 = clock.now_us();
    let (result, data) = match op {
        Op::Ping => match bus.ping(2) {
            Ok(p) => (Ok(()), vec![p.model_number.map_or(-1, i64::from)]),
            Err(e) => (Err(e), vec![]),
        },
        Op::Read => {
            let mut out = vec![0u8; size];
            let r = bus.read(2, reg.address, &mut out);
            (r, bytes(&out))
        }
        Op::Write => (
            bus.write(3, model.registers().goal_position.address, &[0x34, 0x02]),
            vec![],
        ),
        Op::SyncRead | Op::FastSyncRead => {
            let mut out = vec![0u8; size * IDS.len()];
            let r = if matches!(op, Op::SyncRead) {
                bus.sync_read(reg.address, size, &IDS, &mut out)
            } else {
                bus.fast_sync_read(reg.address, size, &IDS, &mut out)
            };
            (r, bytes(&out))
        }
        Op::BulkRead => {
            let items: Vec<BulkItem> = IDS
                .iter()
                .map(|&id| BulkItem {
                    id,
                    address: reg.address,
                    length: size as u16,
                })
                .collect();
            let mut out = vec![0u8; size * IDS.len()];
            let r = bus.bulk_read(&items, &mut out);
            (r, bytes(&out))
        }
        Op::Present(m) => {
            let mut out = vec![0i32; IDS.len()];
            let mut got = 0u64;
            let r = bus.read_present_counts(&s, m, &mut out, &mut got);
            let mut d: Vec<i64> = out.iter().map(|&c| c as i64).collect();
            d.push(got as i64);
            (r, d)
        }
        Op::Goals => (bus.write_goal_counts(&s, &[100, 2000, 3000, 5000]), vec![]),
        Op::Setup => (bus.setup(&s, &SetupConfig::default()), vec![]),
        Op::Hold => (bus.shutdown(&s, Shutdown::Hold), vec![]),
        Op::TorqueOff => (bus.shutdown(&s, Shutdown::TorqueOff), vec![]),
    };
    let stats = bus.stats();
    let (emu, _, _) = bus.release();
    finish(&emu, result, data, t0, &clock, stats)
}

fn run_async(model: Model, op: Op, fault: Fault) -> Outcome {
    let clock = SimClock::new();
    let mut bus = AsyncBus::new(chain(&clock, model, fault), NoPin, &clock, config(model));
    let s = servos(model);
    let reg = model.registers().present_position;
    let size = reg.size as usize;
    let t0 = clock.now_us();
    let (result, data) = block_on(async {
        match op {
            Op::Ping => match bus.ping(2).await {
                Ok(p) => (Ok(()), vec![p.model_number.map_or(-1, i64::from)]),
                Err(e) => (Err(e), vec![]),
            },
            Op::Read => {
                let mut out = vec![0u8; size];
                let r = bus.read(2, reg.address, &mut out).await;
                (r, bytes(&out))
            }
            Op::Write => (
                bus.write(3, model.registers().goal_position.address, &[0x34, 0x02])
                    .await,
                vec![],
            ),
            Op::SyncRead | Op::FastSyncRead => {
                let mut out = vec![0u8; size * IDS.len()];
                let r = if matches!(op, Op::SyncRead) {
                    bus.sync_read(reg.address, size, &IDS, &mut out).await
                } else {
                    bus.fast_sync_read(reg.address, size, &IDS, &mut out).await
                };
                (r, bytes(&out))
            }
            Op::BulkRead => {
                let items: Vec<BulkItem> = IDS
                    .iter()
                    .map(|&id| BulkItem {
                        id,
                        address: reg.address,
                        length: size as u16,
                    })
                    .collect();
                let mut out = vec![0u8; size * IDS.len()];
                let r = bus.bulk_read(&items, &mut out).await;
                (r, bytes(&out))
            }
            Op::Present(m) => {
                let mut out = vec![0i32; IDS.len()];
                let mut got = 0u64;
                let r = bus.read_present_counts(&s, m, &mut out, &mut got).await;
                let mut d: Vec<i64> = out.iter().map(|&c| c as i64).collect();
                d.push(got as i64);
                (r, d)
            }
            Op::Goals => (
                bus.write_goal_counts(&s, &[100, 2000, 3000, 5000]).await,
                vec![],
            ),
            Op::Setup => (bus.setup(&s, &SetupConfig::default()).await, vec![]),
            Op::Hold => (bus.shutdown(&s, Shutdown::Hold).await, vec![]),
            Op::TorqueOff => (bus.shutdown(&s, Shutdown::TorqueOff).await, vec![]),
        }
    });
    let stats = bus.stats();
    let (emu, _, _) = bus.release();
    finish(&emu, result, data, t0, &clock, stats)
}

fn faults() -> Vec<Fault> {
    let mut f = vec![
        Fault::None,
        Fault::Delay,
        Fault::Missing,
        Fault::ErrorStatus,
        Fault::WrongId,
    ];
    for i in [0, 3, 7, 12, 20, 33] {
        f.push(Fault::Drop(i));
        f.push(Fault::Flip(i));
    }
    f
}

#[test]
fn async_bus_matches_the_blocking_bus_under_every_fault() {
    let p2_ops = [
        Op::Ping,
        Op::Read,
        Op::Write,
        Op::SyncRead,
        Op::FastSyncRead,
        Op::BulkRead,
        Op::Present(ReadMethod::Sync),
        Op::Present(ReadMethod::FastSync),
        Op::Present(ReadMethod::Bulk),
        Op::Goals,
        Op::Setup,
        Op::Hold,
        Op::TorqueOff,
    ];
    let p1_ops = [
        Op::Ping,
        Op::Read,
        Op::Write,
        Op::BulkRead,
        Op::Present(ReadMethod::Bulk),
        Op::Present(ReadMethod::Sync), // Unsupported on 1.0, on both
        Op::Goals,
        Op::Setup,
        Op::Hold,
        Op::TorqueOff,
    ];
    let mut cases = 0;
    let mut errors = 0;
    for (model, ops) in [
        (Model::Xm430W350, &p2_ops[..]),
        (Model::Mx106P1, &p1_ops[..]),
    ] {
        for &op in ops {
            for fault in faults() {
                let a = run_sync(model, op, fault);
                let b = run_async(model, op, fault);
                assert_eq!(a, b, "{model:?} {op:?} {fault:?}");
                cases += 1;
                errors += a.result.is_err() as u32;
            }
        }
    }
    // The faults did bite: most cases end in a typed error.
    assert_eq!(cases, (13 + 10) * 17);
    assert!(errors > 150, "{errors} errors in {cases} cases");
}

#[test]
fn async_reads_return_the_emulators_registers() {
    for (model, method) in [
        (Model::Xm430W350, ReadMethod::Sync),
        (Model::Xm430W350, ReadMethod::FastSync),
        (Model::Mx106P2, ReadMethod::Bulk),
        (Model::Mx106P1, ReadMethod::Bulk),
    ] {
        let o = run_async(model, Op::Present(method), Fault::None);
        assert_eq!(o.result, Ok(()));
        // 1000 + 100·id, as the chain was built; all four received.
        assert_eq!(
            o.data,
            vec![1100, 1200, 1300, 1400, 0b1111],
            "{model:?} {method:?}"
        );
    }
    let o = run_async(
        Model::Xm430W350,
        Op::Present(ReadMethod::Sync),
        Fault::Missing,
    );
    // Servo 2 silent: servo 1 delivered, the rest of the chain waits for 2.
    assert_eq!(o.result, Err(E::Timeout { id: 2 }));
    assert_eq!(o.data[4], 0b0001);
    let o = run_async(Model::Xm430W350, Op::Goals, Fault::None);
    // Clamped to 0–4095 on the wire.
    assert_eq!(o.goals, vec![100, 2000, 3000, 4095]);
    let o = run_async(Model::Xm430W350, Op::Setup, Fault::None);
    assert_eq!((o.result, o.torque), (Ok(()), vec![true; 4]));
    let o = run_async(Model::Xm430W350, Op::Ping, Fault::None);
    assert_eq!(o.data, vec![1020]);
    assert_eq!(Model::Xm430W350.protocol(), Protocol::V2);
}
