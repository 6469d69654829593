//! What a run keeps: every signal of a sample, which of them are stored,
//! and the MCAP logs that carry them.

pub mod log;
pub mod sample;
pub mod signals;
