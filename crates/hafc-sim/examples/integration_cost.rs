//! The cost of the plant's integration in instructions: Hybrid executions
//! of the default testbed (from the lumped static map, without the
//! identification) integrated as the argument says, for a count under
//! callgrind, where the machine's load does not enter:
//!
//! ```text
//! cargo build --release -p hafc-sim --example integration_cost
//! for n in 1 3; do valgrind --tool=callgrind --callgrind-out-file=/dev/null \
//!     target/release/examples/integration_cost default $n; done
//! ```
//!
//! Half the difference of the two counts is one execution's. The argument
//! is `default` (the slaved states with their lag, `Integration::lagged`),
//! `steady` (the slaving without the lag, `Integration::steady`) or `split`
//! (8 substeps, never slaved).

use hafc_core::Scheme;
use hafc_sim::runs::experiment::{run_scheme, RunOptions};
use hafc_sim::world::plant::Integration;
use hafc_sim::Testbed;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut tb = Testbed::default();
    let integration = match args.get(1).map(String::as_str) {
        None | Some("default") => tb.timing.integration(),
        Some("steady") => Integration::steady(),
        Some("split") => Integration::split(8),
        Some(other) => {
            eprintln!("integration: {other:?} is not default, steady or split");
            std::process::exit(2);
        }
    };
    let executions: u32 = match args.get(2).map(|n| n.parse()) {
        None => 1,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!("executions: not a positive whole number");
            std::process::exit(2);
        }
    };
    tb.timing = tb.timing.integrating(integration);
    let map = tb.lumped_static_map();
    let t0 = std::time::Instant::now();
    run_scheme(
        &tb,
        &map,
        Scheme::Hybrid,
        RunOptions {
            executions,
            seed: 1,
        },
        &mut |_| Ok(()),
        &|| {},
    )
    .expect("the default testbed runs");
    println!(
        "{executions} executions in {:.2} ms",
        1e3 * t0.elapsed().as_secs_f64()
    );
}
