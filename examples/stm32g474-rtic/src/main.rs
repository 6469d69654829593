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
//!   priority): the setpoint the fieldbus delivered for this cycle into the
//!   look-ahead buffer (a lost frame extrapolated), the encoder counter (TIM2
//!   in encoder mode), the latest IMU reading, one
//!   [`ControlLoop::sample_motion`] on the buffer's motion, the current set
//!   value out.
//! - The fieldbus (`fieldbus`): the frame handler of a cyclic-synchronous
//!   position stack, which publishes the next setpoint in a mailbox. Here it
//!   plays the motion controller itself, sending the configuration's task
//!   (positions and velocities, task 0) `depth` cycles ahead; on a drive it
//!   is the EtherCAT or CANopen stack's process-data callback.
//! - In the background (`report`, `store`, `idle`): the supervisor's
//!   decision at each end of an execution, the learned state written to
//!   flash after it, and the fault lamp (on: tripped or a flash error;
//!   blinking with each execution: running).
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

#[rtic::app(device = stm32g4::stm32g474, peripherals = true, dispatchers = [USART1, USART2, USART3])]
mod app {
    use super::{board, IDENTITY, I_MAX, K_T, STREAM, TRIP_AFTER};
    use hafc_core::compensator::{SnapshotKey, SNAPSHOT_BYTES};
    use hafc_core::supervisor::Transition;
    use hafc_core::trajectory::Task;
    use hafc_core::{Setpoint, Stream, StreamConfig, StreamState};
    use hafc_firmware::control::{ControlLoop, Encoder, Faults, Inertial};
    use stm32g4::stm32g474::{FLASH, GPIOA, TIM2, TIM6};

    #[shared]
    struct Shared {
        /// The latest load-side reading, from the sensor driver.
        imu: board::ImuMailbox,
        /// The setpoint of the coming cycle, from the fieldbus.
        setpoints: board::SetpointMailbox,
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
        stream: Stream<f32, STREAM>,
        buffer: StreamState<f32, STREAM>,
        key: SnapshotKey,
    }

    /// The motion controller's side of the fieldbus (see `fieldbus`).
    pub struct Planner {
        task: Task<f32>,
        dt: f32,
        per: u32,
        /// Setpoints sent so far.
        sent: u32,
    }

    impl Planner {
        /// The next setpoint: the task's position and velocity, task 0, the
        /// first sample of each execution marked.
        fn next(&mut self) -> Setpoint<f32> {
            let k = self.sent % self.per;
            self.sent = self.sent.wrapping_add(1);
            let r = self.task.sample(k as f32 * self.dt);
            Setpoint {
                velocity: Some(r.velocity),
                ..Setpoint::position(r.theta)
            }
            .of_task(Some(0), k == 0)
        }
    }

    #[local]
    struct Local {
        drive: Option<Drive>,
        planner: Option<Planner>,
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
        let counts = core::f32::consts::TAU / config.estimator.encoder_resolution + 0.5;
        let dt = config.compensator.dt;
        let built = Encoder::try_new(counts as u32, 32, board::encoder_count(&encoder))
            .and_then(|e| {
                let own = config.try_build()?;
                let sc = StreamConfig::recommended(own.compensator().lead_samples(), dt);
                let (control, stream) =
                    ControlLoop::try_new_streamed::<STREAM>(config, &sc, e, TRIP_AFTER)?;
                let planner = Planner {
                    task: config.task.try_build()?,
                    dt,
                    per: own.samples_per_execution(),
                    sent: 0,
                };
                Ok((control, stream, planner))
            })
            .ok();
        let mut faults = Faults::default();
        let (drive, planner, tick) = match built {
            Some((mut control, stream, mut planner)) => {
                let key = config.compensator.snapshot_key(IDENTITY);
                // resume from the record stored before the power-down; a
                // refused one (none yet, corrupted, another configuration)
                // leaves the loop as configured
                let _ = control.restore(board::stored_record(), &key);
                // the controller sends the first `depth` setpoints before
                // the first cycle
                let mut buffer = stream.state(0.0);
                for _ in 0..stream.depth() {
                    let _ = stream.push(&mut buffer, &planner.next());
                }
                // the tick, at the configuration's 1/dt, starts only with a
                // valid axis
                let hz = (1.0 / dt + 0.5) as u32;
                let tick = board::control_tick(dp.TIM6, &dp.RCC, hz);
                let drive = Drive {
                    control,
                    stream,
                    buffer,
                    key,
                };
                (Some(drive), Some(planner), tick)
            }
            None => {
                // a configuration error: no tick, amplifier disabled, lamp on
                faults.tripped = true;
                board::lamp(&dp.GPIOA, true);
                (None, None, dp.TIM6)
            }
        };
        (
            Shared {
                imu: board::ImuMailbox::new(),
                setpoints: board::SetpointMailbox::new(),
                faults,
                record: None,
                flash_error: false,
            },
            Local {
                drive,
                planner,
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
    #[task(binds = TIM6_DACUNDER, priority = 3, local = [drive, encoder, tick, stage], shared = [imu, setpoints, faults, record])]
    fn control(mut cx: control::Context) {
        board::acknowledge_tick(cx.local.tick);
        let Some(d) = cx.local.drive.as_mut() else {
            return;
        };
        let buffer = &mut d.buffer;
        match cx.shared.setpoints.lock(|m| m.take()) {
            // a non-finite setpoint is refused and extrapolated instead
            Some(sp) => {
                let _ = d.stream.push(buffer, &sp);
            }
            None => d.stream.missed(buffer),
        }
        let (motion, _) = d.stream.next(buffer);
        let raw = board::encoder_count(cx.local.encoder);
        let stage = &mut *cx.local.stage;
        let lp = &mut d.control;
        cx.shared
            .imu
            .lock(|imu| lp.sample_motion(raw, &motion, imu, stage));
        let f = lp.faults();
        cx.shared.faults.lock(|s| *s = f);
        // the fieldbus's frame for the next cycle
        let _ = fieldbus::spawn();
        if let Some(t) = lp.take_end() {
            // the report's queue holds one decision, a second before the
            // first is reported is dropped (telemetry); the record to store
            // is always the newest
            let _ = report::spawn(t);
            let rec = lp.snapshot(&d.key);
            cx.shared.record.lock(|r| *r = Some(rec));
            let _ = store::spawn();
        }
    }

    /// The fieldbus stack's frame handler: publishes the setpoint of the
    /// next cycle (see the module documentation).
    #[task(priority = 2, local = [planner], shared = [setpoints])]
    async fn fieldbus(mut cx: fieldbus::Context) {
        if let Some(p) = cx.local.planner.as_mut() {
            let sp = p.next();
            cx.shared.setpoints.lock(|m| m.publish(sp));
        }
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
