//! What the fit refuses and reports: a gravity torque the points do not
//! separate, a map that explains nothing, points that cannot carry a fit.

use super::*;

/// The gravity torque of a fit whose first two free terms were `gcols`.
pub(super) fn gravity_of(terms: &FreeTerms, gcols: &[Vec<f64>]) -> GravityFit {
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
pub(super) fn separable(g: &GravityFit) -> Result<(), SimError> {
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
pub(super) fn explains_something(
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
pub(super) fn check_points(v: &[f64], u: &[f64]) -> Result<SpeedRange, SimError> {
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
pub(super) fn distinct_speeds(v: &[f64]) -> usize {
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
