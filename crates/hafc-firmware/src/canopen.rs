//! CiA 301 on the drive, sans-I/O: NMT (boot-up, start, stop,
//! pre-operational, resets), the heartbeat, SYNC, RPDO1 and TPDO1 with the
//! dictionary's fixed mapping ([`crate::od`]), the SDO server (expedited
//! and segmented transfers, aborts with their codes) and EMCY. Each frame
//! the bus delivers goes to [`Node::on_frame`]; the frames to send come
//! back through `out`; the drive's objects are read and written through
//! [`Objects`], the drive application's side.
//!
//! Written here rather than taken from `canopen-rs` (no_std, sans-I/O,
//! 0.6): its object values are `Copy` with a 32-byte bound on a domain,
//! which cannot carry the drive's 432-byte learned-state record, and each
//! of its dictionary entries holds 48 bytes of RAM (70 entries: 3.9 KB), where
//! this node keeps the dictionary in flash ([`crate::od::OBJECTS`]) and the
//! values in the application's own state.

use crate::od::{self, Access, DataType};

/// SDO abort codes (CiA 301, table 22).
pub mod abort {
    /// Toggle bit not alternated.
    pub const TOGGLE: u32 = 0x0503_0000;
    /// Client/server command specifier not valid or unknown.
    pub const COMMAND: u32 = 0x0504_0001;
    /// Out of memory.
    pub const MEMORY: u32 = 0x0504_0005;
    /// Attempt to write a read only object.
    pub const READ_ONLY: u32 = 0x0601_0002;
    /// Object does not exist in the object dictionary.
    pub const NO_OBJECT: u32 = 0x0602_0000;
    /// Data type does not match, length of service parameter does not match.
    pub const LENGTH: u32 = 0x0607_0010;
    /// Sub-index does not exist.
    pub const NO_SUB: u32 = 0x0609_0011;
    /// Data cannot be transferred or stored to the application because of
    /// the present device state.
    pub const STATE: u32 = 0x0800_0022;
}

/// The drive application's objects, by index and sub-index, as
/// little-endian bytes of the dictionary's data type. The node has checked
/// that the entry exists, that it may be written and that the length fits
/// its type.
pub trait Objects {
    /// Writes the value of `(index, sub)` into `buf`; its length, or an SDO
    /// abort code.
    fn read(&mut self, index: u16, sub: u8, buf: &mut [u8]) -> Result<usize, u32>;
    /// Takes `data` as the value of `(index, sub)`, or refuses it with an
    /// SDO abort code (a value out of range, a state that does not allow it).
    fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32>;
    /// A SYNC: the cycle's step, `fresh` whether an RPDO arrived since the
    /// previous SYNC (a SYNC without one is a missed setpoint).
    fn sync(&mut self, fresh: bool);
}

/// The NMT states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Nmt {
    /// Before the boot-up message.
    Initialising,
    /// SDO and NMT only.
    PreOperational,
    /// Everything: PDOs and SYNC too.
    Operational,
    /// NMT (and the heartbeat) only.
    Stopped,
}

impl Nmt {
    /// The state's byte in a heartbeat.
    pub const fn heartbeat(self) -> u8 {
        match self {
            Nmt::Initialising => 0x00,
            Nmt::PreOperational => 0x7F,
            Nmt::Operational => 0x05,
            Nmt::Stopped => 0x04,
        }
    }
}

/// The largest value a segmented transfer carries, bytes (the learned-state
/// record is 432).
pub const TRANSFER_BYTES: usize = 512;

/// A segmented transfer under way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Transfer {
    index: u16,
    sub: u8,
    /// Its size, bytes.
    len: usize,
    /// Bytes sent or received so far.
    done: usize,
    /// The toggle bit the next segment carries.
    toggle: bool,
}

impl Transfer {
    fn new(index: u16, sub: u8, len: usize) -> Transfer {
        Transfer {
            index,
            sub,
            len,
            done: 0,
            toggle: false,
        }
    }

    /// The abort of this transfer with `code`.
    fn abort(&self, code: u32) -> (u16, u8, u32) {
        (self.index, self.sub, code)
    }

    /// The segment command `cmd`'s toggle bit, checked against the
    /// transfer's.
    fn check_toggle(&self, cmd: u8) -> Result<bool, (u16, u8, u32)> {
        let t = cmd & 0x10 != 0;
        if t == self.toggle {
            Ok(t)
        } else {
            Err(self.abort(abort::TOGGLE))
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sdo {
    Idle,
    Upload(Transfer),
    Download(Transfer),
}

/// A CANopen node of the drive.
#[derive(Debug)]
pub struct Node {
    id: u8,
    nmt: Nmt,
    heartbeat_ms: u16,
    since_heartbeat_ms: u32,
    error_register: u8,
    rpdo_fresh: bool,
    /// The PDOs' mappings, read from the dictionary once ([`Node::new`]).
    rpdo: Mapping,
    tpdo: Mapping,
    sdo: Sdo,
    buffer: [u8; TRANSFER_BYTES],
}

/// The mapped entries of a PDO: `(index, sub, bytes)` each, and the PDO's
/// length, bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Mapping {
    entries: [(u16, u8, u8); 8],
    count: usize,
    bytes: usize,
}

impl Mapping {
    /// The mapping object `index`'s entries (at most 8, 8 bytes in all).
    fn of(index: u16) -> Mapping {
        let mut m = Mapping {
            entries: [(0, 0, 0); 8],
            count: 0,
            bytes: 0,
        };
        let mapped = od::object(index).map(|o| &o.entries[1..]).unwrap_or(&[]);
        for v in mapped.iter().filter_map(|e| parse(e.default, 0)) {
            let n = (v & 0xFF) as u8 / 8;
            if m.count == m.entries.len() || m.bytes + usize::from(n) > 8 {
                break;
            }
            m.entries[m.count] = ((v >> 16) as u16, (v >> 8) as u8, n);
            m.count += 1;
            m.bytes += usize::from(n);
        }
        m
    }

    fn iter(&self) -> impl Iterator<Item = (u16, u8, usize)> + '_ {
        self.entries[..self.count]
            .iter()
            .map(|&(i, s, n)| (i, s, usize::from(n)))
    }
}

/// COB-ID function codes (the predefined connection set).
const NMT: u16 = 0x000;
const SYNC: u16 = 0x080;
const EMCY: u16 = 0x080;
const TPDO1: u16 = 0x180;
const RPDO1: u16 = 0x200;
const SDO_TX: u16 = 0x580;
const SDO_RX: u16 = 0x600;
const HEARTBEAT: u16 = 0x700;

impl Node {
    /// A node of id `id` (1 to 127), Initialising, its heartbeat time the
    /// dictionary's default.
    pub fn new(id: u8) -> Node {
        let heartbeat_ms = od::entry(0x1017, 0)
            .and_then(|e| e.default.parse().ok())
            .unwrap_or(0);
        Node {
            id,
            nmt: Nmt::Initialising,
            heartbeat_ms,
            since_heartbeat_ms: 0,
            error_register: 0,
            rpdo_fresh: false,
            rpdo: Mapping::of(0x1600),
            tpdo: Mapping::of(0x1A00),
            sdo: Sdo::Idle,
            buffer: [0; TRANSFER_BYTES],
        }
    }

    /// The NMT state.
    pub fn nmt(&self) -> Nmt {
        self.nmt
    }

    /// Initialisation complete: Pre-operational, and the boot-up message.
    pub fn boot(&mut self, out: &mut impl FnMut(u16, &[u8])) {
        self.nmt = Nmt::PreOperational;
        self.sdo = Sdo::Idle;
        self.since_heartbeat_ms = 0;
        out(HEARTBEAT + u16::from(self.id), &[0x00]);
    }

    /// `ms` milliseconds passed: the heartbeat when it is due.
    pub fn tick(&mut self, ms: u32, out: &mut impl FnMut(u16, &[u8])) {
        if self.nmt == Nmt::Initialising || self.heartbeat_ms == 0 {
            return;
        }
        self.since_heartbeat_ms += ms;
        if self.since_heartbeat_ms >= u32::from(self.heartbeat_ms) {
            self.since_heartbeat_ms = 0;
            out(HEARTBEAT + u16::from(self.id), &[self.nmt.heartbeat()]);
        }
    }

    /// An emergency: error code `code` (as 0x603F), the error register
    /// (0x1001) set to `register` (0 with code 0: the error reset).
    pub fn emergency(&mut self, code: u16, register: u8, out: &mut impl FnMut(u16, &[u8])) {
        self.error_register = register;
        if self.nmt != Nmt::Initialising && self.nmt != Nmt::Stopped {
            let [lo, hi] = code.to_le_bytes();
            out(
                EMCY + u16::from(self.id),
                &[lo, hi, register, 0, 0, 0, 0, 0],
            );
        }
    }

    /// One frame from the bus.
    pub fn on_frame(
        &mut self,
        app: &mut impl Objects,
        cob_id: u16,
        data: &[u8],
        out: &mut impl FnMut(u16, &[u8]),
    ) {
        let id = u16::from(self.id);
        match cob_id {
            NMT => self.nmt_command(data, out),
            _ if self.nmt == Nmt::Initialising || self.nmt == Nmt::Stopped => {}
            SYNC if self.nmt == Nmt::Operational => {
                app.sync(self.rpdo_fresh);
                self.rpdo_fresh = false;
                self.transmit_tpdo(app, out);
            }
            c if c == RPDO1 + id && self.nmt == Nmt::Operational => {
                self.receive_rpdo(app, data, out)
            }
            c if c == SDO_RX + id => {
                if let Some(frame) = self.sdo_request(app, data) {
                    out(SDO_TX + id, &frame);
                }
            }
            _ => {}
        }
    }

    fn nmt_command(&mut self, data: &[u8], out: &mut impl FnMut(u16, &[u8])) {
        let [cs, node] = match data {
            [cs, node, ..] => [*cs, *node],
            _ => return,
        };
        if node != 0 && node != self.id {
            return;
        }
        match cs {
            0x01 if self.nmt != Nmt::Initialising => self.nmt = Nmt::Operational,
            0x02 if self.nmt != Nmt::Initialising => self.nmt = Nmt::Stopped,
            0x80 if self.nmt != Nmt::Initialising => self.nmt = Nmt::PreOperational,
            0x81 | 0x82 => self.boot(out),
            _ => {}
        }
    }

    fn receive_rpdo(
        &mut self,
        app: &mut impl Objects,
        data: &[u8],
        out: &mut impl FnMut(u16, &[u8]),
    ) {
        if data.len() < self.rpdo.bytes {
            // PDO not processed due to length error
            self.emergency(0x8210, self.error_register | 0x10, out);
            return;
        }
        let mut at = 0;
        for (index, sub, n) in self.rpdo.iter() {
            // a refused value leaves the object as it was (the application
            // reports it through its own state: a PDO has no answer)
            let _ = app.write(index, sub, &data[at..at + n]);
            at += n;
        }
        self.rpdo_fresh = true;
    }

    fn transmit_tpdo(&mut self, app: &mut impl Objects, out: &mut impl FnMut(u16, &[u8])) {
        let mut frame = [0u8; 8];
        let mut at = 0;
        for (index, sub, n) in self.tpdo.iter() {
            let mut buf = [0u8; 4];
            if app.read(index, sub, &mut buf).is_ok() {
                frame[at..at + n].copy_from_slice(&buf[..n]);
            }
            at += n;
        }
        out(TPDO1 + u16::from(self.id), &frame[..at]);
    }

    /// The value the node itself holds for `(index, sub)` (the constants of
    /// the dictionary, the heartbeat time, the error register), else the
    /// application's.
    fn read(
        &mut self,
        app: &mut impl Objects,
        index: u16,
        sub: u8,
        e: &od::Entry,
    ) -> Result<usize, u32> {
        let width = usize::from(e.kind.bits() / 8);
        let own = match (index, sub) {
            (0x1017, 0) => Some(u32::from(self.heartbeat_ms)),
            (0x1001, 0) => Some(u32::from(self.error_register)),
            _ if e.access == Access::Const => parse(e.default, self.id),
            _ => None,
        };
        match own {
            Some(v) => {
                self.buffer[..width].copy_from_slice(&v.to_le_bytes()[..width]);
                Ok(width)
            }
            None => app.read(index, sub, &mut self.buffer),
        }
    }

    fn write(
        &mut self,
        app: &mut impl Objects,
        index: u16,
        sub: u8,
        len: usize,
    ) -> Result<(), u32> {
        let e = lookup(index, sub)?;
        if e.access != Access::Rw {
            return Err(abort::READ_ONLY);
        }
        if e.kind != DataType::Domain && len != usize::from(e.kind.bits() / 8) {
            return Err(abort::LENGTH);
        }
        match (index, sub) {
            (0x1017, 0) => {
                self.heartbeat_ms = u16::from_le_bytes([self.buffer[0], self.buffer[1]]);
                Ok(())
            }
            _ => app.write(index, sub, &self.buffer[..len]),
        }
    }

    /// One SDO request: the server's answer.
    fn sdo_request(&mut self, app: &mut impl Objects, data: &[u8]) -> Option<[u8; 8]> {
        if data.len() != 8 {
            return None;
        }
        let index = u16::from_le_bytes([data[1], data[2]]);
        let sub = data[3];
        let answer = match (data[0] >> 5, self.sdo) {
            // abort from the client: the transfer ends
            (4, _) => {
                self.sdo = Sdo::Idle;
                return None;
            }
            (1, _) => self.download_initiate(app, data, index, sub),
            (0, Sdo::Download(t)) => self.download_segment(app, data, t),
            (2, _) => self.upload_initiate(app, index, sub),
            (3, Sdo::Upload(t)) => self.upload_segment(data, t),
            _ => Err((index, sub, abort::COMMAND)),
        };
        Some(answer.unwrap_or_else(|(index, sub, code)| {
            self.sdo = Sdo::Idle;
            let [i0, i1] = index.to_le_bytes();
            let [c0, c1, c2, c3] = code.to_le_bytes();
            [0x80, i0, i1, sub, c0, c1, c2, c3]
        }))
    }

    fn download_initiate(
        &mut self,
        app: &mut impl Objects,
        data: &[u8],
        index: u16,
        sub: u8,
    ) -> Result<[u8; 8], (u16, u8, u32)> {
        let fail = |code| (index, sub, code);
        let (expedited, sized) = (data[0] & 0x02 != 0, data[0] & 0x01 != 0);
        let [i0, i1] = index.to_le_bytes();
        let ok = [0x60, i0, i1, sub, 0, 0, 0, 0];
        if expedited {
            let len = if sized {
                4 - usize::from((data[0] >> 2) & 0x03)
            } else {
                4
            };
            self.buffer[..len].copy_from_slice(&data[4..4 + len]);
            self.write(app, index, sub, len).map_err(fail)?;
            self.sdo = Sdo::Idle;
            return Ok(ok);
        }
        let e = lookup(index, sub).map_err(fail)?;
        if e.access != Access::Rw {
            return Err(fail(abort::READ_ONLY));
        }
        let len = u32::from_le_bytes([data[4], data[5], data[6], data[7]]) as usize;
        if !sized || len > TRANSFER_BYTES {
            return Err(fail(if sized { abort::MEMORY } else { abort::LENGTH }));
        }
        self.sdo = Sdo::Download(Transfer::new(index, sub, len));
        Ok(ok)
    }

    fn download_segment(
        &mut self,
        app: &mut impl Objects,
        data: &[u8],
        mut tr: Transfer,
    ) -> Result<[u8; 8], (u16, u8, u32)> {
        let t = tr.check_toggle(data[0])?;
        let n = 7 - usize::from((data[0] >> 1) & 0x07);
        if tr.done + n > tr.len {
            return Err(tr.abort(abort::LENGTH));
        }
        self.buffer[tr.done..tr.done + n].copy_from_slice(&data[1..1 + n]);
        tr.done += n;
        if data[0] & 0x01 != 0 {
            // the last segment
            self.sdo = Sdo::Idle;
            if tr.done != tr.len {
                return Err(tr.abort(abort::LENGTH));
            }
            self.write(app, tr.index, tr.sub, tr.len)
                .map_err(|c| tr.abort(c))?;
        } else {
            tr.toggle = !tr.toggle;
            self.sdo = Sdo::Download(tr);
        }
        Ok([0x20 | (u8::from(t) << 4), 0, 0, 0, 0, 0, 0, 0])
    }

    fn upload_initiate(
        &mut self,
        app: &mut impl Objects,
        index: u16,
        sub: u8,
    ) -> Result<[u8; 8], (u16, u8, u32)> {
        let fail = |code| (index, sub, code);
        let e = lookup(index, sub).map_err(fail)?;
        let len = self.read(app, index, sub, e).map_err(fail)?;
        let [i0, i1] = index.to_le_bytes();
        if len <= 4 && e.kind != DataType::Domain {
            let mut frame = [0x43 | (((4 - len) as u8) << 2), i0, i1, sub, 0, 0, 0, 0];
            frame[4..4 + len].copy_from_slice(&self.buffer[..len]);
            self.sdo = Sdo::Idle;
            return Ok(frame);
        }
        let [s0, s1, s2, s3] = (len as u32).to_le_bytes();
        self.sdo = Sdo::Upload(Transfer::new(index, sub, len));
        Ok([0x41, i0, i1, sub, s0, s1, s2, s3])
    }

    fn upload_segment(&mut self, data: &[u8], mut tr: Transfer) -> Result<[u8; 8], (u16, u8, u32)> {
        let t = tr.check_toggle(data[0])?;
        let n = (tr.len - tr.done).min(7);
        let last = tr.done + n == tr.len;
        let mut frame = [0u8; 8];
        frame[0] = (u8::from(t) << 4) | (((7 - n) as u8) << 1) | u8::from(last);
        frame[1..1 + n].copy_from_slice(&self.buffer[tr.done..tr.done + n]);
        tr.done += n;
        tr.toggle = !tr.toggle;
        self.sdo = if last { Sdo::Idle } else { Sdo::Upload(tr) };
        Ok(frame)
    }
}

/// The dictionary's entry at `(index, sub)`, or the abort code that says
/// which is missing.
fn lookup(index: u16, sub: u8) -> Result<&'static od::Entry, u32> {
    let o = od::object(index).ok_or(abort::NO_OBJECT)?;
    o.entries.iter().find(|e| e.sub == sub).ok_or(abort::NO_SUB)
}

/// A default of the dictionary as a number: `0x...`, a decimal (a negative
/// one as its two's complement), or `$NODEID+0x...`.
fn parse(text: &str, node: u8) -> Option<u32> {
    let (base, text) = match text.strip_prefix("$NODEID+") {
        Some(rest) => (u32::from(node), rest),
        None => (0, text),
    };
    let value = match text.strip_prefix("0x") {
        Some(hex) => u32::from_str_radix(hex, 16).ok()?,
        None => text.parse::<i64>().ok()? as u32,
    };
    Some(base + value)
}
