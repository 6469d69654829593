//! Fourth-order (snap-limited) rest-to-rest point-to-point trajectories and
//! the repeated forward-and-back task of the experiments.
//!
//! # Construction
//! The velocity profile is the distance `D` convolved with four normalised
//! rectangles of widths `T1 <= T2 <= T3 <= T4` (Lambrechts, Boerlage and
//! Steinbuch, *Trajectory planning and feedforward design for
//! electromechanical motion systems*, Control Eng. Practice 13, 2005). The snap
//! is then bang-bang (`+S`, `0`, `-S`) over 15 segments of durations
//!
//! ```text
//! t1 t2 t1 t3 t1 t2 t1 t4 t1 t2 t1 t3 t1 t2 t1
//! T1 = t1, T2 = t1 + t2, T3 = 2 t1 + t2 + t3, T4 = 4 t1 + 2 t2 + t3 + t4,
//! total  T = T1 + T2 + T3 + T4 = 8 t1 + 4 t2 + 2 t3 + t4
//! ```
//!
//! and, with the snap limit `S` reached, the peaks are
//!
//! ```text
//! j = S t1,  a = S t1 (t1 + t2),  v = S t1 (t1 + t2)(2 t1 + t2 + t3),
//! D = S t1 (t1 + t2)(2 t1 + t2 + t3)(4 t1 + 2 t2 + t3 + t4).
//! ```
//!
//! Each width satisfies `T(k+1) >= T1 + .. + Tk`, which is what makes each
//! peak equal to the bound above (the convolutions do not overlap).
//!
//! # In what sense it is time-optimal
//! The durations are chosen in order of derivative, each as large as the
//! remaining limits allow while the higher ones are still zero: `t1` is the
//! largest value with `S t1 <= J`, `S t1^2 <= A`, `2 S t1^3 <= V` and
//! `8 S t1^4 <= D`; then `t2` the largest with the acceleration, velocity
//! and distance limits; then `t3` with velocity and distance; `t4` covers
//! the remaining distance at the peak velocity. Each derivative is driven at
//! its limit for as long as the lower derivatives' limits permit, so within
//! this family (symmetric, bang-bang snap, nested widths) no profile is
//! shorter, and when every limit is reached the profile is the minimum-time
//! motion: each derivative sits on its bound except while it is being ramped
//! at the next one's bound, `T = D/V + V/A + A/J + J/S`.
//!
//! Where the limits are not all reached the family is not the global
//! optimum of Pontryagin's problem: with only the snap limit reached it gives
//! `T = 8 (D / (8 S))^(1/4)` with five snap switches, while a quadruple
//! integrator's rest-to-rest optimum has at most three (Feldbaum) and is a
//! little shorter. The family is kept because it is the standard one of motion
//! systems: symmetric, closed-form, and smooth in the limits, which keeps the
//! feedforward (9) and the reference (10) simple.
//!
//! # Evaluation
//! [`Profile::sample`] returns position and its first four derivatives in
//! closed form: the segment is found among the 15 precomputed boundaries and
//! the degree-4 polynomial is evaluated from that segment's start state. The
//! second half is evaluated from the end by the profile's symmetry, so the
//! target is reached exactly at `t = T`.

use crate::error::{check, Error};
use crate::reference::LoadReference;
use crate::Real;

/// Symmetric limits on the derivatives of the motion (all positive, SI:
/// rad/s, rad/s^2, rad/s^3, rad/s^4 for a rotary axis).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::trajectory))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Limits<T> {
    /// Velocity limit `V`.
    pub velocity: T,
    /// Acceleration limit `A`.
    pub acceleration: T,
    /// Jerk limit `J`.
    pub jerk: T,
    /// Snap limit `S`.
    pub snap: T,
}

/// A rest-to-rest snap-limited move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile<T> {
    start: T,
    target: T,
    /// `+1` or `-1`: the profile is built for `|D|` and mirrored.
    dir: T,
    snap: T,
    /// `[t1, t2, t3, t4]`, s.
    durations: [T; 4],
    /// End time of each of the first 8 segments (the rest follow by symmetry).
    ends: [T; 8],
    /// State `[p, v, a, j]` at the start of each of the first 8 segments
    /// (for `|D|`, from 0).
    starts: [[T; 4]; 8],
    total: T,
}

const PATTERN: [(usize, i8); 8] = [
    (0, 1),
    (1, 0),
    (0, -1),
    (2, 0),
    (0, -1),
    (1, 0),
    (0, 1),
    (3, 0),
];

impl<T: Real> Limits<T> {
    fn validate(&self) -> Result<(), Error> {
        check::positive(self.velocity, "trajectory.velocity")?;
        check::positive(self.acceleration, "trajectory.acceleration")?;
        check::positive(self.jerk, "trajectory.jerk")?;
        check::positive(self.snap, "trajectory.snap")?;
        Ok(())
    }
}

/// Largest `x >= 0` with `c2 x^2 + c1 x + c0 <= 0` where `c2 > 0`, `c0 <= 0`
/// (a quadratic with one non-negative root), without cancellation.
fn quad_root<T: Real>(c1: T, c0: T) -> T {
    // x^2 + c1 x + c0 = 0, c0 <= 0: x = -2 c0 / (c1 + sqrt(c1^2 - 4 c0))
    let disc = crate::float::sqrt_once(c1 * c1 - T::of(4.0) * c0);
    if c1 >= T::zero() {
        let den = c1 + disc;
        if den > T::zero() {
            -(c0 + c0) / den
        } else {
            T::zero()
        }
    } else {
        (disc - c1) / T::of(2.0)
    }
}

impl<T: Real> Profile<T> {
    /// The minimum-time profile (see the [module documentation](self)) from
    /// `start` to `target` (rad) under `limits`.
    ///
    /// ```
    /// use hafc_core::trajectory::{Limits, Profile};
    /// let lim = Limits { velocity: 1.0f64, acceleration: 10.0, jerk: 200.0, snap: 1e4 };
    /// let p = Profile::try_new(0.0, 2.0, &lim).unwrap();
    /// // every limit reached: T = D/V + V/A + A/J + J/S = 2 + 0.1 + 0.05 + 0.02
    /// assert!((p.duration() - 2.17).abs() < 1e-12);
    /// assert_eq!(p.sample(p.duration()).theta, 2.0);
    /// ```
    pub fn try_new(start: T, target: T, limits: &Limits<T>) -> Result<Self, Error> {
        limits.validate()?;
        check::finite(start, "trajectory.start")?;
        check::finite(target, "trajectory.target")?;
        let delta = target - start;
        if !delta.finite() {
            return Err(Error::OutOfRange("trajectory: target - start overflows"));
        }
        let d = delta.abs();
        let dir = if delta < T::zero() {
            -T::one()
        } else {
            T::one()
        };
        let (v, a, j, s) = (
            limits.velocity,
            limits.acceleration,
            limits.jerk,
            limits.snap,
        );
        let (two, four, eight) = (T::of(2.0), T::of(4.0), T::of(8.0));
        let third = T::one() / T::of(3.0);
        let quarter = T::of(0.25);

        let mut durations = [T::zero(); 4];
        if d > T::zero() {
            // t1: jerk, acceleration, velocity, distance with t2 = t3 = t4 = 0
            let t1 = (j / s)
                .at_most(crate::float::sqrt_once(a / s))
                .at_most((v / (two * s)).power(third))
                .at_most((d / (eight * s)).power(quarter));
            // t2: acceleration S t1 (t1 + t2) <= A
            let mut t2 = (a / (s * t1) - t1).at_least(T::zero());
            // velocity S t1 (t1+t2)(2t1+t2) <= V: t2^2 + 3 t1 t2 + 2 t1^2 - V/(S t1) <= 0
            t2 = t2.at_most(
                quad_root(T::of(3.0) * t1, two * t1 * t1 - v / (s * t1)).at_least(T::zero()),
            );
            // distance 2 S t1 (t1 + t2)(2 t1 + t2)^2 <= D: increasing and convex
            // in t2, so Newton from above converges monotonically.
            let f = |x: T| two * s * t1 * (t1 + x) * (two * t1 + x) * (two * t1 + x) - d;
            if f(t2) > T::zero() {
                let mut x = t2;
                for _ in 0..60 {
                    let df = two
                        * s
                        * t1
                        * ((two * t1 + x) * (two * t1 + x) + two * (t1 + x) * (two * t1 + x));
                    let next = (x - f(x) / df).at_least(T::zero());
                    if next >= x || !next.finite() {
                        break;
                    }
                    x = next;
                }
                t2 = x;
            }
            // t3: velocity P (2 t1 + t2 + t3) <= V, P = S t1 (t1 + t2)
            let p = s * t1 * (t1 + t2);
            let b = two * t1 + t2;
            let c = four * t1 + two * t2;
            let mut t3 = (v / p - b).at_least(T::zero());
            // distance P (b + t3)(c + t3) <= D
            t3 = t3.at_most(quad_root(b + c, b * c - d / p).at_least(T::zero()));
            // t4: the rest at the peak velocity
            let v_peak = p * (b + t3);
            let t4 = (d / v_peak - (c + t3)).at_least(T::zero());
            durations = [t1, t2, t3, t4];
        }
        Ok(Self::from_durations(start, target, dir, s, durations))
    }

    fn from_durations(start: T, target: T, dir: T, snap: T, durations: [T; 4]) -> Self {
        let mut ends = [T::zero(); 8];
        let mut starts = [[T::zero(); 4]; 8];
        let mut t = T::zero();
        let mut x = [T::zero(); 4];
        let [t1, t2, t3, t4] = durations;
        let a_peak = snap * t1 * (t1 + t2);
        let accel_time = T::of(4.0) * t1 + T::of(2.0) * t2 + t3;
        let v_peak = a_peak * (T::of(2.0) * t1 + t2 + t3);
        for (k, &(seg, sign)) in PATTERN.iter().enumerate() {
            // Where the construction makes a derivative exactly zero (jerk at
            // the start of t3; acceleration and jerk at the start of t4), set
            // the exact values: over a long constant-acceleration or cruise
            // segment a rounding residue would grow with h^2 and h^3.
            match k {
                3 => x = [x[0], x[1], a_peak, T::zero()],
                // symmetric velocity rise: distance = v_peak * rise time / 2
                7 => {
                    x = [
                        v_peak * accel_time / T::of(2.0),
                        v_peak,
                        T::zero(),
                        T::zero(),
                    ]
                }
                _ => {}
            }
            starts[k] = x;
            let h = durations[seg];
            x = advance(x, T::of_i32(i32::from(sign)) * snap, h);
            t += h;
            ends[k] = t;
        }
        let total = T::of(8.0) * t1 + T::of(4.0) * t2 + T::of(2.0) * t3 + t4;
        Profile {
            start,
            target,
            dir,
            snap,
            durations,
            ends,
            starts,
            total,
        }
    }

    /// Duration `T`, s.
    pub fn duration(&self) -> T {
        self.total
    }

    /// `[t1, t2, t3, t4]`: constant-snap, constant-jerk, constant-acceleration
    /// and constant-velocity durations, s.
    pub fn durations(&self) -> [T; 4] {
        self.durations
    }

    /// Position and derivatives at time `t` (s) from the start of the move;
    /// at rest at the start before `0` and at the target after `T`.
    ///
    /// ```
    /// use hafc_core::trajectory::{Limits, Profile};
    /// let lim = Limits { velocity: 1e9f64, acceleration: 1e9, jerk: 1e9, snap: 8.0 };
    /// let p = Profile::try_new(0.0, 1.0, &lim).unwrap();
    /// // only the snap limit reached: T = 8 (D / 8S)^(1/4) = 8 * (1/64)^(1/4)
    /// assert!((p.duration() - 8.0 * (1.0f64 / 64.0).powf(0.25)).abs() < 1e-12);
    /// let mid = p.sample(p.duration() / 2.0);
    /// assert!((mid.theta - 0.5).abs() < 1e-12 && mid.acceleration.abs() < 1e-9);
    /// ```
    #[inline]
    pub fn sample(&self, t: T) -> LoadReference<T> {
        let p = match self.piece(t) {
            Ok(p) => p,
            Err(theta) => return LoadReference::at_rest(theta),
        };
        let x = advance(p.from, p.snap, p.h);
        // for |D| from 0; mirror in time (second half) and sign (direction)
        let d = self.dir;
        if p.mirrored {
            LoadReference {
                theta: self.target - d * x[0],
                velocity: d * x[1],
                acceleration: -d * x[2],
                jerk: d * x[3],
                snap: -d * p.snap,
            }
        } else {
            LoadReference {
                theta: self.start + d * x[0],
                velocity: d * x[1],
                acceleration: d * x[2],
                jerk: d * x[3],
                snap: d * p.snap,
            }
        }
    }

    /// The velocity of [`Self::sample`] alone, rad/s (the anticipating
    /// compensation's look-ahead needs no more): the same bits, without the
    /// position, acceleration and jerk.
    #[inline]
    pub fn velocity(&self, t: T) -> T {
        match self.piece(t) {
            Ok(p) => self.dir * advanced_velocity(p.from, p.snap, p.h),
            Err(_) => T::zero(),
        }
    }

    /// Where `t` falls: the segment's start state (for `|D|` from 0), its
    /// snap and the time into it; or, at rest, the angle.
    #[inline]
    fn piece(&self, t: T) -> Result<Piece<T>, T> {
        if t >= self.total {
            return Err(self.target);
        }
        // before the start, and NaN: at rest at the start
        if t.partial_cmp(&T::zero()) != Some(core::cmp::Ordering::Greater) {
            return Err(self.start);
        }
        let half = self.total / T::of(2.0);
        let (tt, mirrored) = if t > half {
            (self.total - t, true)
        } else {
            (t, false)
        };
        let mut k = 0;
        while k < 7 && tt > self.ends[k] {
            k += 1;
        }
        let t0 = if k == 0 { T::zero() } else { self.ends[k - 1] };
        // Clamped to the segment's own duration: in f32 the accumulated
        // boundary times carry rounding that, times a large snap, would push
        // the jerk past its limit in a very short segment.
        let h = (tt - t0)
            .at_least(T::zero())
            .at_most(self.durations[PATTERN[k].0]);
        Ok(Piece {
            from: self.starts[k],
            snap: T::of_i32(i32::from(PATTERN[k].1)) * self.snap,
            h,
            mirrored,
        })
    }
}

/// A point within a segment of a [`Profile`].
struct Piece<T> {
    from: [T; 4],
    snap: T,
    h: T,
    mirrored: bool,
}

/// Exact integration of `[p, v, a, j]` over `h` at constant snap `s`.
#[inline]
fn advance<T: Real>(x: [T; 4], s: T, h: T) -> [T; 4] {
    let h2 = h * h / T::of(2.0);
    let h3 = h2 * h / T::of(3.0);
    let h4 = h3 * h / T::of(4.0);
    [
        x[0] + x[1] * h + x[2] * h2 + x[3] * h3 + s * h4,
        advanced_velocity(x, s, h),
        x[2] + x[3] * h + s * h2,
        x[3] + s * h,
    ]
}

/// The velocity row of [`advance`].
#[inline]
fn advanced_velocity<T: Real>(x: [T; 4], s: T, h: T) -> T {
    let h2 = h * h / T::of(2.0);
    let h3 = h2 * h / T::of(3.0);
    x[1] + x[2] * h + x[3] * h2 + s * h3
}

/// Parameters of a [`Task`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::trajectory))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct TaskConfig<T> {
    /// Start (and end) of each execution, rad.
    pub start: T,
    /// Target of the forward move, rad.
    pub target: T,
    /// Limits of both moves.
    pub limits: Limits<T>,
    /// Dwell at each end, s, `>= 0`.
    pub dwell: T,
}

impl<T: Real> TaskConfig<T> {
    /// [`Task::try_new`] on these parameters.
    pub fn try_build(&self) -> Result<Task<T>, Error> {
        Task::try_new(self.start, self.target, &self.limits, self.dwell)
    }
}

/// `t` wrapped into `[0, p)`, by `t - p floor(t / p)`. Not `%`: on an FPU
/// without a remainder instruction that is the software `fmodf` with a
/// 64-bit division, 1.5 KB of flash; and out of line and cold, so that the
/// optimiser does not evaluate it for every sample rather than for the rare
/// time outside the execution. For `|t| < 2 p` (a lead into the next
/// execution) the result is exact, as `%` would be.
#[cold]
#[inline(never)]
fn wrapped<T: Real>(t: T, p: T) -> T {
    let r = t - p * (t / p).floor();
    // rounding of t / p next to an integer can land r on p or just below 0
    if r >= p {
        r - p
    } else if r < T::zero() {
        r + p
    } else {
        r
    }
}

/// The experiments' repeated task: forward move, dwell, move back, dwell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Task<T> {
    forward: Profile<T>,
    back: Profile<T>,
    dwell: T,
}

impl<T: Real> Task<T> {
    /// From `start` to `target` and back, with `dwell` seconds (`>= 0`) at
    /// each end.
    pub fn try_new(start: T, target: T, limits: &Limits<T>, dwell: T) -> Result<Self, Error> {
        Ok(Task {
            forward: Profile::try_new(start, target, limits)?,
            back: Profile::try_new(target, start, limits)?,
            dwell: check::non_negative(dwell, "trajectory.dwell")?,
        })
    }

    /// Period of one execution, s: `2 (T + dwell)`.
    pub fn period(&self) -> T {
        let two = T::of(2.0);
        two * (self.forward.duration() + self.dwell)
    }

    /// The forward move.
    pub fn forward(&self) -> &Profile<T> {
        &self.forward
    }

    /// Reference at time `t` (s) within an execution (`0 <= t < period`;
    /// times outside are wrapped).
    ///
    /// ```
    /// use hafc_core::trajectory::{Limits, Task};
    /// let lim = Limits { velocity: 1.0f64, acceleration: 10.0, jerk: 200.0, snap: 1e4 };
    /// let task = Task::try_new(0.0, 0.5, &lim, 0.25).unwrap();
    /// let t = task.forward().duration();
    /// assert_eq!(task.sample(t + 0.1).theta, 0.5); // dwelling at the target
    /// assert_eq!(task.sample(task.period() - 0.1).theta, 0.0); // back home
    /// ```
    #[inline]
    pub fn sample(&self, t: T) -> LoadReference<T> {
        let (move_, t) = self.within(t);
        move_.sample(t)
    }

    /// The velocity of [`Self::sample`] alone, rad/s (the same bits).
    #[inline]
    pub fn velocity(&self, t: T) -> T {
        let (move_, t) = self.within(t);
        move_.velocity(t)
    }

    /// The move `t` falls in, and the time into it.
    #[inline]
    fn within(&self, t: T) -> (&Profile<T>, T) {
        let p = self.period();
        let t = if t >= T::zero() && t < p {
            t
        } else {
            wrapped(t, p)
        };
        let half = p / T::of(2.0);
        if t < half {
            (&self.forward, t)
        } else {
            (&self.back, t - half)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The wrap lands in [0, p) and, within two periods either side, equals
    /// the exact remainder bit for bit.
    #[test]
    fn wrapped_is_the_remainder() {
        let p = 2.217f64;
        for k in -4000..4000 {
            let t = f64::from(k) * 1.1e-3;
            let r = wrapped(t, p);
            assert!((0.0..p).contains(&r), "{t} -> {r}");
            let exact = t.rem_euclid(p);
            assert_eq!(r, exact, "{t}");
            let r32 = wrapped(t as f32, p as f32);
            assert!((0.0..p as f32).contains(&r32), "{t} -> {r32}");
        }
        // far from the period: still in range, close to the remainder
        let t = 1e6 + 0.3;
        assert!((wrapped(t, p) - t.rem_euclid(p)).abs() < 1e-9);
    }

    /// The look-ahead's velocity alone is the sample's velocity, bit for
    /// bit, in every segment, at rest, wrapped and for NaN.
    fn velocity_alone<T: Real>() {
        let task = Task::try_new(T::of(0.1), T::of(-0.4), &lim(), T::of(0.05)).unwrap();
        let p = task.period().to_f64();
        for k in -300..2300 {
            let t = T::of(f64::from(k) * p / 1000.0);
            let (a, b) = (task.velocity(t), task.sample(t).velocity);
            assert_eq!(a.to_f64().to_bits(), b.to_f64().to_bits(), "t = {t:?}");
        }
        assert_eq!(task.velocity(T::of(f64::NAN)).to_f64(), 0.0);
    }

    #[test]
    fn velocity_alone_f32() {
        velocity_alone::<f32>();
    }

    #[test]
    fn velocity_alone_f64() {
        velocity_alone::<f64>();
    }

    fn lim<T: Real>() -> Limits<T> {
        Limits {
            velocity: T::of(1.0),
            acceleration: T::of(10.0),
            jerk: T::of(200.0),
            snap: T::of(1e4),
        }
    }

    fn regimes<T: Real>(tol: f64) {
        // every limit reached: t1 = J/S = 0.02, t2 = A/J - J/S = 0.03,
        // t3 = V/A - A/J - J/S = 0.03, t4 = D/V - (4 t1 + 2 t2 + t3) = 1.83 (D = 2)
        let p = Profile::try_new(T::zero(), T::of(2.0), &lim()).unwrap();
        let want = [0.02, 0.03, 0.03, 1.83];
        for (x, w) in p.durations().iter().zip(want) {
            assert!((x.to_f64() - w).abs() < tol, "{:?}", p.durations());
        }
        // peaks: mid-cruise v = V; at t1 + t2 + t1 / 2 (mid accel hold) a = A
        let cruise = p.sample(T::of(1.0));
        assert!((cruise.velocity.to_f64() - 1.0).abs() < tol);
        let hold = p.sample(T::of(0.02 * 2.0 + 0.03 + 0.015));
        assert!((hold.acceleration.to_f64() - 10.0).abs() < tol * 10.0);
        // a reversed move is the mirror image
        let q = Profile::try_new(T::of(2.0), T::zero(), &lim()).unwrap();
        for t in [0.01, 0.3, 1.1, 2.0] {
            let (a, b) = (p.sample(T::of(t)), q.sample(T::of(t)));
            assert!((a.theta + b.theta - T::of(2.0)).abs().to_f64() < tol);
            assert!((a.jerk + b.jerk).abs().to_f64() < tol * 200.0);
        }
        // only snap reached: T = 8 (D / 8S)^(1/4) = 8 * (1e-6 / 8e4)^(1/4)
        let d = 1e-6;
        let p = Profile::try_new(T::zero(), T::of(d), &lim()).unwrap();
        let want = 8.0 * (d / 8e4f64).powf(0.25);
        assert!((p.duration().to_f64() - want).abs() < tol * want);
        // no acceleration hold, to rounding (f32's power is exp(y ln x))
        assert!(p.durations()[1].to_f64() < tol * want);
        // zero distance: empty profile, at rest
        let p = Profile::try_new(T::of(0.3), T::of(0.3), &lim()).unwrap();
        assert_eq!(p.duration(), T::zero());
        assert_eq!(p.sample(T::of(0.1)), LoadReference::at_rest(T::of(0.3)));
    }
    #[test]
    fn regimes_f32() {
        regimes::<f32>(1e-5);
    }
    #[test]
    fn regimes_f64() {
        regimes::<f64>(1e-12);
    }

    #[test]
    fn rejects_invalid_limits() {
        let ok = lim::<f64>();
        let bad = Limits { jerk: 0.0, ..ok };
        assert_eq!(
            Profile::try_new(0.0, 1.0, &bad),
            Err(Error::NonPositive("trajectory.jerk"))
        );
        let bad = Limits {
            snap: f64::NAN,
            ..ok
        };
        assert_eq!(
            Profile::try_new(0.0, 1.0, &bad),
            Err(Error::NonFinite("trajectory.snap"))
        );
        assert_eq!(
            Profile::try_new(0.0, f64::INFINITY, &ok),
            Err(Error::NonFinite("trajectory.target"))
        );
        assert_eq!(
            Profile::try_new(-f64::MAX, f64::MAX, &ok),
            Err(Error::OutOfRange("trajectory: target - start overflows"))
        );
        assert_eq!(
            Task::try_new(0.0, 1.0, &ok, -1.0),
            Err(Error::Negative("trajectory.dwell"))
        );
    }

    #[test]
    fn task_period_and_wrap() {
        let t = Task::try_new(0.0f64, 0.5, &lim(), 0.25).unwrap();
        let tm = t.forward().duration();
        assert!((t.period() - 2.0 * (tm + 0.25)).abs() < 1e-15);
        // periodic
        for x in [0.1, 0.7, 1.3] {
            let (a, b) = (t.sample(x), t.sample(x + t.period()));
            assert!((a.theta - b.theta).abs() < 1e-12 && (a.velocity - b.velocity).abs() < 1e-9);
        }
        // back move mirrors the forward move
        let f = t.sample(0.2);
        let b = t.sample(t.period() / 2.0 + 0.2);
        assert!((f.theta + b.theta - 0.5).abs() < 1e-12 && (f.velocity + b.velocity).abs() < 1e-12);
    }
}
