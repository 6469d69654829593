#![doc = include_str!("../README.md")]
//! Workspace root: hosts the cross-crate tests in `tests/` and the benchmarks
//! in `benches/`.

/// The default testbed's Hybrid axis as a constant of either float type, the one the
/// Cortex-M4F firmware runs (`crates/hafc-firmware/src/config.rs`, checked
/// against [`hafc_sim::control::setup::axis`] on the default testbed's
/// identification by `tests/firmware.rs`).
pub mod firmware {
    include!("../crates/hafc-firmware/src/config.rs");
}

/// The book's firmware page, whose example is compiled and run as a test.
#[doc = include_str!("../docs/firmware.md")]
pub mod firmware_page {}
