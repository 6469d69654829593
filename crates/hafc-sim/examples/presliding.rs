//! Pre-sliding stiffness of the default testbed's drive with a fine encoder.
//!
//! `cargo run --release -p hafc-sim --example presliding`
use hafc_sim::runs::identify::presliding;
use hafc_sim::Testbed;
fn main() {
    for counts in [20_000u32, 1 << 20, 1 << 24] {
        let mut tb = Testbed::default();
        tb.sensors.encoder_counts = counts;
        let p = presliding(&tb, tb.lumped_static_map().fs, 1).expect("valid");
        println!("{counts:>9} counts/rev: {p:?}");
    }
}
