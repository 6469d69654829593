#![doc = include_str!("../README.md")]
//! Workspace root: hosts the cross-crate tests in `tests/` and the benchmarks
//! in `benches/`.

/// The default testbed's Hybrid axis as a generic configuration, the one the
/// Cortex-M4F firmware runs (`crates/hafc-firmware/src/config.rs`, checked
/// against [`hafc_sim::Testbed::axis`] by `tests/firmware.rs`).
pub mod firmware {
    use hafc_core::controller::ControllerConfig;
    use hafc_core::dob::DobConfig;
    use hafc_core::estimator::{EstimatorConfig, Gain};
    use hafc_core::joint::JointConfig;
    use hafc_core::load_compensation::{LoadCompensationConfig, LoadForm};
    use hafc_core::lugre::{LuGreConfig, Sigma};
    use hafc_core::observer::ObserverConfig;
    use hafc_core::reference::ReferenceConfig;
    use hafc_core::supervisor::SupervisorConfig;
    use hafc_core::trajectory::{Limits, TaskConfig};
    use hafc_core::{AxisConfig, CompensatorConfig, LoadAcceleration, Real, Scheme};
    include!("../crates/hafc-firmware/src/config.rs");
}
