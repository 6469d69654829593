//! An arm of N compliant joints (method section 12): its rigid-body part
//! read from a URDF ([`urdf`]) and its dynamics ([`dynamics`]), the
//! elastic-joint plant with a single joint's drive in every joint
//! ([`plant`]).

pub mod dynamics;
pub mod plant;
pub mod spec;
pub mod urdf;

pub use dynamics::{Body, Chain, Payload};
pub use plant::{ArmPlant, ArmState};
pub use spec::ArmSpec;
pub use urdf::{chain_from_urdf, chain_to_urdf};

/// The shipped arms' URDFs by name (`crates/hafc-sim/arms/`, each with the
/// provenance of its numbers in its header).
pub const SHIPPED: &[(&str, &str)] = &[
    ("iiwa14", include_str!("../../../arms/iiwa14.urdf")),
    ("manutec_r3", include_str!("../../../arms/manutec_r3.urdf")),
];

/// A shipped arm's URDF; the error names the shipped ones.
pub fn shipped(name: &str) -> Result<&'static str, crate::error::SimError> {
    SHIPPED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| {
            let names: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
            crate::error::SimError::invalid(
                "name",
                format!("no shipped arm '{name}' (shipped: {})", names.join(", ")),
            )
        })
}
