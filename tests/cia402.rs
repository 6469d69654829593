//! The CiA 402 power state machine of the drive
//! (`crates/hafc-firmware/src/cia402.rs`): every transition of IEC
//! 61800-7-201 by its number, the statusword's patterns as a master reads
//! them, faults that stay until a fault reset, and the modes of operation.

#[path = "../crates/hafc-firmware/src/cia402.rs"]
mod cia402;

use cia402::*;

const SHUTDOWN: u16 = 0x06;
const SWITCH_ON: u16 = 0x07;
const ENABLE: u16 = 0x0F;
const DISABLE_VOLTAGE: u16 = 0x00;
const QUICK_STOP: u16 = 0x02;
const FAULT_RESET: u16 = 0x80;

/// The statusword masks and values a master (python-canopen's BaseNode402,
/// after CiA 402) tells the states by.
fn state_of(sw: u16) -> &'static str {
    const TABLE: [(&str, u16, u16); 8] = [
        ("not ready to switch on", 0x4F, 0x00),
        ("switch on disabled", 0x4F, 0x40),
        ("ready to switch on", 0x6F, 0x21),
        ("switched on", 0x6F, 0x23),
        ("operation enabled", 0x6F, 0x27),
        ("fault", 0x4F, 0x08),
        ("fault reaction active", 0x4F, 0x0F),
        ("quick stop active", 0x6F, 0x07),
    ];
    let hits: Vec<&str> = TABLE
        .iter()
        .filter(|(_, m, v)| sw & m == *v)
        .map(|(n, _, _)| *n)
        .collect();
    assert_eq!(hits.len(), 1, "statusword {sw:#06x} reads as {hits:?}");
    hits[0]
}

fn drive_in(state: State) -> Drive402 {
    let mut d = Drive402::new();
    d.advance(true);
    let path: &[u16] = match state {
        State::SwitchOnDisabled => &[],
        State::ReadyToSwitchOn => &[SHUTDOWN],
        State::SwitchedOn => &[SHUTDOWN, SWITCH_ON],
        State::OperationEnabled => &[SHUTDOWN, SWITCH_ON, ENABLE],
        State::QuickStopActive => &[SHUTDOWN, SWITCH_ON, ENABLE, QUICK_STOP],
        _ => unreachable!(),
    };
    for &cw in path {
        d.write_controlword(cw);
    }
    assert_eq!(d.state(), state);
    d
}

#[test]
fn every_transition_of_the_standard() {
    use State::*;
    let mut d = Drive402::new();
    assert_eq!(
        (d.state(), d.last_transition),
        (NotReadyToSwitchOn, Some(0))
    );
    d.advance(false);
    assert_eq!((d.state(), d.last_transition), (SwitchOnDisabled, Some(1)));
    // (from, controlword, to, transition)
    let cases = [
        (SwitchOnDisabled, SHUTDOWN, ReadyToSwitchOn, 2),
        (ReadyToSwitchOn, SWITCH_ON, SwitchedOn, 3),
        (SwitchedOn, ENABLE, OperationEnabled, 4),
        (OperationEnabled, SWITCH_ON, SwitchedOn, 5),
        (SwitchedOn, SHUTDOWN, ReadyToSwitchOn, 6),
        (ReadyToSwitchOn, DISABLE_VOLTAGE, SwitchOnDisabled, 7),
        (ReadyToSwitchOn, QUICK_STOP, SwitchOnDisabled, 7),
        (OperationEnabled, SHUTDOWN, ReadyToSwitchOn, 8),
        (OperationEnabled, DISABLE_VOLTAGE, SwitchOnDisabled, 9),
        (SwitchedOn, DISABLE_VOLTAGE, SwitchOnDisabled, 10),
        (SwitchedOn, QUICK_STOP, SwitchOnDisabled, 10),
        (OperationEnabled, QUICK_STOP, QuickStopActive, 11),
        (QuickStopActive, DISABLE_VOLTAGE, SwitchOnDisabled, 12),
        // Switch on and Enable operation at once: 3 then 4
        (ReadyToSwitchOn, ENABLE, OperationEnabled, 4),
    ];
    for (from, cw, to, t) in cases {
        let mut d = drive_in(from);
        d.write_controlword(cw);
        assert_eq!(
            (d.state(), d.last_transition),
            (to, Some(t)),
            "{from:?} + {cw:#04x}"
        );
    }
    // 12 by itself: the quick stop's ramp complete
    let mut d = drive_in(QuickStopActive);
    d.advance(false);
    assert_eq!(d.state(), QuickStopActive);
    d.advance(true);
    assert_eq!((d.state(), d.last_transition), (SwitchOnDisabled, Some(12)));
}

#[test]
fn commands_a_state_has_no_transition_for_are_ignored() {
    use State::*;
    for (from, cw) in [
        (SwitchOnDisabled, SWITCH_ON),
        (SwitchOnDisabled, ENABLE),
        (ReadyToSwitchOn, SHUTDOWN),
        (OperationEnabled, ENABLE),
        (QuickStopActive, ENABLE),
        (QuickStopActive, SHUTDOWN),
    ] {
        let mut d = drive_in(from);
        d.write_controlword(cw);
        assert_eq!(d.state(), from, "{from:?} + {cw:#04x}");
    }
}

#[test]
fn a_fault_stays_until_a_fault_reset() {
    use State::*;
    for from in [
        SwitchOnDisabled,
        ReadyToSwitchOn,
        SwitchedOn,
        OperationEnabled,
        QuickStopActive,
    ] {
        let mut d = drive_in(from);
        d.fault(ERROR_ENCODER);
        assert_eq!(
            (d.state(), d.last_transition),
            (FaultReactionActive, Some(13))
        );
        assert!(!d.torque_enabled());
        // a second fault does not replace the first's code
        d.fault(ERROR_FOLLOWING);
        assert_eq!(d.error_code(), ERROR_ENCODER);
        d.advance(false);
        assert_eq!(d.state(), FaultReactionActive);
        d.advance(true);
        assert_eq!((d.state(), d.last_transition), (Fault, Some(14)));
        // nothing but a fault reset leaves Fault, and it takes an edge
        for cw in [SHUTDOWN, SWITCH_ON, ENABLE, DISABLE_VOLTAGE, QUICK_STOP] {
            d.write_controlword(cw);
            d.advance(true);
            assert_eq!(d.state(), Fault, "{cw:#04x}");
        }
        d.write_controlword(FAULT_RESET);
        assert_eq!(
            (d.state(), d.last_transition, d.error_code()),
            (SwitchOnDisabled, Some(15), 0)
        );
        // bit 7 held high is no second reset
        let mut again = d;
        again.fault(ERROR_FOLLOWING);
        again.advance(true);
        again.write_controlword(FAULT_RESET);
        assert_eq!(again.state(), Fault);
        again.write_controlword(0);
        again.write_controlword(FAULT_RESET);
        assert_eq!(again.state(), SwitchOnDisabled);
    }
}

#[test]
fn the_statusword_reads_as_its_state_to_a_master() {
    use State::*;
    let mut d = Drive402::new();
    assert_eq!(state_of(d.statusword(false)), "not ready to switch on");
    d.advance(true);
    let expect = [
        (SwitchOnDisabled, "switch on disabled"),
        (ReadyToSwitchOn, "ready to switch on"),
        (SwitchedOn, "switched on"),
        (OperationEnabled, "operation enabled"),
        (QuickStopActive, "quick stop active"),
    ];
    for (s, name) in expect {
        let d = drive_in(s);
        let sw = d.statusword(true);
        assert_eq!(state_of(sw), name);
        assert!(sw & (1 << 9) != 0, "remote");
        assert!(sw & (1 << 10) != 0, "target reached");
        assert_eq!(
            sw & (1 << 4) != 0,
            s != SwitchOnDisabled,
            "voltage enabled in {s:?}"
        );
        assert_eq!(
            d.torque_enabled(),
            matches!(s, OperationEnabled | QuickStopActive)
        );
    }
    let mut d = drive_in(OperationEnabled);
    d.fault(ERROR_ENCODER);
    assert_eq!(state_of(d.statusword(false)), "fault reaction active");
    d.advance(true);
    assert_eq!(state_of(d.statusword(false)), "fault");
}

#[test]
fn the_modes_of_operation_are_csp_and_cst() {
    let mut d = Drive402::new();
    assert_eq!(d.mode(), CYCLIC_SYNCHRONOUS_POSITION);
    assert_eq!(d.write_mode(CYCLIC_SYNCHRONOUS_TORQUE), Ok(()));
    assert_eq!(d.mode(), CYCLIC_SYNCHRONOUS_TORQUE);
    for refused in [1, 3, 6, 9, -1] {
        assert_eq!(
            d.write_mode(refused),
            Err(ABORT_VALUE_RANGE),
            "mode {refused}"
        );
        assert_eq!(d.mode(), CYCLIC_SYNCHRONOUS_TORQUE);
    }
    assert_eq!(
        SUPPORTED_MODES & (1 << (CYCLIC_SYNCHRONOUS_POSITION - 1)),
        1 << 7
    );
    assert_eq!(
        SUPPORTED_MODES & (1 << (CYCLIC_SYNCHRONOUS_TORQUE - 1)),
        1 << 9
    );
}

#[path = "../crates/hafc-firmware/src/od.rs"]
mod od;

/// The shipped EDS is what the dictionary's declaration writes
/// (regenerate it with `HAFC_UPDATE_EDS=1 cargo test --test cia402`).
#[test]
fn the_shipped_eds_is_the_dictionarys() {
    let mut text = String::new();
    od::write_eds(&mut text).unwrap();
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/crates/hafc-firmware/hafc-drive.eds"
    );
    if std::env::var_os("HAFC_UPDATE_EDS").is_some() {
        std::fs::write(path, &text).unwrap();
    }
    let shipped = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        shipped == text,
        "{path} is not what od::write_eds writes: regenerate it"
    );
}

/// The dictionary holds the objects the profile and the drive need, each
/// once, and its PDO mappings name mappable entries of the right size.
#[test]
fn the_dictionary_has_the_profiles_objects_and_consistent_mappings() {
    for index in [
        0x1000, 0x1001, 0x1017, 0x1018, 0x6040, 0x6041, 0x6060, 0x6061, 0x6502, 0x603F, 0x607A,
        0x6064, 0x606C, 0x6071, 0x6077, 0x60B1, 0x60B2, 0x60C2, 0x60E4,
    ] {
        assert!(od::object(index).is_some(), "{index:#06x} missing");
    }
    let mut seen = std::collections::HashSet::new();
    for o in od::OBJECTS {
        assert!(seen.insert(o.index), "{:#06x} twice", o.index);
        if o.shape != od::Shape::Var {
            assert_eq!(o.entries[0].sub, 0);
            let n: u8 = o.entries[0].default.parse().unwrap();
            assert_eq!(
                usize::from(n),
                o.entries.len() - 1,
                "{:#06x}: sub-index 0",
                o.index
            );
        }
    }
    for map in [0x1600u16, 0x1A00] {
        let o = od::object(map).unwrap();
        let mut bits = 0u32;
        for e in &o.entries[1..] {
            let v = u32::from_str_radix(e.default.trim_start_matches("0x"), 16).unwrap();
            let (index, sub, size) = ((v >> 16) as u16, ((v >> 8) & 0xFF) as u8, (v & 0xFF) as u8);
            let target =
                od::entry(index, sub).unwrap_or_else(|| panic!("{map:#06x} maps {index:#06x}"));
            assert!(
                target.pdo,
                "{map:#06x} maps {index:#06x}, which is not mappable"
            );
            assert_eq!(target.kind.bits(), size, "{map:#06x}: size of {index:#06x}");
            bits += u32::from(size);
        }
        assert!(bits <= 64, "{map:#06x}: {bits} bits do not fit a CAN frame");
    }
    // the supported modes object is the profile's constant
    assert_eq!(
        od::entry(0x6502, 0).unwrap().default,
        format!("0x{:08X}", SUPPORTED_MODES)
    );
}

#[test]
fn the_profiles_objects_read_back_as_written() {
    let mut d = Drive402::new();
    assert_eq!(
        d.write_object(0x607A, 0, &(-1234i32).to_le_bytes()),
        Some(Ok(()))
    );
    assert_eq!(
        d.write_object(0x60B2, 0, &77i16.to_le_bytes()),
        Some(Ok(()))
    );
    assert_eq!(
        d.write_object(0x6060, 0, &[3]),
        Some(Err(ABORT_VALUE_RANGE))
    );
    assert_eq!(
        d.write_object(0x2010, 1, &[0; 4]),
        None,
        "not the profile's"
    );
    let mut buf = [0u8; 4];
    assert_eq!(d.read_object(0x607A, 0, &mut buf, false), Some(4));
    assert_eq!(i32::from_le_bytes(buf), -1234);
    assert_eq!(d.read_object(0x60B2, 0, &mut buf, false), Some(2));
    assert_eq!(i16::from_le_bytes([buf[0], buf[1]]), 77);
    assert_eq!(d.read_object(0x6064, 0, &mut buf, false), None);
    assert_eq!(
        d.write_object(0x6071, 0, &(-5i16).to_le_bytes()),
        Some(Ok(()))
    );
    assert_eq!(
        (d.target_position(), d.torque_offset(), d.target_torque()),
        (-1234, 77, -5)
    );
}

#[test]
fn the_controlwords_manufacturer_bits_carry_the_task_without_changing_the_state() {
    let mut d = drive_in(State::OperationEnabled);
    assert_eq!(d.setpoint_task(), (None, false));
    // task 5, an execution starts: Enable operation all the same
    d.write_controlword(0x0F | CW_TASK | 5 << 13 | CW_EXECUTION_START);
    assert_eq!(d.state(), State::OperationEnabled);
    assert_eq!(d.setpoint_task(), (Some(5), true));
    d.write_controlword(0x0F | CW_TASK);
    assert_eq!(d.setpoint_task(), (Some(0), false));
    // a quick stop with the bits set is still a quick stop
    d.write_controlword(0x02 | CW_TASK | 7 << 13);
    assert_eq!(d.state(), State::QuickStopActive);
}
