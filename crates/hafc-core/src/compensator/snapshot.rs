//! What the compensator has learned, as a fixed-size record that survives a
//! power cycle (flash, EEPROM): [`Compensator::snapshot`] and
//! [`Compensator::restore`].
//!
//! # What is kept
//! The learned friction (`Khat` and `muhat` of FF-A and of FB-A, `rhat_l`),
//! the payload estimates `Jlhat` and `Ghat` and the
//! supervisor's states (the running task's and the table's: mode, `Theta_m`
//! history, level, motion signature). Not kept: what describes the motion
//! at the instant of the snapshot (the observers' internal states `zhat`, the
//! integrator of (11), F1's filter, the execution in progress), which a
//! drive switched on at rest starts from zero; the execution interrupted by
//! the power cycle is discarded. After a restore the drive resumes in the
//! mode it was in, with the friction it had learned, instead of `q0` at
//! half the identified friction.
//!
//! # The record ([`SNAPSHOT_BYTES`] bytes, little-endian)
//! | offset | field |
//! |---:|---|
//! | 0 | magic `"HAFC"` |
//! | 4 | version (`u16`, [`SNAPSHOT_VERSION`]), scheme (`u8`), 0 |
//! | 8 | identity (`u32`, the drive's, e.g. its serial number and axis) |
//! | 12 | configuration fingerprint (`u32`, [`CompensatorConfig::fingerprint`]) |
//! | 16 | FF-A's `Khat`, FB-A's `Khat` (`6 x f32`), `rhat_l` (`f32`) |
//! | 44 | FF-A's `muhat`, FB-A's `muhat` (`2 x f32`, the load-torque term (7a)) |
//! | 52 | `Jlhat` (`f32`, the payload estimate (9a)) |
//! | 56 | `Ghat` (`2 x f32`, the payload's gravity torque (9b)) |
//! | 64 | the table's clock (`u32`) |
//! | 68 | 9 supervisor entries of 40 bytes: the running task's, then the table's 8 |
//! | 428 | CRC-32 (ISO-HDLC) of bytes 0 to 427 |
//!
//! An entry: flags (`u8`: bit 0 present/tracked, 1 degraded, 2 last
//! `Theta_m`, 3 the one before, 4 level, 5 signature), mode (`u8`), task
//! (`u16`), executions in the mode, executions, last run (`u32` each), the
//! last `Theta_m`, the one before, the level (`f32` each), the signature's
//! samples (`u32`), mean and RMS (`f32`). Values are stored as `f32` for
//! every `T`, so a record written by an `f32` firmware and one written by an
//! `f64` host are the same format (an `f64` state is restored to `f32`
//! precision).
//!
//! # Refusals
//! A record is refused, with an [`Error`] that says why, when its length,
//! checksum, magic or version is wrong; when it was written for another
//! scheme, another identity or another configuration (any value of the
//! [`CompensatorConfig`] different: a record from another joint, or from
//! before a re-identification, must never be loaded); or when a value is
//! outside what the configuration allows (`Khat < 0`, `muhat < 0` or non-finite,
//! `Jlhat` outside the payload bounds, `|Ghat|` above `G_max` where it
//! adapts (where it does not, the configured `Ghat` is kept), `rhat_l`
//! outside `[0, N]`, a `Theta_m` negative or non-finite, a mode that does not
//! exist). The drive then starts from [`Compensator::state`], as without a
//! record. The CRC-32 detects every error of up to 3 bits and every burst
//! of up to 32 in the 428 bytes it covers. Versions 1 (without `muhat` and
//! `Jlhat`) and 2 (without `Ghat`) are refused as another version.

#[cfg(doc)]
use super::CompensatorConfig;
use super::{Compensator, CompensatorState, Schemes};
use crate::error::Error;
use crate::supervisor::{Mode, Signature, SupervisorState, TaskEntry, TASKS};
use crate::Real;
use nalgebra::Vector3;

pub(crate) const CRC: crc::Crc<u32, crc::NoTable> =
    crc::Crc::<u32, crc::NoTable>::new(&crc::CRC_32_ISO_HDLC);

/// The record's format version.
pub const SNAPSHOT_VERSION: u16 = 3;

const MAGIC: [u8; 4] = *b"HAFC";
const ENTRY: usize = 40;
const ENTRIES: usize = 1 + TASKS;
const BODY: usize = 68 + ENTRIES * ENTRY;

/// Bytes of a learned-state record.
pub const SNAPSHOT_BYTES: usize = BODY + 4;

/// What a record is tied to ([`CompensatorConfig::snapshot_key`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SnapshotKey {
    /// The drive's identity (a serial number, an axis index).
    pub identity: u32,
    /// The configuration's [`CompensatorConfig::fingerprint`].
    pub configuration: u32,
}

/// Writes little-endian values at a moving offset.
struct Writer<'a> {
    b: &'a mut [u8; SNAPSHOT_BYTES],
    at: usize,
}

impl Writer<'_> {
    fn bytes(&mut self, x: &[u8]) {
        self.b[self.at..self.at + x.len()].copy_from_slice(x);
        self.at += x.len();
    }
    fn u32(&mut self, x: u32) {
        self.bytes(&x.to_le_bytes());
    }
    fn real<T: Real>(&mut self, x: T) {
        self.bytes(&x.to_f32().to_le_bytes());
    }
}

/// Reads what [`Writer`] wrote.
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const K: usize>(&mut self) -> [u8; K] {
        let mut x = [0; K];
        x.copy_from_slice(&self.b[self.at..self.at + K]);
        self.at += K;
        x
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn real<T: Real>(&mut self) -> T {
        T::of_f32(f32::from_le_bytes(self.take()))
    }
}

fn put_entry<T: Real>(
    w: &mut Writer<'_>,
    present: bool,
    id: u16,
    s: &SupervisorState<T>,
    used: u32,
) {
    let flags = u8::from(present)
        | u8::from(s.degraded) << 1
        | u8::from(s.last_theta.is_some()) << 2
        | u8::from(s.before_last.is_some()) << 3
        | u8::from(s.level.is_some()) << 4
        | u8::from(s.signature.is_some()) << 5;
    w.bytes(&[flags, u8::from(s.mode == Mode::Q1)]);
    w.bytes(&id.to_le_bytes());
    w.u32(s.in_mode);
    w.u32(s.executions);
    w.u32(used);
    let z = T::zero();
    w.real(s.last_theta.unwrap_or(z));
    w.real(s.before_last.unwrap_or(z));
    w.real(s.level.unwrap_or(z));
    let sig = s.signature.unwrap_or_default();
    w.u32(sig.samples);
    w.real(sig.mean);
    w.real(sig.rms);
}

/// One entry: (present or tracked, task, state, last run).
fn get_entry<T: Real>(r: &mut Reader<'_>) -> Result<(bool, u16, SupervisorState<T>, u32), Error> {
    let flags = r.u8();
    let mode = match r.u8() {
        0 => Mode::Q0,
        1 => Mode::Q1,
        _ => return Err(Error::OutOfRange("snapshot.mode: not a mode")),
    };
    let id = r.u16();
    let (in_mode, executions, used) = (r.u32(), r.u32(), r.u32());
    let theta = |x: T| {
        if x.finite() && x >= T::zero() {
            Ok(x)
        } else {
            Err(Error::OutOfRange(
                "snapshot.theta_m: negative or non-finite",
            ))
        }
    };
    let bit = |k: u8| flags & (1 << k) != 0;
    let last = theta(r.real())?;
    let before = theta(r.real())?;
    let level = theta(r.real())?;
    let samples = r.u32();
    let (mean, rms): (T, T) = (r.real(), r.real());
    if !(mean.finite() && rms.finite()) {
        return Err(Error::NonFinite("snapshot.signature"));
    }
    let state = SupervisorState {
        mode,
        last_theta: bit(2).then_some(last),
        before_last: bit(3).then_some(before),
        level: bit(4).then_some(level),
        in_mode,
        degraded: bit(1),
        executions,
        signature: bit(5).then_some(Signature { samples, mean, rms }),
        ..SupervisorState::default()
    };
    Ok((bit(0), id, state, used))
}

impl<T: Real, S: Schemes> Compensator<T, S> {
    /// The learned part of `st` as a record for non-volatile memory, tied
    /// to `key` (the drive's identity and the configuration this
    /// compensator was built from, [`CompensatorConfig::snapshot_key`]). The
    /// record's layout and checks are in this module's source documentation
    /// (`src/compensator/snapshot.rs`).
    pub fn snapshot(&self, st: &CompensatorState<T>, key: &SnapshotKey) -> [u8; SNAPSHOT_BYTES] {
        let mut b = [0u8; SNAPSHOT_BYTES];
        let mut w = Writer { b: &mut b, at: 0 };
        w.bytes(&MAGIC);
        w.bytes(&SNAPSHOT_VERSION.to_le_bytes());
        w.bytes(&[self.scheme().index(), 0]);
        w.u32(key.identity);
        w.u32(key.configuration);
        for k in st.feedforward.k_hat.iter().chain(st.feedback.k_hat.iter()) {
            w.real(*k);
        }
        w.real(st.load.r_hat);
        w.real(st.feedforward.mu_hat);
        w.real(st.feedback.mu_hat);
        w.real(st.j_l_hat);
        w.real(st.g_hat[0]);
        w.real(st.g_hat[1]);
        w.u32(st.tasks.clock);
        put_entry(
            &mut w,
            st.task.is_some(),
            st.task.unwrap_or(0),
            &st.supervisor,
            st.tasks.clock,
        );
        for e in &st.tasks.entries {
            match e {
                Some(e) => put_entry(&mut w, true, e.id, &e.state, e.used),
                None => put_entry(&mut w, false, 0, &SupervisorState::<T>::default(), 0),
            }
        }
        let crc = CRC.checksum(&w.b[..BODY]);
        w.u32(crc);
        b
    }

    /// The state at start-up with what `record` kept ([`Self::snapshot`]),
    /// at rest, if it was written with `key`.
    ///
    /// # Errors
    /// Why the record is refused (see `src/compensator/snapshot.rs`):
    /// `"snapshot: length"`, `"snapshot: checksum"`, `"snapshot: not a
    /// record"`, `"snapshot: version"`, `"snapshot: another scheme"`,
    /// `"snapshot: another identity"`, `"snapshot: another configuration"`,
    /// or the value out of range. The caller then starts from
    /// [`Self::state`].
    pub fn restore(&self, record: &[u8], key: &SnapshotKey) -> Result<CompensatorState<T>, Error> {
        let refuse = |why| Err(Error::OutOfRange(why));
        if record.len() != SNAPSHOT_BYTES {
            return refuse("snapshot: length");
        }
        let mut r = Reader {
            b: record,
            at: BODY,
        };
        if r.u32() != CRC.checksum(&record[..BODY]) {
            return refuse("snapshot: checksum");
        }
        let mut r = Reader { b: record, at: 0 };
        if r.take::<4>() != MAGIC {
            return refuse("snapshot: not a record");
        }
        if r.u16() != SNAPSHOT_VERSION {
            return refuse("snapshot: version");
        }
        if r.u8() != self.scheme().index() {
            return refuse("snapshot: another scheme");
        }
        r.u8();
        if r.u32() != key.identity {
            return refuse("snapshot: another identity");
        }
        if r.u32() != key.configuration {
            return refuse("snapshot: another configuration");
        }
        let mut st = self.state();
        let mut k = [T::zero(); 6];
        for x in k.iter_mut() {
            *x = r.real();
            if !(x.finite() && *x >= T::zero()) {
                return refuse("snapshot.k_hat: outside K >= 0");
            }
        }
        st.feedforward.k_hat = Vector3::new(k[0], k[1], k[2]);
        st.feedback.k_hat = Vector3::new(k[3], k[4], k[5]);
        let r_hat: T = r.real();
        if !(r_hat.finite() && r_hat >= T::zero() && r_hat <= self.joint().n()) {
            return refuse("snapshot.r_hat_l: outside [0, N]");
        }
        st.load.r_hat = r_hat;
        for mu in [&mut st.feedforward.mu_hat, &mut st.feedback.mu_hat] {
            *mu = r.real();
            if !(mu.finite() && *mu >= T::zero()) {
                return refuse("snapshot.mu_hat: outside mu >= 0");
            }
        }
        let j_l_hat: T = r.real();
        let (lo, hi) = self.payload.bounds();
        // (an f32 record of an f64 state may round just past a bound)
        let slack = T::of(1e-6) * hi;
        if !(j_l_hat.finite() && j_l_hat >= lo - slack && j_l_hat <= hi + slack) {
            return refuse("snapshot.j_l_hat: outside the payload bounds");
        }
        st.j_l_hat = j_l_hat.within(lo, hi);
        let g_hat: [T; 2] = [r.real(), r.real()];
        let g = self.payload.gravity();
        if g.adapts() {
            let norm = crate::float::sqrt_once(g_hat[0] * g_hat[0] + g_hat[1] * g_hat[1]);
            if !(g_hat[0].finite()
                && g_hat[1].finite()
                && norm <= g.max() * (T::one() + T::of(1e-6)))
            {
                return refuse("snapshot.g_hat: above payload.gravity_max");
            }
            st.g_hat = g_hat;
        }
        st.tasks.clock = r.u32();
        let (tracked, id, running, _) = get_entry::<T>(&mut r)?;
        st.supervisor = running;
        st.task = tracked.then_some(id);
        for slot in st.tasks.entries.iter_mut() {
            let (present, id, state, used) = get_entry::<T>(&mut r)?;
            *slot = present.then_some(TaskEntry { id, state, used });
        }
        Ok(st)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compensator::{tests::config, Scheme};

    /// A state that has learned: Khat moved, rhat_l set, tasks in the table.
    fn learned() -> (Compensator<f64>, CompensatorState<f64>) {
        let c = config::<f64>(Scheme::Hybrid).try_build().unwrap();
        assert_eq!(key(42), config::<f32>(Scheme::Hybrid).snapshot_key(42));
        let mut st = c.state();
        st.feedforward.k_hat = Vector3::new(0.011, 900.0, 0.25);
        st.feedback.k_hat = Vector3::new(0.01, 800.0, 0.0);
        st.feedforward.mu_hat = 0.375;
        st.feedback.mu_hat = 0.5;
        st.load.r_hat = 12.5;
        let sup = c.supervisor();
        for task in [3u16, 7, 3, 1] {
            c.begin_task(&mut st, Some(task));
            for i in 0..(50 + u32::from(task)) {
                sup.trace(&mut st.supervisor, f64::from(i) * 1e-3);
                sup.accumulate(&mut st.supervisor, 1e-4 * f64::from(task));
            }
            c.end_execution(&mut st);
        }
        st.supervisor.mode = Mode::Q1;
        st.supervisor.level = Some(0.02);
        (c, st)
    }

    fn key(identity: u32) -> SnapshotKey {
        config::<f64>(Scheme::Hybrid).snapshot_key(identity)
    }

    /// What survives: the learned values to f32 and the supervisor states.
    fn same_learning(a: &CompensatorState<f64>, b: &CompensatorState<f64>) {
        let f = |x: f64| f64::from(x as f32);
        for i in 0..3 {
            assert_eq!(b.feedforward.k_hat[i], f(a.feedforward.k_hat[i]));
            assert_eq!(b.feedback.k_hat[i], f(a.feedback.k_hat[i]));
        }
        assert_eq!(b.load.r_hat, f(a.load.r_hat));
        assert_eq!(b.feedforward.mu_hat, f(a.feedforward.mu_hat));
        assert_eq!(b.feedback.mu_hat, f(a.feedback.mu_hat));
        assert_eq!(b.j_l_hat, a.j_l_hat);
        assert_eq!(b.task, a.task);
        assert_eq!(b.supervisor.mode, a.supervisor.mode);
        assert_eq!(b.supervisor.level, a.supervisor.level.map(f));
        assert_eq!(b.tasks.clock, a.tasks.clock);
        for (x, y) in a.tasks.entries.iter().zip(&b.tasks.entries) {
            assert_eq!(
                x.map(|e| (e.id, e.used, e.state.mode, e.state.executions)),
                y.map(|e| (e.id, e.used, e.state.mode, e.state.executions))
            );
            assert_eq!(
                x.map(|e| e.state.last_theta.map(f)),
                y.map(|e| e.state.last_theta)
            );
        }
    }

    #[test]
    fn a_record_restores_what_was_learned() {
        let (c, st) = learned();
        let rec = c.snapshot(&st, &key(42));
        let back = c.restore(&rec, &key(42)).unwrap();
        same_learning(&st, &back);
        // at rest: nothing of the motion is kept
        assert_eq!(back.controller, c.state().controller);
        assert_eq!(back.supervisor.samples, 0);
        // and a second round trip is exact
        assert_eq!(c.snapshot(&back, &key(42)), rec);
        // the f32 build reads the f64 build's record
        let c32 = config::<f32>(Scheme::Hybrid).try_build().unwrap();
        let back32 = c32.restore(&rec, &key(42)).unwrap();
        assert_eq!(back32.load.r_hat, 12.5);
    }

    #[test]
    fn a_schemes_index_is_its_position_in_all() {
        for (i, s) in Scheme::ALL.iter().enumerate() {
            assert_eq!(usize::from(s.index()), i);
        }
    }

    #[test]
    fn every_single_bit_flip_is_refused() {
        let (c, st) = learned();
        let rec = c.snapshot(&st, &key(42));
        for bit in 0..SNAPSHOT_BYTES * 8 {
            let mut bad = rec;
            bad[bit / 8] ^= 1 << (bit % 8);
            assert!(c.restore(&bad, &key(42)).is_err(), "bit {bit} accepted");
        }
    }

    #[test]
    fn foreign_truncated_and_out_of_range_records_are_refused() {
        let (c, st) = learned();
        let rec = c.snapshot(&st, &key(42));
        let why = |r: Result<CompensatorState<f64>, Error>| r.unwrap_err().reason();
        assert_eq!(
            why(c.restore(&rec[..SNAPSHOT_BYTES - 1], &key(42))),
            "length"
        );
        assert_eq!(why(c.restore(&[0; SNAPSHOT_BYTES], &key(42))), "checksum");
        assert_eq!(why(c.restore(&rec, &key(43))), "another identity");
        let mut other = config::<f64>(Scheme::Hybrid);
        other.lugre.fc *= 1.01;
        let foreign = other.snapshot_key(42);
        let other = other.try_build().unwrap();
        assert_eq!(why(other.restore(&rec, &foreign)), "another configuration");
        let ffa = config::<f64>(Scheme::FfA).try_build().unwrap();
        assert_eq!(why(ffa.restore(&rec, &key(42))), "another scheme");
        // a well-formed record with a value outside the bounds
        let mut bad = st;
        bad.load.r_hat = 1e3;
        assert_eq!(
            why(c.restore(&c.snapshot(&bad, &key(42)), &key(42))),
            "outside [0, N]"
        );
        let mut bad = st;
        bad.feedforward.k_hat[1] = f64::NAN;
        assert_eq!(
            why(c.restore(&c.snapshot(&bad, &key(42)), &key(42))),
            "outside K >= 0"
        );
        let mut bad = st;
        bad.feedforward.mu_hat = -0.1;
        assert_eq!(
            why(c.restore(&c.snapshot(&bad, &key(42)), &key(42))),
            "outside mu >= 0"
        );
        // with a version from the past (before muhat) and one from the future
        for version in [1, SNAPSHOT_VERSION + 1] {
            let mut other = rec;
            other[4..6].copy_from_slice(&version.to_le_bytes());
            let crc = CRC.checksum(&other[..BODY]).to_le_bytes();
            other[BODY..].copy_from_slice(&crc);
            assert_eq!(why(c.restore(&other, &key(42))), "version");
        }
    }
}
