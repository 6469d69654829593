//! The joint as it is simulated: its configuration, the events and
//! programs that drive it, the plant, its sensors, and the rig that steps
//! them together.

pub mod arm;
pub mod keys;
pub mod plant;
pub mod program;
pub mod rig;
pub mod scenario;
pub mod sensors;
pub mod testbed;
