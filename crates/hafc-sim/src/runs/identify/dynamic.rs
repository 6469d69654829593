//! The dynamic friction model identified by output error: the standard
//! LuGre model, (4)-(6) with `beta = sigma0`, simulated along a log's
//! recorded motion, its `sigma0` and `sigma1` fitted (with the static map
//! (31) and its offset (31b) refitted jointly) by minimising the error of
//! the simulated torque against the log's friction torque at every sample.
//!
//! # The simulation
//! The bristle state is advanced between two samples by the exact step of
//! (4) (hafc-core's [`hafc_core::lugre::exact_step`]) at the mean of the two
//! samples' smoothed speeds, over the actual time step (irregular stamps
//! are taken as they are). The relaxation of (4) depends on the displacement
//! (`sigma0 |v| dt / g`), so this is exact wherever the speed is linear
//! over a step. At the start of each segment the state is the steady state
//! of the speed there (zero at rest): what came before is not in the log.
//! The torque at a sample is (6), `sigma0 z + sigma1 z' + sigma2 v`, plus the
//! offset `b`.
//!
//! # The fit
//! Levenberg-Marquardt over `ln sigma0` (positive by construction), `sigma1`
//! and the static map's parameters (those the static fit determined:
//! `Fc, Fs, vs, sigma2` for the whole map, and `b` where the static fit
//! kept one; where the static fit fell back to Coulomb + viscous, that form
//! `Fc, sigma2` too, the lower AICc kept), started from the static fit and `sigma0` at the pre-sliding displacement of a tenth of the
//! median displacement per sample. The Jacobian is central differences of
//! the simulation. Standard errors from the Jacobian at the optimum,
//! `s^2 (J^T J)^-1`, assume uncorrelated residuals; a log's residuals are
//! correlated where the model misses a slow effect, and the errors are then
//! optimistic (said beside them).
//!
//! `sigma0` is searched between the stiffness whose pre-sliding displacement
//! `Fs / sigma0` is [`MAX_PRESLIDING`] of the range the joint moved and the
//! one whose transient ends within a thousandth of the median displacement
//! per sample. Refused, with the reason, where `sigma0` is driven to the
//! soft end (the fit would use the bristles to carry a torque the model
//! does not have: an inertia or gravity torque left in the log), and where
//! the data do not excite pre-sliding:
//! - fewer than [`MIN_TRANSIENT`] samples lie within the fitted pre-sliding
//!   displacement `3 Fs / sigma0` after a reversal (the transient passes
//!   between samples, or there are no reversals);
//! - `sigma0` ends on a bound of its search, or its relative standard error
//!   exceeds [`MAX_RELATIVE_ERROR`];
//! - inside those transients the model lowers the static map's RMS error by
//!   less than [`MIN_GAIN`] (a fit that explains nothing the static map
//!   does not).
//!
//! Not separated: a torque the log still carries that peaks at each
//! reversal, as the inertia torque `J a` of a periodic motion does, is
//! partly taken for pre-sliding; subtract it first (`--inertia`).
//!
//! `sigma1` (the bristle damping, seen only in the transient) is kept
//! where it is positive and determined (relative standard error at most
//! [`MAX_RELATIVE_ERROR`]); otherwise it is 0 and the fit is repeated
//! without it (section 9: it "often cannot be identified"), with the reason.
//! A joint fit that leaves the physical region (`Fc < 0`, `Fs < Fc`, `vs <=
//! 0`, `sigma2 < 0`) is repeated with the static map held at the static fit.

use super::log::Motion;
use super::{Model, StaticFit};
use crate::control::map::FrictionMap;
use crate::error::SimError;
use hafc_core::lugre::{exact_step, friction_and_rate, stribeck, Sigma};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};
use serde::{Deserialize, Serialize};

/// Fewest samples inside a pre-sliding transient for `sigma0` to be
/// identified.
pub const MIN_TRANSIENT: usize = 20;

/// Largest pre-sliding displacement `Fs / sigma0`, as a share of the range
/// the joint moved over the log: softer "bristles" would be a torque the
/// model does not carry (an inertia or gravity torque), not pre-sliding.
pub const MAX_PRESLIDING: f64 = 0.01;

/// The least share by which the model must lower the RMS error of the
/// static map inside the pre-sliding transients, for `sigma0` to count as
/// identified.
pub const MIN_GAIN: f64 = 0.2;

/// Largest relative standard error of a kept `sigma0` or `sigma1`.
pub const MAX_RELATIVE_ERROR: f64 = 0.5;

/// The output-error fit of the LuGre model ([module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DynamicFit {
    /// Bristle stiffness `sigma0`, N m/rad (the log's side).
    pub sigma0: f64,
    /// Bristle damping `sigma1`, N m s/rad (0 where not determined).
    pub sigma1: f64,
    /// Standard errors of `sigma0` and `sigma1` (`None`: not estimated).
    pub std_err: [Option<f64>; 2],
    /// Correlation of the `sigma0` and `sigma1` estimates.
    pub correlation: Option<f64>,
    /// Why `sigma1` is 0, where it is.
    pub sigma1_reason: Option<String>,
    /// The static map refitted with them (or held, `map_held`).
    pub map: FrictionMap,
    /// Whether the static map was held at the static fit (a joint fit left
    /// the physical region).
    pub map_held: bool,
    /// RMS of the simulated torque's error over the log, N m.
    pub rms: f64,
    /// RMS of the static fit's (31) error on the same samples, N m.
    pub rms_static: f64,
    /// Samples compared.
    pub samples: usize,
    /// Reversals of the velocity in the log.
    pub reversals: usize,
    /// Samples within the fitted pre-sliding displacement `3 Fs / sigma0`
    /// after a reversal: those that determine `sigma0`.
    pub transient_samples: usize,
    /// RMS error inside those transients of the static map and of the
    /// model, N m.
    pub rms_transient: [f64; 2],
}

/// The parameters the fit moves, and which of them are free.
#[derive(Debug, Clone, Copy)]
struct Layout {
    /// `sigma1` free.
    sigma1: bool,
    /// The static map free, with the whole map (`Fs`, `vs`) or `Fc = Fs`.
    map: Option<Model>,
    /// The offset free.
    offset: bool,
}

/// The full parameter set of the simulated model.
#[derive(Debug, Clone, Copy)]
struct Params {
    sigma0: f64,
    sigma1: f64,
    map: FrictionMap,
}

impl Layout {
    fn pack(&self, m: &Params) -> Vec<f64> {
        let mut x = vec![m.sigma0.ln()];
        if self.sigma1 {
            x.push(m.sigma1);
        }
        match self.map {
            Some(Model::Stribeck) => x.extend([m.map.fc, m.map.fs, m.map.vs, m.map.sigma2]),
            Some(Model::CoulombViscous) => x.extend([m.map.fc, m.map.sigma2]),
            None => {}
        }
        if self.offset {
            x.push(m.map.offset);
        }
        x
    }

    fn unpack(&self, x: &[f64], base: &Params, ln_bounds: [f64; 2]) -> Params {
        let mut m = *base;
        let mut it = x.iter().copied();
        m.sigma0 = it
            .next()
            .unwrap_or(0.0)
            .clamp(ln_bounds[0], ln_bounds[1])
            .exp();
        if self.sigma1 {
            m.sigma1 = it.next().unwrap_or(0.0);
        }
        match self.map {
            Some(Model::Stribeck) => {
                m.map.fc = it.next().unwrap_or(0.0);
                m.map.fs = it.next().unwrap_or(0.0);
                m.map.vs = it.next().unwrap_or(1.0).abs();
                m.map.sigma2 = it.next().unwrap_or(0.0);
            }
            Some(Model::CoulombViscous) => {
                m.map.fc = it.next().unwrap_or(0.0);
                m.map.fs = m.map.fc;
                m.map.sigma2 = it.next().unwrap_or(0.0);
            }
            None => {}
        }
        if self.offset {
            m.map.offset = it.next().unwrap_or(0.0);
        }
        m
    }
}

/// The LuGre model's torque at every sample of `m` (module docs, "The
/// simulation").
fn simulate(m: &Motion, p: &Params) -> Vec<f64> {
    let map = &p.map;
    let (dfs, inv_vs2) = (map.fs - map.fc, 1.0 / (map.vs * map.vs));
    let g = |v: f64| stribeck(map.fc, dfs, inv_vs2, v).max(1e-300);
    let (beta, inv_beta) = (p.sigma0, 1.0 / p.sigma0);
    let s = Sigma {
        sigma0: p.sigma0,
        sigma1: p.sigma1,
        sigma2: map.sigma2,
    };
    let mut z = 0.0;
    (0..m.time.len())
        .map(|k| {
            let v = m.velocity[k];
            if k == 0 || m.segment[k] != m.segment[k - 1] {
                z = v.signum() * g(v) * inv_beta * f64::from(u8::from(v != 0.0));
            } else {
                let vm = 0.5 * (m.velocity[k - 1] + v);
                let st = exact_step(beta, inv_beta, g(vm), vm, m.time[k] - m.time[k - 1]);
                z = st.z_ss + st.decay * (z - st.z_ss);
            }
            friction_and_rate(&s, beta, g(v), v, z).0 + map.offset
        })
        .collect()
}

struct Problem<'a> {
    m: &'a Motion,
    layout: Layout,
    base: Params,
    ln_bounds: [f64; 2],
    x: DVector<f64>,
    /// Each parameter's magnitude, for the difference steps.
    scale: Vec<f64>,
}

impl Problem<'_> {
    fn residuals_at(&self, x: &[f64]) -> Vec<f64> {
        let p = self.layout.unpack(x, &self.base, self.ln_bounds);
        simulate(self.m, &p)
            .iter()
            .zip(&self.m.friction)
            .map(|(f, y)| f - y)
            .collect()
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }
    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        let r = self.residuals_at(self.x.as_slice());
        r.iter()
            .all(|x| x.is_finite())
            .then(|| DVector::from_vec(r))
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let (n, p) = (self.m.time.len(), self.x.len());
        let mut j = DMatrix::zeros(n, p);
        for c in 0..p {
            let h = 1e-6 * self.x[c].abs().max(self.scale[c]);
            let mut up = self.x.as_slice().to_vec();
            let mut down = up.clone();
            up[c] += h;
            down[c] -= h;
            let (a, b) = (self.residuals_at(&up), self.residuals_at(&down));
            for i in 0..n {
                j[(i, c)] = (a[i] - b[i]) / (2.0 * h);
            }
        }
        j.iter().all(|x| x.is_finite()).then_some(j)
    }
}

/// A run's model, RSS, covariance and convergence ([`run`]).
type Run = (Params, f64, Option<DMatrix<f64>>, bool);

/// One Levenberg-Marquardt run: the model, the RSS, the covariance of the
/// free parameters (`None`: singular) and whether it converged.
fn run(m: &Motion, layout: Layout, start: Params, ln_bounds: [f64; 2]) -> Run {
    let x0 = DVector::from_vec(layout.pack(&start));
    // a parameter at 0 (sigma1, an offset) steps by a thousandth of the
    // static level's scale: Fs, or Fs over the fastest speed for a damping
    let fastest = m
        .velocity
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(1e-9);
    let typical = Params {
        sigma0: 1.0,
        sigma1: start.map.fs / fastest,
        map: FrictionMap {
            fc: start.map.fs,
            fs: start.map.fs,
            vs: start.map.vs,
            sigma2: start.map.fs / fastest,
            offset: start.map.fs,
        },
    };
    let scale = layout
        .pack(&typical)
        .iter()
        .enumerate()
        .map(|(i, x)| {
            if i == 0 {
                1.0
            } else {
                1e-3 * x.abs().max(1e-12)
            }
        })
        .collect();
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(60)
        .minimize(Problem {
            m,
            layout,
            base: start,
            ln_bounds,
            x: x0,
            scale,
        });
    let model = layout.unpack(problem.x.as_slice(), &start, ln_bounds);
    let r = problem.residuals_at(problem.x.as_slice());
    let rss: f64 = r.iter().map(|e| e * e).sum();
    let dof = (r.len() as f64 - problem.x.len() as f64).max(1.0);
    let cov = problem.jacobian().and_then(|j| {
        let jtj = j.transpose() * &j;
        jtj.try_inverse().map(|inv| inv * (rss / dof))
    });
    (model, rss, cov, report.termination.was_successful())
}

fn physical(f: &FrictionMap) -> bool {
    [f.fc, f.fs, f.vs, f.sigma2].iter().all(|x| x.is_finite())
        && f.fc >= 0.0
        && f.fs >= f.fc
        && f.vs > 0.0
        && f.sigma2 >= 0.0
}

fn refuse(reason: String) -> SimError {
    SimError::invalid("dynamic fit", reason)
}

/// Fits `sigma0` and `sigma1` of the LuGre model by output error along the
/// motion `m`, from the static fit `stat` of the same log ([module
/// docs](self)).
pub fn fit_dynamic(m: &Motion, stat: &StaticFit) -> Result<DynamicFit, SimError> {
    fit_dynamic_from(m, &stat.static_map(), stat.model)
}

/// The span of `sigma0`'s search, from what the log holds.
struct Search {
    /// `ln sigma0` at the soft and the stiff end.
    ln_bounds: [f64; 2],
    /// The range the joint moved, rad.
    range: f64,
    /// Reversals of the velocity.
    reversals: usize,
    /// The median displacement per sample, rad.
    per_sample: f64,
}

/// `|v| dt` between samples `k - 1` and `k` (trapezoidal), rad.
fn displacement(m: &Motion, k: usize) -> f64 {
    (0.5 * (m.velocity[k] + m.velocity[k - 1]) * (m.time[k] - m.time[k - 1])).abs()
}

/// Refuses a log the fit cannot start on; else the span of the search
/// (module docs).
fn search(m: &Motion, map: &FrictionMap) -> Result<Search, SimError> {
    let n = m.time.len();
    if n < 3 * MIN_TRANSIENT {
        return Err(refuse(format!(
            "{n} samples: at least {} are needed",
            3 * MIN_TRANSIENT
        )));
    }
    if !(physical(map) && map.fs > 0.0) {
        return Err(refuse(
            "the static fit has no friction level (Fs = 0) for the bristles to carry".into(),
        ));
    }
    let same = |k: usize| m.segment[k] == m.segment[k - 1];
    let mut steps: Vec<f64> = (1..n)
        .filter(|&k| same(k))
        .map(|k| displacement(m, k))
        .filter(|d| *d > 0.0)
        .collect();
    if steps.is_empty() {
        return Err(refuse("the log does not move".into()));
    }
    steps.sort_by(f64::total_cmp);
    let per_sample = steps[steps.len() / 2];
    let (lo, hi) = m
        .position
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let range = (hi - lo).max(per_sample);
    let reversals = (1..n)
        .filter(|&k| same(k) && m.velocity[k] * m.velocity[k - 1] < 0.0)
        .count();
    if reversals == 0 {
        return Err(refuse(
            "the velocity never reverses: no pre-sliding to fit (sigma0 and sigma1 show only after a reversal)".into(),
        ));
    }
    Ok(Search {
        ln_bounds: [
            (map.fs / (MAX_PRESLIDING * range)).ln(),
            (map.fs / (1e-3 * per_sample)).ln(),
        ],
        range,
        reversals,
        per_sample,
    })
}

/// The fit with `sigma1` free or not: the lower AICc of the map's forms
/// (the whole map always tried, started a quarter above `Fc`, since the
/// samples after a reversal, which the static fit leaves out, can show the
/// Stribeck drop), or the map held where neither stays physical (the
/// `bool`).
fn best_fit(
    m: &Motion,
    start: Params,
    model: Model,
    ln_bounds: [f64; 2],
    sigma1: bool,
) -> (Layout, Run, bool) {
    let n = m.time.len() as f64;
    let whole = Params {
        map: FrictionMap {
            fs: start.map.fs.max(1.25 * start.map.fc),
            ..start.map
        },
        ..start
    };
    let offset = start.map.offset != 0.0;
    let mut best: Option<(Layout, Run, f64)> = None;
    for (form, from) in [(Model::Stribeck, whole), (Model::CoulombViscous, start)] {
        if form == Model::CoulombViscous && model == Model::Stribeck {
            continue;
        }
        let layout = Layout {
            sigma1,
            map: Some(form),
            offset,
        };
        let r = run(m, layout, from, ln_bounds);
        if !(physical(&r.0.map) && r.3) {
            continue;
        }
        let k = layout.pack(&r.0).len() as f64;
        let aic = n * (r.1 / n).ln() + 2.0 * k;
        if best.as_ref().is_none_or(|b| aic < b.2) {
            best = Some((layout, r, aic));
        }
    }
    match best {
        Some((layout, r, _)) => (layout, r, false),
        None => {
            let held = Layout {
                sigma1,
                map: None,
                offset: false,
            };
            (held, run(m, held, start, ln_bounds), true)
        }
    }
}

/// The standard error of free parameter `i` from the covariance.
fn std_err(cov: &Option<DMatrix<f64>>, i: usize) -> Option<f64> {
    cov.as_ref()
        .map(|c| c[(i, i)])
        .filter(|v| v.is_finite() && *v >= 0.0)
        .map(f64::sqrt)
}

/// Which samples lie within the displacement `reach` after a reversal.
fn transients(m: &Motion, reach: f64) -> Vec<bool> {
    let mut since = f64::INFINITY;
    (0..m.time.len())
        .map(|k| {
            if k == 0 || m.segment[k] != m.segment[k - 1] {
                since = f64::INFINITY;
                return false;
            }
            if m.velocity[k] * m.velocity[k - 1] < 0.0 {
                since = 0.0;
            }
            since += displacement(m, k);
            since < reach
        })
        .collect()
}

/// The refusals of an identified `sigma0` (module docs): on a bound of the
/// search, too few samples inside a transient, no gain there over the
/// static map, or too large an error.
fn check_identified(
    sigma0: f64,
    ln_err: Option<f64>,
    s: &Search,
    reach: f64,
    transient: usize,
    rms_transient: [f64; 2],
) -> Result<(), SimError> {
    let eng = crate::error::eng;
    let reversals = s.reversals;
    let not_excited = |why: String| {
        refuse(format!(
            "the log does not excite pre-sliding ({why}; {reversals} reversals, {transient} samples within the pre-sliding displacement 3 Fs / sigma0 = {} rad of one): sigma0 needs slower reversals or faster sampling; the static map (31) stands alone",
            eng(reach)
        ))
    };
    let on = |b: f64| (sigma0.ln() - b).abs() < 1e-6;
    if on(s.ln_bounds[0]) {
        return Err(refuse(format!(
            "sigma0 is driven to {} N m/rad, the softest the search allows (a pre-sliding displacement Fs / sigma0 of {} % of the {} rad the joint moved): the torque changes with the motion in a way bristles do not explain; an inertia or gravity torque not removed (--inertia, --gravity)?",
            eng(sigma0),
            100.0 * MAX_PRESLIDING,
            eng(s.range)
        )));
    }
    if on(s.ln_bounds[1]) {
        return Err(not_excited(format!(
            "sigma0 ends on the stiff bound of its search, {}",
            eng(sigma0)
        )));
    }
    if transient < MIN_TRANSIENT {
        return Err(not_excited(format!(
            "fewer than {MIN_TRANSIENT} samples inside a transient"
        )));
    }
    if rms_transient[1] > (1.0 - MIN_GAIN) * rms_transient[0] {
        return Err(refuse(format!(
            "the LuGre transient explains little more of the torque after the reversals than the static map (RMS there {} against {} N m, over {transient} samples): the log does not show pre-sliding, or a torque the model does not carry hides it (an inertia or gravity torque not removed: --inertia, --gravity)",
            eng(rms_transient[1]),
            eng(rms_transient[0])
        )));
    }
    match ln_err {
        Some(e) if e <= MAX_RELATIVE_ERROR => Ok(()),
        _ => Err(not_excited(format!(
            "sigma0 {} with standard error {}",
            eng(sigma0),
            ln_err.map_or("not estimated".into(), |e| eng(e * sigma0))
        ))),
    }
}

/// [`fit_dynamic`] from a static map given as such (`model`: the form its
/// fit took; a map with `Fs > Fc` is the whole map).
pub fn fit_dynamic_from(
    m: &Motion,
    map: &FrictionMap,
    model: Model,
) -> Result<DynamicFit, SimError> {
    let map = *map;
    let n = m.time.len();
    let s = search(m, &map)?;
    let start = Params {
        sigma0: map.fs / (0.1 * s.per_sample),
        sigma1: 0.0,
        map,
    };
    // sigma1 free, then without it where the transients do not determine it
    let (mut layout, mut r, mut held) = best_fit(m, start, model, s.ln_bounds, true);
    let mut sigma1_reason = None;
    let (s1, s1_err) = (r.0.sigma1, std_err(&r.2, 1));
    if !(s1 > 0.0 && s1_err.is_some_and(|e| e <= MAX_RELATIVE_ERROR * s1)) {
        sigma1_reason = Some(format!(
            "sigma1 {} (standard error {}) is not determined by the transients in the log: set to 0",
            crate::error::eng(s1),
            s1_err.map_or("not estimated".into(), crate::error::eng)
        ));
        (layout, r, held) = best_fit(m, start, model, s.ln_bounds, false);
    }
    let (fitted, rss, cov, _) = r;
    let sigma0 = fitted.sigma0;
    // the error inside the transients, of the static map and of the model
    let reach = 3.0 * fitted.map.fs / sigma0;
    let inside = transients(m, reach);
    let transient = inside.iter().filter(|x| **x).count();
    let predicted = simulate(m, &fitted);
    let within = |f: &dyn Fn(usize) -> f64| {
        let sq: f64 = (0..n).filter(|&k| inside[k]).map(|k| f(k).powi(2)).sum();
        (sq / transient.max(1) as f64).sqrt()
    };
    let rms_transient = [
        within(&|k| map.torque(m.velocity[k]) - m.friction[k]),
        within(&|k| predicted[k] - m.friction[k]),
    ];
    let ln_err = std_err(&cov, 0);
    check_identified(sigma0, ln_err, &s, reach, transient, rms_transient)?;
    let (sigma1_err, correlation) = if layout.sigma1 {
        let c = cov
            .as_ref()
            .map(|c| c[(0, 1)] / (c[(0, 0)] * c[(1, 1)]).sqrt());
        (std_err(&cov, 1), c.filter(|x| x.is_finite()))
    } else {
        (None, None)
    };
    let rss_static: f64 = m
        .velocity
        .iter()
        .zip(&m.friction)
        .map(|(&v, &y)| (map.torque(v) - y).powi(2))
        .sum();
    Ok(DynamicFit {
        sigma0,
        sigma1: if layout.sigma1 { fitted.sigma1 } else { 0.0 },
        std_err: [ln_err.map(|e| e * sigma0), sigma1_err],
        correlation,
        sigma1_reason,
        map: fitted.map,
        map_held: held,
        rms: (rss / n as f64).sqrt(),
        rms_static: (rss_static / n as f64).sqrt(),
        samples: n,
        reversals: s.reversals,
        transient_samples: transient,
        rms_transient,
    })
}

impl DynamicFit {
    /// The fitted model's torque at every sample of `m`.
    pub fn predict(&self, m: &Motion) -> Vec<f64> {
        simulate(
            m,
            &Params {
                sigma0: self.sigma0,
                sigma1: self.sigma1,
                map: self.map,
            },
        )
    }
}
