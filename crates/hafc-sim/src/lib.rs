//! hafc-sim: the virtual testbed of hafc.
//!
//! The two-mass plant (1)-(2) with three dynamic frictions ([`plant`]),
//! seeded sensors ([`sensors`]), the paper's repeated-task experiment for
//! each compensation scheme ([`experiment`]), the seven-scheme comparison
//! with its table, logs and figures ([`reproduce`]), the friction
//! identification that initialises the observers ([`identify`]), and the
//! testbed configuration ([`testbed`]) that every one of them reads. The
//! `hafc` command line drives it all.

pub mod error;
pub mod experiment;
pub mod figures;
pub mod firmware;
pub mod identify;
pub mod keys;
pub mod log;
pub mod output;
pub mod plant;
pub mod replay;
pub mod reproduce;
pub mod rig;
pub mod sample;
pub mod scenario;
pub mod sensors;
pub mod setup;
pub mod signals;
pub mod stress;
pub mod sweep;
pub mod testbed;

pub use error::SimError;
pub use testbed::Testbed;
