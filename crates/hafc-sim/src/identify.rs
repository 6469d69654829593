//! Friction identification (section 9 of the method): the static map (31)
//! from a velocity sweep, `sigma0` from pre-sliding, and the experiments that
//! produce both on the testbed.
//!
//! ```text
//! u = [Fc + (Fs - Fc) exp(-(v/vs)^2)] sgn(v) + sigma2 v               (31)
//! ```
//!
//! # Static map
//! Nonlinear least squares (Levenberg-Marquardt) for `Fc, Fs, vs, sigma2` on
//! points `(v, u)` from both directions, started from a linear fit of the
//! fast points (`Fc`, `sigma2`) and the slowest points (`Fs`). Standard
//! errors come from `s^2 (J^T J)^-1` at the optimum, `s^2 = RSS / (m - 4)`;
//! goodness of fit is the RMS residual and `R^2`. The asymmetric option fits
//! each direction on its own.
//!
//! Data that cannot identify the model is refused, naming what is missing:
//! fewer than 8 points, points in one direction only, no slow points (the
//! slowest speed must be below a tenth of the fastest), or a fitted Stribeck
//! velocity below the slowest point (the drop was never measured).
//!
//! # Pre-sliding (`sigma0`)
//! At rest a slowly rising torque deflects the bristles before anything
//! slides: for small displacements `z` follows the motor angle and
//! `F = sigma0 z`, so the initial slope of torque over motor displacement is
//! the lumped bristle stiffness. [`presliding`] fits that slope over a ramp
//! to 10 % of the static level, in both directions, and averages them; a
//! coarse encoder that cannot resolve the displacement yields a lower bound.

use crate::error::SimError;
use crate::plant::PlantState;
use crate::sensors::SensorModel;
pub use crate::testbed::SweepSpec;
use crate::testbed::Testbed;
use hafc_core::trajectory::{Limits, Profile};
use hafc_core::{AxisConfig, CompensatorConfig, Input, Scheme};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DVector, Dyn, Owned, Vector4, U4};
use serde::{Deserialize, Serialize};

/// One fitted static map with its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StaticFit {
    /// Coulomb level, N m.
    pub fc: f64,
    /// Static level, N m.
    pub fs: f64,
    /// Stribeck velocity, rad/s.
    pub vs: f64,
    /// Viscous coefficient, N m s/rad.
    pub sigma2: f64,
    /// Standard errors of `[fc, fs, vs, sigma2]`.
    pub std_err: [f64; 4],
    /// RMS residual, N m.
    pub rms: f64,
    /// Coefficient of determination.
    pub r2: f64,
    /// Points used.
    pub points: usize,
}

impl StaticFit {
    /// The fit as the compensator takes it: `Fs` at least `Fc` and `sigma2`
    /// not negative (a noisy fit can land just outside).
    pub fn static_map(&self) -> crate::testbed::StaticMap {
        crate::testbed::StaticMap {
            fc: self.fc,
            fs: self.fs.max(self.fc),
            vs: self.vs,
            sigma2: self.sigma2.max(0.0),
        }
    }

    /// The map (31) at speed `v`.
    pub fn torque(&self, v: f64) -> f64 {
        map(&Vector4::new(self.fc, self.fs, self.vs, self.sigma2), v)
    }
}

/// (31) with (5), both hafc-core's, at the parameters
/// `p = [Fc, Fs, vs, sigma2]` the fit moves (its Jacobian below).
fn map(p: &Vector4<f64>, v: f64) -> f64 {
    let g = hafc_core::lugre::stribeck(p[0], p[1] - p[0], 1.0 / (p[2] * p[2]), v);
    hafc_core::lugre::static_map(g, p[3], v)
}

struct Problem<'a> {
    v: &'a [f64],
    u: &'a [f64],
    p: Vector4<f64>,
}

impl LeastSquaresProblem<f64, Dyn, U4> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U4>;
    type ParameterStorage = Owned<f64, U4>;

    fn set_params(&mut self, x: &Vector4<f64>) {
        self.p = *x;
    }
    fn params(&self) -> Vector4<f64> {
        self.p
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        Some(DVector::from_iterator(
            self.v.len(),
            self.v
                .iter()
                .zip(self.u)
                .map(|(&v, &u)| map(&self.p, v) - u),
        ))
    }
    fn jacobian(&self) -> Option<nalgebra::OMatrix<f64, Dyn, U4>> {
        let p = &self.p;
        let mut j = nalgebra::OMatrix::<f64, Dyn, U4>::zeros(self.v.len());
        for (i, &v) in self.v.iter().enumerate() {
            let r = v / p[2];
            let e = (-r * r).exp();
            let s = v.signum();
            j[(i, 0)] = (1.0 - e) * s;
            j[(i, 1)] = e * s;
            j[(i, 2)] = (p[1] - p[0]) * e * 2.0 * r * r / p[2] * s;
            j[(i, 3)] = v;
        }
        Some(j)
    }
}

fn bad(reason: impl Into<String>) -> SimError {
    SimError::invalid("identification data", reason)
}

/// Fits (31) to `(v, u)` points from both directions.
pub fn fit_static_map(v: &[f64], u: &[f64]) -> Result<StaticFit, SimError> {
    let (lo, hi) = check_points(v, u)?;
    fit_checked(v, u, lo, hi)
}

/// The refusals of data that cannot identify (31); returns the slowest and
/// fastest non-zero speeds.
fn check_points(v: &[f64], u: &[f64]) -> Result<(f64, f64), SimError> {
    if v.len() != u.len() {
        return Err(bad(format!(
            "{} velocities but {} torques",
            v.len(),
            u.len()
        )));
    }
    if let Some(i) = (0..v.len()).find(|&i| !v[i].is_finite() || !u[i].is_finite()) {
        return Err(bad(format!("point {i} is not finite")));
    }
    let m = v.iter().filter(|x| **x != 0.0).count();
    if m < 8 {
        return Err(bad(format!(
            "too few points: {m} at non-zero velocity, at least 8 are needed"
        )));
    }
    let pos = v.iter().filter(|x| **x > 0.0).count();
    let neg = v.iter().filter(|x| **x < 0.0).count();
    if pos == 0 || neg == 0 {
        return Err(bad(format!(
            "one direction only ({pos} positive, {neg} negative velocities): the fit needs both"
        )));
    }
    let (lo, hi) = v
        .iter()
        .filter(|x| **x != 0.0)
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| {
            (a.min(x.abs()), b.max(x.abs()))
        });
    if lo > 0.1 * hi {
        return Err(bad(format!(
            "no points near the Stribeck velocity: the slowest speed {lo:.3e} rad/s is above a tenth of the fastest {hi:.3e} rad/s"
        )));
    }
    Ok((lo, hi))
}

/// The fit itself, on data that passed [`check_points`].
fn fit_checked(v: &[f64], u: &[f64], lo: f64, hi: f64) -> Result<StaticFit, SimError> {
    let speeds: Vec<f64> = v.iter().filter(|x| **x != 0.0).map(|x| x.abs()).collect();
    let (vv, uu): (Vec<f64>, Vec<f64>) = v
        .iter()
        .zip(u)
        .filter(|(x, _)| **x != 0.0)
        .map(|(a, b)| (*a, *b))
        .unzip();
    // start: Coulomb and viscous from the faster half, static level from the slowest points
    let mut sorted = speeds.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let (mut sxx, mut sx, mut sy, mut sxy, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (&x, &y) in vv.iter().zip(&uu) {
        if x.abs() >= median {
            let (a, b) = (x.abs(), y * x.signum());
            sxx += a * a;
            sx += a;
            sy += b;
            sxy += a * b;
            n += 1.0;
        }
    }
    let det = n * sxx - sx * sx;
    let (sigma2, fc) = if det > 0.0 {
        let s2 = (n * sxy - sx * sy) / det;
        (s2.max(0.0), ((sy - s2.max(0.0) * sx) / n).max(1e-9))
    } else {
        (0.0, sy / n.max(1.0))
    };
    let slow = vv
        .iter()
        .zip(&uu)
        .filter(|(x, _)| x.abs() <= sorted[(sorted.len() / 8).max(1)])
        .map(|(x, y)| y * x.signum())
        .fold(0.0f64, f64::max);
    let p0 = Vector4::new(fc, slow.max(fc * 1.01), (lo * hi).sqrt(), sigma2);
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(200)
        .minimize(Problem {
            v: &vv,
            u: &uu,
            p: p0,
        });
    if !report.termination.was_successful() {
        return Err(bad(format!(
            "the fit did not converge ({:?})",
            report.termination
        )));
    }
    let p = problem.p;
    let res = problem.residuals().expect("finite");
    let rss = res.norm_squared();
    let mean = uu.iter().sum::<f64>() / uu.len() as f64;
    let tss: f64 = uu.iter().map(|y| (y - mean) * (y - mean)).sum();
    let j = problem.jacobian().expect("finite");
    let dof = (vv.len() as f64 - 4.0).max(1.0);
    let cov = (j.transpose() * &j).try_inverse().map(|c| c * (rss / dof));
    let std_err = match cov {
        Some(c) => [
            c[(0, 0)].sqrt(),
            c[(1, 1)].sqrt(),
            c[(2, 2)].sqrt(),
            c[(3, 3)].sqrt(),
        ],
        None => [f64::NAN; 4],
    };
    let fit = StaticFit {
        fc: p[0],
        fs: p[1],
        vs: p[2].abs(),
        sigma2: p[3],
        std_err,
        rms: (rss / vv.len() as f64).sqrt(),
        r2: 1.0 - rss / tss,
        points: vv.len(),
    };
    if fit.vs < lo {
        return Err(bad(format!(
            "no points near the Stribeck velocity: the fitted vs {:.3e} rad/s is below the slowest point {lo:.3e} rad/s",
            fit.vs
        )));
    }
    Ok(fit)
}

/// Fits each direction on its own (the negative one on `(-v, -u)`), using
/// both directions only for the checks on the data.
pub fn fit_asymmetric(v: &[f64], u: &[f64]) -> Result<(StaticFit, StaticFit), SimError> {
    check_points(v, u)?;
    let side = |sign: f64| -> Result<StaticFit, SimError> {
        // mirror the side to both directions so the symmetric model applies
        let (mut vv, mut uu) = (Vec::new(), Vec::new());
        for (&x, &y) in v.iter().zip(u) {
            if x * sign > 0.0 {
                vv.extend([x.abs(), -x.abs()]);
                uu.extend([y * sign, -y * sign]);
            }
        }
        let mut f = fit_static_map(&vv, &uu)?;
        f.points /= 2;
        Ok(f)
    };
    Ok((side(1.0)?, side(-1.0)?))
}

/// Reads `velocity,torque` pairs (rad/s, N m) from CSV text: one pair per
/// line, an optional header line, `#` comments.
pub fn read_csv(text: &str, origin: &str) -> Result<(Vec<f64>, Vec<f64>), SimError> {
    let (mut v, mut u) = (Vec::new(), Vec::new());
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        let parsed = (cols.len() == 2).then(|| (cols[0].parse::<f64>(), cols[1].parse::<f64>()));
        match parsed {
            Some((Ok(a), Ok(b))) => {
                v.push(a);
                u.push(b);
            }
            _ if i == 0
                || v.is_empty()
                    && cols.iter().any(|c| c.parse::<f64>().is_err())
                    && cols.len() == 2 => {}
            _ => {
                return Err(SimError::invalid(
                    format!("{origin} line {}", i + 1),
                    "expected two numbers: velocity (rad/s), torque (N m)",
                ))
            }
        }
    }
    Ok((v, u))
}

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

/// One point of the sweep: the testbed's controller (no compensation) holds
/// the motor at speed `v` (rad/s) over `distance` (rad, motor side); returns
/// the motor speed measured by the encoder and the torque, both averaged over
/// the middle of the constant-velocity part.
pub fn sweep_point(
    tb: &Testbed,
    v: f64,
    spec: &SweepSpec,
    seed: u64,
) -> Result<(f64, f64), SimError> {
    let dt = tb.timing.dt;
    let n = tb.drive.n;
    let plant = tb.plant();
    // No-Comp uses no friction model: the lumped map only completes the config
    let comp = tb
        .compensator_from(Scheme::NoComp, &tb.lumped_static_map())?
        .try_build()?;
    let mut cs = comp.state();
    let mut sensors = SensorModel::new(tb, seed);
    let vl = v.abs() / n;
    let lim = Limits {
        velocity: vl,
        acceleration: tb.task.acceleration,
        jerk: tb.task.jerk,
        snap: tb.task.snap,
    };
    let target = spec.distance / n * v.signum();
    let prof = Profile::try_new(0.0, target, &lim)?;
    let [t1, t2, t3, t4] = prof.durations();
    let ramp = 4.0 * t1 + 2.0 * t2 + t3;
    let (a, b) = (ramp + (0.2 * t4).max(spec.settle), ramp + 0.8 * t4);
    let mut x = PlantState::default();
    let mut u = 0.0;
    let (mut sum_u, mut count) = (0.0, 0usize);
    let (mut th_a, mut th_b, mut ta, mut tbb) = (None, 0.0, 0.0, 0.0);
    let steps = ((prof.duration() + 0.2) / dt).ceil() as usize;
    for k in 0..steps {
        let t = k as f64 * dt;
        let f = plant.forces(&x, u);
        let r = sensors.read(&x, &f);
        let out = comp.step(
            &mut cs,
            &Input {
                theta_m: r.theta_m,
                reference: prof.sample(t),
                ..Default::default()
            },
        );
        u = out.u;
        if t >= a && t <= b {
            sum_u += u;
            count += 1;
            if th_a.is_none() {
                th_a = Some(r.theta_m);
                ta = t;
            }
            th_b = r.theta_m;
            tbb = t;
        }
        plant.advance(&mut x, u, dt, tb.timing.integration());
    }
    match (th_a, count) {
        (Some(th0), c) if c > 10 && tbb > ta => Ok(((th_b - th0) / (tbb - ta), sum_u / c as f64)),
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
    let plant = tb.plant();
    let mut sensors = SensorModel::new(tb, seed);
    let res = sensors.motor_resolution();
    let mut slopes = Vec::new();
    let mut moved = 0.0f64;
    let peak = 0.1 * fs;
    for sign in [1.0, -1.0] {
        let mut x = PlantState::default();
        let steps = (2.0 / dt) as usize;
        let (mut sxx, mut sxy) = (0.0, 0.0);
        for k in 0..steps {
            let u = sign * peak * k as f64 / steps as f64;
            let f = plant.forces(&x, u);
            let r = sensors.read(&x, &f);
            // an encoder counts whole increments: the angle lies in
            // [reading, reading + one count), centred half a count above
            let th = r.theta_m + 0.5 * res;
            sxx += th * th;
            sxy += th * u;
            moved = moved.max(r.theta_m.abs());
            plant.advance(&mut x, u, dt, tb.timing.integration());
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
        let mut x = PlantState::default();
        for level in 1..=4 {
            let u = sign * 0.5 * peak * f64::from(level) / 4.0; // 1.25 % .. 5 % of fs
            let (mut sum, mut count) = (0.0, 0usize);
            for k in 0..hold {
                let f = plant.forces(&x, u);
                let r = sensors.read(&x, &f);
                if k >= hold / 2 {
                    sum += r.theta_m + 0.5 * res;
                    count += 1;
                }
                moved_steps = moved_steps.max(r.theta_m.abs());
                plant.advance(&mut x, u, dt, tb.timing.integration());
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
    fit_static_map(velocity, &torque)
}

/// The identification of a testbed: sweep points, fitted map, pre-sliding.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identification {
    /// Motor speeds measured at each sweep point, rad/s.
    pub velocity: Vec<f64>,
    /// Mean torques, N m.
    pub torque: Vec<f64>,
    /// The fit of (31).
    pub fit: StaticFit,
    /// The reference the fit is compared with: [`best_static_map`] at the
    /// measured speeds.
    pub best: StaticFit,
    /// The pre-sliding experiment.
    pub presliding: Presliding,
    /// The experiment's settings.
    pub sweep: SweepSpec,
}

/// Runs the sweep (the points in parallel on two threads) and the
/// pre-sliding ramps on the testbed, and fits.
pub fn identify_testbed(
    tb: &Testbed,
    spec: SweepSpec,
    seed: u64,
) -> Result<Identification, SimError> {
    tb.validate()?;
    spec.validate()?;
    let grid = velocity_grid(spec.slowest, spec.fastest, spec.per_direction);
    // two threads, every other point each (the grid alternates directions,
    // so both get the same mix of slow and fast points)
    let mut results: Vec<Option<Result<(f64, f64), SimError>>> =
        (0..grid.len()).map(|_| None).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..2)
            .map(|c| {
                let grid = &grid;
                s.spawn(move || {
                    (c..grid.len())
                        .step_by(2)
                        .map(|i| (i, sweep_point(tb, grid[i], &spec, seed + i as u64)))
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
    let (mut velocity, mut torque) = (Vec::new(), Vec::new());
    for r in results {
        let (v, u) = r.expect("every point ran")?;
        velocity.push(v);
        torque.push(u);
    }
    let fit = fit_static_map(&velocity, &torque)?;
    let presliding = presliding(tb, fit.fs, seed)?;
    let best = best_static_map(tb, &velocity)?;
    Ok(Identification {
        velocity,
        torque,
        fit,
        best,
        presliding,
        sweep: spec,
    })
}

/// The static map from the identification experiment on `tb` (sweep with
/// [`SweepSpec::default`], sensor seed 0), what the observers start from.
/// The identification is done once per testbed and cached for the process:
/// every run on the same testbed starts from the same identified values, as
/// on a real joint identified once. It runs on the testbed as it stands at
/// the start, before any of its events.
pub fn identified_map(tb: &Testbed) -> Result<crate::testbed::StaticMap, SimError> {
    let tb = &tb.without_events();
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    type Cache = Mutex<HashMap<String, Result<crate::testbed::StaticMap, String>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = tb.to_toml();
    let mut cache = CACHE
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    let entry = cache.entry(key).or_insert_with(|| {
        identify_testbed(tb, tb.identify, 0)
            .map(|id| id.fit.static_map())
            .map_err(|e| e.to_string())
    });
    entry
        .clone()
        .map_err(|reason| SimError::invalid("identification", reason))
}

/// The testbed's controllers as the paper builds them: initialised from the
/// friction identification on the testbed ([`identified_map`]: the velocity
/// sweep and fit of (31), run once per testbed and cached). The testbed
/// itself only assembles a configuration from a given map
/// ([`Testbed::compensator_from`], [`Testbed::axis_from`]).
impl Testbed {
    /// The compensator for `scheme`, from the identified static map.
    pub fn compensator(&self, scheme: Scheme) -> Result<CompensatorConfig<f64>, SimError> {
        self.compensator_from(scheme, &identified_map(self)?)
    }

    /// The whole controller of one joint for `scheme`, from the identified
    /// static map.
    pub fn axis(&self, scheme: Scheme) -> Result<AxisConfig<f64>, SimError> {
        self.axis_from(scheme, &identified_map(self)?)
    }
}

/// The fit of an `identification.json` that `hafc identify` wrote (its
/// `fit` entry), to build a controller from.
pub fn read_identification(path: &std::path::Path) -> Result<StaticFit, SimError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let name = path.display().to_string();
    let report: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| SimError::invalid(&name, e.to_string()))?;
    serde_json::from_value(report["fit"].clone()).map_err(|e| {
        SimError::invalid(
            format!("{name}: fit"),
            format!("not the fit of an identification ({e})"),
        )
    })
}
