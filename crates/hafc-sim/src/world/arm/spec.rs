//! An arm as a testbed file describes it: the rigid-body model from a URDF
//! (`[arm] urdf`), a payload at the flange (`[arm.payload]`), and one
//! `[[arm.joints]]` per joint, each in the single joint's own keys (`drive`,
//! `friction`, `sensors`, gains) over the file's other sections, which every
//! joint shares. A joint is a single-joint testbed, validated as one, and
//! its errors are named by the key the user wrote
//! (`arm.joints[2].drive.k_j: must be positive`).
//!
//! A joint's `drive.j_l` is the link inertia its drive sees: `M_ii` at the
//! home pose `q = 0` with the payload, unless the joint gives it. The arm's
//! gravity comes from its links, so a joint's `drive.gravity_torque` is
//! refused.

use super::dynamics::{Chain, Payload};
use super::urdf::chain_from_urdf;
use crate::error::SimError;
use crate::world::keys;
use crate::world::plant::GRAVITY;
use crate::world::testbed::Testbed;
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use std::path::Path;

/// The `[arm]` section.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmSection {
    /// A shipped arm's name, or a URDF file (relative to the testbed file).
    urdf: String,
    /// The link whose origin is the tool point.
    #[serde(default)]
    tool_link: Option<String>,
    #[serde(default)]
    payload: PayloadSection,
    #[serde(default)]
    joints: Vec<toml::Value>,
}

/// `[arm.payload]`: at the tool frame.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct PayloadSection {
    /// kg.
    mass: f64,
    /// Centre of mass in the tool frame, m.
    com: [f64; 3],
    /// Inertia about the centre of mass, tool frame axes, kg m^2 (rows).
    inertia: [[f64; 3]; 3],
}

/// An arm: its rigid-body model with the payload, and a single-joint
/// testbed per joint.
#[derive(Debug, Clone)]
pub struct ArmSpec {
    /// The URDF the rigid-body model was read from.
    pub urdf: String,
    /// The rigid-body model, the payload merged into its last body.
    pub chain: Chain,
    /// The payload at the flange.
    pub payload: Payload,
    /// Each joint's drive, frictions, sensors and gains.
    pub joints: Vec<Testbed>,
}

/// The shipped arms' testbed files, by name (`crates/hafc-sim/arms/`).
const SHIPPED: &[(&str, &str)] = &[("manutec_r3", include_str!("../../../arms/manutec_r3.toml"))];

/// An error of joint `i`, named by the key the user wrote.
pub(crate) fn of_joint(i: usize, e: SimError) -> SimError {
    match e {
        SimError::Invalid { key, reason, .. } => {
            SimError::invalid(format!("arm.joints[{i}].{key}"), reason)
        }
        SimError::Toml { path, message } => SimError::Toml {
            path,
            message: format!("arm.joints[{i}]: {message}"),
        },
        other => other,
    }
}

impl ArmSpec {
    /// The arm's plant: the chain with the payload and each joint's drive.
    pub fn plant(&self) -> super::ArmPlant {
        super::ArmPlant {
            chain: self.chain.clone(),
            drives: self.joints.iter().map(Testbed::plant).collect(),
        }
    }

    /// A shipped arm with its drives (`manutec_r3`).
    pub fn shipped(name: &str) -> Result<ArmSpec, SimError> {
        let text = SHIPPED
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
            .ok_or_else(|| {
                let names: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
                SimError::invalid(
                    "name",
                    format!(
                        "no shipped arm with drives '{name}' (shipped: {})",
                        names.join(", ")
                    ),
                )
            })?;
        ArmSpec::from_toml(text, None)
    }

    /// An arm from a testbed TOML with an `[arm]` section; a URDF path in
    /// it is relative to `dir`.
    pub fn from_toml(text: &str, dir: Option<&Path>) -> Result<ArmSpec, SimError> {
        let mut root: toml::Value =
            toml::from_str(text).map_err(|e| crate::world::testbed::toml_err(e.to_string()))?;
        let arm = root
            .as_table_mut()
            .and_then(|t| t.remove("arm"))
            .ok_or_else(|| SimError::invalid("arm", "the file has no [arm] section"))?;
        let arm = ArmSection::deserialize(arm)
            .map_err(|e| crate::world::testbed::toml_err(format!("arm: {}", e.message())))?;
        let urdf = match super::shipped(&arm.urdf) {
            Ok(t) => t.to_string(),
            Err(_) => {
                let path = dir.unwrap_or(Path::new(".")).join(&arm.urdf);
                std::fs::read_to_string(&path).map_err(|e| {
                    let names: Vec<&str> = super::SHIPPED.iter().map(|(n, _)| *n).collect();
                    SimError::invalid(
                        "arm.urdf",
                        format!(
                            "'{}' is neither a shipped arm ({}) nor a file that reads ({}: {e})",
                            arm.urdf,
                            names.join(", "),
                            path.display()
                        ),
                    )
                })?
            }
        };
        let rigid = chain_from_urdf(
            &urdf,
            Vector3::new(0.0, 0.0, -GRAVITY),
            arm.tool_link.as_deref(),
        )?;
        let p = &arm.payload;
        let payload = Payload {
            mass: p.mass,
            com: Vector3::from(p.com),
            inertia: Matrix3::from_fn(|r, c| p.inertia[r][c]),
        };
        payload.validate().map_err(|e| match e {
            SimError::Invalid { key, reason, .. } => {
                SimError::invalid(format!("arm.{key}"), reason)
            }
            other => other,
        })?;
        let chain = rigid.with_payload(&payload);
        if arm.joints.len() != chain.dof() {
            return Err(SimError::invalid(
                "arm.joints",
                format!(
                    "{} joints for the {} moving joints of the URDF",
                    arm.joints.len(),
                    chain.dof()
                ),
            ));
        }
        let shared = Testbed::default().overridden(root)?;
        let home = chain.mass_matrix(&vec![0.0; chain.dof()]);
        let joints = arm
            .joints
            .into_iter()
            .enumerate()
            .map(|(i, overlay)| {
                if keys::get(&overlay, "drive.gravity_torque").is_some() {
                    return Err(SimError::invalid(
                        format!("arm.joints[{i}].drive.gravity_torque"),
                        "the arm's gravity comes from its links",
                    ));
                }
                let mut overlay = overlay;
                if keys::get(&overlay, "drive.j_l").is_none() {
                    let drive = overlay
                        .as_table_mut()
                        .ok_or_else(|| {
                            SimError::invalid(format!("arm.joints[{i}]"), "must be a table")
                        })?
                        .entry("drive")
                        .or_insert_with(|| toml::Value::Table(Default::default()));
                    if let Some(d) = drive.as_table_mut() {
                        d.insert("j_l".into(), toml::Value::Float(home[(i, i)]));
                    }
                }
                shared.overridden(overlay).map_err(|e| of_joint(i, e))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ArmSpec {
            urdf,
            chain,
            payload,
            joints,
        })
    }
}
