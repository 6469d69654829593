use super::*;
use crate::axis::tests::at_rest;
use crate::compensator::AnyScheme;
use std::format;
use std::vec;
use std::vec::Vec;

/// The axis tests' configuration with the anticipating load compensation.
fn config<T: Real>() -> AxisConfig<T> {
    let mut c = crate::axis::tests::config::<T>();
    c.compensator.load.form = LoadForm::Anticipating;
    c
}

type S64 = Stream<f64, 256>;

fn build(depth: u32, h: u32) -> (Axis<f64>, S64) {
    config::<f64>()
        .try_build_streamed::<AnyScheme, 256>(&StreamConfig {
            depth,
            derivative_step: h,
        })
        .unwrap()
}

/// Positions of the polynomial `c` (coefficients of t^0, t^1, ...) at
/// `t = i dt`, streamed; the executed motions.
fn stream_positions(depth: u32, h: u32, c: &[f64], n: u32) -> Vec<Motion<f64>> {
    let (axis, s) = build(depth, h);
    let dt = axis.compensator().dt();
    let x = |i: u32| {
        let t = f64::from(i) * dt;
        c.iter().rev().fold(0.0, |acc, k| acc * t + k)
    };
    let mut st = s.state(x(0));
    for i in 0..depth {
        s.push(&mut st, &Setpoint::position(x(i))).unwrap();
    }
    (0..n)
        .map(|i| {
            s.push(&mut st, &Setpoint::position(x(i + depth))).unwrap();
            s.next(&mut st).0
        })
        .collect()
}

#[test]
fn derived_derivatives_are_exact_on_polynomials_of_their_order_plus_one() {
    // the k-th difference is exact up to degree k + 1; away from the start
    // (where the motion is taken at rest before the first setpoint)
    let dt = 1e-3;
    for (k, c) in [
        (1, vec![0.1, 0.3, -2.0]),
        (2, vec![0.1, 0.3, -2.0, 5.0]),
        (3, vec![0.0, 0.3, -2.0, 5.0, 40.0]),
        (4, vec![0.0, 0.3, -2.0, 5.0, 40.0, -90.0]),
    ] {
        let ms = stream_positions(40, 8, &c, 200);
        for (i, m) in ms.iter().enumerate().skip(32) {
            let t = i as f64 * dt;
            let exact = deriv(&c, k, t);
            let got = [
                m.reference.velocity,
                m.reference.acceleration,
                m.reference.jerk,
                m.reference.snap,
            ][k - 1];
            assert!(
                (got - exact).abs() <= 1e-6 * exact.abs().max(1.0),
                "order {k} at {i}: {got} vs {exact}"
            );
        }
    }
}

/// The `k`-th derivative of the polynomial `c` at `t`.
fn deriv(c: &[f64], k: usize, t: f64) -> f64 {
    c.iter()
        .enumerate()
        .skip(k)
        .map(|(p, a)| {
            let falling: f64 = ((p - k + 1)..=p).map(|j| j as f64).product();
            a * falling * t.powi((p - k) as i32)
        })
        .sum()
}

#[test]
fn quantised_positions_give_bounded_derivative_noise() {
    // a ramp at 0.3 rad/s quantised at q: the velocity error stays within
    // q / D (D = h dt), where neighbouring differences would reach q / dt
    let q = 4e-6;
    let (axis, s) = build(40, 8);
    let dt = axis.compensator().dt();
    let x = |i: u32| (0.3 * f64::from(i) * dt / q).round() * q;
    let mut st = s.state(0.0);
    let mut worst: [f64; 4] = [0.0; 4];
    for i in 0..600 {
        s.push(&mut st, &Setpoint::position(x(i))).unwrap();
        let (m, _) = s.next(&mut st);
        if i > 100 {
            let r = m.reference;
            for (w, e) in worst
                .iter_mut()
                .zip([r.velocity - 0.3, r.acceleration, r.jerk, r.snap])
            {
                *w = w.max(e.abs());
            }
        }
    }
    // the documented bounds (each position within q of the ramp)
    let d = 8.0 * dt;
    assert!(worst[0] <= q / d, "{worst:?}");
    assert!(worst[1] <= 4.0 * q / (d * d), "{worst:?}");
    assert!(worst[2] <= 3.0 * q / (8.0 * d.powi(3)), "{worst:?}");
    assert!(worst[3] <= q / d.powi(4), "{worst:?}");
}

#[test]
fn a_setpoint_executes_depth_cycles_after_it_arrives_with_its_future_ahead() {
    let (axis, s) = build(100, 8);
    let lead = axis.compensator().lead_samples();
    assert!(lead > 0 && lead <= 100 && s.lead() == lead);
    let mut st = s.state(0.0);
    let r = |i: u32| axis.motion(i % axis.samples_per_execution());
    let mut held = 0;
    for i in 0..1500u32 {
        let m = r(i);
        let sp = Setpoint::from_reference(&m.reference).of_task(Some(0), m.starts);
        s.push(&mut st, &sp).unwrap();
        let (out, flags) = s.next(&mut st);
        assert!(!flags.paper_form);
        if i < 100 {
            assert!(flags.holding && out.task.is_none());
            held += 1;
            continue;
        }
        let want = r(i - 100);
        assert_eq!(out.reference, want.reference);
        assert_eq!(
            (out.starts, out.ends, out.task),
            (want.starts, want.ends, want.task)
        );
        let ahead = r(i - 100 + lead).reference.velocity;
        assert_eq!(out.velocity_ahead, Some(ahead));
        let v = want.velocity_ahead.unwrap();
        assert!((v - ahead).abs() < 1e-12, "{v} {ahead}");
    }
    assert_eq!(held, 100);
}

#[test]
fn without_look_ahead_the_paper_form_runs_and_says_so() {
    let (axis, s) = build(0, 4);
    assert_eq!(
        axis.compensator().load_compensation().form(),
        LoadForm::Paper
    );
    assert_eq!(s.lead(), 0);
    let mut st = s.state(0.0);
    s.push(&mut st, &Setpoint::position(0.0)).unwrap();
    let (m, f) = s.next(&mut st);
    assert!(f.paper_form && !f.holding && m.velocity_ahead.is_none());
    // nothing waiting: held at rest
    let (m, f) = s.next(&mut st);
    assert!(f.holding && m.reference == LoadReference::at_rest(0.0));
}

#[test]
fn bad_and_missing_setpoints_are_replaced_and_counted() {
    let (_, s) = build(10, 2);
    let mut st = s.state(0.0);
    for i in 0..5 {
        s.push(&mut st, &Setpoint::position(0.1 * f64::from(i)))
            .unwrap();
    }
    let mut bad = Setpoint::position(0.5);
    bad.velocity = Some(f64::NAN);
    assert_eq!(
        s.push(&mut st, &bad),
        Err(Error::NonFinite("setpoint.velocity"))
    );
    s.missed(&mut st);
    assert_eq!(st.substituted, 2);
    assert_eq!(s.waiting(&st), 7);
    // the linear extrapolation: 0.5, then 0.6
    for (i, want) in [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6].iter().enumerate() {
        assert!((s.at(&st, i as u32).position - want).abs() < 1e-12);
    }
    // and a buffer that would overwrite the past is refused
    let mut n = 7;
    while s.push(&mut st, &Setpoint::position(0.0)).is_ok() {
        n += 1;
    }
    assert_eq!(n, 256 - 8);
    assert_eq!(
        s.push(&mut st, &Setpoint::position(0.0)),
        Err(Error::OutOfRange("stream: full"))
    );
}

#[test]
fn a_buffer_too_small_or_a_zero_step_is_refused() {
    let c = config::<f64>();
    let e = c
        .try_build_streamed::<AnyScheme, 64>(&StreamConfig {
            depth: 40,
            derivative_step: 8,
        })
        .unwrap_err();
    assert_eq!(e.field(), "stream.depth");
    let e = c
        .try_build_streamed::<AnyScheme, 64>(&StreamConfig {
            depth: 6,
            derivative_step: 0,
        })
        .unwrap_err();
    assert_eq!(e.field(), "stream.derivative_step");
}

/// The axis driven by a stream of its own task's setpoints (every
/// derivative sent, the look-ahead full) runs as on its own task.
#[test]
fn the_streamed_own_task_is_the_own_task() {
    let (axis, s) = build(120, 8);
    let own = config::<f64>().try_build().unwrap();
    let per = own.samples_per_execution();
    let mut st = s.state(0.0);
    for i in 0..120 {
        let m = own.motion(i % per);
        s.push(
            &mut st,
            &Setpoint::from_reference(&m.reference).of_task(Some(0), m.starts),
        )
        .unwrap();
    }
    let (mut a, mut b) = (own.state(0.0), axis.state(0.0));
    let mut ends = 0;
    for i in 0..3 * per {
        let m = own.motion((i + 120) % per);
        s.push(
            &mut st,
            &Setpoint::from_reference(&m.reference).of_task(Some(0), m.starts),
        )
        .unwrap();
        let sensors = at_rest(0.001 * f64::from(i % 50));
        let x = own.step(&mut a, &sensors);
        let (motion, _) = s.next(&mut st);
        let y = axis.step_motion(&mut b, &sensors, &motion);
        assert!(
            (x.compensator.u - y.compensator.u).abs() < 1e-9,
            "sample {i}"
        );
        assert_eq!(x.end.map(|t| t.to), y.end.map(|t| t.to));
        ends += usize::from(x.end.is_some());
    }
    assert_eq!(ends, 3);
}

/// The recommended stream resolved by the axis itself: the depth its own
/// lead needs plus 8 ms, the look-ahead kept (not the paper's form), and
/// the same stream as the one built from the recommendation by hand.
#[test]
fn the_recommended_stream_is_resolved_from_the_axis_lead() {
    let c = config::<f64>();
    let (axis, stream) = c.try_build_recommended_stream::<AnyScheme, 512>().unwrap();
    let lead = axis.compensator().lead_samples();
    assert!(lead > 0);
    let sc = StreamConfig::recommended(lead, c.compensator.dt);
    assert_eq!(stream.config(), sc);
    assert!(stream.depth() >= lead && stream.lead() == lead);
    let (_, by_hand) = c.try_build_streamed::<AnyScheme, 512>(&sc).unwrap();
    assert_eq!(by_hand.config(), stream.config());
    // a buffer too small for the recommended depth is refused, naming it
    let e = c
        .try_build_recommended_stream::<AnyScheme, 8>()
        .unwrap_err();
    assert!(format!("{e}").contains("stream.depth"), "{e}");
}
