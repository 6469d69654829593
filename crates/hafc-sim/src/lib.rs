//! hafc-sim: the virtual testbed of hafc, in folders that follow its
//! pipeline; each folder uses only those above it in this list.
//!
//! - [`world`]: the joint as it is simulated. The testbed configuration
//!   ([`world::testbed`]) that everything reads, named by dotted keys
//!   ([`world::keys`]), with events that change it during a run
//!   ([`world::scenario`]) and motion programs streamed to the drive
//!   ([`world::program`]); the two-mass plant (1)-(2) with three dynamic
//!   frictions ([`world::plant`]) and seeded sensors ([`world::sensors`]),
//!   stepped together by the [`world::rig`]: every loop that runs the plant
//!   (the experiment, the identification, Python's `Plant`) runs it through
//!   the rig.
//! - [`control`]: the joint's controller, built from a testbed and the
//!   friction map ([`control::map`]) it starts from ([`control::setup`]),
//!   and written as firmware source ([`control::firmware_config`]).
//! - [`record`]: what a run keeps: every signal of a sample
//!   ([`record::sample`]), the choice of signals ([`record::signals`]) and
//!   the MCAP logs ([`record::log`]).
//! - [`runs`]: what is run on it. The paper's repeated-task experiment for
//!   each compensation scheme ([`runs::experiment`]), the friction
//!   identification that initialises the observers ([`runs::identify`]), the
//!   seven-scheme comparison with its table, logs and figures
//!   ([`runs::reproduce`], [`runs::figures`]), the stress suite
//!   ([`runs::stress`]), sweeps ([`runs::sweep`]) and the observers
//!   replayed on a recorded log ([`runs::replay`]).
//! - Beneath all: errors named by the key the user wrote ([`error`]),
//!   output directories written atomically ([`output`]), records
//!   flattened to numbers ([`flat`]) and the units of recorded columns
//!   ([`units`]).
//!
//! The `hafc` command line drives it all.

pub mod control;
pub mod error;
pub mod flat;
pub mod output;
pub mod record;
pub mod runs;
pub mod units;
pub mod world;

pub use error::SimError;
pub use world::testbed::Testbed;
