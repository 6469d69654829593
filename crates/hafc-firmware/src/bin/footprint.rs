//! The axis alone in the control loop of [`hafc_firmware::drive`]: with
//! `baseline`, the same loop without the axis, it measures the compensator's
//! flash (the difference of the section sizes) and its stack (printed).
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use hafc_core::HybridOnly;
use hafc_firmware::{drive, exit, paint_stack, AXIS};
use panic_semihosting as _;

#[entry]
fn main() -> ! {
    let bottom = paint_stack();
    let Ok(axis) = AXIS.try_build_for::<HybridOnly>() else {
        exit(debug::EXIT_FAILURE)
    };
    let mut st = axis.state(0.0);
    drive(bottom, &mut |s| axis.step(&mut st, s).compensator.u)
}
