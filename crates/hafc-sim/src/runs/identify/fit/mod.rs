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

mod checks;
mod directions;
mod solve;

use checks::*;
pub use checks::{EXPLAINS_LEVEL, GRAVITY_CORRELATION, GRAVITY_SPAN};
pub use directions::{as_offset, fit_asymmetric, Asymmetric};
use solve::*;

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
