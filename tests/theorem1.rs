//! Theorem 1 along closed loops: with `k_i = 0`, gains from (21) and the
//! measured load acceleration in (9), on a plant whose friction is exactly
//! the modified LuGre model, the Lyapunov function (24) does not increase
//! beyond discretisation error and `e -> 0`. A sign error in any of (16)-(18)
//! makes it increase: an independent transcription of FB-A with each sign
//! flipped in turn shows it.

mod common;
use common::*;
use hafc_core::lugre::{LuGreConfig, Sigma};
use hafc_core::nalgebra::Vector3;
use hafc_core::{Input, Real, Scheme};

const DT: f64 = 1e-4;
const SUB: usize = 10;
const H: f64 = 0.02;

/// Signs of the three update laws in an oracle transcription of FB-A
/// (`+1` = as in the method).
#[derive(Clone, Copy, Debug)]
struct Signs {
    s16: f64,
    s17: f64,
    s18: f64,
}

/// FB-A (16)-(18), transcribed from the method independently of the crate's
/// observer, with the same exact internal-state step.
struct Oracle {
    k: Vector3<f64>,
    z0: f64,
    z1: f64,
    signs: Signs,
    gamma: [f64; 5],
}

impl Oracle {
    fn step(&mut self, v: f64, p: f64) -> f64 {
        let m = LuGreConfig {
            beta: BETA,
            fc: FC,
            fs: FS,
            vs: VS,
        }
        .try_build()
        .unwrap();
        let st = m.internal_step(v, DT);
        let phi = st.regressor(v, self.z0, self.z1);
        let f = self.k.dot(&phi);
        for i in 0..3 {
            self.k[i] -= self.signs.s16 * DT * self.gamma[i] * phi[i] * p;
        }
        self.z0 = st.apply(self.z0, -self.signs.s17 * self.gamma[3] * p);
        self.z1 = st.apply(self.z1, 0.0) + self.signs.s18 * self.gamma[4] * p * st.gain / BETA;
        f
    }
}

struct Run {
    v: Vec<f64>,
    e_final_rms: f64,
    e_first_rms: f64,
    /// Smallest component of `Khat` along the run.
    k_min: f64,
}

/// Lyapunov function (24).
fn lyapunov(p: f64, k_hat: &Vector3<f64>, z: f64, z0: f64, z1: f64, gamma: &[f64; 5]) -> f64 {
    let k = TRUE.to_k(BETA);
    let kt = k - k_hat;
    let (k1, k2) = (TRUE.sigma0, BETA * TRUE.sigma1);
    0.5 * JM * p * p
        + 0.5 * (kt[0] * kt[0] / gamma[0] + kt[1] * kt[1] / gamma[1] + kt[2] * kt[2] / gamma[2])
        + k1 / (2.0 * gamma[3]) * (z - z0).powi(2)
        + k2 / (2.0 * gamma[4]) * (z - z1).powi(2)
}

/// Theorem-1 closed loop over `execs` executions of a 1 s task. With
/// `oracle`, the friction estimate comes from the oracle transcription
/// (added to a No-Comp compensator's torque, which is otherwise identical).
fn run<T: Real>(oracle: Option<Signs>, execs: usize) -> Run {
    let half = Sigma {
        sigma0: TRUE.sigma0 / 2.0,
        sigma1: TRUE.sigma1 / 2.0,
        sigma2: TRUE.sigma2 / 2.0,
    };
    run_from::<T>(oracle, execs, half)
}

/// [`run`] with the observers starting at `init`.
fn run_from<T: Real>(oracle: Option<Signs>, execs: usize, init: Sigma<f64>) -> Run {
    let base = config::<T>(
        if oracle.is_some() {
            Scheme::NoComp
        } else {
            Scheme::FbA
        },
        DT,
    );
    let mut cfg = base.theorem1(T::of(H));
    cfg.observer.initial = Sigma {
        sigma0: T::of(init.sigma0),
        sigma1: T::of(init.sigma1),
        sigma2: T::of(init.sigma2),
    };
    let o = &cfg.observer;
    let gamma = [
        o.gamma[0].to_f64(),
        o.gamma[1].to_f64(),
        o.gamma[2].to_f64(),
        o.gamma3.to_f64(),
        o.gamma4.to_f64(),
    ];
    let comp = cfg.try_build().unwrap();
    let mut st = comp.state();
    let mut orc = oracle.map(|signs| Oracle {
        k: init.to_k(BETA),
        z0: 0.0,
        z1: 0.0,
        signs,
        gamma,
    });
    let mut plant = RigidPlant::new();
    let samples = (1.0 / DT) as usize;
    let mut out = Run {
        v: Vec::new(),
        e_final_rms: 0.0,
        e_first_rms: 0.0,
        k_min: f64::INFINITY,
    };
    for ex in 0..execs {
        let mut sum = 0.0;
        for i in 0..samples {
            let r = task::<T>(i as f64 * DT, 0.2, 1.0);
            let o = comp.step(
                &mut st,
                &Input {
                    theta_m: T::of(plant.theta),
                    omega_m: Some(T::of(plant.omega)),
                    reference: r,
                    load_acceleration: Some(T::of(plant.accel / N)),
                    theta_l_hat: None,
                    load_velocity_ahead: None,
                    torque_feedforward: Default::default(),
                },
            );
            if o.flags.rejected || o.flags.saturated {
                // Only a wrong-signed oracle may drive the loop into the
                // torque limit: that is unbounded growth of V.
                assert!(orc.is_some(), "sample {i}: {o:?}");
                out.v.push(f64::INFINITY);
                return out;
            }
            let p = o.p.to_f64();
            let (u, k_hat, z0, z1) = match orc.as_mut() {
                Some(orc) => {
                    let f = orc.step(plant.omega, p);
                    (o.u.to_f64() + f, orc.k, orc.z0, orc.z1)
                }
                None => {
                    let k = Vector3::new(
                        o.k_hat[0].to_f64(),
                        o.k_hat[1].to_f64(),
                        o.k_hat[2].to_f64(),
                    );
                    (o.u.to_f64(), k, o.z_hat[0].to_f64(), o.z_hat[1].to_f64())
                }
            };
            out.k_min = out.k_min.min(k_hat.min());
            // V is evaluated after the plant step: post-update estimates
            // against the plant's new state and the next reference.
            plant.advance(u, DT, SUB);
            let e = o.e.to_f64();
            sum += e * e;
            out.v
                .push(lyapunov_after(&comp, &st, &plant, k_hat, z0, z1, &gamma, i));
        }
        let rms = (sum / samples as f64).sqrt();
        if ex == 0 {
            out.e_first_rms = rms;
        }
        out.e_final_rms = rms;
        comp.end_execution(&mut st);
    }
    out
}

/// V (24) at the state after a sample: `p` from the plant's new state
/// against the reference at the next instant.
#[allow(clippy::too_many_arguments)]
fn lyapunov_after<T: Real>(
    comp: &hafc_core::Compensator<T>,
    st: &hafc_core::CompensatorState<T>,
    plant: &RigidPlant,
    k_hat: Vector3<f64>,
    z0: f64,
    z1: f64,
    gamma: &[f64; 5],
    i: usize,
) -> f64 {
    // The motor reference at the next instant, from a copy of F1's state.
    let mut rs = st.reference;
    let r = task::<T>((i + 1) as f64 * DT, 0.2, 1.0);
    let m = comp.reference().step(&mut rs, &r);
    let e = plant.theta - m.theta.to_f64();
    let e_dot = plant.omega - m.velocity.to_f64();
    let p = e_dot + comp.observer().k_s().to_f64() * e;
    lyapunov(p, &k_hat, plant.z, z0, z1, gamma)
}

/// Largest rise of `v` above its running minimum, relative to `v[0]`.
fn worst_rise(v: &[f64]) -> f64 {
    let mut min = v[0];
    let mut worst = 0.0f64;
    for &x in v {
        worst = worst.max(x - min);
        min = min.min(x);
    }
    worst / v[0]
}

fn theorem1_holds<T: Real>(rise_tol: f64) {
    let r = run::<T>(None, 5);
    let v0 = r.v[0];
    let v_end = *r.v.last().unwrap();
    let rise = worst_rise(&r.v);
    println!(
        "V(0) = {v0:.4e}, V(end) = {v_end:.4e}, worst rise {rise:.2e} V(0), e_rms first {:.3e} last {:.3e}",
        r.e_first_rms, r.e_final_rms
    );
    assert!(rise < rise_tol, "V rose by {rise:.3e} of V(0)");
    assert!(v_end < 0.9 * v0, "V did not decrease: {v0} -> {v_end}");
    assert!(r.e_final_rms < 0.5 * r.e_first_rms, "e did not shrink");
}

#[test]
fn theorem1_f64() {
    theorem1_holds::<f64>(1e-4);
}

#[test]
fn theorem1_f32() {
    theorem1_holds::<f32>(1e-3);
}

/// The projection of `Khat` onto `K >= 0` (crate::observer) keeps Theorem 1:
/// started on the boundary (`sigma1 = sigma2 = 0`, so `k0 = k2 = 0`), the
/// unprojected law (the oracle) drives a component negative, the crate's
/// stays at or above zero, and V still does not rise.
#[test]
fn projection_keeps_theorem1() {
    let edge = Sigma {
        sigma0: TRUE.sigma0 / 2.0,
        sigma1: 0.0,
        sigma2: 0.0,
    };
    let free = run_from::<f64>(
        Some(Signs {
            s16: 1.0,
            s17: 1.0,
            s18: 1.0,
        }),
        3,
        edge,
    );
    assert!(free.k_min < 0.0, "the projection is never needed here");
    let r = run_from::<f64>(None, 3, edge);
    let rise = worst_rise(&r.v);
    println!(
        "unprojected min Khat {:.3e}, projected {:.3e}; worst rise of V {rise:.2e} V(0)",
        free.k_min, r.k_min
    );
    assert!(r.k_min >= 0.0);
    assert!(rise < 1e-4, "V rose by {rise:.3e} of V(0)");
    assert!(*r.v.last().unwrap() < 0.9 * r.v[0]);
}

#[test]
fn oracle_matches_crate() {
    let a = run::<f64>(None, 1);
    let b = run::<f64>(
        Some(Signs {
            s16: 1.0,
            s17: 1.0,
            s18: 1.0,
        }),
        1,
    );
    for (x, y) in a.v.iter().zip(&b.v) {
        assert!((x - y).abs() <= 1e-9 * x.abs(), "{x} vs {y}");
    }
}

#[test]
fn sign_errors_make_v_grow() {
    let ok = worst_rise(
        &run::<f64>(
            Some(Signs {
                s16: 1.0,
                s17: 1.0,
                s18: 1.0,
            }),
            2,
        )
        .v,
    );
    for signs in [
        Signs {
            s16: -1.0,
            s17: 1.0,
            s18: 1.0,
        },
        Signs {
            s16: 1.0,
            s17: -1.0,
            s18: 1.0,
        },
        Signs {
            s16: 1.0,
            s17: 1.0,
            s18: -1.0,
        },
    ] {
        let rise = worst_rise(&run::<f64>(Some(signs), 2).v);
        println!("{signs:?}: worst rise of V {rise:.3e} V(0) (correct signs: {ok:.3e})");
        assert!(
            rise > 100.0 * ok.max(1e-9),
            "{signs:?} did not make V grow: {rise}"
        );
    }
}
