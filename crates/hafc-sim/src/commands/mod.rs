//! The `identify` and `replay` commands (friction from the testbed, from
//! points or from a recorded log, and the observers replayed on a log) and
//! the `arm` command.

mod arm;
mod identification;
mod log_args;
mod replay_log;

pub use arm::{arm, arm_run};
pub use identification::{identify, Source};
pub use log_args::LogArgs;
use log_args::{FitFrom, GravityArg};
pub use replay_log::replay;

use hafc_sim::control::map::FrictionMap;
use hafc_sim::runs::identify::log::{
    points_from_log, read_log_columns, Columns, Log, LogSpec, Window,
};
use hafc_sim::runs::identify::{self, Model, Side, StaticFit};
use hafc_sim::{SimError, Testbed};
use std::path::{Path, PathBuf};

pub(super) fn read(path: &Path) -> Result<String, SimError> {
    std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The side from a file's header and from `--side`: they must agree.
pub(super) fn side_of(
    file: Option<Side>,
    flag: Option<Side>,
    origin: &str,
) -> Result<Option<Side>, SimError> {
    match (file, flag) {
        (Some(a), Some(b)) if a != b => Err(SimError::Invalid {
            origin: format!("{origin}: "),
            key: "--side".into(),
            reason: format!("{b}, but the file's header says {a}"),
        }),
        (a, b) => Ok(a.or(b)),
    }
}

/// A fit's table, with columns of reference values (name, `[Fc, Fs, vs,
/// sigma2, mu]`, `mu` NaN where unknown) and its diagnostics.
pub(super) fn print_fit(name: &str, f: &StaticFit, refs: &[(&str, [f64; 5])]) {
    let model = match f.model {
        Model::Stribeck => "the whole map (31)",
        Model::CoulombViscous => "Coulomb + viscous (Fs = Fc)",
    };
    println!(
        "{name}: {model}; {} points, RMS residual {:.3e} N m, R^2 {:.6}",
        f.points, f.rms, f.r2
    );
    if let Some(r) = &f.reason {
        println!("  (not the whole map: {r})");
    }
    let mut head = format!("{:<8} {:>12} {:>12}", "", "identified", "std. error");
    for (r, _) in refs {
        head.push_str(&format!(" {r:>16}"));
    }
    println!("{head}");
    let values = [
        f.fc,
        f.fs,
        f.vs,
        f.sigma2,
        f.load.as_ref().map_or(0.0, |l| l.mu),
    ];
    let rows = if f.load.is_some() { 5 } else { 4 };
    let std_err = |i: usize| {
        if i < 4 {
            f.std_err[i]
        } else {
            f.load.as_ref().and_then(|l| l.std_err)
        }
    };
    for (i, k) in ["Fc", "Fs", "vs", "sigma2", "mu"]
        .iter()
        .take(rows)
        .enumerate()
    {
        let se = match std_err(i) {
            Some(s) => format!("{s:>12.2e}"),
            None => format!("{:>12}", "-"),
        };
        let mut line = format!("{k:<8} {:>12.4e} {se}", values[i]);
        for (_, t) in refs {
            if t[i].is_nan() {
                line.push_str(&format!(" {:>16}", "-"));
            } else {
                line.push_str(&format!(" {:>16.4e}", t[i]));
            }
        }
        println!("{line}");
    }
    let range =
        |r: Option<[f64; 2]>| r.map_or("none".to_string(), |[a, b]| format!("{a:.3e} to {b:.3e}"));
    println!(
        "  speeds covered (rad/s): positive {}, negative {}",
        range(f.speed_range.positive),
        range(f.speed_range.negative)
    );
    if !f.active_bounds.is_empty() {
        println!("  on its bounds: {}", f.active_bounds.join(", "));
    }
    if !f.outliers.is_empty() {
        println!(
            "  {} point(s) with a residual above 4 robust standard deviations (kept in the fit): {:?}",
            f.outliers.len(),
            f.outliers
        );
    }
    if let Some(o) = &f.offset {
        match &o.reason {
            None => println!(
                "  direction offset b = {:.4e} N m (std. error {}): Coulomb levels {:.4e} (positive) and {:.4e} (negative)",
                o.b,
                o.std_err.map_or("-".to_string(), |s| format!("{s:.2e}")),
                f.fc + o.b,
                f.fc - o.b
            ),
            Some(r) => println!("  direction offset: not kept (fitted {:.3e} N m: {r})", o.fitted),
        }
    }
    if let Some(g) = &f.gravity {
        let se = |x: Option<f64>| x.map_or("-".to_string(), |s| format!("{s:.2e}"));
        println!(
            "  gravity torque G_s sin + G_c cos of the joint angle: G_s = {:.4e} N m (std. error {}), G_c = {:.4e} N m (std. error {}), over {:.3} rad",
            g.g[0],
            se(g.std_err[0]),
            g.g[1],
            se(g.std_err[1]),
            g.span
        );
        println!(
            "    that is --gravity {:.6} --angle-down {:.6} (m g l sin(theta - angle_down)), or [payload] gravity = [{:.6}, {:.6}] in this joint angle",
            g.amplitude, g.angle_down, g.g[0], g.g[1]
        );
    }
    if let Some(l) = &f.load {
        let se = l.std_err.map_or("-".to_string(), |s| format!("{s:.2e}"));
        println!(
            "  load dependence (31a): mu = {:.4e} (std. error {se}) over {} load levels, |tau_l| {:.3e} to {:.3e} N m",
            l.mu, l.levels, l.range[0], l.range[1]
        );
        if let Some(r) = &l.reason {
            println!("    (not kept, fitted {:.4e}: {r})", l.fitted);
        }
    }
}

/// The output-error fit as the command line prints it.
pub(super) fn print_dynamic(d: &identify::DynamicFit, side: &str) {
    let pm = |x: Option<f64>| x.map_or("-".into(), |e| format!("{e:.2e}"));
    eprintln!(
        "LuGre by output error ({side}): sigma0 {:.4e} +- {}, sigma1 {:.4e} +- {} (correlation {}), map Fc {:.4e}, Fs {:.4e}, vs {:.4e}, sigma2 {:.4e}, offset {:.4e}{}; RMS {:.4e} N m against the static map's {:.4e} on the same {} samples ({} reversals, {} samples in a pre-sliding transient)",
        d.sigma0,
        pm(d.std_err[0]),
        d.sigma1,
        pm(d.std_err[1]),
        d.correlation.map_or("-".into(), |c| format!("{c:+.2}")),
        d.map.fc,
        d.map.fs,
        d.map.vs,
        d.map.sigma2,
        d.map.offset,
        if d.map_held { " (held at the static fit)" } else { "" },
        d.rms,
        d.rms_static,
        d.samples,
        d.reversals,
        d.transient_samples
    );
    eprintln!(
        "  inside the transients: RMS {:.4e} N m against the static map's {:.4e}",
        d.rms_transient[1], d.rms_transient[0]
    );
    if let Some(r) = &d.sigma1_reason {
        eprintln!("  {r}");
    }
    eprintln!("  (standard errors assume uncorrelated residuals: optimistic where the model misses a slow effect)");
}
