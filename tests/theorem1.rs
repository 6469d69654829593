//! Theorem 1 along closed loops: with `k_i = 0`, gains from (21) and the
//! measured load acceleration in (9), on a plant whose friction is exactly
//! the modified LuGre model, the Lyapunov function (24) does not increase
//! beyond discretisation error and `e -> 0`. A sign error in any of (16)-(18)
//! makes it increase: an independent transcription of FB-A with each sign
//! flipped in turn shows it. The same holds with the load-torque term (7a)
//! in the plant and in the observer, (16a) and (18a), and the terms they add
//! to (24), and with the payload laws (9a) and (9b), whose flipped signs
//! (the crate's laws with each increment reversed) make V grow too; with
//! the direction offset (31b) known to the compensator, Theorem 1 holds on
//! a plant with one.

mod common;
use common::*;
use hafc_core::lugre::{LuGreConfig, Sigma};
use hafc_core::nalgebra::Vector3;
use hafc_core::observer::LoadTorqueConfig;
use hafc_core::payload::PayloadConfig;
use hafc_core::{Input, Real, Scheme};

const DT: f64 = 1e-4;
const SUB: usize = 10;
const H: f64 = 0.02;

/// Signs of the update laws in an oracle transcription of FB-A
/// (`+1` = as in the method).
#[derive(Clone, Copy, Debug)]
struct Signs {
    s16: f64,
    s17: f64,
    s18: f64,
    s16a: f64,
    s18a: f64,
}

const OK: Signs = Signs {
    s16: 1.0,
    s17: 1.0,
    s18: 1.0,
    s16a: 1.0,
    s18a: 1.0,
};

/// The load-torque term (7a): the plant's `mu` and the gains of (16a), (18a).
#[derive(Clone, Copy, Debug)]
struct LoadTerm {
    mu: f64,
    gamma: f64,
    gamma5: f64,
}

/// A load-dependent friction about half the Coulomb level at the task's peak
/// torque (`mu |tau| = 4 * 0.2 * 3.95 / 80 = 0.04 N m`).
const LOAD: LoadTerm = LoadTerm {
    mu: 4.0,
    gamma: 300.0,
    gamma5: 0.1,
};

/// FB-A (16)-(18), transcribed from the method independently of the crate's
/// observer, with the same exact internal-state step.
struct Oracle {
    k: Vector3<f64>,
    z0: f64,
    z1: f64,
    mu: f64,
    z2: f64,
    signs: Signs,
    gamma: [f64; 5],
    load: Option<LoadTerm>,
}

impl Oracle {
    fn step(&mut self, v: f64, tau: f64, p: f64) -> f64 {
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
        let mut f = self.k.dot(&phi);
        for i in 0..3 {
            self.k[i] -= self.signs.s16 * DT * self.gamma[i] * phi[i] * p;
        }
        if let Some(l) = self.load {
            let c = BETA * tau.abs() / st.g;
            f += self.mu * c * self.z2;
            self.mu -= self.signs.s16a * DT * l.gamma * c * self.z2 * p;
            self.z2 = st.apply(self.z2, -self.signs.s18a * l.gamma5 * c * p);
        }
        self.z0 = st.apply(self.z0, -self.signs.s17 * self.gamma[3] * p);
        self.z1 = st.apply(self.z1, 0.0) + self.signs.s18 * self.gamma[4] * p * st.gain / BETA;
        f
    }
}

struct Run {
    v: Vec<f64>,
    /// `muhat` at the end (with the load-torque term).
    mu_final: f64,
    /// `Jlhat` at the end.
    j_l_final: f64,
    /// `Ghat` at the end.
    g_final: [f64; 2],
    e_final_rms: f64,
    e_first_rms: f64,
    /// Smallest component of `Khat` along the run.
    k_min: f64,
}

/// The estimates V is evaluated on: `Khat, zhat0, zhat1, muhat, zhat2` and
/// the payload estimate `Jlhat`.
#[derive(Clone, Copy, Debug)]
struct Estimates {
    k: Vector3<f64>,
    z0: f64,
    z1: f64,
    mu: f64,
    z2: f64,
    j_l: f64,
    g: [f64; 2],
}

/// The estimate a run adds: the payload's inertia (9a) (the compensator
/// configured with half the plant's) or its gravity torque (9b) (the plant
/// holding [`GRAVITY`], the compensator starting from none), with the gain.
/// A negative gain is the law with its sign flipped: the crate adapts with
/// the gain's magnitude and each sample's increment of `Jlhat` (or
/// `Ghat`) is reversed before the next sample, projected as the crate
/// projects it.
#[derive(Clone, Copy, Debug)]
enum Unknown {
    Inertia(f64),
    Gravity(f64),
    /// The direction offset (31b): the plant holding [`OFFSET`], the
    /// compensator given the offset `b` (its map's).
    Offset(f64),
}

/// The rigid plant's direction offset, N m (a constant torque on the motor,
/// half the Coulomb level).
const OFFSET: f64 = 0.04;

impl Unknown {
    /// The estimate after the crate's step with its increment reversed
    /// where the sign is flipped (the projections onto `[JL/4, 2 JL]` and
    /// `|Ghat| <= 100` of [`run_from`]).
    fn flip<T: Real>(self, st: &mut hafc_core::CompensatorState<T>, before: (T, [T; 2])) {
        match self {
            Unknown::Inertia(g) if g < 0.0 => {
                let (j0, j1) = (before.0.to_f64(), st.j_l_hat.to_f64());
                st.j_l_hat = T::of((2.0 * j0 - j1).clamp(JL / 4.0, 2.0 * JL));
            }
            Unknown::Gravity(g) if g < 0.0 => {
                let x = [
                    2.0 * before.1[0].to_f64() - st.g_hat[0].to_f64(),
                    2.0 * before.1[1].to_f64() - st.g_hat[1].to_f64(),
                ];
                let r = x[0].hypot(x[1]);
                let scale = if r > 100.0 { 100.0 / r } else { 1.0 };
                st.g_hat = [T::of(x[0] * scale), T::of(x[1] * scale)];
            }
            _ => {}
        }
    }
}

/// The rigid plant's gravity torque `[G_s, G_c]`, N m (load side): 0.05 and
/// 0.0125 N m at the motor, against a Coulomb level of 0.08 N m.
const GRAVITY: [f64; 2] = [1.0, 4.0];

/// The gain of (9b) in its test.
const GRAVITY_GAMMA: f64 = 2e3;

/// The payload estimate (9a): the compensator configured with half the
/// plant's load inertia, `gamma_J`.
const PAYLOAD_GAMMA: f64 = 2e3;

/// Lyapunov function (24), with the load-torque term's
/// `1/2 mut^2 / gamma_mu + mu/(2 gamma5) zt2^2` and the payload estimate's
/// `1/2 Jt^2 / gamma_J` or `1/2 |Gt|^2 / gamma_G` where they are on.
fn lyapunov(
    p: f64,
    x: &Estimates,
    z: f64,
    gamma: &[f64; 5],
    load: Option<LoadTerm>,
    payload: Option<Unknown>,
) -> f64 {
    let k = TRUE.to_k(BETA);
    let kt = k - x.k;
    let (k1, k2) = (TRUE.sigma0, BETA * TRUE.sigma1);
    let extra = load.map_or(0.0, |l| {
        0.5 * (l.mu - x.mu).powi(2) / l.gamma + l.mu / (2.0 * l.gamma5) * (z - x.z2).powi(2)
    });
    let inertia = match payload {
        Some(Unknown::Inertia(g)) => 0.5 * (JL - x.j_l).powi(2) / g.abs(),
        Some(Unknown::Gravity(g)) => {
            0.5 * ((GRAVITY[0] - x.g[0]).powi(2) + (GRAVITY[1] - x.g[1]).powi(2)) / g.abs()
        }
        Some(Unknown::Offset(_)) => 0.0,
        None => 0.0,
    };
    0.5 * JM * p * p
        + 0.5 * (kt[0] * kt[0] / gamma[0] + kt[1] * kt[1] / gamma[1] + kt[2] * kt[2] / gamma[2])
        + k1 / (2.0 * gamma[3]) * (z - x.z0).powi(2)
        + k2 / (2.0 * gamma[4]) * (z - x.z1).powi(2)
        + extra
        + inertia
}

/// Theorem-1 closed loop over `execs` executions of a 1 s task. With
/// `oracle`, the friction estimate comes from the oracle transcription
/// (added to a No-Comp compensator's torque, which is otherwise identical).
fn run<T: Real>(oracle: Option<Signs>, execs: usize, load: Option<LoadTerm>) -> Run {
    let half = Sigma {
        sigma0: TRUE.sigma0 / 2.0,
        sigma1: TRUE.sigma1 / 2.0,
        sigma2: TRUE.sigma2 / 2.0,
    };
    run_from::<T>(oracle, execs, half, load, None)
}

/// [`run`] with the observers starting at `init` (and `mu(0) = mu/2`),
/// and the estimate `payload` adds ([`Unknown`]).
fn run_from<T: Real>(
    oracle: Option<Signs>,
    execs: usize,
    init: Sigma<f64>,
    load: Option<LoadTerm>,
    payload: Option<Unknown>,
) -> Run {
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
    if let (Some(l), None) = (load, oracle) {
        cfg.observer.load_torque = LoadTorqueConfig {
            gamma: T::of(l.gamma),
            gamma5: T::of(l.gamma5),
            initial: T::of(l.mu / 2.0),
        };
    }
    match payload {
        Some(Unknown::Inertia(g)) => {
            cfg.joint.j_l = T::of(JL / 2.0);
            cfg.payload = PayloadConfig {
                gamma: T::of(g.abs()),
                j_min: T::of(JL / 4.0),
                j_max: T::of(2.0 * JL),
                min_acceleration: T::zero(),
                ..PayloadConfig::off()
            };
        }
        Some(Unknown::Offset(b)) => {
            cfg.offset = hafc_core::offset::OffsetConfig { b: T::of(b) };
        }
        Some(Unknown::Gravity(g)) => {
            // no acceleration guard: Theorem 1's law on p everywhere the
            // reference moves (k_i = 0 here, so eps = p)
            cfg.payload = PayloadConfig {
                gravity_gamma: T::of(g.abs()),
                gravity_max: T::of(100.0),
                min_acceleration: T::of(1e9),
                ..PayloadConfig::off()
            };
        }
        None => {}
    }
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
        mu: load.map_or(0.0, |l| l.mu / 2.0),
        z2: 0.0,
        signs,
        gamma,
        load,
    });
    let mut plant = RigidPlant::new();
    plant.mu = load.map_or(0.0, |l| l.mu);
    if let Some(Unknown::Gravity(_)) = payload {
        plant.gravity = GRAVITY;
    }
    if let Some(Unknown::Offset(_)) = payload {
        plant.offset = OFFSET;
    }
    let samples = (1.0 / DT) as usize;
    let mut out = Run {
        v: Vec::new(),
        mu_final: 0.0,
        j_l_final: 0.0,
        g_final: [0.0; 2],
        e_final_rms: 0.0,
        e_first_rms: 0.0,
        k_min: f64::INFINITY,
    };
    for ex in 0..execs {
        let mut sum = 0.0;
        for i in 0..samples {
            let r = task::<T>(i as f64 * DT, 0.2, 1.0);
            // the transmitted torque the compensator takes, (Jl th_ld'')/N
            // (no load compensation), held by the plant over the sample
            plant.tau = JL * r.acceleration.to_f64() / N;
            let before = (st.j_l_hat, st.g_hat);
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
                    joint_torque: None,
                },
            );
            if o.flags.rejected || o.flags.saturated {
                // Only a wrong-signed oracle or payload law may drive the
                // loop into the torque limit: that is unbounded growth of V.
                let flipped = matches!(
                    payload,
                    Some(Unknown::Inertia(g) | Unknown::Gravity(g)) if g < 0.0
                );
                assert!(orc.is_some() || flipped, "sample {i}: {o:?}");
                out.v.push(f64::INFINITY);
                return out;
            }
            if let Some(w) = payload {
                w.flip(&mut st, before);
            }
            let p = o.p.to_f64();
            let (u, x) = match orc.as_mut() {
                Some(orc) => {
                    let f = orc.step(plant.omega, plant.tau, p);
                    let x = Estimates {
                        k: orc.k,
                        z0: orc.z0,
                        z1: orc.z1,
                        mu: orc.mu,
                        z2: orc.z2,
                        j_l: st.j_l_hat.to_f64(),
                        g: [st.g_hat[0].to_f64(), st.g_hat[1].to_f64()],
                    };
                    (o.u.to_f64() + f, x)
                }
                None => {
                    let x = Estimates {
                        k: Vector3::new(
                            o.k_hat[0].to_f64(),
                            o.k_hat[1].to_f64(),
                            o.k_hat[2].to_f64(),
                        ),
                        z0: o.z_hat[0].to_f64(),
                        z1: o.z_hat[1].to_f64(),
                        mu: o.mu_hat.to_f64(),
                        z2: st.feedback.z2.to_f64(),
                        j_l: st.j_l_hat.to_f64(),
                        g: [st.g_hat[0].to_f64(), st.g_hat[1].to_f64()],
                    };
                    (o.u.to_f64(), x)
                }
            };
            out.k_min = out.k_min.min(x.k.min());
            out.mu_final = x.mu;
            out.j_l_final = x.j_l;
            out.g_final = x.g;
            // V is evaluated after the plant step: post-update estimates
            // against the plant's new state and the next reference.
            plant.advance(u, DT, SUB);
            let e = o.e.to_f64();
            sum += e * e;
            out.v.push(lyapunov_after(
                &comp,
                &st,
                &plant,
                &x,
                &gamma,
                (load, payload),
                i,
            ));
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
fn lyapunov_after<T: Real>(
    comp: &hafc_core::Compensator<T>,
    st: &hafc_core::CompensatorState<T>,
    plant: &RigidPlant,
    x: &Estimates,
    gamma: &[f64; 5],
    (load, payload): (Option<LoadTerm>, Option<Unknown>),
    i: usize,
) -> f64 {
    // The motor reference at the next instant, from a copy of F1's state.
    let mut rs = st.reference;
    let r = task::<T>((i + 1) as f64 * DT, 0.2, 1.0);
    let m = comp.reference().step(&mut rs, &r);
    let e = plant.theta - m.theta.to_f64();
    let e_dot = plant.omega - m.velocity.to_f64();
    let p = e_dot + comp.observer().k_s().to_f64() * e;
    lyapunov(p, x, plant.z, gamma, load, payload)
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

fn theorem1_holds<T: Real>(rise_tol: f64, load: Option<LoadTerm>) {
    let r = run::<T>(None, 5, load);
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
    theorem1_holds::<f64>(1e-4, None);
}

#[test]
fn theorem1_f32() {
    theorem1_holds::<f32>(1e-3, None);
}

/// Theorem 1 with the load-torque term (7a) in the plant and (16a), (18a)
/// in the observer: V with its two added terms does not rise, and `muhat`,
/// started at half the plant's `mu`, moves towards it.
#[test]
fn theorem1_with_the_load_torque_term() {
    theorem1_holds::<f64>(1e-4, Some(LOAD));
    theorem1_holds::<f32>(1e-3, Some(LOAD));
    let r = run::<f64>(None, 5, Some(LOAD));
    println!(
        "muhat {:.3} (plant {}, start {})",
        r.mu_final,
        LOAD.mu,
        LOAD.mu / 2.0
    );
    assert!(
        (r.mu_final - LOAD.mu).abs() < 0.5 * (LOAD.mu / 2.0),
        "muhat {} did not approach {}",
        r.mu_final,
        LOAD.mu
    );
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
    let free = run_from::<f64>(Some(OK), 3, edge, None, None);
    assert!(free.k_min < 0.0, "the projection is never needed here");
    let r = run_from::<f64>(None, 3, edge, None, None);
    let rise = worst_rise(&r.v);
    println!(
        "unprojected min Khat {:.3e}, projected {:.3e}; worst rise of V {rise:.2e} V(0)",
        free.k_min, r.k_min
    );
    assert!(r.k_min >= 0.0);
    assert!(rise < 1e-4, "V rose by {rise:.3e} of V(0)");
    assert!(*r.v.last().unwrap() < 0.9 * r.v[0]);
}

/// Theorem 1 with the payload estimate (9a): the compensator knows half the
/// load inertia. The observer starts at the true friction, so that V(0) is
/// the inertia's `1/2 Jt^2 / gamma_J` alone: at half the friction its error,
/// ten times the inertia's here and largest at the reversals, where the
/// acceleration peaks, moves `Jlhat` as much as the inertia does (V still
/// decreases, as the proof allows). V falls below 2 % of V(0), and `Jlhat`
/// reaches the plant's (with (9a)'s sign flipped it runs to `J_min` and V
/// grows: [`sign_errors_in_the_payload_laws_make_v_grow`]). The stick-slip
/// transient at the reversal that starts each execution raises V for some
/// samples by the discretisation error the base test sees against a far
/// larger V(0): a rise of up to half of this small V(0) is allowed.
#[test]
fn theorem1_with_the_payload_estimate() {
    for r in [
        run_from::<f64>(None, 5, TRUE, None, Some(Unknown::Inertia(PAYLOAD_GAMMA))),
        run_from::<f32>(None, 5, TRUE, None, Some(Unknown::Inertia(PAYLOAD_GAMMA))),
    ] {
        let rise = worst_rise(&r.v);
        let (v0, v_end) = (r.v[0], *r.v.last().unwrap());
        println!(
            "V(0) = {v0:.4e}, V(end) = {v_end:.4e}, worst rise {rise:.2e} V(0); Jlhat {:.4} (plant {JL}, start {})",
            r.j_l_final,
            JL / 2.0
        );
        assert!(v_end < 0.02 * v0, "V did not decrease: {v0} -> {v_end}");
        assert!(rise < 0.5, "V rose by {rise:.3e} of V(0)");
        assert!(
            (r.j_l_final - JL).abs() < 0.02 * JL,
            "Jlhat {} did not reach {JL}",
            r.j_l_final
        );
    }
}

/// Theorem 1 with the payload's gravity torque (9b): the plant holds
/// [`GRAVITY`], the compensator starts from none (and at the true
/// friction, so that V(0) is gravity's `1/2 |Gt|^2 / gamma_G` and the
/// sliding variable's). V falls below 5 % of V(0) over 5 executions,
/// rising by less than 2 % of V(0) (where the regressor at the reference
/// angle differs from the plant's at its own), and the gravity torque along
/// the task comes within 10 % of the plant's (the split into `G_s` and
/// `G_c` is barely determined over the task's 0.2 rad; the test prints
/// each).
#[test]
fn theorem1_with_the_gravity_torque() {
    for r in [
        run_from::<f64>(None, 5, TRUE, None, Some(Unknown::Gravity(GRAVITY_GAMMA))),
        run_from::<f32>(None, 5, TRUE, None, Some(Unknown::Gravity(GRAVITY_GAMMA))),
    ] {
        let rise = worst_rise(&r.v);
        let (v0, v_end) = (r.v[0], *r.v.last().unwrap());
        // the torque at the middle of the task's range, 0.1 rad
        let at = |g: [f64; 2]| g[0] * 0.1f64.sin() + g[1] * 0.1f64.cos();
        println!(
            "V(0) = {v0:.4e}, V(end) = {v_end:.4e}, worst rise {rise:.2e} V(0); Ghat {:?} (plant {GRAVITY:?}); torque at 0.1 rad {:.4} (plant {:.4})",
            r.g_final,
            at(r.g_final),
            at(GRAVITY)
        );
        assert!(v_end < 0.05 * v0, "V did not decrease: {v0} -> {v_end}");
        assert!(rise < 0.02, "V rose by {rise:.3e} of V(0)");
        assert!((at(r.g_final) - at(GRAVITY)).abs() < 0.1 * at(GRAVITY));
    }
}

#[test]
fn oracle_matches_crate() {
    for load in [None, Some(LOAD)] {
        let a = run::<f64>(None, 1, load);
        let b = run::<f64>(Some(OK), 1, load);
        for (x, y) in a.v.iter().zip(&b.v) {
            assert!((x - y).abs() <= 1e-9 * x.abs(), "{load:?}: {x} vs {y}");
        }
    }
}

#[test]
fn sign_errors_make_v_grow() {
    for load in [None, Some(LOAD)] {
        let ok = worst_rise(&run::<f64>(Some(OK), 2, load).v);
        let mut flips = vec![
            Signs { s16: -1.0, ..OK },
            Signs { s17: -1.0, ..OK },
            Signs { s18: -1.0, ..OK },
        ];
        if load.is_some() {
            flips.push(Signs { s16a: -1.0, ..OK });
            flips.push(Signs { s18a: -1.0, ..OK });
        }
        for signs in flips {
            let rise = worst_rise(&run::<f64>(Some(signs), 2, load).v);
            println!("{signs:?}: worst rise of V {rise:.3e} V(0) (correct signs: {ok:.3e})");
            assert!(
                rise > 100.0 * ok.max(1e-9),
                "{signs:?} did not make V grow: {rise}"
            );
        }
    }
}

/// (9a) and (9b) with their signs flipped (the crate's own laws, each
/// sample's increment reversed): where the correct signs take V below 5 %
/// of V(0) over five executions, the flipped ones leave it above V(0) (or
/// drive the loop into the torque limit), and the estimate moves away from
/// the plant's.
#[test]
fn sign_errors_in_the_payload_laws_make_v_grow() {
    for (right, wrong) in [
        (
            Unknown::Inertia(PAYLOAD_GAMMA),
            Unknown::Inertia(-PAYLOAD_GAMMA),
        ),
        (
            Unknown::Gravity(GRAVITY_GAMMA),
            Unknown::Gravity(-GRAVITY_GAMMA),
        ),
    ] {
        let ok = run_from::<f64>(None, 5, TRUE, None, Some(right));
        let bad = run_from::<f64>(None, 5, TRUE, None, Some(wrong));
        let end = |r: &Run| *r.v.last().unwrap() / r.v[0];
        // the estimate's distance from the plant's, relative to its start:
        // the inertia, or gravity's torque at the middle of the task's range
        // (0.1 rad; the split into G_s and G_c is barely determined)
        let at = |g: [f64; 2]| g[0] * 0.1f64.sin() + g[1] * 0.1f64.cos();
        let off = |r: &Run| match right {
            Unknown::Inertia(_) => (r.j_l_final - JL).abs() / (JL / 2.0),
            Unknown::Gravity(_) => (at(r.g_final) - at(GRAVITY)).abs() / at(GRAVITY),
            Unknown::Offset(_) => unreachable!(),
        };
        println!(
            "{right:?}: V(end) {:.3e} V(0), estimate off by {:.3}; flipped: V(end) {:.3e} V(0), off by {:.3}",
            end(&ok),
            off(&ok),
            end(&bad),
            off(&bad)
        );
        assert!(end(&ok) < 0.05, "{right:?}: {}", end(&ok));
        assert!(
            end(&bad) > 1.0,
            "{wrong:?} did not make V grow: {}",
            end(&bad)
        );
        // (a run that reached the torque limit ends there, V infinite)
        assert!(off(&ok) < 0.1, "{right:?}");
        assert!(off(&bad) > 1.0 || end(&bad).is_infinite(), "{wrong:?}");
    }
}

/// Theorem 1 with the direction offset (31b): the plant holds a constant
/// torque [`OFFSET`] on the motor and the compensator is given it (the
/// map's `b`): V does not rise beyond discretisation error and decreases,
/// and `e` shrinks, as without an offset. Given none, the offset is an
/// unmodelled constant torque: the last execution's error stays at least
/// twice the one with it (both printed).
#[test]
fn theorem1_with_the_direction_offset() {
    let half = Sigma {
        sigma0: TRUE.sigma0 / 2.0,
        sigma1: TRUE.sigma1 / 2.0,
        sigma2: TRUE.sigma2 / 2.0,
    };
    for r in [
        run_from::<f64>(None, 5, half, None, Some(Unknown::Offset(OFFSET))),
        run_from::<f32>(None, 5, half, None, Some(Unknown::Offset(OFFSET))),
    ] {
        let rise = worst_rise(&r.v);
        let (v0, v_end) = (r.v[0], *r.v.last().unwrap());
        println!(
            "V(0) = {v0:.4e}, V(end) = {v_end:.4e}, worst rise {rise:.2e} V(0), e_rms first {:.3e} last {:.3e}",
            r.e_first_rms, r.e_final_rms
        );
        assert!(rise < 1e-3, "V rose by {rise:.3e} of V(0)");
        assert!(v_end < 0.9 * v0, "V did not decrease: {v0} -> {v_end}");
        assert!(r.e_final_rms < 0.5 * r.e_first_rms, "e did not shrink");
    }
    let with = run_from::<f64>(None, 5, half, None, Some(Unknown::Offset(OFFSET)));
    let without = run_from::<f64>(None, 5, half, None, Some(Unknown::Offset(0.0)));
    println!(
        "last execution's e_rms: {:.3e} with the offset, {:.3e} without",
        with.e_final_rms, without.e_final_rms
    );
    assert!(without.e_final_rms > 2.0 * with.e_final_rms);
}
