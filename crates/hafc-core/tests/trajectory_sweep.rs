//! Randomised sweep of the snap-limited trajectory generator, in the style
//! of ruckig's test suite.
//!
//! Every case draws limits and a distance log-uniformly over many decades
//! (1 % zero distance) and asserts: limits never exceeded beyond rounding,
//! the target reached exactly at the end, position through jerk continuous
//! at every segment boundary, durations non-negative, and the duration no
//! longer than the profile with every limit reached. That profile,
//! `D/V + V/A + A/J + J/S`, exists only when its widths nest
//! (`J/S <= A/J`, ...); in general the comparison is the feasible member of
//! the family with nested widths `W1 = J/S`, `W2 = max(A/J, W1)`,
//! `W3 = max(V/A, W1 + W2)`, `W4 = max(D/V, W1 + W2 + W3)`, whose peaks are
//! all within the limits and which equals the every-limit profile when it
//! exists. The generator must never be longer.
//!
//! `HAFC_SWEEP_CASES` (default 100000) and `HAFC_SWEEP_SEED` (default 1)
//! override the count and the seed.

use hafc_core::trajectory::{Limits, Profile};
use hafc_core::Real;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn env(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn log_uniform(rng: &mut StdRng, lo: f64, hi: f64) -> f64 {
    (rng.random_range(lo.ln()..hi.ln())).exp()
}

#[derive(Default, Debug)]
struct Worst {
    /// max over cases of (peak / limit - 1) for v, a, j, s
    excess: [f64; 4],
    /// max |theta(T) - target|
    end: f64,
    /// max jump at a boundary, relative to (derivative bound * 2 eps)
    jump: f64,
    /// max T / (D/V + V/A + A/J + J/S)
    ratio: f64,
}

fn case<T: Real>(rng: &mut StdRng, w: &mut Worst, rel: f64) {
    let lim = Limits {
        velocity: log_uniform(rng, 1e-3, 1e3),
        acceleration: log_uniform(rng, 1e-2, 1e4),
        jerk: log_uniform(rng, 1e-1, 1e6),
        snap: log_uniform(rng, 1.0, 1e8),
    };
    let d = if rng.random_bool(0.01) {
        0.0
    } else {
        log_uniform(rng, 1e-9, 1e3)
    };
    let d = if rng.random_bool(0.5) { -d } else { d };
    let start = rng.random_range(-10.0..10.0);
    let lt = Limits {
        velocity: T::of(lim.velocity),
        acceleration: T::of(lim.acceleration),
        jerk: T::of(lim.jerk),
        snap: T::of(lim.snap),
    };
    let (s0, target) = (T::of(start), T::of(start + d));
    let p = Profile::try_new(s0, target, &lt).unwrap();
    let total = p.duration().to_f64();
    for t in p.durations() {
        assert!(
            t >= T::zero(),
            "negative duration {:?} for {lim:?}, D = {d}",
            p.durations()
        );
    }
    let dd = (target - s0).to_f64().abs();
    if dd > 0.0 {
        let w1 = lim.jerk / lim.snap;
        let w2 = (lim.acceleration / lim.jerk).max(w1);
        let w3 = (lim.velocity / lim.acceleration).max(w1 + w2);
        let w4 = (dd / lim.velocity).max(w1 + w2 + w3);
        let bound = w1 + w2 + w3 + w4;
        w.ratio = w.ratio.max(total / bound);
        assert!(
            total <= bound * (1.0 + rel),
            "T = {total} > {bound} for {lim:?}, D = {d}"
        );
    } else {
        assert_eq!(total, 0.0);
    }
    // the target exactly, at and after the end
    assert_eq!(p.sample(p.duration()).theta, target);
    assert_eq!(p.sample(p.duration() + T::one()).theta, target);
    assert_eq!(p.sample(T::zero()).theta, s0);
    w.end = w
        .end
        .max((p.sample(p.duration()).theta - target).to_f64().abs());
    // limits on a uniform grid
    let lims = [lim.velocity, lim.acceleration, lim.jerk, lim.snap];
    let scale = start.abs() + d.abs();
    for i in 0..=64 {
        let r = p.sample(T::of(total * i as f64 / 64.0));
        let x = [r.velocity, r.acceleration, r.jerk, r.snap].map(|v| v.to_f64().abs());
        for k in 0..4 {
            let e = x[k] / lims[k] - 1.0;
            w.excess[k] = w.excess[k].max(e);
            assert!(
                e <= rel,
                "derivative {} = {} over limit {} ({lim:?}, D = {d})",
                k + 1,
                x[k],
                lims[k]
            );
        }
        let th = r.theta.to_f64();
        let (lo, hi) = (start.min(start + d), start.max(start + d));
        assert!(
            th >= lo - rel * scale && th <= hi + rel * scale,
            "overshoot {th}"
        );
    }
    // continuity at every boundary and at the midpoint
    let [t1, t2, t3, t4] = p.durations().map(|x| x.to_f64());
    let mut bounds = vec![total / 2.0];
    let segs = [t1, t2, t1, t3, t1, t2, t1, t4, t1, t2, t1, t3, t1, t2, t1];
    let mut acc = 0.0;
    for s in segs {
        acc += s;
        bounds.push(acc);
    }
    let eps = (total * rel.sqrt() * 1e-3).max(1e-12);
    let derivs = [lim.velocity, lim.acceleration, lim.jerk, lim.snap];
    for &b in &bounds {
        if b - eps <= 0.0 || b + eps >= total {
            continue;
        }
        let (tl, tr) = (T::of(b - eps), T::of(b + eps));
        let gap = (tr - tl).to_f64();
        let l = p.sample(tl);
        let r = p.sample(tr);
        let dl = [l.theta, l.velocity, l.acceleration, l.jerk].map(|v| v.to_f64());
        let dr = [r.theta, r.velocity, r.acceleration, r.jerk].map(|v| v.to_f64());
        let mags = [scale, lim.velocity, lim.acceleration, lim.jerk];
        for k in 0..4 {
            let allowed = gap * derivs[k] * (1.0 + rel) + 4.0 * rel * mags[k];
            let jump = (dr[k] - dl[k]).abs();
            w.jump = w.jump.max(jump / allowed);
            assert!(
                jump <= allowed,
                "order {k} jumps by {jump} at t = {b} ({lim:?}, D = {d})"
            );
        }
    }
}

fn sweep<T: Real>(cases: u64, rel: f64) -> Worst {
    let seed = env("HAFC_SWEEP_SEED", 1);
    let mut rng = StdRng::seed_from_u64(seed);
    let mut w = Worst::default();
    for _ in 0..cases {
        case::<T>(&mut rng, &mut w, rel);
    }
    println!("{cases} cases, seed {seed}: worst {w:?}");
    w
}

#[test]
fn sweep_f64() {
    sweep::<f64>(env("HAFC_SWEEP_CASES", 100_000), 1e-9);
}

#[test]
fn sweep_f32() {
    sweep::<f32>(env("HAFC_SWEEP_CASES", 100_000) / 10, 1e-3);
}
