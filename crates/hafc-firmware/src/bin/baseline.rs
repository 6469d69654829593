//! The control loop of [`hafc_firmware::drive`] without the axis: the
//! difference of `footprint`'s image and this one is hafc's.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use hafc_firmware::{drive, paint_stack};
use panic_semihosting as _;

#[entry]
fn main() -> ! {
    let bottom = paint_stack();
    drive(bottom, &mut |s| {
        s.theta_m + s.gyro + s.accel_plus[0] + s.accel_plus[1] + s.accel_minus[0] + s.accel_minus[1]
    })
}
