//! The fit of the static map (31) to `(v, u)` points, kept physical.
//!
//! ```text
//! u = [Fc + (Fs - Fc) exp(-(v/vs)^2)] sgn(v) + sigma2 v               (31)
//! Fc >= 0,   Fs >= Fc,   vs > 0,   sigma2 >= 0
//! ```
//!
//! # The fit
//! For a fixed `vs`, (31) is linear in `Fc`, the drop `d = Fs - Fc` and
//! `sigma2`, and the bounds are `Fc, d, sigma2 >= 0`: a non-negative linear
//! least-squares problem in three unknowns, convex, solved exactly by
//! trying each of its 8 active sets (the optimum is the best feasible one).
//! What is left is a search over the single nonlinear parameter `vs`
//! (variable projection): a global stage on a log-spaced grid from a third
//! of the slowest speed to the fastest, then a golden-section refinement
//! around the best grid point. So the optimum reported is the best over
//! the whole physical region, not the end of one descent.
//!
//! Beside it runs the local start of earlier versions (Levenberg-Marquardt
//! from a linear fit of the fast points and the level of the slowest): when
//! it ends inside the physical region at a residual no worse than the global
//! stage's (relative 1e-9), its result is kept, which makes the testbed's
//! own identification the same to the last digit as before the bounds.
//!
//! # Model selection
//! Where the data do not determine the Stribeck drop, the simpler
//! Coulomb + viscous model (`Fs = Fc`, `u = Fc sgn(v) + sigma2 v`) is
//! reported, with the reason: the drop is at its bound `Fs = Fc`; fewer
//! than four distinct speeds; the fitted `vs` lies below the slowest point
//! (the drop would be an extrapolation); `Fs` and `vs` are not determined
//! (a singular fit); the drop `Fs - Fc` is within two of its standard errors
//! of zero; or the corrected Akaike criterion
//! `AICc = m ln(RSS/m) + 2k + 2k(k+1)/(m-k-1)` (four parameters against two)
//! does not prefer it. The simpler model's `vs` has no effect on the map
//! (`g = Fc` at every speed); it is set to the slowest speed covered so that
//! the map is a valid configuration.
//!
//! # The load dependence (31a)
//! Where each point also carries the torque `tau_l` its joint transmitted
//! to a load (a load motor's or brake's torque on a rig, a weight's gravity
//! torque in a log), the map is the steady state of the observers' extended
//! model (7a) in sliding (`hafc_core::lugre`), where `c z = |tau_l| sgn(v)`:
//!
//! ```text
//! u = (31) + mu |tau_l| sgn(v),   mu >= 0                          (31a)
//! ```
//!
//! with `tau_l` referred to the data's side (`tau_l / N` on the motor side),
//! so that `mu` is the observers' `mu` ([`fit_load_dependent`]). It is one
//! more non-negative linear column beside `Fc`, the drop and `sigma2`, fitted
//! by the global stage (the local one moves four parameters). The term is
//! kept where it is determined: `mu` off its bound, more than two standard
//! errors from zero, and preferred by `AICc` (one parameter more);
//! otherwise the fit without it is reported, with the reason.
//!
//! # Diagnostics
//! Standard errors and correlations from `s^2 (J^T J)^-1` over the free
//! parameters (`s^2 = RSS / (m - free)`); a parameter held at a bound or
//! fixed by the model has none. RMS residual, `R^2`, the bounds that are
//! active, the speed range covered in each direction, both models'
//! `AICc`, which stage found the optimum, and the points whose residual
//! exceeds four robust standard deviations (1.4826 times the median absolute
//! residual): outliers, kept in the fit and named here.

use crate::error::{eng, SimError};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned, Vector4, U4};
use serde::{Deserialize, Serialize};

/// Which form of (31) a fit reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Model {
    /// The whole map (31), with its Stribeck drop.
    Stribeck,
    /// Coulomb + viscous: `Fs = Fc`, no drop.
    CoulombViscous,
}

/// The slowest and fastest speed covered in each direction, rad/s (absolute
/// values; `None`: no point in that direction).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SpeedRange {
    /// Positive velocities: `[slowest, fastest]`.
    pub positive: Option<[f64; 2]>,
    /// Negative velocities: `[slowest, fastest]` of `|v|`.
    pub negative: Option<[f64; 2]>,
}

/// One fitted static map with its diagnostics. The parameters always
/// satisfy `Fc >= 0`, `Fs >= Fc`, `vs > 0`, `sigma2 >= 0`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StaticFit {
    /// Coulomb level, N m.
    pub fc: f64,
    /// Static level, N m.
    pub fs: f64,
    /// Stribeck velocity, rad/s (without effect for the Coulomb + viscous
    /// model: the slowest speed covered).
    pub vs: f64,
    /// Viscous coefficient, N m s/rad.
    pub sigma2: f64,
    /// The form reported.
    pub model: Model,
    /// Why the Coulomb + viscous model was reported instead of the whole
    /// map (`None` for [`Model::Stribeck`]).
    pub reason: Option<String>,
    /// Standard errors of `[fc, fs, vs, sigma2]` (`None`: held at a bound,
    /// fixed by the model, or not determined).
    pub std_err: [Option<f64>; 4],
    /// Correlations between `[fc, fs, vs, sigma2]`, where both have a
    /// standard error.
    pub correlation: [[Option<f64>; 4]; 4],
    /// RMS residual, N m.
    pub rms: f64,
    /// Coefficient of determination.
    pub r2: f64,
    /// Points used.
    pub points: usize,
    /// The bounds the optimum of the whole map lies on (`"Fc >= 0"`,
    /// `"Fs >= Fc"`, `"sigma2 >= 0"`).
    pub active_bounds: Vec<String>,
    /// The speeds covered.
    pub speed_range: SpeedRange,
    /// `AICc` of the whole map and of Coulomb + viscous.
    pub aicc: [f64; 2],
    /// Which stage found the reported optimum: `"local"` or `"global"`.
    pub stage: String,
    /// Indices of the points (in the order given) whose residual exceeds
    /// four robust standard deviations of the residuals.
    pub outliers: Vec<usize>,
    /// The load dependence (31a), where the points carried load torques.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load: Option<LoadDependence>,
    /// The direction offset `b` of `u = (31) + b`, where it was tried.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<Offset>,
    /// The gravity torque fitted with the friction, where it was asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<GravityFit>,
}

/// The direction offset `b` of `u = (31) + b` (module docs): a torque that
/// is the same in both directions, so that the directions' Coulomb levels
/// are `Fc + b` and `Fc - b` (a torque sensor's offset, cable drag).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Offset {
    /// `b`, N m (0 where it was not kept: `reason`).
    pub b: f64,
    /// Its standard error (`None`: not kept, or not determined).
    pub std_err: Option<f64>,
    /// Its correlations with `[fc, fs, vs, sigma2]`.
    pub correlation: [Option<f64>; 4],
    /// `b` as fitted, before the choice whether to keep it.
    pub fitted: f64,
    /// Why it was not kept (`None`: kept).
    pub reason: Option<String>,
}

/// A gravity torque fitted with the friction (module docs):
/// `G_s sin(theta) + G_c cos(theta)` of the joint angle, with the offset as
/// its constant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GravityFit {
    /// `[G_s, G_c]`, N m at the joint (the compensator's `[payload]
    /// gravity` in the joint angle the data were recorded in).
    pub g: [f64; 2],
    /// Their standard errors.
    pub std_err: [Option<f64>; 2],
    /// Their correlations with `[fc, fs, vs, sigma2]`.
    pub correlation: [[Option<f64>; 4]; 2],
    /// The correlation of `G_s` with `G_c`, and of each with the offset.
    pub correlation_gs_gc: Option<f64>,
    /// `m g l = |G|`, N m: `--gravity` for the same joint later.
    pub amplitude: f64,
    /// The angle at which the load hangs straight down, rad
    /// (`m g l sin(theta - angle_down)` is the torque): `--angle-down`.
    pub angle_down: f64,
    /// The span of the joint angle the points cover, rad.
    pub span: f64,
}

/// The load-torque coefficient of (31a) with its diagnostics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoadDependence {
    /// `mu`: the rise of the Coulomb and static levels per N m of the
    /// transmitted torque's magnitude on the data's side, `>= 0`
    /// (dimensionless; the observers' `[observer.load_torque] initial`). 0
    /// where the term was not kept (`reason`).
    pub mu: f64,
    /// Its standard error (`None`: at its bound, not kept or not
    /// determined).
    pub std_err: Option<f64>,
    /// Its correlations with `[fc, fs, vs, sigma2]`.
    pub correlation: [Option<f64>; 4],
    /// `mu` as fitted, before the choice whether to keep it.
    pub fitted: f64,
    /// Why the term was not kept (`None`: kept).
    pub reason: Option<String>,
    /// Distinct load magnitudes among the points.
    pub levels: usize,
    /// Smallest and largest load magnitude, N m (data's side).
    pub range: [f64; 2],
}

impl StaticFit {
    /// The fit as the compensator takes it (the same numbers: a fit is
    /// physical by construction).
    pub fn static_map(&self) -> crate::control::map::FrictionMap {
        crate::control::map::FrictionMap {
            fc: self.fc,
            fs: self.fs,
            vs: self.vs,
            sigma2: self.sigma2,
            offset: self.offset.as_ref().map_or(0.0, |o| o.b),
        }
    }

    /// The map (31) at speed `v`.
    pub fn torque(&self, v: f64) -> f64 {
        self.static_map().torque(v)
    }
}

/// (31) with (5), both hafc-core's, at the parameters
/// `p = [Fc, Fs, vs, sigma2]` the fit moves (its Jacobian below).
fn map(p: &Vector4<f64>, v: f64) -> f64 {
    crate::control::map::FrictionMap {
        fc: p[0],
        fs: p[1],
        vs: p[2],
        sigma2: p[3],
        offset: 0.0,
    }
    .torque(v)
}

/// `d u / d [Fc, Fs, vs, sigma2]` of (31) at `v`.
fn gradient(p: &Vector4<f64>, v: f64) -> [f64; 4] {
    let r = v / p[2];
    let e = (-r * r).exp();
    let s = v.signum();
    [
        (1.0 - e) * s,
        e * s,
        (p[1] - p[0]) * e * 2.0 * r * r / p[2] * s,
        v,
    ]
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
        let mut j = nalgebra::OMatrix::<f64, Dyn, U4>::zeros(self.v.len());
        for (i, &v) in self.v.iter().enumerate() {
            for (c, x) in gradient(&self.p, v).into_iter().enumerate() {
                j[(i, c)] = x;
            }
        }
        Some(j)
    }
}

fn bad(reason: impl Into<String>) -> SimError {
    SimError::invalid("identification data", reason)
}

/// Fits (31) to `(v, u)` points from both directions, within the physical
/// region, choosing the whole map or Coulomb + viscous (module docs).
/// Points at `v = 0` carry no information on (31) and are left out.
///
/// ```
/// # use hafc_sim::runs::identify::{fit_static_map, Model};
/// // a Coulomb level that reads slightly negative: the data say Fc is 0
/// // at best, and the viscous friction explains the rest
/// let v: Vec<f64> = (1..=10).flat_map(|i| [0.4 * i as f64, -0.4 * i as f64]).collect();
/// let u: Vec<f64> = v.iter().map(|&x| -0.005 * x.signum() + 0.035 * x).collect();
/// let f = fit_static_map(&v, &u).unwrap();
/// assert!(f.fc >= 0.0 && f.fs >= f.fc && f.sigma2 >= 0.0 && f.vs > 0.0);
/// assert_eq!(f.model, Model::CoulombViscous);
/// assert!(f.active_bounds.contains(&"Fc >= 0".to_string()) && f.sigma2 > 0.03);
/// // a torque that aids the motion at low speed: the best physical map
/// // explains next to nothing, and is refused with what the data look like
/// let u: Vec<f64> = v.iter().map(|&x| -0.08 * x.signum() + 0.035 * x).collect();
/// let e = fit_static_map(&v, &u).unwrap_err().to_string();
/// assert!(e.contains("--torque-sign -1"), "{e}");
/// ```
pub fn fit_static_map(v: &[f64], u: &[f64]) -> Result<StaticFit, SimError> {
    fit_points(v, u, None, Gravity::None, true)
}

/// Fits (31a): (31) with the load term, to `(v, u)` points each with the
/// magnitude `|tau_l|` of the load torque its joint transmitted, on the
/// same side as `u` (`load`; its sign is not used). The term is kept where
/// the points determine it (module docs); otherwise the fit is
/// [`fit_static_map`]'s, with [`LoadDependence::reason`] saying why.
/// Refused: loads that are not finite, and fewer than two distinct load
/// levels (the rise could not be told from a Coulomb level).
///
/// ```
/// # use hafc_sim::runs::identify::fit_load_dependent;
/// // friction whose Coulomb level rises by 0.4 |tau|, swept at three loads
/// let (mut v, mut u, mut w) = (vec![], vec![], vec![]);
/// for load in [0.0, 0.1, 0.2] {
///     for i in 1..=8 {
///         for x in [0.5 * i as f64, -0.5 * i as f64] {
///             v.push(x);
///             u.push((0.08 + 0.4 * load) * x.signum() + 0.002 * x);
///             w.push(load);
///         }
///     }
/// }
/// let f = fit_load_dependent(&v, &u, &w).unwrap();
/// let l = f.load.unwrap();
/// assert!((l.mu - 0.4).abs() < 1e-6 && l.reason.is_none() && l.levels == 3);
/// assert!((f.fc - 0.08).abs() < 1e-6);
/// ```
pub fn fit_load_dependent(v: &[f64], u: &[f64], load: &[f64]) -> Result<StaticFit, SimError> {
    fit_points(v, u, Some(load), Gravity::None, true)
}

/// What a fit knows of the gravity torque at its points: the means of
/// `[sin, cos]` of the joint angle over each point (referred to the data's
/// side), to fit `G_s sin + G_c cos` with the friction, or only to say, when
/// the map explains nothing, that the torque follows the angle.
#[derive(Debug, Clone, Copy)]
pub enum Gravity<'a> {
    /// Not known.
    None,
    /// Known, not fitted: used to diagnose a map that explains nothing.
    Hint(&'a [[f64; 2]]),
    /// Fitted with the friction.
    Fit(&'a [[f64; 2]]),
}

/// The fit of (31), with the load term (31a) where `load` gives the
/// points' loads and the gravity torque where `gravity` says so, and (with
/// `offset`) the direction offset where the data determine it (module
/// docs). Refused:
/// the refusals of [`fit_static_map`] and [`fit_load_dependent`], a
/// gravity torque the points do not separate from the friction, and a map
/// that explains nothing (module docs, "Maps that explain nothing").
pub fn fit_points(
    v: &[f64],
    u: &[f64],
    load: Option<&[f64]>,
    gravity: Gravity,
    offset: bool,
) -> Result<StaticFit, SimError> {
    let range = check_points(v, u)?;
    let angles = match gravity {
        Gravity::None => None,
        Gravity::Hint(g) | Gravity::Fit(g) => Some(g),
    };
    if let Some(g) = angles {
        if g.len() != v.len() {
            return Err(SimError::invalid(
                "identification data: gravity",
                format!("{} angles for {} points", g.len(), v.len()),
            ));
        }
        if let Some(i) = (0..g.len()).find(|&i| !(g[i][0].is_finite() && g[i][1].is_finite())) {
            return Err(SimError::invalid(
                "identification data: gravity",
                format!("point {i} (from 0): the joint angle is not known (a motor-side log needs its gear ratio, --ratio, and every log its side, --side)"),
            ));
        }
    }
    let keep: Vec<usize> = (0..v.len()).filter(|&i| v[i] != 0.0).collect();
    let vv: Vec<f64> = keep.iter().map(|&i| v[i]).collect();
    let uu: Vec<f64> = keep.iter().map(|&i| u[i]).collect();
    let gcols: Vec<Vec<f64>> = match gravity {
        Gravity::Fit(g) => (0..2)
            .map(|c| keep.iter().map(|&i| g[i][c]).collect())
            .collect(),
        _ => Vec::new(),
    };
    let mut fit = match load {
        None => fit_with_offset(&vv, &uu, None, &gcols, range, offset)?,
        Some(load) => {
            if load.len() != v.len() {
                return Err(SimError::invalid(
                    "identification data: load",
                    format!("{} load torques for {} points", load.len(), v.len()),
                ));
            }
            if let Some(i) = (0..load.len()).find(|&i| !load[i].is_finite()) {
                return Err(SimError::invalid(
                    "identification data: load",
                    format!(
                        "point {i} (from 0): the load torque is not finite ({})",
                        eng(load[i])
                    ),
                ));
            }
            let ww: Vec<f64> = keep.iter().map(|&i| load[i].abs()).collect();
            load_dependent(&vv, &uu, &ww, &gcols, range, offset)?
        }
    };
    if let Some(g) = &fit.gravity {
        separable(g)?;
    }
    // the fit's residuals, for the test against a constant
    let residual: Vec<f64> = (0..vv.len())
        .map(|i| {
            // (31b): the map with its offset
            let mut model = fit.torque(vv[i]);
            if let (Some(l), Some(load)) = (&fit.load, load) {
                model += l.mu * load[keep[i]].abs() * vv[i].signum();
            }
            if let Some(g) = &fit.gravity {
                model += g.g[0] * gcols[0][i] + g.g[1] * gcols[1][i];
            }
            uu[i] - model
        })
        .collect();
    let angles_kept = angles.map(|g| keep.iter().map(|&i| g[i]).collect::<Vec<_>>());
    explains_something(&fit, &vv, &uu, &residual, angles_kept)?;
    fit.outliers = fit.outliers.iter().map(|&i| keep[i]).collect();
    Ok(fit)
}

/// (31a) on the points at non-zero speed: the fits with and without the
/// load term, the term kept where it is determined (module docs).
fn load_dependent(
    vv: &[f64],
    uu: &[f64],
    ww: &[f64],
    gcols: &[Vec<f64>],
    range: SpeedRange,
    offset: bool,
) -> Result<StaticFit, SimError> {
    let levels = distinct_loads(ww);
    if levels < 2 {
        return Err(SimError::invalid(
            "identification data: load",
            format!(
                "every point is at the same load torque ({} N m): a rise with the load cannot be told from the Coulomb level (sweep at 2 load torques at least)",
                eng(ww.first().copied().unwrap_or(0.0))
            ),
        ));
    }
    let with = fit_with_offset(vv, uu, Some(ww), gcols, range, offset)?;
    let without = fit_with_offset(vv, uu, None, gcols, range, offset)?;
    let l = with.load.clone().expect("fitted with loads");
    let params = |f: &StaticFit| {
        let map = match f.model {
            Model::Stribeck => 4,
            Model::CoulombViscous => 2,
        };
        map + gcols.len() + usize::from(f.offset.as_ref().is_some_and(|o| o.reason.is_none()))
    };
    let m = vv.len();
    let rss = |f: &StaticFit| f.rms * f.rms * m as f64;
    let reason = if l.mu == 0.0 {
        Some("mu is at its bound 0: the friction does not rise with the load torque".to_string())
    } else if l.std_err.is_none_or(|se| l.mu <= 2.0 * se) {
        Some(format!(
            "mu = {:.3e} is within two standard errors ({}) of zero",
            l.mu,
            l.std_err
                .map_or("not determined".into(), |se| format!("{se:.2e}"))
        ))
    } else {
        let (a, b) = (
            aicc(rss(&with), m, params(&with) + 1),
            aicc(rss(&without), m, params(&without)),
        );
        (a >= b).then(|| {
            format!(
                "the load term does not improve the fit enough for its parameter (AICc {a:.2} against {b:.2} without it)"
            )
        })
    };
    Ok(match &reason {
        None => with,
        Some(_) => {
            let mut f = without;
            f.load = Some(LoadDependence {
                mu: 0.0,
                std_err: None,
                correlation: [None; 4],
                reason: reason.clone(),
                ..l
            });
            f
        }
    })
}

/// The fit with the gravity columns `gcols` (if any) and, with `offset`,
/// the offset where the data determine it: off zero by more than two
/// standard errors and preferred by `AICc` for its parameter, as the load
/// term is.
fn fit_with_offset(
    vv: &[f64],
    uu: &[f64],
    w: Option<&[f64]>,
    gcols: &[Vec<f64>],
    range: SpeedRange,
    offset: bool,
) -> Result<StaticFit, SimError> {
    if !offset {
        let (mut fit, terms) = fit_nonzero(vv, uu, w, gcols, range)?;
        if !gcols.is_empty() {
            fit.gravity = Some(gravity_of(&terms, gcols));
        }
        return Ok(fit);
    }
    let mut cols = gcols.to_vec();
    cols.push(vec![1.0; vv.len()]);
    let jb = gcols.len();
    let (with, tw) = fit_nonzero(vv, uu, w, &cols, range)?;
    let (without, tn) = fit_nonzero(vv, uu, w, gcols, range)?;
    let m = vv.len();
    let k = |f: &StaticFit| {
        (match f.model {
            Model::Stribeck => 4,
            Model::CoulombViscous => 2,
        }) + usize::from(w.is_some())
            + gcols.len()
    };
    let rss = |f: &StaticFit| f.rms * f.rms * m as f64;
    let (b, se) = (tw.z[jb], tw.se[jb]);
    let reason = if se.is_none_or(|se| b.abs() <= 2.0 * se) {
        Some(format!(
            "b = {} N m is within two standard errors ({}) of zero",
            eng(b),
            se.map_or("not determined".into(), eng)
        ))
    } else {
        let (a, c) = (
            aicc(rss(&with), m, k(&with) + 1),
            aicc(rss(&without), m, k(&without)),
        );
        (a >= c).then(|| {
            format!(
                "the offset does not improve the fit enough for its parameter (AICc {a:.2} against {c:.2} without it)"
            )
        })
    };
    let kept = reason.is_none();
    let (mut fit, terms) = if kept { (with, tw) } else { (without, tn) };
    fit.offset = Some(Offset {
        b: if kept { b } else { 0.0 },
        std_err: if kept { se } else { None },
        correlation: if kept { tw.corr[jb] } else { [None; 4] },
        fitted: b,
        reason,
    });
    if !gcols.is_empty() {
        fit.gravity = Some(gravity_of(&terms, gcols));
    }
    Ok(fit)
}

/// The gravity torque of a fit whose first two free terms were `gcols`.
fn gravity_of(terms: &FreeTerms, gcols: &[Vec<f64>]) -> GravityFit {
    let g = [terms.z[0], terms.z[1]];
    let angle = |i: usize| gcols[0][i].atan2(gcols[1][i]);
    let (lo, hi) = (0..gcols[0].len()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), i| {
        (a.min(angle(i)), b.max(angle(i)))
    });
    GravityFit {
        g,
        std_err: [terms.se[0], terms.se[1]],
        correlation: [terms.corr[0], terms.corr[1]],
        correlation_gs_gc: terms.corr_free[0][1],
        amplitude: g[0].hypot(g[1]),
        angle_down: (-g[1]).atan2(g[0]),
        span: hi - lo,
    }
}

/// The least span of the joint angle over which a gravity torque is fitted,
/// rad: below it, `sin` and `cos` are nearly a constant and a line.
pub const GRAVITY_SPAN: f64 = 0.2;

/// The largest correlation of a gravity term with a friction parameter, or
/// of the two gravity terms, that still separates them.
pub const GRAVITY_CORRELATION: f64 = 0.995;

/// Refuses a gravity torque that the points do not separate from the
/// friction and the offset, with the reason.
fn separable(g: &GravityFit) -> Result<(), SimError> {
    let refuse = |why: String| {
        Err(SimError::invalid(
            "--gravity fit",
            format!("{why}: the gravity torque cannot be told from the friction and a constant; give m g l and the angle (--gravity, --angle-down) if they are known"),
        ))
    };
    if g.span < GRAVITY_SPAN {
        return refuse(format!(
            "the points cover {} rad of the joint angle, less than {GRAVITY_SPAN}",
            eng(g.span)
        ));
    }
    if g.std_err.iter().any(Option::is_none) {
        return refuse("G_s and G_c are not determined (a singular fit)".into());
    }
    let names = ["Fc", "Fs", "vs", "sigma2"];
    for (j, row) in g.correlation.iter().enumerate() {
        for (k, c) in row.iter().enumerate() {
            if let Some(c) = c {
                if c.abs() > GRAVITY_CORRELATION {
                    return refuse(format!(
                        "{} is correlated with {} by {c:.4}",
                        ["G_s", "G_c"][j],
                        names[k]
                    ));
                }
            }
        }
    }
    if g.correlation_gs_gc
        .is_some_and(|c| c.abs() > GRAVITY_CORRELATION)
    {
        return refuse(format!(
            "G_s and G_c are correlated by {:.4} over the {} rad covered",
            g.correlation_gs_gc.unwrap_or(0.0),
            eng(g.span)
        ));
    }
    Ok(())
}

/// The significance level at which a map must explain more than a
/// constant (the F test of its parameters against the mean alone).
pub const EXPLAINS_LEVEL: f64 = 0.01;

/// Refuses a map that explains nothing (module docs): every parameter of
/// the map on its bound, or a fit that the F test at [`EXPLAINS_LEVEL`]
/// does not tell from a constant's (the fit with the best constant added
/// to its `residual`, against the mean alone: a constant torque the map
/// does not carry, an offset that was not kept or the mean of a gravity
/// torque, is not held against the friction). The message says what the
/// data look like: a torque that follows the joint angle (`angles`), one
/// that aids the motion in both directions (a reversed sign), or no
/// friction above the noise.
fn explains_something(
    fit: &StaticFit,
    vv: &[f64],
    uu: &[f64],
    residual: &[f64],
    angles: Option<Vec<[f64; 2]>>,
) -> Result<(), SimError> {
    use statrs::distribution::{ContinuousCDF, FisherSnedecor};
    let m = vv.len();
    let map_zero = fit.fc == 0.0 && fit.fs == 0.0 && fit.sigma2 == 0.0;
    let k = (match fit.model {
        Model::Stribeck => 4,
        Model::CoulombViscous => 2,
    }) + usize::from(fit.load.as_ref().is_some_and(|l| l.reason.is_none()))
        + fit.gravity.as_ref().map_or(0, |_| 2);
    let mean_u = uu.iter().sum::<f64>() / m as f64;
    let tss: f64 = uu.iter().map(|y| (y - mean_u) * (y - mean_u)).sum();
    let mean_r = residual.iter().sum::<f64>() / m as f64;
    let rss: f64 = residual.iter().map(|r| (r - mean_r) * (r - mean_r)).sum();
    let r2 = 1.0 - rss / tss;
    let dof = m.saturating_sub(k + 1);
    let p = if dof == 0 || r2.is_nan() || r2 <= 0.0 {
        1.0
    } else if r2 >= 1.0 {
        0.0
    } else {
        let f = (r2 / k as f64) / ((1.0 - r2) / dof as f64);
        FisherSnedecor::new(k as f64, dof as f64).map_or(1.0, |d| 1.0 - d.cdf(f))
    };
    // least squares of `y` on `cols`: the coefficients and R^2
    let ls = |cols: &[Vec<f64>], y: &[f64]| -> Option<(Vec<f64>, f64)> {
        let a = DMatrix::from_fn(m, cols.len(), |i, j| cols[j][i]);
        let x = a
            .clone()
            .svd(true, true)
            .solve(&DVector::from_column_slice(y), 1e-12)
            .ok()?;
        let mean = y.iter().sum::<f64>() / m as f64;
        let tss: f64 = y.iter().map(|v| (v - mean) * (v - mean)).sum();
        let r = DVector::from_column_slice(y) - a * &x;
        Some((x.iter().copied().collect(), 1.0 - r.norm_squared() / tss))
    };
    let ones = vec![1.0; m];
    // what of the residual a gravity torque (and a constant) explains,
    // where the joint angle is known and gravity was not fitted
    let follows_angle = angles
        .as_ref()
        .filter(|_| fit.gravity.is_none())
        .and_then(|g| {
            let cols = [
                ones.clone(),
                g.iter().map(|x| x[0]).collect(),
                g.iter().map(|x| x[1]).collect(),
            ];
            ls(&cols, residual).map(|(_, r2)| r2)
        })
        .filter(|r2| *r2 > 0.5);
    let dominated = r2 < 0.5 && follows_angle.is_some();
    if !map_zero && p <= EXPLAINS_LEVEL && !dominated {
        return Ok(());
    }
    let what = if map_zero {
        "every parameter of the map is on its bound (Fc = Fs = sigma2 = 0)".to_string()
    } else if dominated {
        format!("the map explains little of the torque (R^2 {r2:.3} with the best constant)")
    } else {
        format!("the map explains no more than a constant (R^2 {r2:.3} with the best constant, F test p = {p:.2})")
    };
    let sgn: Vec<f64> = vv.iter().map(|v| v.signum()).collect();
    let hint = follows_angle.map(|r2| {
        format!("the torque the map leaves follows the joint angle (a gravity torque a + b sin + c cos of it explains R^2 {r2:.3} of it): is there a gravity torque? identify it with --gravity fit, or give --gravity and --angle-down")
    });
    let hint = hint.or_else(|| {
        let (x, r2) = ls(&[sgn.clone(), vv.to_vec(), ones.clone()], uu)?;
        (x[0] < 0.0 && r2 > 0.3).then(|| {
            format!("the torque aids the motion in both directions (its level against sgn(v) is {} N m, R^2 {r2:.3}): is its sign reversed? --torque-sign -1 (or a leading '-' on the column's name)", eng(x[0]))
        })
    });
    let hint = hint.unwrap_or_else(|| {
        "no friction is visible above the noise in these points, or a torque the map does not model hides it (more points, slower and faster speeds, a torque signal with less noise; a gravity torque: --gravity fit)".into()
    });
    Err(bad(format!("{what}: {hint}")))
}

/// The refusals of data that determine nothing; returns the speeds covered.
fn check_points(v: &[f64], u: &[f64]) -> Result<SpeedRange, SimError> {
    if v.len() != u.len() {
        return Err(bad(format!(
            "{} velocities but {} torques",
            v.len(),
            u.len()
        )));
    }
    if let Some(i) = (0..v.len()).find(|&i| !v[i].is_finite() || !u[i].is_finite()) {
        return Err(bad(format!(
            "point {i} (from 0) is not finite: velocity {}, torque {}",
            v[i], u[i]
        )));
    }
    let m = v.iter().filter(|x| **x != 0.0).count();
    if m < 8 {
        return Err(bad(format!(
            "too few points: {m} at non-zero velocity, at least 8 are needed"
        )));
    }
    let range = |sign: f64| {
        v.iter()
            .filter(|x| **x * sign > 0.0)
            .fold(None, |r: Option<[f64; 2]>, &x| {
                let a = x.abs();
                Some(r.map_or([a, a], |[lo, hi]| [lo.min(a), hi.max(a)]))
            })
    };
    let r = SpeedRange {
        positive: range(1.0),
        negative: range(-1.0),
    };
    match (r.positive, r.negative) {
        (Some(_), Some(_)) => {}
        (p, _) => {
            let (has, lacks) = if p.is_some() {
                ("positive", "negative")
            } else {
                ("negative", "positive")
            };
            return Err(bad(format!(
                "one direction only: {m} points at {has} velocities, none at {lacks} ones; the symmetric fit needs both (record the {lacks} direction, or fit the {has} one alone with --asymmetric)"
            )));
        }
    }
    if distinct_speeds(v) < 2 {
        return Err(bad(
            "every point is at the same speed: Coulomb and viscous friction cannot be told apart (at least 2 distinct speeds, 4 for the Stribeck drop)",
        ));
    }
    Ok(r)
}

/// Number of distinct non-zero speeds `|v|`: speeds within 2 % of the
/// previous distinct one count as the same (repeated constant-speed moves
/// of one task measure one speed, however the encoder rounds it).
fn distinct_speeds(v: &[f64]) -> usize {
    let mut s: Vec<f64> = v.iter().filter(|x| **x != 0.0).map(|x| x.abs()).collect();
    s.sort_by(f64::total_cmp);
    let mut count = 0;
    let mut last = f64::NEG_INFINITY;
    for x in s {
        if x > last * 1.02 {
            count += 1;
            last = x;
        }
    }
    count
}

/// A candidate optimum: parameters, residual sum of squares, bounds held.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    p: Vector4<f64>,
    /// The load-torque coefficient (0 without a load column).
    mu: f64,
    /// The free terms' coefficients (0 beyond those given).
    z: [f64; 3],
    rss: f64,
    /// Which of `Fc, d, sigma2, mu` sit at 0 (`mu`: also without a load
    /// column).
    at_bound: [bool; 4],
}

/// Non-negative least squares on up to four columns, exactly: the best of
/// the unconstrained solutions on each subset of columns that is feasible,
/// with the `free` columns (unbounded: an offset, a gravity torque) in
/// every subset. Returns the bounded and the free coefficients and the
/// residual sum of squares.
fn nnls(cols: &[Vec<f64>], y: &[f64], free: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>, f64) {
    let (k, q) = (cols.len(), free.len());
    let m = y.len();
    let rss_of = |x: &[f64], z: &[f64]| -> f64 {
        (0..m)
            .map(|i| {
                let r = y[i]
                    - (0..k).map(|c| cols[c][i] * x[c]).sum::<f64>()
                    - (0..q).map(|c| free[c][i] * z[c]).sum::<f64>();
                r * r
            })
            .sum()
    };
    let mut best = (
        vec![0.0; k],
        vec![0.0; q],
        rss_of(&vec![0.0; k], &vec![0.0; q]),
    );
    for mask in 0u32..(1 << k) {
        if mask == 0 && q == 0 {
            continue;
        }
        let bounded: Vec<usize> = (0..k).filter(|c| mask & (1 << c) != 0).collect();
        let nb = bounded.len();
        let a = DMatrix::from_fn(m, nb + q, |i, j| {
            if j < nb {
                cols[bounded[j]][i]
            } else {
                free[j - nb][i]
            }
        });
        let Ok(sol) = a
            .svd(true, true)
            .solve(&DVector::from_column_slice(y), 1e-13)
        else {
            continue;
        };
        if sol.iter().take(nb).any(|x| !(x.is_finite() && *x >= 0.0))
            || sol.iter().skip(nb).any(|x| !x.is_finite())
        {
            continue;
        }
        let mut x = vec![0.0; k];
        for (j, &c) in bounded.iter().enumerate() {
            x[c] = sol[j];
        }
        let z: Vec<f64> = (0..q).map(|j| sol[nb + j]).collect();
        let rss = rss_of(&x, &z);
        if rss < best.2 {
            best = (x, z, rss);
        }
    }
    best
}

/// The load column of (31a), `|tau_l| sgn(v)` at each point (`w` holds the
/// magnitudes `|tau_l|`, on the data's side).
fn load_column(vv: &[f64], w: &[f64]) -> Vec<f64> {
    vv.iter()
        .zip(w)
        .map(|(v, w)| w.abs() * v.signum())
        .collect()
}

/// The non-negative least squares of `cols` (with the load column, when
/// there is one, as the last) and the free columns `nz` to `uu`: the
/// coefficients, the load's, the free columns' and the residual.
fn nnls_loaded(
    mut cols: Vec<Vec<f64>>,
    vv: &[f64],
    uu: &[f64],
    w: Option<&[f64]>,
    nz: &[Vec<f64>],
) -> (Vec<f64>, f64, [f64; 3], f64) {
    if let Some(w) = w {
        cols.push(load_column(vv, w));
    }
    let k = cols.len();
    let (mut x, z, rss) = nnls(&cols, uu, nz);
    let mu = if w.is_some() {
        x.pop().unwrap_or(0.0)
    } else {
        0.0
    };
    debug_assert_eq!(x.len(), k - usize::from(w.is_some()));
    let mut zz = [0.0; 3];
    zz[..z.len()].copy_from_slice(&z);
    (x, mu, zz, rss)
}

/// The best physical `Fc, d, sigma2` (and `mu`, and the free terms `nz`)
/// at a fixed `vs`.
fn at_vs(vv: &[f64], uu: &[f64], w: Option<&[f64]>, nz: &[Vec<f64>], vs: f64) -> Candidate {
    let sgn: Vec<f64> = vv.iter().map(|v| v.signum()).collect();
    let drop: Vec<f64> = vv
        .iter()
        .map(|v| (-(v / vs) * (v / vs)).exp() * v.signum())
        .collect();
    let (x, mu, z, rss) = nnls_loaded(vec![sgn, drop, vv.to_vec()], vv, uu, w, nz);
    Candidate {
        p: Vector4::new(x[0], x[0] + x[1], vs, x[2]),
        mu,
        z,
        rss,
        at_bound: [x[0] == 0.0, x[1] == 0.0, x[2] == 0.0, mu == 0.0],
    }
}

/// The global stage: `vs` on a log grid, then golden-section refinement.
fn global(
    vv: &[f64],
    uu: &[f64],
    w: Option<&[f64]>,
    nz: &[Vec<f64>],
    lo: f64,
    hi: f64,
) -> Candidate {
    const GRID: usize = 120;
    let (a, b) = ((lo / 3.0).ln(), hi.max(lo * 1.01).ln());
    let at = |x: f64| at_vs(vv, uu, w, nz, x.exp());
    let grid: Vec<(f64, Candidate)> = (0..GRID)
        .map(|i| {
            let x = a + (b - a) * i as f64 / (GRID - 1) as f64;
            (x, at(x))
        })
        .collect();
    let i = (0..GRID)
        .min_by(|&i, &j| grid[i].1.rss.total_cmp(&grid[j].1.rss))
        .unwrap_or(0);
    let (mut l, mut r) = (grid[i.saturating_sub(1)].0, grid[(i + 1).min(GRID - 1)].0);
    let mut best = grid[i].1;
    let phi = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (r - phi * (r - l), l + phi * (r - l));
    let (mut f1, mut f2) = (at(x1), at(x2));
    while r - l > 1e-12 {
        if f1.rss <= f2.rss {
            (r, x2, f2) = (x2, x1, f1);
            x1 = r - phi * (r - l);
            f1 = at(x1);
        } else {
            (l, x1, f1) = (x1, x2, f2);
            x2 = l + phi * (r - l);
            f2 = at(x2);
        }
    }
    for c in [f1, f2] {
        if c.rss < best.rss {
            best = c;
        }
    }
    best
}

/// The local stage: Levenberg-Marquardt from a linear fit of the faster
/// half (`Fc`, `sigma2`) and the level of the slowest points (`Fs`).
fn local(vv: &[f64], uu: &[f64], lo: f64, hi: f64) -> Option<Candidate> {
    let mut sorted: Vec<f64> = vv.iter().map(|x| x.abs()).collect();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let (mut sxx, mut sx, mut sy, mut sxy, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (&x, &y) in vv.iter().zip(uu) {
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
        .zip(uu)
        .filter(|(x, _)| x.abs() <= sorted[(sorted.len() / 8).max(1)])
        .map(|(x, y)| y * x.signum())
        .fold(0.0f64, f64::max);
    let p0 = Vector4::new(fc, slow.max(fc * 1.01), (lo * hi).sqrt(), sigma2);
    let (problem, report) = LevenbergMarquardt::new()
        .with_patience(200)
        .minimize(Problem {
            v: vv,
            u: uu,
            p: p0,
        });
    let mut p = problem.p;
    p[2] = p[2].abs();
    let physical = p.iter().all(|x| x.is_finite()) && p[0] > 0.0 && p[1] > p[0] && p[3] > 0.0;
    (report.termination.was_successful() && physical).then(|| Candidate {
        p,
        mu: 0.0,
        z: [0.0; 3],
        rss: residuals(vv, uu, None, &[], &p, 0.0, [0.0; 3])
            .iter()
            .map(|r| r * r)
            .sum(),
        at_bound: [false, false, false, true],
    })
}

/// The residuals of the map `p` (with the load term `mu`, where the points
/// have loads `w`, and the free terms `nz` with their coefficients `z`).
fn residuals(
    vv: &[f64],
    uu: &[f64],
    w: Option<&[f64]>,
    nz: &[Vec<f64>],
    p: &Vector4<f64>,
    mu: f64,
    z: [f64; 3],
) -> Vec<f64> {
    (0..vv.len())
        .map(|i| {
            let load = w.map_or(0.0, |w| mu * w[i].abs() * vv[i].signum());
            let free: f64 = nz.iter().zip(z).map(|(c, z)| c[i] * z).sum();
            map(p, vv[i]) + load + free - uu[i]
        })
        .collect()
}

/// `AICc` of a least-squares fit with `k` parameters on `m` points.
fn aicc(rss: f64, m: usize, k: usize) -> f64 {
    let (m, k) = (m as f64, k as f64);
    m * (rss.max(f64::MIN_POSITIVE) / m).ln() + 2.0 * k + 2.0 * k * (k + 1.0) / (m - k - 1.0)
}

/// The parameters the uncertainty covers: `[Fc, Fs, vs, sigma2, mu]` and
/// up to three free terms.
const PARAMS: usize = 8;

/// Standard errors, correlations and covariances of `[Fc, Fs, vs,
/// sigma2, mu, z0, z1, z2]`.
struct Uncertainty {
    se: [Option<f64>; PARAMS],
    corr: [[Option<f64>; PARAMS]; PARAMS],
    cov: [[Option<f64>; PARAMS]; PARAMS],
}

/// Standard errors and correlations over the free parameters (`free[i]`:
/// parameter `i` of `[Fc, Fs, vs, sigma2, mu, z0, z1, z2]` is free);
/// `jac(i)` gives the model's gradient in the parameters at point `i`.
fn uncertainty(
    m: usize,
    rss: f64,
    free: [bool; PARAMS],
    jac: impl Fn(usize) -> [f64; PARAMS],
) -> Uncertainty {
    let cols: Vec<usize> = (0..PARAMS).filter(|&i| free[i]).collect();
    let mut u = Uncertainty {
        se: [None; PARAMS],
        corr: [[None; PARAMS]; PARAMS],
        cov: [[None; PARAMS]; PARAMS],
    };
    let dof = m.saturating_sub(cols.len());
    if cols.is_empty() || dof == 0 {
        return u;
    }
    let j = DMatrix::from_fn(m, cols.len(), |i, c| jac(i)[cols[c]]);
    let Some(inv) = (j.transpose() * &j).try_inverse() else {
        return u;
    };
    let cov = inv * (rss / dof as f64);
    for (a, &i) in cols.iter().enumerate() {
        for (b, &k) in cols.iter().enumerate() {
            u.cov[i][k] = cov[(a, b)].is_finite().then_some(cov[(a, b)]);
        }
        let var = cov[(a, a)];
        u.se[i] = (var.is_finite() && var >= 0.0).then(|| var.sqrt());
    }
    for &i in &cols {
        for &k in &cols {
            if let (Some(x), Some(y), Some(c)) = (u.se[i], u.se[k], u.cov[i][k]) {
                let r = c / (x * y);
                u.corr[i][k] = r.is_finite().then_some(r);
            }
        }
    }
    u
}

/// The free terms' coefficients of a fit, with their standard errors and
/// their correlations with `[Fc, Fs, vs, sigma2]` and with each other.
#[derive(Debug, Clone, Copy, Default)]
struct FreeTerms {
    z: [f64; 3],
    se: [Option<f64>; 3],
    corr: [[Option<f64>; 4]; 3],
    corr_free: [[Option<f64>; 3]; 3],
}

/// The fit on points at non-zero speed that passed [`check_points`], with
/// the load term where `w` gives the points' loads and the free (unbounded)
/// terms `nz` (columns of regressors, at most three).
fn fit_nonzero(
    vv: &[f64],
    uu: &[f64],
    w: Option<&[f64]>,
    nz: &[Vec<f64>],
    range: SpeedRange,
) -> Result<(StaticFit, FreeTerms), SimError> {
    debug_assert!(nz.len() <= 3);
    let col = |j: usize, i: usize| nz.get(j).map_or(0.0, |c| c[i]);
    let has = |j: usize| j < nz.len();
    let speeds = |r: Option<[f64; 2]>| r.unwrap_or([f64::INFINITY, 0.0]);
    let (p, n) = (speeds(range.positive), speeds(range.negative));
    let (lo, hi) = (p[0].min(n[0]), p[1].max(n[1]));
    let m = vv.len();
    // the load term's parameter count and gradient
    let extra = usize::from(w.is_some()) + nz.len();
    let load_at = |i: usize| w.map_or(0.0, |w| w[i].abs() * vv[i].signum());
    let glob = global(vv, uu, w, nz, lo, hi);
    let local = if w.is_none() && nz.is_empty() {
        local(vv, uu, lo, hi)
    } else {
        None
    };
    let (whole, stage) = match local {
        Some(c) if c.rss <= glob.rss * (1.0 + 1e-9) => (c, "local"),
        _ => (glob, "global"),
    };
    // Coulomb + viscous: the drop held at 0
    let sgn: Vec<f64> = vv.iter().map(|v| v.signum()).collect();
    let (x, mu_cv, z_cv, rss_cv) = nnls_loaded(vec![sgn, vv.to_vec()], vv, uu, w, nz);
    let cv = Candidate {
        p: Vector4::new(x[0], x[0], lo, x[1]),
        mu: mu_cv,
        z: z_cv,
        rss: rss_cv,
        at_bound: [x[0] == 0.0, true, x[1] == 0.0, mu_cv == 0.0],
    };
    let scores = [aicc(whole.rss, m, 4 + extra), aicc(cv.rss, m, 2 + extra)];
    let free_whole = [
        !whole.at_bound[0],
        !whole.at_bound[1],
        !whole.at_bound[1],
        !whole.at_bound[2],
        !whole.at_bound[3],
        has(0),
        has(1),
        has(2),
    ];
    let jac_of = |c: &Candidate| {
        let p = c.p;
        move |i: usize| {
            let [a, b, d, e] = gradient(&p, vv[i]);
            [a, b, d, e, load_at(i), col(0, i), col(1, i), col(2, i)]
        }
    };
    let uw = uncertainty(m, whole.rss, free_whole, jac_of(&whole));
    let se_whole = uw.se;
    let drop = whole.p[1] - whole.p[0];
    // the standard error of the drop Fs - Fc, from the covariance of Fc, Fs
    let se_drop = match (uw.cov[0][0], uw.cov[1][1], uw.cov[0][1]) {
        (Some(a), Some(b), Some(c)) => Some((a + b - 2.0 * c).max(0.0).sqrt()),
        (None, Some(b), _) => Some(b.max(0.0).sqrt()),
        _ => None,
    };
    let reason = if whole.at_bound[1] {
        Some("the best fit has no Stribeck drop: Fs = Fc at its bound".to_string())
    } else if distinct_speeds(vv) < 4 {
        Some(format!(
            "{} distinct speeds determine at most Coulomb and viscous friction (the drop needs 4)",
            distinct_speeds(vv)
        ))
    } else if whole.p[2] < lo {
        Some(format!(
            "the fitted Stribeck velocity {:.3e} rad/s is below the slowest point {lo:.3e} rad/s: the drop was never measured",
            whole.p[2]
        ))
    } else if se_whole[1].is_none() || se_whole[2].is_none() {
        Some(
            "the drop's parameters Fs and vs are not determined by these points (singular fit)"
                .into(),
        )
    } else if se_drop.is_none_or(|se| drop <= 2.0 * se || drop <= 1e-9 * whole.p[1]) {
        Some(format!(
            "the drop Fs - Fc = {drop:.3e} N m is within two standard errors ({}) of zero",
            se_drop.map_or("not determined".into(), |se| format!("{se:.2e}"))
        ))
    } else if scores[0] >= scores[1] {
        Some(format!(
            "the drop does not improve the fit enough for its two parameters (AICc {:.2} against {:.2} without it)",
            scores[0], scores[1]
        ))
    } else {
        None
    };
    let (chosen, model, free) = match reason {
        None => (whole, Model::Stribeck, free_whole),
        Some(_) => (
            cv,
            Model::CoulombViscous,
            [
                !cv.at_bound[0],
                false,
                false,
                !cv.at_bound[2],
                !cv.at_bound[3],
                has(0),
                has(1),
                has(2),
            ],
        ),
    };
    let cp = chosen.p;
    let un = match model {
        Model::Stribeck => uncertainty(m, chosen.rss, free, jac_of(&chosen)),
        // Fs = Fc: the map's gradient in Fc is sgn(v)
        Model::CoulombViscous => uncertainty(m, chosen.rss, free, |i| {
            [
                vv[i].signum(),
                0.0,
                0.0,
                vv[i],
                load_at(i),
                col(0, i),
                col(1, i),
                col(2, i),
            ]
        }),
    };
    let first4 = |x: [Option<f64>; PARAMS]| [x[0], x[1], x[2], x[3]];
    // the bounds the reported parameters lie on; for Coulomb + viscous,
    // `Fs >= Fc` only where the whole map's optimum lay on it (otherwise
    // `Fs = Fc` is the model's choice, given in `reason`)
    let held = [chosen.at_bound[0], whole.at_bound[1], chosen.at_bound[2]];
    let mut active_bounds: Vec<String> = held
        .iter()
        .zip(["Fc >= 0", "Fs >= Fc", "sigma2 >= 0"])
        .filter(|(h, _)| **h)
        .map(|(_, name)| name.to_string())
        .collect();
    if w.is_some() && chosen.at_bound[3] {
        active_bounds.push("mu >= 0".into());
    }
    let mean = uu.iter().sum::<f64>() / m as f64;
    let tss: f64 = uu.iter().map(|y| (y - mean) * (y - mean)).sum();
    let rms = (chosen.rss / m as f64).sqrt();
    let outliers = outliers(&residuals(vv, uu, w, nz, &cp, chosen.mu, chosen.z));
    let load = w.map(|w| {
        let mags: Vec<f64> = w.iter().map(|x| x.abs()).collect();
        LoadDependence {
            mu: chosen.mu,
            std_err: un.se[4],
            correlation: first4(un.corr[4]),
            fitted: chosen.mu,
            reason: None,
            levels: distinct_loads(&mags),
            range: [
                mags.iter().copied().fold(f64::INFINITY, f64::min),
                mags.iter().copied().fold(0.0, f64::max),
            ],
        }
    });
    let terms = FreeTerms {
        z: chosen.z,
        se: [un.se[5], un.se[6], un.se[7]],
        corr: std::array::from_fn(|j| first4(un.corr[5 + j])),
        corr_free: std::array::from_fn(|j| std::array::from_fn(|k| un.corr[5 + j][5 + k])),
    };
    let fit = StaticFit {
        fc: cp[0],
        fs: cp[1],
        vs: cp[2],
        sigma2: cp[3],
        model,
        reason,
        std_err: first4(un.se),
        correlation: std::array::from_fn(|i| first4(un.corr[i])),
        rms,
        r2: 1.0 - chosen.rss / tss,
        points: m,
        active_bounds,
        speed_range: range,
        aicc: scores,
        stage: stage.into(),
        outliers,
        load,
        offset: None,
        gravity: None,
    };
    Ok((fit, terms))
}

/// The points whose residual is more than 4 robust standard deviations: a
/// robust scale of the residuals, which the outliers do not inflate, is
/// 1.4826 times their median absolute value (the standard deviation for
/// normal residuals).
fn outliers(residual: &[f64]) -> Vec<usize> {
    let mut abs: Vec<f64> = residual.iter().map(|r| r.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let scale = 1.4826 * abs[abs.len() / 2];
    (0..residual.len())
        .filter(|&i| scale > 0.0 && residual[i].abs() > 4.0 * scale)
        .collect()
}

/// Number of distinct load magnitudes (all `>= 0`): within 2 % of the
/// largest load of the previous distinct one count as one.
fn distinct_loads(mags: &[f64]) -> usize {
    let top = mags.iter().copied().fold(0.0, f64::max);
    let mut s = mags.to_vec();
    s.sort_by(f64::total_cmp);
    let mut count = 0;
    let mut last: Option<f64> = None;
    for x in s {
        if last.is_none_or(|l| x > l + 0.02 * l.max(top)) {
            count += 1;
            last = Some(x);
        }
    }
    count
}

/// What the asymmetric option gives: each direction fitted on its own, or
/// why it could not be.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Asymmetric {
    /// The positive direction.
    pub positive: Result<StaticFit, String>,
    /// The negative direction (fitted on `(-v, -u)`: its levels are
    /// positive numbers).
    pub negative: Result<StaticFit, String>,
}

/// Fits each direction on its own (the negative one on `(-v, -u)`). A
/// direction that cannot be fitted carries its reason, naming the
/// direction; the other is kept.
pub fn fit_asymmetric(v: &[f64], u: &[f64]) -> Result<Asymmetric, SimError> {
    if v.len() != u.len() {
        return Err(bad(format!(
            "{} velocities but {} torques",
            v.len(),
            u.len()
        )));
    }
    let side = |sign: f64, name: &str| -> Result<StaticFit, String> {
        // mirror the side to both directions so the symmetric model applies
        let (mut vv, mut uu, mut index) = (Vec::new(), Vec::new(), Vec::new());
        for (i, (&x, &y)) in v.iter().zip(u).enumerate() {
            if x * sign > 0.0 {
                vv.extend([x.abs(), -x.abs()]);
                uu.extend([y * sign, -y * sign]);
                index.push(i);
            }
        }
        if index.len() < 4 {
            return Err(format!(
                "{name} direction: too few points: {}, at least 4 are needed",
                index.len()
            ));
        }
        let mut f = fit_static_map(&vv, &uu).map_err(|e| match e {
            SimError::Invalid { reason, .. } => format!("{name} direction: {reason}"),
            other => format!("{name} direction: {other}"),
        })?;
        f.points /= 2;
        f.speed_range = if sign > 0.0 {
            SpeedRange {
                positive: f.speed_range.positive,
                negative: None,
            }
        } else {
            SpeedRange {
                positive: None,
                negative: f.speed_range.positive,
            }
        };
        let mut outliers: Vec<usize> = f.outliers.iter().map(|i| index[i / 2]).collect();
        outliers.dedup();
        f.outliers = outliers;
        Ok(f)
    };
    Ok(Asymmetric {
        positive: side(1.0, "positive"),
        negative: side(-1.0, "negative"),
    })
}

/// The directions' fits of [`fit_asymmetric`] as one symmetric map with the
/// direction offset (31b), where that is exact: both directions with the
/// same Stribeck drop `Fs - Fc`, the same `vs` and the same `sigma2`
/// within two standard errors of their difference, so that only the levels
/// differ (`Fc+ = Fc + b`, `Fc- = Fc - b`: `Fc` is their mean, `b` half
/// their difference). Refused, with the parameter and the two values,
/// where the directions differ in more than a level.
pub fn as_offset(a: &Asymmetric) -> Result<StaticFit, String> {
    let (p, n) = match (&a.positive, &a.negative) {
        (Ok(p), Ok(n)) => (p, n),
        _ => return Err("both directions must be fitted".into()),
    };
    let se = |x: Option<f64>| x.unwrap_or(0.0);
    let same = |name: &str, x: f64, y: f64, sx: Option<f64>, sy: Option<f64>| {
        let s = (se(sx).powi(2) + se(sy).powi(2)).sqrt();
        if (x - y).abs() <= 2.0 * s.max(1e-12 * x.abs().max(y.abs())) {
            Ok(())
        } else {
            Err(format!(
                "the directions' {name} differ ({} and {}, more than two standard errors of their difference, {}): not a symmetric map with an offset",
                eng(x),
                eng(y),
                eng(s)
            ))
        }
    };
    let drop = |f: &StaticFit| f.fs - f.fc;
    let drop_se = |f: &StaticFit| match (f.std_err[0], f.std_err[1]) {
        (Some(a), Some(b)) => Some((a * a + b * b).sqrt()),
        (a, b) => a.or(b),
    };
    same("sigma2", p.sigma2, n.sigma2, p.std_err[3], n.std_err[3])?;
    same(
        "Stribeck drops Fs - Fc",
        drop(p),
        drop(n),
        drop_se(p),
        drop_se(n),
    )?;
    let stribeck = drop(p) > 0.0 || drop(n) > 0.0;
    if stribeck && p.model == Model::Stribeck && n.model == Model::Stribeck {
        same(
            "Stribeck velocities vs",
            p.vs,
            n.vs,
            p.std_err[2],
            n.std_err[2],
        )?;
    }
    let mean = |x: f64, y: f64| 0.5 * (x + y);
    let half = |x: Option<f64>, y: Option<f64>| Some(0.5 * (se(x).powi(2) + se(y).powi(2)).sqrt());
    let (fc, b) = (mean(p.fc, n.fc), 0.5 * (p.fc - n.fc));
    let d = mean(drop(p), drop(n));
    let model = if d > 0.0 {
        Model::Stribeck
    } else {
        Model::CoulombViscous
    };
    let m = p.points + n.points;
    let rss = p.rms * p.rms * p.points as f64 + n.rms * n.rms * n.points as f64;
    Ok(StaticFit {
        fc,
        fs: fc + d,
        vs: if d > 0.0 {
            mean(p.vs, n.vs)
        } else {
            p.vs.min(n.vs)
        },
        sigma2: mean(p.sigma2, n.sigma2),
        model,
        reason: Some("the directions' fits as a symmetric map with the direction offset".into()),
        std_err: [
            half(p.std_err[0], n.std_err[0]),
            half(p.std_err[1], n.std_err[1]),
            half(p.std_err[2], n.std_err[2]),
            half(p.std_err[3], n.std_err[3]),
        ],
        correlation: [[None; 4]; 4],
        rms: (rss / m as f64).sqrt(),
        // the lesser of the directions'
        r2: p.r2.min(n.r2),
        points: m,
        active_bounds: Vec::new(),
        speed_range: SpeedRange {
            positive: p.speed_range.positive,
            negative: n.speed_range.negative,
        },
        aicc: [p.aicc[0] + n.aicc[0], p.aicc[1] + n.aicc[1]],
        stage: "directions".into(),
        outliers: Vec::new(),
        load: None,
        offset: Some(Offset {
            b,
            std_err: half(p.std_err[0], n.std_err[0]),
            correlation: [None; 4],
            fitted: b,
            reason: None,
        }),
        gravity: None,
    })
}
