#![doc = include_str!("../README.md")]
#![no_std]
#![forbid(unsafe_code)]

#[cfg(test)]
extern crate std;

pub mod axis;
pub mod compensator;
pub mod controller;
pub mod dob;
mod error;
pub mod estimator;
pub mod feedforward;
pub mod filter;
pub mod float;
pub(crate) use float::all_finite;
pub mod joint;
pub mod load_compensation;
pub mod lugre;
pub mod observer;
pub mod offset;
pub mod payload;
pub mod reference;
pub mod stream;
pub mod supervisor;
pub mod trajectory;

pub use axis::{Axis, AxisConfig, AxisOutput, AxisState, Motion, Sensors};
pub use compensator::{
    AnyScheme, Compensator, CompensatorConfig, CompensatorState, Flags, HybridExtended, HybridOnly,
    Input, Learned, LoadAcceleration, Output, Scheme, Schemes,
};
pub use error::Error;
pub use float::Real;
pub use nalgebra;
pub use stream::{Setpoint, Stream, StreamConfig, StreamState};
pub use trajectory::TaskConfig;

/// What a drive's firmware uses, in one `use hafc_core::prelude::*;`: the
/// axis and its configuration, the sensors of a sample, the schemes a build
/// compiles in, the setpoint stream, the learned-state record's key, the
/// error type and the float trait.
pub mod prelude {
    pub use crate::compensator::{SnapshotKey, SNAPSHOT_BYTES};
    pub use crate::{
        AnyScheme, Axis, AxisConfig, AxisOutput, AxisState, Error, HybridExtended, HybridOnly,
        Learned, Motion, Real, Scheme, Sensors, Setpoint, Stream, StreamConfig, StreamState,
    };
}
