//! The joint torque a motion controller knows (`Motion::joint_torque`, the
//! method's section 12) on the single joint: a payload's gravity torque
//! the axis is told of per sample deflects the motor reference by it, so
//! that the joint does not sag; told the joint's own inertia torque only,
//! the axis runs as with its own load model; a non-finite torque is
//! ignored and flagged.

use hafc_core::{AnyScheme, Axis, Scheme};
mod common;

use hafc_sim::world::rig::Rig;
use hafc_sim::Testbed;

/// An unbalanced payload, `m g l = 20 N m` with its centre of mass 0.3 rad
/// off the payload's axis.
const G: f64 = 20.0;
const ALPHA: f64 = 0.3;

fn loaded(tb: &Testbed) -> Testbed {
    tb.clone()
        .overridden(
            toml::from_str(&format!(
                "[drive]\ngravity_torque = {G}\ngravity_offset = {ALPHA}\n"
            ))
            .unwrap(),
        )
        .unwrap()
}

/// What the axis is told of the joint torque.
#[derive(Clone, Copy, PartialEq)]
enum Told {
    Nothing,
    /// `Jl th_ld''` with its derivatives.
    Inertia,
    /// `Jl th_ld'' + m g l cos(th_ld + alpha)` with its derivatives.
    InertiaAndGravity,
    /// A NaN torque.
    NotFinite,
}

/// The load error's 2-norm over each execution, and the samples the axis
/// flagged as having ignored an input.
fn run(tb: &Testbed, scheme: Scheme, told: Told, executions: u32) -> (Vec<f64>, u64) {
    let map = tb.lumped_static_map();
    let cfg = hafc_sim::control::setup::axis(tb, scheme, &map).unwrap();
    let axis: Axis<f64, AnyScheme> = cfg.try_build().unwrap();
    let j_l = tb.drive.j_l;
    let mut rig = Rig::new(tb, 3);
    let mut st = axis.state(rig.state().theta_m);
    let per = axis.samples_per_execution();
    let mut norms = Vec::new();
    let mut ignored = 0;
    for _ in 0..executions {
        let mut sum = 0.0;
        for k in 0..per {
            let mut motion = axis.motion(k);
            let r = motion.reference;
            let (th, w, a) = (r.theta + ALPHA, r.velocity, r.acceleration);
            let inertia = [j_l * r.acceleration, j_l * r.jerk, j_l * r.snap];
            let gravity = [
                G * th.cos(),
                -G * th.sin() * w,
                -G * (th.cos() * w * w + th.sin() * a),
            ];
            motion.joint_torque = match told {
                Told::Nothing => None,
                Told::Inertia => Some(inertia),
                Told::InertiaAndGravity => Some(std::array::from_fn(|i| inertia[i] + gravity[i])),
                Told::NotFinite => Some([f64::NAN, 0.0, 0.0]),
            };
            let sensors = rig.read().sensors(None);
            let e = rig.state().theta_l - r.theta;
            sum += e * e;
            let out = axis.step_motion(&mut st, &sensors, &motion);
            ignored += u64::from(out.compensator.flags.ignored_input);
            rig.actuate(out.compensator.u);
            rig.advance();
        }
        norms.push(sum.sqrt());
    }
    (norms, ignored)
}

/// On the default plant and the family's (the gear ratio, the payload, the
/// friction levels, the delay varied): the told joint does not sag.
#[test]
fn a_gravity_torque_the_axis_is_told_of_does_not_sag_the_joint() {
    for (name, plant) in common::family() {
        let tb = loaded(&plant);
        let (j_l, blind) = (tb.drive.j_l, run(&tb, Scheme::NoComp, Told::Nothing, 2).0);
        let told = run(&tb, Scheme::NoComp, Told::InertiaAndGravity, 2).0;
        eprintln!(
            "{name} (Jl {j_l:.3}), No-Comp, m g l = {G} N m: load 2-norm {:.3e} rad untold, {:.3e} told",
            blind[1], told[1]
        );
        // the sag G/k_j is what the untold joint carries through the task
        assert!(
            told[1] < 0.3 * blind[1],
            "{name}: {told:?} against {blind:?}"
        );
    }
}

#[test]
fn told_its_own_inertia_torque_the_axis_runs_as_with_its_own_model() {
    let tb = Testbed::default();
    for scheme in [Scheme::NoComp, Scheme::Hybrid] {
        let (own, _) = run(&tb, scheme, Told::Nothing, 3);
        let (told, _) = run(&tb, scheme, Told::Inertia, 3);
        for (a, b) in own.iter().zip(&told) {
            // the estimator's joint model takes the desired acceleration
            // instead of the measured one: a small difference
            assert!(
                (a - b).abs() < 0.05 * a,
                "{scheme:?}: {own:?} against {told:?}"
            );
        }
    }
}

#[test]
fn a_non_finite_joint_torque_is_ignored_and_flagged() {
    let tb = Testbed::default();
    let (own, none) = run(&tb, Scheme::Hybrid, Told::Nothing, 1);
    let (nan, flagged) = run(&tb, Scheme::Hybrid, Told::NotFinite, 1);
    assert_eq!(none, 0);
    assert!(flagged > 0);
    assert!(
        (own[0] - nan[0]).abs() <= 1e-12 * own[0],
        "{own:?} against {nan:?}"
    );
}
