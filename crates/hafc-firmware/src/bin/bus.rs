//! The `footprint` image with the drive on a bus: the CANopen node
//! ([`hafc_firmware::canopen`]), the CiA 402 profile
//! ([`hafc_firmware::cia402`]) and the object dictionary, serving frames read
//! from volatile memory each cycle (SDO, NMT, RPDO1, SYNC with TPDO1),
//! with the learned-state record as its domain object. Against
//! `footprint`, its sections are what the bus costs in flash.
#![no_std]
#![no_main]

use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};
use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use hafc_core::compensator::SnapshotKey;
use hafc_core::{Axis, AxisState, HybridOnly, Sensors};
use hafc_firmware::canopen::{abort, Node, Objects};
use hafc_firmware::cia402::{self, Drive402};
use hafc_firmware::{drive, exit, paint_stack, AXIS};
use panic_semihosting as _;

/// The frame the bus delivers this cycle: COB-ID (2 bytes), length, data.
static mut FRAME: [u8; 11] = [0; 11];
/// The last frame the node sent.
static mut SENT: [u8; 10] = [0; 10];

struct App<'a> {
    axis: &'a Axis<f32, HybridOnly>,
    st: AxisState<f32>,
    key: SnapshotKey,
    profile: Drive402,
    position: i32,
    u: f32,
}

impl Objects for App<'_> {
    fn read(&mut self, index: u16, sub: u8, buf: &mut [u8]) -> Result<usize, u32> {
        let put = |buf: &mut [u8], b: &[u8]| {
            buf[..b.len()].copy_from_slice(b);
            Ok(b.len())
        };
        if let Some(n) = self.profile.read_object(index, sub, buf, false) {
            return Ok(n);
        }
        match (index, sub) {
            (0x6064, 0) => put(buf, &self.position.to_le_bytes()),
            (0x6077, 0) => put(buf, &((self.u * 500.0) as i16).to_le_bytes()),
            (0x2004, 0) => put(buf, &self.axis.snapshot(&self.st, &self.key)),
            _ => Err(abort::STATE),
        }
    }

    fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
        if let Some(r) = self.profile.write_object(index, sub, data) {
            return r;
        }
        match (index, sub) {
            (0x2004, 0) if !self.profile.torque_enabled() => {
                self.st = self
                    .axis
                    .restore(data, &self.key, 0.0)
                    .map_err(|_| cia402::ABORT_VALUE_RANGE)?
            }
            _ => return Err(abort::STATE),
        }
        Ok(())
    }

    fn sync(&mut self, _fresh: bool) {
        self.profile.advance(true);
    }
}

#[entry]
fn main() -> ! {
    let bottom = paint_stack();
    let Ok(axis) = AXIS.try_build_for::<HybridOnly>() else {
        exit(debug::EXIT_FAILURE)
    };
    let mut app = App {
        axis: &axis,
        st: axis.state(0.0),
        key: AXIS.compensator.snapshot_key(1),
        profile: Drive402::new(),
        position: 0,
        u: 0.0,
    };
    let mut node = Node::new(1);
    let mut send = |cob: u16, d: &[u8]| {
        let mut f = [0u8; 10];
        f[..2].copy_from_slice(&cob.to_le_bytes());
        f[2..2 + d.len().min(8)].copy_from_slice(&d[..d.len().min(8)]);
        // SAFETY: single-threaded, and no interrupt touches this static.
        unsafe { write_volatile(addr_of_mut!(SENT), f) };
    };
    node.boot(&mut send);
    drive(bottom, &mut |s: &Sensors<f32>| {
        // SAFETY: as above.
        let f = unsafe { read_volatile(addr_of!(FRAME)) };
        let len = usize::from(f[2]).min(8);
        node.on_frame(
            &mut app,
            u16::from_le_bytes([f[0], f[1]]),
            &f[3..3 + len],
            &mut send,
        );
        node.tick(1, &mut send);
        let out = app.axis.step(&mut app.st, s);
        app.position = (out.estimate.theta_l * 1e4) as i32;
        app.u = if app.profile.torque_enabled() {
            out.compensator.u
        } else {
            0.0
        };
        app.u
    })
}
