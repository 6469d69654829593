//! Hybrid in a changing world: the supervisor settles on a family of plants
//! and stays, re-adapts after a real change, and every scheme survives the
//! stress suite's faults without a non-finite torque or a torque above the
//! limit in effect; events are validated like the rest of the testbed.

use hafc_core::Scheme;
use hafc_sim::runs::experiment::{par_map, run_scheme, RunOptions, SchemeRun};
use hafc_sim::runs::stress::{
    stress, StressOptions, StressReport, CASES, MOTION_CASES, PLANT_CHANGES, STATE_DEPENDENT,
};
use hafc_sim::Testbed;
use std::sync::OnceLock;

mod common;

use common::run;

fn modes(r: &SchemeRun) -> String {
    r.executions
        .iter()
        .map(|e| if e.mode == "q1" { '1' } else { '0' })
        .collect()
}

/// Every plant of the family reaches `q1` within 20 of 30 executions and
/// stays. The bound is the contract (settling within two thirds of the
/// run), not a measured figure: on load friction x0.5 FF-A's `Theta_m`
/// still falls by several percent per execution well into the run, and
/// the first execution that changes it by less than `enter` moves by
/// several executions between integrations of the plant that agree closely
/// (docs/changing-world.md's supervisor section gives the figures; the test prints each
/// plant's modes).
#[test]
fn supervisor_settles_on_the_family_and_stays() {
    let plants = common::family();
    let runs = par_map(&plants, 2, |(_, tb)| run(tb, Scheme::Hybrid, 30));
    for ((name, _), r) in plants.iter().zip(&runs) {
        let m = modes(r);
        println!("{name:<20} {m}");
        let first = m.find('1').unwrap_or(usize::MAX);
        assert!(first < 20, "{name}: q1 first in execution {first}: {m}");
        assert!(
            m[first..].chars().all(|c| c == '1'),
            "{name}: left q1 without a change of the plant: {m}"
        );
    }
    // The paper's literal rule, on the plant where it was seen to cycle,
    // does not settle: the check above can fail.
    let mut lit = plants[2].1.clone();
    lit.hybrid.rule = hafc_sim::world::testbed::SupervisorRule::Literal;
    let m = modes(&run(&lit, Scheme::Hybrid, 30));
    let switches = m.as_bytes().windows(2).filter(|w| w[0] != w[1]).count();
    println!("payload x2, literal  {m}");
    assert!(switches >= 4, "the literal rule settled: {m}");
}

fn stress_report() -> &'static StressReport {
    static REPORT: OnceLock<StressReport> = OnceLock::new();
    REPORT.get_or_init(|| {
        stress(
            &Testbed::default(),
            &StressOptions {
                executions: 60,
                seed: 1,
                out: None,
                progress: false,
            },
        )
        .unwrap()
    })
}

#[test]
fn every_stress_case_keeps_the_torque_finite_and_within_its_limit() {
    let rep = stress_report();
    println!("{}", rep.table());
    for case in CASES {
        for scheme in Scheme::ALL {
            let c = rep.cell(case, scheme).unwrap();
            assert_eq!(c.non_finite_torque, 0, "{case} {}", scheme.name());
            assert_eq!(c.torque_limit_violations, 0, "{case} {}", scheme.name());
            assert!(c.peak_load_error.is_finite() && c.load_2norm_after.is_finite());
        }
    }
}

/// After each plant change Hybrid leaves `q1`, re-adapts and returns
/// (enter, leave, enter: three switches, back in `q1` some executions
/// after the event, not "never left"), and ends where Hybrid ends on the
/// changed plant from the start, with the same identified map: within
/// 10 % of that run's last execution (a drive that did not re-adapt keeps
/// the old plant's estimates and misses it). The motor-side friction
/// changes also end within 10 % of their level before the change. The
/// doubled payload is not re-adapted by `Khat`: without the payload
/// estimate its level is that of a drive started on it (tests/payload.rs
/// runs the estimate).
#[test]
fn hybrid_readapts_after_a_real_change_and_rides_out_faults() {
    let rep = stress_report();
    let base = Testbed::default();
    let map = common::map(&base);
    let from_start = par_map(&PLANT_CHANGES, 2, |case| {
        let tb = hafc_sim::runs::stress::case_testbed(&base, case, 0).unwrap();
        let opts = RunOptions {
            executions: rep.executions,
            seed: 1,
        };
        run_scheme(&tb, &map, Scheme::Hybrid, opts, &mut |_| Ok(()), &|| {}).unwrap()
    });
    for (case, start) in PLANT_CHANGES.iter().zip(&from_start) {
        let c = rep.cell(case, Scheme::Hybrid).unwrap();
        let there = start.executions.last().unwrap().norms.load_2norm;
        println!(
            "{case}: Hybrid ends at {:.3e} rad after the change ({:.3e} before it), {there:.3e} on the changed plant from the start; back in q1 after {:?}",
            c.load_2norm_after, c.load_2norm_before, c.readapted_executions
        );
        assert_eq!(c.transitions, 3, "{case}: {c:?}");
        let back = c.readapted_executions;
        assert!(
            back.is_some_and(|b| (1..=25).contains(&b)),
            "{case}: {back:?}"
        );
        assert!(
            c.recovered_executions.is_some_and(|r| r <= 25),
            "{case}: {c:?}"
        );
        assert!(
            (c.load_2norm_after / there - 1.0).abs() < 0.1,
            "{case}: {c:?}, from the start {there:.3e}"
        );
    }
    for case in ["friction_up", "friction_down"] {
        let c = rep.cell(case, Scheme::Hybrid).unwrap();
        assert!(
            c.load_2norm_after < 1.1 * c.load_2norm_before,
            "{case}: {c:?}"
        );
    }
    // One-off sensor faults and the derating do not send it back to q0.
    let faults = CASES.iter().filter(|c| {
        !PLANT_CHANGES.contains(c) && !MOTION_CASES.contains(c) && !STATE_DEPENDENT.contains(c)
    });
    for case in faults {
        assert_eq!(
            rep.cell(case, Scheme::Hybrid).unwrap().transitions,
            1,
            "{case}"
        );
    }
}

/// Finite but wrong readings: with the estimator's gating, Hybrid's peak
/// load error from the event on stays within 1.5 times its peak over the
/// same executions without a fault, and it stays in q1.
#[test]
fn gating_rides_out_readings_that_are_finite_but_wrong() {
    let rep = stress_report();
    let k = rep.event_execution as usize;
    let clean = run(&Testbed::default(), Scheme::Hybrid, rep.executions);
    let peak = clean.executions[k..]
        .iter()
        .map(|e| e.norms.load_infnorm)
        .fold(0.0, f64::max);
    for case in [
        "accel_fault",
        "accel_stuck",
        "accel_bias_step",
        "gyro_bias_step",
        "encoder_count_loss",
    ] {
        let c = rep.cell(case, Scheme::Hybrid).unwrap();
        println!(
            "{case}: peak {:.3e} rad, {:.2} times the fault-free {peak:.3e}",
            c.peak_load_error,
            c.peak_load_error / peak
        );
        assert!(c.peak_load_error <= 1.5 * peak, "{case}: {c:?}");
        assert_eq!(c.transitions, 1, "{case}: left q1");
    }
}

#[test]
fn hybrid_keeps_what_it_learned_through_motion_changes_and_a_power_cycle() {
    let rep = stress_report();
    let cell = |case| rep.cell(case, Scheme::Hybrid).unwrap();
    // one switch each: into q1 at the start, never out (random moves decide
    // nothing; the restored record resumes q1; without look-ahead the
    // paper's form still settles)
    for case in ["random_moves", "power_cycle", "no_lookahead"] {
        assert_eq!(cell(case).transitions, 1, "{case}: {:?}", cell(case));
    }
    // the second task enters q1 on its own (from q0, as a new task does);
    // the first, back at twice the event's execution, is in q1 as it left
    // it: the last execution in q0 is one of the second task's first
    let c = cell("task_switch");
    let k = rep.event_execution;
    assert_eq!(c.transitions, 2, "{c:?}");
    assert!(c.readapted_executions.is_some_and(|r| r < k), "{c:?}");
    // the restored drive is as good as before
    let c = cell("power_cycle");
    assert!(c.load_2norm_after < 1.1 * c.load_2norm_before, "{c:?}");
    // random moves: Hybrid ahead of FF-A on the load side
    let ffa = rep.cell("random_moves", Scheme::FfA).unwrap();
    assert!(cell("random_moves").load_2norm_after < 0.7 * ffa.load_2norm_after);
}

#[test]
fn projection_keeps_sigma0_physical_under_an_unknown_payload() {
    let tb =
        Testbed::from_toml("[[events]]\nexecution = 20\ndrive.j_l = 2.5388429752066118\n").unwrap();
    let (mut k_min, mut held) = (f64::INFINITY, 0u32);
    let r = run_scheme(
        &tb,
        &common::map(&tb),
        Scheme::FfA,
        RunOptions {
            executions: 40,
            seed: 1,
        },
        &mut |s| {
            let k = s.compensator.k_hat;
            k_min = k_min.min(k[0]).min(k[1]);
            held += u32::from(k[0] == 0.0);
            Ok(())
        },
        &|| {},
    )
    .unwrap();
    let k1: Vec<f64> = r.executions.iter().map(|e| e.k_hat[1]).collect();
    println!(
        "FF-A, payload doubled in execution 20: k1hat {k1:.1?}; k0hat held at 0 in {held} samples"
    );
    // The observer tries to explain the inertia error with friction: without
    // the projection k0hat = sigma1 + sigma2 goes negative and drags
    // k1hat = sigma0 to about -1700 by execution 45; with it k0hat is held at
    // zero whenever its update would cross it, and sigma0hat settles,
    // positive.
    assert!(k_min >= 0.0);
    assert!(held > 0, "the projection never acted");
    assert!(
        k1[19] > 1500.0 && k1[39] > 0.0 && k1[39] < 0.5 * k1[19],
        "{k1:?}"
    );
    let tail = &k1[35..];
    assert!(
        tail[0] - tail[4] < 0.1 * tail[4],
        "sigma0hat still falling: {k1:?}"
    );
}

#[test]
fn events_are_validated_naming_the_event_and_key() {
    let err = |text: &str| Testbed::from_toml(text).unwrap_err().to_string();
    let e = err("[[events]]\nexecution = 3\nfriction.motor.fcx = 0.1\n");
    assert!(
        e.contains("events[0]") && e.contains("unknown key `friction.motor.fcx`"),
        "{e}"
    );
    let e = err("[[events]]\nexecution = 3\nfriction.motor.fc = -0.1\n");
    assert!(
        e.contains("events[0].friction.motor.fc: must be positive"),
        "{e}"
    );
    // the changed plant is checked as a whole: fs below the new fc
    let e = err("[[events]]\nexecution = 1\nfriction.gear.fc = 0.5\n");
    assert!(
        e.contains("events[0].friction.gear.fs: must not be below fc"),
        "{e}"
    );
    let e = err("[[events]]\nexecution = 1\nfriction.motor.fc = 0.01\n[[events]]\nexecution = 2\nat = 99.0\nfault = \"gyro_dropout\"\nduration = 0.1\n");
    assert!(
        e.contains("events[1].at: must be below the task's period"),
        "{e}"
    );
    let e = err("[[events]]\nexecution = 1\ncontroller.k_p = 10\n");
    assert!(
        e.contains("events[0].controller.k_p: not a key an event can change"),
        "{e}"
    );
    // a valid scenario round-trips through TOML
    let ok = Testbed::from_toml(
        "[[events]]\nexecution = 5\nfriction.motor.fc = 0.02\nfriction.motor.fs = 0.03\n\
         [[events]]\nexecution = 7\nat = 0.2\nfault = \"torque_derating\"\nfactor = 0.5\n",
    )
    .unwrap();
    assert_eq!(Testbed::from_toml(&ok.to_toml()).unwrap(), ok);
    let stages = ok.stages().unwrap();
    assert_eq!(stages.len(), 2);
    assert_eq!(stages[0].1.friction.motor.fc, 0.02);
}

#[test]
fn a_derated_drive_stays_within_the_derated_limit() {
    let tb = Testbed::from_toml(
        "[[events]]\nexecution = 1\nfault = \"torque_derating\"\nfactor = 0.1\n",
    )
    .unwrap();
    let r = run(&tb, Scheme::FfA, 3);
    assert_eq!((r.non_finite_torque, r.torque_limit_violations), (0, 0));
    // at 10 % (0.2 N m) the task's accelerations saturate; before, nothing does
    assert_eq!(r.executions[0].saturated, 0);
    assert!(r.executions[2].saturated > 0, "{:?}", r.executions[2]);
}

/// The stress suite's cell: recovery and re-adaptation counts.
mod stress_units {
    use hafc_core::Scheme;
    use hafc_sim::runs::experiment::{Execution, Norms, SchemeRun};
    use hafc_sim::runs::stress::cell;

    fn run(l2: &[f64], modes: &[&'static str]) -> SchemeRun {
        SchemeRun {
            scheme: Scheme::Hybrid,
            executions: l2
                .iter()
                .zip(modes.iter().zip(modes.iter().skip(1).chain(modes.last())))
                .map(|(&x, (&m, &n))| Execution {
                    norms: Norms {
                        load_2norm: x,
                        load_infnorm: x / 10.0,
                        motor_2norm: 0.0,
                        motor_infnorm: 0.0,
                    },
                    theta_m: 0.0,
                    mode: m,
                    next_mode: n,
                    k_hat: [0.0; 3],
                    r_hat_l: 0.0,
                    mu_hat: 0.0,
                    j_l_hat: 1.0,
                    g_hat: [0.0; 2],
                    estimator_rms: 0.0,
                    estimator_offset: 0.0,
                    rejected: 0,
                    saturated: 0,
                    task: 0,
                    changed: false,
                    short_lookahead: 0,
                })
                .collect(),
            last: Default::default(),
            non_finite_torque: 0,
            torque_limit_violations: 0,
            paper_form: false,
        }
    }

    #[test]
    fn recovery_counts_executions_until_the_new_level_holds() {
        // event at 3: 1.0 -> 2.0 spike, then 1.5, 1.2, settling on 1.0
        let l2 = [1.0, 1.0, 1.0, 2.0, 1.5, 1.2, 1.05, 1.0, 0.98, 1.0, 1.01];
        let modes = [
            "q0", "q1", "q1", "q1", "q0", "q0", "q1", "q1", "q1", "q1", "q1",
        ];
        let c = cell(&run(&l2, &modes), 3);
        // steady = median(1.05, 1.0, 0.98, 1.0, 1.01) = 1.0; the last
        // execution outside 10 % is 5 (1.2), so recovery takes 5 + 1 - 3 = 3
        assert_eq!(c.recovered_executions, Some(3));
        assert_eq!((c.load_2norm_before, c.load_2norm_after), (1.0, 1.01));
        assert!((c.peak_load_error - 0.2).abs() < 1e-15);
        assert_eq!(c.transitions, 3);
        // q0 in executions 4 and 5 after the event at 3: back in q1 after 3
        assert_eq!(c.readapted_executions, Some(3));
        // no change at all: recovered at once
        assert_eq!(
            cell(&run(&[1.0; 8], &["q0"; 8]), 3).recovered_executions,
            Some(0)
        );
        // still drifting at the end: no steady level
        let drift = [1.0, 1.0, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0, 2.2];
        assert_eq!(cell(&run(&drift, &["q0"; 9]), 3).recovered_executions, None);
    }
}

/// Friction that comes to depend on the load torque (Coulomb doubling at
/// the task's peak) or falls as the drive warms up: no constant `Khat`
/// matches it, and Hybrid still returns to q1 and stays ahead of FF-A on
/// the load side.
#[test]
fn hybrid_readapts_to_friction_that_depends_on_the_state() {
    let rep = stress_report();
    for case in STATE_DEPENDENT {
        let h = rep.cell(case, Scheme::Hybrid).unwrap();
        let ffa = rep.cell(case, Scheme::FfA).unwrap();
        println!(
            "{case}: Hybrid {:.3e} -> {:.3e} rad (back in q1 after {:?}), FF-A {:.3e} -> {:.3e}",
            h.load_2norm_before,
            h.load_2norm_after,
            h.readapted_executions,
            ffa.load_2norm_before,
            ffa.load_2norm_after
        );
        // it left q1 (three switches) and came back some executions later
        assert_eq!(h.transitions, 3, "{case}: {h:?}");
        assert!(
            h.readapted_executions.is_some_and(|b| b >= 1),
            "{case}: {h:?}"
        );
        assert!(
            h.load_2norm_after < 0.7 * ffa.load_2norm_after,
            "{case}: {h:?} {ffa:?}"
        );
    }
}

/// The accelerometer offsets' stage (`[estimator] accel_offset`,
/// `hafc_core::estimator`) on the family's gear-ratio-120 plant, where
/// without it (`accel_offset = 0`: the bias test holds the biased gravity
/// angle out) a 0.2 m/s^2 bias step on one accelerometer leaves the load
/// error of every later execution nearly doubled. As the testbed starts it
/// by default, on the first bias the bias test confirms: without a fault
/// every execution's norms are those without the stage, to the bit; with
/// the step, the peak stays within 1.5 times the fault-free one, Hybrid
/// stays in `q1`, and the last execution is back at the fault-free level.
#[test]
fn the_offsets_stage_rides_out_an_accelerometer_bias_step() {
    let base = Testbed::from_toml("[drive]\nn = 120.0\n").unwrap();
    let map = common::map(&base);
    // the stress suite's case: 0.2 m/s^2, a quarter into execution 20
    let step = hafc_sim::runs::stress::case_events(&base, "accel_bias_step", 20).unwrap();
    let default = base.estimator.accel_offset;
    assert!(default > 0.0);
    let cases = [(0.0, false), (0.0, true), (default, false), (default, true)];
    let runs = par_map(&cases, 2, |&(offset, fault)| {
        let mut tb = base.clone();
        tb.estimator.accel_offset = offset;
        if fault {
            tb.events = step.clone();
        }
        let opts = RunOptions {
            executions: 60,
            seed: 1,
        };
        run_scheme(&tb, &map, Scheme::Hybrid, opts, &mut |_| Ok(()), &|| {}).unwrap()
    });
    let peak = |r: &SchemeRun| {
        r.executions[20..]
            .iter()
            .map(|e| e.norms.load_infnorm)
            .fold(0.0, f64::max)
    };
    let last = |r: &SchemeRun| r.executions.last().unwrap().norms.load_2norm;
    for (&(offset, fault), r) in cases.iter().zip(&runs) {
        println!(
            "accel_offset {offset}, bias step {fault}: peak {:.3e} rad, last execution {:.3e} rad, {}",
            peak(r),
            last(r),
            modes(r)
        );
    }
    let [plain, plain_step, staged, staged_step] = &runs[..] else {
        unreachable!()
    };
    assert!(
        last(plain_step) > 1.5 * last(plain),
        "the step should matter"
    );
    let norms = |r: &SchemeRun| r.executions.iter().map(|e| e.norms).collect::<Vec<_>>();
    assert!(
        norms(staged) == norms(plain),
        "a dormant stage changed the run"
    );
    assert!(peak(staged_step) <= 1.5 * peak(staged));
    assert!(last(staged_step) <= 1.1 * last(staged));
    let m = modes(staged_step);
    let first = m.find('1').unwrap();
    assert!(m[first..].chars().all(|c| c == '1'), "left q1: {m}");
}

/// The torque-limit count is the rig's, from the events and `drive.u_max`,
/// not the controller's own limit: with the stress suite's derating to
/// 60 % from a quarter into execution 1, a command of 0.7 `u_max` is
/// counted from the derating on and not before, one at the derated limit
/// is not, and a command above `u_max` counts before any derating (the
/// plant clamps every one of them).
#[test]
fn the_rig_counts_commands_above_the_limit_in_effect() {
    let base = Testbed::default();
    let mut tb = base.clone();
    tb.events = hafc_sim::runs::stress::case_events(&base, "torque_derating", 1).unwrap();
    let period = base.task().unwrap().period();
    let per = (period / base.timing.dt).round() as u64;
    let u_max = base.drive.u_max;
    let drive = |u: f64, samples: u64| {
        let mut rig =
            hafc_sim::world::rig::Rig::with_events(&tb, 1, &|ex| u64::from(ex) * per).unwrap();
        for _ in 0..samples {
            rig.derating();
            rig.read();
            rig.actuate(u);
            rig.advance();
        }
        rig.over_limit()
    };
    let start = per + per / 4;
    assert_eq!(drive(0.7 * u_max, start - 1), 0);
    let counted = drive(0.7 * u_max, 2 * per);
    assert!(
        counted > 0 && counted.abs_diff(2 * per - start) <= 1,
        "{counted} of {} after the derating",
        2 * per - start
    );
    assert_eq!(drive(0.6 * u_max, 2 * per), 0);
    assert_eq!(drive(1.01 * u_max, 10), 10);
    assert_eq!(drive(-1.01 * u_max, 10), 10);
}

/// A derating that binds: the torque limit cut to 10 % of `u_max` (below
/// the task's peak torque) from a quarter into execution 1. Every scheme
/// keeps its commands within the derated limit, as the rig counts them
/// against the events' limit, and does saturate there (the case tests the
/// limit, not a torque that never reaches it).
#[test]
fn a_binding_derating_is_respected_by_every_scheme() {
    use hafc_sim::world::scenario::{Event, Fault};
    let base = Testbed::default();
    let mut tb = base.clone();
    tb.events = vec![Event {
        execution: 1,
        at: 0.25 * base.task().unwrap().period(),
        changes: Vec::new(),
        fault: Some(Fault::TorqueDerating {
            factor: 0.1,
            duration: None,
        }),
        power_cycle: None,
        sequence: None,
    }];
    let map = common::map(&base);
    let runs = par_map(&Scheme::ALL, 2, |&scheme| {
        let opts = RunOptions {
            executions: 3,
            seed: 1,
        };
        run_scheme(&tb, &map, scheme, opts, &mut |_| Ok(()), &|| {}).unwrap()
    });
    for (scheme, r) in Scheme::ALL.iter().zip(&runs) {
        let saturated: u32 = r.executions.iter().map(|e| e.saturated).sum();
        println!(
            "{}: {saturated} samples at the derated limit, {} above it",
            scheme.name(),
            r.torque_limit_violations
        );
        assert_eq!(r.torque_limit_violations, 0, "{}", scheme.name());
        assert!(
            saturated > 0,
            "{}: the derating did not bind",
            scheme.name()
        );
    }
}
