//! The payload's gravity torque (9b) in closed loop: a joint whose payload's
//! centre of mass is off the axis (`drive.gravity_torque`, the plane of
//! motion containing gravity), on plants of the family nobody tuned the gain
//! for, and what the estimate costs on a balanced load.

mod common;

use hafc_core::Scheme;
use hafc_sim::runs::experiment::improvement;
use hafc_sim::Testbed;

fn with(tb: &Testbed, toml_text: &str) -> Testbed {
    tb.overridden(toml::from_str(toml_text).unwrap()).unwrap()
}

/// The configuration of (9b) in docs/changing-world.md: `[payload] gravity_gamma = 100`.
const ESTIMATING: &str = "[payload]\ngravity_gamma = 100.0\n";

/// An unbalanced payload (`m g l = 10 N m`, about the task's peak inertia
/// torque, its centre of mass 0.3 rad off the payload's axis) that the
/// compensator is not told of: without (9b) the integrator of (11) chases
/// the gravity torque through every move and no scheme gains more than a
/// few points on No-Comp; with it, Hybrid is at least 60 points better
/// after 40 executions on the default plant, the gear ratio 50 (the gain
/// acts 2.6 times as strongly on the motor) and the doubled payload, and
/// the gravity torque at the middle of the task's range is within 15 % of
/// the plant's (Hybrid freezes `Ghat` in `q1`, where the supervisor
/// settles; the test prints each plant's figures).
#[test]
fn the_gravity_estimate_learns_an_unbalanced_payload_across_the_family() {
    let (g, alpha) = (10.0f64, 0.3f64);
    let plants: Vec<(String, Testbed)> = common::family()
        .into_iter()
        .filter(|(n, _)| ["default", "gear ratio 50", "payload x2"].contains(&n.as_str()))
        .collect();
    assert_eq!(plants.len(), 3);
    // the plant's torque at 0.25 rad, the middle of the task's 0.5 rad
    let truth = g * (0.25 + alpha).cos();
    for (name, plant) in plants {
        let plant = with(
            &plant,
            &format!("[drive]\ngravity_torque = {g}\ngravity_offset = {alpha}\n"),
        );
        let base = common::run(&plant, Scheme::NoComp, 40)
            .final_norms()
            .load_2norm;
        let without = improvement(
            common::run(&plant, Scheme::Hybrid, 40)
                .final_norms()
                .load_2norm,
            base,
        );
        let run = common::run(&with(&plant, ESTIMATING), Scheme::Hybrid, 40);
        let with_it = improvement(run.final_norms().load_2norm, base);
        let gh = run.executions.last().unwrap().g_hat;
        let torque = gh[0] * 0.25f64.sin() + gh[1] * 0.25f64.cos();
        println!(
            "{name}: Hybrid {without:+.1} % without (9b), {with_it:+.1} % with it; Ghat {gh:.2?}, torque at 0.25 rad {torque:.2} N m (plant {truth:.2})"
        );
        assert!(with_it > without + 60.0, "{name}: {without} -> {with_it}");
        assert!(((torque - truth) / truth).abs() < 0.15, "{name}: {torque}");
        assert_eq!(run.executions.iter().map(|e| e.rejected).sum::<u32>(), 0);
    }
}

/// On a balanced load (the default plant, no gravity torque) the estimate
/// costs Hybrid at most 1.5 points of Table 2's improvement over 40
/// executions (the test prints both), and `Ghat` stays small.
#[test]
fn the_gravity_estimate_costs_little_on_a_balanced_load() {
    let tb = Testbed::default();
    let base = common::run(&tb, Scheme::NoComp, 40)
        .final_norms()
        .load_2norm;
    let pct = |t: &Testbed| {
        let run = common::run(t, Scheme::Hybrid, 40);
        (
            improvement(run.final_norms().load_2norm, base),
            run.executions.last().unwrap().g_hat,
        )
    };
    let ((without, _), (with_it, gh)) = (pct(&tb), pct(&with(&tb, ESTIMATING)));
    println!("Hybrid {without:+.1} % without (9b), {with_it:+.1} % with it; Ghat {gh:.3?}");
    assert!(with_it > without - 1.5, "{without} -> {with_it}");
    assert!((gh[0] * gh[0] + gh[1] * gh[1]).sqrt() < 0.5, "{gh:?}");
}

/// The testbed refuses a gravity torque where gravity cannot act and one
/// the motor cannot hold, naming the key.
#[test]
fn a_gravity_torque_the_joint_cannot_have_is_refused() {
    let tb = Testbed::default();
    let err = |t: &str| {
        tb.overridden(toml::from_str(t).unwrap())
            .unwrap_err()
            .to_string()
    };
    let e = err("[drive]\ngravity_torque = 5.0\n[sensors]\ngravity_in_plane = false\n");
    assert!(
        e.contains("drive.gravity_torque") && e.contains("vertical"),
        "{e}"
    );
    let e = err("[drive]\ngravity_torque = 100.0\n");
    assert!(
        e.contains("drive.gravity_torque") && e.contains("u_max"),
        "{e}"
    );
    let e = err("[payload]\ngravity_gamma = 1.0\nmin_acceleration = 0.0\n");
    assert!(e.contains("payload.min_acceleration"), "{e}");
}
