//! Column names and their units: a CSV header's name split into the side
//! of the reducer it states, its quantity and its unit, as every reader of
//! recorded data (points, logs, setpoints) takes it.

use serde::{Deserialize, Serialize};

/// The side of the reducer a quantity is measured on (by default the
/// output, where a load is measured).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The motor shaft (what the compensator's map (31) refers to).
    Motor,
    /// The output (load) side of the reducer.
    #[default]
    Joint,
}

impl std::str::FromStr for Side {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "motor" => Ok(Side::Motor),
            "joint" => Ok(Side::Joint),
            _ => Err(format!("expected motor or joint, not {s:?}")),
        }
    }
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Side::Motor => "motor",
            Side::Joint => "joint",
        })
    }
}

/// A header name split into its side prefix, its quantity and its unit,
/// lower case: `Motor_Velocity (rad/s)`, `motor_velocity_rad_s` and
/// `motor velocity [rad/s]` all give `(Some(Motor), "velocity", "rads")`.
pub fn split_name(name: &str) -> (Option<Side>, String, String) {
    let n = name.trim().to_ascii_lowercase().replace([' ', '-'], "_");
    let (side, rest) = if let Some(r) = n.strip_prefix("motor_") {
        (Some(Side::Motor), r.to_string())
    } else if let Some(r) = n.strip_prefix("joint_") {
        (Some(Side::Joint), r.to_string())
    } else {
        (None, n)
    };
    let rest = rest.replace(['(', '[', ']', ')'], "_").replace("__", "_");
    let rest = rest.trim_end_matches('_');
    let (base, unit) = rest.split_once('_').unwrap_or((rest, ""));
    (side, base.to_string(), unit.replace(['/', '_'], ""))
}
