//! The axis alone, driven from volatile inputs: with `baseline`, which is
//! this program without the axis, it measures the compensator's flash (the
//! difference of the section sizes) and its stack (printed).
#![no_std]
#![no_main]

use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use hafc_core::Sensors;
use hafc_firmware::{axis_config, exit, paint_stack, stack_used};
use panic_semihosting as _;

/// Stand-in for the sensor registers.
static mut SENSORS: [f32; 6] = [0.0; 6];
/// Stand-in for the torque command register.
static mut TORQUE: f32 = 0.0;

#[entry]
fn main() -> ! {
    let bottom = paint_stack();
    let Ok(axis) = axis_config().try_build() else {
        exit(debug::EXIT_FAILURE)
    };
    let mut st = axis.state(0.0);
    for k in 0..1000u16 {
        // SAFETY: single-threaded, no interrupts touch these statics.
        let r = unsafe { read_volatile(addr_of!(SENSORS)) };
        let s = Sensors {
            theta_m: r[0] + f32::from(k) * 1e-3,
            gyro: r[1],
            accel_plus: [r[2], r[3] + 9.81],
            accel_minus: [r[4], r[5] + 9.81],
            theta_l: None,
        };
        let u = axis.step(&mut st, &s).compensator.u;
        // SAFETY: as above.
        unsafe { write_volatile(addr_of_mut!(TORQUE), u) };
    }
    hprintln!("stack {}", stack_used(bottom));
    exit(debug::EXIT_SUCCESS)
}
