//! `hafc identify`.

use super::*;

/// Where `identify` takes its points from.
pub enum Source {
    /// The testbed's own experiments.
    Testbed(Option<PathBuf>),
    /// A points file.
    Data(PathBuf),
    /// A recorded time series.
    Log(PathBuf, Box<LogArgs>),
}

/// The points file of a log's windows.
fn windows_csv(w: &[Window]) -> String {
    let mut s = String::from(
        "velocity_rad_s,torque_nm,torque_std_nm,t_start_s,t_end_s,samples,carried_nm\n",
    );
    for x in w {
        s.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            x.velocity, x.torque, x.torque_std, x.t[0], x.t[1], x.samples, x.load
        ));
    }
    s
}

/// The points an identification fits, from where `source` says, with what
/// is known of them.
struct Loaded {
    velocity: Vec<f64>,
    /// The friction torques.
    torque: Vec<f64>,
    /// The magnitude of each point's load, on the torque's side, where the
    /// source has loads.
    load: Option<Vec<f64>>,
    side: Option<Side>,
    ratio: Option<f64>,
    /// The testbed's exact lumped map.
    truth: Option<FrictionMap>,
    /// The testbed's lumped load coefficient, where the load dependence
    /// was identified (NaN otherwise).
    lumped_mu: f64,
    /// The fit to the testbed's exact steady-state friction.
    best: Option<StaticFit>,
    origin: String,
    /// The means of `[sin, cos]` of each point's joint angle (a log of
    /// known side), and whether the gravity torque is fitted.
    angles: Option<Vec<[f64; 2]>>,
    fit_gravity: bool,
    /// A log's motion, where the LuGre model is fitted along it
    /// (`--dynamic`).
    motion: Option<hafc_sim::runs::identify::log::Motion>,
}

/// Reads or measures the points; what the report records of their source
/// goes into `report` and `extra`.
fn load(
    source: &Source,
    side_flag: Option<Side>,
    ratio: Option<f64>,
    loaded: bool,
    seed: u64,
    report: &mut serde_json::Map<String, serde_json::Value>,
    extra: &mut Vec<(&'static str, String)>,
) -> Result<Loaded, SimError> {
    match source {
        Source::Data(path) => load_points(path, side_flag, ratio, loaded, report),
        Source::Log(path, args) => load_log(path, args, side_flag, ratio, loaded, report, extra),
        Source::Testbed(file) => load_testbed(file.as_deref(), loaded, seed, report),
    }
}

/// A points file's points.
fn load_points(
    path: &Path,
    side_flag: Option<Side>,
    ratio: Option<f64>,
    loaded: bool,
    report: &mut serde_json::Map<String, serde_json::Value>,
) -> Result<Loaded, SimError> {
    use identify::*;
    let name = path.display().to_string();
    let p = read_points(&read(path)?, &name)?;
    let side = side_of(p.side, side_flag, &name)?;
    report.insert("units_read".into(), p.units.clone().into());
    let (torque, load) = p.friction(side, ratio).map_err(|e| e.in_file(path))?;
    if loaded && load.is_none() {
        return Err(SimError::invalid(
            "--load-dependence",
            format!("{name} has no load column (name one load_torque_nm, at the output, or motor_load_torque_nm)"),
        ));
    }
    Ok(Loaded {
        velocity: p.velocity,
        torque,
        load,
        side,
        ratio,
        truth: None,
        lumped_mu: f64::NAN,
        best: None,
        origin: name,
        angles: None,
        fit_gravity: false,
        motion: None,
    })
}

/// A recorded log's constant-speed windows or moving samples.
#[allow(clippy::too_many_arguments)]
fn load_log(
    path: &Path,
    args: &LogArgs,
    side_flag: Option<Side>,
    ratio: Option<f64>,
    loaded: bool,
    report: &mut serde_json::Map<String, serde_json::Value>,
    extra: &mut Vec<(&'static str, String)>,
) -> Result<Loaded, SimError> {
    let name = path.display().to_string();
    let spec0 = args.spec(side_flag, ratio, 0.0);
    if !args.compare.is_empty() {
        return Err(SimError::invalid(
            "--compare",
            "scores prediction columns in `hafc replay`; identify fits the log's own torque",
        ));
    }
    let log = args.read(path, &spec0)?;
    let side = side_of(log.side, side_flag, &name)?;
    let spec = LogSpec { side, ..spec0 };
    let (w, m) = points_from_log(&log, &spec).map_err(|e| e.in_file(path))?;
    eprintln!(
        "{name}: {} samples (median step {:.3e} s, {} segment(s): {} restart(s) of the time, {} gap(s); {} repeated time stamp(s) dropped), {} constant-speed windows",
        m.time.len(),
        m.dt,
        m.segment.last().map_or(0, |s| s + 1),
        m.restarts,
        m.gaps,
        m.duplicates,
        w.len()
    );
    let from_samples = match args.fit {
        FitFrom::Samples => true,
        FitFrom::Windows => false,
        FitFrom::Auto => !hafc_sim::runs::identify::log::windows_suffice(&w, &m),
    };
    let (w, selection) = if from_samples {
        let (p, s) = hafc_sim::runs::identify::log::sample_points(&m, &spec);
        (p, Some(s))
    } else {
        (w, None)
    };
    if let Some(s) = &selection {
        eprintln!(
            "fitting the moving samples: {} of {} used ({} slower than {:.3e} rad/s, {} within --window of a reversal), in {} speed bins",
            s.used, s.samples, s.slow, s.slowest, s.after_reversal, w.len()
        );
        report.insert(
            "samples".into(),
            serde_json::to_value(s).expect("serialisable"),
        );
    }
    let fit_gravity = args.gravity == GravityArg::Fit;
    if fit_gravity && args.dynamic {
        return Err(SimError::invalid(
            "--dynamic",
            "not with --gravity fit: fit the gravity first, then pass what it reports as --gravity G --angle-down A, so that the torque along the motion is the friction",
        ));
    }
    let angles: Option<Vec<[f64; 2]>> = w.iter().map(|x| x.gravity).collect();
    if fit_gravity && angles.is_none() {
        return Err(SimError::invalid(
            "--gravity fit",
            "needs the joint angle: the log's side (--side motor|joint, or a motor_/joint_ position column) and, on the motor side, the gear ratio (--ratio)",
        ));
    }
    report.insert(
        "segments".into(),
        serde_json::json!({"restarts": m.restarts, "gaps": m.gaps, "duplicates_dropped": m.duplicates}),
    );
    report.insert(
        "log".into(),
        serde_json::json!({"spec": spec, "windows": w}),
    );
    extra.push(("points.csv", windows_csv(&w)));
    let (v, u): (Vec<f64>, Vec<f64>) = w.iter().map(|x| (x.velocity, x.torque)).unzip();
    if loaded && spec.gravity == 0.0 {
        return Err(SimError::invalid(
            "--load-dependence",
            "a log's load is its gravity torque: give --gravity (and --angle-down) for a joint that moved through it",
        ));
    }
    Ok(Loaded {
        velocity: v,
        torque: u,
        load: loaded.then(|| w.iter().map(|x| x.load).collect()),
        side,
        ratio,
        truth: None,
        lumped_mu: f64::NAN,
        best: None,
        origin: name,
        angles,
        fit_gravity,
        motion: args.dynamic.then_some(m),
    })
}

/// The testbed's own sweep and pre-sliding experiments.
fn load_testbed(
    file: Option<&Path>,
    loaded: bool,
    seed: u64,
    report: &mut serde_json::Map<String, serde_json::Value>,
) -> Result<Loaded, SimError> {
    use identify::*;
    let tb = match file {
        Some(p) => Testbed::from_file(p)?,
        None => Testbed::default(),
    };
    let loads = if loaded {
        tb.identify.load_torques()
    } else {
        vec![0.0]
    };
    eprintln!(
        "running the velocity sweep{} and the pre-sliding ramps and steps on the testbed",
        if loaded {
            format!(" at load torques {loads:?} N m")
        } else {
            String::new()
        }
    );
    let id = identify_testbed(&tb, tb.identify, &loads, seed)?;
    println!(
        "the sweep simulated {:.0} s of motion over {} points",
        id.sweep_seconds,
        id.velocity.len()
    );
    let referred: Vec<f64> = id.load.iter().map(|l| l / tb.drive.n).collect();
    report.insert(
        "presliding".into(),
        serde_json::to_value(&id.presliding).expect("serialisable"),
    );
    print_presliding(&id.presliding);
    Ok(Loaded {
        velocity: id.velocity,
        torque: id.torque,
        load: loaded.then_some(referred),
        side: Some(Side::Motor),
        ratio: Some(tb.drive.n),
        truth: Some(tb.lumped_static_map()),
        lumped_mu: if loaded {
            tb.lumped_load_coefficient()
        } else {
            f64::NAN
        },
        best: Some(id.best),
        origin: "testbed".to_string(),
        angles: None,
        fit_gravity: false,
        motion: None,
    })
}

fn print_presliding(p: &identify::Presliding) {
    match p.sigma0 {
        Some(s) => println!("sigma0 (pre-sliding stiffness, torque ramp): {s:.4e} N m/rad"),
        None => println!(
            "sigma0: not resolved by the encoder (pre-sliding moved {:.2e} rad, one count is {:.2e} rad); sigma0 > {:.3e} N m/rad",
            p.displacement, p.resolution, p.sigma0_lower_bound
        ),
    }
    if let Some(s) = p.sigma0_steps {
        println!("sigma0 (pre-sliding stiffness, torque steps): {s:.4e} N m/rad");
    }
}

fn json<T: serde::Serialize>(x: &T) -> serde_json::Value {
    serde_json::to_value(x).expect("serialisable")
}

/// The identification's report: its source and side, the fit, the points
/// and, on the testbed, the references the fit is compared with.
#[allow(clippy::too_many_arguments)]
fn record(
    report: &mut serde_json::Map<String, serde_json::Value>,
    origin: &str,
    side: Option<Side>,
    ratio: Option<f64>,
    fit: Option<&StaticFit>,
    velocity: &[f64],
    torque: &[f64],
    load: Option<&[f64]>,
    truth: &Option<FrictionMap>,
    best: &Option<StaticFit>,
) {
    report.insert("source".into(), origin.into());
    report.insert("side".into(), json(&side));
    report.insert("ratio".into(), json(&ratio));
    report.insert("units".into(), "rad/s, N m".into());
    if let Some(f) = fit {
        report.insert("fit".into(), json(f));
    }
    let mut points = serde_json::json!({"velocity": velocity, "torque": torque});
    if let Some(l) = load {
        points["load"] = json(&l);
    }
    report.insert("points".into(), points);
    if let Some(t) = truth {
        report.insert("true_lumped_map".into(), json(t));
    }
    if let Some(b) = best {
        report.insert("best_static_map".into(), json(b));
    }
}

/// The fits of each direction into the report; a direction that could not
/// be fitted is named in `failed`, and nothing fitted at all is an error.
fn record_directions(
    report: &mut serde_json::Map<String, serde_json::Value>,
    a: &identify::Asymmetric,
    symmetric: bool,
    failed: &mut Vec<String>,
    origin: &str,
) -> Result<(), SimError> {
    for (name, r) in [("positive", &a.positive), ("negative", &a.negative)] {
        match r {
            Ok(f) => {
                print_fit(&format!("{name} direction"), f, &[]);
                report.insert(name.into(), json(f));
            }
            Err(e) => {
                println!("{name} direction: not fitted: {e}");
                report.insert(name.into(), serde_json::json!({"error": e}));
                failed.push(e.clone());
            }
        }
    }
    if !symmetric {
        failed.insert(0, "the symmetric fit (above)".into());
        if a.positive.is_err() && a.negative.is_err() {
            return Err(SimError::Invalid {
                origin: format!("{origin}: "),
                key: "identification data".into(),
                reason: format!("nothing could be fitted: {}", failed.join("; ")),
            });
        }
    }
    Ok(())
}

/// `hafc identify`.
#[allow(clippy::too_many_arguments)]
pub fn identify(
    source: Source,
    side_flag: Option<Side>,
    ratio: Option<f64>,
    asymmetric: bool,
    load_dependence: bool,
    out: PathBuf,
    seed: u64,
) -> Result<(), SimError> {
    use identify::*;
    if let Some(r) = ratio {
        if !(r.is_finite() && r > 0.0) {
            return Err(SimError::invalid("--ratio", "must be positive and finite"));
        }
    }
    let mut report = serde_json::Map::new();
    let mut extra = Vec::new();
    let Loaded {
        velocity,
        torque,
        load,
        side,
        ratio,
        truth,
        lumped_mu,
        best,
        origin,
        angles,
        fit_gravity,
        motion,
    } = load(
        &source,
        side_flag,
        ratio,
        load_dependence,
        seed,
        &mut report,
        &mut extra,
    )?;
    let in_file = |e: SimError| match &source {
        Source::Data(p) | Source::Log(p, _) => e.in_file(p),
        Source::Testbed(_) => e,
    };
    let gravity = match (&angles, fit_gravity) {
        (Some(g), true) => Gravity::Fit(g),
        (Some(g), false) => Gravity::Hint(g),
        (None, _) => Gravity::None,
    };
    let fit = fit_points(
        &velocity,
        &torque,
        load.as_deref().filter(|_| load_dependence),
        gravity,
        true,
    )
    .map_err(in_file);
    let fit = match (fit, asymmetric) {
        (Ok(f), _) => Some(f),
        (Err(e), false) => return Err(e),
        (Err(e), true) => {
            eprintln!("symmetric fit: {e}");
            None
        }
    };
    print_static(fit.as_ref(), best.as_ref(), truth.as_ref(), lumped_mu);
    let mut failed = Vec::new();
    if let (Some(m), Some(f)) = (&motion, &fit) {
        record_dynamic(&mut report, m, f, side, &mut failed);
    }
    let side_text = side.map_or("side unknown".to_string(), |s| format!("{s} side"));
    if side.is_none() {
        println!("side: not given; firmware-config refuses this map until it is known (--side motor|joint or a motor_/joint_ column)");
    }
    record(
        &mut report,
        &origin,
        side,
        ratio,
        fit.as_ref(),
        &velocity,
        &torque,
        load.as_deref(),
        &truth,
        &best,
    );
    let directions = if asymmetric {
        let a = fit_asymmetric(&velocity, &torque).map_err(in_file)?;
        record_directions(&mut report, &a, fit.is_some(), &mut failed, &origin)?;
        record_as_offset(&mut report, &a);
        Some(a)
    } else {
        None
    };
    let plot = Plot {
        velocity: &velocity,
        torque: &torque,
        load: load.as_deref(),
        truth: truth.as_ref(),
        side_text: &side_text,
    };
    write(&out, report, &extra, fit, directions, &plot)?;
    if failed.is_empty() {
        Ok(())
    } else {
        Err(SimError::Invalid {
            origin: format!("{origin}: "),
            key: if asymmetric {
                "--asymmetric"
            } else {
                "--dynamic"
            }
            .into(),
            reason: format!(
                "not everything could be fitted ({}); what was is in {}",
                failed.join("; "),
                out.join("identification.json").display()
            ),
        })
    }
}

/// The symmetric fit as printed, beside the testbed's references (the best
/// (31) at the same speeds, the lumped sums) where there are any.
fn print_static(
    fit: Option<&StaticFit>,
    best: Option<&StaticFit>,
    truth: Option<&FrictionMap>,
    lumped_mu: f64,
) {
    let mut refs = Vec::new();
    if let Some(b) = best {
        let mu = b.load.as_ref().map_or(f64::NAN, |l| l.mu);
        let name = if b.load.is_some() {
            "best (31a)"
        } else {
            "best (31)"
        };
        refs.push((name, [b.fc, b.fs, b.vs, b.sigma2, mu]));
    }
    if let Some(t) = truth {
        refs.push(("lumped sums", [t.fc, t.fs, t.vs, t.sigma2, lumped_mu]));
    }
    if let Some(f) = fit {
        print_fit("static map (31)", f, &refs);
    }
    if best.is_some() {
        println!(
            "(best (31): the fit to the plant's exact steady-state friction at the same speeds, \
             what the standard errors refer to; lumped sums: the three frictions' levels added)"
        );
        if !lumped_mu.is_nan() {
            println!(
                "(mu: per N m of the load torque against which the sweep ran; the lumped sum is per N m \
                 the joint transmits, smaller by 1 - mu of the load bearing, whose own rise the joint also carries)"
            );
        }
    }
}

/// The LuGre model fitted by output error along the log's motion `m`, into
/// the report (its refusal too, named in `failed`).
fn record_dynamic(
    report: &mut serde_json::Map<String, serde_json::Value>,
    m: &hafc_sim::runs::identify::log::Motion,
    f: &StaticFit,
    side: Option<Side>,
    failed: &mut Vec<String>,
) {
    match identify::fit_dynamic(m, f) {
        Ok(d) => {
            print_dynamic(
                &d,
                &side.map_or("side unknown".into(), |s| format!("{s} side")),
            );
            report.insert("dynamic".into(), json(&d));
        }
        Err(e) => {
            let e = e.to_string();
            eprintln!("LuGre by output error: refused: {e}");
            report.insert("dynamic".into(), serde_json::json!({"error": e}));
            failed.push(e);
        }
    }
}

/// The directions as one symmetric map with an offset, or why not, into the
/// report.
fn record_as_offset(
    report: &mut serde_json::Map<String, serde_json::Value>,
    a: &identify::Asymmetric,
) {
    match identify::as_offset(a) {
        Ok(f) => {
            print_fit("the directions as a symmetric map with an offset", &f, &[]);
            report.insert("directions_as_offset".into(), json(&f));
        }
        Err(why) => {
            println!("the directions as a symmetric map with an offset: refused: {why}");
            report.insert(
                "directions_as_offset".into(),
                serde_json::json!({"error": why}),
            );
        }
    }
}

/// What the identification's figure shows besides the fit.
struct Plot<'a> {
    velocity: &'a [f64],
    torque: &'a [f64],
    load: Option<&'a [f64]>,
    truth: Option<&'a FrictionMap>,
    side_text: &'a str,
}

/// Writes the report, its figure (the symmetric fit, else a direction's)
/// and the extra files to `out`.
fn write(
    out: &Path,
    report: serde_json::Map<String, serde_json::Value>,
    extra: &[(&'static str, String)],
    fit: Option<StaticFit>,
    directions: Option<identify::Asymmetric>,
    plot: &Plot<'_>,
) -> Result<(), SimError> {
    let shown = fit.or_else(|| directions.and_then(|a| a.positive.ok().or(a.negative.ok())));
    let Some(f) = &shown else {
        return Err(SimError::invalid(
            "identification data",
            "nothing could be fitted",
        ));
    };
    let files = hafc_sim::runs::figures::write_identification(
        out,
        &serde_json::Value::Object(report),
        &hafc_sim::runs::figures::IdentificationPlot {
            points: (plot.velocity, plot.torque),
            fit: f,
            truth: plot.truth,
            speed_axis: &format!("speed (rad/s, {})", plot.side_text),
            loads: plot.load,
        },
        extra,
    )?;
    println!("wrote {} to {}", files.join(", "), out.display());
    Ok(())
}
