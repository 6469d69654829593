//! The `footprint` image with the configuration read as if
//! from a parameter store at run time (`black_box`): the compiler cannot
//! evaluate any of the start-up validation, as it does for the compiled-in
//! constant. The difference to `baseline` is the flash of a drive whose
//! parameters are loaded at start-up (an EEPROM, a commissioning tool).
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
    let Ok(axis) = core::hint::black_box(&AXIS).try_build_for::<HybridOnly>() else {
        exit(debug::EXIT_FAILURE)
    };
    let mut st = axis.state(0.0);
    drive(bottom, &mut |s| axis.step(&mut st, s).compensator.u)
}
