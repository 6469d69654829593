//! `hafc replay`.

use super::*;

/// `hafc replay`.
#[allow(clippy::too_many_arguments)]
pub fn replay(
    log_path: PathBuf,
    testbed: Option<PathBuf>,
    identified: Option<PathBuf>,
    side_flag: Option<Side>,
    ratio: Option<f64>,
    args: LogArgs,
    out: PathBuf,
) -> Result<(), SimError> {
    let tb = match &testbed {
        Some(p) => Testbed::from_file(p)?,
        None => Testbed::default(),
    };
    let name = log_path.display().to_string();
    let spec = args.spec(side_flag, ratio, 0.0);
    let log = args.read(&log_path, &spec)?;
    let map = match &identified {
        Some(p) => Some(identify::read_identification(p)?.motor_map(tb.drive.n)?),
        None => None,
    };
    let r = hafc_sim::runs::replay::replay_log(&tb, log, spec, args.inertia, map, args.dynamic)
        .map_err(|e| e.in_file(&log_path))?;
    if let Some(f) = &r.fit {
        eprintln!(
            "map from the log's {}: Fc {:.4e}, Fs {:.4e}, vs {:.4e}, sigma2 {:.4e}, offset {:.4e} ({}; motor side)",
            if r.from_samples { "moving samples" } else { "constant-speed windows" },
            f.fc,
            f.fs,
            f.vs,
            f.sigma2,
            f.offset.as_ref().map_or(0.0, |o| o.b),
            if f.model == Model::Stribeck { "whole map" } else { "Coulomb + viscous" }
        );
    }
    if let Some(d) = &r.replay.dynamic {
        print_dynamic(d, "motor side");
    }
    eprintln!(
        "{name}: {} samples, step {:.3e} s; inertia {:.4e} kg m^2 (motor side) subtracted",
        r.motion.time.len(),
        r.motion.dt,
        r.inertia
    );
    print!("{}", r.replay.table());
    let files = hafc_sim::runs::figures::write_replay(&out, &r.replay, &r.motion)?;
    println!("wrote {} to {}", files.join(", "), out.display());
    Ok(())
}
