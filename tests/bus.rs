//! The drive application behind the CANopen node
//! (`crates/hafc-firmware/src/bus.rs`), on an in-memory bus, in `f64` as
//! the virtual drive runs it: the profile gates the torque and the
//! setpoints, the RPDO's units and task bits become the stream's setpoint,
//! a fault stays until a fault reset and is announced once, a parameter
//! written over the bus is validated when written and taken at an
//! execution boundary, cyclic synchronous torque is held to the rated
//! torque.

#[path = "../crates/hafc-firmware/src/bus.rs"]
#[allow(dead_code)]
mod bus;
#[path = "../crates/hafc-firmware/src/canopen.rs"]
#[allow(dead_code)]
mod canopen;
#[path = "../crates/hafc-firmware/src/cia402.rs"]
#[allow(dead_code)]
mod cia402;
#[path = "../crates/hafc-firmware/src/od.rs"]
#[allow(dead_code)]
mod od;

use bus::{Actual, BusDrive, Command, Next};
use canopen::Node;
use cia402::{State, CW_EXECUTION_START, CW_TASK};
use hafc_core::{AnyScheme, AxisConfig, Scheme, StreamConfig};
use hafc_sim::Testbed;

const ID: u8 = 3;
const N: usize = 256;

type Drive = BusDrive<f64, AnyScheme, N>;

fn config() -> (AxisConfig<f64>, StreamConfig) {
    let tb = Testbed::default();
    let cfg = hafc_sim::control::setup::axis(&tb, Scheme::Hybrid, &tb.lumped_static_map())
        .expect("the default testbed builds");
    let lead = cfg.try_build().unwrap().compensator().lead_samples();
    (cfg, StreamConfig::recommended(lead, cfg.compensator.dt))
}

/// A node and its drive application, and the frames the node sent.
struct Bus {
    node: Node,
    drive: Drive,
    sent: Vec<(u16, Vec<u8>)>,
}

impl Bus {
    /// Booted and Operational, the profile in Switch on disabled.
    fn new() -> Bus {
        let (cfg, sc) = config();
        let mut b = Bus {
            node: Node::new(ID),
            drive: Drive::new(&cfg, sc, 20_000, 1),
            sent: Vec::new(),
        };
        let sent = &mut b.sent;
        b.node.boot(&mut |c, d| sent.push((c, d.to_vec())));
        b.frame(0x000, &[0x01, ID]);
        b
    }

    fn frame(&mut self, cob: u16, data: &[u8]) -> Vec<(u16, Vec<u8>)> {
        let mut out = Vec::new();
        self.node.on_frame(&mut self.drive, cob, data, &mut |c, d| {
            out.push((c, d.to_vec()))
        });
        if let Some(code) = self.drive.emergency() {
            self.node.emergency(code, u8::from(code != 0), &mut |c, d| {
                out.push((c, d.to_vec()))
            });
        }
        self.sent.extend(out.iter().cloned());
        out
    }

    /// One cycle: an RPDO1 (controlword, target position in increments,
    /// torque offset in per mille), then the SYNC: the frames sent.
    fn cycle(&mut self, cw: u16, target: i32, offset: i16) -> Vec<(u16, Vec<u8>)> {
        let mut rpdo = Vec::new();
        rpdo.extend(cw.to_le_bytes());
        rpdo.extend(target.to_le_bytes());
        rpdo.extend(offset.to_le_bytes());
        let mut out = self.frame(0x200 + u16::from(ID), &rpdo);
        out.extend(self.frame(0x080, &[]));
        out
    }

    /// An expedited SDO download of `data` to `(index, sub)`: the answer.
    fn sdo_write(&mut self, index: u16, sub: u8, data: &[u8]) -> Vec<u8> {
        let mut req = vec![0x23 | (((4 - data.len()) as u8) << 2)];
        req.extend(index.to_le_bytes());
        req.push(sub);
        req.extend(data);
        req.resize(8, 0);
        let out = self.frame(0x600 + u16::from(ID), &req);
        out.into_iter()
            .find(|(c, _)| *c == 0x580 + u16::from(ID))
            .expect("the SDO server answers")
            .1
    }

    /// Shutdown, switch on, enable operation.
    fn enable(&mut self) {
        for cw in [0x06, 0x07, 0x0F] {
            self.cycle(cw, 0, 0);
            self.drive.cycle();
        }
        assert_eq!(self.drive.profile().state(), State::OperationEnabled);
    }
}

fn at_rest() -> Actual<f64> {
    Actual::default()
}

#[test]
fn the_profile_gates_the_torque_and_the_setpoints() {
    let mut b = Bus::new();
    b.cycle(0x00, 1000, 0);
    let c = b.drive.cycle();
    assert_eq!((c.command, c.next), (Command::Off, Next::Missed));
    b.enable();
    let per_rad = b.drive.increments_per_rad();
    let rated = b.drive.rated();
    // task 2, an execution starting: bits 12 and 13-15, bit 11
    let cw = 0x0F | CW_TASK | (2 << 13) | CW_EXECUTION_START;
    b.cycle(cw, 12_345, -250);
    let c = b.drive.cycle();
    assert_eq!(c.command, Command::Axis);
    let Next::Setpoint(sp) = c.next else {
        panic!("a fresh RPDO gives a setpoint, got {:?}", c.next)
    };
    assert!((sp.position - 12_345.0 / per_rad).abs() < 1e-12);
    assert!((sp.torque + 0.25 * rated).abs() < 1e-12);
    assert_eq!((sp.task, sp.starts), (Some(2), true));
    // a second sample before the next SYNC, and a SYNC without an RPDO:
    // missed setpoints
    assert_eq!(b.drive.cycle().next, Next::Missed);
    b.frame(0x080, &[]);
    assert_eq!(b.drive.cycle().next, Next::Missed);
    // the TPDO: statusword (Operation enabled, bit 12 following), the
    // position in increments, the torque in per mille
    b.drive.report(Actual {
        theta_m: 1.0,
        u: 0.5 * rated,
        ..at_rest()
    });
    let out = b.frame(0x080, &[]);
    let (_, tpdo) = out
        .iter()
        .find(|(c, _)| *c == 0x180 + u16::from(ID))
        .unwrap();
    assert_eq!(u16::from_le_bytes([tpdo[0], tpdo[1]]) & 0x106F, 0x1027);
    let position = i32::from_le_bytes([tpdo[2], tpdo[3], tpdo[4], tpdo[5]]);
    assert_eq!(position, (20_000.0 / std::f64::consts::TAU).round() as i32);
    assert_eq!(i16::from_le_bytes([tpdo[6], tpdo[7]]), 500);
    // the quick stop holds the load
    b.cycle(0x0B, 0, 0);
    assert_eq!(b.drive.profile().state(), State::QuickStopActive);
    let c = b.drive.cycle();
    assert_eq!((c.command, c.next), (Command::Axis, Next::Hold));
}

#[test]
fn a_fault_stays_until_a_fault_reset_and_is_announced_once() {
    let mut b = Bus::new();
    b.enable();
    b.drive.report(Actual {
        fault: Some(cia402::ERROR_ENCODER),
        omega_m: 100.0,
        ..at_rest()
    });
    assert_eq!(b.drive.profile().state(), State::FaultReactionActive);
    assert_eq!(b.drive.cycle().command, Command::Off);
    // the reaction completes at rest
    b.drive.report(at_rest());
    assert_eq!(b.drive.profile().state(), State::Fault);
    let out = b.frame(0x080, &[]);
    let emcy: Vec<_> = out
        .iter()
        .filter(|(c, _)| *c == 0x080 + u16::from(ID))
        .collect();
    assert_eq!(emcy.len(), 1, "announced once: {out:?}");
    assert_eq!(&emcy[0].1[..3], &[0x05, 0x73, 0x01]);
    assert!(b
        .frame(0x080, &[])
        .iter()
        .all(|(c, _)| *c != 0x080 + u16::from(ID)));
    // enabling does nothing in Fault; a fault reset re-arms the loop once
    b.cycle(0x0F, 0, 0);
    assert_eq!(b.drive.profile().state(), State::Fault);
    assert!(!b.drive.cycle().clear_trip);
    let out = b.cycle(0x80, 0, 0);
    assert_eq!(b.drive.profile().state(), State::SwitchOnDisabled);
    assert!(out
        .iter()
        .any(|(c, d)| *c == 0x080 + u16::from(ID) && d[..3] == [0, 0, 0]));
    assert!(b.drive.cycle().clear_trip);
    assert!(!b.drive.cycle().clear_trip);
}

#[test]
fn a_parameter_is_validated_when_written_and_taken_at_a_boundary() {
    let mut b = Bus::new();
    let before = b.drive.config().compensator.friction_map();
    // Fs below Fc, a negative viscous coefficient: refused, nothing changes
    for (sub, x) in [(2u8, 0.5 * before.fc), (4, -1e-3)] {
        let answer = b.sdo_write(0x2010, sub, &(x as f32).to_le_bytes());
        assert_eq!(answer[0], 0x80);
        assert_eq!(
            u32::from_le_bytes([answer[4], answer[5], answer[6], answer[7]]),
            cia402::ABORT_VALUE_RANGE
        );
    }
    assert_eq!(b.drive.config().compensator.friction_map(), before);
    b.enable();
    let fc = 1.5 * before.fc;
    assert_eq!(b.sdo_write(0x2010, 1, &(fc as f32).to_le_bytes())[0], 0x60);
    assert_eq!(b.sdo_write(0x2011, 1, &60f32.to_le_bytes())[0], 0x60);
    // not while an execution runs with the torque on
    let key = *b.drive.key();
    assert!(b.drive.reconfigured(false).is_none());
    assert!(
        b.drive.reconfigured(true).is_some(),
        "taken at the boundary"
    );
    let c = &b.drive.config().compensator;
    assert!((c.lugre.fc - f64::from(fc as f32)).abs() < 1e-12);
    assert!((c.coulomb_fc - c.lugre.fc).abs() < 1e-15);
    assert_eq!(c.controller.k_p, 60.0);
    assert_ne!(
        *b.drive.key(),
        key,
        "a record of the old configuration does not restore"
    );
    assert_eq!(*b.drive.key(), c.snapshot_key(1));
    assert!(b.drive.reconfigured(true).is_none(), "taken once");
}

#[test]
fn cyclic_synchronous_torque_is_held_to_the_rated_torque() {
    let mut b = Bus::new();
    assert_eq!(b.sdo_write(0x6060, 0, &[10])[0], 0x60);
    // mode 9 (cyclic synchronous velocity) is not this drive's
    assert_eq!(b.sdo_write(0x6060, 0, &[9])[0], 0x80);
    b.enable();
    let rated = b.drive.rated();
    for (per_mille, want) in [(500i16, 0.5 * rated), (2500, rated), (-3000, -rated)] {
        assert_eq!(b.sdo_write(0x6071, 0, &per_mille.to_le_bytes())[0], 0x60);
        assert_eq!(b.drive.cycle().command, Command::Torque(want));
    }
}
