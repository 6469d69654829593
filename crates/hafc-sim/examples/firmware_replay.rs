//! Writes the replay data of the Cortex-M4F measurement
//! (`crates/hafc-firmware`, run by `scripts/firmware-report`):
//!
//! - `DIR/config.rs`: the default testbed's Hybrid axis as a constant of
//!   either float type ([`hafc_sim::control::firmware_config::rust_config`], what
//!   `hafc firmware-config` writes);
//! - `DIR/inputs.bin`: the sensor readings of a closed-loop Hybrid run on the
//!   testbed (seed 1), six little-endian `f32` per sample (motor encoder,
//!   gyro, accelerometer `+r` `[x, y]`, accelerometer `-r` `[x, y]`).
//!
//! ```text
//! cargo run --release -p hafc-sim --example firmware_replay -- DIR [EXECUTIONS]
//! ```
use hafc_core::Scheme;
use hafc_sim::control::firmware_config::rust_config;
use hafc_sim::runs::experiment::{run_scheme, RunOptions};
use hafc_sim::Testbed;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(
        args.next()
            .ok_or("usage: firmware_replay DIR [EXECUTIONS]")?,
    );
    let executions: u32 = match args.next() {
        Some(e) => e
            .parse()
            .map_err(|_| format!("EXECUTIONS: not a count: {e}"))?,
        None => 2,
    };
    let tb = Testbed::default();
    let map = hafc_sim::runs::identify::identify_map(&tb)?;
    let mut bytes = Vec::new();
    run_scheme(
        &tb,
        &map,
        Scheme::Hybrid,
        RunOptions {
            executions,
            seed: 1,
        },
        &mut |s| {
            let r = &s.sensors;
            let f = |x: f64| x as f32;
            let reading = hafc_core::Sensors {
                theta_m: f(r.encoder_m),
                gyro: f(r.gyro),
                accel_plus: r.accel_plus.map(f),
                accel_minus: r.accel_minus.map(f),
                theta_l: None,
            };
            bytes.extend_from_slice(&reading.to_record());
            Ok(())
        },
        &|| {},
    )?;
    std::fs::create_dir_all(&dir)?;
    std::fs::write(dir.join("inputs.bin"), &bytes)?;
    std::fs::write(
        dir.join("config.rs"),
        rust_config(
            &hafc_sim::control::setup::axis(&tb, Scheme::Hybrid, &map)?,
            "the default testbed",
        ),
    )?;
    println!(
        "wrote {} samples ({} executions) to {}",
        bytes.len() / hafc_core::Sensors::<f32>::RECORD_BYTES,
        executions,
        dir.display()
    );
    Ok(())
}
