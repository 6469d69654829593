//! The drive's CANopen object dictionary, declared once: each object's
//! index, sub-indices, name, data type, access and PDO mapping, the CiA 301
//! communication objects, the CiA 402 drive objects and hafc's own in the
//! manufacturer range. The electronic data sheet (an EDS file, CiA 306)
//! that a master loads is written from this table ([`write_eds`]), so that
//! the two cannot differ.
//!
//! Units, as CiA 402 defines them: positions in increments of the motor
//! encoder (INTEGER32; 0x608F gives the increments per motor revolution),
//! velocities in increments per second, torques in thousandths of the
//! motor's rated torque (INTEGER16; 0x6076 gives the rated torque in mN m).
//! hafc's own objects are REAL32 in SI units (N m, rad, s), motor side.

/// A CANopen data type (CiA 301 table 44), by its index in the dictionary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DataType {
    /// INTEGER8 (0x0002).
    I8,
    /// INTEGER16 (0x0003).
    I16,
    /// INTEGER32 (0x0004).
    I32,
    /// UNSIGNED8 (0x0005).
    U8,
    /// UNSIGNED16 (0x0006).
    U16,
    /// UNSIGNED32 (0x0007).
    U32,
    /// REAL32 (0x0008).
    F32,
    /// DOMAIN (0x000F): a block of bytes (segmented transfer).
    Domain,
}

impl DataType {
    /// The data type's index (what an EDS's `DataType` says).
    pub const fn code(self) -> u16 {
        match self {
            DataType::I8 => 0x0002,
            DataType::I16 => 0x0003,
            DataType::I32 => 0x0004,
            DataType::U8 => 0x0005,
            DataType::U16 => 0x0006,
            DataType::U32 => 0x0007,
            DataType::F32 => 0x0008,
            DataType::Domain => 0x000F,
        }
    }

    /// Its size in bits (0: variable, a domain).
    pub const fn bits(self) -> u8 {
        match self {
            DataType::I8 | DataType::U8 => 8,
            DataType::I16 | DataType::U16 => 16,
            DataType::I32 | DataType::U32 | DataType::F32 => 32,
            DataType::Domain => 0,
        }
    }
}

/// Access of an entry (CiA 306).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Read only (a value the drive changes).
    Ro,
    /// Read and write.
    Rw,
    /// Constant.
    Const,
}

impl Access {
    const fn eds(self) -> &'static str {
        match self {
            Access::Ro => "ro",
            Access::Rw => "rw",
            Access::Const => "const",
        }
    }
}

/// One value of the dictionary: a variable, or a sub-index of an array or
/// a record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    /// Sub-index (0 for a variable).
    pub sub: u8,
    /// The name an EDS gives it.
    pub name: &'static str,
    /// Data type.
    pub kind: DataType,
    /// Access.
    pub access: Access,
    /// Mappable into a PDO.
    pub pdo: bool,
    /// Default value as the EDS writes it (`0x...` or a decimal), empty
    /// for a domain.
    pub default: &'static str,
}

/// The shape of an object.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// A single value (object code VAR, 0x7).
    Var,
    /// Values of one type, sub-index 0 their count (ARRAY, 0x8).
    Array,
    /// Values of several types, sub-index 0 the highest sub-index
    /// (RECORD, 0x9).
    Record,
}

/// One object of the dictionary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Object {
    /// Index.
    pub index: u16,
    /// Name.
    pub name: &'static str,
    /// Shape.
    pub shape: Shape,
    /// Its values (for an array or a record, sub-index 0 first).
    pub entries: &'static [Entry],
}

/// A name of the dictionary: the EDS's, written on the host. A bare-metal
/// image carries none (the node never reads them), which keeps the
/// dictionary's text out of its flash.
const fn label(name: &'static str) -> &'static str {
    if cfg!(target_os = "none") {
        ""
    } else {
        name
    }
}

const fn var(
    name: &'static str,
    kind: DataType,
    access: Access,
    pdo: bool,
    default: &'static str,
) -> Entry {
    Entry {
        sub: 0,
        name: label(name),
        kind,
        access,
        pdo,
        default,
    }
}

const fn sub(
    sub: u8,
    name: &'static str,
    kind: DataType,
    access: Access,
    pdo: bool,
    default: &'static str,
) -> Entry {
    Entry {
        sub,
        name: label(name),
        kind,
        access,
        pdo,
        default,
    }
}

use Access::{Const, Ro, Rw};
use DataType::*;

/// The dictionary, by index.
pub const OBJECTS: &[Object] = &[
    // CiA 301 communication objects
    Object {
        index: 0x1000,
        name: label("Device type"),
        shape: Shape::Var,
        // profile 402 (0x0192), type: servo drive (0x0002)
        entries: &[var("Device type", U32, Const, false, "0x00020192")],
    },
    Object {
        index: 0x1001,
        name: label("Error register"),
        shape: Shape::Var,
        entries: &[var("Error register", U8, Ro, true, "0")],
    },
    Object {
        index: 0x1017,
        name: label("Producer heartbeat time"),
        shape: Shape::Var,
        entries: &[var("Producer heartbeat time", U16, Rw, false, "100")],
    },
    Object {
        index: 0x1018,
        name: label("Identity object"),
        shape: Shape::Record,
        entries: &[
            sub(0, "Highest sub-index supported", U8, Const, false, "4"),
            sub(1, "Vendor-ID", U32, Ro, false, "0x00000000"),
            sub(2, "Product code", U32, Ro, false, "0x48414643"),
            sub(3, "Revision number", U32, Ro, false, "0x00010000"),
            sub(4, "Serial number", U32, Ro, false, "0"),
        ],
    },
    // RPDO1: controlword, target position, torque offset (the PDOs'
    // COB-IDs, transmission types and mappings are fixed: synchronous,
    // every SYNC)
    Object {
        index: 0x1400,
        name: label("RPDO1 communication parameter"),
        shape: Shape::Record,
        entries: &[
            sub(0, "Highest sub-index supported", U8, Const, false, "2"),
            sub(1, "COB-ID used by RPDO", U32, Const, false, "$NODEID+0x200"),
            sub(2, "Transmission type", U8, Const, false, "1"),
        ],
    },
    Object {
        index: 0x1600,
        name: label("RPDO1 mapping parameter"),
        shape: Shape::Record,
        entries: &[
            sub(0, "Number of mapped objects", U8, Const, false, "3"),
            sub(1, "Mapped object 1", U32, Const, false, "0x60400010"),
            sub(2, "Mapped object 2", U32, Const, false, "0x607A0020"),
            sub(3, "Mapped object 3", U32, Const, false, "0x60B20010"),
        ],
    },
    // TPDO1: statusword, position actual, torque actual
    Object {
        index: 0x1800,
        name: label("TPDO1 communication parameter"),
        shape: Shape::Record,
        entries: &[
            sub(0, "Highest sub-index supported", U8, Const, false, "2"),
            sub(1, "COB-ID used by TPDO", U32, Const, false, "$NODEID+0x180"),
            sub(2, "Transmission type", U8, Const, false, "1"),
        ],
    },
    Object {
        index: 0x1A00,
        name: label("TPDO1 mapping parameter"),
        shape: Shape::Record,
        entries: &[
            sub(0, "Number of mapped objects", U8, Const, false, "3"),
            sub(1, "Mapped object 1", U32, Const, false, "0x60410010"),
            sub(2, "Mapped object 2", U32, Const, false, "0x60640020"),
            sub(3, "Mapped object 3", U32, Const, false, "0x60770010"),
        ],
    },
    // hafc's own objects
    Object {
        index: 0x2000,
        name: label("Friction estimate"),
        shape: Shape::Var,
        entries: &[var("Friction estimate", F32, Ro, true, "0")],
    },
    Object {
        index: 0x2001,
        name: label("Observer parameters Khat"),
        shape: Shape::Array,
        entries: &[
            sub(0, "Number of entries", U8, Const, false, "3"),
            sub(1, "Khat k0", F32, Ro, true, "0"),
            sub(2, "Khat k1", F32, Ro, true, "0"),
            sub(3, "Khat k2", F32, Ro, true, "0"),
        ],
    },
    Object {
        index: 0x2002,
        name: label("Supervisor"),
        shape: Shape::Record,
        entries: &[
            sub(0, "Highest sub-index supported", U8, Const, false, "2"),
            sub(1, "Mode", U8, Ro, true, "0"),
            sub(2, "Task", U16, Ro, true, "0"),
        ],
    },
    Object {
        index: 0x2003,
        name: label("Sensor health"),
        shape: Shape::Record,
        entries: &[
            sub(0, "Highest sub-index supported", U8, Const, false, "4"),
            sub(1, "Encoder readings rejected", U32, Ro, false, "0"),
            sub(2, "Gyro readings gated", U32, Ro, false, "0"),
            sub(3, "Gravity angle readings gated", U32, Ro, false, "0"),
            sub(4, "Torque saturations", U32, Ro, false, "0"),
        ],
    },
    Object {
        index: 0x2004,
        name: label("Learned state record"),
        shape: Shape::Var,
        entries: &[var("Learned state record", Domain, Rw, false, "")],
    },
    Object {
        index: 0x2010,
        name: label("Friction map"),
        shape: Shape::Record,
        entries: &[
            sub(0, "Highest sub-index supported", U8, Const, false, "5"),
            sub(1, "Coulomb level Fc", F32, Rw, false, "0"),
            sub(2, "Static level Fs", F32, Rw, false, "0"),
            sub(3, "Stribeck velocity vs", F32, Rw, false, "0"),
            sub(4, "Viscous coefficient sigma2", F32, Rw, false, "0"),
            sub(5, "Direction offset b", F32, Rw, false, "0"),
        ],
    },
    Object {
        index: 0x2011,
        name: label("Controller gains"),
        shape: Shape::Record,
        entries: &[
            sub(0, "Highest sub-index supported", U8, Const, false, "3"),
            sub(1, "k_p", F32, Rw, false, "0"),
            sub(2, "k_v", F32, Rw, false, "0"),
            sub(3, "k_i", F32, Rw, false, "0"),
        ],
    },
    // CiA 402 drive objects
    Object {
        index: 0x603F,
        name: label("Error code"),
        shape: Shape::Var,
        entries: &[var("Error code", U16, Ro, true, "0")],
    },
    Object {
        index: 0x6040,
        name: label("Controlword"),
        shape: Shape::Var,
        entries: &[var("Controlword", U16, Rw, true, "0")],
    },
    Object {
        index: 0x6041,
        name: label("Statusword"),
        shape: Shape::Var,
        entries: &[var("Statusword", U16, Ro, true, "0")],
    },
    Object {
        index: 0x6060,
        name: label("Modes of operation"),
        shape: Shape::Var,
        entries: &[var("Modes of operation", I8, Rw, true, "8")],
    },
    Object {
        index: 0x6061,
        name: label("Modes of operation display"),
        shape: Shape::Var,
        entries: &[var("Modes of operation display", I8, Ro, true, "8")],
    },
    Object {
        index: 0x6064,
        name: label("Position actual value"),
        shape: Shape::Var,
        entries: &[var("Position actual value", I32, Ro, true, "0")],
    },
    Object {
        index: 0x606C,
        name: label("Velocity actual value"),
        shape: Shape::Var,
        entries: &[var("Velocity actual value", I32, Ro, true, "0")],
    },
    Object {
        index: 0x6071,
        name: label("Target torque"),
        shape: Shape::Var,
        entries: &[var("Target torque", I16, Rw, true, "0")],
    },
    Object {
        index: 0x6076,
        name: label("Motor rated torque"),
        shape: Shape::Var,
        entries: &[var("Motor rated torque", U32, Rw, false, "2000")],
    },
    Object {
        index: 0x6077,
        name: label("Torque actual value"),
        shape: Shape::Var,
        entries: &[var("Torque actual value", I16, Ro, true, "0")],
    },
    Object {
        index: 0x607A,
        name: label("Target position"),
        shape: Shape::Var,
        entries: &[var("Target position", I32, Rw, true, "0")],
    },
    Object {
        index: 0x608F,
        name: label("Position encoder resolution"),
        shape: Shape::Record,
        entries: &[
            sub(0, "Highest sub-index supported", U8, Const, false, "2"),
            sub(1, "Encoder increments", U32, Rw, false, "20000"),
            sub(2, "Motor revolutions", U32, Rw, false, "1"),
        ],
    },
    Object {
        index: 0x60B1,
        name: label("Velocity offset"),
        shape: Shape::Var,
        entries: &[var("Velocity offset", I32, Rw, true, "0")],
    },
    Object {
        index: 0x60B2,
        name: label("Torque offset"),
        shape: Shape::Var,
        entries: &[var("Torque offset", I16, Rw, true, "0")],
    },
    Object {
        index: 0x60C2,
        name: label("Interpolation time period"),
        shape: Shape::Record,
        entries: &[
            sub(0, "Highest sub-index supported", U8, Const, false, "2"),
            sub(1, "Interpolation time period value", U8, Rw, false, "1"),
            sub(2, "Interpolation time index", I8, Rw, false, "-3"),
        ],
    },
    Object {
        index: 0x60E4,
        name: label("Additional position actual value"),
        shape: Shape::Array,
        entries: &[
            sub(0, "Number of entries", U8, Const, false, "1"),
            sub(1, "Estimated load-side position", I32, Ro, true, "0"),
        ],
    },
    Object {
        index: 0x6502,
        name: label("Supported drive modes"),
        shape: Shape::Var,
        entries: &[var("Supported drive modes", U32, Ro, false, "0x00000280")],
    },
];

/// The object at `index`.
pub fn object(index: u16) -> Option<&'static Object> {
    OBJECTS.iter().find(|o| o.index == index)
}

/// The entry at `index`, `sub`.
pub fn entry(index: u16, sub: u8) -> Option<&'static Entry> {
    object(index).and_then(|o| o.entries.iter().find(|e| e.sub == sub))
}

/// The electronic data sheet (CiA 306) of the dictionary.
pub fn write_eds(w: &mut impl core::fmt::Write) -> core::fmt::Result {
    writeln!(
        w,
        "; Generated from crates/hafc-firmware/src/od.rs: do not edit by hand"
    )?;
    writeln!(w, "[FileInfo]")?;
    writeln!(w, "FileName=hafc-drive.eds")?;
    writeln!(w, "FileVersion=1")?;
    writeln!(w, "FileRevision=0")?;
    writeln!(w, "EDSVersion=4.0")?;
    writeln!(
        w,
        "Description=hafc drive: CiA 402 servo drive with hybrid adaptive friction compensation"
    )?;
    writeln!(w, "CreatedBy=hafc")?;
    writeln!(w)?;
    writeln!(w, "[DeviceInfo]")?;
    writeln!(w, "VendorName=hafc")?;
    writeln!(w, "ProductName=hafc drive")?;
    writeln!(w, "ProductNumber=0x48414643")?;
    writeln!(w, "RevisionNumber=0x00010000")?;
    for baud in [10, 20, 50, 125, 250, 500, 800, 1000] {
        writeln!(w, "BaudRate_{baud}={}", u8::from(baud >= 125))?;
    }
    writeln!(w, "SimpleBootUpMaster=0")?;
    writeln!(w, "SimpleBootUpSlave=1")?;
    writeln!(w, "Granularity=8")?;
    writeln!(w, "DynamicChannelsSupported=0")?;
    writeln!(w, "GroupMessaging=0")?;
    writeln!(w, "NrOfRXPDO=1")?;
    writeln!(w, "NrOfTXPDO=1")?;
    writeln!(w, "LSS_Supported=0")?;
    writeln!(w)?;
    writeln!(w, "[DummyUsage]")?;
    for d in 1..=7 {
        writeln!(w, "Dummy000{d}=0")?;
    }
    type Member = fn(u16) -> bool;
    let groups: [(&str, Member); 3] = [
        ("MandatoryObjects", |i| {
            matches!(i, 0x1000 | 0x1001 | 0x1018)
        }),
        ("OptionalObjects", |i| {
            !matches!(i, 0x1000 | 0x1001 | 0x1018) && !(0x2000..0x6000).contains(&i)
        }),
        ("ManufacturerObjects", |i| (0x2000..0x6000).contains(&i)),
    ];
    for (group, member) in groups {
        writeln!(w)?;
        writeln!(w, "[{group}]")?;
        let count = OBJECTS.iter().filter(|o| member(o.index)).count();
        writeln!(w, "SupportedObjects={count}")?;
        for (k, o) in OBJECTS.iter().filter(|o| member(o.index)).enumerate() {
            writeln!(w, "{}=0x{:04X}", k + 1, o.index)?;
        }
    }
    for o in OBJECTS {
        writeln!(w)?;
        writeln!(w, "[{:04X}]", o.index)?;
        writeln!(w, "ParameterName={}", o.name)?;
        match o.shape {
            Shape::Var => {
                writeln!(w, "ObjectType=0x7")?;
                write_values(w, &o.entries[0])?;
            }
            Shape::Array | Shape::Record => {
                writeln!(
                    w,
                    "ObjectType=0x{}",
                    if o.shape == Shape::Array { 8 } else { 9 }
                )?;
                writeln!(w, "SubNumber=0x{:X}", o.entries.len())?;
                for e in o.entries {
                    writeln!(w)?;
                    writeln!(w, "[{:04X}sub{:X}]", o.index, e.sub)?;
                    writeln!(w, "ParameterName={}", e.name)?;
                    writeln!(w, "ObjectType=0x7")?;
                    write_values(w, e)?;
                }
            }
        }
    }
    Ok(())
}

fn write_values(w: &mut impl core::fmt::Write, e: &Entry) -> core::fmt::Result {
    writeln!(w, "DataType=0x{:04X}", e.kind.code())?;
    writeln!(w, "AccessType={}", e.access.eds())?;
    if e.kind != DataType::Domain {
        writeln!(w, "DefaultValue={}", e.default)?;
    }
    writeln!(w, "PDOMapping={}", u8::from(e.pdo))
}
