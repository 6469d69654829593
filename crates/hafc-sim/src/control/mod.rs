//! The joint's controller: the friction map it starts from, the core's
//! configuration built from a testbed and that map, and the same written as
//! firmware source.

pub mod firmware_config;
pub mod map;
pub mod setup;
mod valid;
