//! The virtual testbed end to end: the paper's qualitative results with
//! margins, Theorem 1 on the two-mass plant, reproducibility, integration
//! convergence, the testbed file format and the command line's errors.

use hafc_core::lugre::Sigma;
use hafc_core::nalgebra::Vector3;
use hafc_core::{Input, Scheme};
use hafc_sim::runs::experiment::{run_scheme, RunOptions};
use hafc_sim::runs::reproduce::{reproduce, Options, Reproduction};
use hafc_sim::world::plant::{FrictionElement, PlantState};
use hafc_sim::Testbed;
use std::sync::OnceLock;

mod common;

fn default_run() -> &'static Reproduction {
    static RUN: OnceLock<Reproduction> = OnceLock::new();
    RUN.get_or_init(|| {
        reproduce(
            &Testbed::default(),
            &Options {
                executions: 40,
                seed: 1,
                out: None,
                progress: false,
                signals: hafc_sim::record::signals::Signals::all(),
                map: Some(common::map(&Testbed::default())),
            },
        )
        .unwrap()
    })
}

#[test]
fn default_testbed_mirrors_the_paper() {
    let tb = Testbed::default();
    let (fa, fr) = tb.resonances();
    assert!(
        (fa - 11.0).abs() < 1e-9 && (fr - 19.0).abs() < 1e-9,
        "{fa} {fr}"
    );
    assert_eq!(tb.drive.n, 80.0);
    assert_eq!(tb.timing.dt, 1e-3);
    // the load friction deflects the joint by a few 1e-4 rad
    let offset = tb.friction.load.fc / tb.drive.k_j;
    assert!(offset > 1e-4 && offset < 5e-4);
}

/// The paper's qualitative results (end of section 10 of the method).
#[test]
fn qualitative_results_hold() {
    let rep = default_run();
    println!("{}", rep.table());
    let n = |s| rep.run(s).final_norms();
    let imp = |s| rep.improvement(s);
    // the adaptive schemes remove most of the motor error
    for s in [Scheme::FbA, Scheme::FfA, Scheme::Hybrid] {
        assert!(
            imp(s)[2] > 55.0,
            "{}: motor 2-norm improvement {:.1} %",
            s.name(),
            imp(s)[2]
        );
    }
    // FB-A with its dual observer is close to FF-A, within 10 points on
    // every norm, and ahead of FF-C on the load
    for k in 0..4 {
        let d = (imp(Scheme::FbA)[k] - imp(Scheme::FfA)[k]).abs();
        assert!(d <= 10.0, "FB-A vs FF-A, norm {k}: {d:.1} points");
    }
    assert!(imp(Scheme::FbA)[0] > imp(Scheme::FfC)[0]);
    // FF-C is clearly worse than both adaptive schemes on the motor side
    assert!(n(Scheme::FfC).motor_2norm > 1.3 * n(Scheme::FbA).motor_2norm);
    assert!(n(Scheme::FfC).motor_2norm > 2.0 * n(Scheme::FfA).motor_2norm);
    // a large load-side offset remains with FF-A ...
    assert!(imp(Scheme::FfA)[0] < 45.0);
    // ... which Hybrid removes much more of, keeping the motor side
    assert!(n(Scheme::Hybrid).load_2norm < 0.7 * n(Scheme::FfA).load_2norm);
    assert!(n(Scheme::Hybrid).motor_2norm < 1.6 * n(Scheme::FfA).motor_2norm);
    assert!(imp(Scheme::Hybrid)[2] > 70.0);
    // the comparison's targets: Hybrid 15 points ahead of FF-A on the load
    // 2-norm, not behind it at the reversals' peaks (the load inf-norm),
    // within 10 points on the motor side, and ahead of the industrial
    // baselines on the load 2-norm
    let (h, f) = (imp(Scheme::Hybrid), imp(Scheme::FfA));
    assert!(h[0] >= f[0] + 15.0, "{h:?} vs {f:?}");
    assert!(h[1] >= f[1], "{h:?} vs {f:?}");
    assert!(h[2] >= f[2] - 10.0 && h[3] >= f[3] - 10.0, "{h:?} vs {f:?}");
    for b in [Scheme::FfS, Scheme::Dob] {
        assert!(h[0] > imp(b)[0], "{}: {:?}", b.name(), imp(b));
    }
    // and Hybrid reaches q1 and stays there at the end
    let h = &rep.run(Scheme::Hybrid).executions;
    assert!(
        h.iter().rev().take(10).all(|e| e.mode == "q1"),
        "Hybrid not settled in q1"
    );
    // rhat_l converged: the last five executions change it by < 5 %
    let r: Vec<f64> = h.iter().rev().take(5).map(|e| e.r_hat_l).collect();
    assert!(r[0] > 1.0 && (r[0] - r[4]).abs() < 0.05 * r[0], "{r:?}");
}

#[test]
fn same_seed_same_summary() {
    let opts = Options {
        executions: 3,
        seed: 7,
        out: None,
        progress: false,
        signals: hafc_sim::record::signals::Signals::all(),
        map: Some(common::map(&Testbed::default())),
    };
    let a = reproduce(&Testbed::default(), &opts).unwrap();
    let b = reproduce(&Testbed::default(), &opts).unwrap();
    assert_eq!(a.summary().to_string(), b.summary().to_string());
    let c = reproduce(&Testbed::default(), &Options { seed: 8, ..opts }).unwrap();
    assert_ne!(a.summary().to_string(), c.summary().to_string());
}

#[test]
fn output_files_are_complete_and_reproducible() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let opts = |out| Options {
        executions: 2,
        seed: 3,
        out: Some(out),
        progress: false,
        signals: hafc_sim::record::signals::Signals::all(),
        map: Some(common::map(&Testbed::default())),
    };
    let rep = reproduce(&Testbed::default(), &opts(out.clone())).unwrap();
    for f in &rep.files {
        assert!(out.join(f).metadata().unwrap().len() > 0, "{f} empty");
    }
    for f in [
        "summary.json",
        "No-Comp.mcap",
        "Hybrid.mcap",
        "load_error.svg",
        "supervisor.svg",
    ] {
        assert!(rep.files.iter().any(|x| x == f), "{f} missing");
    }
    let first = std::fs::read(out.join("summary.json")).unwrap();
    let out2 = dir.path().join("run2");
    reproduce(&Testbed::default(), &opts(out2.clone())).unwrap();
    assert_eq!(
        first,
        std::fs::read(out2.join("summary.json")).unwrap(),
        "summary.json differs"
    );
    // the summary has the documented shape
    let v: serde_json::Value = serde_json::from_slice(&first).unwrap();
    for s in ["No-Comp", "FF-C", "FB-A", "FF-A", "Hybrid"] {
        let e = &v["schemes"][s];
        for k in [
            "load_2norm",
            "load_infnorm",
            "motor_2norm",
            "motor_infnorm",
            "per_execution",
        ] {
            assert!(!e[k].is_null(), "{s}.{k}");
        }
        assert_eq!(e["improvement_percent"].is_null(), s == "No-Comp");
        assert_eq!(e["supervisor_states"].is_null(), s != "Hybrid");
    }
    assert_eq!(v["seed"], 3);
    // no staging directory is left beside the output
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(".hafc-"))
        .collect();
    assert!(leftovers.is_empty());
}

/// The plants the integration is checked on: the default and the family's
/// that strain it most (payload x2, gear ratio 120, motor friction x2) and an
/// asymmetric friction, with ideal sensors (the comparisons measure the
/// integration, not the closed loop's sensitivity to quantisation) and a
/// shorter identification.
fn integration_plants() -> Vec<(String, Testbed)> {
    let mut plants: Vec<(String, Testbed)> = common::family()
        .into_iter()
        .filter(|(n, _)| {
            [
                "default",
                "payload x2",
                "gear ratio 120",
                "motor friction x2",
            ]
            .contains(&n.as_str())
        })
        .collect();
    let mut asym = Testbed::default();
    asym.friction.asymmetry = 1.3;
    plants.push(("asymmetry 1.3".into(), asym));
    for (_, tb) in &mut plants {
        tb.sensors.ideal = true;
        tb.identify.per_direction = 8;
        tb.identify.distance = 20.0;
        tb.identify.slowest = 0.5;
    }
    plants
}

/// The default integration, the slaved states with their lag
/// ([`hafc_sim::world::plant::Integration::lagged`]: 4 substeps where no state is
/// fast), and the slaving without the lag (`Integration::steady`: 8
/// substeps, sliding periods in one, bristle states slaved above rate 5/h)
/// give the experiment's four norms within 0.1 % of 64 substeps without
/// the shortcuts, on every plant of [`integration_plants`]; that
/// reference agrees with the integration without slaving at 256 substeps,
/// and the integration before slaving (8 substeps) does not.
#[test]
fn integration_converges() {
    use hafc_sim::world::plant::Integration;
    let run = |tb: &Testbed, i: Integration, s: Scheme| {
        let r = run_scheme(
            &Testbed {
                timing: tb.timing.integrating(i),
                ..tb.clone()
            },
            &common::map(tb),
            s,
            RunOptions {
                executions: 6,
                seed: 1,
            },
            &mut |_| Ok(()),
            &|| {},
        )
        .unwrap()
        .final_norms();
        [r.load_2norm, r.load_infnorm, r.motor_2norm, r.motor_infnorm]
    };
    let worst = |a: &[f64; 4], b: &[f64; 4]| {
        (0..4)
            .map(|k| (a[k] - b[k]).abs() / b[k])
            .fold(0.0f64, f64::max)
    };
    assert_eq!(
        Testbed::default().timing.integration(),
        Integration::lagged()
    );
    let fine = Integration {
        substeps: 64,
        slow_substeps: 64,
        sliding_substeps: 64,
        ..Integration::steady()
    };
    for (name, tb) in integration_plants() {
        for s in [Scheme::NoComp, Scheme::FfC, Scheme::FfA] {
            let r = run(&tb, fine, s);
            let rel = worst(&run(&tb, Integration::steady(), s), &r);
            let lagged = worst(&run(&tb, Integration::lagged(), s), &r);
            println!(
                "{name}, {}: vs 64 substeps: without the lag worst {:.4} %, with the lag (default) {:.4} %",
                s.name(),
                100.0 * rel,
                100.0 * lagged
            );
            assert!(rel < 1e-3, "{name}, {}: {rel}", s.name());
            assert!(lagged < 1e-3, "{name}, {}: {lagged}", s.name());
            if name == "default" && s == Scheme::FfA {
                let split = run(&tb, Integration::split(256), s);
                let agree = worst(&r, &split);
                let old = worst(&run(&tb, Integration::split(8), s), &split);
                println!(
                    "FF-A: 64 substeps vs 256 without slaving {:.4} %; 8 without slaving {:.4} %",
                    100.0 * agree,
                    100.0 * old
                );
                assert!(agree < 1e-3, "{agree}");
                assert!(
                    old > 3.0 * rel.max(agree),
                    "slaving made no difference: {old}"
                );
            }
        }
    }
}

/// The slaved states' lag is what lets the periods where no bristle state
/// is fast take four substeps instead of eight: along a closed-loop run,
/// each period integrated from the run's state with its torque, the
/// lagged integration (the default) takes at most 0.65 of the substeps of
/// the slaving without the lag (8 substeps wherever a state is not slaved),
/// and its one-period
/// error against 256 substeps without slaving is smaller on the load side,
/// on every plant of [`integration_plants`]. The motor's speed, whose
/// bristles ring at 870 Hz in stick, is taken at a quarter period and
/// stays within 0.2 % of its one-period change.
#[test]
fn the_lag_halves_the_substeps() {
    use hafc_sim::world::plant::Integration;
    for (name, tb) in integration_plants() {
        let mut log = Vec::new();
        common::run_logged(&tb, Scheme::Hybrid, 1, Some(&mut log));
        let plant = tb.plant();
        let dt = tb.timing.dt;
        assert_eq!(tb.timing.integration(), Integration::lagged());
        let ways = [Integration::lagged(), Integration::steady()];
        let mut substeps = [0u64; 2];
        // squared one-period errors of [motor speed, load speed, load
        // angle], and of the reference's changes
        let mut err = [[0.0f64; 3]; 2];
        let mut change = [0.0f64; 3];
        for smp in &log {
            let p = &smp.plant;
            let x0 = PlantState {
                theta_m: p.theta_m,
                omega_m: p.omega_m,
                theta_l: p.theta_l,
                omega_l: p.omega_l,
                z: p.z,
                temperature: p.temperature,
            };
            let mut r = x0;
            plant.advance(&mut r, p.u_applied, dt, Integration::split(256));
            let d = [
                r.omega_m - x0.omega_m,
                r.omega_l - x0.omega_l,
                r.theta_l - x0.theta_l,
            ];
            for k in 0..3 {
                change[k] += d[k] * d[k];
            }
            for (w, i) in ways.iter().enumerate() {
                let mut x = x0;
                substeps[w] += u64::from(plant.advance(&mut x, p.u_applied, dt, *i));
                let e = [
                    x.omega_m - r.omega_m,
                    x.omega_l - r.omega_l,
                    x.theta_l - r.theta_l,
                ];
                for k in 0..3 {
                    err[w][k] += e[k] * e[k];
                }
            }
        }
        let rel =
            |w: usize| -> [f64; 3] { std::array::from_fn(|k| (err[w][k] / change[k]).sqrt()) };
        let (new, plain) = (rel(0), rel(1));
        let per = |w: usize| substeps[w] as f64 / log.len() as f64;
        println!(
            "{name}: {:.2} substeps per period with the lag ({:.2} without); one-period error, \
             relative: motor speed {:.1e} ({:.1e}), load speed {:.1e} ({:.1e}), load angle {:.1e} ({:.1e})",
            per(0),
            per(1),
            new[0],
            plain[0],
            new[1],
            plain[1],
            new[2],
            plain[2]
        );
        assert!(per(0) <= 0.65 * per(1), "{name}: {} {}", per(0), per(1));
        assert!(
            new[1] < plain[1] && new[2] < plain[2],
            "{name}: {new:?} {plain:?}"
        );
        assert!(new[0] < 2e-3, "{name}: {new:?}");
    }
}

/// Theorem 1 on the two-mass plant: friction exactly the modified LuGre on
/// the motor side (the plant's motor friction with sigma0 = beta, no other
/// friction), k_i = 0, gains (21), measured load acceleration in (9). The
/// Lyapunov function (24) does not rise beyond discretisation error and
/// e -> 0.
#[test]
fn theorem1_on_the_two_mass_plant() {
    let mut tb = Testbed::default();
    let beta = tb.observer.beta;
    let id = tb.lumped_static_map();
    let sigma = Sigma {
        sigma0: beta,
        sigma1: 0.01,
        sigma2: 2e-4,
    };
    tb.friction.motor =
        FrictionElement::constant(id.fc, id.fs, id.vs, beta, sigma.sigma1, sigma.sigma2);
    let none = FrictionElement::constant(0.0, 0.0, 1.0, 1.0, 0.0, 0.0);
    tb.friction.gear = none;
    tb.friction.load = none;
    let dt = 1e-4;
    tb.timing.dt = dt;
    let plant = tb.plant();
    // the observer's model is the plant's friction, as Theorem 1 assumes
    // (the lumped static map is the motor bearing's alone here), not an
    // identification of it
    let mut cfg = hafc_sim::control::setup::compensator(&tb, Scheme::FbA, &tb.lumped_static_map())
        .unwrap()
        .theorem1(0.02);
    cfg.observer.gamma = [1e-2, 1e7, 50.0];
    cfg.observer.gamma3 = 0.1;
    cfg.observer.gamma4 = 0.1;
    let g = [1e-2, 1e7, 50.0, 0.1, 0.1];
    let comp = cfg.try_build().unwrap();
    let mut st = comp.state();
    let mut x = PlantState::default();
    let task = tb.task().unwrap();
    let k_true = sigma.to_k(beta);
    let lyap = |p: f64, k: &Vector3<f64>, z: f64, z0: f64, z1: f64| {
        let kt = k_true - k;
        0.5 * tb.drive.j_m * p * p
            + 0.5 * (kt[0] * kt[0] / g[0] + kt[1] * kt[1] / g[1] + kt[2] * kt[2] / g[2])
            + beta / (2.0 * g[3]) * (z - z0).powi(2)
            + beta * sigma.sigma1 / (2.0 * g[4]) * (z - z1).powi(2)
    };
    let per = (task.period() / dt).round() as usize;
    let mut v = Vec::new();
    let mut rms = Vec::new();
    let mut u = 0.0;
    for _ in 0..6 {
        let mut sum = 0.0;
        for i in 0..per {
            let f = plant.forces(&x, u);
            let out = comp.step(
                &mut st,
                &Input {
                    theta_m: x.theta_m,
                    omega_m: Some(x.omega_m),
                    reference: task.sample(i as f64 * dt),
                    load_acceleration: Some(f.alpha_l),
                    theta_l_hat: None,
                    load_velocity_ahead: None,
                    torque_feedforward: Default::default(),
                    joint_torque: None,
                },
            );
            assert!(!out.flags.saturated && !out.flags.rejected);
            u = out.u;
            v.push(lyap(out.p, &out.k_hat, x.z[0], out.z_hat[0], out.z_hat[1]));
            sum += out.e * out.e;
            plant.advance(&mut x, u, dt, hafc_sim::world::plant::Integration::split(1));
        }
        rms.push((sum / per as f64).sqrt());
        comp.end_execution(&mut st);
    }
    let mut min = v[0];
    let mut rise = 0.0f64;
    for &x in &v {
        rise = rise.max(x - min);
        min = min.min(x);
    }
    println!(
        "V {:.4e} -> {:.4e}, worst rise {:.2e} V(0); RMS e per execution {:?}",
        v[0],
        v.last().unwrap(),
        rise / v[0],
        rms
    );
    assert!(rise < 1e-3 * v[0], "V rose by {:.3e} V(0)", rise / v[0]);
    assert!(*v.last().unwrap() < v[0]);
    assert!(rms[5] < 0.25 * rms[0], "e does not go to zero: {rms:?}");
}

#[test]
fn testbed_toml_round_trip_and_errors() {
    let tb = Testbed::default();
    assert_eq!(Testbed::from_toml(&tb.to_toml()).unwrap(), tb);
    // a subset overrides, integers where floats are expected are fine
    let t = Testbed::from_toml("[drive]\nn = 100\n").unwrap();
    assert_eq!(t.drive.n, 100.0);
    let err = |text: &str| Testbed::from_toml(text).unwrap_err().to_string();
    assert!(err("[drive]\nstiffness = 1.0\n").contains("unknown key `drive.stiffness`"));
    assert!(err("[drive]\nk_j = -1.0\n").contains("drive.k_j: must be positive"));
    assert!(err("[friction.gear]\nfs = 0.01\n").contains("friction.gear.fs: must not be below fc"));
    assert!(err("[controller]\nk_v = 10.0\n").contains("unstable"));
    assert!(err("[drive\n").contains("<testbed>"));
    let e = err("[task]\ndistance = \"far\"\n");
    assert!(e.contains("distance"), "{e}");
    // the identification's settings
    let t = Testbed::from_toml("[identify]\nsettle = 1.5\ndistance = 300\n").unwrap();
    assert_eq!((t.identify.settle, t.identify.distance), (1.5, 300.0));
    assert!(err("[identify]\nsettle = -1.0\n")
        .contains("identify.settle: must be finite and not negative"));
    assert!(err("[identify]\nfastest = 0.1\n")
        .contains("identify.fastest: must exceed identify.slowest"));
    assert!(err("[identify]\nper_direction = 3\n").contains("identify.per_direction"));
    assert!(err("[identify]\nwindow = 1.0\n").contains("unknown key `identify.window`"));
}

/// Ctrl-C during the friction identification (the first part of `hafc
/// reproduce` and all of `hafc identify`) stops the command promptly, with
/// exit code 130 and no output directory left behind. The identification
/// moves every point the whole distance here (`identify.duration = 0`, 24
/// times the default's motion), so that the signal arrives while it runs.
/// The bound is loose for a loaded machine; before the identification
/// checked for an interruption the command ran on for 10 to 35 s.
#[cfg(unix)]
#[test]
fn ctrl_c_stops_a_command_promptly_and_leaves_no_output() {
    use std::time::{Duration, Instant};
    let exe = env!("CARGO_BIN_EXE_hafc");
    let dir = tempfile::tempdir().unwrap();
    let tb = dir.path().join("whole.toml");
    std::fs::write(&tb, "[identify]\nduration = 0.0\n").unwrap();
    for command in ["reproduce", "identify"] {
        let out = dir.path().join(command);
        let mut child = std::process::Command::new(exe)
            .args([command, "--testbed", tb.to_str().unwrap()])
            .args(["--out", out.to_str().unwrap()])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        assert!(
            child.try_wait().unwrap().is_none(),
            "{command} ended before the signal"
        );
        let sent = Instant::now();
        let kill = std::process::Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap();
        assert!(kill.success());
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            assert!(
                sent.elapsed() < Duration::from_secs(3),
                "{command} still running 3 s after Ctrl-C"
            );
            std::thread::sleep(Duration::from_millis(10));
        };
        let took = sent.elapsed();
        println!("{command}: exited {:.3} s after SIGINT", took.as_secs_f64());
        assert_eq!(status.code(), Some(130), "{command}");
        assert!(!out.exists(), "{command} left {}", out.display());
    }
}

/// A log carries the run that wrote it (testbed with its events, identified
/// map, version, seed, executions), and `--from-log` runs it again with the
/// same norms.
#[test]
fn a_log_reruns_from_itself() {
    let exe = env!("CARGO_BIN_EXE_hafc");
    let dir = tempfile::tempdir().unwrap();
    let tb = dir.path().join("tb.toml");
    std::fs::write(
        &tb,
        "[drive]\nj_l = 1.5\n[[events]]\nexecution = 1\nfriction.load.fc = 1.5\n",
    )
    .unwrap();
    let run = |args: &[&str]| {
        let o = std::process::Command::new(exe).args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let tb_arg = tb.to_str().unwrap();
    run(&[
        "reproduce",
        "--testbed",
        tb_arg,
        "--executions",
        "2",
        "--seed",
        "9",
        "--signals",
        "compensator.u",
        "--every",
        "50",
        "--out",
        a.to_str().unwrap(),
    ]);
    let log = a.join("FB-A.mcap");
    let record = hafc_sim::record::log::read_run(&log).unwrap();
    assert_eq!((record.seed, record.executions), (9, 2));
    assert_eq!(record.scheme, "FB-A");
    assert_eq!(record.version, env!("CARGO_PKG_VERSION"));
    let logged = Testbed::from_toml(&record.testbed).unwrap();
    assert_eq!(logged, Testbed::from_file(&tb).unwrap());
    assert_eq!(logged.events.len(), 1);
    run(&[
        "reproduce",
        "--from-log",
        log.to_str().unwrap(),
        "--no-logs",
        "--out",
        b.to_str().unwrap(),
    ]);
    let schemes = |d: &std::path::Path| {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap())
                .unwrap();
        s["schemes"].clone()
    };
    assert_eq!(schemes(&a), schemes(&b));
    // what is not such a log is refused, naming the file
    let e = hafc_sim::record::log::read_run(&tb)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("tb.toml") && e.contains("not a complete MCAP file"),
        "{e}"
    );
    let o = std::process::Command::new(exe)
        .args(["reproduce", "--from-log", tb_arg, "--seed", "3"])
        .output()
        .unwrap();
    assert!(!o.status.success());
}

#[test]
fn command_line_errors_name_file_key_and_reason() {
    let exe = env!("CARGO_BIN_EXE_hafc");
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[sensors]\ngyro_noise = 0.0\n").unwrap();
    let out = dir.path().join("out");
    let run = |args: &[&str]| std::process::Command::new(exe).args(args).output().unwrap();
    let r = run(&[
        "reproduce",
        "--testbed",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--executions",
        "1",
    ]);
    let msg = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success());
    assert!(
        msg.contains("bad.toml") && msg.contains("sensors.gyro_noise: must be positive"),
        "{msg}"
    );
    assert!(!out.exists(), "partial output left");
    let r = run(&["reproduce", "--testbed", "/nonexistent/t.toml"]);
    assert!(
        !r.status.success() && String::from_utf8_lossy(&r.stderr).contains("/nonexistent/t.toml")
    );
    // an unwritable output directory (a file in the way)
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, "x").unwrap();
    let r = run(&[
        "reproduce",
        "--out",
        blocker.join("sub").to_str().unwrap(),
        "--executions",
        "1",
    ]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("file/sub"));
    // `hafc testbed` prints a TOML that parses back to the default
    let r = run(&["testbed"]);
    assert!(r.status.success());
    assert_eq!(
        Testbed::from_toml(&String::from_utf8_lossy(&r.stdout)).unwrap(),
        Testbed::default()
    );
}
