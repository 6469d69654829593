//! Identification on data that is not the testbed's dense, clean, symmetric
//! sweep: generated from physical maps and made sparse, noisy, one-sided,
//! with outliers, duplicated speeds or no slow points; time-series logs with
//! quantised positions, gravity, inertia and gaps; the observers replayed
//! offline on a log of the testbed's closed loop. Every outcome is a
//! physical map with its uncertainty or a refusal that says why.

use hafc_sim::runs::identify::log::{points_from_log, read_log, Log, LogSpec};
use hafc_sim::runs::identify::*;
use hafc_sim::Testbed;
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// (31) at `p = [Fc, Fs, vs, sigma2]`.
fn map(p: [f64; 4], v: f64) -> f64 {
    (p[0] + (p[1] - p[0]) * (-(v / p[2]) * (v / p[2])).exp()) * v.signum() + p[3] * v
}

fn physical(f: &StaticFit) -> bool {
    f.fc >= 0.0
        && f.fs >= f.fc
        && f.vs > 0.0
        && f.sigma2 >= 0.0
        && [f.fc, f.fs, f.vs, f.sigma2].iter().all(|x| x.is_finite())
}

/// Both directions at each speed, each point kept with probability `keep`.
fn points(
    speeds: &[f64],
    keep: f64,
    p: [f64; 4],
    noise: f64,
    rng: &mut StdRng,
) -> (Vec<f64>, Vec<f64>) {
    let n = Normal::new(0.0, noise).unwrap();
    let (mut v, mut u) = (Vec::new(), Vec::new());
    for &s in speeds {
        for x in [s, -s] {
            if rng.random::<f64>() < keep {
                v.push(x);
                u.push(map(p, x) + n.sample(rng));
            }
        }
    }
    (v, u)
}

fn geom(lo: f64, hi: f64, k: usize) -> Vec<f64> {
    (0..k)
        .map(|i| lo * (hi / lo).powf(i as f64 / (k - 1) as f64))
        .collect()
}

/// The sparse sets of a small geared actuator: 9 speeds from 0.11 to 3.8
/// rad/s, about a quarter of the points dropped, noise 7e-3 N m on friction
/// levels of 1e-2 N m, seeds 0-29. Each fit is physical, or a refusal.
/// A fitted map is closer to the true map at the set's speeds than the
/// noise (RMS over both directions' nine speeds), and most sets are fitted:
/// a fitter that refuses what it can fit, or fits what it cannot, fails.
#[test]
fn sparse_noisy_sets_give_physical_maps_or_refusals() {
    let p = [0.010, 0.016, 0.4, 0.003];
    let noise = 7e-3;
    let speeds = geom(0.11, 3.8, 9);
    let (mut fitted, mut simple, mut refused) = (0, 0, 0);
    let mut worst = 0.0f64;
    for seed in 0..30 {
        let mut rng = StdRng::seed_from_u64(seed);
        let (v, u) = points(&speeds, 0.75, p, noise, &mut rng);
        match fit_static_map(&v, &u) {
            Ok(f) => {
                assert!(physical(&f), "seed {seed}: {f:?}");
                let q = [f.fc, f.fs, f.vs, f.sigma2];
                let all: Vec<f64> = speeds.iter().flat_map(|&x| [x, -x]).collect();
                let err = (all
                    .iter()
                    .map(|&x| (map(q, x) - map(p, x)).powi(2))
                    .sum::<f64>()
                    / all.len() as f64)
                    .sqrt();
                worst = worst.max(err);
                assert!(
                    err < noise,
                    "seed {seed}: RMS {err:.2e} from the true map: {f:?}"
                );
                fitted += 1;
                if f.model == Model::CoulombViscous {
                    simple += 1;
                    assert!(f.reason.is_some() && f.std_err[1].is_none());
                }
            }
            Err(e) => {
                refused += 1;
                assert!(e.to_string().contains("identification data"), "{e}");
            }
        }
    }
    println!(
        "30 sparse sets: {fitted} fitted ({simple} Coulomb + viscous), {refused} refused; \
         worst fitted map {worst:.2e} N m RMS from the true one (noise {noise:.0e})"
    );
    assert!(fitted >= 20, "{fitted} of 30 fitted");
}

/// The cases of the issue, one by one.
#[test]
fn degenerate_cases() {
    let p = [0.08, 0.12, 3.0, 2e-4];
    let mut rng = StdRng::seed_from_u64(7);
    // friction a few percent of the load torque: pendulum data with the
    // gravity badly removed leaves a large, unmodelled negative level; the
    // best physical map is every parameter on its bound, which is refused
    let v: Vec<f64> = geom(0.11, 3.8, 20)
        .into_iter()
        .flat_map(|x| [x, -x])
        .collect();
    let u: Vec<f64> = v.iter().map(|&x| -0.08 * x.signum() + 0.035 * x).collect();
    let e = fit_static_map(&v, &u).unwrap_err().to_string();
    assert!(
        e.contains("every parameter of the map is on its bound"),
        "{e}"
    );
    // a smaller negative level: Fc on its bound, the viscous term explains
    let u: Vec<f64> = v.iter().map(|&x| -0.004 * x.signum() + 0.035 * x).collect();
    let f = fit_static_map(&v, &u).unwrap();
    assert!(
        physical(&f) && f.fc == 0.0 && f.active_bounds.contains(&"Fc >= 0".into()),
        "{f:?}"
    );
    // one direction poorly covered: 12 positive points, 2 negative ones
    let (mut v, mut u) = points(&geom(0.2, 80.0, 12), 1.0, p, 1e-3, &mut rng);
    let keep: Vec<bool> = v
        .iter()
        .enumerate()
        .map(|(i, x)| *x > 0.0 || i == 1 || i == 23)
        .collect();
    let mut k = keep.iter();
    v.retain(|_| *k.next().unwrap());
    let mut k = keep.iter();
    u.retain(|_| *k.next().unwrap());
    let f = fit_static_map(&v, &u).unwrap();
    assert!(physical(&f));
    let a = fit_asymmetric(&v, &u).unwrap();
    assert!(a.positive.as_ref().is_ok_and(physical));
    let e = a.negative.unwrap_err();
    assert!(e.contains("negative direction: too few points: 2"), "{e}");
    // outliers: two points off by 20 times the noise are named, the map
    // stays physical and its uncertainty grows
    let (v, mut u) = points(&geom(0.2, 80.0, 14), 1.0, p, 1e-3, &mut rng);
    let clean = fit_static_map(&v, &u).unwrap();
    u[5] += 0.02;
    u[17] -= 0.02;
    let f = fit_static_map(&v, &u).unwrap();
    assert!(
        physical(&f) && f.outliers == vec![5, 17],
        "{:?}",
        f.outliers
    );
    assert!(f.std_err[0].unwrap() > 2.0 * clean.std_err[0].unwrap());
    // duplicated speeds: three speeds, each recorded five times
    let (mut v, mut u) = (Vec::new(), Vec::new());
    for _ in 0..5 {
        let (a, b) = points(&[0.5, 5.0, 50.0], 1.0, p, 1e-3, &mut rng);
        v.extend(a);
        u.extend(b);
    }
    let f = fit_static_map(&v, &u).unwrap();
    assert!(physical(&f) && f.model == Model::CoulombViscous);
    assert!(
        f.reason.as_deref().unwrap().contains("3 distinct speeds"),
        "{:?}",
        f.reason
    );
    // no slow points (all above 20 vs): Coulomb + viscous, never a drop
    // extrapolated below the data
    let (v, u) = points(&geom(60.0, 300.0, 10), 1.0, p, 1e-3, &mut rng);
    let f = fit_static_map(&v, &u).unwrap();
    assert!(physical(&f) && f.model == Model::CoulombViscous, "{f:?}");
    assert!((f.fc - 0.08).abs() < 5.0 * f.std_err[0].unwrap());
    // a local minimum: a start from the slow points' level misses the drop
    // that the global stage finds (two Stribeck scales, the slow one strong)
    let v: Vec<f64> = geom(0.05, 40.0, 18)
        .into_iter()
        .flat_map(|x| [x, -x])
        .collect();
    let u: Vec<f64> = v
        .iter()
        .map(|&x| map([0.02, 0.05, 0.15, 1e-3], x) + map([0.0, 0.01, 5.0, 0.0], x))
        .collect();
    let f = fit_static_map(&v, &u).unwrap();
    assert!(physical(&f) && f.model == Model::Stribeck, "{f:?}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    /// Data generated from a known physical map plus noise, dense enough to
    /// determine it, are fitted within their standard errors: each
    /// parameter within 4 of them (a generous bound for 48 cases of four
    /// parameters each, at nominal coverage 2 per 10^4 per parameter).
    #[test]
    fn known_maps_are_recovered_within_their_standard_errors(
        fc in 0.01f64..0.2, drop in 0.3f64..1.0, vs in 0.5f64..5.0,
        sigma2 in 1e-4f64..3e-3, seed in 0u64..1000,
    ) {
        let p = [fc, fc * (1.0 + drop), vs, sigma2];
        let mut rng = StdRng::seed_from_u64(seed);
        let (v, u) = points(&geom(vs / 20.0, vs * 30.0, 20), 1.0, p, 0.01 * fc, &mut rng);
        let f = fit_static_map(&v, &u).unwrap();
        prop_assert!(physical(&f));
        prop_assert_eq!(f.model, Model::Stribeck);
        for (i, (g, w)) in [(f.fc, p[0]), (f.fs, p[1]), (f.vs, p[2]), (f.sigma2, p[3])].into_iter().enumerate() {
            let se = f.std_err[i].unwrap();
            prop_assert!((g - w).abs() < 4.0 * se, "parameter {}: {} vs {} (se {})", i, g, w, se);
        }
    }
}

/// A log of constant-speed moves at many speeds, as a drive records it: a
/// quantised encoder, a pendulum's gravity torque, the inertia torque of
/// each acceleration, torque noise, and a gap.
fn pendulum_log(p: [f64; 4], gap: bool) -> (Log, LogSpec) {
    let dt = 1e-3;
    let (mgl, j, count) = (0.5, 2e-3, std::f64::consts::TAU / 4096.0);
    let mut rng = StdRng::seed_from_u64(3);
    let n = Normal::new(0.0, 2e-3).unwrap();
    let mut log = Log {
        side: Some(Side::Joint),
        ..Log::default()
    };
    let (mut t, mut x, mut v) = (0.0f64, 0.0f64, 0.0f64);
    for (k, target) in geom(0.1, 4.0, 8)
        .into_iter()
        .flat_map(|s| [s, -s])
        .enumerate()
    {
        // accelerate at 20 rad/s^2 to the speed, hold it over 1 s
        let hold = 1.0;
        let ramp = ((target - v).abs() / 20.0 / dt).ceil() as usize;
        let a = (target - v) / (ramp as f64 * dt);
        for i in 0..ramp + (hold / dt) as usize {
            let acc = if i < ramp { a } else { 0.0 };
            let tau = map(p, v) + mgl * x.sin() + j * acc + n.sample(&mut rng);
            if !(gap && k == 5 && i > ramp + 300 && i < ramp + 500) {
                log.time.push(t);
                log.position.push((x / count).floor() * count);
                log.torque.push(tau);
            }
            v += acc * dt;
            x += v * dt;
            t += dt;
        }
    }
    let spec = LogSpec {
        gravity: mgl,
        inertia: j,
        ..LogSpec::default()
    };
    (log, spec)
}

#[test]
fn log_windows_recover_the_map_through_gravity_inertia_and_a_gap() {
    let p = [0.05, 0.08, 0.5, 0.01];
    let (log, spec) = pendulum_log(p, true);
    // the default cuts each hold into windows of at most 0.2 rad
    let (w, _) = points_from_log(&log, &spec).unwrap();
    assert!(w.len() > 17, "{} windows", w.len());
    for x in &w {
        let span = x.velocity.abs() * (x.t[1] - x.t[0]);
        assert!(
            span <= hafc_sim::runs::identify::log::MAX_ANGLE + 1e-2,
            "{x:?}"
        );
    }
    let spec = LogSpec {
        max_angle: f64::INFINITY,
        ..spec
    };
    let (w, m) = points_from_log(&log, &spec).unwrap();
    assert_eq!(
        m.segment.last().copied(),
        Some(1),
        "the gap cuts the log in two"
    );
    // without a limit on the angle, one window per hold; the one cut by the
    // gap gives two, or one where a part is shorter than min_duration
    assert!(w.len() >= 16 && w.len() <= 17, "{} windows", w.len());
    for x in &w {
        let want = map(p, x.velocity);
        assert!(
            (x.torque - want).abs() < 2e-3,
            "at {} rad/s: {} vs {want}",
            x.velocity,
            x.torque
        );
    }
    let (v, u): (Vec<f64>, Vec<f64>) = w.iter().map(|x| (x.velocity, x.torque)).unzip();
    let f = fit_static_map(&v, &u).unwrap();
    assert!(physical(&f) && f.model == Model::Stribeck);
    for (i, (g, want)) in [(f.fc, p[0]), (f.fs, p[1]), (f.vs, p[2]), (f.sigma2, p[3])]
        .into_iter()
        .enumerate()
    {
        assert!(
            (g - want).abs() < 0.1 * want,
            "parameter {i}: {g} vs {want}"
        );
    }
    // without the gravity model the levels are wrong: it was needed
    let (w0, _) = points_from_log(
        &log,
        &LogSpec {
            gravity: 0.0,
            ..spec
        },
    )
    .unwrap();
    let worst = w0
        .iter()
        .map(|x| (x.torque - map(p, x.velocity)).abs())
        .fold(0.0, f64::max);
    assert!(worst > 0.1, "{worst}");
    // gravity on a log of unknown side is refused, naming what is missing
    let e = points_from_log(&Log { side: None, ..log }, &spec)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("side:"), "{e}");
}

#[test]
fn log_csv_and_refusals() {
    let (log, _) = pendulum_log([0.05, 0.08, 0.5, 0.01], false);
    let mut csv = String::from("time_s,joint_position_rad,torque_nm\n");
    for i in 0..log.time.len() {
        csv.push_str(&format!(
            "{},{},{}\n",
            log.time[i], log.position[i], log.torque[i]
        ));
    }
    let spec = LogSpec::default();
    let l = read_log(&csv, "log.csv", &spec).unwrap();
    assert_eq!((l.time.len(), l.side), (log.time.len(), Some(Side::Joint)));
    let e = read_points(&csv, "log.csv").unwrap_err().to_string();
    assert!(e.contains("a time series") && e.contains("--log"), "{e}");
}

/// The observers replayed on a log of the testbed's own closed loop (FF-A
/// running, motor encoder and torque command recorded): both adaptive
/// observers and the static map predict the friction torque far better
/// than no model, and Khat settles.
#[test]
fn replay_on_a_testbed_log() {
    let tb = Testbed::default();
    let mut log = Log {
        side: Some(Side::Motor),
        ..Log::default()
    };
    let mut truth = Vec::new();
    let map = identify_map(&tb).unwrap();
    hafc_sim::runs::experiment::run_scheme(
        &tb,
        &map,
        hafc_core::Scheme::FfA,
        hafc_sim::runs::experiment::RunOptions {
            executions: 4,
            seed: 1,
        },
        &mut |s| {
            log.time.push(s.t);
            log.position.push(s.sensors.encoder_m);
            log.torque.push(s.plant.u_applied);
            truth.push(s.plant.friction_total);
            Ok(())
        },
        &|| {},
    )
    .unwrap();
    let r =
        hafc_sim::runs::replay::replay_log(&tb, log, LogSpec::default(), None, Some(map), false)
            .unwrap();
    print!("{}", r.replay.table());
    let o = &r.replay.observers;
    let none = o[0].rms;
    // the log's friction (torque less J a) against the plant's own
    let rms_truth = (r
        .motion
        .friction
        .iter()
        .zip(&truth)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        / truth.len() as f64)
        .sqrt();
    println!("log friction vs plant friction: RMS {rms_truth:.3e} N m (no model {none:.3e})");
    // the log's friction is the plant's, up to what differencing quantised
    // positions into the acceleration costs: well below the friction itself
    assert!(rms_truth < 0.2 * none, "{rms_truth} against {none}");
    for x in &o[1..] {
        assert!(x.rms < 0.5 * none, "{}: {} vs {none}", x.scheme, x.rms);
    }
    let ffa = &o[1];
    assert!(ffa.k_hat_settled.unwrap() < r.motion.time.last().unwrap() - r.motion.time[0]);
    // Fhat and Khat stay finite
    assert!(o.iter().all(|x| x.f_hat.iter().all(|f| f.is_finite())));
}

#[test]
fn commands_identify_log_replay_and_firmware_config() {
    let exe = env!("CARGO_BIN_EXE_hafc");
    let dir = tempfile::tempdir().unwrap();
    let p = [0.05, 0.08, 0.5, 0.01];
    let (log, spec) = pendulum_log(p, false);
    let mut csv = String::from("time,joint_position,torque\n");
    for i in 0..log.time.len() {
        csv.push_str(&format!(
            "{},{},{}\n",
            log.time[i], log.position[i], log.torque[i]
        ));
    }
    let path = dir.path().join("pendulum.csv");
    std::fs::write(&path, &csv).unwrap();
    let out = dir.path().join("out");
    let run = |args: &[&str]| std::process::Command::new(exe).args(args).output().unwrap();
    let r = run(&[
        "identify",
        "--log",
        path.to_str().unwrap(),
        "--gravity",
        &spec.gravity.to_string(),
        "--inertia",
        &spec.inertia.to_string(),
        "--ratio",
        "80",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("identification.json")).unwrap()).unwrap();
    assert_eq!(report["side"], "joint");
    assert!((report["fit"]["fc"].as_f64().unwrap() - p[0]).abs() < 0.1 * p[0]);
    assert!(
        std::fs::read_to_string(out.join("points.csv"))
            .unwrap()
            .lines()
            .count()
            > 16
    );
    // firmware-config converts the joint-side map through the ratio: the
    // motor side's Fc = Fc_j / N, Fs = Fs_j / N, vs = N vs_j and
    // sigma2 = sigma2_j / N^2, in the written configuration's LuGre model,
    // the FF-C level and FF-S's viscous term
    let r = run(&[
        "firmware-config",
        "--identified",
        out.join("identification.json").to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let text = String::from_utf8(r.stdout).unwrap();
    let written = |after: &str, key: &str| -> f64 {
        let at = text
            .find(after)
            .unwrap_or_else(|| panic!("no {after} in {text}"));
        let rest = &text[at..];
        let start = rest.find(&format!("{key}: ")).unwrap() + key.len() + 2;
        let end = start + rest[start..].find("_f64").unwrap();
        rest[start..end].parse().unwrap()
    };
    let fit = |key: &str| report["fit"][key].as_f64().unwrap();
    let n = 80.0;
    for (after, key, want) in [
        ("lugre: hafc_core::lugre::LuGreConfig", "fc", fit("fc") / n),
        ("lugre: hafc_core::lugre::LuGreConfig", "fs", fit("fs") / n),
        ("lugre: hafc_core::lugre::LuGreConfig", "vs", fit("vs") * n),
        ("compensator:", "coulomb_fc", fit("fc") / n),
        ("compensator:", "static_sigma2", fit("sigma2") / (n * n)),
    ] {
        let got = written(after, key);
        assert!(
            (got - want).abs() <= 1e-12 * want.abs(),
            "{key}: written {got}, the joint-side map gives {want}"
        );
    }
    // a map of unknown side, and one outside the physical region, refused
    let mut unknown = report.clone();
    unknown["side"] = serde_json::Value::Null;
    let f = dir.path().join("unknown.json");
    std::fs::write(&f, unknown.to_string()).unwrap();
    let r = run(&["firmware-config", "--identified", f.to_str().unwrap()]);
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && msg.contains("side: not recorded"),
        "{msg}"
    );
    let mut edited = report.clone();
    edited["fit"]["fs"] = serde_json::json!(0.01);
    std::fs::write(&f, edited.to_string()).unwrap();
    let r = run(&["firmware-config", "--identified", f.to_str().unwrap()]);
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && msg.contains("fit.fs: must be at least fc"),
        "{msg}"
    );
    // replay on the same log (joint side, the default testbed's ratio 80)
    let rout = dir.path().join("replay");
    let r = run(&[
        "replay",
        "--log",
        path.to_str().unwrap(),
        "--gravity",
        "0.5",
        "--inertia",
        "2e-3",
        "--out",
        rout.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let rep: serde_json::Value =
        serde_json::from_slice(&std::fs::read(rout.join("replay.json")).unwrap()).unwrap();
    assert_eq!(rep["observers"].as_array().unwrap().len(), 4);
    assert!(rout.join("replay.svg").exists() && rout.join("replay_bands.svg").exists());
    // a JSON log passed where points are expected is pointed to --log
    std::fs::write(&f, "{\"entries\": []}").unwrap();
    let r = run(&[
        "identify",
        "--data",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && msg.contains("unknown.json") && msg.contains("--log"),
        "{msg}"
    );
    // --asymmetric with one direction missing: the other is written, exit 1
    let mut pts = String::from("velocity,torque\n");
    for s in geom(0.1, 4.0, 10) {
        pts.push_str(&format!("{s},{}\n", map(p, s)));
    }
    pts.push_str(&format!("-1,{}\n-2,{}\n", map(p, -1.0), map(p, -2.0)));
    std::fs::write(&f, pts).unwrap();
    let aout = dir.path().join("asym");
    let r = run(&[
        "identify",
        "--data",
        f.to_str().unwrap(),
        "--asymmetric",
        "--out",
        aout.to_str().unwrap(),
    ]);
    let msg = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{msg}");
    assert!(
        msg.contains("negative direction: too few points") && msg.contains("unknown.json"),
        "{msg}"
    );
    let rep: serde_json::Value =
        serde_json::from_slice(&std::fs::read(aout.join("identification.json")).unwrap()).unwrap();
    assert!(rep["positive"]["fc"].is_number() && rep["negative"]["error"].is_string());
}

/// Points files: units, sides and line numbers.
mod data_units {
    use hafc_sim::runs::identify::{read_points, Side};

    #[test]
    fn units_sides_and_line_numbers() {
        let p = read_points(
            "# a sweep\nvelocity (deg/s), torque [mN m]\n180, 100\n\n-180,-100\n",
            "f.csv",
        )
        .unwrap();
        assert!((p.velocity[0] - std::f64::consts::PI).abs() < 1e-12);
        assert!((p.torque[1] + 0.1).abs() < 1e-15);
        assert_eq!((p.line.clone(), p.side), (vec![3, 5], None));
        let p = read_points("motor_velocity_rad_s,torque_nm\n1,0.1\n", "f").unwrap();
        assert_eq!(p.side, Some(Side::Motor));
        // no header: rad/s and N m
        let p = read_points("1.0, 0.1\n-1.0,-0.1\n", "f").unwrap();
        assert_eq!(
            (p.velocity, p.units.as_str()),
            (vec![1.0, -1.0], "rad/s, N m")
        );
    }

    #[test]
    fn refusals_name_the_line_and_the_reason() {
        let e = |t: &str| read_points(t, "f.csv").unwrap_err().to_string();
        assert!(e("v,u\n1,2\n3,4\n5,6\n7,8\n9,10\nnan,1\n")
            .contains("f.csv line 7: the velocity is not finite"));
        assert!(e("v,u\n1,2\n2\n").contains("f.csv line 3: 1 columns, expected 2"));
        assert!(e("v,u\n1,x\n").contains("line 2: the torque \"x\" is not a number"));
        assert!(e("{\"entries\": []}").contains("a JSON file") && e("{}").contains("--log"));
        assert!(e("time,position,torque\n0,0,0\n").contains("a time series"));
        assert!(e("position,current\n0,0\n").contains("without a velocity and a torque column"));
        assert!(e("motor_velocity,joint_torque\n1,1\n")
            .contains("motor side but the torque on the joint"));
    }
}

/// Time-series logs: columns, units, refusals and differentiation.
mod log_units {
    use hafc_sim::runs::identify::log::*;
    use hafc_sim::runs::identify::Side;

    /// A quadratic position is differentiated exactly (the local quadratic
    /// fit), also on jittered time stamps.
    #[test]
    fn a_parabola_is_differentiated_exactly() {
        let t: Vec<f64> = (0..201)
            .map(|i| i as f64 * 1e-3 + 1e-5 * ((i * 7) % 3) as f64)
            .collect();
        let x: Vec<f64> = t.iter().map(|t| 1.0 + 2.0 * t + 1.5 * t * t).collect();
        let log = Log {
            time: t.clone(),
            position: x,
            torque: vec![0.0; t.len()],
            side: Some(Side::Motor),
            ..Log::default()
        };
        let m = motion(&log, &LogSpec::default()).unwrap();
        for i in [20, 100, 180] {
            let (v, a) = (m.velocity[i], m.acceleration[i]);
            assert!(
                (v - (2.0 + 3.0 * t[i])).abs() < 1e-9 && (a - 3.0).abs() < 1e-6,
                "sample {i}: {v} {a}"
            );
        }
    }

    #[test]
    fn log_columns_units_and_refusals() {
        let spec = LogSpec {
            counts_per_rev: Some(4096.0),
            torque_constant: Some(2.0),
            ..LogSpec::default()
        };
        let l = read_log(
            "time_ms,motor_position_counts,current_ma\n0,0,100\n10,1024,200\n",
            "f.csv",
            &spec,
        )
        .unwrap();
        assert_eq!(l.time, vec![0.0, 0.01]);
        assert!((l.position[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((l.torque[1] - 0.4).abs() < 1e-12 && l.side == Some(Side::Motor));
        let e = |t: &str, s: &LogSpec| read_log(t, "f.csv", s).unwrap_err().to_string();
        let plain = LogSpec::default();
        assert!(e("t,position,current\n0,0,1\n", &plain).contains("torque constant"));
        assert!(e("t,position_counts,torque\n0,0,1\n", &plain).contains("counts_per_rev"));
        assert!(e("t,torque\n0,1\n", &plain).contains("no position column"));
        // a repeated or restarting time is read as it is: motion() drops
        // the repeat and starts a segment at the restart
        let l = read_log("t,position,torque\n0,0,1\n0,1,1\n", "f.csv", &plain).unwrap();
        assert_eq!(l.time, vec![0.0, 0.0]);
        assert!(e("t,position,torque\n0,0,1\n1,nan,1\n", &plain)
            .contains("line 3: the position is not finite"));
        assert!(e("{\"entries\": []}", &plain).contains("JSON"));
    }
}
