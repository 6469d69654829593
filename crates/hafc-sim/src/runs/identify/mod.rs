//! Friction identification (section 9 of the method): the static map (31)
//! from a velocity sweep, `sigma0` from pre-sliding, and the experiments that
//! produce both on the testbed.
//!
//! ```text
//! u = [Fc + (Fs - Fc) exp(-(v/vs)^2)] sgn(v) + sigma2 v               (31)
//! ```
//!
//! # Static map
//! The fit of (31) to `(v, u)` points ([`fit_static_map`], in `fit.rs`)
//! stays in the physical region (`Fc >= 0`, `Fs >= Fc`, `vs > 0`,
//! `sigma2 >= 0`), reports the best optimum over that whole region, falls
//! back to Coulomb + viscous where the points do not determine the Stribeck
//! drop (and says why), and carries its diagnostics. The points come from
//! the testbed's velocity sweep below, from a points file ([`read_points`]:
//! units and side in its header) or from a recorded time series
//! ([`log`]: constant-speed windows found, gravity and inertia removed).
//! The map refers to the side its data were measured on; [`Identified`]
//! converts it to the motor side the compensator takes.
//!
//! # Pre-sliding (`sigma0`)
//! At rest a slowly rising torque deflects the bristles before anything
//! slides: for small displacements `z` follows the motor angle and
//! `F = sigma0 z`, so the initial slope of torque over motor displacement is
//! the lumped bristle stiffness. [`presliding`] fits that slope over a ramp
//! to 10 % of the static level, in both directions, and averages them; a
//! coarse encoder that cannot resolve the displacement yields a lower bound.

mod cache;
mod data;
pub mod dynamic;
mod fit;
pub mod log;

pub use cache::MapCache;
pub use data::{read_points, Points, Side};
pub use dynamic::{fit_dynamic, fit_dynamic_from, DynamicFit};
pub use fit::{
    as_offset, fit_asymmetric, fit_load_dependent, fit_points, fit_static_map, Asymmetric, Gravity,
    GravityFit, LoadDependence, Model, Offset, SpeedRange, StaticFit, EXPLAINS_LEVEL,
    GRAVITY_CORRELATION, GRAVITY_SPAN,
};

use crate::control::map::FrictionMap;
use crate::control::setup;
use crate::error::SimError;
use crate::world::rig::Rig;
pub use crate::world::testbed::IdentifySpec;
use crate::world::testbed::Testbed;
use hafc_core::trajectory::{Limits, Profile};
use hafc_core::{Input, Scheme};
use serde::Serialize;

/// The sweep's velocity grid (motor side, rad/s): log-spaced, dense near
/// zero, both directions.
pub fn velocity_grid(slowest: f64, fastest: f64, per_direction: usize) -> Vec<f64> {
    let mut g = Vec::with_capacity(2 * per_direction);
    for i in 0..per_direction {
        let x = slowest * (fastest / slowest).powf(i as f64 / (per_direction - 1).max(1) as f64);
        g.push(x);
        g.push(-x);
    }
    g
}

/// Samples between two checks for an interruption in the identification's
/// long experiments (a slow sweep point simulates minutes; 100 samples take
/// well under a millisecond to compute).
const INTERRUPT_CHECK: usize = 100;

/// What one point of the sweep measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepPoint {
    /// The motor speed the encoder measured, rad/s.
    pub velocity: f64,
    /// The mean friction torque, N m.
    pub torque: f64,
    /// The motion simulated, s.
    pub seconds: f64,
}

/// One point of the sweep: the testbed's controller (no compensation) holds
/// the motor at speed `v` (rad/s) over `distance` (rad, motor side) while
/// the joint holds the external load torque `load` (N m, load side; 0: the
/// unloaded sweep); returns the motor speed measured by the encoder and the
/// friction torque, the motor torque less the load's `load / N`, both
/// averaged over the middle of the constant-velocity part. The drive knows
/// the load it holds, as a rig's load motor reports it: the controller gets
/// `load / N` as torque feed-forward, and the joint starts deflected under
/// it.
pub fn sweep_point(
    tb: &Testbed,
    v: f64,
    spec: &IdentifySpec,
    load: f64,
    seed: u64,
) -> Result<SweepPoint, SimError> {
    let dt = tb.timing.dt;
    let n = tb.drive.n;
    // No-Comp uses no friction model: the lumped map only completes the config
    let comp = setup::compensator(tb, Scheme::NoComp, &tb.lumped_static_map())?.try_build()?;
    let mut cs = comp.state();
    let mut rig = Rig::new(tb, seed);
    rig.rest_loaded(load);
    let held = load / n;
    let vl = v.abs() / n;
    let lim = Limits {
        velocity: vl,
        acceleration: tb.task.acceleration,
        jerk: tb.task.jerk,
        snap: tb.task.snap,
    };
    let distance = if spec.duration > 0.0 {
        spec.distance.min(v.abs() * spec.duration)
    } else {
        spec.distance
    };
    let target = distance / n * v.signum();
    let prof = Profile::try_new(0.0, target, &lim)?;
    let [t1, t2, t3, t4] = prof.durations();
    let ramp = 4.0 * t1 + 2.0 * t2 + t3;
    let (a, b) = (ramp + (0.2 * t4).max(spec.settle), ramp + 0.8 * t4);
    let (mut sum_u, mut count) = (0.0, 0usize);
    let (mut th_a, mut th_b, mut ta, mut tbb) = (None, 0.0, 0.0, 0.0);
    let steps = ((prof.duration() + 0.2) / dt).ceil() as usize;
    for k in 0..steps {
        // a slow point simulates minutes: stop within a fraction of a
        // second of an interruption
        if k % INTERRUPT_CHECK == 0 {
            crate::output::check_interrupt()?;
        }
        let t = k as f64 * dt;
        let r = rig.read();
        let out = comp.step(
            &mut cs,
            &Input {
                theta_m: r.encoder_m,
                reference: prof.sample(t),
                torque_feedforward: held,
                joint_torque: None,
                ..Default::default()
            },
        );
        let u = rig.actuate(out.u) - held;
        if t >= a && t <= b {
            sum_u += u;
            count += 1;
            if th_a.is_none() {
                th_a = Some(r.encoder_m);
                ta = t;
            }
            th_b = r.encoder_m;
            tbb = t;
        }
        rig.advance();
    }
    match (th_a, count) {
        (Some(th0), c) if c > 10 && tbb > ta => Ok(SweepPoint {
            velocity: (th_b - th0) / (tbb - ta),
            torque: sum_u / c as f64,
            seconds: steps as f64 * dt,
        }),
        _ => Err(SimError::invalid(
            "identify.distance",
            "too short for a constant-velocity part (after identify.settle) at this speed",
        )),
    }
}

/// What the pre-sliding experiment found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Presliding {
    /// Lumped bristle stiffness from the initial slope, N m/rad, when the
    /// encoder resolved the pre-sliding displacement.
    pub sigma0: Option<f64>,
    /// Largest displacement seen before 30 % of the static level, rad.
    pub displacement: f64,
    /// Encoder resolution, rad.
    pub resolution: f64,
    /// Lower bound on the stiffness: the ramp's peak torque over the largest
    /// displacement the encoder could have missed (reading plus one count).
    pub sigma0_lower_bound: f64,
    /// Lumped bristle stiffness from the small torque steps, N m/rad, when
    /// the encoder resolved their displacements.
    pub sigma0_steps: Option<f64>,
    /// The steps: torque, N m, and settled encoder angle, rad.
    pub steps: Vec<[f64; 2]>,
}

/// The pre-sliding experiments, open loop from rest, in each direction, at
/// torques up to 10 % of the static level `fs` (small enough that the
/// bristles stay in their linear range, `sigma0 z << g`):
///
/// - a slow torque ramp over 2 s: the stiffness is the slope of torque over
///   encoder angle (least squares through the origin), averaged over the
///   directions;
/// - small torque steps (1.25, 2.5, 3.75 and 5 % of `fs`, each held 0.5 s):
///   the stiffness is the slope of the step torques over the settled angles
///   (mean over the last half of each hold), again through the origin. The
///   steps stop at half the ramp's peak because each overshoots (the
///   bristles' damping ratio on the motor inertia is about 0.14), carrying
///   the bristles further into their nonlinear range than the settled angle
///   shows.
///
/// Either is reported when the encoder moved by at least 5 counts; otherwise
/// only a lower bound is known, the case of a coarse motor encoder. Angles
/// are read half a count above the encoder's reading (the centre of the
/// interval the true angle lies in).
pub fn presliding(tb: &Testbed, fs: f64, seed: u64) -> Result<Presliding, SimError> {
    let dt = tb.timing.dt;
    let mut rig = Rig::new(tb, seed);
    let res = rig.motor_resolution();
    let mut slopes = Vec::new();
    let mut moved = 0.0f64;
    let peak = 0.1 * fs;
    for sign in [1.0, -1.0] {
        crate::output::check_interrupt()?;
        rig.rest();
        let steps = (2.0 / dt) as usize;
        let (mut sxx, mut sxy) = (0.0, 0.0);
        for k in 0..steps {
            let u = rig.actuate(sign * peak * k as f64 / steps as f64);
            let r = rig.read();
            // an encoder counts whole increments: the angle lies in
            // [reading, reading + one count), centred half a count above
            let th = r.encoder_m + 0.5 * res;
            sxx += th * th;
            sxy += th * u;
            moved = moved.max(r.encoder_m.abs());
            rig.advance();
        }
        if sxx > 0.0 {
            slopes.push(sxy / sxx);
        }
    }
    let resolved = moved >= 5.0 * res && slopes.len() == 2;

    let hold = (0.5 / dt) as usize;
    let mut steps = Vec::new();
    let mut moved_steps = 0.0f64;
    for sign in [1.0, -1.0] {
        rig.rest();
        for level in 1..=4 {
            let u = sign * 0.5 * peak * f64::from(level) / 4.0; // 1.25 % .. 5 % of fs
            let (mut sum, mut count) = (0.0, 0usize);
            for k in 0..hold {
                rig.actuate(u);
                let r = rig.read();
                if k >= hold / 2 {
                    sum += r.encoder_m + 0.5 * res;
                    count += 1;
                }
                moved_steps = moved_steps.max(r.encoder_m.abs());
                rig.advance();
            }
            steps.push([u, sum / count.max(1) as f64]);
        }
    }
    let (suu, sth) = steps
        .iter()
        .fold((0.0, 0.0), |(a, b), [u, th]| (a + u * th, b + th * th));
    let steps_resolved = moved_steps >= 5.0 * res && sth > 0.0;
    Ok(Presliding {
        sigma0: resolved.then(|| 0.5 * (slopes[0] + slopes[1])),
        displacement: moved,
        resolution: res,
        sigma0_lower_bound: peak / (moved + res),
        sigma0_steps: steps_resolved.then(|| suu / sth),
        steps,
    })
}

/// The best (31) for the testbed at the speeds `velocity`: the fit to its
/// exact steady-state friction there ([`Testbed::steady_friction`]), what a
/// noise-free, fully settled sweep at those speeds would identify. Where
/// the plant's friction is of the form (31) these are its parameters; the
/// default testbed's is a sum of three Stribeck curves, which (31) can only
/// approximate, and this is the approximation the identification estimates:
/// its standard errors are to be read against these values, not against the
/// lumped sums of [`Testbed::lumped_static_map`].
pub fn best_static_map(tb: &Testbed, velocity: &[f64]) -> Result<StaticFit, SimError> {
    let torque: Vec<f64> = velocity.iter().map(|&v| tb.steady_friction(v)).collect();
    fit_points(velocity, &torque, None, Gravity::None, tb.identify.offset)
}

/// The best (31a) for the testbed at the speeds `velocity` and external load
/// torques `load` (N m, load side): [`best_static_map`] with the loaded
/// sweeps, from [`Testbed::steady_friction_loaded`].
pub fn best_load_dependent(
    tb: &Testbed,
    velocity: &[f64],
    load: &[f64],
) -> Result<StaticFit, SimError> {
    let torque: Vec<f64> = velocity
        .iter()
        .zip(load)
        .map(|(&v, &l)| tb.steady_friction_loaded(v, l))
        .collect();
    let referred: Vec<f64> = load.iter().map(|l| l / tb.drive.n).collect();
    fit_points(
        velocity,
        &torque,
        Some(&referred),
        Gravity::None,
        tb.identify.offset,
    )
}

/// The identification of a testbed: sweep points, fitted map, pre-sliding.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identification {
    /// Motor speeds measured at each sweep point, rad/s.
    pub velocity: Vec<f64>,
    /// Mean friction torques (the load's share removed), N m.
    pub torque: Vec<f64>,
    /// The external load torque each point was measured against, N m, load
    /// side, signed as it acts (`T sgn(v)`; all 0 for the unloaded sweep).
    pub load: Vec<f64>,
    /// The fit of (31), or of (31a) where the sweep was repeated at several
    /// load torques.
    pub fit: StaticFit,
    /// The reference the fit is compared with: [`best_static_map`] (or
    /// [`best_load_dependent`]) at the measured speeds.
    pub best: StaticFit,
    /// The pre-sliding experiment.
    pub presliding: Presliding,
    /// The motion the sweep simulated, s (the sum over its points).
    pub sweep_seconds: f64,
    /// The experiment's settings.
    pub sweep: IdentifySpec,
}

/// Runs the sweep (the points in parallel on two threads) against each
/// external load torque of `loads` (N m, load side; `&[0.0]`: the unloaded
/// sweep) and the pre-sliding ramps on the testbed, and fits (31), or (31a)
/// where `loads` has several levels ([`IdentifySpec::load_torques`]).
///
/// The load opposes each point's motion, as a dynamometer's load motor in
/// torque control (or a brake) does: `tau_e = T sgn(v)`. Then the joint
/// transmits `|tau_j| = T + |f_l|` in both directions and (31a), with
/// `|tau_l| = T`, is the plant's steady state exactly (the load bearing's
/// own `mu |f_l|` is a Coulomb level, as at `T = 0`). A load of constant
/// direction (a weight) would add `f_l` to the carried torque one way and
/// subtract it the other, which no odd map takes.
pub fn identify_testbed(
    tb: &Testbed,
    spec: IdentifySpec,
    loads: &[f64],
    seed: u64,
) -> Result<Identification, SimError> {
    tb.validate()?;
    spec.validate()?;
    if let Some(l) = loads.iter().find(|l| !l.is_finite()) {
        return Err(SimError::invalid(
            "load torque",
            format!("not finite ({})", crate::error::eng(*l)),
        ));
    }
    let speeds = velocity_grid(spec.slowest, spec.fastest, spec.per_direction);
    // each load's sweep in turn; a point's seed is its index in the grid
    // of the unloaded sweep, so that sweep is the same as without loads
    let grid: Vec<(f64, f64, u64)> = loads
        .iter()
        .enumerate()
        .flat_map(|(j, &l)| {
            let base = (j * speeds.len()) as u64;
            speeds
                .iter()
                .enumerate()
                .map(move |(i, &v)| (v, l * v.signum(), base + i as u64))
        })
        .collect();
    // two threads, every other point each (the grid alternates directions,
    // so both get the same mix of slow and fast points)
    let mut results: Vec<Option<Result<SweepPoint, SimError>>> =
        (0..grid.len()).map(|_| None).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..2)
            .map(|c| {
                let grid = &grid;
                s.spawn(move || {
                    (c..grid.len())
                        .step_by(2)
                        .map(|i| {
                            let (v, l, k) = grid[i];
                            (i, sweep_point(tb, v, &spec, l, seed + k))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            for (i, r) in h.join().expect("no panics") {
                results[i] = Some(r);
            }
        }
    });
    let (mut velocity, mut torque, mut seconds) = (Vec::new(), Vec::new(), 0.0);
    for r in results {
        let p = r.expect("every point ran")?;
        velocity.push(p.velocity);
        torque.push(p.torque);
        seconds += p.seconds;
    }
    let load: Vec<f64> = grid.iter().map(|g| g.1).collect();
    let loaded = load.iter().any(|&l| l != load[0]);
    let (fit, best) = if loaded {
        let referred: Vec<f64> = load.iter().map(|l| l / tb.drive.n).collect();
        (
            fit_points(
                &velocity,
                &torque,
                Some(&referred),
                Gravity::None,
                spec.offset,
            )?,
            best_load_dependent(tb, &velocity, &load)?,
        )
    } else {
        (
            fit_points(&velocity, &torque, None, Gravity::None, spec.offset)?,
            best_static_map(tb, &velocity)?,
        )
    };
    let presliding = presliding(tb, fit.fs, seed)?;
    Ok(Identification {
        velocity,
        torque,
        load,
        fit,
        best,
        presliding,
        sweep_seconds: seconds,
        sweep: spec,
    })
}

/// The friction map the observers start from: the identification
/// experiment on `tb` (sweep with `tb.identify`, sensor seed 0) as it stands
/// at the start, before any of its events, fitted. Runs the experiments at
/// each call; a caller that builds many controllers for one testbed
/// identifies once and passes the map on ([`crate::runs::identify::MapCache`]).
pub fn identify_map(tb: &Testbed) -> Result<FrictionMap, SimError> {
    let tb = &tb.without_events();
    Ok(identify_testbed(tb, tb.identify, &[0.0], 0)?
        .fit
        .static_map())
}

/// What an `identification.json` of `hafc identify` holds for a
/// controller: the fit, and the side of the reducer it refers to.
#[derive(Debug, Clone, PartialEq)]
pub struct Identified {
    /// The fit of (31) (its `fit` entry).
    pub fit: StaticFit,
    /// The side its data were measured on (`None`: not recorded).
    pub side: Option<Side>,
    /// The gear ratio recorded with it, if any.
    pub ratio: Option<f64>,
    /// The file, for messages.
    pub origin: String,
}

impl Identified {
    /// The map referred to the motor side for a joint of gear ratio `n`,
    /// checked, never altered: a joint-side map `(v_j, tau_j)` becomes
    /// `Fc / N`, `Fs / N`, `vs N`, `sigma2 / N^2` (an ideal reducer: `v_m =
    /// N v_j`, `tau_m = tau_j / N`). Refused: an unknown side, a recorded
    /// ratio other than `n`, and a map the compensator cannot start from
    /// (`Fc = 0`, or one outside the physical region, as a file edited by
    /// hand can be).
    pub fn motor_map(&self, n: f64) -> Result<FrictionMap, SimError> {
        let o = &self.origin;
        let err = |key: &str, reason: String| SimError::invalid(format!("{o}: {key}"), reason);
        let m = self.fit.static_map();
        let checks = [
            ("fc", m.fc.is_finite() && m.fc > 0.0, "must be positive: the observer's g(v) needs a Coulomb level (a fit with Fc at its bound 0 cannot initialise it)"),
            ("fs", m.fs.is_finite() && m.fs >= m.fc, "must be at least fc"),
            ("vs", m.vs.is_finite() && m.vs > 0.0, "must be positive"),
            ("sigma2", m.sigma2.is_finite() && m.sigma2 >= 0.0, "must not be negative"),
        ];
        for (key, ok, reason) in checks {
            if !ok {
                return Err(err(&format!("fit.{key}"), reason.into()));
            }
        }
        if let Some(r) = self.ratio {
            if (r - n).abs() > 1e-9 * n {
                return Err(err(
                    "ratio",
                    format!(
                        "the map was identified with gear ratio {}, the testbed has drive.n = {}",
                        crate::error::eng(r),
                        crate::error::eng(n)
                    ),
                ));
            }
        }
        match self.side {
            Some(Side::Motor) => Ok(m),
            Some(Side::Joint) => Ok(FrictionMap {
                fc: m.fc / n,
                fs: m.fs / n,
                vs: m.vs * n,
                sigma2: m.sigma2 / (n * n),
                offset: m.offset / n,
            }),
            None => Err(err(
                "side",
                "not recorded: the map could be of the motor or the joint side (identify with --side motor|joint, or name the side in the data's header)".into(),
            )),
        }
    }
}

/// Reads an `identification.json` that `hafc identify` wrote.
pub fn read_identification(path: &std::path::Path) -> Result<Identified, SimError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let name = path.display().to_string();
    let report: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| SimError::invalid(&name, e.to_string()))?;
    // a symmetric fit, else the directions' as a symmetric map with an
    // offset (`identify --asymmetric`), where they are one
    let entry = match (&report["fit"], &report["directions_as_offset"]) {
        (serde_json::Value::Null, serde_json::Value::Null) => &report["fit"],
        (serde_json::Value::Null, d) => {
            if let Some(why) = d["error"].as_str() {
                return Err(SimError::invalid(
                    format!("{name}: directions_as_offset"),
                    format!("the identification holds the directions' fits only: {why}"),
                ));
            }
            d
        }
        (f, _) => f,
    };
    let fit = serde_json::from_value(entry.clone()).map_err(|e| {
        SimError::invalid(
            format!("{name}: fit"),
            format!("not the fit of an identification ({e})"),
        )
    })?;
    let side = match &report["side"] {
        serde_json::Value::Null => None,
        v => Some(serde_json::from_value(v.clone()).map_err(|e| {
            SimError::invalid(
                format!("{name}: side"),
                format!("expected \"motor\" or \"joint\" ({e})"),
            )
        })?),
    };
    Ok(Identified {
        fit,
        side,
        ratio: report["ratio"].as_f64(),
        origin: name,
    })
}
