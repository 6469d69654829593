//! The `footprint` image as a drive on a bus: the board's composition
//! (`examples/stm32g474-rtic`) without the board. The CANopen node
//! ([`hafc_firmware::canopen`]) serves a frame read from volatile memory
//! each cycle to the drive application ([`hafc_firmware::bus::BusDrive`],
//! the CiA 402 profile and the dictionary's values), with the learned-state
//! record as its domain object; the control loop runs the streamed axis on
//! the setpoints the bus delivers, behind the profile's torque command.
//! Against `footprint`, its sections are what a drive on a bus adds to the
//! Hybrid-only image: the node, the profile, the dictionary, the setpoint
//! stream and the record.
#![no_std]
#![no_main]

use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};
use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use hafc_core::{HybridOnly, Sensors, StreamConfig};
use hafc_firmware::bus::BusDrive;
use hafc_firmware::canopen::{Node, Objects};
use hafc_firmware::control::{ControlLoop, Encoder, Imu, Inertial, TorqueStage};
use hafc_firmware::{drive, exit, paint_stack, AXIS};
use panic_semihosting as _;

/// The frame the bus delivers this cycle: COB-ID (2 bytes), length, data.
static mut FRAME: [u8; 11] = [0; 11];
/// The last frame the node sent.
static mut SENT: [u8; 10] = [0; 10];

/// Setpoints the stream holds (the recommended depth and the derivatives'
/// reach, as on the board).
const STREAM: usize = 160;

/// The drive on the bus: the application and the loop whose learned state
/// is the record.
struct App {
    bus: BusDrive<f32, HybridOnly, STREAM>,
    lp: ControlLoop,
}

impl Objects for App {
    fn read(&mut self, index: u16, sub: u8, buf: &mut [u8]) -> Result<usize, u32> {
        let bus = &self.bus;
        bus.read_record(index, sub, &self.lp, buf)
            .unwrap_or_else(|| self.bus.read(index, sub, buf))
    }

    fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
        match self.bus.write_record(index, sub, &mut self.lp, data) {
            Some(r) => r,
            None => self.bus.write(index, sub, data),
        }
    }

    fn sync(&mut self, fresh: bool) {
        self.bus.sync(fresh);
    }
}

/// The sensors of the cycle, as the loop reads them.
struct Reading(Sensors<f32>);

impl Imu for Reading {
    fn read(&mut self) -> Inertial {
        Inertial {
            gyro: self.0.gyro,
            accel_plus: self.0.accel_plus,
            accel_minus: self.0.accel_minus,
        }
    }
}

/// The torque command register.
struct Stage(f32);

impl TorqueStage for Stage {
    fn command(&mut self, u: f32) {
        self.0 = u;
    }
    fn disable(&mut self) {
        self.0 = 0.0;
    }
}

#[entry]
fn main() -> ! {
    let bottom = paint_stack();
    let per_count = AXIS.estimator.encoder_resolution;
    let counts_per_rev = (core::f32::consts::TAU / per_count + 0.5) as u32;
    let built = AXIS.try_build_for::<HybridOnly>().and_then(|own| {
        let sc = StreamConfig::recommended(own.compensator().lead_samples(), AXIS.compensator.dt);
        let enc = Encoder::try_new(counts_per_rev, 32, 0)?;
        let (lp, stream) = ControlLoop::try_new_streamed::<STREAM>(&AXIS, &sc, enc, 5)?;
        Ok((lp, stream, sc))
    });
    let Ok((lp, stream, sc)) = built else {
        exit(debug::EXIT_FAILURE)
    };
    let mut app = App {
        bus: BusDrive::new(&AXIS, sc, counts_per_rev, 1),
        lp,
    };
    let mut buffer = stream.state(0.0);
    let mut node = Node::new(1);
    let mut send = |cob: u16, d: &[u8]| {
        let mut f = [0u8; 10];
        f[..2].copy_from_slice(&cob.to_le_bytes());
        f[2..2 + d.len().min(8)].copy_from_slice(&d[..d.len().min(8)]);
        // SAFETY: single-threaded, and no interrupt touches this static.
        unsafe { write_volatile(addr_of_mut!(SENT), f) };
    };
    node.boot(&mut send);
    let mut stage = Stage(0.0);
    drive(bottom, &mut |s: &Sensors<f32>| {
        // the fieldbus: this cycle's frame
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
        if let Some(code) = app.bus.emergency() {
            node.emergency(code, u8::from(code != 0), &mut send);
        }
        // the control sample
        let (motion, c) = app.bus.motion(&stream, &mut buffer, app.lp.theta_l_hat());
        if c.clear_trip {
            app.lp.clear_trip();
        }
        let raw = (s.theta_m / per_count) as i32 as u32;
        let u = app
            .lp
            .sample_gated(raw, &motion, &mut Reading(*s), &mut stage, c.command);
        let boundary = app.lp.take_end().is_some();
        app.bus.report(app.lp.actual());
        if let Some(axis) = app.bus.reconfigured(boundary) {
            app.lp.reconfigure(axis);
        }
        u
    })
}
