//! The build with the extensions ([`HybridExtended`]: the load-torque term
//! (7a), the payload estimate (9a) and its gravity torque (9b), all on with
//! the gains of docs/changing-world.md's configuration) in the control loop of [`hafc_firmware::drive`]:
//! against `baseline` its flash and stack, as `footprint` measures the
//! Hybrid-only build's.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::debug;
use hafc_core::HybridExtended;
use hafc_firmware::{drive, exit, paint_stack, EXTENDED};
use panic_semihosting as _;

#[entry]
fn main() -> ! {
    let bottom = paint_stack();
    let Ok(axis) = EXTENDED.try_build_for::<HybridExtended>() else {
        exit(debug::EXIT_FAILURE)
    };
    let mut st = axis.state(0.0);
    drive(bottom, &mut |s| axis.step(&mut st, s).compensator.u)
}
