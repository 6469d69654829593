//! The `arm` command: an arm's rigid-body model, printed and written back
//! as a URDF; with `--run`, the arm in closed loop.

use hafc_sim::output::write_atomic;
use hafc_sim::world::arm::{chain_from_urdf, chain_to_urdf, shipped, Payload};
use hafc_sim::world::plant::GRAVITY;
use hafc_sim::SimError;
use nalgebra::Vector3;
use std::path::PathBuf;

/// Reads the arm (`--arm` or `--urdf`), adds the payload, prints the model
/// and writes it to `export` as a URDF.
pub fn arm(
    name: Option<String>,
    urdf: Option<PathBuf>,
    payload_mass: f64,
    payload_com: &[f64],
    export: Option<PathBuf>,
) -> Result<(), SimError> {
    let (text, label) = match (&name, &urdf) {
        (Some(n), None) => (shipped(n)?.to_string(), n.clone()),
        (None, Some(p)) => (
            super::read(p)?,
            p.file_stem()
                .map_or("arm".into(), |s| s.to_string_lossy().into_owned()),
        ),
        _ => return Err(SimError::invalid("--arm, --urdf", "give one of them")),
    };
    let chain =
        chain_from_urdf(&text, Vector3::new(0.0, 0.0, -GRAVITY), None).map_err(
            |e| match &urdf {
                Some(p) => e.in_file(p),
                None => e,
            },
        )?;
    let com = match payload_com {
        [x, y, z] => Vector3::new(*x, *y, *z),
        _ => {
            return Err(SimError::invalid(
                "--payload-com",
                format!("expected x,y,z (3 values), got {}", payload_com.len()),
            ))
        }
    };
    let payload = Payload::point(payload_mass, com);
    payload.validate()?;
    let chain = chain.with_payload(&payload);
    let q = vec![0.0; chain.dof()];
    println!(
        "{label}: {} joints, tool point at q = 0: {:.4?} m",
        chain.dof(),
        chain.tool_position(&q).as_slice()
    );
    println!(
        "{:<16} {:>10} {:>26}",
        "joint", "mass, kg", "centre of mass (body), m"
    );
    for b in &chain.bodies {
        println!(
            "{:<16} {:>10.4} {:>26}",
            b.joint,
            b.mass,
            format!("{:.4?}", b.com.as_slice())
        );
    }
    if let Some(path) = export {
        write_atomic(&path, &chain_to_urdf(&chain, &label)?)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Runs the arm (a shipped arm with drives, or an arm file) with each of
/// `schemes`, `executions` times, and prints per execution the tool point's
/// error and each joint's load 2-norm.
pub fn arm_run(
    name: Option<String>,
    testbed: Option<PathBuf>,
    schemes: &[String],
    executions: u32,
    joint_torque: bool,
) -> Result<(), SimError> {
    use hafc_sim::runs::arm::{run, ArmOptions};
    use hafc_sim::world::arm::ArmSpec;
    let spec = match (&name, &testbed) {
        (Some(n), None) => ArmSpec::shipped(n)?,
        (None, Some(p)) => {
            let text = super::read(p)?;
            ArmSpec::from_toml(&text, p.parent()).map_err(|e| e.in_file(p))?
        }
        _ => {
            return Err(SimError::invalid(
                "--arm, --testbed",
                "--run needs an arm with drives: give one of them",
            ))
        }
    };
    let schemes = schemes
        .iter()
        .map(|s| hafc_sim::runs::sweep::scheme_named("--run", s))
        .collect::<Result<Vec<_>, _>>()?;
    println!(
        "{} joints, {executions} executions, joint torque {}",
        spec.chain.dof(),
        if joint_torque { "sent" } else { "not sent" }
    );
    println!(
        "{:<8} {:>4} {:>12} {:>12}  load 2-norm per joint, rad",
        "scheme", "exec", "tool RMS, mm", "tool max, mm"
    );
    for scheme in schemes {
        let opts = ArmOptions {
            scheme,
            executions,
            seed: 1,
            joint_torque,
            substeps: spec.joints[0].timing.substeps,
        };
        for (k, e) in run(&spec, &opts)?.iter().enumerate() {
            let joints: Vec<String> = e.load_2norm.iter().map(|x| format!("{x:.2e}")).collect();
            println!(
                "{:<8} {:>4} {:>12.3} {:>12.3}  {}",
                scheme.name(),
                k + 1,
                e.tool_rms * 1e3,
                e.tool_max * 1e3,
                joints.join(" ")
            );
        }
    }
    Ok(())
}
