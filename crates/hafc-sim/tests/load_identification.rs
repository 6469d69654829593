//! The load dependence (31a): friction that rises with the torque the joint
//! transmits, identified from the testbed's sweeps against a load torque,
//! from generated points (sparse, noisy, with outliers, a rise of the wrong
//! sign) and from a points file's load column, always in the physical region.

use hafc_sim::runs::identify::*;
use hafc_sim::world::plant::FrictionElement;
use hafc_sim::Testbed;
use proptest::prelude::*;
use rand::SeedableRng;

/// (31a) at `p = [Fc, Fs, vs, sigma2]`, rise `mu` and load magnitude `w`.
fn map(p: [f64; 4], mu: f64, v: f64, w: f64) -> f64 {
    (p[0] + mu * w + (p[1] - p[0]) * (-(v / p[2]) * (v / p[2])).exp()) * v.signum() + p[3] * v
}

/// Speeds `per_direction` per direction from 0.3 to 60 rad/s, at each load
/// magnitude of `loads`: `(v, w)`.
fn points(per_direction: usize, loads: &[f64]) -> Vec<(f64, f64)> {
    let grid = velocity_grid(0.3, 60.0, per_direction);
    loads
        .iter()
        .flat_map(|&w| grid.iter().map(move |&v| (v, w)))
        .collect()
}

/// On a plant with one friction element, whose levels rise by
/// `mu = 0.3` per N m it carries, and ideal sensors, the sweeps against 0,
/// 10 and 20 N m recover `mu` and the map to 1e-5 relative (the joint
/// transmits exactly the load torque: no load-side friction adds to it).
#[test]
fn the_load_dependence_of_an_exact_plant_is_recovered() {
    let mut tb = Testbed::default();
    let none = FrictionElement::constant(0.0, 0.0, 1.0, 1.0, 0.0, 0.0);
    tb.friction.motor = FrictionElement {
        load_coefficient: 0.3,
        ..FrictionElement::constant(0.08, 0.12, 3.0, 2000.0, 0.05, 2e-4)
    };
    tb.friction.gear = none;
    tb.friction.load = none;
    tb.sensors.ideal = true;
    let spec = IdentifySpec {
        slowest: 0.5,
        fastest: 80.0,
        per_direction: 8,
        distance: 400.0,
        duration: 0.0,
        settle: 3.0,
        ..IdentifySpec::default()
    };
    let id = identify_testbed(&tb, spec, &spec.load_torques(), 1).unwrap();
    let f = &id.fit;
    println!("exact plant, loaded: {f:?}");
    let l = f.load.as_ref().expect("loads given");
    assert!(l.reason.is_none() && l.levels == 3);
    for (g, w) in [
        (f.fc, 0.08),
        (f.fs, 0.12),
        (f.vs, 3.0),
        (f.sigma2, 2e-4),
        (l.mu, 0.3),
    ] {
        assert!(((g - w) / w).abs() < 1e-5, "{g} vs {w}");
    }
    // each point's load opposes its motion
    assert!(id
        .velocity
        .iter()
        .zip(&id.load)
        .all(|(v, l)| *l == 0.0 || v.signum() == l.signum()));
}

/// The stress suite's load-dependent plant (the gear meshing's and the load
/// bearing's levels rise with the torque they carry; default sensors): the
/// identified `mu` covers the best (31a) for the plant within two standard
/// errors, and is the lumped coefficient over `1 - mu_l` (the load
/// bearing's own rise adds to the torque the joint transmits; the test
/// prints both). On the default plant the term is not kept.
#[test]
fn the_load_dependent_plant_is_identified_within_its_standard_errors() {
    let base = Testbed::default();
    let mut tb = base.clone();
    tb.friction.gear.load_coefficient = 0.387;
    tb.friction.load.load_coefficient = 0.106;
    let spec = IdentifySpec {
        per_direction: 10,
        ..IdentifySpec::default()
    };
    let loads = spec.load_torques();
    let id = identify_testbed(&tb, spec, &loads, 1).unwrap();
    let (f, b) = (&id.fit, &id.best);
    let (l, lb) = (f.load.as_ref().unwrap(), b.load.as_ref().unwrap());
    let se = l.std_err.expect("determined");
    let expected = tb.lumped_load_coefficient() / (1.0 - tb.friction.load.load_coefficient);
    println!(
        "mu {:.5} +- {se:.1e}, best (31a) {:.5}, lumped / (1 - mu_l) {expected:.5}; Fc {:.5} (best {:.5})",
        l.mu, lb.mu, f.fc, b.fc
    );
    assert!(l.reason.is_none());
    assert!((l.mu - lb.mu).abs() < 2.0 * se, "{} vs {}", l.mu, lb.mu);
    assert!(((lb.mu - expected) / expected).abs() < 1e-3);
    for i in 0..4 {
        let (g, w) = (
            [f.fc, f.fs, f.vs, f.sigma2][i],
            [b.fc, b.fs, b.vs, b.sigma2][i],
        );
        let z = (g - w) / f.std_err[i].expect("determined");
        assert!(z.abs() < 2.0, "parameter {i}: {z:.2} standard errors");
    }
    // the same sweeps on the default plant: no rise to keep
    let id0 = identify_testbed(&base, spec, &loads, 1).unwrap();
    let l0 = id0.fit.load.unwrap();
    println!("default plant: {l0:?}");
    assert_eq!(l0.mu, 0.0);
    assert!(l0.reason.is_some());
}

/// Sparse (5 speeds per direction at 3 loads), noisy (2 mN m) points with
/// two gross outliers: `mu` within three standard errors of the truth, the
/// outliers named, the map physical.
#[test]
fn sparse_noisy_points_with_outliers() {
    let p = [0.08, 0.12, 3.0, 2e-4];
    let mu = 0.4;
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let pts = points(5, &[0.0, 0.1, 0.2]);
    let (mut v, mut u, mut w) = (vec![], vec![], vec![]);
    for (i, &(x, l)) in pts.iter().enumerate() {
        let noise = 2e-3 * (rng.random::<f64>() - 0.5) * 12f64.sqrt();
        let gross = if i == 7 || i == 22 { 0.05 } else { 0.0 };
        v.push(x);
        u.push(map(p, mu, x, l) + noise + gross);
        w.push(l);
    }
    let f = fit_load_dependent(&v, &u, &w).unwrap();
    let l = f.load.as_ref().unwrap();
    println!(
        "sparse, noisy: mu {} +- {:?}, outliers {:?}",
        l.mu, l.std_err, f.outliers
    );
    assert!(l.reason.is_none());
    assert!((l.mu - mu).abs() < 3.0 * l.std_err.unwrap());
    assert!(f.outliers.contains(&7) && f.outliers.contains(&22));
    assert!(f.fc >= 0.0 && f.fs >= f.fc && f.vs > 0.0 && f.sigma2 >= 0.0 && l.mu >= 0.0);
}

/// Friction that falls with the load (a rise of the wrong sign, as a
/// mislabelled load column gives): `mu` is held at its bound 0, said so,
/// and the map is the fit without the term.
#[test]
fn a_falling_friction_holds_mu_at_its_bound() {
    let p = [0.08, 0.12, 3.0, 2e-4];
    let pts = points(8, &[0.0, 0.05, 0.1]);
    let v: Vec<f64> = pts.iter().map(|x| x.0).collect();
    let w: Vec<f64> = pts.iter().map(|x| x.1).collect();
    let u: Vec<f64> = pts.iter().map(|&(x, l)| map(p, -0.3, x, l)).collect();
    let f = fit_load_dependent(&v, &u, &w).unwrap();
    let l = f.load.as_ref().unwrap();
    assert_eq!(l.mu, 0.0);
    assert!(l.reason.as_deref().unwrap().contains("bound 0"), "{l:?}");
    assert_eq!(f, {
        let mut g = fit_static_map(&v, &u).unwrap();
        g.load = f.load.clone();
        g
    });
}

/// A rise too small for the noise is not kept, with the reason; loads that
/// cannot determine a rise are refused, naming the load.
#[test]
fn undetermined_rises_and_degenerate_loads() {
    let p = [0.08, 0.12, 3.0, 2e-4];
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let pts = points(8, &[0.0, 0.1]);
    let v: Vec<f64> = pts.iter().map(|x| x.0).collect();
    let w: Vec<f64> = pts.iter().map(|x| x.1).collect();
    let u: Vec<f64> = pts
        .iter()
        .map(|&(x, l)| map(p, 1e-4, x, l) + 5e-3 * (rng.random::<f64>() - 0.5))
        .collect();
    let l = fit_load_dependent(&v, &u, &w).unwrap().load.unwrap();
    assert_eq!(l.mu, 0.0);
    assert!(l.reason.is_some(), "{l:?}");
    let err = |w: &[f64]| fit_load_dependent(&v, &u, w).unwrap_err().to_string();
    assert!(err(&vec![0.1; v.len()]).contains("same load torque"));
    assert!(err(&w[..3]).contains("load"));
    let mut bad = w.clone();
    bad[4] = f64::NAN;
    let e = err(&bad);
    assert!(e.contains("load") && e.contains("point 4"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Whatever the points (levels, rise of either sign, noise), the fit is
    /// physical: `Fc >= 0`, `Fs >= Fc`, `vs > 0`, `sigma2 >= 0`, `mu >= 0`,
    /// or refused as a map that explains nothing; a Coulomb level well above
    /// the noise that does not fall with the load is always fitted.
    #[test]
    fn the_fit_is_always_physical(
        fc in 0.0f64..0.2,
        drop in 0.0f64..0.1,
        mu in -1.0f64..1.0,
        top in 0.01f64..1.0,
        noise in 0.0f64..0.02,
        levels in 2usize..4,
        seed in 0u64..1000,
    ) {
        let p = [fc, fc + drop, 2.0, 1e-4];
        let loads: Vec<f64> = (0..levels).map(|i| top * i as f64 / (levels - 1) as f64).collect();
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let pts = points(6, &loads);
        let v: Vec<f64> = pts.iter().map(|x| x.0).collect();
        let w: Vec<f64> = pts.iter().map(|x| x.1).collect();
        let u: Vec<f64> = pts
            .iter()
            .map(|&(x, l)| map(p, mu, x, l) + noise * (rng.random::<f64>() - 0.5))
            .collect();
        match fit_load_dependent(&v, &u, &w) {
            Ok(f) => {
                let l = f.load.as_ref().unwrap();
                prop_assert!(f.fc >= 0.0 && f.fs >= f.fc && f.vs > 0.0 && f.sigma2 >= 0.0);
                prop_assert!(l.mu >= 0.0 && l.fitted >= 0.0 && l.mu.is_finite());
            }
            Err(e) => {
                let e = e.to_string();
                prop_assert!(
                    e.contains("explains no more than a constant") || e.contains("on its bound"),
                    "{}", e
                );
                prop_assert!(fc < 0.05 || noise > 0.01 || mu < 0.0, "fc {} noise {}: {}", fc, noise, e);
            }
        }
    }
}

/// `hafc identify --data --load-dependence` on a points file with a load
/// column at the output (motor-side velocity and torque, the gear ratio
/// given): the friction is the torque less the referred load, `mu` is
/// recovered; a file without a load column is refused, naming the option.
#[test]
fn identify_command_fits_a_load_column() {
    let exe = env!("CARGO_BIN_EXE_hafc");
    let dir = tempfile::tempdir().unwrap();
    let (p, mu, n) = ([0.08, 0.12, 3.0, 2e-4], 0.45, 80.0);
    let mut csv = String::from("motor_velocity_rad_s,motor_torque_nm,load_torque_nm\n");
    for (v, t) in points(8, &[0.0, 10.0, 20.0]) {
        // the load opposes the motion; the drive's torque carries it
        let tau = t * v.signum();
        csv.push_str(&format!("{v},{},{tau}\n", map(p, mu, v, t / n) + tau / n));
    }
    let data = dir.path().join("loaded.csv");
    std::fs::write(&data, &csv).unwrap();
    let out = dir.path().join("out");
    let identify = |extra: &[&str]| {
        let mut args = vec![
            "identify",
            "--data",
            data.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--load-dependence",
        ];
        args.extend_from_slice(extra);
        std::process::Command::new(exe).args(args).output().unwrap()
    };
    let r = identify(&["--ratio", "80"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("identification.json")).unwrap()).unwrap();
    let got = report["fit"]["load"]["mu"].as_f64().unwrap();
    assert!((got - mu).abs() < 1e-6, "{got}");
    assert!((report["fit"]["fc"].as_f64().unwrap() - 0.08).abs() < 1e-7);
    // the joint-side load needs the ratio to reach the motor-side torque
    let r = identify(&[]);
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && msg.contains("--ratio"), "{msg}");
    // no load column
    std::fs::write(&data, "velocity,torque\n1,0.1\n").unwrap();
    let r = identify(&["--ratio", "80"]);
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && msg.contains("--load-dependence") && msg.contains("load column"),
        "{msg}"
    );
}

/// A joint-side log of a joint moving through gravity (`m g l = 20 N m`) at
/// constant speeds, whose friction rises by `mu = 0.05` per N m of the
/// gravity torque it carries: each constant-speed window's load is the mean
/// magnitude of the gravity torque it removed, and the fit of the windows
/// recovers `mu` within two standard errors and 3 % (the test prints it;
/// the windows' speeds, 0.1 to 1.2 rad/s, leave the 0.05 rad/s Stribeck
/// drop unmeasured, and the Coulomb + viscous model takes its tail).
#[test]
fn a_gravity_log_carries_its_load() {
    use hafc_sim::runs::identify::log::{points_from_arrays, LogSpec};
    let (p, mu, mgl) = ([6.0, 9.0, 0.05, 1.0], 0.05, 20.0);
    let dt = 1e-3;
    let (mut time, mut position, mut torque) = (vec![], vec![], vec![]);
    let mut theta = 0.3f64;
    let mut t = 0.0;
    for (k, speed) in [0.1, 0.2, 0.4, 0.8, 0.15, 0.3, 0.6, 1.2].iter().enumerate() {
        for dir in [1.0, -1.0] {
            let v = speed * dir * if k % 2 == 0 { 1.0 } else { -1.0 };
            for _ in 0..(2.5 / dt) as usize {
                let gravity = mgl * theta.sin();
                time.push(t);
                position.push(theta);
                torque.push(map(p, mu, v, gravity.abs()) + gravity);
                theta += v * dt;
                t += dt;
            }
        }
    }
    let spec = LogSpec {
        gravity: mgl,
        side: Some(Side::Joint),
        ..LogSpec::default()
    };
    let (w, _) = points_from_arrays(&time, &position, &torque, &spec).unwrap();
    let v: Vec<f64> = w.iter().map(|x| x.velocity).collect();
    let u: Vec<f64> = w.iter().map(|x| x.torque).collect();
    let load: Vec<f64> = w.iter().map(|x| x.load).collect();
    let f = fit_load_dependent(&v, &u, &load).unwrap();
    let l = f.load.as_ref().unwrap();
    println!(
        "{} windows, mu {} +- {:?}, Fc {}",
        w.len(),
        l.mu,
        l.std_err,
        f.fc
    );
    assert!(w.len() >= 12);
    assert!((l.mu - mu).abs() < 2.0 * l.std_err.unwrap(), "{l:?}");
    assert!(((l.mu - mu) / mu).abs() < 0.03, "{l:?}");
    assert!(((f.fc - p[0]) / p[0]).abs() < 0.01, "{}", f.fc);
}
