//! The `arm` command: an arm's rigid-body model, printed and written back
//! as a URDF.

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
