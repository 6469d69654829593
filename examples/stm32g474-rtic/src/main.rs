//! hafc's Hybrid axis on a NUCLEO-G474RE (STM32G474RE, Cortex-M4F at
//! 170 MHz, ST's motor-control line) with RTIC 2.
//!
//! - At start-up (`init`): the clock tree, the peripherals, and the axis
//!   built once from the configuration `hafc firmware-config` wrote
//!   (`crates/hafc-firmware/src/config.rs`, the testbed's description). A
//!   configuration error keeps the amplifier disabled and lights the lamp.
//! - Every millisecond (`control`, TIM6's update interrupt, the highest
//!   priority): the encoder counter (TIM2 in encoder mode), the latest IMU
//!   reading, one [`ControlLoop::sample`], the current set value out.
//! - In the background (`report`, `idle`): the supervisor's decision at each
//!   end of an execution, and the fault lamp (on: tripped; blinking with
//!   each execution: running).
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

#[rtic::app(device = stm32g4::stm32g474, peripherals = true, dispatchers = [USART1, USART2])]
mod app {
    use super::{board, I_MAX, K_T, TRIP_AFTER};
    use hafc_core::supervisor::Transition;
    use hafc_firmware::control::{ControlLoop, Encoder, Faults, Inertial};
    use stm32g4::stm32g474::{GPIOA, TIM2, TIM6};

    #[shared]
    struct Shared {
        /// The latest load-side reading, from the sensor driver.
        imu: board::ImuMailbox,
        /// The control loop's fault counters, for the background.
        faults: Faults,
    }

    #[local]
    struct Local {
        control: Option<ControlLoop>,
        encoder: TIM2,
        tick: TIM6,
        stage: board::CurrentCommand,
        gpioa: GPIOA,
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
        let control = Encoder::try_new(counts as u32, 32, board::encoder_count(&encoder))
            .and_then(|e| ControlLoop::try_new(config, e, TRIP_AFTER))
            .ok();
        let mut faults = Faults::default();
        let tick = if control.is_some() {
            // the tick, at the configuration's 1/dt, starts only with a
            // valid axis
            let hz = (1.0 / config.compensator.dt + 0.5) as u32;
            board::control_tick(dp.TIM6, &dp.RCC, hz)
        } else {
            // a configuration error: no tick, amplifier disabled, lamp on
            faults.tripped = true;
            board::lamp(&dp.GPIOA, true);
            dp.TIM6
        };
        (
            Shared {
                imu: board::ImuMailbox::new(),
                faults,
            },
            Local {
                control,
                encoder,
                tick,
                stage,
                gpioa: dp.GPIOA,
                blink: false,
            },
        )
    }

    /// One control sample, every millisecond.
    #[task(binds = TIM6_DACUNDER, priority = 3, local = [control, encoder, tick, stage], shared = [imu, faults])]
    fn control(mut cx: control::Context) {
        board::acknowledge_tick(cx.local.tick);
        let Some(lp) = cx.local.control.as_mut() else {
            return;
        };
        let raw = board::encoder_count(cx.local.encoder);
        let stage = &mut *cx.local.stage;
        cx.shared.imu.lock(|imu| lp.sample(raw, imu, stage));
        let f = lp.faults();
        cx.shared.faults.lock(|s| *s = f);
        if let Some(t) = lp.take_end() {
            // the queue holds one decision; a second before the first is
            // reported is dropped (telemetry only)
            let _ = report::spawn(t);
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
    #[task(priority = 1, local = [gpioa, blink], shared = [faults])]
    async fn report(mut cx: report::Context, end: Transition<f32>) {
        let tripped = cx.shared.faults.lock(|f| f.tripped);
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
