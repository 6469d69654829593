//! Per-sample cost of every hafc-core step function, in `f32` and `f64`.
//!
//! `cargo bench --bench core`. Inputs are varied per iteration (a sweep over
//! motor speed) and passed through `black_box`, so nothing is folded at
//! compile time.

use criterion::{black_box, criterion_main, Criterion};
use hafc_core::controller::{ControllerConfig, ControllerState};
use hafc_core::estimator::{EstimatorConfig, EstimatorInput, Gain};
use hafc_core::load_compensation::LoadCompensationConfig;
use hafc_core::lugre::{LuGreConfig, Sigma};
use hafc_core::observer::ObserverConfig;
use hafc_core::reference::{LoadReference, ReferenceConfig, ReferenceState};
use hafc_core::supervisor::{Mode, SupervisorConfig};
use hafc_core::trajectory::{Limits, Profile, Task};
use hafc_core::{CompensatorConfig, Input, LoadAcceleration, Real, Scheme};

fn config<T: Real>(scheme: Scheme) -> CompensatorConfig<T> {
    CompensatorConfig {
        dt: T::of(1e-3),
        scheme,
        reference: ReferenceConfig {
            n: T::of(80.0),
            k_j: T::of(6000.0),
            j_m: T::of(1e-4),
            j_l: T::of(1.27),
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
            gamma: [T::of(1e-2), T::of(1e5), T::of(0.0)],
            gamma3: T::of(0.01),
            gamma4: T::of(0.01),
            k_s: T::of(40.0),
            initial: Sigma {
                sigma0: T::of(500.0),
                sigma1: T::of(0.0),
                sigma2: T::of(1e-4),
            },
        },
        coulomb_fc: T::of(0.04),
        load: LoadCompensationConfig {
            gamma_rl: T::of(1e4),
            r_l_initial: T::of(0.5),
        },
        supervisor: SupervisorConfig { delta: T::of(1e-3) },
        load_acceleration: LoadAcceleration::Desired,
    }
}

/// Speeds swept by the benches: -50..50 rad/s in 1024 steps.
fn speed<T: Real>(i: usize) -> T {
    T::of((i % 1024) as f64 / 1024.0 * 100.0 - 50.0)
}

fn bench_type<T: Real>(c: &mut Criterion, ty: &str) {
    let cfg = config::<T>(Scheme::Hybrid);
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
            black_box(obs.step_feedback(&mut st, black_box(speed(i)), T::of(1e-3), true))
        })
    });
    g.bench_function("feedforward/ff_a", |b| {
        let mut st = obs.feedforward_state();
        b.iter(|| {
            i += 1;
            black_box(obs.step_feedforward(&mut st, black_box(speed(i)), T::of(1e-3), true))
        })
    });
    let ctrl = cfg.controller.try_build(cfg.dt, cfg.reference.j_m).unwrap();
    g.bench_function("controller/step", |b| {
        let mut st = ControllerState::default();
        b.iter(|| {
            i += 1;
            black_box(ctrl.step(
                &mut st,
                black_box(speed::<T>(i) * T::of(1e-4)),
                T::of(1e-2),
                T::of(0.1),
            ))
        })
    });
    let f1 = cfg.reference.try_build(cfg.dt).unwrap();
    g.bench_function("reference/step", |b| {
        let mut st = ReferenceState::default();
        b.iter(|| {
            i += 1;
            let r = LoadReference {
                acceleration: black_box(speed(i)),
                ..Default::default()
            };
            f1.hold_load_friction(&mut st, T::of(0.01));
            black_box(f1.step(&mut st, &r))
        })
    });
    let lc = cfg.load.try_build(cfg.dt, cfg.reference.n).unwrap();
    g.bench_function("load_compensation/step", |b| {
        let mut st = lc.state();
        b.iter(|| {
            i += 1;
            black_box(lc.step(
                &mut st,
                black_box(speed::<T>(i) * T::of(1e-3)),
                Some(T::of(1e-4)),
                T::zero(),
                true,
            ))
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
    let lim = Limits {
        velocity: T::of(1.0),
        acceleration: T::of(10.0),
        jerk: T::of(200.0),
        snap: T::of(1e4),
    };
    let task = Task::try_new(T::zero(), T::of(0.5), &lim, T::of(0.25)).unwrap();
    g.bench_function("trajectory/sample", |b| {
        let mut k = 0usize;
        b.iter(|| {
            k += 1;
            black_box(task.sample(black_box(T::of((k % 2048) as f64 * 1e-3))))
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
            n: T::of(80.0),
            k_j: T::of(6000.0),
            j_l: T::of(1.27),
            gyro_noise: T::of(8.7e-4),
            gyro_bias_walk: T::of(1e-4),
            accel_noise: T::of(5.2e-3),
            encoder_resolution: T::of(3.14e-4),
            offset_walk: T::of(1e-6),
            gravity_angle_noise: T::of(2.4e-3),
            initial_std: [T::of(1e-3), T::of(1e-2), T::of(1e-2), T::of(1e-3)],
            gain,
        }
        .try_build(cfg.dt)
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
                    gravity_angle: Some(T::of(0.1) * t),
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
                };
                black_box(comp.step(&mut st, &input))
            })
        });
    }
    g.finish();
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
