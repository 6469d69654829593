//! Friction identification: exact recovery on noise-free data from (31),
//! the default testbed with its sensor noise, and refusals of data that
//! cannot identify the model.

use hafc_sim::runs::identify::*;
use hafc_sim::world::plant::FrictionElement;
use hafc_sim::Testbed;

fn map(p: [f64; 4], v: f64) -> f64 {
    (p[0] + (p[1] - p[0]) * (-(v / p[2]) * (v / p[2])).exp()) * v.signum() + p[3] * v
}

fn grid() -> Vec<f64> {
    velocity_grid(0.2, 80.0, 16)
}

#[test]
fn noise_free_map_recovered_to_1e_6() {
    let p = [0.08, 0.12, 3.0, 2e-4];
    let v = grid();
    let u: Vec<f64> = v.iter().map(|&x| map(p, x)).collect();
    let f = fit_static_map(&v, &u).unwrap();
    let got = [f.fc, f.fs, f.vs, f.sigma2];
    for (g, w) in got.iter().zip(p) {
        assert!(((g - w) / w).abs() < 1e-6, "{got:?} vs {p:?}");
    }
    assert!(f.r2 > 1.0 - 1e-12);
    // asymmetric: the negative side 1.3 times stronger
    let u: Vec<f64> = v
        .iter()
        .map(|&x| if x < 0.0 { 1.3 * map(p, x) } else { map(p, x) })
        .collect();
    let a = fit_asymmetric(&v, &u).unwrap();
    let (pos, neg) = (a.positive.unwrap(), a.negative.unwrap());
    assert!(((pos.fc - 0.08) / 0.08).abs() < 1e-6 && ((neg.fc - 0.104) / 0.104).abs() < 1e-6);
    assert!(((neg.sigma2 - 2.6e-4) / 2.6e-4).abs() < 1e-6);
}

/// A plant whose friction is exactly (31) (one LuGre element, the others
/// absent) with ideal sensors: the closed-loop sweep recovers the map to
/// 1e-6 relative once the joint's resonance has settled before the torque is
/// averaged (`settle` = 3 s, ten decay times of the 11 Hz mode; the test
/// prints the fit). Without settling (the default sweep) the mode rings
/// through the window of the fastest points and limits sigma2's accuracy.
#[test]
fn sweep_on_an_exact_plant() {
    let mut tb = Testbed::default();
    let none = FrictionElement::constant(0.0, 0.0, 1.0, 1.0, 0.0, 0.0);
    tb.friction.motor = FrictionElement::constant(0.08, 0.12, 3.0, 2000.0, 0.05, 2e-4);
    tb.friction.gear = none;
    tb.friction.load = none;
    tb.sensors.ideal = true;
    let spec = IdentifySpec {
        slowest: 0.5,
        fastest: 80.0,
        per_direction: 12,
        distance: 400.0,
        // every point the whole distance: ten decay times of settling and
        // a long window, for the 1e-6 this test asserts
        duration: hafc_sim::world::testbed::WHOLE_DISTANCE,
        settle: 3.0,
        ..IdentifySpec::default()
    };
    let id = identify_testbed(&tb, spec, &[0.0], 1).unwrap();
    let f = id.fit;
    println!("exact plant: {f:?}");
    assert_eq!((f.model, f.stage.as_str()), (Model::Stribeck, "local"));
    for (g, w) in [(f.fc, 0.08), (f.fs, 0.12), (f.vs, 3.0), (f.sigma2, 2e-4)] {
        assert!(((g - w) / w).abs() < 1e-6, "{g} vs {w}");
    }
    // on such a plant the best (31) is the plant's own map
    let b = id.best;
    for (g, w) in [(b.fc, 0.08), (b.fs, 0.12), (b.vs, 3.0), (b.sigma2, 2e-4)] {
        assert!(((g - w) / w).abs() < 1e-9, "{g} vs {w}");
    }
}

/// The default testbed with its sensor noise and three frictions: the fit
/// recovers the lumped static map, and its standard errors cover the best
/// (31) for the plant. Fc and Fs are the lumped levels exactly
/// in the limits of high and low speed, so they come within 2 % and 5 %;
/// sigma2 within 15 % (the load bearing's Stribeck tail at motor speeds of a
/// few rad/s leaks into the viscous slope). The lumped Stribeck curve is a
/// sum of three Gaussians (motor-referred vs of 10, 4 and 4 rad/s), not one,
/// so vs is an approximation: within 40 % of the drop-weighted mean.
#[test]
fn default_testbed_identification() {
    let tb = Testbed::default();
    let truth = tb.lumped_static_map();
    let id = identify_testbed(&tb, IdentifySpec::default(), &[0.0], 1).unwrap();
    let f = id.fit;
    println!(
        "identified {f:?}\ntrue lumped {truth:?}\npresliding {:?}",
        id.presliding
    );
    assert!(((f.fc - truth.fc) / truth.fc).abs() < 0.02);
    assert!(((f.fs - truth.fs) / truth.fs).abs() < 0.05);
    assert!(((f.sigma2 - truth.sigma2) / truth.sigma2).abs() < 0.15);
    assert!(((f.vs - truth.vs) / truth.vs).abs() < 0.40);
    assert!(f.r2 > 0.99);
    // The standard errors cover the best (31) for this plant (the fit to its
    // exact steady-state friction at the same speeds), well within two
    // standard errors (printed), because the errors are computed from
    // residuals that the three-curve friction's misfit to (31) dominates,
    // not the measurement noise, so they are conservative.
    let b = id.best;
    for (i, (g, w)) in [
        (f.fc, b.fc),
        (f.fs, b.fs),
        (f.vs, b.vs),
        (f.sigma2, b.sigma2),
    ]
    .into_iter()
    .enumerate()
    {
        let z = (g - w) / f.std_err[i].expect("determined");
        println!("parameter {i}: {z:.2} standard errors from the best (31)");
        assert!(z.abs() < 2.0, "parameter {i}: {z:.2} standard errors");
    }
    // the coarse motor encoder cannot resolve the pre-sliding displacement
    assert!(id.presliding.sigma0.is_none());
    assert!(id.presliding.sigma0_lower_bound > 10.0);
    assert!(id.presliding.sigma0_lower_bound < tb.friction.motor.sigma0 + tb.friction.gear.sigma0);
}

/// The default (short) protocol moves each point for `identify.duration =
/// 4` s at its speed instead of the whole 100 rad: on the default testbed
/// it simulates at least 10 times less motion and every parameter lies
/// within half a standard error of the whole-distance protocol's (the test
/// prints both).
#[test]
fn the_short_protocol_agrees_with_the_whole_distance() {
    let tb = Testbed::default();
    assert_eq!(
        IdentifySpec::default().duration,
        hafc_sim::world::testbed::SHORT_DURATION
    );
    let whole = IdentifySpec {
        duration: hafc_sim::world::testbed::WHOLE_DISTANCE,
        ..IdentifySpec::default()
    };
    let short = identify_testbed(&tb, IdentifySpec::default(), &[0.0], 1).unwrap();
    let long = identify_testbed(&tb, whole, &[0.0], 1).unwrap();
    println!(
        "motion simulated: {:.0} s against {:.0} s",
        short.sweep_seconds, long.sweep_seconds
    );
    assert!(short.sweep_seconds * 10.0 < long.sweep_seconds);
    let (a, b) = (&short.fit, &long.fit);
    for (i, (x, y)) in [
        (a.fc, b.fc),
        (a.fs, b.fs),
        (a.vs, b.vs),
        (a.sigma2, b.sigma2),
    ]
    .into_iter()
    .enumerate()
    {
        let z = (x - y) / b.std_err[i].expect("determined");
        println!("parameter {i}: {z:+.3} standard errors");
        assert!(z.abs() < 0.5, "parameter {i}: {z:.3} standard errors");
    }
}

#[test]
fn degenerate_data_is_refused_naming_what_is_missing() {
    let p = [0.08, 0.12, 3.0, 2e-4];
    let v = grid();
    let u: Vec<f64> = v.iter().map(|&x| map(p, x)).collect();
    let err = |v: &[f64], u: &[f64]| fit_static_map(v, u).unwrap_err().to_string();
    assert!(err(&v[..6], &u[..6]).contains("too few points"));
    let (vp, up): (Vec<f64>, Vec<f64>) = v
        .iter()
        .zip(&u)
        .filter(|(x, _)| **x > 0.0)
        .map(|(a, b)| (*a, *b))
        .unzip();
    assert!(err(&vp, &up).contains("one direction only"));
    let (vf, uf): (Vec<f64>, Vec<f64>) = v
        .iter()
        .zip(&u)
        .filter(|(x, _)| x.abs() > 20.0)
        .map(|(a, b)| (*a, *b))
        .unzip();
    let mut vf = vf;
    let mut uf = uf;
    vf.extend([30.0, -30.0, 40.0, -40.0]);
    uf.extend([map(p, 30.0), map(p, -30.0), map(p, 40.0), map(p, -40.0)]);
    // no slow points: the drop is not measured, Coulomb + viscous is what
    // the points determine (the map's levels at speeds far above vs)
    let f = fit_static_map(&vf, &uf).unwrap();
    assert_eq!(f.model, Model::CoulombViscous, "{f:?}");
    assert!(f.reason.is_some());
    assert!((f.fc - 0.08).abs() < 1e-6 && (f.sigma2 - 2e-4).abs() < 1e-8 && f.fs == f.fc);
    assert!(f.std_err[1].is_none() && f.std_err[2].is_none() && f.std_err[0].is_some());
    assert!(err(&v, &u[..5]).contains("velocities but"));
    let mut un = u.clone();
    un[3] = f64::NAN;
    assert!(err(&v, &un).contains("point 3 (from 0) is not finite"));
    // one speed only, in both directions
    let one: Vec<f64> = (0..10)
        .map(|i| if i % 2 == 0 { 2.0 } else { -2.0 })
        .collect();
    let uo: Vec<f64> = one.iter().map(|&x| map(p, x)).collect();
    assert!(err(&one, &uo).contains("same speed"));
}

#[test]
fn identify_command_fits_user_data() {
    let exe = env!("CARGO_BIN_EXE_hafc");
    let dir = tempfile::tempdir().unwrap();
    let p = [0.08, 0.12, 3.0, 2e-4];
    let mut csv = String::from("velocity,torque\n");
    for v in grid() {
        csv.push_str(&format!("{v},{}\n", map(p, v)));
    }
    let data = dir.path().join("sweep.csv");
    std::fs::write(&data, csv).unwrap();
    let out = dir.path().join("out");
    let identify = || {
        std::process::Command::new(exe)
            .args([
                "identify",
                "--data",
                data.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap()
    };
    let r = identify();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("identification.json")).unwrap()).unwrap();
    assert!((report["fit"]["fc"].as_f64().unwrap() - 0.08).abs() < 1e-7);
    assert!(out.join("identification.svg").exists());
    // data that cannot identify the model: the file and the reason
    std::fs::write(&data, "1.0,0.1\n2.0,0.11\n").unwrap();
    let r = identify();
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && msg.contains("sweep.csv") && msg.contains("too few points"),
        "{msg}"
    );
}

/// With an encoder fine enough to resolve pre-sliding (2^24 counts/rev) the
/// ramp recovers the lumped bristle stiffness of the motor side (motor
/// bearing plus gear meshing, 3000 N m/rad) within 20 %: the secant over the
/// ramp sits below the initial slope as the weaker element (Fs = 0.015 N m)
/// leaves its linear range. With the default 20,000 counts only a lower
/// bound results, and it holds.
#[test]
fn presliding_stiffness_with_a_fine_encoder() {
    let mut tb = Testbed::default();
    let truth = tb.friction.motor.sigma0 + tb.friction.gear.sigma0;
    tb.sensors.encoder_counts = 1 << 24;
    let p = presliding(&tb, tb.lumped_static_map().fs, 1).unwrap();
    let s = p.sigma0.expect("resolved");
    let st = p.sigma0_steps.expect("steps resolved");
    println!(
        "fine encoder: sigma0 {s:.1} by the ramp, {st:.1} by the steps (initial slope {truth})"
    );
    assert!((s - truth).abs() < 0.2 * truth);
    assert!((st - truth).abs() < 0.2 * truth);
    let coarse = presliding(&Testbed::default(), tb.lumped_static_map().fs, 1).unwrap();
    assert!(coarse.sigma0.is_none() && coarse.sigma0_lower_bound < truth);
    assert!(coarse.sigma0_steps.is_none() && coarse.steps.len() == 8);
}
