//! The drive application behind the CANopen node ([`crate::canopen`]):
//! the CiA 402 profile ([`crate::cia402`]), the objects of the drive's
//! dictionary that are values of the control loop, the parameters written
//! over the bus, and the exchange with the control loop. Board-independent
//! and generic over the float type, so that a board's firmware (`f32`) and
//! the virtual drive on the host (`f64`, `hafc.VirtualDrive`) run the same
//! application.
//!
//! The exchange, in the two contexts a drive has:
//! - the fieldbus (each frame, through the node): the RPDO's controlword,
//!   target position and torque offset go to the profile; at each SYNC
//!   [`BusDrive::sync`] makes them the cycle's [`Next`] setpoint (a
//!   missed one when no RPDO came, the quick stop's hold);
//! - the control loop (each sample): [`BusDrive::cycle`] hands the next
//!   setpoint over with the torque command the profile allows, and after
//!   the sample [`BusDrive::report`] takes the loop's values (for the TPDO
//!   and the SDO reads) and its fault, and the profile takes the
//!   transitions it takes by itself. A configuration written over the bus is
//!   built when it is written ([`BusDrive::write_object`]; refused with an
//!   SDO abort code if it does not build) and handed to the loop by
//!   [`BusDrive::reconfigured`] at the next execution boundary or at rest.
//!
//! Units, as the dictionary's ([`crate::od`]): positions in motor encoder
//! increments, torques in thousandths of the rated torque, which this drive
//! takes to be its torque limit (the configuration's `u_max`, 0x6076 in
//! mN m).

use crate::cia402::{self, Drive402, State};
use hafc_core::compensator::{SnapshotKey, SNAPSHOT_BYTES};
use hafc_core::{
    Axis, AxisConfig, Motion, Real, Schemes, Setpoint, Stream, StreamConfig, StreamState,
};

/// The position window of the statusword's target reached (bit 10),
/// motor encoder increments.
pub const POSITION_WINDOW: i32 = 50;

/// The load-side speed below which the motor counts as at rest (the quick
/// stop and the fault reaction complete), rad/s.
pub const REST_SPEED: f64 = 0.05;

/// The supervisor's task object (0x2002:2) for a motion without a task.
pub const NO_TASK: u16 = 0xFFFF;

/// The motion of the coming sample, from the bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Next<T> {
    /// The setpoint of a fresh RPDO, for `Stream::push`.
    Setpoint(Setpoint<T>),
    /// No fresh RPDO (or no SYNC) for this cycle: `Stream::missed`.
    Missed,
    /// The quick stop: hold the load where it is (push its estimate).
    Hold,
}

/// What the profile lets the drive apply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command<T> {
    /// No torque: the power stage is off.
    Off,
    /// The axis's torque (cyclic synchronous position, the quick stop).
    Axis,
    /// Cyclic synchronous torque: the target torque (0x6071), N m.
    Torque(T),
}

impl<T: Real> Command<T> {
    /// The torque to apply when the axis commands `u`: `None` with the
    /// power stage off.
    pub fn apply(self, u: T) -> Option<T> {
        match self {
            Command::Off => None,
            Command::Axis => Some(u),
            Command::Torque(t) => Some(t),
        }
    }
}

/// One control sample's instructions from the bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cycle<T> {
    /// The motion to take.
    pub next: Next<T>,
    /// The drive function was just enabled: the setpoint stream starts
    /// again from where the load stands (`Stream::state(thhat_l)`).
    pub restart: bool,
    /// The torque to apply.
    pub command: Command<T>,
    /// A fault reset was taken: a tripped loop may be re-armed.
    pub clear_trip: bool,
}

/// The control loop's values after a sample, for the TPDO and the SDO
/// reads, and its fault.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actual<T> {
    /// Motor encoder angle, rad (motor side).
    pub theta_m: T,
    /// Motor speed estimate, rad/s.
    pub omega_m: T,
    /// Torque applied, N m (motor side).
    pub u: T,
    /// Load angle estimate `thhat_l`, rad.
    pub theta_l_hat: T,
    /// Friction estimate `Fhat`, N m.
    pub f_hat: T,
    /// The observer's parameters `Khat`.
    pub k_hat: [T; 3],
    /// The supervisor's mode (0 `q0`, 1 `q1`).
    pub mode: u8,
    /// The task of the sample's motion ([`NO_TASK`] for a motion without
    /// one).
    pub task: u16,
    /// Sensor health: encoder readings rejected, gyro and gravity angle
    /// readings gated, torque saturations (counted since start-up).
    pub health: [u32; 4],
    /// A fault of the loop (`cia402::ERROR_ENCODER`, ...), or none.
    pub fault: Option<u16>,
}

/// The learned state a drive keeps (its control loop's, or an axis and its
/// state): what the learned-state record object (0x2004) reads and writes.
pub trait Learned {
    /// The record of the learned state (`Axis::snapshot`).
    fn snapshot(&self, key: &SnapshotKey) -> [u8; SNAPSHOT_BYTES];
    /// Resumes from `record` (`Axis::restore`, checked as it checks it), or
    /// why not; the state is then unchanged.
    fn restore(&mut self, record: &[u8], key: &SnapshotKey) -> Result<(), hafc_core::Error>;
}

/// The drive application of one axis of `T`, schemes `S`, its setpoint
/// stream holding `N` setpoints.
#[derive(Debug, Clone)]
pub struct BusDrive<T: Real, S: Schemes, const N: usize> {
    profile: Drive402,
    /// The configuration last written (in effect, or pending).
    config: AxisConfig<T>,
    /// The stream the loop runs (kept when the axis is rebuilt).
    stream: StreamConfig,
    /// Built from `config`, waiting for the next execution boundary.
    pending: Option<Axis<T, S>>,
    identity: u32,
    key: SnapshotKey,
    /// Motor encoder increments per motor radian; the gear ratio.
    increments: T,
    n: T,
    next: Next<T>,
    actual: Actual<T>,
    /// The error code last announced by an emergency message.
    announced: u16,
    cleared: bool,
    was_running: bool,
}

impl<T: Real, S: Schemes, const N: usize> BusDrive<T, S, N> {
    /// The application of an axis built from `config` with the stream
    /// `stream` (as the loop built it), a motor encoder of `counts_per_rev`
    /// increments per revolution, and the drive's `identity` in its
    /// learned-state records. The profile is initialised (Switch on
    /// disabled).
    pub fn new(
        config: &AxisConfig<T>,
        stream: StreamConfig,
        counts_per_rev: u32,
        identity: u32,
    ) -> Self {
        let mut profile = Drive402::new();
        profile.advance(true);
        BusDrive {
            profile,
            config: *config,
            stream,
            pending: None,
            identity,
            key: config.compensator.snapshot_key(identity),
            increments: T::of_u32(counts_per_rev) / T::two_pi(),
            n: config.compensator.joint.n,
            next: Next::Missed,
            actual: Actual::default(),
            announced: 0,
            cleared: false,
            was_running: false,
        }
    }

    /// The profile.
    pub fn profile(&self) -> &Drive402 {
        &self.profile
    }

    /// The configuration last written over the bus (or the one built at
    /// start-up).
    pub fn config(&self) -> &AxisConfig<T> {
        &self.config
    }

    /// What the learned-state record of the axis in effect is tied to.
    pub fn key(&self) -> &SnapshotKey {
        &self.key
    }

    /// The loop's values after the last sample.
    pub fn actual(&self) -> &Actual<T> {
        &self.actual
    }

    /// The rated torque (0x6076): the axis's torque limit, N m.
    pub fn rated(&self) -> T {
        self.config.compensator.controller.u_max
    }

    /// Motor encoder increments per load-side radian (the unit of the
    /// target position 0x607A and the load position 0x60E4).
    pub fn increments_per_rad(&self) -> T {
        self.increments * self.n
    }

    fn per_mille(&self, torque: T) -> i16 {
        let x = (torque / self.rated() * T::of(1e3)).round().to_f32();
        x.clamp(-32768.0, 32767.0) as i16
    }

    fn torque(&self, per_mille: i16) -> T {
        T::of_i32(i32::from(per_mille)) * T::of(1e-3) * self.rated()
    }

    /// A SYNC (`fresh`: an RPDO came since the last): the coming sample's
    /// setpoint from the RPDO's target position, torque offset and task bits.
    pub fn sync(&mut self, fresh: bool) {
        let p = &self.profile;
        self.next = match p.state() {
            State::OperationEnabled if fresh => {
                let (task, starts) = p.setpoint_task();
                let position = T::of_i32(p.target_position()) / self.increments_per_rad();
                let sp = Setpoint {
                    torque: self.torque(p.torque_offset()),
                    ..Setpoint::position(position)
                };
                Next::Setpoint(sp.of_task(task, starts))
            }
            State::QuickStopActive => Next::Hold,
            _ => Next::Missed,
        };
    }

    /// The control sample's instructions: the motion since the last SYNC
    /// (taken: a second sample before the next SYNC has a missed one) and
    /// the torque the profile allows.
    pub fn cycle(&mut self) -> Cycle<T> {
        let running = self.profile.state() == State::OperationEnabled;
        let restart = running && !self.was_running;
        self.was_running = running;
        let next = core::mem::replace(&mut self.next, Next::Missed);
        let command = match (self.profile.torque_enabled(), self.profile.mode()) {
            (false, _) => Command::Off,
            (true, cia402::CYCLIC_SYNCHRONOUS_TORQUE) => {
                let limit = self.rated();
                let t = self.torque(self.profile.target_torque());
                Command::Torque(if t > limit {
                    limit
                } else if t < -limit {
                    -limit
                } else {
                    t
                })
            }
            (true, _) => Command::Axis,
        };
        Cycle {
            next,
            restart,
            command,
            clear_trip: core::mem::take(&mut self.cleared),
        }
    }

    /// [`Self::cycle`] on the loop's setpoint stream: the cycle's setpoint
    /// pushed (a refused one extrapolated instead), the stream started
    /// again at the load estimate `theta_l_hat` when the drive function was
    /// just enabled, and the sample's motion.
    pub fn motion(
        &mut self,
        stream: &Stream<T, N>,
        buffer: &mut StreamState<T, N>,
        theta_l_hat: T,
    ) -> (Motion<T>, Cycle<T>) {
        let c = self.cycle();
        if c.restart {
            *buffer = stream.state(theta_l_hat);
        }
        match c.next {
            Next::Setpoint(sp) => {
                if stream.push(buffer, &sp).is_err() {
                    stream.missed(buffer);
                }
            }
            Next::Missed => stream.missed(buffer),
            Next::Hold => {
                let _ = stream.push(buffer, &Setpoint::position(theta_l_hat));
            }
        }
        (stream.next(buffer).0, c)
    }

    /// After the sample: the loop's values, its fault (the profile's fault
    /// reaction, transition 13), and the transitions the profile takes by
    /// itself once the motor is at rest (12, 14).
    pub fn report(&mut self, actual: Actual<T>) {
        if let Some(code) = actual.fault {
            self.profile.fault(code);
        }
        let theta_m = if actual.theta_m.finite() {
            actual.theta_m
        } else {
            self.actual.theta_m
        };
        self.actual = Actual { theta_m, ..actual };
        let rest = actual.omega_m.abs() < T::of(REST_SPEED) * self.n;
        let stopped = rest
            && (!self.profile.torque_enabled() || self.profile.state() == State::QuickStopActive);
        self.profile.advance(stopped);
    }

    /// The axis written over the bus, for the loop to take now: at an
    /// execution boundary (`boundary`) or with the torque off. Its learned
    /// state starts again from the new configuration (a record of the old
    /// one does not restore into it).
    pub fn reconfigured(&mut self, boundary: bool) -> Option<Axis<T, S>> {
        if boundary || !self.profile.torque_enabled() {
            let axis = self.pending.take()?;
            self.key = self.config.compensator.snapshot_key(self.identity);
            Some(axis)
        } else {
            None
        }
    }

    /// The error code to announce by an emergency message (EMCY, with the
    /// error register's generic bit), once: a new fault, or 0 after its
    /// reset.
    pub fn emergency(&mut self) -> Option<u16> {
        let code = self.profile.error_code();
        (code != self.announced).then(|| {
            self.announced = code;
            code
        })
    }

    fn position(&self) -> i32 {
        (self.actual.theta_m * self.increments).round().to_f32() as i32
    }

    /// Reads one of the application's objects into `buf` (at least 4
    /// bytes): its length or the SDO abort code; `None` for an object that
    /// is not the application's (the learned-state record, which the board
    /// reads from its loop).
    pub fn read_object(&self, index: u16, sub: u8, buf: &mut [u8]) -> Option<Result<usize, u32>> {
        let reached = index == 0x6041
            && (self.position() - self.profile.target_position()).abs() < POSITION_WINDOW;
        if let Some(n) = self.profile.read_object(index, sub, buf, reached) {
            return Some(Ok(n));
        }
        let mut put = |b: &[u8]| {
            buf[..b.len()].copy_from_slice(b);
            Some(Ok(b.len()))
        };
        let a = &self.actual;
        let real = |x: T| x.to_f32().to_le_bytes();
        let c = &self.config.compensator;
        match (index, sub) {
            (0x6064, 0) => put(&self.position().to_le_bytes()),
            (0x606C, 0) => {
                let v = (a.omega_m * self.increments).round().to_f32() as i32;
                put(&v.to_le_bytes())
            }
            (0x6076, 0) => {
                let mnm = (self.rated() * T::of(1e3)).round().to_f32() as u32;
                put(&mnm.to_le_bytes())
            }
            (0x6077, 0) => put(&self.per_mille(a.u).to_le_bytes()),
            (0x60E4, 1) => {
                let p = (a.theta_l_hat * self.increments_per_rad()).round().to_f32() as i32;
                put(&p.to_le_bytes())
            }
            (0x2000, 0) => put(&real(a.f_hat)),
            (0x2001, k @ 1..=3) => put(&real(a.k_hat[usize::from(k) - 1])),
            (0x2002, 1) => put(&[a.mode]),
            (0x2002, 2) => put(&a.task.to_le_bytes()),
            (0x2003, k @ 1..=4) => put(&a.health[usize::from(k) - 1].to_le_bytes()),
            (0x2010, k @ 1..=5) => {
                let m = c.friction_map();
                put(&real(
                    [m.fc, m.fs, m.vs, m.sigma2, m.offset][usize::from(k) - 1],
                ))
            }
            (0x2011, 1) => put(&real(c.controller.k_p)),
            (0x2011, 2) => put(&real(c.controller.k_v)),
            (0x2011, 3) => put(&real(c.controller.k_i)),
            _ => None,
        }
    }

    /// Reads the learned-state record object (0x2004) of `learned` into
    /// `buf` (the record's bytes): `None` for any other object.
    pub fn read_record(
        &self,
        index: u16,
        sub: u8,
        learned: &impl Learned,
        buf: &mut [u8],
    ) -> Option<Result<usize, u32>> {
        ((index, sub) == (0x2004, 0)).then(|| {
            let record = learned.snapshot(&self.key);
            buf[..record.len()].copy_from_slice(&record);
            Ok(record.len())
        })
    }

    /// Writes the learned-state record object (0x2004) into `learned`: at
    /// rest only (else refused as not available in the present state), a
    /// record `restore` refuses (another configuration or drive, corrupted)
    /// with 0x06090030; `None` for any other object.
    pub fn write_record(
        &self,
        index: u16,
        sub: u8,
        learned: &mut impl Learned,
        data: &[u8],
    ) -> Option<Result<(), u32>> {
        ((index, sub) == (0x2004, 0)).then(|| {
            if self.profile.torque_enabled() {
                return Err(crate::canopen::abort::STATE);
            }
            learned
                .restore(data, &self.key)
                .map_err(|_| cia402::ABORT_VALUE_RANGE)
        })
    }

    /// Writes one of the application's objects: whether it was taken (the
    /// SDO abort code of a refusal); `None` for an object that is not the
    /// application's. A friction map value (0x2010) or a gain (0x2011) is
    /// validated by building the axis it gives (refused with 0x06090030,
    /// the value out of range), and takes effect through
    /// [`Self::reconfigured`].
    pub fn write_object(&mut self, index: u16, sub: u8, data: &[u8]) -> Option<Result<(), u32>> {
        if index == 0x6040 {
            let fault = self.profile.state() == State::Fault;
            let r = self.profile.write_object(index, sub, data);
            self.cleared |= fault && self.profile.state() != State::Fault;
            return r;
        }
        if let Some(r) = self.profile.write_object(index, sub, data) {
            return Some(r);
        }
        let x = match data {
            [a, b, c, d] => T::of_f32(f32::from_le_bytes([*a, *b, *c, *d])),
            _ => return None,
        };
        let mut config = self.config;
        let c = &mut config.compensator;
        let mut map = c.friction_map();
        match (index, sub) {
            (0x2010, 1) => map.fc = x,
            (0x2010, 2) => map.fs = x,
            (0x2010, 3) => map.vs = x,
            (0x2010, 4) => map.sigma2 = x,
            (0x2010, 5) => map.offset = x,
            (0x2011, 1) => c.controller.k_p = x,
            (0x2011, 2) => c.controller.k_v = x,
            (0x2011, 3) => c.controller.k_i = x,
            _ => return None,
        }
        c.set_friction_map(&map);
        Some(match config.try_build_streamed::<S, N>(&self.stream) {
            Ok((axis, _)) => {
                self.config = config;
                self.pending = Some(axis);
                Ok(())
            }
            Err(_) => Err(cia402::ABORT_VALUE_RANGE),
        })
    }
}

/// A drive without a learned-state record on the bus: every object the
/// application serves, the others refused as not available in the present
/// state. A board that stores records wraps it to serve 0x2004 from its
/// loop (`examples/stm32g474-rtic`).
impl<T: Real, S: Schemes, const N: usize> crate::canopen::Objects for BusDrive<T, S, N> {
    fn read(&mut self, index: u16, sub: u8, buf: &mut [u8]) -> Result<usize, u32> {
        self.read_object(index, sub, buf)
            .unwrap_or(Err(crate::canopen::abort::STATE))
    }

    fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
        self.write_object(index, sub, data)
            .unwrap_or(Err(crate::canopen::abort::STATE))
    }

    fn sync(&mut self, fresh: bool) {
        BusDrive::sync(self, fresh);
    }
}
