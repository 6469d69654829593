//! The Manutec r3's joints as single-joint testbeds, each scheme's load
//! 2-norm per execution, with the file's gains (the single joint's
//! defaults) and with the gains that carry an inertia (`k_v`, `k_i`,
//! `Gamma`, `gamma3`, `gamma4`) scaled by the joint's `J_m + J_l / N^2`
//! against the default testbed's (docs/arm.md).
//!
//! `cargo run --release -p hafc-sim --example manutec_gains [EXECUTIONS]`

use hafc_core::Scheme;
use hafc_sim::runs::experiment::{run_scheme, RunOptions};
use hafc_sim::world::arm::ArmSpec;
use hafc_sim::Testbed;

fn main() -> Result<(), hafc_sim::SimError> {
    let executions: u32 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(8);
    let spec = ArmSpec::shipped("manutec_r3")?;
    let d = Testbed::default().drive;
    let reference = d.j_m + d.j_l / (d.n * d.n);
    for (i, joint) in spec.joints.iter().enumerate() {
        let f = (joint.drive.j_m + joint.drive.j_l / (joint.drive.n * joint.drive.n)) / reference;
        let mut scaled = joint.clone();
        let (c, o) = (&mut scaled.controller, &mut scaled.observer);
        c.k_v *= f;
        c.k_i *= f;
        o.gamma.iter_mut().for_each(|g| *g *= f);
        o.gamma3 *= f;
        o.gamma4 *= f;
        for (gains, tb) in [("file", joint), ("scaled", &scaled)] {
            let map = tb.lumped_static_map();
            for scheme in [
                Scheme::NoComp,
                Scheme::FfC,
                Scheme::FfS,
                Scheme::FfA,
                Scheme::Hybrid,
            ] {
                let run = run_scheme(
                    tb,
                    &map,
                    scheme,
                    RunOptions {
                        executions,
                        seed: 1,
                    },
                    &mut |_| Ok(()),
                    &|| {},
                )?;
                let norms: Vec<String> = run
                    .executions
                    .iter()
                    .map(|e| {
                        let q1 = if e.mode == "q1" { "*" } else { "" };
                        format!("{:.2e}{q1}", e.norms.load_2norm)
                    })
                    .collect();
                println!(
                    "axis {} (inertia x{f:.1}), {gains} gains, {}: {}",
                    i + 1,
                    scheme.name(),
                    norms.join(" ")
                );
            }
        }
    }
    println!("(* the execution ran in q1)");
    Ok(())
}
