//! `hafc.VirtualDrive`: the testbed's plant, the drive's control loop and
//! its CANopen node as one simulated CiA 402 drive, frame in, frames out,
//! one control sample per SYNC (the bus's cycle is the drive's), so that an
//! independent master drives it over a virtual bus (`hafc.fieldbus`).

use crate::bus::{Actual, BusDrive, Learned, NO_TASK};
use crate::canopen::{Nmt, Node, Objects};
use crate::cia402::{self, State};
use crate::errors::{core_err, sim_err, HafcError};
use crate::testbed::{testbed_or_default, Testbed};
use hafc_core::compensator::{SnapshotKey, SNAPSHOT_BYTES};
use hafc_core::{AnyScheme, Axis, AxisState, Scheme, Stream, StreamState};
use hafc_sim::control::map::FrictionMap;
use hafc_sim::world::program::CAPACITY;
use hafc_sim::world::rig::Rig;
use pyo3::prelude::*;

/// The drive behind the node: the firmware's drive application (the
/// CiA 402 profile, the dictionary's values, the parameters written over
/// the bus), the axis with its setpoint stream, and the plant.
struct DriveApp {
    bus: BusDrive<f64, AnyScheme, CAPACITY>,
    rig: Rig,
    axis: Axis<f64, AnyScheme>,
    st: AxisState<f64>,
    stream: Stream<f64, CAPACITY>,
    sst: Box<StreamState<f64, CAPACITY>>,
    theta_l_hat: f64,
    /// The friction map in effect.
    map: FrictionMap,
    /// The motor encoder reads nothing (a simulated encoder fault).
    encoder_dead: bool,
    /// Samples rejected in a row.
    rejected_run: u32,
    /// Encoder readings rejected, gyro and gravity angle readings gated,
    /// torque saturations.
    health: [u32; 4],
    /// What each cycle executed, for `VirtualDrive.trace`.
    trace: Trace,
}

/// The cycles' executed load reference, true load angle and supervisor
/// mode since the trace was last taken; the most recent [`Trace::KEEP`]
/// cycles at most.
#[derive(Default)]
struct Trace {
    reference: Vec<f64>,
    theta_l: Vec<f64>,
    mode: Vec<u8>,
}

impl Trace {
    const KEEP: usize = 1 << 22;

    fn push(&mut self, reference: f64, theta_l: f64, mode: u8) {
        if self.reference.len() >= Self::KEEP {
            let half = Self::KEEP / 2;
            self.reference.drain(..half);
            self.theta_l.drain(..half);
            self.mode.drain(..half);
        }
        self.reference.push(reference);
        self.theta_l.push(theta_l);
        self.mode.push(mode);
    }
}

/// Rejected encoder samples in a row that are an encoder fault.
const TRIP_AFTER: u32 = 5;

impl DriveApp {
    /// One control sample, on the setpoint of the SYNC that starts it.
    fn cycle(&mut self) {
        let mut reading = self.rig.read();
        if self.encoder_dead {
            reading.encoder_m = f64::NAN;
        }
        let (motion, c) = self
            .bus
            .motion(&self.stream, &mut self.sst, self.theta_l_hat);
        if c.clear_trip {
            self.rejected_run = 0;
        }
        let sensors = reading.sensors(None);
        let out = self.axis.step_motion(&mut self.st, &sensors, &motion);
        let flags = &out.compensator.flags;
        self.rejected_run = if flags.rejected {
            self.rejected_run + 1
        } else {
            0
        };
        let h = &mut self.health;
        h[0] += u32::from(flags.rejected);
        h[1] += u32::from(out.estimate.gated[1]);
        h[2] += u32::from(out.estimate.gated[3]);
        h[3] += u32::from(flags.saturated);
        let u = c.command.apply(out.compensator.u).unwrap_or(0.0);
        let mode = self.st.compensator.supervisor.mode as u8;
        self.trace
            .push(motion.reference.theta, self.rig.state().theta_l, mode);
        self.theta_l_hat = out.theta_l_hat;
        self.rig.actuate(u);
        self.rig.advance();
        self.bus.report(Actual {
            theta_m: reading.encoder_m,
            omega_m: out.compensator.omega_m,
            u,
            theta_l_hat: out.theta_l_hat,
            f_hat: out.compensator.f_hat,
            k_hat: self.st.compensator.feedforward.k_hat.into(),
            mode,
            task: motion.task.unwrap_or(NO_TASK),
            health: self.health,
            // the fault reaction: torque off, Fault until a fault reset
            fault: (self.rejected_run >= TRIP_AFTER).then_some(cia402::ERROR_ENCODER),
        });
        if let Some(axis) = self.bus.reconfigured(out.end.is_some()) {
            // the configuration written over the bus, from its own start
            self.axis = axis;
            self.st = axis.state(self.rig.state().theta_m);
            self.map = self.bus.config().compensator.friction_map();
        }
    }
}

/// The axis's learned state, restored at the motor's angle `theta_m`.
struct Learning<'a> {
    axis: &'a Axis<f64, AnyScheme>,
    st: &'a mut AxisState<f64>,
    theta_m: f64,
}

impl Learned for Learning<'_> {
    fn snapshot(&self, key: &SnapshotKey) -> [u8; SNAPSHOT_BYTES] {
        self.axis.snapshot(self.st, key)
    }

    fn restore(&mut self, record: &[u8], key: &SnapshotKey) -> Result<(), hafc_core::Error> {
        *self.st = self.axis.restore(record, key, self.theta_m)?;
        Ok(())
    }
}

impl Objects for DriveApp {
    fn read(&mut self, index: u16, sub: u8, buf: &mut [u8]) -> Result<usize, u32> {
        let learned = Learning {
            axis: &self.axis,
            st: &mut self.st,
            theta_m: self.rig.state().theta_m,
        };
        let record = self.bus.read_record(index, sub, &learned, buf);
        record.unwrap_or_else(|| self.bus.read(index, sub, buf))
    }

    fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
        let mut learned = Learning {
            axis: &self.axis,
            st: &mut self.st,
            theta_m: self.rig.state().theta_m,
        };
        let record = self.bus.write_record(index, sub, &mut learned, data);
        record.unwrap_or_else(|| self.bus.write(index, sub, data))
    }

    fn sync(&mut self, fresh: bool) {
        self.bus.sync(fresh);
        self.cycle();
    }
}

type Frames = Vec<(u16, Vec<u8>)>;

/// A simulated CiA 402 drive on CANopen: the testbed's plant, the Hybrid
/// axis with its setpoint stream, the CiA 402 profile and the CANopen node
/// (``crates/hafc-firmware``'s, on the host), one control sample per SYNC.
///
/// Parameters
/// ----------
/// testbed : Testbed, optional
///     The joint (default: the default testbed).
/// node_id : int
///     The node's id, 1 to 127.
/// seed : int
///     The sensor noise's seed.
///
/// Raises
/// ------
/// HafcError
///     A node id out of range, or a configuration the core refuses.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct VirtualDrive {
    node: Node,
    app: Box<DriveApp>,
}

#[pymethods]
impl VirtualDrive {
    #[new]
    #[pyo3(signature = (testbed=None, node_id=5, seed=1))]
    fn new(py: Python<'_>, testbed: Option<&Testbed>, node_id: u8, seed: u64) -> PyResult<Self> {
        if !(1..=127).contains(&node_id) {
            return Err(HafcError::new_err(format!(
                "node_id: must be 1 to 127, got {node_id}"
            )));
        }
        let tbo = testbed_or_default(testbed);
        let tb = tbo.inner.clone();
        let map = crate::testbed::identified(py, &tbo)?;
        let cfg = hafc_sim::control::setup::axis(&tb, Scheme::Hybrid, &map).map_err(sim_err)?;
        let (axis, stream) = cfg
            .try_build_recommended_stream::<AnyScheme, CAPACITY>()
            .map_err(core_err)?;
        let rig = Rig::new(&tb, seed);
        let st = axis.state(rig.state().theta_m);
        let sst = Box::new(stream.state(rig.state().theta_l));
        Ok(VirtualDrive {
            node: Node::new(node_id),
            app: Box::new(DriveApp {
                bus: BusDrive::new(&cfg, stream.config(), tb.sensors.encoder_counts, 1),
                rig,
                axis,
                st,
                stream,
                sst,
                theta_l_hat: 0.0,
                map,
                encoder_dead: false,
                rejected_run: 0,
                health: [0; 4],
                trace: Trace::default(),
            }),
        })
    }

    /// The drive's electronic data sheet (CiA 306), generated from the
    /// object dictionary it serves: what a master loads
    /// (:func:`hafc.fieldbus.eds_path` writes it to a file).
    ///
    /// Returns
    /// -------
    /// str
    #[staticmethod]
    fn eds() -> String {
        let mut text = String::new();
        crate::od::write_eds(&mut text).expect("a String takes any text");
        text
    }

    /// Initialisation complete: the boot-up frame.
    ///
    /// Returns
    /// -------
    /// list of (int, bytes)
    ///     The frames to send: ``(cob_id, data)``.
    fn boot(&mut self) -> Frames {
        let mut out = Vec::new();
        self.node.boot(&mut |c, d| out.push((c, d.to_vec())));
        out
    }

    /// One frame from the bus.
    ///
    /// Parameters
    /// ----------
    /// cob_id : int
    ///     Its 11-bit identifier.
    /// data : bytes
    ///     Its data, at most 8 bytes.
    ///
    /// Returns
    /// -------
    /// list of (int, bytes)
    ///     The frames the drive answers with.
    fn receive(&mut self, cob_id: u16, data: &[u8]) -> Frames {
        let mut out = Vec::new();
        let mut send = |c: u16, d: &[u8]| out.push((c, d.to_vec()));
        self.node.on_frame(&mut *self.app, cob_id, data, &mut send);
        // a fault, or its reset, is announced (error register bit 0: generic)
        if let Some(code) = self.app.bus.emergency() {
            self.node.emergency(code, u8::from(code != 0), &mut send);
        }
        out
    }

    /// Simulates a dead motor encoder (``True``) or its repair: the drive
    /// rejects the readings and, after a few in a row, faults (0x7305).
    ///
    /// Parameters
    /// ----------
    /// dead : bool
    fn fail_encoder(&mut self, dead: bool) {
        self.app.encoder_dead = dead;
    }

    /// ``ms`` milliseconds of bus time passed.
    ///
    /// Parameters
    /// ----------
    /// ms : int
    ///
    /// Returns
    /// -------
    /// list of (int, bytes)
    ///     The heartbeat when it is due.
    fn tick(&mut self, ms: u32) -> Frames {
        let mut out = Vec::new();
        self.node.tick(ms, &mut |c, d| out.push((c, d.to_vec())));
        out
    }

    /// The CiA 402 state, as a master names it (``"OPERATION ENABLED"``).
    #[getter]
    fn state(&self) -> &'static str {
        match self.app.bus.profile().state() {
            State::NotReadyToSwitchOn => "NOT READY TO SWITCH ON",
            State::SwitchOnDisabled => "SWITCH ON DISABLED",
            State::ReadyToSwitchOn => "READY TO SWITCH ON",
            State::SwitchedOn => "SWITCHED ON",
            State::OperationEnabled => "OPERATION ENABLED",
            State::QuickStopActive => "QUICK STOP ACTIVE",
            State::FaultReactionActive => "FAULT REACTION ACTIVE",
            State::Fault => "FAULT",
        }
    }

    /// The node's NMT state (``"PRE-OPERATIONAL"``, ``"OPERATIONAL"``, ...).
    #[getter]
    fn nmt(&self) -> &'static str {
        match self.node.nmt() {
            Nmt::Initialising => "INITIALISING",
            Nmt::PreOperational => "PRE-OPERATIONAL",
            Nmt::Operational => "OPERATIONAL",
            Nmt::Stopped => "STOPPED",
        }
    }

    /// The friction map in effect (motor side): ``fc``, ``fs``, ``vs``,
    /// ``sigma2``, ``offset``.
    #[getter]
    fn friction_map(&self) -> std::collections::BTreeMap<&'static str, f64> {
        let m = &self.app.map;
        [
            ("fc", m.fc),
            ("fs", m.fs),
            ("vs", m.vs),
            ("sigma2", m.sigma2),
            ("offset", m.offset),
        ]
        .into_iter()
        .collect()
    }

    /// What the drive executed, one value per cycle since the last call
    /// (the most recent 4,194,304 cycles at most), as numpy arrays:
    /// ``reference`` (the executed load reference, rad), ``theta_l`` (the
    /// true load angle, rad) and ``mode`` (the supervisor's: 0 q0, 1 q1).
    ///
    /// Returns
    /// -------
    /// dict
    fn trace<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let t = std::mem::take(&mut self.app.trace);
        let d = pyo3::types::PyDict::new(py);
        d.set_item("reference", numpy::PyArray1::from_vec(py, t.reference))?;
        d.set_item("theta_l", numpy::PyArray1::from_vec(py, t.theta_l))?;
        d.set_item("mode", numpy::PyArray1::from_vec(py, t.mode))?;
        Ok(d)
    }

    /// The true load angle, rad.
    #[getter]
    fn load_angle(&self) -> f64 {
        self.app.rig.state().theta_l
    }

    /// The drive's look-ahead, cycles: a target position received at a SYNC
    /// is executed this many cycles later (the stream's depth, chosen from
    /// the compensator's lead as the testbed's runs choose it).
    #[getter]
    fn depth(&self) -> u32 {
        self.app.stream.depth()
    }

    /// The motor's rated torque (0x6076), N m: the unit of the torque
    /// offset (0x60B2) and of the target torque (0x6071) is its thousandth.
    #[getter]
    fn rated_torque(&self) -> f64 {
        self.app.bus.rated()
    }

    /// Motor encoder increments per load-side radian.
    #[getter]
    fn increments_per_rad(&self) -> f64 {
        self.app.bus.increments_per_rad()
    }
}
