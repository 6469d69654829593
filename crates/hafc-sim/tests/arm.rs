//! The arm's rigid-body part: the URDF reader's refusals and the dynamics'
//! physics (the comparison with Pinocchio is in the Python tests, where
//! Pinocchio is).

use hafc_sim::world::arm::{chain_from_urdf, Chain};
use nalgebra::{DVector, Vector3};

const IIWA: &str = include_str!("../arms/iiwa14.urdf");
const G: Vector3<f64> = Vector3::new(0.0, 0.0, -hafc_sim::world::plant::GRAVITY);

fn iiwa() -> Chain {
    chain_from_urdf(IIWA, G, None).unwrap()
}

/// A reproducible configuration in the joints' ranges.
fn config(k: usize) -> Vec<f64> {
    (0..7)
        .map(|i| ((k * 7 + i) as f64 * 0.618_034).fract() * 4.0 - 2.0)
        .collect()
}

#[test]
fn the_iiwa_reads_as_seven_joints_with_its_masses_and_flange() {
    let c = iiwa();
    assert_eq!(c.dof(), 7);
    assert_eq!(c.bodies[0].joint, "iiwa_joint_1");
    let mass: f64 = c.bodies.iter().map(|b| b.mass).sum();
    // the links 1..7 of Drake's file (link 0 is the fixed base)
    assert!(
        (mass - (5.76 + 6.35 + 3.5 * 3.0 + 1.8 + 1.2)).abs() < 1e-12,
        "{mass}"
    );
    // stretched upwards: the flange 0.1575 + 0.2025 + 0.2045 + 0.2155 + 0.1845
    // + 0.2155 + 0.081 + 0.045 m above the base
    let p = c.tool_position(&[0.0; 7]);
    assert!(p.x.abs() < 1e-12 && p.y.abs() < 1e-12, "{p}");
    assert!((p.z - 1.306).abs() < 1e-12, "{p}");
}

#[test]
fn the_manutec_r3_reads_as_six_joints_with_its_masses_and_flange() {
    let text = hafc_sim::world::arm::shipped("manutec_r3").unwrap();
    let c = chain_from_urdf(text, G, None).unwrap();
    assert_eq!(c.dof(), 6);
    let mass: f64 = c.bodies.iter().map(|b| b.mass).sum();
    assert!(
        (mass - (1.0 + 56.5 + 26.4 + 28.7 + 5.2 + 0.5)).abs() < 1e-12,
        "{mass}"
    );
    // the MSL's frames are y-up; the bodies' r add up to 2.05 m along it
    // and 0.3 - 0.155 m along its z, this file's -y
    let p = c.tool_position(&[0.0; 6]);
    assert!((p - Vector3::new(0.0, -0.145, 2.05)).norm() < 1e-12, "{p}");
}

#[test]
fn inverse_dynamics_is_m_qdd_plus_c_plus_g_and_m_is_positive_definite() {
    let c = iiwa();
    for k in 0..50 {
        let (q, qd, qdd) = (config(k), config(k + 1000), config(k + 2000));
        let m = c.mass_matrix(&q);
        assert!((&m - m.transpose()).amax() < 1e-14);
        assert!(m.clone().cholesky().is_some());
        let tau = c.inverse_dynamics(&q, &qd, &qdd, true);
        let sum =
            &m * DVector::from_column_slice(&qdd) + c.coriolis(&q, &qd) + c.gravity_torques(&q);
        assert!((&tau - &sum).amax() < 1e-10 * tau.amax(), "{k}");
        // and the forward dynamics inverts it
        let back = c.forward_dynamics(&q, &qd, tau.as_slice()).unwrap();
        assert!((back - DVector::from_column_slice(&qdd)).amax() < 1e-9);
        // C q' does no work on the arm: q'^T (M' - 2C) q' = 0 in the
        // energy balance, checked through the power of gravity below
    }
}

/// The power that the gravity torques take is the rate of the potential
/// energy: `q'^T g(q) = dV/dt`.
#[test]
fn gravity_torques_are_the_gradient_of_the_potential() {
    let c = iiwa();
    for k in 0..20 {
        let q = config(k);
        let g = c.gravity_torques(&q);
        for i in 0..7 {
            let h = 1e-6;
            let (mut a, mut b) = (q.clone(), q.clone());
            a[i] += h;
            b[i] -= h;
            let dv = (c.energy(&a, &[0.0; 7]).1 - c.energy(&b, &[0.0; 7]).1) / (2.0 * h);
            assert!(
                (dv - g[i]).abs() < 1e-6 * g.amax().max(1.0),
                "{k} {i}: {dv} {}",
                g[i]
            );
        }
    }
}

/// Without friction and damping the arm falls and swings for 10 s keeping
/// its energy (RK4, 0.25 ms).
#[test]
fn the_free_arm_conserves_its_energy() {
    for name in ["iiwa14", "manutec_r3"] {
        let c = chain_from_urdf(hafc_sim::world::arm::shipped(name).unwrap(), G, None).unwrap();
        free_fall(name, &c);
    }
}

fn free_fall(name: &str, c: &Chain) {
    let n = c.dof();
    let mut q: Vec<f64> = [0.3, 1.0, -0.4, -1.2, 0.5, 0.8, 0.1][..n].to_vec();
    let mut qd = vec![0.0; n];
    let tau = vec![0.0; n];
    let e0 = {
        let (k, v) = c.energy(&q, &qd);
        k + v
    };
    let dt = 2.5e-4;
    let f = |q: &[f64], qd: &[f64]| c.forward_dynamics(q, qd, &tau).unwrap();
    let add = |x: &[f64], d: &[f64], s: f64| -> Vec<f64> {
        x.iter().zip(d).map(|(a, b)| a + s * b).collect()
    };
    let mut swing: f64 = 0.0;
    for _ in 0..(10.0 / dt) as usize {
        let k1v = f(&q, &qd);
        let k1q = qd.clone();
        let (q2, v2) = (add(&q, &k1q, dt / 2.0), add(&qd, k1v.as_slice(), dt / 2.0));
        let k2v = f(&q2, &v2);
        let (q3, v3) = (add(&q, &v2, dt / 2.0), add(&qd, k2v.as_slice(), dt / 2.0));
        let k3v = f(&q3, &v3);
        let (q4, v4) = (add(&q, &v3, dt), add(&qd, k3v.as_slice(), dt));
        let k4v = f(&q4, &v4);
        for i in 0..n {
            q[i] += dt / 6.0 * (k1q[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += dt / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
        swing = swing.max(qd.iter().fold(0.0, |m: f64, x| m.max(x.abs())));
    }
    let (k, v) = c.energy(&q, &qd);
    let drift = ((k + v) - e0).abs() / e0.abs().max(k.abs());
    assert!(swing > 1.0, "the arm swings ({swing} rad/s)");
    eprintln!("{name}: energy drift over 10 s: {drift:.2e} (joints up to {swing:.2} rad/s)");
    assert!(drift < 1e-9, "energy drift {drift:e}");
}

#[test]
fn what_the_model_cannot_take_is_refused_naming_the_element() {
    let cases = [
        (IIWA.replacen("type=\"revolute\"", "type=\"prismatic\"", 1), "urdf: joint 'iiwa_joint_1': type Prismatic is not supported"),
        (IIWA.replacen("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>", 1), "urdf: joint 'iiwa_joint_1': the axis is zero"),
        (IIWA.replacen("<mass value=\"5.76\"/>", "<mass value=\"-1\"/>", 1), "urdf: link 'iiwa_link_1': mass must be finite and not negative"),
        (IIWA.replacen("<link name=\"base\"/>", "<link name=\"base\"/><link name=\"stray\"/>", 1), "urdf: a chain has one root link; the file has 2"),
        (
            IIWA.replacen(
                "</robot>",
                "<joint name=\"extra\" type=\"revolute\"><parent link=\"iiwa_link_3\"/><child link=\"side\"/><axis xyz=\"1 0 0\"/><limit effort=\"1\" lower=\"-1\" upper=\"1\" velocity=\"1\"/></joint><link name=\"side\"/></robot>",
                1,
            ),
            "urdf: link 'iiwa_link_3': the arm branches into 2 moving joints",
        ),
        ("<robot name=\"x\"><link name=\"a\"/></robot>".to_string(), "urdf: no revolute joint"),
        ("not xml".to_string(), "urdf: "),
    ];
    for (text, want) in cases {
        let e = chain_from_urdf(&text, G, None).unwrap_err().to_string();
        assert!(e.starts_with(want), "{want}: {e}");
    }
    let e = chain_from_urdf(IIWA, G, Some("iiwa_link_3"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("tool_link: 'iiwa_link_3' is not a link of the last body"),
        "{e}"
    );
}

/// The model written back as a URDF reads as the same dynamics, with a
/// payload merged into its last body.
#[test]
fn the_exported_urdf_reads_back_as_the_same_arm() {
    use hafc_sim::world::arm::{chain_to_urdf, Payload};
    for name in ["iiwa14", "manutec_r3"] {
        let c = chain_from_urdf(hafc_sim::world::arm::shipped(name).unwrap(), G, None).unwrap();
        let loaded = c.with_payload(&Payload::point(7.0, Vector3::new(0.01, -0.02, 0.08)));
        for arm in [&c, &loaded] {
            let text = chain_to_urdf(arm, name).unwrap();
            let back = chain_from_urdf(&text, G, None).unwrap();
            let n = arm.dof();
            for k in 0..20 {
                let (q, qd) = (&config(k)[..n], &config(k + 500)[..n]);
                let scale = arm.mass_matrix(q).amax();
                assert!(
                    (arm.mass_matrix(q) - back.mass_matrix(q)).amax() < 1e-12 * scale,
                    "{name}"
                );
                let g = arm.gravity_torques(q);
                assert!(
                    (&g - back.gravity_torques(q)).amax() < 1e-12 * g.amax(),
                    "{name}"
                );
                let c1 = arm.coriolis(q, qd);
                assert!(
                    (&c1 - back.coriolis(q, qd)).amax() < 1e-12 * c1.amax(),
                    "{name}"
                );
                assert!((arm.tool_position(q) - back.tool_position(q)).norm() < 1e-12);
            }
        }
        // the payload weighs on the arm: 7 kg more held at the flange
        let q = [0.0, 0.6, 0.0, -0.8, 0.0, 0.5, 0.0];
        let q = &q[..c.dof()];
        assert!(
            loaded.gravity_torques(q).amax() > c.gravity_torques(q).amax() + 1.0,
            "{name}"
        );
    }
    let bad = Payload::point(-1.0, Vector3::zeros())
        .validate()
        .unwrap_err()
        .to_string();
    assert!(
        bad.starts_with("payload.mass: must be finite and not negative"),
        "{bad}"
    );
}

/// The shipped Manutec r3 with its drives: six single-joint testbeds in the
/// single joint's keys, each link inertia its drive sees from the model.
#[test]
fn the_manutec_r3_reads_with_its_drives() {
    use hafc_sim::world::arm::ArmSpec;
    let arm = ArmSpec::shipped("manutec_r3").unwrap();
    assert_eq!(arm.joints.len(), 6);
    let ratios: Vec<f64> = arm.joints.iter().map(|j| j.drive.n).collect();
    assert_eq!(ratios, [105.0, 210.0, 60.0, 99.0, 79.2, 99.0]);
    // the gear's motor-side spring c = 43 N m/rad of axis 1, at the joint
    assert_eq!(arm.joints[0].drive.k_j, 43.0 * 105.0 * 105.0);
    assert_eq!(arm.joints[3].friction.load.fs, 26.7);
    // each drive's link inertia is M_ii at the home pose
    let m = arm.chain.mass_matrix(&[0.0; 6]);
    for (i, j) in arm.joints.iter().enumerate() {
        assert_eq!(j.drive.j_l, m[(i, i)], "joint {i}");
        assert!(j.drive.j_l > 0.0);
    }
    // the shared sections are the testbed's own
    assert_eq!(
        arm.joints[2].controller.k_p,
        hafc_sim::Testbed::default().controller.k_p
    );
}

#[test]
fn an_arm_file_is_refused_naming_the_key_the_user_wrote() {
    use hafc_sim::world::arm::ArmSpec;
    let r3 = include_str!("../arms/manutec_r3.toml");
    let last = r3.rfind("[[arm.joints]]").unwrap();
    let cases = [
        (
            r3[..last].to_string(),
            "arm.joints: 5 joints for the 6 moving joints",
        ),
        (
            r3.replacen("k_j = 208800.0", "k_j = -1.0", 1),
            "arm.joints[2].drive.k_j: ",
        ),
        (
            r3.replacen(
                "u_max = 2.1285 }",
                "u_max = 2.1285, gravity_torque = 3.0 }",
                1,
            ),
            "arm.joints[3].drive.gravity_torque: the arm's gravity comes from its links",
        ),
        (
            r3.replacen(
                "tool_link = \"r3_flange\"",
                "tool_link = \"r3_flange\"\n[arm.payload]\nmass = -2.0",
                1,
            ),
            "arm.payload.mass: must be finite and not negative",
        ),
        (
            "[controller]\nk_p = 40.0\n".to_string(),
            "arm: the file has no [arm] section",
        ),
        (
            r3.replacen("urdf = \"manutec_r3\"", "urdf = \"nowhere.urdf\"", 1),
            "arm.urdf: 'nowhere.urdf' is neither a shipped arm (iiwa14, manutec_r3) nor a file that reads",
        ),
    ];
    for (text, want) in cases {
        let e = ArmSpec::from_toml(&text, None).unwrap_err().to_string();
        assert!(e.starts_with(want), "{want}: {e}");
    }
    let e = ArmSpec::from_toml(
        &r3.replacen("n = 60.0,", "n = 60.0, stiffness = 1.0,", 1),
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("arm.joints[2]") && e.contains("drive.stiffness"),
        "{e}"
    );
}
