//! The board-specific part: NUCLEO-G474RE (STM32G474RE) registers through
//! the `stm32g4` peripheral access crate. Everything else is shared
//! (`hafc_firmware::control`).
//!
//! | function | peripheral | pins |
//! |---|---|---|
//! | system clock, 170 MHz from HSI16 through the PLL | RCC, PWR (boost mode), FLASH (4 wait states) | |
//! | motor encoder, quadrature, 4 counts per line, 32 bits | TIM2 in encoder mode 3 | PA0 (A), PA1 (B), AF1 |
//! | control tick, 1 kHz | TIM6 update interrupt | |
//! | current set value to the servo amplifier, 20 kHz PWM | TIM1 channel 1 | PA8, AF6 |
//! | amplifier enable | GPIO output | PB0 |
//! | fault lamp (LD2) | GPIO output | PA5 |

use hafc_firmware::control::{Imu, Inertial, TorqueStage};
use stm32g4::stm32g474::{FLASH, GPIOA, GPIOB, PWR, RCC, TIM1, TIM2, TIM6};

/// System clock, Hz.
pub const SYSCLK_HZ: u32 = 170_000_000;
/// PWM frequency of the current set value, Hz.
const PWM_HZ: u32 = 20_000;
/// TIM1's period in timer clocks.
const PWM_PERIOD: u32 = SYSCLK_HZ / PWM_HZ;

/// 170 MHz from the 16 MHz HSI: PLL /4 x85 /2, range 1 boost mode, four
/// flash wait states, AHB and both APBs undivided (timers at 170 MHz).
pub fn clocks(rcc: &RCC, pwr: &PWR, flash: &FLASH) {
    rcc.apb1enr1().modify(|_, w| w.pwren().set_bit());
    // boost mode for more than 150 MHz
    pwr.cr5().modify(|_, w| w.r1mode().clear_bit());
    flash.acr().modify(|_, w| {
        unsafe { w.latency().bits(4) }
            .prften()
            .set_bit()
            .icen()
            .set_bit()
            .dcen()
            .set_bit()
    });
    while flash.acr().read().latency().bits() != 4 {}
    rcc.pllcfgr().write(|w| {
        w.pllsrc().hsi16();
        w.pllm().div4();
        w.plln().div85();
        w.pllr().div2();
        w.pllren().set_bit()
    });
    rcc.cr().modify(|_, w| w.pllon().set_bit());
    while rcc.cr().read().pllrdy().bit_is_clear() {}
    // through AHB / 2 for the switch (the reference manual's sequence above
    // 80 MHz), then undivided
    rcc.cfgr().modify(|_, w| w.hpre().div2());
    rcc.cfgr().modify(|_, w| w.sw().pll());
    while !rcc.cfgr().read().sws().is_pll() {}
    cortex_m::asm::delay(SYSCLK_HZ / 2 / 1_000_000);
    rcc.cfgr().modify(|_, w| w.hpre().div1());
}

/// PA0/PA1 as TIM2's channel inputs, TIM2 counting both edges of both
/// channels over its full 32 bits.
pub fn encoder(tim: TIM2, rcc: &RCC, gpioa: &GPIOA) -> TIM2 {
    rcc.ahb2enr().modify(|_, w| w.gpioaen().set_bit());
    rcc.apb1enr1().modify(|_, w| w.tim2en().set_bit());
    gpioa
        .moder()
        .modify(|_, w| w.moder0().alternate().moder1().alternate());
    gpioa.afrl().modify(|_, w| w.afrl0().af1().afrl1().af1());
    gpioa
        .pupdr()
        .modify(|_, w| w.pupdr0().pull_up().pupdr1().pull_up());
    // TI1 and TI2 as inputs, each filtered over 8 clocks
    tim.ccmr1_input().write(|w| {
        w.cc1s().ti1();
        w.cc2s().ti2();
        unsafe { w.ic1f().bits(0b0011).ic2f().bits(0b0011) }
    });
    // encoder mode 3: count on TI1 and TI2 edges
    tim.smcr().write(|w| unsafe { w.sms().bits(0b011) });
    tim.arr().write(|w| w.arr().set(u32::MAX));
    tim.cr1().modify(|_, w| w.cen().set_bit());
    tim
}

/// The encoder counter's reading.
pub fn encoder_count(tim: &TIM2) -> u32 {
    tim.cnt().read().bits()
}

/// TIM6's update interrupt at `hz`.
pub fn control_tick(tim: TIM6, rcc: &RCC, hz: u32) -> TIM6 {
    rcc.apb1enr1().modify(|_, w| w.tim6en().set_bit());
    // 1 MHz count
    tim.psc()
        .write(|w| w.psc().set((SYSCLK_HZ / 1_000_000 - 1) as u16));
    tim.arr().write(|w| w.arr().set(1_000_000 / hz - 1));
    tim.egr().write(|w| w.ug().set_bit());
    tim.sr().write(|w| w.uif().clear_bit());
    tim.dier().modify(|_, w| w.uie().set_bit());
    tim.cr1().modify(|_, w| w.cen().set_bit());
    tim
}

/// Acknowledges the control tick's interrupt.
pub fn acknowledge_tick(tim: &TIM6) {
    tim.sr().write(|w| w.uif().clear_bit());
}

/// The torque output: a current set value as the PWM duty of TIM1 channel 1
/// (10 % for `-i_max`, 50 % for zero, 90 % for `+i_max`, the convention of
/// servo amplifiers with a PWM set-value input) and the amplifier's enable
/// line. The current loop runs in the amplifier.
pub struct CurrentCommand {
    tim: TIM1,
    gpiob: GPIOB,
    /// Motor torque constant, N m/A (motor side).
    k_t: f32,
    /// The amplifier's current at 90 % duty, A.
    i_max: f32,
}

impl CurrentCommand {
    /// TIM1 at [`PWM_HZ`] on PA8, the enable on PB0 (low: disabled).
    pub fn new(tim: TIM1, rcc: &RCC, gpioa: &GPIOA, gpiob: GPIOB, k_t: f32, i_max: f32) -> Self {
        rcc.ahb2enr()
            .modify(|_, w| w.gpioaen().set_bit().gpioben().set_bit());
        rcc.apb2enr().modify(|_, w| w.tim1en().set_bit());
        gpiob.moder().modify(|_, w| w.moder0().output());
        gpiob.bsrr().write(|w| w.br0().set_bit());
        gpioa.moder().modify(|_, w| w.moder8().alternate());
        gpioa.afrh().modify(|_, w| w.afrh8().af6());
        tim.arr().write(|w| w.arr().set(PWM_PERIOD - 1));
        tim.ccmr1_output()
            .write(|w| w.oc1m().pwm_mode1().oc1pe().set_bit());
        tim.ccer().write(|w| w.cc1e().set_bit());
        // an advanced-control timer drives its outputs only with MOE
        tim.bdtr().modify(|_, w| w.moe().set_bit());
        let mut stage = CurrentCommand {
            tim,
            gpiob,
            k_t,
            i_max,
        };
        stage.set_duty(0.5);
        stage.tim.cr1().modify(|_, w| w.cen().set_bit());
        stage
    }

    fn set_duty(&mut self, duty: f32) {
        let ccr = (duty * PWM_PERIOD as f32) as u32;
        self.tim.ccr(0).write(|w| w.ccr().set(ccr));
    }
}

impl TorqueStage for CurrentCommand {
    fn command(&mut self, u: f32) {
        let i = (u / self.k_t).clamp(-self.i_max, self.i_max);
        self.set_duty(0.5 + 0.4 * i / self.i_max);
        self.gpiob.bsrr().write(|w| w.bs0().set_bit());
    }

    fn disable(&mut self) {
        self.gpiob.bsrr().write(|w| w.br0().set_bit());
        self.set_duty(0.5);
    }
}

/// The fault lamp LD2 on PA5.
pub fn lamp(gpioa: &GPIOA, on: bool) {
    if on {
        gpioa.bsrr().write(|w| w.bs5().set_bit());
    } else {
        gpioa.bsrr().write(|w| w.br5().set_bit());
    }
}

/// PA5 as an output.
pub fn lamp_init(rcc: &RCC, gpioa: &GPIOA) {
    rcc.ahb2enr().modify(|_, w| w.gpioaen().set_bit());
    gpioa.moder().modify(|_, w| w.moder5().output());
}

/// The load-side gyroscope and accelerometers as the control loop reads
/// them: the latest reading the sensor driver published. The driver (its
/// bus, device and data-ready interrupt depend on the joint's sensor board)
/// calls [`ImuMailbox::publish`]; until it does, the reading is
/// [`Inertial::MISSING`] and the axis runs without load-side measurements,
/// counting each sample in `Faults::ignored_input`.
pub struct ImuMailbox {
    latest: Inertial,
}

impl ImuMailbox {
    /// Empty: no reading yet.
    pub const fn new() -> Self {
        ImuMailbox {
            latest: Inertial::MISSING,
        }
    }

    /// A new reading from the driver.
    pub fn publish(&mut self, reading: Inertial) {
        self.latest = reading;
    }
}

impl Imu for ImuMailbox {
    fn read(&mut self) -> Inertial {
        self.latest
    }
}
