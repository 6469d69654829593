//! Per-sample cost of every hafc-core step function, in `f32` and `f64`,
//! with the default testbed's configuration (the firmware's,
//! [`hafc::firmware`]).
//!
//! `cargo bench --bench core`. Inputs are varied per iteration (a sweep over
//! motor speed) and passed through `black_box`, so nothing is folded at
//! compile time.

use criterion::measurement::WallTime;
use criterion::{criterion_main, BenchmarkGroup, Criterion};
use hafc_core::controller::ControllerState;
use hafc_core::estimator::{EstimatorConfig, EstimatorInput, Gain};
use hafc_core::load_compensation::LoadInput;
use hafc_core::reference::{LoadReference, ReferenceState};
use hafc_core::supervisor::Mode;
use hafc_core::trajectory::Profile;
use hafc_core::{AxisConfig, Input, Real, Sensors};
use std::hint::black_box;

/// Speeds swept by the benches: -50..50 rad/s in 1024 steps.
fn speed<T: Real>(i: usize) -> T {
    T::of((i % 1024) as f64 / 1024.0 * 100.0 - 50.0)
}

fn bench_type<T: hafc::firmware::Configured>(c: &mut Criterion, ty: &str) {
    let axis_cfg = hafc::firmware::config::<T>();
    let cfg = axis_cfg.compensator;
    let lugre = cfg.lugre.try_build().unwrap();
    let obs = cfg.observer.try_build(lugre, cfg.dt).unwrap();
    let mut g = c.benchmark_group(ty);

    let mut i = 0usize;
    g.bench_function("lugre/internal_step", |b| {
        let mut z = T::zero();
        b.iter(|| {
            i += 1;
            z = lugre
                .internal_step(black_box(speed(i)), cfg.dt)
                .apply(z, T::zero());
            black_box(z)
        })
    });
    g.bench_function("observer/fb_a", |b| {
        let mut st = obs.feedback_state();
        b.iter(|| {
            i += 1;
            black_box(obs.step_feedback(&mut st, black_box(speed(i)), None, T::of(1e-3), true))
        })
    });
    g.bench_function("feedforward/ff_a", |b| {
        let mut st = obs.feedforward_state();
        b.iter(|| {
            i += 1;
            black_box(obs.step_feedforward(&mut st, black_box(speed(i)), None, T::of(1e-3), true))
        })
    });
    let ctrl = cfg.controller.try_build(cfg.dt, cfg.joint.j_m).unwrap();
    g.bench_function("controller/step", |b| {
        let mut st = ControllerState::default();
        b.iter(|| {
            i += 1;
            black_box(ctrl.step(
                &mut st,
                black_box(speed::<T>(i) * T::of(1e-4)),
                T::of(1e-2),
                T::of(0.1),
                ctrl.u_max(),
            ))
        })
    });
    let joint = cfg.joint.try_build().unwrap();
    let f1 = cfg.reference.try_build(cfg.dt, &joint).unwrap();
    g.bench_function("reference/step", |b| {
        let mut st = ReferenceState::default();
        b.iter(|| {
            i += 1;
            let r = LoadReference {
                acceleration: black_box(speed(i)),
                ..Default::default()
            };
            f1.hold_load_friction(&mut st, T::of(0.01), T::one());
            black_box(f1.step(&mut st, &r))
        })
    });
    let lc = cfg.load.try_build(cfg.dt, cfg.joint.n).unwrap();
    g.bench_function("load_compensation/step", |b| {
        let mut st = lc.state();
        b.iter(|| {
            i += 1;
            let f = black_box(speed::<T>(i) * T::of(1e-3));
            let input = LoadInput {
                f_hat: f,
                f_ahead: f,
                f_smoothed: f,
                theta_l_hat: Some(T::of(1e-4)),
                theta_ld: T::zero(),
                active: true,
            };
            black_box(lc.step(&mut st, &input))
        })
    });
    let sup = cfg.supervisor.try_build().unwrap();
    g.bench_function("supervisor/accumulate", |b| {
        let mut st = Default::default();
        b.iter(|| {
            i += 1;
            sup.accumulate(&mut st, black_box(speed::<T>(i) * T::of(1e-5)))
        })
    });
    bench_steps(&mut g, &axis_cfg);
    g.finish();
}

/// The trajectory, the estimator and the whole steps (compensator, axis).
fn bench_steps<T: Real>(g: &mut BenchmarkGroup<'_, WallTime>, axis_cfg: &AxisConfig<T>) {
    let cfg = axis_cfg.compensator;
    let joint = cfg.joint.try_build().unwrap();
    let mut i = 0usize;
    let lim = axis_cfg.task.limits;
    let task = axis_cfg.task.try_build().unwrap();
    let period = task.period().to_f64();
    g.bench_function("trajectory/sample", |b| {
        let mut k = 0usize;
        b.iter(|| {
            k += 1;
            black_box(task.sample(black_box(T::of((k as f64 * 1e-3) % period))))
        })
    });
    g.bench_function("trajectory/plan", |b| {
        b.iter(|| {
            i += 1;
            black_box(Profile::try_new(T::zero(), black_box(speed::<T>(i)), &lim))
        })
    });
    for (name, gain) in [
        ("estimator/full", Gain::Full),
        ("estimator/steady_state", Gain::SteadyState),
    ] {
        let est = EstimatorConfig {
            gain,
            ..axis_cfg.estimator
        }
        .try_build(cfg.dt, &joint)
        .unwrap();
        g.bench_function(name, |b| {
            let mut st = est.state(T::zero());
            let mut k = 0usize;
            b.iter(|| {
                k += 1;
                let t = T::of((k % 4096) as f64 * 1e-3);
                let input = EstimatorInput {
                    theta_m: black_box(T::of(8.0) * t),
                    gyro: T::of(0.1),
                    angular_acceleration: black_box(speed::<T>(k) * T::of(0.01)),
                    friction_direction: T::one(),
                    gravity: Some([T::of(0.981) * t, T::of(9.81)]),
                };
                black_box(est.step(&mut st, &input))
            })
        });
    }
    for (name, mode) in [
        ("compensator/hybrid_q0", Mode::Q0),
        ("compensator/hybrid_q1", Mode::Q1),
    ] {
        let comp = cfg.try_build().unwrap();
        g.bench_function(name, |b| {
            let mut st = comp.state();
            st.supervisor.mode = mode;
            let mut k = 0usize;
            b.iter(|| {
                k += 1;
                let t = T::of((k % 4096) as f64 * 1e-3);
                let input = Input {
                    theta_m: black_box(T::of(8.0) * t),
                    omega_m: None,
                    reference: LoadReference {
                        theta: T::of(0.1) * t,
                        velocity: T::of(0.1),
                        ..Default::default()
                    },
                    load_acceleration: None,
                    theta_l_hat: Some(T::of(0.1) * t),
                    load_velocity_ahead: Some(T::of(0.1)),
                    torque_feedforward: Default::default(),
                    joint_torque: None,
                };
                black_box(comp.step(&mut st, &input))
            })
        });
    }
    for (name, gain) in [
        ("axis/step_full", Gain::Full),
        ("axis/step_steady_state", Gain::SteadyState),
    ] {
        let mut c = *axis_cfg;
        c.estimator.gain = gain;
        let axis = c.try_build().unwrap();
        g.bench_function(name, |b| {
            let mut st = axis.state(T::zero());
            let mut k = 0usize;
            b.iter(|| {
                k += 1;
                let r = axis.reference(st.sample);
                let f = [T::of(9.81) * r.theta, T::of(9.81)];
                let s = Sensors {
                    theta_m: black_box(T::of(80.0) * r.theta),
                    gyro: r.velocity,
                    accel_plus: f,
                    accel_minus: f,
                    theta_l: None,
                };
                black_box(axis.step(&mut st, &s).compensator.u)
            })
        });
    }
}

fn benches(c: &mut Criterion) {
    bench_type::<f32>(c, "f32");
    bench_type::<f64>(c, "f64");
}

// criterion's macro generates an undocumented `fn core()`.
#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(core, super::benches);
}
criterion_main!(group::core);
