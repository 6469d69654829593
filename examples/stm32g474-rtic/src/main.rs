//! hafc's Hybrid axis on a NUCLEO-G474RE (STM32G474RE, Cortex-M4F at
//! 170 MHz, ST's motor-control line) with RTIC 2.
//!
//! - At start-up (`init`): the clock tree, the peripherals, and the axis
//!   built once from the configuration `hafc firmware-config` wrote
//!   (`crates/hafc-firmware/src/config.rs`, the testbed's description). A
//!   configuration error keeps the amplifier disabled and lights the lamp.
//!   The learned state the drive stored before it was last switched off is
//!   restored from flash (`board::stored_record`); a missing, corrupted or
//!   foreign record is refused and the drive starts from the configuration.
//! - Every millisecond (`control`, TIM6's update interrupt, the highest
//!   priority): the setpoint of the last SYNC into the look-ahead buffer
//!   (none since the last sample: a missed one, extrapolated), the encoder
//!   counter (TIM2 in encoder mode), the latest IMU reading, one sample of
//!   the control loop on the buffer's motion, the current set value out as
//!   the CiA 402 profile allows it (nothing unless Operation enabled), and
//!   the loop's values back to the profile. A tripped loop is an encoder
//!   fault: the profile's Fault, with an emergency message, until the
//!   master's fault reset.
//! - The fieldbus (`can`, FDCAN1's receive interrupt): each frame through
//!   the CANopen node (`hafc_firmware::canopen`) to the drive application
//!   (`hafc_firmware::bus::BusDrive`: the profile, the dictionary's values,
//!   the friction map and gains written over the bus, taken by the loop at
//!   the next execution boundary), the learned-state record served from
//!   the loop (object 0x2004); the node's answers out through FDCAN1. An
//!   independent master drives it as it drives the virtual drive of the
//!   Python package (`examples/canopen_master.py`, the same node and
//!   application on the host). `heartbeat`, spawned every cycle: the node's
//!   heartbeat and the emergency messages of faults the loop found.
//! - In the background (`report`, `store`, `idle`): the supervisor's
//!   decision at each end of an execution, the learned state written to
//!   flash after it, and the fault lamp (on: tripped or a flash error;
//!   blinking with each execution: running).
//!
//! The fieldbus's lock on the drive masks the control interrupt while it
//! handles a frame: a SYNC with its PDOs costs the instructions the
//! firmware report measures per SYNC (docs/results/firmware.md), a few
//! microseconds at 170 MHz, which the control sample may start late by.
//!
//! The board's registers are in `board.rs`; the loop around the axis (encoder
//! unwrapping, fault counting, tripping) is `hafc_firmware::control`, the
//! same code the QEMU measurement runs.
//!
//! Build: `cargo build --release` here. Flash: `probe-rs run --chip
//! STM32G474RETx target/thumbv7em-none-eabihf/release/hafc-stm32g474-rtic`.
#![no_std]
#![no_main]

use panic_halt as _;

mod board;

/// The motor and amplifier: torque constant (N m/A, motor side) and the
/// amplifier's current at full set value (A). These are the drive's, not
/// the testbed's: set them for yours.
const K_T: f32 = 0.05;
const I_MAX: f32 = 40.0;
/// Rejected samples in a row that trip the loop (5 ms at 1 kHz).
const TRIP_AFTER: u32 = 5;
/// The drive's identity in its learned-state record (a serial number and an
/// axis; set it per drive).
const IDENTITY: u32 = 0x0000_0001;
/// Setpoints the look-ahead buffer holds: the recommended depth (98 at
/// 1 kHz) with the derivatives' reach.
const STREAM: usize = 160;
/// The drive's CANopen node id.
const NODE_ID: u8 = 5;

#[rtic::app(device = stm32g4::stm32g474, peripherals = true, dispatchers = [USART1, USART2, USART3])]
mod app {
    use super::{board, IDENTITY, I_MAX, K_T, NODE_ID, STREAM, TRIP_AFTER};
    use hafc_core::compensator::SNAPSHOT_BYTES;
    use hafc_core::supervisor::Transition;
    use hafc_core::{HybridOnly, StreamConfig, StreamState};
    use hafc_firmware::bus::BusDrive;
    use hafc_firmware::canopen::{abort, Node, Objects};
    use hafc_firmware::control::{ControlLoop, Encoder, Faults, Inertial};
    use stm32g4::stm32g474::{FLASH, GPIOA, TIM2, TIM6};

    /// The drive application of the bus.
    pub type Bus = BusDrive<f32, HybridOnly, STREAM>;

    #[shared]
    struct Shared {
        /// The latest load-side reading, from the sensor driver.
        imu: board::ImuMailbox,
        /// The control loop and its look-ahead buffer (none: a
        /// configuration error).
        drive: Option<Drive>,
        /// The CiA 402 drive application: the control loop's side of the
        /// bus.
        bus: Bus,
        /// The CANopen node and its controller.
        canopen: CanOpen,
        /// The control loop's fault counters, for the background.
        faults: Faults,
        /// The learned state to write to flash, from the control loop.
        record: Option<[u8; SNAPSHOT_BYTES]>,
        /// The last write of the learned state to flash failed.
        flash_error: bool,
    }

    /// The control loop and the look-ahead buffer its motion comes from.
    pub struct Drive {
        control: ControlLoop,
        stream: hafc_core::Stream<f32, STREAM>,
        buffer: StreamState<f32, STREAM>,
    }

    /// The node and the CAN controller it speaks through.
    pub struct CanOpen {
        node: Node,
        can: board::Can,
    }

    impl CanOpen {
        /// The node's heartbeat when due and the emergency message of a new
        /// fault (or of its reset), after `ms` milliseconds.
        fn housekeeping(&mut self, bus: &mut Bus, ms: u32) {
            let CanOpen { node, can } = self;
            let mut send = |cob: u16, d: &[u8]| can.send(cob, d);
            node.tick(ms, &mut send);
            if let Some(code) = bus.emergency() {
                // the error register's generic bit with any error
                node.emergency(code, u8::from(code != 0), &mut send);
            }
        }
    }

    /// The objects the node serves: the drive application's, and the
    /// learned-state record (0x2004) from the loop.
    struct Objects402<'a> {
        bus: &'a mut Bus,
        drive: &'a mut Option<Drive>,
    }

    impl Objects for Objects402<'_> {
        fn read(&mut self, index: u16, sub: u8, buf: &mut [u8]) -> Result<usize, u32> {
            match self.drive.as_ref() {
                Some(d) => self.bus.read_record(index, sub, &d.control, buf),
                None => ((index, sub) == (0x2004, 0)).then_some(Err(abort::STATE)),
            }
            .unwrap_or_else(|| self.bus.read(index, sub, buf))
        }

        fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), u32> {
            match self.drive.as_mut() {
                Some(d) => self.bus.write_record(index, sub, &mut d.control, data),
                None => ((index, sub) == (0x2004, 0)).then_some(Err(abort::STATE)),
            }
            .unwrap_or_else(|| self.bus.write(index, sub, data))
        }

        fn sync(&mut self, fresh: bool) {
            self.bus.sync(fresh);
        }
    }

    #[local]
    struct Local {
        encoder: TIM2,
        tick: TIM6,
        stage: board::CurrentCommand,
        gpioa: GPIOA,
        flash: FLASH,
        blink: bool,
    }

    #[init]
    fn init(cx: init::Context) -> (Shared, Local) {
        let dp = cx.device;
        board::clocks(&dp.RCC, &dp.PWR, &dp.FLASH);
        board::lamp_init(&dp.RCC, &dp.GPIOA);
        let stage = board::CurrentCommand::new(dp.TIM1, &dp.RCC, &dp.GPIOA, dp.GPIOB, K_T, I_MAX);
        let encoder = board::encoder(dp.TIM2, &dp.RCC, &dp.GPIOA);
        let config = &hafc_firmware::AXIS;
        // the encoder's counts per revolution from the configuration's
        // resolution (rad per count)
        let counts = (core::f32::consts::TAU / config.estimator.encoder_resolution + 0.5) as u32;
        let dt = config.compensator.dt;
        let built = Encoder::try_new(counts, 32, board::encoder_count(&encoder))
            .and_then(|e| {
                let own = config.try_build_for::<HybridOnly>()?;
                let sc = StreamConfig::recommended(own.compensator().lead_samples(), dt);
                let (control, stream) =
                    ControlLoop::try_new_streamed::<STREAM>(config, &sc, e, TRIP_AFTER)?;
                Ok((control, stream, sc))
            })
            .ok();
        let mut faults = Faults::default();
        let (drive, bus, tick) = match built {
            Some((mut control, stream, sc)) => {
                let bus = Bus::new(config, sc, counts, IDENTITY);
                // resume from the record stored before the power-down; a
                // refused one (none yet, corrupted, another configuration)
                // leaves the loop as configured
                let _ = control.restore(board::stored_record(), bus.key());
                let drive = Drive {
                    control,
                    buffer: stream.state(0.0),
                    stream,
                };
                // the tick, at the configuration's 1/dt, starts only with a
                // valid axis
                let hz = (1.0 / dt + 0.5) as u32;
                let tick = board::control_tick(dp.TIM6, &dp.RCC, hz);
                (Some(drive), bus, tick)
            }
            None => {
                // a configuration error: no tick, amplifier disabled, lamp on
                faults.tripped = true;
                board::lamp(&dp.GPIOA, true);
                let bus = Bus::new(config, StreamConfig::recommended(0, dt), counts, IDENTITY);
                (None, bus, dp.TIM6)
            }
        };
        // the node on the bus: boot-up message, then Pre-operational
        let mut canopen = CanOpen {
            node: Node::new(NODE_ID),
            can: board::can(dp.FDCAN1, &dp.RCC, &dp.GPIOA),
        };
        let CanOpen { node, can } = &mut canopen;
        node.boot(&mut |cob, d| can.send(cob, d));
        (
            Shared {
                imu: board::ImuMailbox::new(),
                drive,
                bus,
                canopen,
                faults,
                record: None,
                flash_error: false,
            },
            Local {
                encoder,
                tick,
                stage,
                gpioa: dp.GPIOA,
                flash: dp.FLASH,
                blink: false,
            },
        )
    }

    /// One control sample, every millisecond.
    #[task(binds = TIM6_DACUNDER, priority = 3, local = [encoder, tick, stage], shared = [imu, drive, bus, faults, record])]
    fn control(cx: control::Context) {
        board::acknowledge_tick(cx.local.tick);
        let (encoder, stage) = (cx.local.encoder, cx.local.stage);
        let s = cx.shared;
        (s.drive, s.bus, s.imu, s.faults, s.record).lock(|drive, bus, imu, faults, record| {
            let Some(d) = drive.as_mut() else {
                return;
            };
            let lp = &mut d.control;
            let (motion, c) = bus.motion(&d.stream, &mut d.buffer, lp.theta_l_hat());
            if c.clear_trip {
                lp.clear_trip();
            }
            let raw = board::encoder_count(encoder);
            lp.sample_gated(raw, &motion, imu, stage, c.command);
            let end = lp.take_end();
            bus.report(lp.actual());
            *faults = lp.faults();
            if let Some(axis) = bus.reconfigured(end.is_some()) {
                lp.reconfigure(axis);
            }
            if let Some(t) = end {
                // the report's queue holds one decision, a second before the
                // first is reported is dropped (telemetry); the record to
                // store is always the newest
                let _ = report::spawn(t);
                *record = Some(lp.snapshot(bus.key()));
                let _ = store::spawn();
            }
        });
        let _ = heartbeat::spawn();
    }

    /// The frames FDCAN1 received, through the node.
    #[task(binds = FDCAN1_IT0, priority = 2, shared = [canopen, drive, bus])]
    fn can(cx: can::Context) {
        let s = cx.shared;
        (s.canopen, s.drive, s.bus).lock(|co, drive, bus| {
            while let Some((cob, data, len)) = co.can.receive() {
                let mut objects = Objects402 {
                    bus: &mut *bus,
                    drive: &mut *drive,
                };
                let CanOpen { node, can } = &mut *co;
                node.on_frame(&mut objects, cob, &data[..len], &mut |c, d| can.send(c, d));
            }
            co.housekeeping(bus, 0);
        });
    }

    /// The node's heartbeat and the emergency messages, every cycle.
    #[task(priority = 2, shared = [canopen, bus])]
    async fn heartbeat(cx: heartbeat::Context) {
        let s = cx.shared;
        (s.canopen, s.bus).lock(|co, bus| co.housekeeping(bus, 1));
    }

    /// Writes the learned state to flash after an execution's decision, so
    /// that a power cycle resumes from it.
    #[task(priority = 1, local = [flash], shared = [record, flash_error])]
    async fn store(mut cx: store::Context) {
        if let Some(record) = cx.shared.record.lock(|r| r.take()) {
            let failed = board::store_record(cx.local.flash, &record).is_err();
            cx.shared.flash_error.lock(|e| *e = failed);
        }
    }
    /// Hands a reading from the sensor driver to the control loop: the
    /// driver's own task (a data-ready or DMA-complete interrupt) calls
    /// `publish_imu::spawn(reading)`.
    #[task(priority = 2, shared = [imu])]
    async fn publish_imu(mut cx: publish_imu::Context, reading: Inertial) {
        cx.shared.imu.lock(|m| m.publish(reading));
    }

    /// The supervisor's decision at the end of an execution: the lamp blinks
    /// with each one while the loop runs, and stays on once it tripped.
    #[task(priority = 1, local = [gpioa, blink], shared = [faults, flash_error])]
    async fn report(mut cx: report::Context, end: Transition<f32>) {
        let tripped = cx.shared.faults.lock(|f| f.tripped) || cx.shared.flash_error.lock(|e| *e);
        *cx.local.blink = !*cx.local.blink;
        board::lamp(cx.local.gpioa, tripped || *cx.local.blink);
        // `end.theta` (Theta_m of (30)) and `end.to` (the next mode) go to
        // the drive's telemetry here
        let _ = (end.theta, end.to);
    }

    #[idle]
    fn idle(_: idle::Context) -> ! {
        loop {
            cortex_m::asm::wfi();
        }
    }
}
