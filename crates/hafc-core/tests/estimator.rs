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
    Estimator, EstimatorConfig, EstimatorInput, EstimatorOutput, EstimatorState, Gain, OffsetStart,
    BIAS_HOLD,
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
/// Gravity, m/s^2.
const G: f64 = 9.81;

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
        accel_offset_std: [T::zero(); 3],
        accel_offset_walk: [T::zero(); 3],
        offsets_start: OffsetStart::Always,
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
            gravity: gravity.then(|| {
                let th = r.theta + n_grav.sample(&mut rng);
                [T::of(G * th.sin()), T::of(G * th.cos())]
            }),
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
    for gravity in [true, false] {
        let mut cfg = config::<f64>(gravity, Gain::Full);
        cfg.offset_walk = 0.0;
        let est = cfg.try_build(DT, &joint()).unwrap();
        let label = format!("gravity {gravity}, {:?}", Friction::Coulomb);
        nees_check(&est, gravity, |_| [0.0; 3], &label);
    }
}

/// Monte-Carlo NEES over 20 runs of the estimate `x~ + V o^` against `P~ +
/// V P_o V^T` (the first stage's own where no offsets are estimated: `V` is
/// zero), with the offsets `offsets(seed)` in the readings; asserts that 85
/// % of the epochs are inside the 95 % chi-square interval of 4 * 20
/// degrees of freedom.
fn nees_check(est: &Estimator<f64>, gravity: bool, offsets: impl Fn(u64) -> [f64; 3], label: &str) {
    let runs = 20;
    let mut nees: Vec<f64> = Vec::new();
    for seed in 0..runs {
        let mut k_idx = 0;
        run(
            est,
            100 + seed,
            4,
            gravity,
            Friction::Coulomb,
            offset_by(offsets(seed), 0),
            |k, t, _, st| {
                if k % 50 == 0 && k > 1000 && !t.offset.is_nan() {
                    let o = &st.offsets;
                    let x = st.x + o.sensitivity * o.estimate;
                    let p: Matrix4<f64> = st.p + o.sensitivity * o.p * o.sensitivity.transpose();
                    let e = Vector4::new(x[0] - t.theta, x[1] - t.omega, x[2] - t.bias, x[3] - C);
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
        "NEES ({label}): mean {mean:.2} (4 expected), {:.0} % of {} epochs in [{lo:.2}, {hi:.2}]",
        100.0 * inside,
        avg.len()
    );
    assert!(inside >= 0.85, "{label}: only {inside} inside");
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
            3 => i.gravity = Some([T::of(f64::NEG_INFINITY), T::one()]),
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

/// The accelerometer pair's offsets `[b_a, h_x, h_y]` added to a run's
/// readings from sample `onset` on (`b_a` to the decoded acceleration, `h`
/// to the half-sum).
fn offset_by(o: [f64; 3], onset: usize) -> impl FnMut(usize, &mut EstimatorInput<f64>) {
    move |k, i| {
        if k >= onset {
            i.angular_acceleration += o[0];
            if let Some([x, y]) = i.gravity.as_mut() {
                *x += o[1];
                *y += o[2];
            }
        }
    }
}

fn with_offsets(gravity: bool, gain: Gain, std: [f64; 3], walk: f64) -> Estimator<f64> {
    EstimatorConfig {
        accel_offset_std: std,
        accel_offset_walk: [walk; 3],
        ..config::<f64>(gravity, gain)
    }
    .try_build(DT, &joint())
    .unwrap()
}

/// One accelerometer's tangential axis off by 0.2 m/s^2 at `+r = 0.2 m`
/// (`b_a = 0.5` rad/s^2, `h_y = 0.1` m/s^2), or a radial one (`h_x`), from
/// 6 s into a run of 40 executions (about 90 s): without the second stage
/// the tangential offset's error grows (a hundredfold with gravity: the
/// prediction integrates `b_a` through the dwells, where the encoder says
/// nothing; threefold or more without), while the radial one, an error of
/// the gravity angle alone, is held out by the bias test, which leaves the
/// filter as good as one without the reference (with the full covariance,
/// as good as fault-free; the steady-state gains, computed with the
/// reference, are eight times worse without it);
/// with the stage, the error 50 s after
/// the step is within 1.5 times the fault-free one and the offsets are
/// found, with both kinds of gain. Without gravity only `b_a` matters.
/// `h_x` is the slow one: near `th_l = 0` it is an angle offset, told from
/// one only as the load angle turns it.
#[test]
fn the_second_stage_removes_accelerometer_offsets() {
    const ONSET: usize = 6000;
    let rms_after = |est: &Estimator<f64>, gravity: bool, o: [f64; 3]| {
        let (mut sq, mut n, mut last, mut gated) = (0.0, 0usize, EstimatorOutput::default(), 0);
        run(
            est,
            5,
            40,
            gravity,
            Friction::Coulomb,
            offset_by(o, ONSET),
            |k, t, out, _| {
                if k > ONSET + 50_000 {
                    sq += (out.theta_l - t.theta).powi(2);
                    n += 1;
                    gated += usize::from(out.gated[3]);
                }
                last = *out;
            },
        );
        ((sq / n as f64).sqrt(), last.accel_offset, gated)
    };
    let std = [0.5, 0.1, 0.1];
    for (gravity, o) in [
        (true, [0.5, 0.0, 0.1]),
        (true, [0.0, 0.1, 0.0]),
        (false, [0.5, 0.0, 0.1]),
    ] {
        for gain in [Gain::Full, Gain::SteadyState] {
            let plain = with_offsets(gravity, gain, [0.0; 3], 0.0);
            let two = with_offsets(gravity, gain, std, 1e-4);
            let (clean, _, _) = rms_after(&plain, gravity, [0.0; 3]);
            let (hurt, _, _) = rms_after(&plain, gravity, o);
            let (clean2, o0, _) = rms_after(&two, gravity, [0.0; 3]);
            let (fixed, oh, gated) = rms_after(&two, gravity, o);
            println!(
                "gravity {gravity}, {gain:?}, offsets {o:?}: angle RMS {clean:.2e} fault-free, \
                 {hurt:.2e} with them; second stage {clean2:.2e} fault-free, {fixed:.2e} with them \
                 (found {:.4}, {:.4}, {:.4}; {gated} gravity samples gated; fault-free {:.1e} {:.1e} {:.1e})",
                oh[0], oh[1], oh[2], o0[0], o0[1], o0[2]
            );
            let baseline = clean.max(clean2);
            if o[0] != 0.0 {
                assert!(hurt > 3.0 * baseline, "the offsets should matter: {hurt}");
            } else {
                // held out: no worse than the filter without the reference
                let blind = with_offsets(false, gain, [0.0; 3], 0.0);
                let (alone, _, _) = rms_after(&blind, false, [0.0; 3]);
                assert!(
                    hurt < 1.2 * alone,
                    "the bias test holds it out: {hurt} ({alone})"
                );
            }
            assert!(
                fixed < 1.5 * baseline,
                "angle RMS {fixed} against {baseline}"
            );
            assert!(
                (oh[0] - o[0]).abs() < 0.02,
                "b_a {} against {}",
                oh[0],
                o[0]
            );
            if gravity {
                assert!((oh[1] - o[1]).abs() < 0.01 && (oh[2] - o[2]).abs() < 0.01);
                assert_eq!(gated, 0, "the offsets explain the gravity angle");
            }
        }
    }
}

/// For constant offsets (no walk) the two stages are the augmented
/// seven-state filter `[th_l, th_l', b_g, c, b_a, h_x, h_y]` exactly
/// (Friedland), here an extended one: the gravity angle linearised in `h`
/// about the estimate, as the second stage does. The reference below is
/// that augmented filter written out densely.
#[test]
fn the_two_stages_are_the_augmented_filter() {
    use hafc_core::nalgebra::{SMatrix, SVector};
    type M7 = SMatrix<f64, 7, 7>;
    type V7 = SVector<f64, 7>;
    let std = [0.5, 0.1, 0.1];
    let est = with_offsets(true, Gain::Full, std, 0.0);
    // the first stage's model, as EstimatorConfig::try_build makes it
    let var_a = ACCEL * ACCEL * 0.5 / DT;
    let gq = [DT * DT * 0.5, DT];
    let mut q = M7::zeros();
    for i in 0..2 {
        for j in 0..2 {
            q[(i, j)] = var_a * gq[i] * gq[j];
        }
    }
    q[(2, 2)] = BIAS_WALK * BIAS_WALK * DT;
    q[(3, 3)] = 1e-6 * 1e-6 * DT;
    let jk = JL / KJ;
    let q_enc = RES / N;
    let r_enc = q_enc * q_enc / 12.0 + jk * jk * var_a;
    let r_gyro = GYRO * GYRO * 0.5 / DT;
    let r_grav = GRAV * GRAV;
    let mut f = M7::identity();
    f[(0, 1)] = DT;
    f[(0, 4)] = -DT * DT * 0.5;
    f[(1, 4)] = -DT;
    let mut x = V7::zeros();
    let mut p = M7::zeros();
    let p0 = [1e-3, 1e-2, 1e-2, 1e-3, std[0], std[1], std[2]];
    for i in 0..7 {
        p[(i, i)] = p0[i] * p0[i];
    }
    let update = |x: &mut V7, p: &mut M7, h: V7, nu: f64, r: f64| {
        let ph = *p * h;
        let k = ph / (h.dot(&ph) + r);
        *x += k * nu;
        *p -= k * ph.transpose();
    };
    let (mut a0, mut worst, mut worst_o) = (0.0, 0.0f64, 0.0f64);
    // the readings of a run with constant offsets
    let mut inputs = Vec::new();
    let mut offsets = offset_by([0.3, 0.05, -0.08], 0);
    run(
        &est,
        11,
        3,
        true,
        Friction::Coulomb,
        |k, i| {
            offsets(k, i);
            inputs.push(*i);
        },
        |_, _, _, _| {},
    );
    let mut st = est.state(0.0);
    for i in &inputs {
        let o = est.step(&mut st, i);
        assert!(!o.gated.iter().any(|&g| g), "no reading may be gated here");
        let a1 = i.angular_acceleration;
        x[0] += DT * x[1] + DT * DT * (a0 + a0 + a1) / 6.0;
        x[1] += DT * (a0 + a1) * 0.5;
        // the offset's part of the prediction (f's column 4)
        x[0] += f[(0, 4)] * x[4];
        x[1] += f[(1, 4)] * x[4];
        p = f * p * f.transpose() + q;
        a0 = a1;
        let s = i.friction_direction;
        if s != 0.0 {
            let y_e = i.theta_m / N - jk * a1;
            let h = V7::from_column_slice(&[1.0, 0.0, 0.0, s, -jk, 0.0, 0.0]);
            let nu = y_e - h.dot(&x);
            update(&mut x, &mut p, h, nu, r_enc);
        }
        let h = V7::from_column_slice(&[0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        let nu = i.gyro - h.dot(&x);
        update(&mut x, &mut p, h, nu, r_gyro);
        // linearised about the latest estimate of `h`
        let [gx, gy] = i.gravity.unwrap();
        let h0 = [x[5], x[6]];
        let (vx, vy) = (gx - h0[0], gy - h0[1]);
        let m2 = vx * vx + vy * vy;
        let h = V7::from_column_slice(&[1.0, 0.0, 0.0, 0.0, 0.0, vy / m2, -vx / m2]);
        let y = vx.atan2(vy) + h[5] * h0[0] + h[6] * h0[1];
        let nu = y - h.dot(&x);
        update(&mut x, &mut p, h, nu, r_grav);
        worst = worst.max((o.theta_l - x[0]).abs());
        for j in 0..3 {
            worst_o = worst_o.max((o.accel_offset[j] - x[4 + j]).abs());
        }
    }
    println!(
        "two stages against the augmented filter over {} samples: angle within {worst:.1e} rad, offsets within {worst_o:.1e}",
        inputs.len()
    );
    assert!(
        worst < 1e-9 && worst_o < 1e-7,
        "angle {worst}, offsets {worst_o}"
    );
}

/// Consistency of the two stages combined: Monte-Carlo NEES of `x~ + V o^`
/// against `P~ + V P_o V^T` over 20 runs, each with constant offsets drawn
/// from the stage's prior, against the 95 % chi-square interval of the
/// plain filter's test above (4 states, 20 runs).
#[test]
fn nees_with_the_offsets_stage() {
    let std = [0.5, 0.1, 0.1];
    for gravity in [true, false] {
        let mut cfg = config::<f64>(gravity, Gain::Full);
        cfg.offset_walk = 0.0;
        cfg.accel_offset_std = std;
        let est = cfg.try_build(DT, &joint()).unwrap();
        let draw = |seed: u64| {
            let mut rng = StdRng::seed_from_u64(1000 + seed);
            std.map(|s| Normal::new(0.0, s).unwrap().sample(&mut rng))
        };
        let label = format!("the offsets' stage, gravity {gravity}");
        nees_check(&est, gravity, draw, &label);
    }
}

/// The RMS angle error of a fault-free run (seed 5, Coulomb friction, the
/// gravity reference as `gravity` says) over its samples `window`.
fn clean_rms(
    est: &Estimator<f64>,
    gravity: bool,
    periods: usize,
    window: core::ops::Range<usize>,
) -> f64 {
    let (mut sq, mut n) = (0.0, 0);
    run(
        est,
        5,
        periods,
        gravity,
        Friction::Coulomb,
        |_, _| {},
        |k, t, out, _| {
            if window.contains(&k) {
                (sq, n) = (sq + (out.theta_l - t.theta).powi(2), n + 1);
            }
        },
    );
    (sq / n as f64).sqrt()
}

/// The bias test on the gravity angle (no stage): a radial offset of 0.03
/// m/s^2 on the half-sum from 6 s on, an angle error of 3e-3 rad (7.5
/// standard deviations of a reading: beyond the gate, which takes the angle
/// again every 0.1 s, so that the filter would follow it), is found from
/// the readings' mean and held out from then on
/// ([`BIAS_HOLD`] at a time, while it stays biased), and the angle error stays
/// that of a filter without a gravity reference; when the offset goes away
/// (at 30 s) the angle is used again within two holds and stays in use,
/// and the error returns to the fault-free level (measured from 60 s after:
/// the steady-state gains take tens of seconds to pull the deflection
/// offset back, their gain on it being the gravity reference's, while the
/// blind filter let it wander three times as far). Without a fault the test
/// never fires (`the_dormant_stage_changes_nothing_and_starts_on_a_bias`).
#[test]
fn a_biased_gravity_angle_is_held_out_and_taken_back() {
    const ONSET: usize = 6000;
    const END: usize = 30_000;
    let hold = (BIAS_HOLD / DT) as usize;
    for gain in [Gain::Full, Gain::SteadyState] {
        let plain = with_offsets(true, gain, [0.0; 3], 0.0);
        let blind = with_offsets(false, gain, [0.0; 3], 0.0);
        let o = [0.0, 0.03, 0.0];
        let (mut first, mut last_gated) = (None, 0);
        let (mut sq, mut n, mut sq_end, mut n_end) = (0.0, 0, 0.0, 0);
        let mut bias = offset_by(o, ONSET);
        run(
            &plain,
            5,
            50,
            true,
            Friction::Coulomb,
            |k, i| {
                if k < END {
                    bias(k, i)
                }
            },
            |k, t, out, _| {
                let e2 = (out.theta_l - t.theta).powi(2);
                if out.gated[3] {
                    first.get_or_insert(k);
                    last_gated = k;
                }
                if k > ONSET + 5000 && k < END {
                    (sq, n) = (sq + e2, n + 1);
                }
                if k > END + 60_000 {
                    (sq_end, n_end) = (sq_end + e2, n_end + 1);
                }
            },
        );
        let rms = |sq: f64, n: usize| (sq / n as f64).sqrt();
        let clean = clean_rms(&plain, true, 50, END + 60_001..usize::MAX);
        let blind_rms = clean_rms(&blind, false, 50, ONSET + 5001..END);
        let first = first.expect("the biased angle is held out") - ONSET;
        let (during, after) = (rms(sq, n), rms(sq_end, n_end));
        println!(
            "{gain:?}: held out {first} samples after the onset, last held out {} samples after \
             its end; angle RMS {during:.2e} while biased (no gravity reference: {blind_rms:.2e}), \
             {after:.2e} after it (fault-free {clean:.2e})",
            last_gated as i64 - END as i64
        );
        assert!(first < 500, "found {first} samples after the onset");
        assert!(during < 1.5 * blind_rms, "{during} against {blind_rms}");
        assert!(last_gated < END + 2 * hold, "held out until {last_gated}");
        assert!(after < 1.2 * clean, "{after} against {clean}");
    }
}

/// A stage configured to start on a bias ([`OffsetStart::OnBias`]) leaves
/// a fault-free run's estimates those of the four-state filter to the bit,
/// and starts on the tangential offset once the bias test has found it
/// twice a hold apart; then it removes the offset as the stage run from
/// the start does (`the_second_stage_removes_accelerometer_offsets`).
#[test]
fn the_dormant_stage_changes_nothing_and_starts_on_a_bias() {
    const ONSET: usize = 6000;
    let hold = (BIAS_HOLD / DT) as usize;
    for gain in [Gain::Full, Gain::SteadyState] {
        let plain = with_offsets(true, gain, [0.0; 3], 0.0);
        let dormant = EstimatorConfig {
            accel_offset_std: [0.5, 0.1, 0.1],
            accel_offset_walk: [1e-4; 3],
            offsets_start: OffsetStart::OnBias,
            ..config::<f64>(true, gain)
        }
        .try_build(DT, &joint())
        .unwrap();
        let mut a = Vec::new();
        run(
            &plain,
            5,
            10,
            true,
            Friction::Coulomb,
            |_, _| {},
            |_, _, out, _| a.push(*out),
        );
        let mut b = Vec::new();
        run(
            &dormant,
            5,
            10,
            true,
            Friction::Coulomb,
            |_, _| {},
            |_, _, out, st| {
                assert!(!st.offsets.active);
                b.push(*out)
            },
        );
        assert!(a == b, "a dormant stage changed the estimates");
        let o = [0.5, 0.0, 0.1];
        let (mut started, mut sq, mut n, mut found) = (None, 0.0, 0, [0.0; 3]);
        run(
            &dormant,
            5,
            40,
            true,
            Friction::Coulomb,
            offset_by(o, ONSET),
            |k, t, out, st| {
                if st.offsets.active {
                    started.get_or_insert(k);
                }
                if k > ONSET + 50_000 {
                    (sq, n) = (sq + (out.theta_l - t.theta).powi(2), n + 1);
                }
                found = out.accel_offset;
            },
        );
        let clean = clean_rms(&plain, true, 40, ONSET + 50_001..usize::MAX);
        let started = started.expect("the stage starts") - ONSET;
        let rms = (sq / n as f64).sqrt();
        println!(
            "{gain:?}: stage started {started} samples after the onset; angle RMS {rms:.2e} \
             (fault-free {clean:.2e}); found {found:.4?}"
        );
        assert!(
            started > hold && started < 2 * hold + 500,
            "started at {started}"
        );
        assert!(rms < 1.5 * clean, "{rms} against {clean}");
        assert!((found[0] - o[0]).abs() < 0.02 && (found[2] - o[2]).abs() < 0.01);
    }
}
