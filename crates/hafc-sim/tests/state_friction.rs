//! Friction that depends on the state: the load torque the element carries
//! and the drive's temperature (the plant's equations in `hafc_sim::world::plant`),
//! checked in closed loop against the plant's own signals.

mod common;

use hafc_core::Scheme;
use hafc_sim::runs::stress::case_testbed;
use hafc_sim::Testbed;

/// The default testbed with the changes of stress case `case` made from the
/// start.
fn with_case(case: &str) -> Testbed {
    let tb = Testbed::default();
    let changed = case_testbed(&tb, case, 0).unwrap();
    let pairs: Vec<(String, toml::Value)> = changed
        .events
        .iter()
        .flat_map(|e| e.changes.iter().cloned())
        .collect();
    tb.overridden(
        hafc_sim::world::keys::nest(pairs.iter().map(|(k, v)| (k.as_str(), v.clone()))).unwrap(),
    )
    .unwrap()
}

/// Where the gear meshing slides fast (its Stribeck term gone), its
/// friction is `sgn(v) (Fc + mu |tau_j| / N) + sigma2 v`: the Coulomb level
/// risen by the torque it carries.
#[test]
fn meshing_friction_rises_with_the_transmitted_torque() {
    let tb = with_case("load_dependent");
    let g = tb.friction.gear;
    assert!(g.load_coefficient > 0.0);
    let mut log = Vec::new();
    common::run_logged(&tb, Scheme::Hybrid, 3, Some(&mut log));
    let (mut checked, mut worst, mut rise) = (0, 0.0f64, 0.0f64);
    for s in &log {
        let v = s.plant.omega_m;
        if v.abs() < 10.0 * g.vs {
            continue;
        }
        let carried = s.plant.tau_j.abs() / tb.drive.n;
        let level = g.fc + g.load_coefficient * carried;
        let want = v.signum() * level + g.sigma2 * v;
        worst = worst.max((s.plant.friction[1] - want).abs() / want.abs());
        rise = rise.max(level / g.fc);
        checked += 1;
    }
    println!("{checked} sliding samples, worst relative deviation {worst:.2e}, level up to {rise:.2} times Fc");
    assert!(checked > 500);
    assert!(worst < 0.02, "{worst}");
    // the case makes Coulomb double at the task's peak torque
    assert!(rise > 1.6 && rise < 2.5, "{rise}");
}

/// The drive warms towards `R P` with its time constant, and its friction
/// falls with the temperature.
#[test]
fn the_warming_drive_loses_friction() {
    let tb = with_case("warm_up");
    let mut log = Vec::new();
    common::run_logged(&tb, Scheme::Hybrid, 30, Some(&mut log));
    let temps: Vec<f64> = log.iter().map(|s| s.plant.temperature).collect();
    assert!(temps[0] >= 0.0 && temps.iter().all(|t| t.is_finite()));
    let rms = |e: u32| {
        let v: Vec<f64> = log
            .iter()
            .filter(|s| s.execution == e)
            .map(|s| s.plant.friction_total)
            .collect();
        (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
    };
    let at = |e: u32| {
        log.iter()
            .rev()
            .find(|s| s.execution == e)
            .unwrap()
            .plant
            .temperature
    };
    println!(
        "temperature rise after 1, 10, 30 executions: {:.2} {:.2} {:.2} K; friction RMS {:.4} -> {:.4} N m",
        at(0),
        at(9),
        at(29),
        rms(0),
        rms(29)
    );
    // warming, by less each execution (first order)
    assert!(at(0) > 0.0 && at(9) > at(0) && at(29) > at(9));
    assert!(at(29) - at(19) < at(9) - at(0));
    // a third of the way to -40 % after 30 executions (time constant 33)
    let fall = 1.0 - rms(29) / rms(0);
    assert!(fall > 0.1 && fall < 0.4, "{fall}");
}

/// The recommended gains of the compensator's load-torque term (7a) on the
/// default joint (`[observer.load_torque]`, docs/changing-world.md "State-dependent
/// friction").
fn with_load_torque_term(tb: &Testbed) -> Testbed {
    let gains: toml::Value = toml::from_str("[observer.load_torque]\ngamma = 100.0\n").unwrap();
    tb.overridden(gains).unwrap()
}

/// The load-torque term in the compensator: on the plant whose meshing and
/// load-bearing Coulomb levels double at the task's peak torque, Hybrid with
/// the term is at least 10 points (of improvement over No-Comp, load 2-norm
/// of the last execution) ahead of Hybrid without it; on the default plant,
/// where friction does not depend on the load, it costs at most 1 point.
#[test]
fn the_load_torque_term_recovers_what_the_load_dependence_costs() {
    for (name, tb, gain_at_least) in [
        ("load-dependent", with_case("load_dependent"), 10.0),
        ("default", Testbed::default(), -1.0),
    ] {
        let base = common::run(&tb, Scheme::NoComp, 40)
            .final_norms()
            .load_2norm;
        let pct = |t: &Testbed| {
            let r = common::run(t, Scheme::Hybrid, 40);
            assert_eq!(r.non_finite_torque + r.torque_limit_violations, 0);
            hafc_sim::runs::experiment::improvement(r.final_norms().load_2norm, base)
        };
        let (without, with) = (pct(&tb), pct(&with_load_torque_term(&tb)));
        println!("{name}: Hybrid {without:+.1} % without the term, {with:+.1} % with it (No-Comp {base:.3e} rad)");
        assert!(
            with - without >= gain_at_least,
            "{name}: {without} -> {with}"
        );
    }
}
