//! Logs as real joints give them: a gravity torque nobody measured, a
//! torque sensor with the other sign convention or an offset, several
//! recordings in one file, repeated time stamps, several joints' columns.
//! Generated here from known values (a joint swept at constant speeds
//! through +-0.8 rad at 200 Hz, as the public KUKA LBR iiwa friction
//! experiments were), so that each identification is checked against the
//! truth, and each refusal against the reason it must give.

use hafc_sim::runs::identify::log::{points_from_log, read_log, Log, LogSpec};
use hafc_sim::runs::identify::*;
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// What a generated joint's torque is made of.
#[derive(Clone, Copy, Debug)]
struct Joint {
    /// (31) at `[Fc, Fs, vs, sigma2]`.
    map: [f64; 4],
    /// The direction offset `b`, N m.
    offset: f64,
    /// `[G_s, G_c]`, N m.
    gravity: [f64; 2],
    /// The torque's noise, N m.
    noise: f64,
}

/// A harmonic-drive joint's friction whose Stribeck drop lies below the
/// slowest speed swept (`vs` = 0.02 rad/s against 0.1), so that Coulomb +
/// viscous is exact at the speeds the windows see.
const JOINT: Joint = Joint {
    map: [1.1, 1.5, 0.02, 2.0],
    offset: 0.0,
    gravity: [0.0, 0.0],
    noise: 0.02,
};

fn map31(p: [f64; 4], v: f64) -> f64 {
    (p[0] + (p[1] - p[0]) * (-(v / p[2]) * (v / p[2])).exp()) * v.signum() + p[3] * v
}

/// The joint swept at each speed from -0.8 to 0.8 rad and back, at 200 Hz
/// (time from `t0`), its torque `(31) + b + G_s sin + G_c cos + noise`.
fn sweep(j: Joint, speeds: &[f64], t0: f64, seed: u64) -> Log {
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, j.noise.max(1e-300)).unwrap();
    let dt = 0.005;
    let mut log = Log::default();
    let (mut t, mut theta) = (t0, -0.8f64);
    for &s in speeds {
        for dir in [1.0, -1.0] {
            let v = s * dir;
            while (dir > 0.0 && theta < 0.8) || (dir < 0.0 && theta > -0.8) {
                let torque = map31(j.map, v)
                    + j.offset
                    + j.gravity[0] * theta.sin()
                    + j.gravity[1] * theta.cos()
                    + noise.sample(&mut rng);
                log.time.push(t);
                log.position.push(theta);
                log.torque.push(torque);
                theta += v * dt;
                t += dt;
            }
        }
    }
    log
}

const SPEEDS: [f64; 8] = [0.1, 0.15, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0];

fn joint_spec() -> LogSpec {
    LogSpec {
        side: Some(Side::Joint),
        ..LogSpec::default()
    }
}

/// The windows of a log and the fit with `gravity` as given.
fn identify(log: &Log, spec: &LogSpec, fit_gravity: bool) -> Result<StaticFit, SimError> {
    let (w, _) = points_from_log(log, spec)?;
    let v: Vec<f64> = w.iter().map(|x| x.velocity).collect();
    let u: Vec<f64> = w.iter().map(|x| x.torque).collect();
    let g: Vec<[f64; 2]> = w.iter().map(|x| x.gravity.unwrap()).collect();
    let gravity = if fit_gravity {
        Gravity::Fit(&g)
    } else {
        Gravity::Hint(&g)
    };
    fit_points(&v, &u, None, gravity, true)
}

use hafc_sim::SimError;

/// A joint carrying an unmeasured gravity torque (`m g l` = 20 N m, about
/// ten times its friction, hanging down 0.3 rad off the log's zero),
/// identified without `--gravity`: refused, and the message says the torque
/// follows the joint angle. With `--gravity fit` the gravity torque, the
/// friction and the offset are recovered within three standard errors
/// (each printed), and the reported amplitude and angle are the plant's.
#[test]
fn an_unknown_gravity_torque_is_found_or_fitted() {
    let (mgl, down) = (20.0f64, 0.3f64);
    // m g l sin(theta - down) = G_s sin + G_c cos
    let g = [mgl * down.cos(), -mgl * down.sin()];
    let j = Joint {
        gravity: g,
        offset: 0.4,
        ..JOINT
    };
    let log = sweep(j, &SPEEDS, 0.0, 1);
    let e = identify(&log, &joint_spec(), false)
        .unwrap_err()
        .to_string();
    println!("without --gravity: {e}");
    assert!(
        e.contains("follows the joint angle") && e.contains("--gravity fit"),
        "{e}"
    );
    let f = identify(&log, &joint_spec(), true).unwrap();
    let gf = f.gravity.as_ref().unwrap();
    let o = f.offset.as_ref().unwrap();
    println!(
        "--gravity fit: G {:?} +- {:?} (plant {g:?}), b {} +- {:?} (plant {}), Fc {} +- {:?} (plant {}), m g l {} angle_down {} over {} rad",
        gf.g, gf.std_err, o.b, o.std_err, j.offset, f.fc, f.std_err[0], j.map[0], gf.amplitude, gf.angle_down, gf.span
    );
    for (k, truth) in g.iter().enumerate() {
        let se = gf.std_err[k].unwrap();
        assert!(
            (gf.g[k] - truth).abs() < 3.0 * se,
            "G[{k}] {} +- {se}",
            gf.g[k]
        );
    }
    assert!(o.reason.is_none(), "{o:?}");
    assert!((o.b - j.offset).abs() < 3.0 * o.std_err.unwrap(), "{o:?}");
    assert!(
        (f.fc - j.map[0]).abs() < 3.0 * f.std_err[0].unwrap(),
        "{f:?}"
    );
    assert!((gf.amplitude - mgl).abs() < 0.02 * mgl && (gf.angle_down - down).abs() < 0.02);
    // a known gravity (the fitted one, as --gravity --angle-down) gives the
    // friction without the gravity terms
    let known = LogSpec {
        gravity: gf.amplitude,
        angle_down: gf.angle_down,
        ..joint_spec()
    };
    let f2 = identify(&log, &known, false).unwrap();
    assert!((f2.fc - f.fc).abs() < 3.0 * f.std_err[0].unwrap(), "{f2:?}");
}

/// A gravity torque over too little of the joint's angle to separate it
/// from the friction and a constant: refused, naming the span.
#[test]
fn a_gravity_torque_over_a_small_angle_is_refused() {
    let j = Joint {
        gravity: [5.0, 3.0],
        ..JOINT
    };
    let mut log = sweep(j, &SPEEDS, 0.0, 2);
    // the same sweep squeezed into +-0.05 rad: positions scaled, the
    // torque's gravity recomputed
    for i in 0..log.time.len() {
        let th = log.position[i];
        let small = th / 16.0;
        log.torque[i] +=
            j.gravity[0] * (small.sin() - th.sin()) + j.gravity[1] * (small.cos() - th.cos());
        log.position[i] = small;
    }
    // the speeds are 16 times slower now; windows need 0.3 s
    let e = identify(&log, &joint_spec(), true).unwrap_err().to_string();
    println!("{e}");
    assert!(
        e.contains("--gravity fit") && e.contains("rad of the joint angle"),
        "{e}"
    );
}

/// A torque sensor with the other convention (the friction aids the
/// motion in both directions): refused with the reversed sign named;
/// `--torque-sign -1` (or `-torque` as the column's name) gives the map.
#[test]
fn a_reversed_torque_sign_is_named_and_taken() {
    let mut log = sweep(JOINT, &SPEEDS, 0.0, 3);
    for u in &mut log.torque {
        *u = -*u;
    }
    let e = identify(&log, &joint_spec(), false)
        .unwrap_err()
        .to_string();
    println!("{e}");
    assert!(e.contains("--torque-sign -1"), "{e}");
    let flipped = LogSpec {
        torque_sign: -1.0,
        ..joint_spec()
    };
    let f = identify(&log, &flipped, false).unwrap();
    assert!(
        (f.fc - JOINT.map[0]).abs() < 3.0 * f.std_err[0].unwrap(),
        "{f:?}"
    );
    // the column-name convention does the same
    let mut csv = String::from("time,joint_position,-torque\n");
    for i in 0..log.time.len() {
        csv.push_str(&format!(
            "{},{},{}\n",
            log.time[i], log.position[i], log.torque[i]
        ));
    }
    let read = read_log(&csv, "reversed.csv", &LogSpec::default()).unwrap();
    let g = identify(&read, &joint_spec(), false).unwrap();
    assert!((g.fc - f.fc).abs() < 1e-9 * f.fc);
    assert!(LogSpec {
        torque_sign: 2.0,
        ..LogSpec::default()
    }
    .validate()
    .unwrap_err()
    .to_string()
    .contains("torque_sign: must be 1 or -1"));
}

/// Noise alone (no friction, no gravity): refused at the F test's level,
/// over 100 noise seeds at least 95 of them (a map passes the 1 % test by
/// chance about once in a hundred).
#[test]
fn noise_alone_is_refused() {
    let mut refused = 0;
    let mut message = String::new();
    for seed in 0..100 {
        let j = Joint {
            map: [0.0, 0.0, 0.02, 0.0],
            noise: 0.05,
            ..JOINT
        };
        let log = sweep(j, &SPEEDS[..4], 0.0, 100 + seed);
        match identify(&log, &joint_spec(), false) {
            Err(e) => {
                refused += 1;
                message = e.to_string();
            }
            Ok(f) => println!("seed {seed}: {f:?}"),
        }
    }
    println!("noise alone: {refused} of 100 refused, e.g. {message}");
    assert!(refused >= 95, "{refused} of 100");
    assert!(
        message.contains("no friction is visible above the noise")
            || message.contains("on its bound"),
        "{message}"
    );
}

/// A direction offset (the two directions' Coulomb levels +1.5 and -0.7
/// N m: `Fc = 1.1`, `b = 0.4`): found with its standard error, the map's
/// `Fc` the mean of the two levels; on a joint without one it is not kept.
#[test]
fn a_direction_offset_is_identified_where_there_is_one() {
    let j = Joint {
        offset: 0.4,
        ..JOINT
    };
    let f = identify(&sweep(j, &SPEEDS, 0.0, 4), &joint_spec(), false).unwrap();
    let o = f.offset.as_ref().unwrap();
    println!(
        "offset {} +- {:?} (plant {}), Fc {}",
        o.b, o.std_err, j.offset, f.fc
    );
    assert!(o.reason.is_none() && (o.b - j.offset).abs() < 3.0 * o.std_err.unwrap());
    assert!((f.fc - j.map[0]).abs() < 3.0 * f.std_err[0].unwrap());
    let f = identify(&sweep(JOINT, &SPEEDS, 0.0, 5), &joint_spec(), false).unwrap();
    let o = f.offset.as_ref().unwrap();
    println!("no offset: {o:?}");
    assert!(o.reason.is_some() && o.b == 0.0, "{o:?}");
}

/// Several recordings in one file (each one's time from 0 again, as the
/// iiwa data set's coupled-motion files are) and repeated time stamps: each
/// recording is a segment of its own, the repeats are dropped with their
/// count, and the windows are those of the recordings read one by one.
#[test]
fn concatenated_recordings_are_segments() {
    let parts: Vec<Log> = (0..3)
        .map(|k| sweep(JOINT, &SPEEDS[2 * k..2 * k + 3], 0.0, 10 + k as u64))
        .collect();
    let mut all = Log::default();
    for p in &parts {
        all.time.extend(&p.time);
        all.position.extend(&p.position);
        all.torque.extend(&p.torque);
    }
    // ten repeated stamps in the middle of the first recording
    for i in (500..510).rev() {
        all.time.insert(i + 1, all.time[i]);
        all.position.insert(i + 1, all.position[i]);
        all.torque.insert(i + 1, all.torque[i] + 1.0);
    }
    let (w, m) = points_from_log(&all, &joint_spec()).unwrap();
    println!(
        "{} windows, {} segments, {} restarts, {} gaps, {} repeats dropped",
        w.len(),
        m.segment.last().unwrap() + 1,
        m.restarts,
        m.gaps,
        m.duplicates
    );
    assert_eq!((m.restarts, m.gaps, m.duplicates), (2, 0, 10));
    assert_eq!(m.time.len(), all.time.len() - 10);
    let one_by_one: usize = parts
        .iter()
        .map(|p| points_from_log(p, &joint_spec()).unwrap().0.len())
        .sum();
    assert_eq!(w.len(), one_by_one);
}

/// A log with several joints' columns: `--joint K` reads joint K's, and
/// without it the log is refused naming the joints; a joint it does not
/// have is refused naming those it has.
#[test]
fn several_joints_columns_take_a_joint() {
    let a = sweep(JOINT, &SPEEDS, 0.0, 20);
    let b = sweep(
        Joint {
            map: [0.3, 0.4, 0.02, 0.5],
            ..JOINT
        },
        &SPEEDS,
        0.0,
        21,
    );
    let n = a.time.len().min(b.time.len());
    let mut csv = String::from("time_s,q1,q2,tau_1_nm,tau_2_nm\n");
    for i in 0..n {
        csv.push_str(&format!(
            "{},{},{},{},{}\n",
            a.time[i], a.position[i], b.position[i], a.torque[i], b.torque[i]
        ));
    }
    let e = read_log(&csv, "arm.csv", &LogSpec::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("joints [1, 2]") && e.contains("--joint K"),
        "{e}"
    );
    let two = LogSpec {
        joint: Some(2),
        ..LogSpec::default()
    };
    let log = read_log(&csv, "arm.csv", &two).unwrap();
    assert_eq!(&log.position[..], &b.position[..n]);
    assert_eq!(&log.torque[..], &b.torque[..n]);
    let f = identify(&log, &joint_spec(), false).unwrap();
    assert!((f.fc - 0.3).abs() < 3.0 * f.std_err[0].unwrap(), "{f:?}");
    let e = read_log(
        &csv,
        "arm.csv",
        &LogSpec {
            joint: Some(7),
            ..LogSpec::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("--joint: joint 7") && e.contains("[1, 2]"),
        "{e}"
    );
}

/// `hafc identify --log` on the generated logs as CSV files: a map that
/// explains nothing never exits 0 (the gravity log without `--gravity`, the
/// reversed sign, noise alone), and the options the messages name give a
/// map, exit 0, with the gravity and the offset in identification.json.
#[test]
fn identify_never_exits_zero_with_a_map_that_explains_nothing() {
    let exe = env!("CARGO_BIN_EXE_hafc");
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, log: &Log, header: &str| {
        let mut csv = format!("{header}\n");
        for i in 0..log.time.len() {
            csv.push_str(&format!(
                "{},{},{}\n",
                log.time[i], log.position[i], log.torque[i]
            ));
        }
        let p = dir.path().join(name);
        std::fs::write(&p, csv).unwrap();
        p
    };
    let run = |file: &std::path::Path, extra: &[&str]| {
        let out = dir.path().join("out");
        let mut args = vec![
            "identify",
            "--log",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let r = std::process::Command::new(exe)
            .args(&args)
            .output()
            .unwrap();
        (
            r.status.success(),
            String::from_utf8_lossy(&r.stderr).to_string(),
            out,
        )
    };
    let header = "time,joint_position,torque";
    let (mgl, down) = (20.0f64, 0.3f64);
    let gravity = sweep(
        Joint {
            gravity: [mgl * down.cos(), -mgl * down.sin()],
            offset: 0.4,
            ..JOINT
        },
        &SPEEDS,
        0.0,
        30,
    );
    let g = write("gravity.csv", &gravity, header);
    let (ok, msg, _) = run(&g, &[]);
    assert!(!ok && msg.contains("--gravity fit"), "{msg}");
    let (ok, msg, out) = run(&g, &["--gravity", "fit"]);
    assert!(ok, "{msg}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("identification.json")).unwrap()).unwrap();
    let amplitude = report["fit"]["gravity"]["amplitude"].as_f64().unwrap();
    assert!((amplitude - mgl).abs() < 0.02 * mgl, "{amplitude}");
    assert!((report["fit"]["offset"]["b"].as_f64().unwrap() - 0.4).abs() < 0.02);
    let mut reversed = sweep(JOINT, &SPEEDS, 0.0, 31);
    for u in &mut reversed.torque {
        *u = -*u;
    }
    let r = write("reversed.csv", &reversed, header);
    let (ok, msg, _) = run(&r, &[]);
    assert!(!ok && msg.contains("--torque-sign -1"), "{msg}");
    let (ok, msg, _) = run(&r, &["--torque-sign", "-1"]);
    assert!(ok, "{msg}");
    let noise = sweep(
        Joint {
            map: [0.0, 0.0, 0.02, 0.0],
            noise: 0.05,
            ..JOINT
        },
        &SPEEDS,
        0.0,
        32,
    );
    let n = write("noise.csv", &noise, header);
    let (ok, msg, _) = run(&n, &[]);
    assert!(
        !ok && msg.contains("no friction is visible above the noise"),
        "{msg}"
    );
}

/// `--asymmetric`'s directions as a symmetric map with the offset where
/// only the levels differ (the directions' Coulomb levels 1.5 and 0.7: `Fc`
/// 1.1, `b` 0.4, within their standard errors), refused where the
/// directions' viscous terms differ too.
#[test]
fn the_directions_become_a_symmetric_map_with_an_offset_where_exact() {
    let j = Joint {
        offset: 0.4,
        ..JOINT
    };
    let (w, _) = points_from_log(&sweep(j, &SPEEDS, 0.0, 40), &joint_spec()).unwrap();
    let v: Vec<f64> = w.iter().map(|x| x.velocity).collect();
    let u: Vec<f64> = w.iter().map(|x| x.torque).collect();
    let f = as_offset(&fit_asymmetric(&v, &u).unwrap()).unwrap();
    let o = f.offset.as_ref().unwrap();
    println!(
        "directions as offset: Fc {} +- {:?}, b {} +- {:?}",
        f.fc, f.std_err[0], o.b, o.std_err
    );
    assert!((f.fc - 1.1).abs() < 3.0 * f.std_err[0].unwrap());
    assert!((o.b - 0.4).abs() < 3.0 * o.std_err.unwrap());
    // a viscous term twice as large in the negative direction
    let u2: Vec<f64> = v
        .iter()
        .zip(&u)
        .map(|(&x, &y)| if x < 0.0 { y + 2.0 * x } else { y })
        .collect();
    let e = as_offset(&fit_asymmetric(&v, &u2).unwrap()).unwrap_err();
    assert!(
        e.contains("sigma2") && e.contains("not a symmetric map"),
        "{e}"
    );
}

/// `replay` takes the map's offset: on a joint with one (0.4 N m), the map
/// fitted to the log carries it (referred to the motor), and FF-S predicts
/// the log's friction far better with it than with the same map without
/// it; the observers' figures are printed.
#[test]
fn replay_carries_the_offset() {
    use hafc_sim::runs::replay::{replay_log, LogReplay};
    let j = Joint {
        offset: 0.4,
        ..JOINT
    };
    let log = sweep(j, &SPEEDS, 0.0, 50);
    let tb = hafc_sim::Testbed::default();
    let with = replay_log(&tb, log.clone(), joint_spec(), Some(0.0), None, false).unwrap();
    let map = with.fit.as_ref().unwrap().static_map();
    assert!((map.offset * tb.drive.n - 0.4).abs() < 0.02, "{map:?}");
    let zero = hafc_sim::control::map::FrictionMap { offset: 0.0, ..map };
    let without = replay_log(&tb, log, joint_spec(), Some(0.0), Some(zero), false).unwrap();
    let rms = |r: &LogReplay, name: &str| {
        r.replay
            .observers
            .iter()
            .find(|o| o.scheme == name)
            .unwrap()
            .rms
    };
    for name in ["FF-S", "FF-A", "FB-A"] {
        println!(
            "{name}: RMS {:.3e} N m with the offset, {:.3e} without",
            rms(&with, name),
            rms(&without, name)
        );
    }
    assert!(rms(&with, "FF-S") < 0.5 * rms(&without, "FF-S"));
}

/// An excitation trajectory (a sum of three sines, both directions, at
/// irregular time stamps of 2 to 13 ms, as the NNFM data's are) whose
/// torque is the static map, an offset and noise: no constant-speed window
/// in it, so `auto` fits the moving samples, binned by speed, and recovers
/// the map and the offset within three standard errors; the samples left
/// out are counted. Noise alone on the same motion is still refused.
#[test]
fn an_excitation_trajectory_is_identified_from_its_samples() {
    use hafc_sim::runs::identify::log::{motion, sample_points};
    use rand::RngExt;
    let mut rng = StdRng::seed_from_u64(60);
    let noise = Normal::new(0.0, 0.02).unwrap();
    let j = Joint {
        offset: 0.2,
        ..JOINT
    };
    let (mut log, mut quiet) = (Log::default(), Log::default());
    let mut t = 0.0f64;
    while t < 120.0 {
        let (a, w) = ([0.4, 0.25, 0.1], [0.9, 2.3, 5.1]);
        let th: f64 = (0..3).map(|k| a[k] * (w[k] * t + k as f64).sin()).sum();
        let v: f64 = (0..3)
            .map(|k| a[k] * w[k] * (w[k] * t + k as f64).cos())
            .sum();
        for (l, u) in [
            (
                &mut log,
                map31(j.map, v) + j.offset + noise.sample(&mut rng),
            ),
            (&mut quiet, 0.05 * noise.sample(&mut rng) / 0.02),
        ] {
            l.time.push(t);
            l.position.push(th);
            l.torque.push(u);
        }
        t += rng.random_range(0.002..0.013);
    }
    let spec = joint_spec();
    let (windows, _) = points_from_log(&log, &spec).unwrap();
    let m = motion(&log, &spec).unwrap();
    let (bins, sel) = sample_points(&m, &spec);
    println!(
        "{} samples, {} windows; samples used {} (slow {}, after a reversal {}), {} bins",
        sel.samples,
        windows.len(),
        sel.used,
        sel.slow,
        sel.after_reversal,
        bins.len()
    );
    assert_eq!(sel.used + sel.slow + sel.after_reversal, sel.samples);
    assert!(sel.after_reversal > 0 && bins.len() == 2 * hafc_sim::runs::identify::log::SAMPLE_BINS);
    let v: Vec<f64> = bins.iter().map(|x| x.velocity).collect();
    let u: Vec<f64> = bins.iter().map(|x| x.torque).collect();
    let f = fit_points(&v, &u, None, Gravity::None, true).unwrap();
    let o = f.offset.as_ref().unwrap();
    println!(
        "Fc {} +- {:?}, sigma2 {} +- {:?}, b {} +- {:?}",
        f.fc, f.std_err[0], f.sigma2, f.std_err[3], o.b, o.std_err
    );
    assert!(
        (f.fc - j.map[0]).abs() < 3.0 * f.std_err[0].unwrap(),
        "{f:?}"
    );
    assert!(
        (f.sigma2 - j.map[3]).abs() < 3.0 * f.std_err[3].unwrap(),
        "{f:?}"
    );
    assert!((o.b - j.offset).abs() < 3.0 * o.std_err.unwrap(), "{o:?}");
    // the command line: auto falls back to the samples, and says so
    let exe = env!("CARGO_BIN_EXE_hafc");
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, l: &Log| {
        let mut csv = String::from("time,joint_position,torque\n");
        for i in 0..l.time.len() {
            csv.push_str(&format!(
                "{},{},{}\n",
                l.time[i], l.position[i], l.torque[i]
            ));
        }
        let p = dir.path().join(name);
        std::fs::write(&p, csv).unwrap();
        p
    };
    let run = |p: &std::path::Path| {
        std::process::Command::new(exe)
            .args(["identify", "--log", p.to_str().unwrap(), "--out"])
            .arg(dir.path().join("out"))
            .output()
            .unwrap()
    };
    let r = run(&write("excitation.csv", &log));
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(
        r.status.success() && msg.contains("fitting the moving samples"),
        "{msg}"
    );
    let r = run(&write("quiet.csv", &quiet));
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && msg.contains("no friction is visible"),
        "{msg}"
    );
    // and replayed: the map fitted to the samples, the observers along the
    // motion (the log referred to the default testbed's motor side)
    let tb = hafc_sim::Testbed::default();
    let r =
        hafc_sim::runs::replay::replay_log(&tb, log, joint_spec(), Some(0.0), None, false).unwrap();
    let none = r.replay.observers[0].rms;
    for o in &r.replay.observers {
        println!("replay {}: RMS {:.3e} N m", o.scheme, o.rms);
    }
    let ffs = r
        .replay
        .observers
        .iter()
        .find(|o| o.scheme == "FF-S")
        .unwrap();
    assert!(ffs.rms < 0.2 * none, "{} against {none}", ffs.rms);
}
