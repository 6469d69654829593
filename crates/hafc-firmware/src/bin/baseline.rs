//! `footprint` without the axis: the same start-up, volatile traffic and
//! output, so that the difference of the two images is hafc's.
#![no_std]
#![no_main]

use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use hafc_firmware::{exit, paint_stack, stack_used};
use panic_semihosting as _;

static mut SENSORS: [f32; 6] = [0.0; 6];
static mut TORQUE: f32 = 0.0;

#[entry]
fn main() -> ! {
    let bottom = paint_stack();
    for k in 0..1000u16 {
        // SAFETY: single-threaded, no interrupts touch these statics.
        let r = unsafe { read_volatile(addr_of!(SENSORS)) };
        let u = r.iter().sum::<f32>() + f32::from(k) * 1e-3;
        // SAFETY: as above.
        unsafe { write_volatile(addr_of_mut!(TORQUE), u) };
    }
    hprintln!("stack {}", stack_used(bottom));
    exit(debug::EXIT_SUCCESS)
}
