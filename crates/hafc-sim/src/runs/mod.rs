//! What is run on the testbed or on recorded data: the experiment, the
//! identification, the comparison of the schemes, the stress suite, sweeps,
//! the replay of a log, and their figures.

pub mod arm;
pub mod experiment;
pub mod figures;
pub mod identify;
pub mod replay;
pub mod reproduce;
pub mod stress;
pub mod sweep;
