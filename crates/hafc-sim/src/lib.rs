//! hafc-sim: the virtual testbed of hafc.
//!
//! - The testbed configuration ([`testbed`]) that everything reads, named by
//!   dotted keys ([`keys`]), with events that change it during a run
//!   ([`scenario`]).
//! - The two-mass plant (1)-(2) with three dynamic frictions ([`plant`]) and
//!   seeded sensors ([`sensors`]), stepped together by the [`rig`]: every
//!   loop that runs the plant (the experiment, the identification, Python's
//!   `Plant`) runs it through the rig.
//! - The friction identification that initialises the observers
//!   ([`identify`]), and the controller built from a testbed and an
//!   identified map ([`setup`]).
//! - The paper's repeated-task experiment for each compensation scheme
//!   ([`experiment`], every signal of a sample in [`sample`]), the
//!   seven-scheme comparison with its table, logs and figures
//!   ([`reproduce`]), the stress suite ([`stress`]), sweeps ([`sweep`]) and
//!   the observers replayed on a recorded log ([`replay`]).
//! - Motion programs streamed to the drive instead of its own task: several
//!   tasks, random moves, pauses ([`program`]).
//!
//! The `hafc` command line drives it all.

pub mod error;
pub mod experiment;
pub mod figures;
pub mod firmware;
pub mod identify;
pub mod keys;
pub mod log;
pub mod output;
pub mod plant;
pub mod program;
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
