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
//! | CANopen, classic CAN at 1 Mbit/s (through a transceiver) | FDCAN1, its Rx FIFO 0 interrupt, kernel clock PCLK1 | PA11 (RX), PA12 (TX), AF9 |
//! | the learned-state record | FLASH, the last 2 KiB page of bank 2 (dual-bank mode, the reset default), outside the image (`memory.x`) | |

use hafc_core::compensator::SNAPSHOT_BYTES;
use hafc_firmware::control::{Imu, Inertial, TorqueStage};
use stm32g4::stm32g474::{FDCAN1, FLASH, GPIOA, GPIOB, PWR, RCC, TIM1, TIM2, TIM6};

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

/// FDCAN1's message RAM (RM0440, 44.3.3: its layout is fixed, 212 words).
const CAN_RAM: usize = 0x4000_A400;
/// The message RAM's Rx FIFO 0 (3 elements of 18 words) and Tx buffers (3
/// elements of 18 words), byte offsets.
const RX_FIFO0: usize = 0x0B0;
const TX_BUFFERS: usize = 0x278;
const ELEMENT: usize = 72;

/// The drive's CAN controller: FDCAN1 in classic CAN (no flexible data
/// rate) at 1 Mbit/s, every standard frame accepted into Rx FIFO 0 (the
/// node picks its own), extended and remote frames rejected, a frame
/// arriving interrupt line 0 (`FDCAN1_IT0`), transmission through the Tx
/// FIFO.
pub struct Can {
    regs: FDCAN1,
    /// Frames lost to a full receive FIFO, and frames not sent (the Tx FIFO
    /// full: the bus is off or nobody acknowledges).
    pub lost: u32,
    pub unsent: u32,
}

/// 1 Mbit/s from the 170 MHz kernel clock: prescaler 10 (17 MHz), 17 time
/// quanta per bit (1 + 13 + 3: sample point at 82 %, CiA 301's
/// recommendation for 1 Mbit/s being 75 to 90 %), resynchronisation jump 3.
const PRESCALER: u32 = 10;
const TSEG1: u32 = 13;
const TSEG2: u32 = 3;
const SJW: u32 = 3;

/// FDCAN1 on PA11/PA12, running (out of initialisation) at 1 Mbit/s.
pub fn can(regs: FDCAN1, rcc: &RCC, gpioa: &GPIOA) -> Can {
    rcc.ahb2enr().modify(|_, w| w.gpioaen().set_bit());
    rcc.ccipr().modify(|_, w| w.fdcansel().pclk());
    rcc.apb1enr1().modify(|_, w| w.fdcanen().set_bit());
    gpioa
        .moder()
        .modify(|_, w| w.moder11().alternate().moder12().alternate());
    gpioa.afrh().modify(|_, w| w.afrh11().af9().afrh12().af9());
    gpioa
        .ospeedr()
        .modify(|_, w| w.ospeedr12().very_high_speed());
    // initialisation, with the configuration registers writable
    regs.cccr().modify(|_, w| w.init().set_bit());
    while regs.cccr().read().init().bit_is_clear() {}
    regs.cccr()
        .modify(|_, w| w.cce().set_bit().fdoe().clear_bit());
    // SAFETY (each `bits`): the values are within the fields' widths.
    regs.nbtp().write(|w| unsafe {
        w.nbrp()
            .bits((PRESCALER - 1) as u16)
            .ntseg1()
            .bits((TSEG1 - 1) as u8)
            .ntseg2()
            .bits((TSEG2 - 1) as u8)
            .nsjw()
            .bits((SJW - 1) as u8)
    });
    // no filter elements: standard frames into FIFO 0, extended rejected,
    // remote frames rejected; FIFO 0 blocking (a full FIFO drops the new
    // frame, counted)
    regs.rxgfc().write(|w| unsafe {
        w.lss()
            .bits(0)
            .lse()
            .bits(0)
            .anfs()
            .bits(0)
            .anfe()
            .bits(2)
            .rrfs()
            .set_bit()
            .rrfe()
            .set_bit()
    });
    regs.txbc().write(|w| w.tfqm().clear_bit());
    regs.ie().write(|w| w.rf0ne().set_bit().rf0le().set_bit());
    regs.ils().write(|w| w.rxfifo0().clear_bit());
    regs.ile().write(|w| w.eint0().set_bit());
    regs.cccr().modify(|_, w| w.init().clear_bit());
    while regs.cccr().read().init().bit_is_set() {}
    Can {
        regs,
        lost: 0,
        unsent: 0,
    }
}

impl Can {
    /// The oldest frame in Rx FIFO 0, taken out of it: its COB-ID, data and
    /// length. Acknowledges the interrupt's flags.
    pub fn receive(&mut self) -> Option<(u16, [u8; 8], usize)> {
        let ir = self.regs.ir().read();
        if ir.rf0l().bit_is_set() {
            self.lost = self.lost.saturating_add(1);
        }
        self.regs
            .ir()
            .write(|w| w.rf0n().set_bit().rf0l().set_bit());
        let status = self.regs.rxf0s().read().bits();
        if status & 0xF == 0 {
            return None;
        }
        let get = ((status >> 8) & 0x3) as usize;
        let at = (CAN_RAM + RX_FIFO0 + get * ELEMENT) as *const u32;
        // SAFETY: the element `get` of Rx FIFO 0 in FDCAN1's message RAM,
        // filled by the controller and ours until acknowledged below.
        let [r0, r1, lo, hi] = unsafe {
            [
                at.read_volatile(),
                at.add(1).read_volatile(),
                at.add(2).read_volatile(),
                at.add(3).read_volatile(),
            ]
        };
        self.regs
            .rxf0a()
            .write(|w| unsafe { w.f0ai().bits(get as u8) });
        let cob = ((r0 >> 18) & 0x7FF) as u16;
        let len = (((r1 >> 16) & 0xF) as usize).min(8);
        let mut data = [0u8; 8];
        data[..4].copy_from_slice(&lo.to_le_bytes());
        data[4..].copy_from_slice(&hi.to_le_bytes());
        Some((cob, data, len))
    }

    /// Queues the frame `cob` with `data` (at most 8 bytes) for
    /// transmission; counted in `unsent` when the Tx FIFO is full.
    pub fn send(&mut self, cob: u16, data: &[u8]) {
        let status = self.regs.txfqs().read().bits();
        if status & (1 << 21) != 0 {
            self.unsent = self.unsent.saturating_add(1);
            return;
        }
        let put = ((status >> 16) & 0x3) as usize;
        let len = data.len().min(8);
        let mut bytes = [0u8; 8];
        bytes[..len].copy_from_slice(&data[..len]);
        let at = (CAN_RAM + TX_BUFFERS + put * ELEMENT) as *mut u32;
        // SAFETY: the Tx buffer `put` in FDCAN1's message RAM, free (the
        // FIFO is not full) until its add request below.
        unsafe {
            at.write_volatile(u32::from(cob & 0x7FF) << 18);
            at.add(1).write_volatile((len as u32) << 16);
            at.add(2)
                .write_volatile(u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]));
            at.add(3)
                .write_volatile(u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]));
        }
        self.regs
            .txbar()
            .write(|w| unsafe { w.ar().bits(1 << put) });
    }
}

/// Start of the flash page that holds the learned-state record.
const RECORD_ADDRESS: usize = 0x0807_F800;
/// That page's number within bank 2 (2 KiB pages, dual-bank mode).
const RECORD_PAGE: u8 = 127;
/// The record's bytes rounded up to the flash's 64-bit programming unit.
const RECORD_WORDS: usize = SNAPSHOT_BYTES.div_ceil(8);

/// The record as it is in flash: what the drive stored before it was last
/// switched off, or erased flash (all ones), which `restore` refuses.
pub fn stored_record() -> &'static [u8] {
    // SAFETY: the page is mapped, readable flash outside the image
    // (memory.x), written only by `store_record`, which runs at a lower
    // priority than nothing that reads it (only `init` reads it).
    unsafe { core::slice::from_raw_parts(RECORD_ADDRESS as *const u8, SNAPSHOT_BYTES) }
}

/// Why the flash refused an operation: the status register's error bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FlashError(pub u32);

/// The status register's error flags (OPERR, PROGERR, WRPERR, PGAERR,
/// SIZERR, PGSERR, MISERR, FASTERR, RDERR, OPTVERR); written as ones to
/// clear them.
const FLASH_ERRORS: u32 = 0x0000_C3FA;

fn flash_wait(flash: &FLASH) -> Result<(), FlashError> {
    while flash.sr().read().bsy().bit_is_set() {}
    let errors = flash.sr().read().bits() & FLASH_ERRORS;
    if errors != 0 {
        flash.sr().write(|w| unsafe { w.bits(errors) });
        return Err(FlashError(errors));
    }
    Ok(())
}

/// Erases the record's page and programs `record` into it, 64 bits at a
/// time (RM0440, 3.3.7 and 3.3.8); the flash is locked again whatever
/// happens. Bank 2 is programmed while the code runs from bank 1, so the
/// control interrupt keeps its timing (the erase takes about 22 ms).
pub fn store_record(flash: &FLASH, record: &[u8; SNAPSHOT_BYTES]) -> Result<(), FlashError> {
    while flash.sr().read().bsy().bit_is_set() {}
    flash.sr().write(|w| unsafe { w.bits(FLASH_ERRORS) });
    if flash.cr().read().lock().bit_is_set() {
        flash
            .keyr()
            .write(|w| unsafe { w.keyr().bits(0x4567_0123) });
        flash
            .keyr()
            .write(|w| unsafe { w.keyr().bits(0xCDEF_89AB) });
    }
    let result = (|| {
        flash
            .cr()
            .modify(|_, w| unsafe { w.per().set_bit().bker().set_bit().pnb().bits(RECORD_PAGE) });
        flash.cr().modify(|_, w| w.strt().set_bit());
        let erased = flash_wait(flash);
        flash
            .cr()
            .modify(|_, w| w.per().clear_bit().bker().clear_bit());
        erased?;
        flash.cr().modify(|_, w| w.pg().set_bit());
        let mut programmed = Ok(());
        for k in 0..RECORD_WORDS {
            let mut dw = [0xFFu8; 8];
            let bytes = &record[8 * k..(8 * k + 8).min(SNAPSHOT_BYTES)];
            dw[..bytes.len()].copy_from_slice(bytes);
            let lo = u32::from_le_bytes([dw[0], dw[1], dw[2], dw[3]]);
            let hi = u32::from_le_bytes([dw[4], dw[5], dw[6], dw[7]]);
            let at = (RECORD_ADDRESS + 8 * k) as *mut u32;
            // SAFETY: an aligned double word of the erased record page, in
            // programming mode; the two halves in order, as the flash
            // interface requires.
            unsafe {
                core::ptr::write_volatile(at, lo);
                core::ptr::write_volatile(at.add(1), hi);
            }
            programmed = flash_wait(flash);
            if programmed.is_err() {
                break;
            }
        }
        flash.cr().modify(|_, w| w.pg().clear_bit());
        programmed
    })();
    flash.cr().modify(|_, w| w.lock().set_bit());
    result
}
