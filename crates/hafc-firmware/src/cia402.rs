//! The CiA 402 drive profile's power state machine (IEC 61800-7-201), the
//! drive's side of the controlword (0x6040), the statusword (0x6041), the
//! modes of operation (0x6060, 0x6061, 0x6502) and the error code
//! (0x603F): no_std, allocation-free, independent of the board and of the
//! fieldbus that carries the objects.
//!
//! The states and the transitions of the standard's figure, by number:
//!
//! ```text
//! Start -0-> Not ready to switch on -1-> Switch on disabled
//! Switch on disabled   -2  (Shutdown)           -> Ready to switch on
//! Ready to switch on   -3  (Switch on)          -> Switched on
//! Switched on          -4  (Enable operation)   -> Operation enabled
//! Operation enabled    -5  (Disable operation)  -> Switched on
//! Switched on          -6  (Shutdown)           -> Ready to switch on
//! Ready to switch on   -7  (Disable voltage, Quick stop) -> Switch on disabled
//! Operation enabled    -8  (Shutdown)           -> Ready to switch on
//! Operation enabled    -9  (Disable voltage)    -> Switch on disabled
//! Switched on          -10 (Disable voltage, Quick stop) -> Switch on disabled
//! Operation enabled    -11 (Quick stop)         -> Quick stop active
//! Quick stop active    -12 (Disable voltage, or the stop complete) -> Switch on disabled
//! any state            -13 (a fault)            -> Fault reaction active
//! Fault reaction active -14 (the reaction complete) -> Fault
//! Fault                -15 (Fault reset, a rising edge of bit 7) -> Switch on disabled
//! ```
//!
//! Transition 16 (Quick stop active back to Operation enabled) exists only
//! for quick stop option codes 5 to 8; this drive's quick stop is option
//! code 2 (stop on the quick stop ramp, then Switch on disabled), so a
//! quick stop always ends in transition 12. A fault stays until a fault
//! reset: the drive never leaves Fault by itself.

/// The power states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Initialising; the drive function is off.
    NotReadyToSwitchOn,
    /// Initialised; no power on the motor.
    SwitchOnDisabled,
    /// Ready; no power on the motor.
    ReadyToSwitchOn,
    /// Power stage on; no torque.
    SwitchedOn,
    /// The drive function runs: the axis commands the motor.
    OperationEnabled,
    /// Stopping on the quick stop ramp.
    QuickStopActive,
    /// A fault: the drive's fault reaction runs.
    FaultReactionActive,
    /// Faulted; no torque, until a fault reset.
    Fault,
}

/// A command of the controlword (0x6040), decoded as the standard's table
/// says (bits 0 switch on, 1 enable voltage, 2 quick stop (low active), 3
/// enable operation, 7 fault reset).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// `0xxx x110`.
    Shutdown,
    /// `0xxx 0111`: Switch on, or Disable operation from Operation enabled.
    SwitchOn,
    /// `0xxx 1111`: Enable operation (from Ready to switch on, Switch on
    /// and Enable operation at once, transitions 3 and 4).
    EnableOperation,
    /// `0xxx xx0x`.
    DisableVoltage,
    /// `0xxx x01x`.
    QuickStop,
    /// A rising edge of bit 7.
    FaultReset,
    /// A controlword that commands nothing (bit 7 held high, or a pattern
    /// the table does not name).
    None,
}

/// Modes of operation (0x6060) this drive takes.
pub const CYCLIC_SYNCHRONOUS_POSITION: i8 = 8;
/// Cyclic synchronous torque.
pub const CYCLIC_SYNCHRONOUS_TORQUE: i8 = 10;
/// Supported drive modes (0x6502): bit 7 CSP, bit 9 CST.
pub const SUPPORTED_MODES: u32 = (1 << 7) | (1 << 9);

/// Controlword bit 11 (manufacturer-specific, CiA 402 leaves bits 11 to 15
/// to the drive): the cycle's setpoint begins an execution of its task.
pub const CW_EXECUTION_START: u16 = 1 << 11;
/// Controlword bit 12 (manufacturer-specific): the cycle's setpoint belongs
/// to a repeated task, numbered by bits 13 to 15 (0 to 7); clear, a motion
/// that never repeats.
pub const CW_TASK: u16 = 1 << 12;

/// SDO abort code: the value of the parameter is out of range.
pub const ABORT_VALUE_RANGE: u32 = 0x0609_0030;

/// Error code (0x603F) of an encoder fault (CiA 402 / EN 50325-4 error
/// code list: 0x7305, incremental sensor 1 fault).
pub const ERROR_ENCODER: u16 = 0x7305;
/// Error code of a tripped control loop: a following error (0x8611).
pub const ERROR_FOLLOWING: u16 = 0x8611;

impl Command {
    /// The command of controlword `cw`, given the one before it (`last`,
    /// for the fault reset's rising edge).
    pub fn decode(cw: u16, last: u16) -> Command {
        let bit = |i: u16| cw & (1 << i) != 0;
        if bit(7) {
            return if last & (1 << 7) == 0 {
                Command::FaultReset
            } else {
                Command::None
            };
        }
        match (bit(3), bit(2), bit(1), bit(0)) {
            (_, _, false, _) => Command::DisableVoltage,
            (_, false, true, _) => Command::QuickStop,
            (_, true, true, false) => Command::Shutdown,
            (false, true, true, true) => Command::SwitchOn,
            (true, true, true, true) => Command::EnableOperation,
        }
    }
}

/// The drive's profile state: the power state, the controlword last
/// written, the mode of operation and the error code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Drive402 {
    state: State,
    controlword: u16,
    mode: i8,
    error_code: u16,
    /// Target position (0x607A), torque offset (0x60B2) and target torque
    /// (0x6071), as the master last wrote them.
    target_position: i32,
    torque_offset: i16,
    target_torque: i16,
    /// The last transition taken, by the standard's number (for the
    /// record and the tests).
    pub last_transition: Option<u8>,
}

impl Default for Drive402 {
    fn default() -> Self {
        Drive402::new()
    }
}

impl Drive402 {
    /// At power-on (transition 0): Not ready to switch on, CSP.
    pub const fn new() -> Drive402 {
        Drive402 {
            state: State::NotReadyToSwitchOn,
            controlword: 0,
            mode: CYCLIC_SYNCHRONOUS_POSITION,
            error_code: 0,
            target_position: 0,
            torque_offset: 0,
            target_torque: 0,
            last_transition: Some(0),
        }
    }

    /// The power state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The error code (0x603F) of the last fault, 0 after a fault reset.
    pub fn error_code(&self) -> u16 {
        self.error_code
    }

    /// The task of the cycle's setpoint and whether it begins an execution,
    /// from the controlword's manufacturer-specific bits ([`CW_TASK`],
    /// [`CW_EXECUTION_START`]).
    pub fn setpoint_task(&self) -> (Option<u16>, bool) {
        let cw = self.controlword;
        let task = (cw & CW_TASK != 0).then_some(cw >> 13);
        (task, cw & CW_EXECUTION_START != 0)
    }

    /// The mode of operation in effect (0x6061).
    pub fn mode(&self) -> i8 {
        self.mode
    }

    /// The target position (0x607A), motor encoder increments.
    pub fn target_position(&self) -> i32 {
        self.target_position
    }

    /// The torque offset (0x60B2), thousandths of the rated torque.
    pub fn torque_offset(&self) -> i16 {
        self.torque_offset
    }

    /// The target torque (0x6071), thousandths of the rated torque.
    pub fn target_torque(&self) -> i16 {
        self.target_torque
    }

    /// Reads one of the profile's own objects (statusword, error code,
    /// mode, targets) into `buf`: its length, or `None` for an object that
    /// is not the profile's. `target_reached` is the statusword's bit 10,
    /// which the drive knows.
    pub fn read_object(
        &self,
        index: u16,
        sub: u8,
        buf: &mut [u8],
        target_reached: bool,
    ) -> Option<usize> {
        let mut put = |b: &[u8]| {
            buf[..b.len()].copy_from_slice(b);
            Some(b.len())
        };
        match (index, sub) {
            (0x6041, 0) => put(&self.statusword(target_reached).to_le_bytes()),
            (0x603F, 0) => put(&self.error_code.to_le_bytes()),
            (0x6060 | 0x6061, 0) => put(&self.mode.to_le_bytes()),
            (0x607A, 0) => put(&self.target_position.to_le_bytes()),
            (0x60B2, 0) => put(&self.torque_offset.to_le_bytes()),
            (0x6071, 0) => put(&self.target_torque.to_le_bytes()),
            _ => None,
        }
    }

    /// Writes one of the profile's own objects (the controlword, the mode,
    /// the targets) from its little-endian bytes, of the dictionary's
    /// length: `None` for an object that is not the profile's, else whether
    /// it was taken (the SDO abort code of a refused mode).
    pub fn write_object(&mut self, index: u16, sub: u8, data: &[u8]) -> Option<Result<(), u32>> {
        let w16 = || i16::from_le_bytes([data[0], data[1]]);
        match (index, sub) {
            (0x6040, 0) => self.write_controlword(u16::from_le_bytes([data[0], data[1]])),
            (0x6060, 0) => return Some(self.write_mode(data[0] as i8)),
            (0x607A, 0) => {
                self.target_position = i32::from_le_bytes([data[0], data[1], data[2], data[3]])
            }
            (0x60B2, 0) => self.torque_offset = w16(),
            (0x6071, 0) => self.target_torque = w16(),
            _ => return None,
        }
        Some(Ok(()))
    }

    /// The drive function may command torque: Operation enabled, or the
    /// quick stop's ramp.
    pub fn torque_enabled(&self) -> bool {
        matches!(self.state, State::OperationEnabled | State::QuickStopActive)
    }

    fn go(&mut self, to: State, transition: u8) {
        self.state = to;
        self.last_transition = Some(transition);
    }

    /// Writes the controlword (0x6040) and takes the transition it
    /// commands from the present state; a command the state has no
    /// transition for is ignored, as the standard says.
    pub fn write_controlword(&mut self, cw: u16) {
        use Command::*;
        use State::*;
        let command = Command::decode(cw, self.controlword);
        self.controlword = cw;
        match (self.state, command) {
            (SwitchOnDisabled, Shutdown) => self.go(ReadyToSwitchOn, 2),
            (ReadyToSwitchOn, SwitchOn) => self.go(SwitchedOn, 3),
            (ReadyToSwitchOn, EnableOperation) => {
                // Switch on and Enable operation: 3, then 4
                self.go(SwitchedOn, 3);
                self.go(OperationEnabled, 4);
            }
            (SwitchedOn, EnableOperation) => self.go(OperationEnabled, 4),
            (OperationEnabled, SwitchOn) => self.go(SwitchedOn, 5),
            (SwitchedOn, Shutdown) => self.go(ReadyToSwitchOn, 6),
            (ReadyToSwitchOn, DisableVoltage | QuickStop) => self.go(SwitchOnDisabled, 7),
            (OperationEnabled, Shutdown) => self.go(ReadyToSwitchOn, 8),
            (OperationEnabled, DisableVoltage) => self.go(SwitchOnDisabled, 9),
            (SwitchedOn, DisableVoltage | QuickStop) => self.go(SwitchOnDisabled, 10),
            (OperationEnabled, QuickStop) => self.go(QuickStopActive, 11),
            (QuickStopActive, DisableVoltage) => self.go(SwitchOnDisabled, 12),
            (Fault, FaultReset) => {
                self.error_code = 0;
                self.go(SwitchOnDisabled, 15);
            }
            _ => {}
        }
    }

    /// A fault with error code `code` (transition 13, from any state but a
    /// fault already being handled: the first fault's code stays).
    pub fn fault(&mut self, code: u16) {
        if !matches!(self.state, State::FaultReactionActive | State::Fault) {
            self.error_code = code;
            self.go(State::FaultReactionActive, 13);
        }
    }

    /// The transitions the drive takes by itself, once per cycle:
    /// initialisation complete (1), the quick stop's ramp complete (12) and
    /// the fault reaction complete (14), `stopped` saying whether the motor
    /// has come to rest with its torque off.
    pub fn advance(&mut self, stopped: bool) {
        match self.state {
            State::NotReadyToSwitchOn => self.go(State::SwitchOnDisabled, 1),
            State::QuickStopActive if stopped => self.go(State::SwitchOnDisabled, 12),
            State::FaultReactionActive if stopped => self.go(State::Fault, 14),
            _ => {}
        }
    }

    /// Writes the mode of operation (0x6060): CSP or CST, else the SDO
    /// abort code of a value out of range. It takes effect at once (the
    /// display 0x6061 follows).
    pub fn write_mode(&mut self, mode: i8) -> Result<(), u32> {
        match mode {
            CYCLIC_SYNCHRONOUS_POSITION | CYCLIC_SYNCHRONOUS_TORQUE => {
                self.mode = mode;
                Ok(())
            }
            _ => Err(ABORT_VALUE_RANGE),
        }
    }

    /// The statusword (0x6041): the state's pattern of bits 0-3, 5 and 6,
    /// voltage enabled (bit 4) from Ready to switch on to Quick stop
    /// active, remote (bit 9: the bus commands the drive), `target_reached`
    /// (bit 10) and, in CSP and CST, bit 12 (the drive follows the command
    /// value) while the drive function runs.
    pub fn statusword(&self, target_reached: bool) -> u16 {
        use State::*;
        let pattern: u16 = match self.state {
            NotReadyToSwitchOn => 0x0000,
            SwitchOnDisabled => 0x0040,
            ReadyToSwitchOn => 0x0021,
            SwitchedOn => 0x0023,
            OperationEnabled => 0x0027,
            QuickStopActive => 0x0007,
            FaultReactionActive => 0x000F,
            Fault => 0x0008,
        };
        let voltage = match self.state {
            ReadyToSwitchOn | SwitchedOn | OperationEnabled | QuickStopActive => 1 << 4,
            _ => 0,
        };
        let following = if self.state == OperationEnabled {
            1 << 12
        } else {
            0
        };
        pattern | voltage | (1 << 9) | (u16::from(target_reached) << 10) | following
    }
}
