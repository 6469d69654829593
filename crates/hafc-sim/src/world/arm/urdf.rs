//! An arm's rigid-body model from a URDF: a serial chain of revolute joints
//! on a fixed base (URDF read by `urdf-rs`). Fixed joints merge their link
//! into the body they hang on (its inertia moved to that body's frame);
//! `continuous` joints are revolute joints without limits. What the model
//! cannot take is refused naming the element: a prismatic, floating,
//! planar or spherical joint, a mimic joint, a zero axis, a tree that
//! branches into two moving joints, a robot with no joint or several roots.
//! A joint's `<dynamics>` (damping, friction) is read by nobody: the
//! drive's friction and damping are the testbed's (`[[arm.joints]]`), and
//! the rotor's inertia is the motor side's `J_m N^2` (method section 12),
//! never added to the links as well.

use super::dynamics::{Body, Chain, MassProperties};
use crate::error::SimError;
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;

/// A pose of the URDF (`xyz`, `rpy`) as an isometry.
fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = *p.xyz;
    let [r, pi, yaw] = *p.rpy;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, yaw),
    )
}

/// A link's inertial element in the link's frame (none: massless).
fn link_mass(link: &urdf_rs::Link) -> Result<MassProperties, SimError> {
    let i = &link.inertial;
    let t = &i.inertia;
    let inertia = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let m = i.mass.value;
    let key = || format!("urdf: link '{}'", link.name);
    if !(m.is_finite() && m >= 0.0) {
        return Err(SimError::invalid(
            key(),
            format!("mass must be finite and not negative (is {m})"),
        ));
    }
    if !inertia.iter().all(|x| x.is_finite()) {
        return Err(SimError::invalid(key(), "inertia must be finite"));
    }
    let at = pose(&i.origin);
    Ok(MassProperties {
        mass: m,
        com: Vector3::zeros(),
        inertia,
    }
    .moved(&at))
}

/// The file's joints by their parent link, each checked: its links exist,
/// it is revolute, continuous or fixed, and no mimic.
fn joints_by_parent<'a>(
    robot: &'a urdf_rs::Robot,
    links: &HashMap<&str, &urdf_rs::Link>,
) -> Result<HashMap<&'a str, Vec<&'a urdf_rs::Joint>>, SimError> {
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    for j in &robot.joints {
        let refused =
            |reason: String| SimError::invalid(format!("urdf: joint '{}'", j.name), reason);
        for l in [&j.parent.link, &j.child.link] {
            if !links.contains_key(l.as_str()) {
                return Err(refused(format!(
                    "names the link '{l}', which the file does not have"
                )));
            }
        }
        if j.mimic.is_some() {
            return Err(refused("mimic joints are not supported".into()));
        }
        use urdf_rs::JointType::*;
        match j.joint_type {
            Revolute | Continuous | Fixed => {}
            ref other => {
                return Err(refused(format!(
                    "type {other:?} is not supported: revolute, continuous and fixed joints only"
                )))
            }
        }
        children.entry(j.parent.link.as_str()).or_default().push(j);
    }
    Ok(children)
}

/// The one link that no joint moves.
fn root_link(robot: &urdf_rs::Robot) -> Result<&str, SimError> {
    let child_of: std::collections::HashSet<&str> =
        robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !child_of.contains(l))
        .collect();
    match roots.as_slice() {
        [r] => Ok(*r),
        _ => Err(SimError::invalid(
            "urdf",
            format!(
                "a chain has one root link; the file has {}: {}",
                roots.len(),
                roots.join(", ")
            ),
        )),
    }
}

/// The body that the moving joint `j`, placed at `at` in its parent body,
/// carries (its mass properties summed later, with its fixed links').
fn moving_body(j: &urdf_rs::Joint, at: &Isometry3<f64>) -> Result<Body, SimError> {
    let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    let axis = Unit::try_new(a, 1e-12).ok_or_else(|| {
        SimError::invalid(format!("urdf: joint '{}'", j.name), "the axis is zero")
    })?;
    let l = &j.limit;
    Ok(Body {
        joint: j.name.clone(),
        link: j.child.link.clone(),
        limits: (j.joint_type != urdf_rs::JointType::Continuous)
            .then_some([l.lower, l.upper, l.effort, l.velocity]),
        rotation: Rotation3::from(at.rotation),
        translation: at.translation.vector,
        axis,
        mass: 0.0,
        com: Vector3::zeros(),
        inertia: Matrix3::zeros(),
    })
}

/// The chain of the URDF `text`, gravity `gravity` (base frame, m/s^2), the
/// tool point at the origin of `tool_link` (default: the last link of the
/// chain, after its fixed joints).
pub fn chain_from_urdf(
    text: &str,
    gravity: Vector3<f64>,
    tool_link: Option<&str>,
) -> Result<Chain, SimError> {
    let robot =
        urdf_rs::read_from_string(text).map_err(|e| SimError::invalid("urdf", e.to_string()))?;
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let children = joints_by_parent(&robot, &links)?;
    let root = root_link(&robot)?;
    let mut bodies: Vec<Body> = Vec::new();
    // the cluster of links rigidly attached to the current body (the base
    // first), each with its placement in the body's frame
    let mut start: (&str, Isometry3<f64>) = (root, Isometry3::identity());
    let mut tool = (None::<&str>, Isometry3::identity());
    loop {
        let mut cluster = vec![start];
        let mut moving: Vec<(&urdf_rs::Joint, Isometry3<f64>)> = Vec::new();
        let mut k = 0;
        while k < cluster.len() {
            let (link, at) = cluster[k];
            for j in children.get(link).into_iter().flatten() {
                let placed = at * pose(&j.origin);
                match j.joint_type {
                    urdf_rs::JointType::Fixed => cluster.push((j.child.link.as_str(), placed)),
                    _ => moving.push((j, placed)),
                }
            }
            k += 1;
        }
        if let Some(b) = bodies.last_mut() {
            let mut m = MassProperties::NONE;
            for (link, at) in &cluster {
                m = m.plus(link_mass(links[link])?.moved(at));
            }
            b.mass = m.mass;
            b.com = m.com;
            b.inertia = m.inertia;
        }
        match moving.as_slice() {
            [] => {
                // the tool: the named link of the last body, else its last
                // link
                let pick = match tool_link {
                    Some(name) => cluster.iter().find(|(l, _)| *l == name),
                    None => cluster.last(),
                };
                tool = pick.map_or(tool, |(l, at)| (Some(*l), *at));
                break;
            }
            [(j, at)] => {
                bodies.push(moving_body(j, at)?);
                start = (j.child.link.as_str(), Isometry3::identity());
            }
            many => {
                let names: Vec<&str> = many.iter().map(|(j, _)| j.name.as_str()).collect();
                return Err(SimError::invalid(
                    format!("urdf: link '{}'", cluster[0].0),
                    format!(
                        "the arm branches into {} moving joints ({}): a serial chain only",
                        many.len(),
                        names.join(", ")
                    ),
                ));
            }
        }
    }
    if bodies.is_empty() {
        return Err(SimError::invalid(
            "urdf",
            "no revolute joint: nothing moves",
        ));
    }
    if let (Some(name), None) = (tool_link, tool.0) {
        return Err(SimError::invalid(
            "tool_link",
            format!("'{name}' is not a link of the last body"),
        ));
    }
    let tool_link = tool.0.unwrap_or_default().to_string();
    Ok(Chain {
        bodies,
        gravity,
        tool: tool.1,
        tool_link,
    })
}

/// The rigid-body model of `chain` as a URDF named `name`: a base link,
/// each body's joint (its placement, axis and limits) and link (its mass
/// properties, fixed links and payload merged), and the tool frame on a
/// fixed joint; reading it back gives the same dynamics.
pub fn chain_to_urdf(chain: &Chain, name: &str) -> Result<String, SimError> {
    let v = |x: &Vector3<f64>| urdf_rs::Vec3([x.x, x.y, x.z]);
    let placed = |r: &Rotation3<f64>, p: &Vector3<f64>| {
        let (roll, pitch, yaw) = r.euler_angles();
        urdf_rs::Pose {
            xyz: v(p),
            rpy: urdf_rs::Vec3([roll, pitch, yaw]),
        }
    };
    let link = |name: &str, m: Option<&Body>| urdf_rs::Link {
        name: name.to_string(),
        inertial: match m {
            None => urdf_rs::Inertial::default(),
            Some(b) => urdf_rs::Inertial {
                origin: urdf_rs::Pose {
                    xyz: v(&b.com),
                    rpy: urdf_rs::Vec3([0.0; 3]),
                },
                mass: urdf_rs::Mass { value: b.mass },
                inertia: urdf_rs::Inertia {
                    ixx: b.inertia[(0, 0)],
                    ixy: b.inertia[(0, 1)],
                    ixz: b.inertia[(0, 2)],
                    iyy: b.inertia[(1, 1)],
                    iyz: b.inertia[(1, 2)],
                    izz: b.inertia[(2, 2)],
                },
            },
        },
        visual: Vec::new(),
        collision: Vec::new(),
    };
    let joint = |name: &str,
                 parent: &str,
                 child: &str,
                 kind,
                 origin,
                 axis: Vector3<f64>,
                 limits: Option<[f64; 4]>| {
        let [lower, upper, effort, velocity] = limits.unwrap_or([0.0; 4]);
        urdf_rs::Joint {
            name: name.to_string(),
            joint_type: kind,
            origin,
            parent: urdf_rs::LinkName {
                link: parent.to_string(),
            },
            child: urdf_rs::LinkName {
                link: child.to_string(),
            },
            axis: urdf_rs::Axis { xyz: v(&axis) },
            limit: urdf_rs::JointLimit {
                lower,
                upper,
                effort,
                velocity,
                ..Default::default()
            },
            calibration: None,
            dynamics: None,
            mimic: None,
            safety_controller: None,
        }
    };
    let base = "base";
    let mut links = vec![link(base, None)];
    let mut joints = Vec::new();
    let mut parent = base.to_string();
    for b in &chain.bodies {
        use urdf_rs::JointType::{Continuous, Revolute};
        let kind = if b.limits.is_some() {
            Revolute
        } else {
            Continuous
        };
        let origin = placed(&b.rotation, &b.translation);
        joints.push(joint(
            &b.joint,
            &parent,
            &b.link,
            kind,
            origin,
            b.axis.into_inner(),
            b.limits,
        ));
        links.push(link(&b.link, Some(b)));
        parent = b.link.clone();
    }
    let t = &chain.tool;
    let tool_name =
        if chain.tool_link.is_empty() || chain.bodies.iter().any(|b| b.link == chain.tool_link) {
            format!("{parent}_tool")
        } else {
            chain.tool_link.clone()
        };
    joints.push(joint(
        &format!("{tool_name}_joint"),
        &parent,
        &tool_name,
        urdf_rs::JointType::Fixed,
        placed(&t.rotation.to_rotation_matrix(), &t.translation.vector),
        Vector3::x(),
        None,
    ));
    links.push(link(&tool_name, None));
    let robot = urdf_rs::Robot {
        name: name.to_string(),
        version: None,
        links,
        joints,
        materials: Vec::new(),
    };
    urdf_rs::write_to_string(&robot).map_err(|e| SimError::invalid("urdf", e.to_string()))
}
