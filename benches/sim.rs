//! Cost of the virtual testbed: one RK4 substep of the plant, one control
//! period (its substeps), one execution of the task in closed loop (plant,
//! sensors, estimator, Hybrid compensator) with the default integration
//! (the slaved states with their lag: 4 substeps where no state is fast),
//! with the slaving without the lag (`steady`: 8 substeps wherever a
//! bristle state is not slaved) and with the integration before slaving (8
//! substeps, stiff bristle states split, never slaved) in the same run,
//! and the default seven-scheme reproduction (`hafc reproduce` without
//! writing files); an arm: the Manutec r3's elastic-joint plant over one
//! control period, and one execution of its joints' tasks in closed loop
//! with an axis in every joint (`hafc_sim::runs::arm`, the joint torque
//! sent).
//!
//! `cargo bench --bench sim`.

use criterion::{criterion_main, Criterion};
use hafc_core::Scheme;
use hafc_sim::runs::experiment::{run_scheme, RunOptions};
use hafc_sim::runs::reproduce::{reproduce, Options};
use hafc_sim::world::plant::{Integration, PlantState};
use hafc_sim::Testbed;
use std::hint::black_box;
use std::time::Duration;

fn benches(c: &mut Criterion) {
    let tb = Testbed::default();
    // the friction identification every compensator starts from, before
    // timing
    let map = hafc_sim::runs::identify::identify_map(&tb).unwrap();
    let plant = tb.plant();
    let dt = tb.timing.dt;
    let integ = tb.timing.integration();
    let split = Integration::split(integ.substeps);
    let steady = Integration::steady();

    let mut g = c.benchmark_group("plant");
    for (name, i) in [("default", integ), ("steady", steady), ("split", split)] {
        g.bench_function(format!("advance_one_period_{name}"), |b| {
            // sliding and reversals: every integration branch
            let mut x = PlantState::default();
            let mut k = 0u32;
            b.iter(|| {
                k = k.wrapping_add(1);
                let u = if k % 2000 < 1000 { 0.3 } else { -0.3 };
                plant.advance(&mut x, black_box(u), dt, i);
                black_box(x.omega_m)
            })
        });
    }
    g.bench_function("one_rk4_substep", |b| {
        let mut x = PlantState::default();
        let h = dt / f64::from(integ.substeps);
        let mut k = 0u32;
        b.iter(|| {
            k = k.wrapping_add(1);
            let u = if k % 16000 < 8000 { 0.3 } else { -0.3 };
            plant.advance(&mut x, black_box(u), h, Integration::split(1));
            black_box(x.omega_m)
        })
    });
    g.finish();

    let mut g = c.benchmark_group("experiment");
    g.sample_size(20);
    g.measurement_time(Duration::from_secs(10));
    let per = (tb.task().unwrap().period() / dt).round();
    let with = |i: Integration| Testbed {
        timing: tb.timing.integrating(i),
        ..tb.clone()
    };
    for (name, t) in [
        ("default", tb.clone()),
        ("steady", with(steady)),
        ("split", with(split)),
    ] {
        g.bench_function(format!("one_execution_hybrid_{per}_samples_{name}"), |b| {
            b.iter(|| {
                run_scheme(
                    &t,
                    &map,
                    Scheme::Hybrid,
                    RunOptions {
                        executions: 1,
                        seed: 1,
                    },
                    &mut |_| Ok(()),
                    &|| {},
                )
                .unwrap()
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("arm");
    let spec = hafc_sim::world::arm::ArmSpec::shipped("manutec_r3").unwrap();
    let arm = spec.plant();
    g.bench_function("manutec_r3_advance_one_period", |b| {
        let q = [0.3, -0.5, 0.8, 0.2, 0.4, -0.3];
        let mut s = arm.at_rest(&q);
        let mut k = 0u32;
        b.iter(|| {
            k = k.wrapping_add(1);
            let u = if k % 2000 < 1000 { 0.2 } else { -0.2 };
            arm.advance(&mut s, black_box(&[u; 6]), dt, 8).unwrap();
            black_box(s.joints[0].omega_m)
        })
    });
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(20));
    let arm_per = spec.joints[0].task().unwrap().period();
    g.bench_function(
        format!("manutec_r3_one_execution_{arm_per:.2}s_no_comp"),
        |b| {
            b.iter(|| {
                hafc_sim::runs::arm::run(
                    &spec,
                    &hafc_sim::runs::arm::ArmOptions {
                        scheme: Scheme::NoComp,
                        executions: 1,
                        seed: 1,
                        joint_torque: true,
                        substeps: 8,
                    },
                )
                .unwrap()
            })
        },
    );
    g.finish();

    let mut g = c.benchmark_group("reproduce");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(40));
    g.bench_function("seven_schemes_40_executions_2_threads", |b| {
        b.iter(|| {
            reproduce(
                &tb,
                &Options {
                    executions: 40,
                    seed: 1,
                    out: None,
                    progress: false,
                    signals: hafc_sim::record::signals::Signals::all(),
                    map: Some(map),
                },
            )
            .unwrap()
        })
    });
    g.finish();
}

// criterion's macro generates an undocumented `fn sim()`.
#[allow(missing_docs)]
mod group {
    criterion::criterion_group!(sim, super::benches);
}
criterion_main!(group::sim);
