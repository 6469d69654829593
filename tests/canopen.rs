//! The drive's CANopen node (`crates/hafc-firmware/src/canopen.rs`) frame
//! by frame: NMT and the heartbeat, the SDO server's expedited and
//! segmented transfers and its aborts, SYNC with RPDO1 and TPDO1, EMCY.

#[path = "../crates/hafc-firmware/src/canopen.rs"]
mod canopen;
#[path = "../crates/hafc-firmware/src/cia402.rs"]
#[allow(dead_code)]
mod cia402;
#[path = "../crates/hafc-firmware/src/od.rs"]
#[allow(dead_code)]
mod od;

use canopen::{abort, Nmt, Node, Objects};

const ID: u8 = 5;

/// A drive application: the CiA 402 state machine and a few values.
struct Drive {
    profile: cia402::Drive402,
    position: i32,
    torque: i16,
    record: Vec<u8>,
    syncs: Vec<bool>,
}

impl Drive {
    fn new() -> Drive {
        let mut profile = cia402::Drive402::new();
        profile.advance(true);
        Drive {
            profile,
            position: 1234,
            torque: -56,
            record: (0..432).map(|i| (i * 7 % 251) as u8).collect(),
            syncs: Vec::new(),
        }
    }
}

impl Objects for Drive {
    fn read(&mut self, index: u16, sub: u8, buf: &mut [u8]) -> Result<usize, u32> {
        if let Some(n) = self.profile.read_object(index, sub, buf, false) {
            return Ok(n);
        }
        let bytes: Vec<u8> = match (index, sub) {
            (0x6064, 0) => self.position.to_le_bytes().to_vec(),
            (0x6077, 0) => self.torque.to_le_bytes().to_vec(),
            (0x2004, 0) => self.record.clone(),
            _ => return Err(abort::NO_OBJECT),
        };
        buf[..bytes.len()].copy_from_slice(&bytes);
        Ok(bytes.len())
    }

    fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
        if let Some(r) = self.profile.write_object(index, sub, data) {
            return r;
        }
        match (index, sub) {
            (0x2004, 0) => self.record = data.to_vec(),
            _ => return Err(abort::STATE),
        }
        Ok(())
    }

    fn sync(&mut self, fresh: bool) {
        self.syncs.push(fresh);
    }
}

/// A node and its drive, and the frames the node sent.
struct Bus {
    node: Node,
    drive: Drive,
    sent: Vec<(u16, Vec<u8>)>,
}

impl Bus {
    fn booted() -> Bus {
        let mut sent = Vec::new();
        let mut node = Node::new(ID);
        node.boot(&mut |c, d| sent.push((c, d.to_vec())));
        Bus {
            node,
            drive: Drive::new(),
            sent,
        }
    }

    fn send(&mut self, cob: u16, data: &[u8]) -> Vec<(u16, Vec<u8>)> {
        let mut out = Vec::new();
        self.node.on_frame(&mut self.drive, cob, data, &mut |c, d| {
            out.push((c, d.to_vec()))
        });
        self.sent.extend(out.clone());
        out
    }

    /// One SDO request; the server's answer.
    fn sdo(&mut self, req: [u8; 8]) -> [u8; 8] {
        let out = self.send(0x600 + u16::from(ID), &req);
        assert_eq!(out.len(), 1, "one answer to {req:02x?}");
        assert_eq!(out[0].0, 0x580 + u16::from(ID));
        out[0].1.clone().try_into().unwrap()
    }

    fn upload(&mut self, index: u16, sub: u8) -> [u8; 8] {
        let [i0, i1] = index.to_le_bytes();
        self.sdo([0x40, i0, i1, sub, 0, 0, 0, 0])
    }

    fn download(&mut self, index: u16, sub: u8, value: &[u8]) -> [u8; 8] {
        let [i0, i1] = index.to_le_bytes();
        let n = value.len();
        let mut req = [0x23 | (((4 - n) as u8) << 2), i0, i1, sub, 0, 0, 0, 0];
        req[4..4 + n].copy_from_slice(value);
        self.sdo(req)
    }
}

fn aborted(answer: [u8; 8]) -> Option<u32> {
    (answer[0] == 0x80).then(|| u32::from_le_bytes(answer[4..8].try_into().unwrap()))
}

#[test]
fn nmt_states_and_the_heartbeat() {
    let mut bus = Bus::booted();
    assert_eq!(bus.sent, vec![(0x705, vec![0x00])], "boot-up");
    assert_eq!(bus.node.nmt(), Nmt::PreOperational);
    let mut beats = Vec::new();
    bus.node.tick(99, &mut |c, d| beats.push((c, d.to_vec())));
    assert!(beats.is_empty());
    bus.node.tick(1, &mut |c, d| beats.push((c, d.to_vec())));
    assert_eq!(beats, vec![(0x705, vec![0x7F])]);
    // start this node; then a command to another node changes nothing
    bus.send(0x000, &[0x01, ID]);
    assert_eq!(bus.node.nmt(), Nmt::Operational);
    bus.send(0x000, &[0x02, ID + 1]);
    assert_eq!(bus.node.nmt(), Nmt::Operational);
    // stop all: the SDO server is silent, the heartbeat says stopped
    bus.send(0x000, &[0x02, 0]);
    assert_eq!(bus.node.nmt(), Nmt::Stopped);
    assert!(bus
        .send(0x605, &[0x40, 0x00, 0x10, 0, 0, 0, 0, 0])
        .is_empty());
    beats.clear();
    bus.node.tick(100, &mut |c, d| beats.push((c, d.to_vec())));
    assert_eq!(beats, vec![(0x705, vec![0x04])]);
    // reset communication: boot-up again
    let out = bus.send(0x000, &[0x82, ID]);
    assert_eq!(out, vec![(0x705, vec![0x00])]);
    assert_eq!(bus.node.nmt(), Nmt::PreOperational);
    // the heartbeat time is written over SDO
    assert_eq!(bus.download(0x1017, 0, &250u16.to_le_bytes())[0], 0x60);
    assert_eq!(&bus.upload(0x1017, 0)[4..6], &250u16.to_le_bytes());
}

#[test]
fn expedited_sdo_transfers_and_their_aborts() {
    let mut bus = Bus::booted();
    // a constant of the dictionary: the device type
    assert_eq!(
        bus.upload(0x1000, 0),
        [0x43, 0x00, 0x10, 0, 0x92, 0x01, 0x02, 0x00]
    );
    // a COB-ID with the node's id in it
    assert_eq!(
        &bus.upload(0x1400, 1)[4..8],
        &(0x200u32 + u32::from(ID)).to_le_bytes()
    );
    // an INTEGER8 of the application (one byte: n = 3)
    assert_eq!(bus.upload(0x6061, 0), [0x4F, 0x61, 0x60, 0, 8, 0, 0, 0]);
    // the controlword reaches the CiA 402 state machine; the statusword reads it
    assert_eq!(bus.download(0x6040, 0, &0x0006u16.to_le_bytes())[0], 0x60);
    assert_eq!(bus.drive.profile.state(), cia402::State::ReadyToSwitchOn);
    let sw = bus.upload(0x6041, 0);
    assert_eq!(sw[0], 0x4B, "two bytes, expedited");
    assert_eq!(u16::from_le_bytes([sw[4], sw[5]]) & 0x6F, 0x21);
    // refusals, each with its code
    assert_eq!(aborted(bus.upload(0x1234, 0)), Some(abort::NO_OBJECT));
    assert_eq!(aborted(bus.upload(0x1018, 9)), Some(abort::NO_SUB));
    assert_eq!(
        aborted(bus.download(0x6041, 0, &[0, 0])),
        Some(abort::READ_ONLY)
    );
    assert_eq!(
        aborted(bus.download(0x1000, 0, &[0, 0, 0, 0])),
        Some(abort::READ_ONLY)
    );
    assert_eq!(
        aborted(bus.download(0x6040, 0, &[0, 0, 0, 0])),
        Some(abort::LENGTH)
    );
    assert_eq!(
        aborted(bus.download(0x6060, 0, &[3])),
        Some(cia402::ABORT_VALUE_RANGE)
    );
    assert_eq!(
        bus.drive.profile.mode(),
        cia402::CYCLIC_SYNCHRONOUS_POSITION
    );
    assert_eq!(bus.download(0x6060, 0, &[10])[0], 0x60);
    assert_eq!(bus.drive.profile.mode(), cia402::CYCLIC_SYNCHRONOUS_TORQUE);
    assert_eq!(
        aborted(bus.sdo([0xE0, 0, 0, 0, 0, 0, 0, 0])),
        Some(abort::COMMAND)
    );
}

#[test]
fn segmented_transfers_carry_the_learned_state_record() {
    let mut bus = Bus::booted();
    // upload: initiate, then 7-byte segments with alternating toggles
    let init = bus.upload(0x2004, 0);
    assert_eq!(init[0], 0x41);
    let len = u32::from_le_bytes(init[4..8].try_into().unwrap()) as usize;
    assert_eq!(len, 432);
    let mut got = Vec::new();
    let mut toggle = 0u8;
    loop {
        let seg = bus.sdo([0x60 | toggle << 4, 0, 0, 0, 0, 0, 0, 0]);
        assert_eq!(seg[0] & 0x10, toggle << 4);
        let n = 7 - usize::from((seg[0] >> 1) & 0x07);
        got.extend_from_slice(&seg[1..1 + n]);
        toggle ^= 1;
        if seg[0] & 0x01 != 0 {
            break;
        }
    }
    assert_eq!(got, bus.drive.record);
    // download a changed record the same way
    let new: Vec<u8> = got.iter().map(|b| b.wrapping_add(1)).collect();
    let [s0, s1, s2, s3] = (new.len() as u32).to_le_bytes();
    assert_eq!(bus.sdo([0x21, 0x04, 0x20, 0, s0, s1, s2, s3])[0], 0x60);
    let mut toggle = 0u8;
    for (k, chunk) in new.chunks(7).enumerate() {
        let last = (k + 1) * 7 >= new.len();
        let mut req = [0u8; 8];
        req[0] = toggle << 4 | (((7 - chunk.len()) as u8) << 1) | u8::from(last);
        req[1..1 + chunk.len()].copy_from_slice(chunk);
        assert_eq!(bus.sdo(req)[0], 0x20 | toggle << 4);
        toggle ^= 1;
    }
    assert_eq!(bus.drive.record, new);
    // a toggle out of step aborts the transfer
    assert_eq!(bus.upload(0x2004, 0)[0], 0x41);
    assert_eq!(
        aborted(bus.sdo([0x70, 0, 0, 0, 0, 0, 0, 0])),
        Some(abort::TOGGLE)
    );
    // more than the node can hold is refused at the start
    let [s0, s1, s2, s3] = 4096u32.to_le_bytes();
    assert_eq!(
        aborted(bus.sdo([0x21, 0x04, 0x20, 0, s0, s1, s2, s3])),
        Some(abort::MEMORY)
    );
}

#[test]
fn each_sync_steps_the_drive_and_answers_with_the_tpdo() {
    let mut bus = Bus::booted();
    // pre-operational: PDOs and SYNC are not processed
    bus.send(0x080, &[]);
    assert!(bus.drive.syncs.is_empty());
    bus.send(0x000, &[0x01, 0]);
    // RPDO1: controlword, target position, torque offset
    let mut rpdo = Vec::new();
    rpdo.extend_from_slice(&0x0006u16.to_le_bytes());
    rpdo.extend_from_slice(&(-40_000i32).to_le_bytes());
    rpdo.extend_from_slice(&25i16.to_le_bytes());
    assert!(bus.send(0x205, &rpdo).is_empty());
    assert_eq!(
        (
            bus.drive.profile.target_position(),
            bus.drive.profile.torque_offset()
        ),
        (-40_000, 25)
    );
    assert_eq!(bus.drive.profile.state(), cia402::State::ReadyToSwitchOn);
    let out = bus.send(0x080, &[]);
    assert_eq!(bus.drive.syncs, vec![true]);
    // TPDO1: statusword, position actual, torque actual
    assert_eq!(out.len(), 1);
    let (cob, data) = &out[0];
    assert_eq!(*cob, 0x185);
    assert_eq!(data.len(), 8);
    assert_eq!(u16::from_le_bytes([data[0], data[1]]) & 0x6F, 0x21);
    assert_eq!(i32::from_le_bytes(data[2..6].try_into().unwrap()), 1234);
    assert_eq!(i16::from_le_bytes([data[6], data[7]]), -56);
    // a SYNC without a fresh RPDO is a missed setpoint
    bus.send(0x080, &[]);
    assert_eq!(bus.drive.syncs, vec![true, false]);
    // an RPDO too short is not processed: an emergency says so
    let out = bus.send(0x205, &rpdo[..4]);
    assert_eq!(out, vec![(0x085, vec![0x10, 0x82, 0x10, 0, 0, 0, 0, 0])]);
    bus.send(0x080, &[]);
    assert_eq!(bus.drive.syncs, vec![true, false, false]);
}

#[test]
fn a_fault_is_announced_by_an_emergency() {
    let mut bus = Bus::booted();
    let mut out = Vec::new();
    bus.node
        .emergency(cia402::ERROR_ENCODER, 0x01, &mut |c, d| {
            out.push((c, d.to_vec()))
        });
    assert_eq!(out, vec![(0x085, vec![0x05, 0x73, 0x01, 0, 0, 0, 0, 0])]);
    assert_eq!(bus.upload(0x1001, 0)[4], 0x01);
}
