//! Hybrid supervisor in the iteration domain (section 8).
//!
//! ```text
//! Theta_m,k = sqrt( sum_i (th_m,k(i) - th_md(i))^2 )      (30)
//! ```
//!
//! Two discrete states: [`Mode::Q0`], motor-side adaptation on and load-side
//! compensation off; [`Mode::Q1`], motor-side parameters frozen and load-side
//! compensation (28)-(29) on. The supervisor starts in `q0`. After execution
//! `k+1`, if `Theta_m,k+1 - Theta_m,k` lies in `(-delta, delta)` it switches to
//! (or stays in) `q1`, otherwise to (or stays in) `q0`. After the first
//! execution there is no difference yet, so it stays in `q0`. Freezing `Khat`
//! before `fhat_l` is injected is what keeps the modified reference smooth.

use crate::error::{check, Error};
use crate::Real;

/// Discrete state of the hybrid supervisor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Mode {
    /// Motor-side adaptation on, load-side compensation off.
    #[default]
    Q0,
    /// Motor-side parameters frozen, load-side compensation on.
    Q1,
}

/// Supervisor configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorConfig<T> {
    /// Switching threshold `delta` on `|Theta_m,k+1 - Theta_m,k|`, rad, positive.
    pub delta: T,
}

/// Validated supervisor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Supervisor<T> {
    delta: T,
}

/// Supervisor state: the mode and the running sum of (30).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SupervisorState<T> {
    /// Current discrete state.
    pub mode: Mode,
    /// `sum_i e_m(i)^2` of the execution in progress, rad^2.
    pub sum_sq: T,
    /// Samples accumulated in the execution in progress.
    pub samples: u32,
    /// `Theta_m` of the previous execution, rad.
    pub last_theta: Option<T>,
    /// Executions completed.
    pub executions: u32,
}

/// What the supervisor decided at the end of an execution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition<T> {
    /// `Theta_m,k` of the execution that ended, rad.
    pub theta: T,
    /// Samples in it.
    pub samples: u32,
    /// Mode during the execution that ended.
    pub from: Mode,
    /// Mode for the next execution.
    pub to: Mode,
}

impl<T: Real> SupervisorConfig<T> {
    /// Validates `delta > 0`.
    pub fn try_build(&self) -> Result<Supervisor<T>, Error> {
        Ok(Supervisor {
            delta: check::positive(self.delta, "supervisor.delta")?,
        })
    }
}

impl<T: Real> Supervisor<T> {
    /// Adds one sample of the motor error `e_m = th_m - th_md` (rad) to (30).
    #[inline]
    pub fn accumulate(&self, st: &mut SupervisorState<T>, e_m: T) {
        st.sum_sq += e_m * e_m;
        st.samples = st.samples.saturating_add(1);
    }

    /// Ends the execution: computes `Theta_m,k` (30), decides the next mode
    /// and starts a new accumulation.
    ///
    /// ```
    /// # use hafc_core::supervisor::{Mode, SupervisorConfig, SupervisorState};
    /// let sup = SupervisorConfig { delta: 1e-3 }.try_build().unwrap();
    /// let mut st = SupervisorState::default();
    /// for theta in [0.1, 0.05] {
    ///     sup.accumulate(&mut st, theta);
    ///     assert_eq!(sup.end_execution(&mut st).to, Mode::Q0); // first, then a large change
    /// }
    /// sup.accumulate(&mut st, 0.0505);
    /// let t = sup.end_execution(&mut st); // |0.0505 - 0.05| < delta: converged
    /// assert_eq!((t.from, t.to), (Mode::Q0, Mode::Q1));
    /// ```
    pub fn end_execution(&self, st: &mut SupervisorState<T>) -> Transition<T> {
        let theta = st.sum_sq.sqrt();
        let from = st.mode;
        let to = match st.last_theta {
            Some(prev) if (theta - prev).abs() < self.delta => Mode::Q1,
            _ => Mode::Q0,
        };
        let samples = st.samples;
        st.mode = to;
        st.last_theta = Some(theta);
        st.sum_sq = T::zero();
        st.samples = 0;
        st.executions = st.executions.saturating_add(1);
        Transition {
            theta,
            samples,
            from,
            to,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scripted Theta sequences: converge, stay, disturbed back to q0, return.
    fn scripted<T: Real>() {
        let sup = SupervisorConfig { delta: T::of(0.01) }.try_build().unwrap();
        let mut st = SupervisorState::default();
        let thetas = [1.0, 0.5, 0.3, 0.295, 0.296, 0.35, 0.351, 0.352];
        let want = [
            Mode::Q0, // first execution: no difference yet
            Mode::Q0, // -0.5
            Mode::Q0, // -0.2
            Mode::Q1, // -0.005
            Mode::Q1, // +0.001 stays
            Mode::Q0, // +0.054 disturbance: back to adaptation
            Mode::Q1, // +0.001
            Mode::Q1,
        ];
        for (th, w) in thetas.iter().zip(want) {
            // spread Theta over 4 samples: sqrt(4 (th/2)^2) = th
            for _ in 0..4 {
                sup.accumulate(&mut st, T::of(th / 2.0));
            }
            let t = sup.end_execution(&mut st);
            assert!((t.theta.to_f64() - th).abs() < 1e-6);
            assert_eq!(t.samples, 4);
            assert_eq!(t.to, w, "after Theta = {th}");
        }
        assert_eq!(st.executions, 8);
        // The interval is open: a change of exactly delta (0.5 -> 0.25,
        // delta = 0.25, all exact in binary) keeps adapting.
        let sup = SupervisorConfig { delta: T::of(0.25) }.try_build().unwrap();
        let mut st = SupervisorState::default();
        for th in [0.5, 0.25] {
            sup.accumulate(&mut st, T::of(th));
            assert_eq!(sup.end_execution(&mut st).to, Mode::Q0);
        }
    }
    #[test]
    fn scripted_f32() {
        scripted::<f32>();
    }
    #[test]
    fn scripted_f64() {
        scripted::<f64>();
    }

    #[test]
    fn rejects_bad_delta() {
        assert_eq!(
            SupervisorConfig { delta: 0.0f64 }.try_build(),
            Err(Error::NonPositive("supervisor.delta"))
        );
    }
}
