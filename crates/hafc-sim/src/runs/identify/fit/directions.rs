//! Each direction fitted on its own (`--asymmetric`), and the directions as
//! one symmetric map with an offset where that is exact.

use super::*;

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
