//! `hafc.VirtualDrive`: the testbed's plant, the drive's control loop and
//! its CANopen node as one simulated CiA 402 drive, frame in, frames out,
//! one control sample per SYNC (the bus's cycle is the drive's), so that an
//! independent master drives it over a virtual bus (`hafc.fieldbus`).

use crate::canopen::{abort, Nmt, Node, Objects};
use crate::cia402::{self, Drive402, State};
use crate::errors::{sim_err, HafcError};
use crate::testbed::{testbed_or_default, Testbed};
use hafc_core::compensator::SnapshotKey;
use hafc_core::{AnyScheme, Axis, AxisState, Scheme, Sensors, Setpoint, Stream, StreamState};
use hafc_sim::control::map::FrictionMap;
use hafc_sim::world::program::CAPACITY;
use hafc_sim::world::rig::Rig;
use hafc_sim::Testbed as SimTestbed;
use pyo3::prelude::*;

/// The drive behind the node: the CiA 402 profile, the axis with its
/// setpoint stream, and the plant.
struct DriveApp {
    profile: Drive402,
    rig: Rig,
    axis: Axis<f64, AnyScheme>,
    st: AxisState<f64>,
    stream: Stream<f64, CAPACITY>,
    sst: Box<StreamState<f64, CAPACITY>>,
    /// Motor encoder increments per motor radian.
    increments: f64,
    n: f64,
    rated_mnm: u32,
    u: f64,
    theta_l_hat: f64,
    f_hat: f64,
    k_hat: [f64; 3],
    was_running: bool,
    /// What the learned-state record is tied to.
    key: SnapshotKey,
    /// The motor encoder reads nothing (a simulated encoder fault).
    encoder_dead: bool,
    /// Samples rejected in a row.
    rejected_run: u32,
    /// The testbed and the friction map the axis is built from.
    tb: SimTestbed,
    map: FrictionMap,
    /// Written over the bus, validated, waiting for the next execution
    /// boundary (or for the drive to be at rest).
    pending: Option<(SimTestbed, FrictionMap)>,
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

/// The drive's axis, its stream and its record key for the testbed `tb`
/// and the friction map `map` (the setup every testbed run uses).
type Built = (Axis<f64, AnyScheme>, Stream<f64, CAPACITY>, SnapshotKey);

fn build(tb: &SimTestbed, map: &FrictionMap) -> Result<Built, hafc_sim::SimError> {
    let cfg = hafc_sim::control::setup::axis(tb, Scheme::Hybrid, map)?;
    let (axis, stream) = cfg.try_build_recommended_stream::<AnyScheme, CAPACITY>()?;
    Ok((axis, stream, cfg.compensator.snapshot_key(1)))
}

impl DriveApp {
    /// A load-side angle, rad, in motor encoder increments.
    fn to_increments(&self, theta_l: f64) -> i32 {
        (theta_l * self.n * self.increments).round() as i32
    }

    fn rated(&self) -> f64 {
        f64::from(self.rated_mnm) * 1e-3
    }

    /// The configuration written over the bus takes effect: the axis is
    /// rebuilt from it, its learned state started again from the new map
    /// (a record of the old configuration does not restore into the new).
    fn apply_pending(&mut self) {
        if let Some((tb, map)) = self.pending.take() {
            if let Ok((axis, stream, key)) = build(&tb, &map) {
                let theta_m = self.rig.state().theta_m;
                self.axis = axis;
                self.stream = stream;
                self.key = key;
                self.st = self.axis.state(theta_m);
                *self.sst = self.stream.state(self.theta_l_hat);
                (self.tb, self.map) = (tb, map);
            }
        }
    }

    /// A parameter written over the bus: validated now (the axis it gives
    /// must build), in effect at the next execution boundary.
    fn write_parameter(&mut self, index: u16, sub: u8, x: f32) -> Result<(), u32> {
        let (mut tb, mut map) = self.pending.clone().unwrap_or((self.tb.clone(), self.map));
        let x = f64::from(x);
        match (index, sub) {
            (0x2010, 1) => map.fc = x,
            (0x2010, 2) => map.fs = x,
            (0x2010, 3) => map.vs = x,
            (0x2010, 4) => map.sigma2 = x,
            (0x2010, 5) => map.offset = x,
            (0x2011, 1) => tb.controller.k_p = x,
            (0x2011, 2) => tb.controller.k_v = x,
            (0x2011, 3) => tb.controller.k_i = x,
            _ => return Err(abort::STATE),
        }
        build(&tb, &map).map_err(|_| cia402::ABORT_VALUE_RANGE)?;
        self.pending = Some((tb, map));
        Ok(())
    }

    /// The parameter's value: the one written last (pending or in effect).
    fn parameter(&self, index: u16, sub: u8) -> Option<f32> {
        let (tb, map) = match &self.pending {
            Some((tb, map)) => (tb, map),
            None => (&self.tb, &self.map),
        };
        let x = match (index, sub) {
            (0x2010, 1) => map.fc,
            (0x2010, 2) => map.fs,
            (0x2010, 3) => map.vs,
            (0x2010, 4) => map.sigma2,
            (0x2010, 5) => map.offset,
            (0x2011, 1) => tb.controller.k_p,
            (0x2011, 2) => tb.controller.k_v,
            (0x2011, 3) => tb.controller.k_i,
            _ => return None,
        };
        Some(x as f32)
    }

    /// One control sample.
    fn cycle(&mut self, fresh: bool) {
        let mut reading = self.rig.read();
        if self.encoder_dead {
            reading.encoder_m = f64::NAN;
        }
        let running = self.profile.state() == State::OperationEnabled;
        let holding = self.profile.state() == State::QuickStopActive;
        if running && !self.was_running {
            // enabled: the stream starts from where the load stands
            *self.sst = self.stream.state(self.theta_l_hat);
        }
        self.was_running = running;
        if fresh && running {
            let (task, starts) = self.profile.setpoint_task();
            let sp = Setpoint {
                torque: f64::from(self.profile.torque_offset()) * 1e-3 * self.rated(),
                ..Setpoint::position(
                    f64::from(self.profile.target_position()) / (self.n * self.increments),
                )
            }
            .of_task(task, starts);
            if self.stream.push(&mut self.sst, &sp).is_err() {
                self.stream.missed(&mut self.sst);
            }
        } else if holding {
            // the quick stop: the axis holds the load where it is
            let here = self.theta_l_hat;
            let _ = self.stream.push(&mut self.sst, &Setpoint::position(here));
        } else {
            self.stream.missed(&mut self.sst);
        }
        let (motion, _) = self.stream.next(&mut self.sst);
        let sensors = Sensors {
            theta_m: reading.encoder_m,
            gyro: reading.gyro,
            accel_plus: reading.accel_plus,
            accel_minus: reading.accel_minus,
            theta_l: None,
        };
        let out = self.axis.step_motion(&mut self.st, &sensors, &motion);
        if self.pending.is_some() && (out.end.is_some() || !self.profile.torque_enabled()) {
            self.apply_pending();
        }
        self.rejected_run = if out.compensator.flags.rejected {
            self.rejected_run + 1
        } else {
            0
        };
        if self.rejected_run >= TRIP_AFTER {
            // the fault reaction: torque off, Fault until a fault reset
            self.profile.fault(cia402::ERROR_ENCODER);
        }
        self.trace.push(
            motion.reference.theta,
            self.rig.state().theta_l,
            self.st.compensator.supervisor.mode as u8,
        );
        self.theta_l_hat = out.theta_l_hat;
        self.f_hat = out.compensator.f_hat;
        let cs = &self.st.compensator;
        self.k_hat = cs.feedforward.k_hat.into();
        self.u = match (self.profile.torque_enabled(), self.profile.mode()) {
            (false, _) => 0.0,
            (true, cia402::CYCLIC_SYNCHRONOUS_TORQUE) => {
                f64::from(self.profile.target_torque()) * 1e-3 * self.rated()
            }
            (true, _) => out.compensator.u,
        };
        self.rig.actuate(self.u);
        self.rig.advance();
        let stopped = self.rig.state().omega_m.abs() < 0.05 * self.n
            && !self.profile.torque_enabled()
            || self.profile.state() == State::QuickStopActive
                && self.rig.state().omega_m.abs() < 1.0;
        self.profile.advance(stopped);
    }
}

fn bytes<const K: usize>(buf: &mut [u8], b: [u8; K]) -> Result<usize, u32> {
    buf[..K].copy_from_slice(&b);
    Ok(K)
}

impl Objects for DriveApp {
    fn read(&mut self, index: u16, sub: u8, buf: &mut [u8]) -> Result<usize, u32> {
        let s = self.rig.state();
        let position = (s.theta_m * self.increments).round() as i32;
        let reached = (position - self.profile.target_position()).abs() < 50;
        if let Some(n) = self.profile.read_object(index, sub, buf, reached) {
            return Ok(n);
        }
        match (index, sub) {
            (0x6064, 0) => bytes(buf, position.to_le_bytes()),
            (0x606C, 0) => bytes(
                buf,
                ((s.omega_m * self.increments).round() as i32).to_le_bytes(),
            ),
            (0x6076, 0) => bytes(buf, self.rated_mnm.to_le_bytes()),
            (0x6077, 0) => bytes(
                buf,
                ((self.u / self.rated() * 1e3).round() as i16).to_le_bytes(),
            ),
            (0x60E4, 1) => bytes(buf, self.to_increments(self.theta_l_hat).to_le_bytes()),
            (0x2000, 0) => bytes(buf, (self.f_hat as f32).to_le_bytes()),
            (0x2001, k @ 1..=3) => {
                bytes(buf, (self.k_hat[usize::from(k) - 1] as f32).to_le_bytes())
            }
            (0x2002, 1) => bytes(buf, [self.st.compensator.supervisor.mode as u8]),
            (0x2004, 0) => {
                let record = self.axis.snapshot(&self.st, &self.key);
                buf[..record.len()].copy_from_slice(&record);
                Ok(record.len())
            }
            (0x2010 | 0x2011, _) => match self.parameter(index, sub) {
                Some(x) => bytes(buf, x.to_le_bytes()),
                None => Err(abort::STATE),
            },
            _ => Err(abort::STATE),
        }
    }

    fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
        if let Some(r) = self.profile.write_object(index, sub, data) {
            return r;
        }
        match (index, sub) {
            // a learned-state record, at rest only, checked as restore
            // checks it (configuration, identity, version, checksum)
            (0x2004, 0) if self.profile.torque_enabled() => return Err(abort::STATE),
            (0x2010 | 0x2011, _) => self.write_parameter(
                index,
                sub,
                f32::from_le_bytes([data[0], data[1], data[2], data[3]]),
            )?,
            (0x2004, 0) => {
                self.st = self
                    .axis
                    .restore(data, &self.key, self.rig.state().theta_m)
                    .map_err(|_| cia402::ABORT_VALUE_RANGE)?;
            }
            _ => return Err(abort::STATE),
        }
        Ok(())
    }

    fn sync(&mut self, fresh: bool) {
        self.cycle(fresh);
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
        let (axis, stream, key) = build(&tb, &map).map_err(sim_err)?;
        let rig = Rig::new(&tb, seed);
        let st = axis.state(rig.state().theta_m);
        let sst = Box::new(stream.state(rig.state().theta_l));
        let mut profile = Drive402::new();
        profile.advance(true);
        Ok(VirtualDrive {
            node: Node::new(node_id),
            app: Box::new(DriveApp {
                profile,
                rig,
                axis,
                st,
                stream,
                sst,
                increments: f64::from(tb.sensors.encoder_counts) / (2.0 * std::f64::consts::PI),
                n: tb.drive.n,
                rated_mnm: (tb.drive.u_max * 1e3).round() as u32,
                u: 0.0,
                theta_l_hat: 0.0,
                f_hat: 0.0,
                k_hat: [0.0; 3],
                was_running: false,
                key,
                encoder_dead: false,
                rejected_run: 0,
                tb,
                map,
                pending: None,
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
        let code = self.app.profile.error_code();
        let mut send = |c: u16, d: &[u8]| out.push((c, d.to_vec()));
        self.node.on_frame(&mut *self.app, cob_id, data, &mut send);
        // a fault, or its reset, is announced (error register bit 0: generic)
        let now = self.app.profile.error_code();
        if now != code {
            self.node.emergency(now, u8::from(now != 0), &mut send);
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
        match self.app.profile.state() {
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
        self.app.rated()
    }

    /// Motor encoder increments per load-side radian.
    #[getter]
    fn increments_per_rad(&self) -> f64 {
        self.app.increments * self.app.n
    }
}
