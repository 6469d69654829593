//! The payload estimate (9a) in closed loop: an unknown payload that doubles
//! the load inertia mid-run (stress case `payload_x2`), on the default plant
//! and on plants of the family nobody tuned the gain for, and what the
//! estimate costs where the payload is the configured one.

mod common;

use hafc_core::Scheme;
use hafc_sim::runs::stress::{case_testbed, cell};
use hafc_sim::Testbed;

/// The payload estimate on, with the gain and guards of docs/changing-world.md's
/// configuration (`[payload] gamma = 30`, the default bounds and
/// `min_acceleration`).
fn estimating(tb: &Testbed) -> Testbed {
    let gains: toml::Value = toml::from_str("[payload]\ngamma = 30.0\n").unwrap();
    tb.overridden(gains).unwrap()
}

/// With the payload doubled from execution 20 of 60 and the compensator
/// not told, Hybrid with the estimate ends at a load 2-norm below a quarter
/// of Hybrid's without it, back in `q1`, on the default plant and on the
/// family's gear ratio 120 and motor friction x2; `Jlhat` ends within 10 %
/// of the doubled inertia.
#[test]
fn the_estimate_recovers_an_unknown_payload_across_the_family() {
    let plants: Vec<(String, Testbed)> = common::family()
        .into_iter()
        .filter(|(n, _)| ["default", "gear ratio 120", "motor friction x2"].contains(&n.as_str()))
        .collect();
    assert_eq!(plants.len(), 3);
    for (name, plant) in plants {
        let k = 20;
        let case = case_testbed(&plant, "payload_x2", k).unwrap();
        let without = cell(&common::run(&case, Scheme::Hybrid, 60), k);
        let run = common::run(&estimating(&case), Scheme::Hybrid, 60);
        let with = cell(&run, k);
        let j_l = run.executions.last().unwrap().j_l_hat;
        println!(
            "{name}: last load 2-norm {:.3e} rad with the estimate, {:.3e} without; back in q1 after {:?}; Jlhat {j_l:.3} (plant {:.3})",
            with.load_2norm_after,
            without.load_2norm_after,
            with.readapted_executions,
            2.0 * plant.drive.j_l
        );
        assert_eq!(with.non_finite_torque + with.torque_limit_violations, 0);
        // it left q1 on the change and came back (not "never left")
        assert_eq!(with.transitions, 3, "{name}: {with:?}");
        assert!(
            with.readapted_executions.is_some_and(|b| b >= 1),
            "{name}: {with:?}"
        );
        assert!(
            with.load_2norm_after < 0.25 * without.load_2norm_after,
            "{name}: {with:?} {without:?}"
        );
        assert!(
            (j_l / (2.0 * plant.drive.j_l) - 1.0).abs() < 0.1,
            "{name}: Jlhat {j_l}"
        );
    }
}

/// Where the payload is the configured one, the estimate costs Hybrid at
/// most 1.5 points of Table 2's improvement (40 executions).
#[test]
fn the_estimate_costs_little_where_the_payload_is_known() {
    let tb = Testbed::default();
    let base = common::run(&tb, Scheme::NoComp, 40)
        .final_norms()
        .load_2norm;
    let pct = |t: &Testbed| {
        let l2 = common::run(t, Scheme::Hybrid, 40).final_norms().load_2norm;
        hafc_sim::runs::experiment::improvement(l2, base)
    };
    let (without, with) = (pct(&tb), pct(&estimating(&tb)));
    println!("Hybrid {without:+.1} % without the estimate, {with:+.1} % with it");
    assert!(with > without - 1.5, "{without} -> {with}");
}
