//! Closed loops in the paper's setting (`k_i != 0`, desired load
//! acceleration in (9), velocity by differencing the encoder angle) on the
//! rigid plant whose friction is exactly the modified LuGre model: the
//! adaptive schemes reduce the tracking error over repeated executions and
//! move `Khat` towards the true `K`; they beat the non-adaptive schemes.
//!
//! Identifiability: in gross sliding `z` sits at `sgn(v) g(v)/beta`, so
//! `Phi_2 = -v/beta` is collinear with `Phi_0 = v`: only `k1 = sigma0` and the
//! combination `k0 - k2/beta = sigma2` shape the friction along such a task;
//! `k0` and `k2` separately need pre-sliding excitation (the paper fixes
//! `k2`). The test therefore checks `k1` and the friction estimate itself.

mod common;
use common::*;
use hafc_core::{Input, Real, Scheme};

const DT: f64 = 1e-3;
const SUB: usize = 100;

struct Result {
    /// `Theta_m,k` (30) per execution, rad.
    theta: Vec<f64>,
    /// `|k1hat - k1| / k1` at the end of each execution.
    k1_err: Vec<f64>,
    /// RMS of `Fhat - F` over each execution, N m.
    f_err: Vec<f64>,
}

fn run<T: Real>(scheme: Scheme, execs: usize) -> Result {
    let mut cfg = config::<T>(scheme, DT);
    // At 1 kHz with a differenced, quantised velocity the internal-state
    // corrections must be gentler than in the 10 kHz Theorem 1 loop.
    cfg.observer.gamma = [T::of(1e-2), T::of(1e5), T::of(1.0)];
    cfg.observer.gamma3 = T::of(0.01);
    cfg.observer.gamma4 = T::of(0.01);
    let comp = cfg.try_build().unwrap();
    let mut st = comp.state();
    let mut plant = RigidPlant::new();
    let n = (2.0 / DT) as usize;
    let mut res = Result {
        theta: vec![],
        k1_err: vec![],
        f_err: vec![],
    };
    let mut k1 = 0.0;
    for _ in 0..execs {
        let mut f2 = 0.0;
        for i in 0..n {
            let o = comp.step(
                &mut st,
                &Input {
                    // a 20,000 count/rev encoder
                    theta_m: T::of(
                        (plant.theta / (2.0 * core::f64::consts::PI / 20_000.0)).round()
                            * (2.0 * core::f64::consts::PI / 20_000.0),
                    ),
                    reference: task::<T>(i as f64 * DT, 0.2, 2.0),
                    ..Default::default()
                },
            );
            assert!(
                !o.flags.rejected && !o.flags.saturated,
                "{} sample {i}: {o:?}",
                scheme.name()
            );
            k1 = o.k_hat[1].to_f64();
            f2 += (o.f_hat.to_f64() - RigidPlant::friction(plant.omega, plant.z)).powi(2);
            plant.advance(o.u.to_f64(), DT, SUB);
        }
        res.theta.push(comp.end_execution(&mut st).theta.to_f64());
        res.k1_err.push((k1 - TRUE.sigma0).abs() / TRUE.sigma0);
        res.f_err.push((f2 / n as f64).sqrt());
    }
    res
}

fn adaptive_schemes_converge<T: Real>() {
    let execs = 15;
    let none = run::<T>(Scheme::NoComp, 2);
    let ffc = run::<T>(Scheme::FfC, 2);
    for scheme in [Scheme::FbA, Scheme::FfA] {
        let r = run::<T>(scheme, execs);
        let (first, last) = (r.theta[0], *r.theta.last().unwrap());
        let (f_first, f_last) = (r.f_err[0], *r.f_err.last().unwrap());
        let k1_last = *r.k1_err.last().unwrap();
        println!(
            "{}: Theta_m {first:.4e} -> {last:.4e} rad (No-Comp {:.4e}, FF-C {:.4e}); \
             |k1hat - k1|/k1 0.5 -> {k1_last:.3}; RMS(Fhat - F) {f_first:.3e} -> {f_last:.3e} N m",
            scheme.name(),
            none.theta[1],
            ffc.theta[1]
        );
        assert!(last < 0.5 * first, "{}: error not reduced", scheme.name());
        assert!(
            last < 0.25 * none.theta[1],
            "{}: not much better than No-Comp",
            scheme.name()
        );
        assert!(
            last < ffc.theta[1],
            "{}: not better than FF-C",
            scheme.name()
        );
        assert!(
            k1_last < 0.1,
            "{}: k1hat did not approach sigma0",
            scheme.name()
        );
        assert!(
            f_last < 0.5 * f_first,
            "{}: friction estimate did not improve",
            scheme.name()
        );
    }
}

#[test]
fn adaptive_converge_f64() {
    adaptive_schemes_converge::<f64>();
}

#[test]
fn adaptive_converge_f32() {
    adaptive_schemes_converge::<f32>();
}
