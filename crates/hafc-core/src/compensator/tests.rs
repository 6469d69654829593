//! The compensator's tests.

use super::*;
use crate::controller::ControllerConfig;
use crate::dob::DobConfig;
use crate::joint::JointConfig;
use crate::load_compensation::LoadCompensationConfig;
use crate::lugre::LuGreConfig;
use crate::lugre::Sigma;
use crate::observer::ObserverConfig;
use crate::reference::ReferenceConfig;
use crate::supervisor::SupervisorConfig;
use crate::Error;
use proptest::prelude::*;

/// A paper-like configuration for the unit tests.
pub(crate) fn config<T: Real>(scheme: Scheme) -> CompensatorConfig<T> {
    CompensatorConfig {
        dt: T::of(1e-3),
        scheme,
        joint: JointConfig {
            n: T::of(80.0),
            k_j: T::of(6000.0),
            d_j: T::of(8.0),
            j_m: T::of(1e-4),
            j_l: T::of(1.27),
        },
        reference: ReferenceConfig {
            filter_hz: T::of(5.0),
        },
        controller: ControllerConfig {
            k_p: T::of(40.0),
            k_v: T::of(0.03),
            k_i: T::of(0.3),
            u_max: T::of(2.5),
        },
        lugre: LuGreConfig {
            beta: T::of(1e3),
            fc: T::of(0.08),
            fs: T::of(0.12),
            vs: T::of(5.0),
        },
        observer: ObserverConfig {
            gamma: [T::of(1e-2), T::of(1e5), T::of(1.0)],
            gamma3: T::of(0.01),
            gamma4: T::of(0.01),
            k_s: T::of(40.0),
            initial: Sigma {
                sigma0: T::of(500.0),
                sigma1: T::of(0.005),
                sigma2: T::of(1e-4),
            },
            load_torque: Default::default(),
        },
        coulomb_fc: T::of(0.04),
        static_sigma2: T::of(2e-4),
        offset: Default::default(),
        dob: DobConfig {
            bandwidth_hz: T::of(20.0),
            inertia: T::of(3e-4),
        },
        load: LoadCompensationConfig {
            gamma_rl: T::of(1e4),
            r_l_initial: T::of(1.0),
            form: LoadForm::Paper,
        },
        supervisor: SupervisorConfig::recommended(),
        load_acceleration: LoadAcceleration::Desired,
        payload: Default::default(),
    }
}

fn moving(t: f64) -> LoadReference<f64> {
    LoadReference {
        theta: 0.1 * t,
        velocity: 0.1,
        ..Default::default()
    }
}

fn input<T: Real>(theta_m: f64, t: f64) -> Input<T> {
    let r = moving(t);
    Input {
        theta_m: T::of(theta_m),
        reference: LoadReference {
            theta: T::of(r.theta),
            velocity: T::of(r.velocity),
            ..Default::default()
        },
        theta_l_hat: Some(T::of(r.theta - 1e-4)),
        ..Default::default()
    }
}

fn nonfinite_policy<T: Real>() {
    for scheme in Scheme::ALL {
        let c = config::<T>(scheme).try_build().unwrap();
        let mut st = c.state();
        for k in 0..10 {
            c.step(
                &mut st,
                &input(80.0 * 0.1 * k as f64 * 1e-3, k as f64 * 1e-3),
            );
        }
        let before = st;
        for bad in [
            T::of(f64::NAN),
            T::of(f64::INFINITY),
            T::of(f64::NEG_INFINITY),
        ] {
            let mut i = input::<T>(0.0, 0.01);
            i.theta_m = bad;
            let o = c.step(&mut st, &i);
            assert!(o.flags.rejected && o.u == T::zero(), "{}", scheme.name());
            let mut i = input::<T>(0.0, 0.01);
            i.reference.jerk = bad;
            assert!(c.step(&mut st, &i).flags.rejected);
            let mut i = input::<T>(0.0, 0.01);
            i.omega_m = Some(bad);
            assert!(c.step(&mut st, &i).flags.rejected);
        }
        // nothing but the skip counter moved
        assert_eq!(st.skipped, 9);
        st.skipped = 0;
        assert_eq!(st, before, "{}", scheme.name());
        // optional inputs: ignored, flagged, state stays finite
        let mut i = input::<T>(80.0 * 0.1 * 0.011, 0.011);
        i.theta_l_hat = Some(T::of(f64::NAN));
        i.load_acceleration = Some(T::of(f64::INFINITY));
        let o = c.step(&mut st, &i);
        assert!(o.flags.ignored_input && !o.flags.rejected && o.u.finite());
        // the velocity difference spans the rejected samples: after nine
        // skipped samples it divides by 10 dt
        let mut st2 = before;
        st2.skipped = 9;
        let o = c.step(&mut st2, &input(80.0 * 0.1 * 0.019, 0.019));
        let want = (80.0 * 0.1 * 0.019 - 80.0 * 0.1 * 0.009) / 0.01;
        assert!(
            (o.omega_m.to_f64() - want).abs() < 1e-3 * want,
            "{:?}",
            o.omega_m
        );
    }
}
#[test]
fn nonfinite_f32() {
    nonfinite_policy::<f32>();
}
#[test]
fn nonfinite_f64() {
    nonfinite_policy::<f64>();
}

fn theorem1_setting<T: Real>(tol: f64) {
    let c = config::<T>(Scheme::FbA).theorem1(T::of(0.02));
    // (21): k_v = 1e-4 * 40 + 0.02 = 0.024, k_p = 0.02 * 40 / 0.024
    assert!((c.controller.k_v.to_f64() - 0.024).abs() < tol);
    assert!((c.controller.k_p.to_f64() - 0.8 / 0.024).abs() < tol * 1e3);
    assert_eq!(c.controller.k_i, T::zero());
    assert_eq!(c.load_acceleration, LoadAcceleration::Measured);
    // the measured acceleration is used in (9): u_ff differs by Jl/N (a - a_d)
    let comp = c.try_build().unwrap();
    let mut st = comp.state();
    let mut i = input::<T>(0.0, 0.0);
    let mut copy = st;
    let a = comp.step(&mut copy, &i).u_ff;
    i.load_acceleration = Some(T::of(2.0));
    let b = comp.step(&mut st, &i).u_ff;
    assert!(((b - a).to_f64() - 1.27 / 80.0 * 2.0).abs() < tol);
}
#[test]
fn theorem1_setting_f32() {
    theorem1_setting::<f32>(1e-6);
}
#[test]
fn theorem1_setting_f64() {
    theorem1_setting::<f64>(1e-12);
}

fn hybrid_switches_load_compensation<T: Real>() {
    let c = config::<T>(Scheme::Hybrid).try_build().unwrap();
    let mut st = c.state();
    let o = c.step(&mut st, &input(0.0, 0.0));
    assert_eq!((o.mode, o.f_hat_l), (Mode::Q0, T::zero()));
    st.supervisor.mode = Mode::Q1;
    let k_before = st.feedforward.k_hat;
    let o = c.step(&mut st, &input(0.0, 1e-3));
    // q1: Khat frozen; fhat_l = rhat_l Fhat with rhat_l(0) = 1
    assert_eq!(st.feedforward.k_hat, k_before);
    assert!(o.f_hat_l == o.f_hat && o.f_hat != T::zero());
    // and F1 will smooth it in from the next sample
    assert_eq!(st.reference.input, o.f_hat_l);
    // other schemes ignore the supervisor
    let c = config::<T>(Scheme::FfA).try_build().unwrap();
    let mut st = c.state();
    st.supervisor.mode = Mode::Q1;
    let o = c.step(&mut st, &input(0.0, 0.0));
    assert_eq!((o.mode, o.f_hat_l), (Mode::Q0, T::zero()));
    assert_eq!(c.end_execution(&mut st).to, Mode::Q0);
}
#[test]
fn hybrid_switches_f32() {
    hybrid_switches_load_compensation::<f32>();
}
#[test]
fn hybrid_switches_f64() {
    hybrid_switches_load_compensation::<f64>();
}

#[test]
fn rejects_invalid_config() {
    let ok = config::<f64>(Scheme::Hybrid);
    assert!(ok.try_build().is_ok());
    let mut c = ok;
    c.dt = 0.0;
    assert_eq!(c.try_build().err(), Some(Error::NonPositive("dt")));
    let mut c = ok;
    c.lugre.fs = 0.01;
    assert_eq!(
        c.try_build().err(),
        Some(Error::OutOfRange("lugre: fs < fc"))
    );
    let mut c = ok;
    c.controller.k_v = 1.0;
    assert_eq!(
        c.try_build().err(),
        Some(Error::Unstable("controller: sampled loop on jm"))
    );
    let mut c = ok;
    c.coulomb_fc = f64::NAN;
    assert_eq!(c.try_build().err(), Some(Error::NonFinite("coulomb_fc")));
}

/// A Hybrid-only build refuses every other scheme's configuration, naming
/// the field, and steps exactly as the build that chooses at run time.
#[test]
fn a_hybrid_only_build_is_the_hybrid_scheme() {
    for scheme in Scheme::ALL {
        let built = config::<f32>(scheme).try_build_for::<HybridOnly>();
        match scheme {
            Scheme::Hybrid => assert!(built.is_ok()),
            _ => {
                let e = built.err().unwrap();
                assert_eq!(
                    (e.field(), e.reason()),
                    ("scheme", "not the scheme this build contains")
                );
            }
        }
    }
    let any = config::<f32>(Scheme::Hybrid).try_build().unwrap();
    let only = config::<f32>(Scheme::Hybrid)
        .try_build_for::<HybridOnly>()
        .unwrap();
    same_steps(&any, &only);
}

/// Sample `k` of a motion that reverses (the supervisor's executions last
/// 500 samples).
fn moving_input(k: u32) -> Input<f32> {
    let t = k as f32 * 1e-3;
    Input {
        theta_m: 80.0 * 0.3 * (t * 3.0).sin() + 1e-3 * (t * 40.0).cos(),
        reference: LoadReference {
            theta: 0.3 * (t * 3.0).sin(),
            velocity: 0.9 * (t * 3.0).cos(),
            acceleration: -2.7 * (t * 3.0).sin(),
            ..LoadReference::default()
        },
        theta_l_hat: Some(0.3 * (t * 3.0).sin()),
        load_velocity_ahead: Some(0.9 * ((t + 0.09) * 3.0).cos()),
        ..Input::default()
    }
}

/// Two builds step alike, sample for sample, along [`moving_input`];
/// returns the last sample's output.
fn same_steps<S: Schemes, R: Schemes>(
    x: &Compensator<f32, S>,
    y: &Compensator<f32, R>,
) -> Output<f32> {
    let (mut a, mut b) = (x.state(), y.state());
    let mut last = None;
    for k in 0..2000 {
        let input = moving_input(k);
        let o = x.step(&mut a, &input);
        assert_eq!(o, y.step(&mut b, &input), "sample {k}");
        if k % 500 == 499 {
            assert_eq!(x.end_execution(&mut a), y.end_execution(&mut b));
        }
        last = Some(o);
    }
    last.unwrap()
}

/// The load-torque term (7a): a build without it refuses a configuration
/// that turns it on; the Hybrid build with it steps as the run-time build,
/// and the term adapts (`muhat` leaves `mu(0)`) and changes `Fhat`.
#[test]
fn the_load_torque_term_is_in_the_builds_that_contain_it() {
    let mut on = config::<f32>(Scheme::Hybrid);
    on.observer.load_torque = crate::observer::LoadTorqueConfig {
        gamma: 100.0,
        gamma5: 0.1,
        initial: 0.2,
    };
    let e = on.try_build_for::<HybridOnly>().err().unwrap();
    assert_eq!(
        (e.field(), e.reason()),
        ("observer.load_torque", "not in this build")
    );
    let any = on.try_build().unwrap();
    let last = same_steps(&any, &on.try_build_for::<HybridExtended>().unwrap());
    assert!(last.mu_hat != 0.2 && last.mu_hat >= 0.0, "{last:?}");
    let off = config::<f32>(Scheme::Hybrid).try_build().unwrap();
    let (mut a, mut b) = (off.state(), any.state());
    // from the second sample on: the bristle state has built up
    for k in 0..2 {
        let input = moving_input(k);
        let (x, y) = (off.step(&mut a, &input), any.step(&mut b, &input));
        assert!(
            (x.f_hat != y.f_hat) == (k > 0) && x.mu_hat == 0.0,
            "{x:?} {y:?}"
        );
    }
}

proptest! {
    /// Any finite input gives a finite output, for every scheme, in f32
    /// and f64: either a finite torque or a rejection with u = 0.
    #[test]
    fn finite_in_finite_out(
        samples in proptest::collection::vec(
            (-1e6f64..1e6, -1e3f64..1e3, -1e4f64..1e4, -1e6f64..1e6, proptest::option::of(-1e3f64..1e3)),
            1..40),
        scheme in 0usize..Scheme::ALL.len(),
    ) {
        let scheme = Scheme::ALL[scheme];
        let c64 = config::<f64>(scheme).try_build().unwrap();
        let c32 = config::<f32>(scheme).try_build().unwrap();
        let (mut s64, mut s32) = (c64.state(), c32.state());
        for (th, v, a, j, thl) in samples {
            let i = Input {
                theta_m: th,
                omega_m: None,
                reference: LoadReference { theta: th / 80.0, velocity: v, acceleration: a, jerk: j, snap: -j },
                load_acceleration: Some(a),
                theta_l_hat: thl,
                load_velocity_ahead: None,
                torque_feedforward: Default::default(),
                joint_torque: None,
            };
            let o = c64.step(&mut s64, &i);
            prop_assert!(o.u.is_finite() && o.u.abs() <= 2.5);
            prop_assert!(s64.is_finite());
            let i32 = Input {
                theta_m: th as f32,
                omega_m: None,
                reference: LoadReference { theta: (th / 80.0) as f32, velocity: v as f32,
                    acceleration: a as f32, jerk: j as f32, snap: -j as f32 },
                load_acceleration: Some(a as f32),
                theta_l_hat: thl.map(|x| x as f32),
                load_velocity_ahead: None,
                torque_feedforward: Default::default(),
                joint_torque: None,
            };
            let o = c32.step(&mut s32, &i32);
            prop_assert!(o.u.is_finite() && o.u.abs() <= 2.5);
            prop_assert!(s32.is_finite());
        }
    }

    /// Invalid configurations are always rejected.
    #[test]
    fn invalid_always_rejected(field in 0usize..8, bad in prop_oneof![
        Just(f64::NAN), Just(f64::INFINITY), Just(0.0), -1e6f64..-1e-12]) {
        let mut c = config::<f64>(Scheme::Hybrid);
        match field {
            0 => c.dt = bad,
            1 => c.joint.n = bad,
            2 => c.joint.k_j = bad,
            3 => c.lugre.beta = bad,
            4 => c.lugre.vs = bad,
            5 => c.observer.k_s = bad,
            6 => c.controller.u_max = bad,
            _ => c.supervisor = SupervisorConfig::Settling { enter: bad, leave: 0.25 },
        }
        prop_assert!(c.try_build().is_err());
    }
}

#[test]
fn a_torque_feedforward_adds_to_u_ff_and_a_non_finite_one_is_rejected() {
    let c = config::<f64>(Scheme::FfA).try_build().unwrap();
    let input = Input {
        theta_m: 0.01,
        reference: LoadReference::at_rest(0.0),
        ..Input::default()
    };
    let (mut a, mut b) = (c.state(), c.state());
    let plain = c.step(&mut a, &input);
    let added = c.step(
        &mut b,
        &Input {
            torque_feedforward: 0.05,
            joint_torque: None,
            ..input
        },
    );
    assert!((added.u_ff - plain.u_ff - 0.05).abs() < 1e-15);
    let before = b;
    let bad = c.step(
        &mut b,
        &Input {
            torque_feedforward: f64::NAN,
            joint_torque: None,
            ..input
        },
    );
    assert!(bad.flags.rejected && bad.u == 0.0);
    assert_eq!(
        (b.controller, b.feedforward),
        (before.controller, before.feedforward)
    );
}

/// The payload estimate (9a): refused by a build without the extensions;
/// the Hybrid build with them steps as the run-time build, `Jlhat` moves
/// within its bounds, and a record keeps it.
#[test]
fn the_payload_estimate_is_in_the_builds_that_contain_it() {
    let mut on = config::<f32>(Scheme::Hybrid);
    let j_l = on.joint.j_l;
    on.payload = crate::payload::PayloadConfig {
        gamma: 30.0,
        j_min: 0.5 * j_l,
        j_max: 4.0 * j_l,
        min_acceleration: 0.5,
        ..crate::payload::PayloadConfig::off()
    };
    let e = on.try_build_for::<HybridOnly>().err().unwrap();
    assert_eq!((e.field(), e.reason()), ("payload", "not in this build"));
    let any = on.try_build().unwrap();
    same_steps(&any, &on.try_build_for::<HybridExtended>().unwrap());
    let mut st = any.state();
    for k in 0..1000 {
        any.step(&mut st, &moving_input(k));
    }
    assert!(st.j_l_hat != j_l && st.j_l_hat >= 0.5 * j_l && st.j_l_hat <= 4.0 * j_l);
    let key = on.snapshot_key(7);
    let back = any.restore(&any.snapshot(&st, &key), &key).unwrap();
    assert_eq!(back.j_l_hat, st.j_l_hat);
    // a record whose Jlhat the bounds exclude is refused
    let mut out = st;
    out.j_l_hat = 5.0 * j_l;
    let e = any.restore(&any.snapshot(&out, &key), &key).err().unwrap();
    assert_eq!(e.reason(), "outside the payload bounds");
}

/// The payload's gravity torque (9b): refused by a build without the
/// extensions; the Hybrid build with them steps as the run-time build,
/// `Ghat` moves within `G_max`, and a record keeps it; a record above
/// `G_max` is refused, and a fixed (non-adapting) `Ghat` is the
/// configuration's whatever a record holds.
#[test]
fn the_gravity_torque_is_in_the_builds_that_contain_it() {
    let mut on = config::<f32>(Scheme::Hybrid);
    on.payload = crate::payload::PayloadConfig {
        gravity_gamma: 100.0,
        gravity_max: 20.0,
        gravity: [0.0, 2.0],
        min_acceleration: 1e6,
        ..crate::payload::PayloadConfig::off()
    };
    let e = on.try_build_for::<HybridOnly>().err().unwrap();
    assert_eq!(
        (e.field(), e.reason()),
        ("payload.gravity", "not in this build")
    );
    let any = on.try_build().unwrap();
    same_steps(&any, &on.try_build_for::<HybridExtended>().unwrap());
    let mut st = any.state();
    assert_eq!(st.g_hat, [0.0, 2.0]);
    for k in 0..1000 {
        any.step(&mut st, &moving_input(k));
    }
    let norm = |g: [f32; 2]| (g[0] * g[0] + g[1] * g[1]).sqrt();
    assert!(st.g_hat != [0.0, 2.0] && norm(st.g_hat) <= 20.0);
    let key = on.snapshot_key(7);
    let back = any.restore(&any.snapshot(&st, &key), &key).unwrap();
    assert_eq!(back.g_hat, st.g_hat);
    let mut out = st;
    out.g_hat = [30.0, 0.0];
    let e = any.restore(&any.snapshot(&out, &key), &key).err().unwrap();
    assert_eq!(e.reason(), "above payload.gravity_max");
    // a fixed gravity compensation: the configured Ghat, never moved
    on.payload.gravity_gamma = 0.0;
    let fixed = on.try_build().unwrap();
    let mut st = fixed.state();
    for k in 0..200 {
        fixed.step(&mut st, &moving_input(k));
    }
    assert_eq!(st.g_hat, [0.0, 2.0]);
    // Ghat must start within G_max
    on.payload.gravity_gamma = 1.0;
    on.payload.gravity = [30.0, 0.0];
    let e = on.try_build().err().unwrap();
    assert_eq!(e.reason(), "outside payload.gravity_max");
}

/// The direction offset (31b) adds the map's `b` to the feedforward of
/// every scheme that uses the map (beside the same compensator without it,
/// on the same first sample), and to none of the others; a build without
/// the extensions refuses it.
#[test]
fn the_offset_is_in_the_feedforward_of_the_schemes_that_use_the_map() {
    let b = 0.03;
    for scheme in Scheme::ALL {
        let plain = config::<f64>(scheme);
        let mut with = plain;
        with.offset = crate::offset::OffsetConfig { b };
        let (c0, c1) = (plain.try_build().unwrap(), with.try_build().unwrap());
        let (mut s0, mut s1) = (c0.state(), c1.state());
        let (o0, o1) = (
            c0.step(&mut s0, &input(0.0, 0.0)),
            c1.step(&mut s1, &input(0.0, 0.0)),
        );
        let want = match scheme {
            Scheme::NoComp | Scheme::Dob => 0.0,
            _ => b,
        };
        assert!(
            (o1.u_ff - o0.u_ff - want).abs() < 1e-15,
            "{}",
            scheme.name()
        );
        // the configuration is tied to its records
        assert_ne!(with.fingerprint(), plain.fingerprint());
    }
    let mut hybrid = config::<f32>(Scheme::Hybrid);
    hybrid.offset = crate::offset::OffsetConfig { b: 0.03 };
    assert_eq!(
        hybrid.try_build_for::<HybridOnly>().err(),
        Some(Error::OutOfRange("offset: not in this build"))
    );
    assert!(hybrid.try_build_for::<HybridExtended>().is_ok());
}

/// What the drive has learned is what its outputs report: `Khat` and
/// `muhat` of the running scheme, `rhat_l`, the mode; a scheme that does not
/// adapt reports its initial `Khat`.
#[test]
fn the_learned_state_is_read_as_the_outputs_report_it() {
    for scheme in [Scheme::FfA, Scheme::FbA, Scheme::Hybrid, Scheme::FfS] {
        let c = config::<f64>(scheme).try_build().unwrap();
        let mut st = c.state();
        let mut last = None;
        for k in 0..2000 {
            let t = k as f64 * 1e-3;
            let th = moving(t).theta * 80.0 + 1e-3 * (7.0 * t).sin();
            last = Some(c.step(&mut st, &input(th, t)));
        }
        let out = last.unwrap();
        let l = c.learned(&st);
        assert_eq!(
            l.k_hat,
            [out.k_hat[0], out.k_hat[1], out.k_hat[2]],
            "{scheme:?}"
        );
        assert_eq!(
            (l.mu_hat, l.r_hat_l, l.mode),
            (out.mu_hat, out.r_hat_l, out.mode)
        );
        let initial = c.observer().k_initial();
        let moved = (0..3).any(|i| l.k_hat[i] != initial[i]);
        assert_eq!(moved, scheme != Scheme::FfS, "{scheme:?}: {l:?}");
    }
}
