//! The arm's plant (`hafc_sim::world::arm::plant`): Spong's elastic-joint
//! model with a single joint's drive in every joint. Its energy without
//! friction and damping, friction that only dissipates, the rest the arm
//! holds under gravity, and an arm of one joint against the single joint's
//! plant.

mod common;

use hafc_sim::world::arm::{ArmPlant, ArmSpec, Body, Chain};
use hafc_sim::world::plant::{FrictionElement, Integration, PlantState, GRAVITY};
use hafc_sim::Testbed;
use nalgebra::{Isometry3, Matrix3, Rotation3, Unit, Vector3};

/// A friction element that exerts nothing.
fn none() -> FrictionElement {
    FrictionElement {
        fc: 0.0,
        fs: 0.0,
        sigma0: 0.0,
        sigma1: 0.0,
        sigma2: 0.0,
        ..Testbed::default().friction.motor
    }
}

/// The shipped Manutec r3 with its drives.
fn manutec() -> ArmPlant {
    ArmSpec::shipped("manutec_r3").unwrap().plant()
}

/// ... frictionless and undamped.
fn conservative() -> ArmPlant {
    let mut p = manutec();
    for d in &mut p.drives {
        (d.motor, d.gear, d.load) = (none(), none(), none());
        d.d_j = 0.0;
        d.te_amplitude = 0.0;
    }
    p
}

const POSE: [f64; 6] = [0.3, -0.5, 0.8, 0.2, 0.4, -0.3];

#[test]
fn without_friction_and_damping_the_arm_conserves_its_energy() {
    let p = conservative();
    // at rest, each joint holding its link's gravity, the motors unpowered:
    // the arm falls, motors, springs and links exchanging energy
    let mut s = p.at_rest(&POSE);
    let e0 = p.energy(&s);
    let substeps = p.substeps(&s, 1e-3, 8);
    let (mut swing, mut deflection): (f64, f64) = (0.0, 0.0);
    for _ in 0..10_000 {
        p.advance(&mut s, &[0.0; 6], 1e-3, 8).unwrap();
        swing = swing.max(p.chain.energy(&s.q(), &s.qd()).0);
        for (j, d) in s.joints.iter().zip(&p.drives) {
            deflection = deflection.max((j.theta_m / d.n - j.theta_l).abs());
        }
    }
    let drift = (p.energy(&s) - e0).abs() / swing;
    eprintln!(
        "10 s: energy drift {drift:.2e} of the links' largest kinetic energy {swing:.1} J, \
         deflection up to {deflection:.2e} rad, {substeps} substeps per ms"
    );
    assert!(
        swing > 10.0 && deflection > 1e-4,
        "the arm moves and its joints deflect"
    );
    assert!(drift < 1e-9, "energy drift {drift:e}");
}

#[test]
fn friction_and_damping_only_dissipate() {
    let p = manutec();
    let mut s = p.at_rest(&POSE);
    let mut e = p.energy(&s);
    let e0 = e;
    for _ in 0..3000 {
        p.advance(&mut s, &[0.0; 6], 1e-3, 8).unwrap();
        let now = p.energy(&s);
        // the bristles store a little energy of their own (not counted):
        // allow their share, sigma0 z^2 / 2, far below the falls'
        assert!(
            now <= e + 1e-6 * e0.abs().max(1.0),
            "energy rose: {e} -> {now}"
        );
        e = now;
    }
    assert!(e < e0, "the arm lost energy to friction");
}

#[test]
fn the_motors_holding_gravity_keep_the_arm_at_rest() {
    let p = manutec();
    let mut s = p.at_rest(&POSE);
    let g = p.chain.gravity_torques(&POSE);
    let u: Vec<f64> = p
        .drives
        .iter()
        .enumerate()
        .map(|(i, d)| g[i] / d.n)
        .collect();
    let (qdd, alpha_m) = p.accelerations(&s, &u).unwrap();
    assert!(
        qdd.amax() < 1e-9 && alpha_m.iter().all(|a| a.abs() < 1e-9),
        "{qdd} {alpha_m:?}"
    );
    for _ in 0..1000 {
        p.advance(&mut s, &u, 1e-3, 8).unwrap();
    }
    for (q, want) in s.q().iter().zip(POSE) {
        assert!((q - want).abs() < 1e-9, "{q} against {want}");
    }
}

/// One link turning about the vertical axis through its centre of mass:
/// the single joint's load, gravity doing nothing.
fn one_link(j_l: f64) -> Chain {
    Chain {
        bodies: vec![Body {
            joint: "joint".into(),
            link: "link".into(),
            limits: None,
            rotation: Rotation3::identity(),
            translation: Vector3::zeros(),
            axis: Unit::new_normalize(Vector3::z()),
            mass: 1.0,
            com: Vector3::zeros(),
            inertia: Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, j_l)),
        }],
        gravity: Vector3::new(0.0, 0.0, -GRAVITY),
        tool: Isometry3::identity(),
        tool_link: "link".into(),
    }
}

#[test]
fn an_arm_of_one_joint_is_the_single_joint_plant() {
    let tb = Testbed::default();
    let single = tb.plant();
    let arm = ArmPlant::new(one_link(single.j_l), vec![single]).unwrap();
    let mut a = arm.at_rest(&[0.0]);
    let mut b = PlantState::default();
    let (mut moved, mut worst): (f64, f64) = (0.0, 0.0);
    for k in 0..4000 {
        // a torque through stick, slip and reversals
        let u = 0.8 * single.u_max * (k as f64 * 2e-3).sin() * (k as f64 * 3e-4).cos();
        arm.advance(&mut a, &[u], tb.timing.dt, 8).unwrap();
        single.advance(&mut b, u, tb.timing.dt, Integration::split(8));
        let j = &a.joints[0];
        worst = worst
            .max((j.theta_l - b.theta_l).abs())
            .max((j.theta_m - b.theta_m).abs() / single.n);
        moved = moved.max(b.theta_l.abs());
    }
    eprintln!("one joint: {worst:.2e} rad apart over 4000 periods (load up to {moved:.3} rad)");
    assert!(moved > 0.1, "the load moves ({moved} rad)");
    assert!(worst < 1e-9, "{worst:e} rad apart");
}

#[test]
fn a_chain_and_drives_that_do_not_match_are_refused() {
    let p = manutec();
    let e = ArmPlant::new(p.chain.clone(), p.drives[..5].to_vec()).unwrap_err();
    assert!(e.to_string().contains("arm.joints"), "{e}");
}

/// The single joint's plant takes the substeps its stiffest mode needs
/// (`PlantParams::resolving`): unchanged on the testbed's plants, raised on
/// a joint whose light link sits on a stiff joint with a damped bristle (the
/// Manutec r3's wrist roll as a single-joint testbed), which its eight
/// substeps would let diverge.
#[test]
fn a_joint_takes_the_substeps_its_stiffest_mode_needs() {
    let family =
        std::iter::once(("default".to_string(), Testbed::default())).chain(common::family());
    for (name, tb) in family {
        let i = tb.timing.integration();
        assert_eq!(tb.plant().resolving(i, tb.timing.dt), i, "{name}");
    }
    let wrist = &ArmSpec::shipped("manutec_r3").unwrap().joints[5];
    let i = wrist.timing.integration();
    let raised = wrist.plant().resolving(i, wrist.timing.dt);
    assert!(
        raised.slow_substeps > i.slow_substeps
            && raised.substeps.is_multiple_of(raised.slow_substeps)
    );
    let map = wrist.lumped_static_map();
    let run = hafc_sim::runs::experiment::run_scheme(
        wrist,
        &map,
        hafc_core::Scheme::NoComp,
        hafc_sim::runs::experiment::RunOptions {
            executions: 1,
            seed: 1,
        },
        &mut |_| Ok(()),
        &|| {},
    )
    .unwrap();
    let norm = run.executions[0].norms.load_2norm;
    eprintln!("Manutec r3 wrist as a single joint: {raised:?}, load 2-norm {norm:.3e} rad");
    assert!(norm.is_finite() && norm < 0.1, "{norm}");
}

/// A plant no integration of the testbed's can hold (a modes' rate that
/// would take more than a million substeps a period) is refused when it
/// diverges, naming `timing.substeps`, instead of giving non-finite norms.
#[test]
fn a_plant_that_diverges_is_refused_naming_the_substeps() {
    let tb = Testbed::default()
        .overridden(toml::from_str("[drive]\nj_l = 1e-14\n").unwrap())
        .unwrap();
    let e = hafc_sim::runs::experiment::run_scheme(
        &tb,
        &tb.lumped_static_map(),
        hafc_core::Scheme::NoComp,
        hafc_sim::runs::experiment::RunOptions {
            executions: 1,
            seed: 1,
        },
        &mut |_| Ok(()),
        &|| {},
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("timing.substeps") && e.to_string().contains("diverged"),
        "{e}"
    );
}
