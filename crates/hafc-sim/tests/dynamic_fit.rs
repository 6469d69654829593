//! The LuGre model identified by output error along an excitation
//! trajectory, and other models' predictions scored on the same samples.
//!
//! The logs are generated from known LuGre parameters: the joint follows a
//! sum of three sines (both directions, a reversal every second or so), the
//! bristle state is integrated exactly on a grid ten times finer than the
//! log's irregular 0.5-1.5 ms stamps, and the torque carries white noise.

use hafc_sim::runs::identify::log::{
    motion, read_log_columns, sample_points, Columns, Log, LogSpec,
};
use hafc_sim::runs::identify::*;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};

/// The generated joint's LuGre (standard: `beta = sigma0`).
#[derive(Clone, Copy)]
struct Truth {
    fc: f64,
    fs: f64,
    vs: f64,
    sigma0: f64,
    sigma1: f64,
    sigma2: f64,
}

const TRUTH: Truth = Truth {
    fc: 0.5,
    fs: 0.8,
    vs: 0.05,
    sigma0: 1000.0,
    sigma1: 3.0,
    sigma2: 0.1,
};

/// The motion: position and velocity at `t`, scaled by `scale` in speed.
fn path(t: f64, scale: f64) -> (f64, f64) {
    let (a, w) = ([0.3, 0.12, 0.05], [1.9, 4.4, 7.3]);
    let x: f64 = (0..3).map(|k| a[k] * (w[k] * t + k as f64).sin()).sum();
    let v: f64 = (0..3)
        .map(|k| a[k] * w[k] * (w[k] * t + k as f64).cos())
        .sum();
    (scale * x, scale * v)
}

/// `seconds` of the joint at irregular stamps, the torque the LuGre
/// friction plus noise of `noise` N m.
fn excitation(p: Truth, seconds: f64, noise: f64, scale: f64, seed: u64) -> Log {
    let mut rng = StdRng::seed_from_u64(seed);
    let normal = Normal::new(0.0, noise.max(1e-300)).unwrap();
    let g = |v: f64| p.fc + (p.fs - p.fc) * (-(v / p.vs).powi(2)).exp();
    let mut log = Log::default();
    let (mut t, mut z) = (0.0f64, 0.0f64);
    while t < seconds {
        let (x, v) = path(t, scale);
        let z_dot = v - p.sigma0 * v.abs() * z / g(v);
        let f = p.sigma0 * z + p.sigma1 * z_dot + p.sigma2 * v;
        log.time.push(t);
        log.position.push(x);
        log.torque.push(f + normal.sample(&mut rng));
        let step = rng.random_range(0.0005..0.0015);
        // the exact bristle step on a grid ten times finer
        for _ in 0..10 {
            let h = step / 10.0;
            let (_, vm) = path(t + 0.5 * h, scale);
            let a = p.sigma0 * vm.abs() / g(vm);
            let zss = vm.signum() * g(vm) / p.sigma0;
            z = zss + (z - zss) * (-a * h).exp();
            t += h;
        }
    }
    log
}

fn spec() -> LogSpec {
    LogSpec {
        side: Some(Side::Joint),
        window: 0.02,
        ..LogSpec::default()
    }
}

/// The static fit of the moving samples, then the output-error fit.
fn fits(log: &Log) -> (StaticFit, Result<DynamicFit, hafc_sim::SimError>) {
    let m = motion(log, &spec()).unwrap();
    let (bins, _) = sample_points(&m, &spec());
    let v: Vec<f64> = bins.iter().map(|x| x.velocity).collect();
    let u: Vec<f64> = bins.iter().map(|x| x.torque).collect();
    let s = fit_static_map(&v, &u).unwrap();
    let d = fit_dynamic(&m, &s);
    (s, d)
}

#[test]
fn the_output_error_fit_recovers_sigma0_and_sigma1() {
    let log = excitation(TRUTH, 30.0, 0.02, 1.0, 1);
    let (s, d) = fits(&log);
    let d = d.unwrap();
    println!(
        "static: Fc {:.4} Fs {:.4} vs {:.4} sigma2 {:.4}, RMS {:.4e}",
        s.fc, s.fs, s.vs, s.sigma2, d.rms_static
    );
    println!(
        "dynamic: sigma0 {:.1} +- {:?}, sigma1 {:.3} +- {:?}, map {:?}, RMS {:.4e}, {} reversals, {} transient samples",
        d.sigma0, d.std_err[0], d.sigma1, d.std_err[1], d.map, d.rms, d.reversals, d.transient_samples
    );
    let (e0, e1) = (d.std_err[0].unwrap(), d.std_err[1].unwrap());
    assert!((d.sigma0 - TRUTH.sigma0).abs() < 3.0 * e0, "{d:?}");
    assert!((d.sigma1 - TRUTH.sigma1).abs() < 3.0 * e1, "{d:?}");
    // and the errors say something: a tenth of the values at most
    assert!(e0 < 0.1 * TRUTH.sigma0 && e1 < 0.1 * TRUTH.sigma1, "{d:?}");
    assert!(!d.map_held);
    assert!((d.map.fc - TRUTH.fc).abs() < 0.05 && (d.map.sigma2 - TRUTH.sigma2).abs() < 0.02);
    // the dynamic model explains the transients the static map cannot
    assert!(d.rms < 0.8 * d.rms_static, "{d:?}");
    // the residual is the noise
    assert!(d.rms < 1.2 * 0.02, "{d:?}");
}

#[test]
fn without_bristle_damping_sigma1_is_set_to_zero_with_the_reason() {
    let truth = Truth {
        sigma1: 0.0,
        ..TRUTH
    };
    let log = excitation(truth, 20.0, 0.02, 1.0, 2);
    let d = fits(&log).1.unwrap();
    println!("{d:?}");
    assert!((d.sigma0 - truth.sigma0).abs() < 3.0 * d.std_err[0].unwrap());
    // either determined near 0 and dropped, or kept within its errors of 0
    match &d.sigma1_reason {
        Some(r) => assert!(d.sigma1 == 0.0 && r.contains("not determined"), "{r}"),
        None => assert!(d.sigma1 < 3.0 * d.std_err[1].unwrap(), "{d:?}"),
    }
}

/// Bristles too stiff for the sampling (a pre-sliding displacement
/// `3 Fs / sigma0` of 2.4e-7 rad, passed within a sample of each reversal):
/// refused, saying why.
#[test]
fn a_log_that_does_not_excite_presliding_is_refused() {
    let truth = Truth {
        sigma0: 1e7,
        ..TRUTH
    };
    let log = excitation(truth, 20.0, 0.02, 1.0, 3);
    let e = fits(&log).1.unwrap_err().to_string();
    assert!(e.contains("does not excite pre-sliding"), "{e}");
    // one direction only: no reversal
    let mut one = Log::default();
    for k in 0..4000 {
        let t = k as f64 * 1e-3;
        one.time.push(t);
        one.position.push(0.2 * t + 0.01 * (3.0 * t).sin());
        one.torque
            .push(TRUTH.fc + 0.1 * (0.2 + 0.03 * (3.0 * t).cos()));
    }
    let m = motion(&one, &spec()).unwrap();
    let v = [0.1, 0.2, 0.3, 0.4, -0.1, -0.2, -0.3, -0.4];
    let u = v.map(|x: f64| 0.5 * x.signum() + 0.1 * x);
    let s = fit_static_map(&v, &u).unwrap();
    let e = fit_dynamic(&m, &s).unwrap_err().to_string();
    assert!(e.contains("never reverses"), "{e}");
}

/// A log's prediction columns are read by name, carried through the
/// dropped duplicates and the sign convention, and scored by `replay` on
/// exactly the samples the observers are: a column equal to the logged
/// torque scores 0, one offset by a known error scores that error.
#[test]
fn replay_scores_the_logs_own_prediction_columns_on_the_same_samples() {
    let log = excitation(TRUTH, 10.0, 0.02, 1.0, 4);
    let mut rng = StdRng::seed_from_u64(5);
    let mut csv = String::from("stamp,angle_of_joint,friction_measured,exact,biased,,\n");
    for i in 0..log.time.len() {
        // `exact` predicts the logged torque itself, `biased` 0.1 N m above
        let clean = log.torque[i];
        let biased = clean + 0.1;
        // written with the other sign convention, which --torque-sign -1 undoes
        csv.push_str(&format!(
            "{},{},{},{},{},,\n",
            log.time[i], log.position[i], -clean, -clean, -biased
        ));
        // a repeated stamp now and then, dropped with its predictions
        if rng.random_range(0.0..1.0) < 0.01 {
            csv.push_str(&format!(
                "{},{},{},{},{},,\n",
                log.time[i], log.position[i], clean, 99.0, 99.0
            ));
        }
    }
    let cols = Columns {
        time: Some("stamp".into()),
        position: Some("angle_of_joint".into()),
        torque: Some("friction_measured".into()),
        compare: vec!["exact".into(), "biased".into()],
    };
    let spec = LogSpec {
        torque_sign: -1.0,
        ..spec()
    };
    let read = read_log_columns(&csv, "models.csv", &spec, &cols).unwrap();
    assert_eq!(read.compare.len(), 2);
    let tb = hafc_sim::Testbed::default();
    let r = hafc_sim::runs::replay::replay_log(&tb, read, spec, Some(0.0), None, false).unwrap();
    let n = tb.drive.n;
    let c = &r.replay.compared;
    assert_eq!(c[0].scheme, "exact");
    assert_eq!(r.replay.to_log_side, n);
    // the duplicates' 99 never reach the score; the sign is the torque's
    assert!(c[0].rms * n < 1e-12, "{:?}", c[0].rms);
    assert!((c[1].rms * n - 0.1).abs() < 1e-9, "{:?}", c[1].rms * n);
    assert_eq!(c[1].bands.len(), r.replay.observers[0].bands.len());
    assert!(r.replay.table().contains("biased"));
    // a missing column is named
    let bad = Columns {
        compare: vec!["LuGre".into()],
        ..cols
    };
    let e = read_log_columns(&csv, "models.csv", &spec, &bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--compare") && e.contains("\"LuGre\""), "{e}");
}

/// The command line: `identify --dynamic` writes the fit beside the map,
/// `replay --dynamic --compare` scores the fitted model and the log's
/// column, and the combinations that cannot work say why.
#[test]
fn the_command_line_fits_and_replays_the_dynamic_model() {
    let log = excitation(TRUTH, 12.0, 0.02, 1.0, 6);
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::from("t_s,joint_q3,dq3,q3_friction,ModelA\n");
    for i in 0..log.time.len() {
        csv.push_str(&format!(
            "{},{},0,{},{}\n",
            log.time[i],
            log.position[i],
            log.torque[i],
            log.torque[i] + 0.05
        ));
    }
    let path = dir.path().join("excitation.csv");
    std::fs::write(&path, csv).unwrap();
    let exe = env!("CARGO_BIN_EXE_hafc");
    let run = |args: &[&str]| {
        let mut c = std::process::Command::new(exe);
        c.args(args)
            .args(["--log", path.to_str().unwrap(), "--window", "0.02"])
            .args(["--torque-column", "q3_friction", "--out"])
            .arg(dir.path().join("out"));
        let o = c.output().unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        (o.status.success(), text)
    };
    let (ok, text) = run(&["identify", "--fit", "samples", "--dynamic"]);
    assert!(
        ok && text.contains("LuGre by output error (joint side)"),
        "{text}"
    );
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/identification.json")).unwrap(),
    )
    .unwrap();
    let s0 = report["dynamic"]["sigma0"].as_f64().unwrap();
    let e0 = report["dynamic"]["std_err"][0].as_f64().unwrap();
    assert!((s0 - TRUTH.sigma0).abs() < 3.0 * e0, "{s0} +- {e0}");
    let (ok, text) = run(&[
        "replay",
        "--inertia",
        "0",
        "--dynamic",
        "--compare",
        "ModelA",
    ]);
    assert!(ok, "{text}");
    let rows: Vec<&str> = text.lines().filter(|l| l.starts_with("ModelA")).collect();
    // the table row and the speed-band row
    assert_eq!(rows.len(), 2, "{text}");
    assert!(rows[0].contains("5.0000e-2"), "{}", rows[0]);
    assert!(text.lines().any(|l| l.starts_with("LuGre ")), "{text}");
    let (ok, text) = run(&["identify", "--compare", "ModelA"]);
    assert!(!ok && text.contains("--compare"), "{text}");
    let (ok, text) = run(&["identify", "--dynamic", "--gravity", "fit"]);
    assert!(
        !ok && text.contains("--dynamic") && text.contains("--gravity G"),
        "{text}"
    );
    let (ok, text) = run(&["replay", "--compare", "ModelB"]);
    assert!(!ok && text.contains("\"ModelB\""), "{text}");
}

/// A joint whose torque is the static map alone (no bristles: it slides
/// at once): the fit finds nothing the static map does not explain, and
/// refuses, saying so.
#[test]
fn a_log_without_presliding_is_refused() {
    let mut log = excitation(TRUTH, 12.0, 0.02, 1.0, 8);
    let m = motion(&log, &spec()).unwrap();
    let mut rng = StdRng::seed_from_u64(9);
    let noise = Normal::new(0.0, 0.02).unwrap();
    let g = |v: f64| TRUTH.fc + (TRUTH.fs - TRUTH.fc) * (-(v / TRUTH.vs).powi(2)).exp();
    for (u, v) in log.torque.iter_mut().zip(&m.velocity) {
        *u = g(*v) * v.signum() + TRUTH.sigma2 * v + noise.sample(&mut rng);
    }
    let e = fits(&log).1.unwrap_err().to_string();
    assert!(e.contains("pre-sliding"), "{e}");
}
