//! Simulated time over wall time of one closed-loop run (plant, sensors,
//! load estimator, compensator) on one core, without logging.
//!
//! `cargo run --release -p hafc-sim --example speed`

use hafc_core::Scheme;
use hafc_sim::runs::experiment::{run_scheme, RunOptions};
use hafc_sim::Testbed;

fn main() {
    let tb = Testbed::default();
    let executions = 40;
    let sim = f64::from(executions) * tb.task().expect("valid default").period();
    let map = hafc_sim::runs::identify::identify_map(&tb).expect("the default identifies");
    for scheme in Scheme::ALL {
        let t0 = std::time::Instant::now();
        run_scheme(
            &tb,
            &map,
            scheme,
            RunOptions {
                executions,
                seed: 1,
            },
            &mut |_| Ok(()),
            &|| {},
        )
        .expect("valid default");
        let wall = t0.elapsed().as_secs_f64();
        println!(
            "{:<8} {sim:.1} s simulated in {wall:.3} s: {:.0} x real time",
            scheme.name(),
            sim / wall
        );
    }
}
