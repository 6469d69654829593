//! The testbed's plant against an independent transcription of its
//! equations: the friction elements' (4)-(6) with the direction asymmetry
//! and the state-dependent levels, and the two-mass dynamics (1)-(2), written
//! here from the plant's module documentation without hafc-core's `lugre`
//! (which the plant and the compensator both use, so that their agreement in
//! the closed-loop tests would otherwise rest on shared code).

use hafc_sim::world::plant::{FrictionElement, PlantParams, PlantState};
use hafc_sim::Testbed;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// `g(v)` of (5) at the levels scaled by `asym` for `v < 0`, modulated as
/// the plant's documentation says: `k_th k_pos (g0 + mu |tau_c|)`.
fn g(e: &FrictionElement, v: f64, asym: f64, tau_c: f64, theta_m: f64, temp: f64) -> f64 {
    let g0 = e.fc + (e.fs - e.fc) * (-(v / e.vs).powi(2)).exp();
    let k_pos = 1.0 + e.ripple * (e.ripple_harmonic * theta_m + e.ripple_phase).sin();
    let k_th = (-e.thermal_sensitivity * temp).exp();
    let s = if v < 0.0 { asym } else { 1.0 };
    s * k_th * k_pos * (g0 + e.load_coefficient * tau_c.abs())
}

/// The friction (6) and the rate (4): `z' = v - sigma0 |v| z / g`,
/// `f = sigma0 z + sigma1 z' + k_th sigma2 v` (`k_th sigma2 v` alone for an
/// element without bristles, `Fs = 0`).
fn friction(
    e: &FrictionElement,
    v: f64,
    z: f64,
    asym: f64,
    tau_c: f64,
    theta_m: f64,
    temp: f64,
) -> (f64, f64) {
    let viscous = (-e.thermal_sensitivity * temp).exp() * e.sigma2 * v;
    if e.fs == 0.0 {
        return (viscous, 0.0);
    }
    let zd = v - e.sigma0 * v.abs() * z / g(e, v, asym, tau_c, theta_m, temp);
    (e.sigma0 * z + e.sigma1 * zd + viscous, zd)
}

/// A speed log-uniform over `1e-4..1e2` times `scale`, either sign.
fn speed(rng: &mut StdRng, scale: f64) -> f64 {
    let v = scale * 10f64.powf(rng.random_range(-4.0..2.0));
    if rng.random::<bool>() {
        -v
    } else {
        v
    }
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-12 * (scale + b.abs())
}

/// The plants the checks run: the default, and one with every option of
/// the friction model on (asymmetric levels, a load coefficient, ripple, a
/// thermal sensitivity, a direction offset, a transmission error and a
/// gravity torque).
fn plants() -> Vec<(String, PlantParams)> {
    let modulated = Testbed::from_toml(
        "[friction]\nasymmetry = 0.7\noffset = 0.03\n\
         [friction.gear]\nload_coefficient = 0.05\nripple = 0.2\nripple_phase = 0.3\nthermal_sensitivity = 0.01\n\
         [friction.load]\nload_coefficient = 0.02\nthermal_sensitivity = 0.02\n\
         [friction.motor]\nripple = 0.1\nripple_harmonic = 1.0\n\
         [drive]\ngravity_torque = 3.0\ngravity_offset = 0.4\n\
         [transmission_error]\namplitude = 1e-4\n",
    )
    .unwrap();
    vec![
        ("default".into(), Testbed::default().plant()),
        ("every option".into(), modulated.plant()),
    ]
}

/// Each element's `g`, force, static map and exact step of (4) equal the
/// transcription at speeds from well below to far above `vs`, both
/// directions, bristle states across their bound.
#[test]
fn the_elements_are_the_methods_friction() {
    let mut rng = StdRng::seed_from_u64(11);
    for (name, p) in plants() {
        for el in [p.motor, p.gear, p.load] {
            // these are at the element's constant levels: no ripple (and
            // no carried torque, the drive cold)
            let e = FrictionElement { ripple: 0.0, ..el };
            for _ in 0..2000 {
                let v = speed(&mut rng, e.vs);
                let a = p.asymmetry;
                let bound = e.fs.max(a * e.fs) / e.sigma0;
                let z = rng.random_range(-1.0..1.0) * bound;
                let (f, _) = friction(&e, v, z, a, 0.0, 0.0, 0.0);
                assert!(
                    close(el.g(v, a), g(&e, v, a, 0.0, 0.0, 0.0), e.fs),
                    "{name}: g({v})"
                );
                assert!(close(el.force(v, z, a), f, e.fs), "{name}: f({v}, {z})");
                let steady = g(&e, v, a, 0.0, 0.0, 0.0) * v.signum() + e.sigma2 * v;
                assert!(close(el.steady(v, a), steady, e.fs), "{name}: (31) at {v}");
                // (4) with v held: z_ss + (z - z_ss) exp(-a h)
                let h = 10f64.powf(rng.random_range(-7.0..-2.0));
                let gv = g(&e, v, a, 0.0, 0.0, 0.0);
                let z_ss = v.signum() * gv / e.sigma0;
                let exact = z_ss + (z - z_ss) * (-e.sigma0 * v.abs() / gv * h).exp();
                assert!(
                    (el.advance_z(z, v, h, a) - exact).abs() <= 1e-12 * bound,
                    "{name}: step of (4) at {v}, {h}"
                );
            }
        }
    }
}

/// The plant's accelerations, joint torque and frictions at a state are
/// those of (1)-(2) with the transcribed elements, at random states of
/// both plants (the carried torques, ripple and temperature in play on
/// the second).
#[test]
fn the_plant_is_the_two_mass_model() {
    let mut rng = StdRng::seed_from_u64(12);
    for (name, p) in plants() {
        for _ in 0..2000 {
            let s = PlantState {
                theta_m: rng.random_range(-100.0..100.0),
                omega_m: speed(&mut rng, p.n * 0.5),
                theta_l: rng.random_range(-1.5..1.5),
                omega_l: speed(&mut rng, 0.5),
                z: std::array::from_fn(|_| 0.0),
                temperature: rng.random_range(0.0..30.0),
            };
            let mut s = s;
            s.theta_l = s.theta_m / p.n + rng.random_range(-1e-3..1e-3);
            for (i, e) in [p.motor, p.gear, p.load].iter().enumerate() {
                s.z[i] = rng.random_range(-1.0..1.0) * e.fs / e.sigma0;
            }
            let u = rng.random_range(-p.u_max..p.u_max);
            let got = p.forces(&s, u);
            // (1)-(2)
            let arg = p.te_harmonic * s.theta_m + p.te_phase;
            let (te, dte) = (
                p.te_amplitude * arg.sin(),
                p.te_amplitude * p.te_harmonic * arg.cos(),
            );
            let ratio = 1.0 / p.n + dte;
            let tau_j = p.k_j * (s.theta_m / p.n + te - s.theta_l)
                + p.d_j * (ratio * s.omega_m - s.omega_l);
            let carried = [tau_j / p.n, tau_j / p.n, tau_j];
            let speeds = [s.omega_m, s.omega_m, s.omega_l];
            let f: Vec<f64> = [p.motor, p.gear, p.load]
                .iter()
                .enumerate()
                .map(|(i, e)| {
                    let th = s.theta_m;
                    friction(
                        e,
                        speeds[i],
                        s.z[i],
                        p.asymmetry,
                        carried[i],
                        th,
                        s.temperature,
                    )
                    .0
                })
                .collect();
            let gravity = p.gravity_torque * (s.theta_l + p.gravity_offset).cos();
            let alpha_m = (u - f[0] - f[1] - p.offset_torque - ratio * tau_j) / p.j_m;
            let alpha_l = (tau_j - f[2] - p.load_torque - gravity) / p.j_l;
            // the rounding of the deflection's terms, carried by k_j and d_j
            let scale = p.u_max
                + p.k_j * (s.theta_m.abs() / p.n + s.theta_l.abs())
                + p.d_j * (s.omega_m.abs() / p.n + s.omega_l.abs());
            assert!(close(got.tau_j, tau_j, scale), "{name}: tau_j at {s:?}");
            for (i, (&g, &want)) in got.friction.iter().zip(&f).enumerate() {
                assert!(
                    close(g, want, scale),
                    "{name}: friction {i} at {s:?}: {g} against {want}"
                );
            }
            assert!(
                close(got.alpha_m * p.j_m, alpha_m * p.j_m, scale),
                "{name}: alpha_m at {s:?}"
            );
            assert!(
                close(got.alpha_l * p.j_l, alpha_l * p.j_l, scale),
                "{name}: alpha_l at {s:?}"
            );
        }
    }
}
