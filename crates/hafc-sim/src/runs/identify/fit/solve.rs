//! The fit's numerics: (31) and its gradient, the exact search over `vs`
//! with non-negative least squares for the linear parameters, the local
//! Levenberg-Marquardt refinement, AICc and the standard errors.

use super::*;

/// (31) with (5), both hafc-core's, at the parameters
/// `p = [Fc, Fs, vs, sigma2]` the fit moves (its Jacobian below).
pub(super) fn map(p: &Vector4<f64>, v: f64) -> f64 {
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
pub(super) fn gradient(p: &Vector4<f64>, v: f64) -> [f64; 4] {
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

pub(super) struct Problem<'a> {
    pub(super) v: &'a [f64],
    pub(super) u: &'a [f64],
    pub(super) p: Vector4<f64>,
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

/// A candidate optimum: parameters, residual sum of squares, bounds held.
#[derive(Debug, Clone, Copy)]
pub(super) struct Candidate {
    pub(super) p: Vector4<f64>,
    /// The load-torque coefficient (0 without a load column).
    pub(super) mu: f64,
    /// The free terms' coefficients (0 beyond those given).
    pub(super) z: [f64; 3],
    pub(super) rss: f64,
    /// Which of `Fc, d, sigma2, mu` sit at 0 (`mu`: also without a load
    /// column).
    pub(super) at_bound: [bool; 4],
}

/// Non-negative least squares on up to four columns, exactly: the best of
/// the unconstrained solutions on each subset of columns that is feasible,
/// with the `free` columns (unbounded: an offset, a gravity torque) in
/// every subset. Returns the bounded and the free coefficients and the
/// residual sum of squares.
pub(super) fn nnls(cols: &[Vec<f64>], y: &[f64], free: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>, f64) {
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
pub(super) fn load_column(vv: &[f64], w: &[f64]) -> Vec<f64> {
    vv.iter()
        .zip(w)
        .map(|(v, w)| w.abs() * v.signum())
        .collect()
}

/// The non-negative least squares of `cols` (with the load column, when
/// there is one, as the last) and the free columns `nz` to `uu`: the
/// coefficients, the load's, the free columns' and the residual.
pub(super) fn nnls_loaded(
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
pub(super) fn at_vs(
    vv: &[f64],
    uu: &[f64],
    w: Option<&[f64]>,
    nz: &[Vec<f64>],
    vs: f64,
) -> Candidate {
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
pub(super) fn global(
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
pub(super) fn local(vv: &[f64], uu: &[f64], lo: f64, hi: f64) -> Option<Candidate> {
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
pub(super) fn residuals(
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
pub(super) fn aicc(rss: f64, m: usize, k: usize) -> f64 {
    let (m, k) = (m as f64, k as f64);
    m * (rss.max(f64::MIN_POSITIVE) / m).ln() + 2.0 * k + 2.0 * k * (k + 1.0) / (m - k - 1.0)
}

/// The parameters the uncertainty covers: `[Fc, Fs, vs, sigma2, mu]` and
/// up to three free terms.
pub(super) const PARAMS: usize = 8;

/// Standard errors, correlations and covariances of `[Fc, Fs, vs,
/// sigma2, mu, z0, z1, z2]`.
pub(super) struct Uncertainty {
    pub(super) se: [Option<f64>; PARAMS],
    pub(super) corr: [[Option<f64>; PARAMS]; PARAMS],
    pub(super) cov: [[Option<f64>; PARAMS]; PARAMS],
}

/// Standard errors and correlations over the free parameters (`free[i]`:
/// parameter `i` of `[Fc, Fs, vs, sigma2, mu, z0, z1, z2]` is free);
/// `jac(i)` gives the model's gradient in the parameters at point `i`.
pub(super) fn uncertainty(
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
pub(super) struct FreeTerms {
    pub(super) z: [f64; 3],
    pub(super) se: [Option<f64>; 3],
    pub(super) corr: [[Option<f64>; 4]; 3],
    pub(super) corr_free: [[Option<f64>; 3]; 3],
}

/// The fit on points at non-zero speed that passed [`check_points`], with
/// the load term where `w` gives the points' loads and the free (unbounded)
/// terms `nz` (columns of regressors, at most three).
pub(super) fn fit_nonzero(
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
    let (whole, stage, cv) = candidates(vv, uu, w, nz, lo, hi);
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
    let reason = why_not_whole(&whole, &uw, vv, lo, scores);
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
    let chosen = Chosen {
        c: chosen,
        model,
        reason,
        un,
        whole_on_drop_bound: whole.at_bound[1],
        scores,
        stage,
    };
    Ok(chosen.report(vv, uu, w, nz, range))
}

/// The whole map's optimum (the exact search, or the local refinement
/// where it is better and there are no extra terms) and its stage, and
/// Coulomb + viscous (the drop held at 0).
fn candidates(
    vv: &[f64],
    uu: &[f64],
    w: Option<&[f64]>,
    nz: &[Vec<f64>],
    lo: f64,
    hi: f64,
) -> (Candidate, &'static str, Candidate) {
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
    let sgn: Vec<f64> = vv.iter().map(|v| v.signum()).collect();
    let (x, mu_cv, z_cv, rss_cv) = nnls_loaded(vec![sgn, vv.to_vec()], vv, uu, w, nz);
    let cv = Candidate {
        p: Vector4::new(x[0], x[0], lo, x[1]),
        mu: mu_cv,
        z: z_cv,
        rss: rss_cv,
        at_bound: [x[0] == 0.0, true, x[1] == 0.0, mu_cv == 0.0],
    };
    (whole, stage, cv)
}

/// Why the whole map is not kept (`None`: it is): no drop at its optimum,
/// too few speeds, a Stribeck velocity below the slowest point, a singular
/// fit, a drop within two standard errors of zero, or no gain in AICc.
fn why_not_whole(
    whole: &Candidate,
    uw: &Uncertainty,
    vv: &[f64],
    lo: f64,
    scores: [f64; 2],
) -> Option<String> {
    let se_whole = uw.se;
    let drop = whole.p[1] - whole.p[0];
    // the standard error of the drop Fs - Fc, from the covariance of Fc, Fs
    let se_drop = match (uw.cov[0][0], uw.cov[1][1], uw.cov[0][1]) {
        (Some(a), Some(b), Some(c)) => Some((a + b - 2.0 * c).max(0.0).sqrt()),
        (None, Some(b), _) => Some(b.max(0.0).sqrt()),
        _ => None,
    };
    if whole.at_bound[1] {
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
    }
}

/// The model the fit chose, with what the report says of it.
struct Chosen {
    c: Candidate,
    model: Model,
    reason: Option<String>,
    un: Uncertainty,
    /// The whole map's optimum lay on `Fs >= Fc`.
    whole_on_drop_bound: bool,
    scores: [f64; 2],
    stage: &'static str,
}

impl Chosen {
    /// The fit as reported, and the free terms' values and errors.
    fn report(
        self,
        vv: &[f64],
        uu: &[f64],
        w: Option<&[f64]>,
        nz: &[Vec<f64>],
        range: SpeedRange,
    ) -> (StaticFit, FreeTerms) {
        let (chosen, un, m) = (self.c, &self.un, vv.len());
        let cp = chosen.p;
        let first4 = |x: [Option<f64>; PARAMS]| [x[0], x[1], x[2], x[3]];
        // the bounds the reported parameters lie on; for Coulomb + viscous,
        // `Fs >= Fc` only where the whole map's optimum lay on it (otherwise
        // `Fs = Fc` is the model's choice, given in `reason`)
        let held = [
            chosen.at_bound[0],
            self.whole_on_drop_bound,
            chosen.at_bound[2],
        ];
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
            model: self.model,
            reason: self.reason,
            std_err: first4(un.se),
            correlation: std::array::from_fn(|i| first4(un.corr[i])),
            rms,
            r2: 1.0 - chosen.rss / tss,
            points: m,
            active_bounds,
            speed_range: range,
            aicc: self.scores,
            stage: self.stage.into(),
            outliers,
            load,
            offset: None,
            gravity: None,
        };
        (fit, terms)
    }
}

/// The points whose residual is more than 4 robust standard deviations: a
/// robust scale of the residuals, which the outliers do not inflate, is
/// 1.4826 times their median absolute value (the standard deviation for
/// normal residuals).
pub(super) fn outliers(residual: &[f64]) -> Vec<usize> {
    let mut abs: Vec<f64> = residual.iter().map(|r| r.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let scale = 1.4826 * abs[abs.len() / 2];
    (0..residual.len())
        .filter(|&i| scale > 0.0 && residual[i].abs() > 4.0 * scale)
        .collect()
}

/// Number of distinct load magnitudes (all `>= 0`): within 2 % of the
/// largest load of the previous distinct one count as one.
pub(super) fn distinct_loads(mags: &[f64]) -> usize {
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
