//! hafc-py: Python bindings of hafc.
//!
//! Not yet available: the crate reserves its place in the workspace and
//! builds against the core and the testbed.

pub use hafc_core as core;
pub use hafc_sim as sim;
