//! The load-side estimator on synthetic signals: a known snap-limited load
//! motion (the repeated task), a known friction deflection `c sgn(th_ld')`
//! through the compliant joint, and sensors at datasheet-like levels:
//!
//! - gyroscope: 0.05 deg/s/sqrt(Hz) (8.7e-4 rad/s/sqrt(Hz)), bias 0.5 deg/s,
//!   bias random walk 1e-4 rad/s/sqrt(s);
//! - accelerometers: 25 ug/sqrt(Hz) each (low-noise MEMS), at +-0.2 m: decoded
//!   angular acceleration noise 25e-6 * 9.81 * sqrt(2) / 0.4 = 8.7e-4
//!   rad/s^2/sqrt(Hz), gravity angle noise 25e-6 * 9.81 / sqrt(2) * sqrt(500) /
//!   9.81 = 4.0e-4 rad per sample at 1 kHz;
//! - motor encoder 20,000 counts/rev, N = 80; joint k_j = 6000 N m/rad,
//!   Jl = 1.27 kg m^2; offset c = 2.5e-4 rad (1.5 N m of load friction).
//!
//! The truth follows the estimator's friction model (the deflection is `c s`
//! with the same `s` the estimator is given; where `s = 0` the estimator
//! treats the deflection as unknown and skips the encoder); a friction that
//! does not follow the assumed direction model biases the offset (see the
//! estimator's documentation).

use hafc_core::estimator::{
    Estimator, EstimatorConfig, EstimatorInput, EstimatorOutput, EstimatorState, Gain,
};
use hafc_core::joint::{Joint, JointConfig};
use hafc_core::nalgebra::{Matrix4, Vector4};
use hafc_core::trajectory::{Limits, Task};
use hafc_core::{Error, Real};
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

const DT: f64 = 1e-3;
const N: f64 = 80.0;
const KJ: f64 = 6000.0;
const JL: f64 = 1.27;
const C: f64 = 2.5e-4;
const GYRO: f64 = 8.7e-4;
const BIAS0: f64 = 8.7e-3;
const BIAS_WALK: f64 = 1e-4;
const ACCEL: f64 = 8.7e-4;
const GRAV: f64 = 4.0e-4;
const RES: f64 = 2.0 * std::f64::consts::PI / 20_000.0;

/// The joint the estimator models (the compensator's in an axis).
fn joint<T: Real>() -> Joint<T> {
    JointConfig {
        n: T::of(N),
        k_j: T::of(KJ),
        d_j: T::zero(),
        j_m: T::of(1e-4),
        j_l: T::of(JL),
    }
    .try_build()
    .unwrap()
}

fn config<T: Real>(gravity: bool, gain: Gain) -> EstimatorConfig<T> {
    EstimatorConfig {
        gyro_noise: T::of(GYRO),
        gyro_bias_walk: T::of(BIAS_WALK),
        accel_noise: T::of(ACCEL),
        encoder_resolution: T::of(RES),
        offset_walk: T::of(1e-6),
        gravity_angle_noise: T::of(if gravity { GRAV } else { 0.0 }),
        initial_std: [T::of(1e-3), T::of(1e-2), T::of(1e-2), T::of(1e-3)],
        gain,
    }
}

/// How the truth's friction deflection follows the motion (and what the
/// estimator is told as `s`).
#[derive(Clone, Copy, PartialEq, Debug)]
enum Friction {
    /// `s = 1` throughout: a constant offset.
    Constant,
    /// `s = sgn(th_ld')`: Coulomb friction, relaxed at rest.
    Coulomb,
    /// `s` = direction of the last motion, held through the dwells
    /// (stiction keeps the joint deflected at rest).
    Held,
}

struct Truth {
    theta: f64,
    omega: f64,
    bias: f64,
    offset: f64,
}

/// Runs `periods` executions of the task; calls `visit` after every sample.
fn run<T: Real>(
    est: &Estimator<T>,
    seed: u64,
    periods: usize,
    gravity: bool,
    friction: Friction,
    corrupt: impl FnMut(usize, &mut EstimatorInput<T>),
    visit: impl FnMut(usize, &Truth, &EstimatorOutput<T>, &EstimatorState<T>),
) {
    run_switching(
        est,
        (est, usize::MAX),
        seed,
        periods,
        gravity,
        friction,
        corrupt,
        visit,
    )
}

/// As [`run`], continuing with the state of `est` in `then.0` from sample
/// `then.1` on.
#[allow(clippy::too_many_arguments)]
fn run_switching<T: Real>(
    est: &Estimator<T>,
    then: (&Estimator<T>, usize),
    seed: u64,
    periods: usize,
    gravity: bool,
    friction: Friction,
    mut corrupt: impl FnMut(usize, &mut EstimatorInput<T>),
    mut visit: impl FnMut(usize, &Truth, &EstimatorOutput<T>, &EstimatorState<T>),
) {
    let lim = Limits {
        velocity: 1.0,
        acceleration: 10.0,
        jerk: 200.0,
        snap: 1e4,
    };
    let task = Task::try_new(0.0, 0.5, &lim, 0.25).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let fs2 = (0.5 / DT).sqrt();
    let n_gyro = Normal::new(0.0, GYRO * fs2).unwrap();
    let n_acc = Normal::new(0.0, ACCEL * fs2).unwrap();
    let n_grav = Normal::new(0.0, GRAV).unwrap();
    let n_walk = Normal::new(0.0, BIAS_WALK * DT.sqrt()).unwrap();
    let mut bias = BIAS0;
    let samples = (task.period() / DT).round() as usize * periods;
    let mut st = est.state(T::zero());
    let mut held = 1.0;
    for k in 0..samples {
        let r = task.sample((k + 1) as f64 * DT);
        bias += n_walk.sample(&mut rng);
        let sgn = if r.velocity > 0.0 {
            1.0
        } else if r.velocity < 0.0 {
            -1.0
        } else {
            0.0
        };
        if sgn != 0.0 {
            held = sgn;
        }
        let s = match friction {
            Friction::Constant => 1.0,
            Friction::Coulomb => sgn,
            Friction::Held => held,
        };
        let deflection = (JL * r.acceleration) / KJ + s * C;
        let theta_m = ((N * (r.theta + deflection)) / RES).round() * RES;
        let mut input = EstimatorInput {
            theta_m: T::of(theta_m),
            gyro: T::of(r.velocity + bias + n_gyro.sample(&mut rng)),
            angular_acceleration: T::of(r.acceleration + n_acc.sample(&mut rng)),
            friction_direction: T::of(s),
            gravity_angle: gravity.then(|| T::of(r.theta + n_grav.sample(&mut rng))),
        };
        corrupt(k, &mut input);
        let out = if k < then.1 {
            est.step(&mut st, &input)
        } else {
            then.0.step(&mut st, &input)
        };
        let truth = Truth {
            theta: r.theta,
            omega: r.velocity,
            bias,
            offset: if s != 0.0 { C } else { f64::NAN },
        };
        visit(k, &truth, &out, &st);
    }
}

fn state_error<T: Real>(t: &Truth, st: &EstimatorState<T>) -> Vector4<f64> {
    Vector4::new(
        st.x[0].to_f64() - t.theta,
        st.x[1].to_f64() - t.omega,
        st.x[2].to_f64() - t.bias,
        st.x[3].to_f64() - C,
    )
}

/// Accuracy with the gravity reference: the offset and angle are recovered.
fn gravity_reference<T: Real>(tol_c: f64) {
    let est = config::<T>(true, Gain::Full)
        .try_build(T::of(DT), &joint())
        .unwrap();
    let mut last = EstimatorOutput::default();
    let mut sq = (0.0, 0usize);
    let mut bias_sq = 0.0f64;
    run(
        &est,
        7,
        8,
        true,
        Friction::Coulomb,
        |_, _| {},
        |k, t, o, _| {
            if k > 4000 {
                sq.0 += (o.theta_l.to_f64() - t.theta).powi(2);
                sq.1 += 1;
                bias_sq += (o.gyro_bias.to_f64() - t.bias).powi(2);
            }
            last = *o;
        },
    );
    let rms = (sq.0 / sq.1 as f64).sqrt();
    let bias_err = (bias_sq / sq.1 as f64).sqrt();
    let c_err = (last.offset.to_f64() - C).abs();
    println!(
        "gravity reference: offset {:.4e} (true {C:.1e}, error {c_err:.2e}, 1-sigma {:.2e}); \
         angle RMS error {rms:.2e} rad; bias RMS error {bias_err:.2e} rad/s (bias {BIAS0:.1e})",
        last.offset.to_f64(),
        last.var_offset.to_f64().sqrt()
    );
    assert!(c_err < tol_c, "offset error {c_err}");
    assert!(rms < 0.2 * C, "angle RMS {rms}");
    assert!(bias_err < 0.1 * BIAS0, "bias error {bias_err}");
}

#[test]
fn gravity_reference_f64() {
    gravity_reference::<f64>(2e-5);
}
#[test]
fn gravity_reference_f32() {
    gravity_reference::<f32>(3e-5);
}

/// Without gravity, the Coulomb structure makes the offset visible at the
/// reversals; with a constant direction it is not observable at all.
#[test]
fn observability_without_gravity() {
    let est = config::<f64>(false, Gain::Full)
        .try_build(DT, &joint())
        .unwrap();
    // Coulomb structure: the offset shows at the reversals. Stiction: the
    // deflection stays through the dwells and reverses at the start of the
    // next move; the jump of 2c there is what reveals it.
    for (friction, name) in [
        (Friction::Coulomb, "Coulomb structure"),
        (Friction::Held, "held direction (stiction)"),
    ] {
        let mut last = EstimatorOutput::default();
        run(
            &est,
            3,
            8,
            false,
            friction,
            |_, _| {},
            |_, _, o, _| last = *o,
        );
        let c_err = (last.offset - C).abs();
        println!(
            "{name}, no gravity: offset {:.4e} (error {c_err:.2e}, 1-sigma {:.2e})",
            last.offset,
            last.var_offset.sqrt()
        );
        assert!(c_err < 0.3 * C && c_err < 4.0 * last.var_offset.sqrt());
    }
    // constant direction: th_l and c trade freely; the offset's variance
    // cannot shrink much below its prior (1e-3 rad)
    let mut last = EstimatorOutput::default();
    run(
        &est,
        3,
        4,
        false,
        Friction::Constant,
        |_, _| {},
        |_, _, o, _| last = *o,
    );
    println!(
        "constant direction, no gravity: offset 1-sigma {:.2e} rad (prior 1e-3)",
        last.var_offset.sqrt()
    );
    assert!(last.var_offset.sqrt() > 0.5e-3);
}

/// Consistency: Monte-Carlo NEES over 20 runs against the 95 % chi-square
/// interval of 4 * 20 degrees of freedom, [57.15, 106.63] / 20. The truth's
/// offset is constant, so the filter's offset walk is set to zero here.
/// (With the encoder used at rest, as in the `Held` model, the quantisation
/// error is constant through a dwell rather than white, and the filter is
/// overconfident there: that case is checked for accuracy, not for NEES.)
#[test]
fn nees_within_chi_square_bounds() {
    for (gravity, friction) in [(true, Friction::Coulomb), (false, Friction::Coulomb)] {
        let mut cfg = config::<f64>(gravity, Gain::Full);
        cfg.offset_walk = 0.0;
        let est = cfg.try_build(DT, &joint()).unwrap();
        let runs = 20;
        let mut nees: Vec<f64> = Vec::new();
        for seed in 0..runs {
            let mut k_idx = 0;
            run(
                &est,
                100 + seed,
                4,
                gravity,
                friction,
                |_, _| {},
                |k, t, _, st| {
                    if k % 50 == 0 && k > 1000 && !t.offset.is_nan() {
                        let e = state_error(t, st);
                        let p: Matrix4<f64> = st.p;
                        let v = e.dot(&(p.try_inverse().unwrap() * e));
                        if seed == 0 {
                            nees.push(v);
                        } else {
                            nees[k_idx] += v;
                        }
                        k_idx += 1;
                    }
                },
            );
        }
        let (lo, hi) = (57.15 / runs as f64, 106.63 / runs as f64);
        let avg: Vec<f64> = nees.iter().map(|v| v / runs as f64).collect();
        let inside = avg.iter().filter(|&&v| v >= lo && v <= hi).count() as f64 / avg.len() as f64;
        let mean = avg.iter().sum::<f64>() / avg.len() as f64;
        println!(
            "NEES (gravity {gravity}, {friction:?}): mean {mean:.2} (4 expected), {:.0} % of {} epochs in [{lo:.2}, {hi:.2}]",
            100.0 * inside,
            avg.len()
        );
        assert!(inside >= 0.85, "only {inside} inside");
    }
}

/// Non-finite samples are skipped without corrupting the state.
fn nonfinite_skipped<T: Real>() {
    let est = config::<T>(true, Gain::Full)
        .try_build(T::of(DT), &joint())
        .unwrap();
    let mut clean = Vec::new();
    let mut sq = (0.0, 0usize);
    run(
        &est,
        11,
        2,
        true,
        Friction::Coulomb,
        |_, _| {},
        |k, t, o, _| {
            clean.push(o.theta_l.to_f64());
            if k > 1000 {
                sq.0 += (o.theta_l.to_f64() - t.theta).powi(2);
                sq.1 += 1;
            }
        },
    );
    let clean_rms = (sq.0 / sq.1 as f64).sqrt();
    let mut flagged = 0;
    let mut worst = 0.0f64;
    run(
        &est,
        11,
        2,
        true,
        Friction::Coulomb,
        |k, i| match k % 97 {
            0 => i.gyro = T::of(f64::NAN),
            1 => i.theta_m = T::of(f64::INFINITY),
            2 => i.angular_acceleration = T::of(f64::NAN),
            3 => i.gravity_angle = Some(T::of(f64::NEG_INFINITY)),
            _ => {}
        },
        |k, _, o, st| {
            assert!(st.x.iter().all(|x| x.finite()) && st.p.iter().all(|x| x.finite()));
            if o.skipped.iter().any(|&s| s) {
                flagged += 1;
            }
            // after the start-up transient, where a skipped first sample
            // legitimately changes the estimate most
            if k > 1000 {
                worst = worst.max((o.theta_l.to_f64() - clean[k]).abs());
            }
        },
    );
    println!(
        "non-finite samples: {flagged} flagged, worst deviation from the clean run {worst:.2e} rad"
    );
    assert!(flagged >= 4 * (clean.len() / 97));
    // within a few times the clean run's own angle error
    assert!(worst < 2.5 * clean_rms, "deviation {worst}");
}
#[test]
fn nonfinite_f32() {
    nonfinite_skipped::<f32>();
}
#[test]
fn nonfinite_f64() {
    nonfinite_skipped::<f64>();
}

/// Once the full filter has converged (3 executions), the steady-state
/// gains keep tracking within a factor of two (they cannot follow the
/// covariance through the changes of `s`). (Started cold, they learn the offset
/// only as fast as its small steady-state covariance allows.)
#[test]
fn steady_state_close_to_full() {
    let full = config::<f64>(true, Gain::Full)
        .try_build(DT, &joint())
        .unwrap();
    let steady = config::<f64>(true, Gain::SteadyState)
        .try_build(DT, &joint())
        .unwrap();
    let switch = 3 * 1840; // samples in three executions (1.84 s each)
    let mut rms = [0.0; 2];
    for (i, then) in [&full, &steady].into_iter().enumerate() {
        let mut sq = (0.0, 0usize);
        run_switching(
            &full,
            (then, switch),
            5,
            6,
            true,
            Friction::Coulomb,
            |_, _| {},
            |k, t, o, _| {
                if k > switch {
                    sq.0 += (o.theta_l - t.theta).powi(2);
                    sq.1 += 1;
                }
            },
        );
        rms[i] = (sq.0 / sq.1 as f64).sqrt();
    }
    println!(
        "angle RMS error after convergence: full {:.3e}, steady-state {:.3e} rad",
        rms[0], rms[1]
    );
    assert!(rms[1] < 2.0 * rms[0]);
}

#[test]
fn rejects_bad_config() {
    let ok = config::<f64>(true, Gain::Full);
    assert!(ok.try_build(DT, &joint()).is_ok());
    let mut c = ok;
    c.gyro_noise = 0.0;
    assert_eq!(
        c.try_build(DT, &joint()).err(),
        Some(Error::NonPositive("estimator.gyro_noise"))
    );
    let mut c = ok;
    c.initial_std[2] = f64::NAN;
    assert_eq!(
        c.try_build(DT, &joint()).err(),
        Some(Error::NonFinite("estimator.initial_std[2]"))
    );
    let mut c = ok;
    c.offset_walk = -1.0;
    assert_eq!(
        c.try_build(DT, &joint()).err(),
        Some(Error::Negative("estimator.offset_walk"))
    );
}
