//! hafc-sim: the host-side virtual testbed of hafc.
//!
//! Not yet available: the two-mass plant, sensors, experiments and the `hafc`
//! command line are being built. The crate currently only re-exports the core.

pub use hafc_core as core;
