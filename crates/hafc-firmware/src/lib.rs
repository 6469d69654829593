//! hafc-core on a Cortex-M4F: the board-independent control loop
//! ([`control`]), shared by every board's firmware, the CiA 402 drive
//! profile's power state machine ([`cia402`]), the drive's CANopen
//! object dictionary ([`od`], from which `hafc-drive.eds` is written) and
//! its CANopen node ([`canopen`]), and,
//! with the `qemu` feature, its measurement under QEMU.
//!
//! The configuration is `src/config.rs`, the default testbed's Hybrid axis
//! as a constant of either float type ([`AXIS`] in `f32`), written by
//! `hafc firmware-config --out crates/hafc-firmware/src/config.rs`; the
//! workspace test `tests/firmware.rs` checks that it still equals the
//! testbed's. The input sequence is `$HAFC_REPLAY_DIR/inputs.bin` from
//! `cargo run -p hafc-sim --example firmware_replay -- DIR`: the sensor readings of a closed-loop run on the testbed,
//! six little-endian `f32` per sample (motor encoder angle, gyro,
//! accelerometer `+r` `[x, y]`, accelerometer `-r` `[x, y]`).
//!
//! Binaries (feature `qemu`):
//! - `replay`: every sample through [`hafc_core::Axis::step`] in `f32`,
//!   timed with SysTick, each block timed again in isolation on the inputs
//!   the whole step gave it; prints counts and the outputs.
//! - `footprint` and `baseline`: one axis driven from volatile inputs, and
//!   the same program without it; their section sizes differ by the
//!   compensator's flash and RAM. `loaded`: `footprint` with the
//!   configuration opaque to the compiler, as for parameters loaded at run
//!   time.
//! - `extended` and `extended_replay`: the same for the build with the
//!   extensions ([`EXTENDED`], `HybridExtended`): its flash and stack
//!   against `baseline`, and its whole step and compensator step timed on
//!   the recorded readings (a separate image, so that the Hybrid-only
//!   figures stay those of a firmware without them).
#![no_std]

pub mod bus;
pub mod canopen;
pub mod cia402;
pub mod control;
pub mod od;

use hafc_core::AxisConfig;

mod generated {
    include!("config.rs");
}

pub use generated::{config, Configured};

/// The axis configuration in `f32`, in read-only data: build it in place
/// with `AXIS.try_build_for::<HybridOnly>()`.
pub static AXIS: AxisConfig<f32> = <f32 as Configured>::AXIS;

/// A copy of [`AXIS`], to change before building (the replay's estimator
/// gains).
pub fn axis_config() -> AxisConfig<f32> {
    AXIS
}

/// [`AXIS`] with the extensions on, as docs/changing-world.md configures them: the
/// load-torque term (7a) with `gamma_mu = 100`, the payload estimate (9a)
/// with `gamma_J = 30` within 0.5 and 4 times `Jl` above 1 rad/s^2, and
/// the payload's gravity torque (9b) with `gamma_G = 100` within 50 N m; in
/// read-only data like [`AXIS`]: build it with
/// `EXTENDED.try_build_for::<HybridExtended>()`.
pub static EXTENDED: AxisConfig<f32> = {
    let mut config = <f32 as Configured>::AXIS;
    let c = &mut config.compensator;
    c.observer.load_torque = hafc_core::observer::LoadTorqueConfig {
        gamma: 100.0,
        gamma5: 0.0,
        initial: 0.0,
    };
    let j_l = c.joint.j_l;
    c.payload = hafc_core::payload::PayloadConfig {
        gamma: 30.0,
        j_min: 0.5 * j_l,
        j_max: 4.0 * j_l,
        min_acceleration: 1.0,
        gravity_gamma: 100.0,
        gravity_max: 50.0,
        gravity: [0.0, 0.0],
    };
    config
};

/// A copy of [`EXTENDED`], to change before building.
pub fn extended_config() -> AxisConfig<f32> {
    EXTENDED
}

#[cfg(feature = "qemu")]
mod qemu;
#[cfg(feature = "qemu")]
pub use qemu::*;
