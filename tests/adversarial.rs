//! The firmware's axis against adversarial sensors: a seeded stream of 10^6
//! samples per precision whose readings are, field by field, plausible,
//! huge, tiny, subnormal, negative zero, NaN, infinite, or a jump, on the
//! committed firmware configuration (the default testbed's Hybrid axis) in
//! `f32` and `f64`, with both estimator forms and a torque limit that the
//! drive derates now and then (sometimes to garbage).
//!
//! Every sample must return without a panic, with
//! - the torque finite and within the limit in effect,
//! - every estimate and every term of the compensator finite (the decoded
//!   accelerometer readings and a supplied load angle are the inputs passed
//!   through, and are not),
//! - a rejected sample leaving the compensator's state exactly as it was
//!   but for its count of skipped samples, with zero torque.

use hafc_core::estimator::Gain;
use hafc_core::{Axis, AxisState, Real, Sensors};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use hafc::firmware;

const SAMPLES: u32 = 1_000_000;

/// A reading: mostly `plausible`, otherwise one of the values firmware
/// meets when a sensor, a cable or a conversion fails.
fn reading<T: Real>(rng: &mut StdRng, plausible: f64, scale: f64) -> T {
    let weird = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -0.0,
        f64::MAX,
        -f64::MAX,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        f64::MIN_POSITIVE / 1024.0, // subnormal in f64
        1e-40,                      // subnormal in f32
        -1e-42,
        1e30,
        -1e30,
        3.4e38, // near f32::MAX
        1e39,   // infinite in f32
    ];
    match rng.random_range(0..100) {
        0..=79 => T::of(plausible + scale * rng.random_range(-1.0..1.0)),
        80..=89 => T::of(weird[rng.random_range(0..weird.len())]),
        // a jump: an encoder wrap, a glitch, a restart
        90..=94 => T::of(plausible + rng.random_range(-1e6..1e6)),
        // any finite double, by its bits
        _ => {
            let x = f64::from_bits(rng.random::<u64>());
            T::of(if x.is_finite() { x } else { 1e300 })
        }
    }
}

fn finite_output<T: Real>(o: &hafc_core::AxisOutput<T>) -> Result<(), String> {
    let c = &o.compensator;
    let e = &o.estimate;
    let terms = [
        ("u", c.u),
        ("u_ff", c.u_ff),
        ("u_fb", c.u_fb),
        ("f_hat", c.f_hat),
        ("f_hat_l", c.f_hat_l),
        ("r_hat_l", c.r_hat_l),
        ("e_l_hat", c.e_l_hat),
        ("k_hat[0]", c.k_hat[0]),
        ("k_hat[1]", c.k_hat[1]),
        ("k_hat[2]", c.k_hat[2]),
        ("z_hat[0]", c.z_hat[0]),
        ("z_hat[1]", c.z_hat[1]),
        ("z_hat[2]", c.z_hat[2]),
        ("p", c.p),
        ("e", c.e),
        ("e_dot", c.e_dot),
        ("omega_m", c.omega_m),
        ("th_md", c.motor_reference.theta),
        ("th_md'", c.motor_reference.velocity),
        ("th_md''", c.motor_reference.acceleration),
        ("estimate.theta_l", e.theta_l),
        ("estimate.omega_l", e.omega_l),
        ("estimate.gyro_bias", e.gyro_bias),
        ("estimate.offset", e.offset),
        ("estimate.var_theta_l", e.var_theta_l),
        ("estimate.var_omega_l", e.var_omega_l),
        ("estimate.var_offset", e.var_offset),
    ];
    match terms.iter().find(|(_, x)| !x.finite()) {
        Some((name, x)) => Err(format!("{name} = {x:?}")),
        None => Ok(()),
    }
}

/// The compensator's state with its count of skipped samples cleared.
fn without_skips<T: Real>(st: &AxisState<T>) -> hafc_core::CompensatorState<T> {
    let mut c = st.compensator;
    c.skipped = 0;
    c
}

fn adversarial<T: firmware::Configured>(gain: Gain, seed: u64) {
    let mut config = firmware::config::<T>();
    config.estimator.gain = gain;
    let axis: Axis<T> = config
        .try_build()
        .expect("the firmware configuration builds");
    let u_max = axis.compensator().controller().u_max();
    let n = 80.0;
    let mut st = axis.state(T::zero());
    let mut rng = StdRng::seed_from_u64(seed);
    let (mut rejected, mut saturated, mut limit) = (0u32, 0u32, u_max);
    for k in 0..SAMPLES {
        // the drive derates now and then, sometimes with garbage
        if rng.random_range(0..1000) == 0 {
            let asked: T = reading(&mut rng, 0.5 * u_max.to_f64(), u_max.to_f64());
            let got = axis.set_torque_limit(&mut st, asked);
            assert!(
                got.finite() && got >= T::zero() && got <= u_max,
                "limit {got:?}"
            );
            limit = got;
        }
        let r = axis.reference(st.sample);
        let th = r.theta.to_f64();
        let w = r.velocity.to_f64();
        let sensors = Sensors {
            theta_m: reading(&mut rng, n * th, 1e-3),
            gyro: reading(&mut rng, w, 1e-2),
            accel_plus: [reading(&mut rng, 0.0, 1.0), reading(&mut rng, 9.81, 1.0)],
            accel_minus: [reading(&mut rng, 0.0, 1.0), reading(&mut rng, 9.81, 1.0)],
            theta_l: if rng.random_range(0..10) == 0 {
                Some(reading(&mut rng, th, 1e-4))
            } else {
                None
            },
        };
        let before = without_skips(&st);
        let out = axis.step(&mut st, &sensors);
        let u = out.compensator.u;
        assert!(
            u.finite() && u.abs() <= limit,
            "sample {k}: u = {u:?}, limit {limit:?}"
        );
        if let Err(what) = finite_output(&out) {
            panic!("sample {k}: {what}, sensors {sensors:?}");
        }
        // the load angle handed to the compensator is the supplied one when
        // there is one (passed through), else the estimate
        assert!(sensors.theta_l.is_some() || out.theta_l_hat.finite());
        if out.compensator.flags.rejected {
            rejected += 1;
            assert_eq!(u, T::zero(), "sample {k}: a rejected sample's torque");
            let mut after = without_skips(&st);
            // the supervisor's end of an execution still happens on schedule
            if out.end.is_some() {
                after.supervisor = before.supervisor;
            }
            assert_eq!(
                after, before,
                "sample {k}: a rejected sample changed the state"
            );
        }
        saturated += u32::from(out.compensator.flags.saturated);
    }
    eprintln!(
        "{} {gain:?}: {SAMPLES} samples, {rejected} rejected, {saturated} saturated",
        core::any::type_name::<T>()
    );
    // the stream exercised both paths (rejections come from a non-finite
    // encoder reading, about 4 % of samples, or an overflowing result)
    assert!(rejected > SAMPLES / 50, "only {rejected} rejected samples");
    assert!(rejected < SAMPLES / 2, "{rejected} rejected samples");
    assert!(saturated > 0);
}

#[test]
fn adversarial_sensors_f32_full_estimator() {
    adversarial::<f32>(Gain::Full, 1);
}

#[test]
fn adversarial_sensors_f32_steady_state_estimator() {
    adversarial::<f32>(Gain::SteadyState, 2);
}

#[test]
fn adversarial_sensors_f64_full_estimator() {
    adversarial::<f64>(Gain::Full, 3);
}

#[test]
fn adversarial_sensors_f64_steady_state_estimator() {
    adversarial::<f64>(Gain::SteadyState, 4);
}
