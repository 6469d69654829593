//! The QEMU images' common parts: the recorded readings, the stack
//! measurement, the exit, and the volatile control loop of the footprint.

use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_semihosting::{debug, hprintln};
use hafc_core::Sensors;

/// The recorded sensor readings.
pub static INPUTS: &[u8] = include_bytes!(concat!(env!("HAFC_REPLAY_DIR"), "/inputs.bin"));

/// Bytes per recorded sample.
pub const SAMPLE_BYTES: usize = Sensors::<f32>::RECORD_BYTES;

/// Recorded samples.
pub fn samples() -> usize {
    INPUTS.len() / SAMPLE_BYTES
}

/// Sample `i` (`< samples()`), as the axis reads it; non-finite past the
/// end.
pub fn sensors(i: usize) -> Sensors<f32> {
    match INPUTS
        .get(i * SAMPLE_BYTES..(i + 1) * SAMPLE_BYTES)
        .and_then(|b| b.try_into().ok())
    {
        Some(record) => Sensors::from_record(record),
        None => Sensors {
            theta_m: f32::NAN,
            gyro: f32::NAN,
            accel_plus: [f32::NAN; 2],
            accel_minus: [f32::NAN; 2],
            theta_l: None,
        },
    }
}

const STACK_PAINT: u32 = 0xDEAD_BEEF;

extern "C" {
    static __sheap: u32;
    static _stack_start: u32;
}

/// Stack depth the measurement can see, bytes.
pub const STACK_WINDOW: usize = 64 * 1024;

/// Fills the [`STACK_WINDOW`] below the current frame with a pattern (less
/// where `.bss` ends sooner); returns its bottom, for [`stack_used`].
pub fn paint_stack() -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    let floor = core::ptr::addr_of!(__sheap) as usize;
    let bottom = sp.saturating_sub(STACK_WINDOW).max(floor) & !3;
    let mut p = bottom as *mut u32;
    // SAFETY: the words from `bottom` (at or above the end of .bss/.data,
    // `__sheap`) to 256 bytes below the stack pointer are unused RAM: there
    // is no heap, and the stack above has not grown there yet.
    unsafe {
        while (p as usize) < sp - 256 {
            p.write_volatile(STACK_PAINT);
            p = p.add(1);
        }
    }
    bottom
}

/// Deepest stack use since [`paint_stack`] returned `bottom`, bytes from the
/// top of the stack.
pub fn stack_used(bottom: usize) -> usize {
    let top = core::ptr::addr_of!(_stack_start) as usize;
    let mut p = bottom as *const u32;
    // SAFETY: reads back the words `paint_stack` wrote, below the stack top.
    unsafe {
        while (p as usize) < top && p.read_volatile() == STACK_PAINT {
            p = p.add(1);
        }
    }
    top - p as usize
}

/// Ends the QEMU run with `code`.
pub fn exit(code: debug::ExitStatus) -> ! {
    debug::exit(code);
    loop {
        cortex_m::asm::wfi();
    }
}

/// Stand-in for the sensor registers of a drive.
static mut SENSORS: [f32; 6] = [0.0; 6];
/// Stand-in for the torque command register.
static mut TORQUE: f32 = 0.0;

/// The control loop of the `footprint` and `baseline` images: 1000 samples
/// of `step` on sensors read from volatile memory, each torque written to
/// volatile memory; then the stack use since [`paint_stack`] returned
/// `bottom` is printed and QEMU exits.
pub fn drive(bottom: usize, step: &mut dyn FnMut(&Sensors<f32>) -> f32) -> ! {
    for k in 0..1000u16 {
        // SAFETY: single-threaded, and no interrupt touches these statics.
        let r = unsafe { read_volatile(addr_of!(SENSORS)) };
        let s = Sensors {
            theta_m: r[0] + f32::from(k) * 1e-3,
            gyro: r[1],
            accel_plus: [r[2], r[3] + 9.81],
            accel_minus: [r[4], r[5] + 9.81],
            theta_l: None,
        };
        let u = step(&s);
        // SAFETY: as above.
        unsafe { write_volatile(addr_of_mut!(TORQUE), u) };
    }
    hprintln!("stack {}", stack_used(bottom));
    exit(debug::EXIT_SUCCESS)
}

/// Starts SysTick counting core clock cycles down from its 24-bit maximum,
/// for the timed images; `false` if the peripherals were taken already.
pub fn start_systick() -> bool {
    let Some(mut p) = cortex_m::Peripherals::take() else {
        return false;
    };
    p.SYST.set_clock_source(SystClkSource::Core);
    p.SYST.set_reload(0x00FF_FFFF);
    p.SYST.clear_current();
    p.SYST.enable_counter();
    true
}

/// SysTick ticks counted down from `t0` to `t1` (24-bit counter).
#[inline(always)]
pub fn elapsed(t0: u32, t1: u32) -> u64 {
    u64::from(t0.wrapping_sub(t1) & 0x00FF_FFFF)
}

/// SysTick ticks of 40,000 `nop`s: the ticks-per-instruction factor. Out of
/// line, so that the 80 KB of `nop`s sit between no code and its literals.
#[inline(never)]
pub fn calibration() -> u64 {
    let t0 = SYST::get_current();
    // SAFETY: `nop` has no effect.
    unsafe { core::arch::asm!(".rept 40000", "nop", ".endr", options(nomem, nostack)) };
    let t1 = SYST::get_current();
    elapsed(t0, t1)
}
