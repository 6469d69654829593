//! Hybrid supervisor in the iteration domain (section 8).
//!
//! ```text
//! Theta_m,k = sqrt( sum_i (th_m,k(i) - th_md(i))^2 )      (30)
//! ```
//!
//! Two discrete states: [`Mode::Q0`], motor-side adaptation on and load-side
//! compensation off; [`Mode::Q1`], motor-side parameters frozen and load-side
//! compensation (28)-(29) on. The supervisor starts in `q0` and decides the
//! next execution's state after each execution from `Theta_m`. Freezing
//! `Khat` before `fhat_l` is injected is what keeps the modified reference
//! smooth. Two rules:
//!
//! # [`SupervisorConfig::Settling`] (the default)
//! The rule section 8 of the method describes in words ("settle in `q1`,
//! return to `q0` only to re-adapt"), with separate enter and leave
//! conditions, both relative, so that one setting serves plants of any size:
//!
//! - **Enter** `q1` after an execution in `q0` whose `Theta_m` changed by at
//!   most `enter` relative to the previous one in `q0`,
//!   `|Theta_k - Theta_k-1| <= enter Theta_k-1` (the motor side has stopped
//!   improving), when that previous one had not itself risen by more than
//!   `enter`, `Theta_k-1 <= (1 + enter) Theta_k-2`. An adaptation from far off
//!   (the start, or a re-adaptation after a change) first raises `Theta_m`
//!   and then lowers it; the flat top of that hump is not convergence (on
//!   the default testbed with a doubled payload, `Theta_m` runs 0.18, 0.237,
//!   0.231, 0.207, ...).
//! - **Leave** `q1` after two consecutive executions whose `Theta_m` exceeds
//!   the level reached in `q1` by more than `leave`: `Theta_k > (1 + leave) B`
//!   and the same for `Theta_k-1`. One execution is not enough: a sensor
//!   fault (an encoder spike, a burst of rejected samples) spoils one
//!   execution and is gone, while a change of the plant stays. `B` is
//!   the lowest `Theta_m` of the executions run in `q1` after its
//!   first [`SETTLING_EXECUTIONS`] (the motor side has really degraded: the
//!   friction changed, a new payload). The level is that of `q1` itself, not
//!   the one before the switch: switching the load compensation on moves
//!   `th_md` and so `Theta_m`, and it keeps moving it while `rhat_l` adapts
//!   (by tens of percent over the first executions, more with a larger
//!   payload); that change is the switch's, not a degradation. A
//!   change of the plant within those first executions of `q1` is taken for
//!   part of the switch.
//! - An execution in which the state changed has no predecessor in its
//!   state: no execution is compared across a switch. In `q0` (at the start
//!   and after leaving) at least three executions run before `q1` can be
//!   entered; in `q1` the leave test starts with the execution after the one
//!   that sets `B`.
//!
//! A `Theta_m` of zero compares as converged (`0 <= enter * 0`).
//!
//! # Many tasks ([`TaskTable`])
//! Theorem 1 is a statement about one motion: the Lyapunov function of the
//! motor side decreases along any trajectory, and section 8 compares
//! executions of the same repeated task in the iteration domain, where
//! `Theta_m` converges because the motion repeats. A joint that runs several
//! programs therefore keeps one supervisor state per task: a [`TaskId`]
//! names the task, each has its own mode, `Theta_m` history and level, and
//! only executions of the same task are compared. What the joint has learned
//! (`Khat`, `rhat_l`) is shared by all, because friction belongs to the
//! joint, not to a motion. What this guarantees, and what it does not:
//!
//! - **A repeated task** (tracked): the paper's argument holds for it as for
//!   the single task, with one caveat: another task's executions in `q0`
//!   adapt the shared `Khat`, so the motor side this task sees may change
//!   between two of its own executions. Once `Khat` has converged on the
//!   joint (the motor-side friction is the same for every motion) that
//!   change is small; before, it can delay this task's entry into `q1`, and
//!   a large change can look like a degradation in `q1` (two executions
//!   above `(1 + leave) B` send only this task back to `q0`).
//! - **A motion that never repeats** (untracked, `None`): no iteration-domain
//!   argument applies, since there is nothing to compare. It runs in the
//!   mode the joint was last left in (the last tracked execution's
//!   decision), with what has been learned; its `Theta_m` is reported but
//!   decides nothing, so it neither freezes nor unfreezes `Khat`. Theorem 1
//!   still bounds its motor error in `q0` (the Lyapunov argument does not
//!   need repetition); in `q1` the load compensation `rhat_l` keeps adapting
//!   by (29), which is a gradient law on the load error of whatever motion
//!   runs.
//! - **A task that changed** (a program edited): each tracked execution
//!   leaves a signature of its motion (samples, and the mean and RMS of the
//!   reference relative to its first sample). An execution whose signature
//!   differs from the task's last one by more than [`TASK_TOLERANCE`] is a
//!   new program: that task restarts in `q0` with no history, as a new task
//!   does; the other tasks keep their states. A drive that knows of an edit
//!   declares it with [`TaskTable::forget`].
//! - **More tasks than the table holds** ([`TASKS`]): the least recently run
//!   task's state is dropped; when it runs again it starts in `q0`.
//!
//! # [`SupervisorConfig::Literal`]
//! Section 8 as the paper writes it: after execution `k+1`, if
//! `Theta_m,k+1 - Theta_m,k` lies in `(-delta, delta)` switch to (or stay in)
//! `q1`, otherwise to (or stay in) `q0`; after the first execution there is
//! no difference yet, so it stays in `q0`. `delta` is absolute (rad), and the
//! rule compares across switches, so it chatters whenever the switch itself
//! moves `Theta_m` by more than `delta` (kept for the paper's behaviour).

use crate::error::{check, Error};
use crate::Real;

/// Settling rule: executions of `q1` that belong to the switch's transient
/// (the load compensation adapting in) before its level `B` is taken.
pub const SETTLING_EXECUTIONS: u32 = 2;

/// Tasks whose supervisor states a [`TaskTable`] keeps.
pub const TASKS: usize = 8;

/// Relative change of an execution's motion signature (duration, mean and
/// RMS of the reference relative to its start) above which a tracked task
/// counts as a new program: 1 %.
pub const TASK_TOLERANCE: f64 = 0.01;

/// The identifier of a repeated task (a program number); `None` where a
/// motion has none.
pub type TaskId = u16;

/// Discrete state of the hybrid supervisor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Mode {
    /// Motor-side adaptation on, load-side compensation off.
    #[default]
    Q0,
    /// Motor-side parameters frozen, load-side compensation on.
    Q1,
}

impl Mode {
    /// `"q0"` or `"q1"`, as logs and reports write it.
    pub const fn name(self) -> &'static str {
        match self {
            Mode::Q0 => "q0",
            Mode::Q1 => "q1",
        }
    }
}

/// The supervisor's switching rule; see the [module documentation](self).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::supervisor))]
pub enum SupervisorConfig<T> {
    /// Relative enter and leave conditions with the level of `q1` as the
    /// reference (the default).
    Settling {
        /// Largest relative change of `Theta_m` between two executions in
        /// `q0` that counts as converged, in `(0, 1)`.
        enter: T,
        /// Relative rise of `Theta_m` above the level reached in `q1` that
        /// counts as a degradation, positive.
        leave: T,
    },
    /// The paper's literal rule.
    Literal {
        /// Switching threshold `delta` on `|Theta_m,k+1 - Theta_m,k|`, rad,
        /// positive.
        delta: T,
    },
}

/// The settling rule's default `enter`: a relative change of `Theta_m` of
/// at most 5 % counts as converged.
pub const DEFAULT_ENTER: f64 = 0.05;
/// The settling rule's default `leave`: a rise of more than 25 % above the
/// level of `q1` counts as a degradation.
pub const DEFAULT_LEAVE: f64 = 0.25;
/// The literal rule's default threshold `delta`, rad.
pub const DEFAULT_DELTA: f64 = 0.03;

impl<T: Real> SupervisorConfig<T> {
    /// The default rule with its default thresholds ([`DEFAULT_ENTER`],
    /// [`DEFAULT_LEAVE`]).
    ///
    /// The thresholds are chosen on the testbed's family of plants (default,
    /// payload x0.5 and x2, load friction x0.5 and x1.5, motor friction x2,
    /// gear ratio 50 and 120, a one-sample delay; hafc-sim's
    /// `tests/scenarios.rs` checks them): with `enter` every plant enters
    /// `q1` within the test's bound, no plant crosses `leave` in `q1` without
    /// a change, and the stress suite's changes of the motor-side friction by
    /// 50 % either way do. docs/changing-world.md gives the measured figures.
    pub fn recommended() -> Self {
        SupervisorConfig::Settling {
            enter: T::of(DEFAULT_ENTER),
            leave: T::of(DEFAULT_LEAVE),
        }
    }

    /// Validates the thresholds.
    ///
    /// ```
    /// # use hafc_core::{supervisor::SupervisorConfig, Error};
    /// let bad = SupervisorConfig::Settling { enter: 1.5f64, leave: 0.25 };
    /// assert_eq!(bad.try_build(), Err(Error::OutOfRange("supervisor.enter: outside (0, 1)")));
    /// assert!(SupervisorConfig::<f64>::recommended().try_build().is_ok());
    /// ```
    pub fn try_build(&self) -> Result<Supervisor<T>, Error> {
        match *self {
            SupervisorConfig::Settling { enter, leave } => {
                check::positive(enter, "supervisor.enter")?;
                if enter >= T::one() {
                    return Err(Error::OutOfRange("supervisor.enter: outside (0, 1)"));
                }
                check::positive(leave, "supervisor.leave")?;
            }
            SupervisorConfig::Literal { delta } => {
                check::positive(delta, "supervisor.delta")?;
            }
        }
        Ok(Supervisor { rule: *self })
    }
}

/// Validated supervisor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Supervisor<T> {
    rule: SupervisorConfig<T>,
}

/// Supervisor state: the mode, the running sum of (30) and what the rule
/// compares with.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SupervisorState<T> {
    /// Current discrete state.
    pub mode: Mode,
    /// `sum_i e_m(i)^2` of the execution in progress, rad^2.
    pub sum_sq: T,
    /// Samples accumulated in the execution in progress.
    pub samples: u32,
    /// `Theta_m` of the previous execution, rad (settling rule: only while
    /// the state has not changed since).
    pub last_theta: Option<T>,
    /// Settling rule: `Theta_m` of the execution before that, rad (same
    /// condition).
    pub before_last: Option<T>,
    /// Settling rule: the lowest `Theta_m` of the executions run in `q1`
    /// since it was entered, after the first [`SETTLING_EXECUTIONS`], rad.
    pub level: Option<T>,
    /// Executions completed in the current state since it was entered.
    pub in_mode: u32,
    /// Settling rule: the last execution in `q1` exceeded the leave
    /// threshold (a second one in a row sends the supervisor back to `q0`).
    pub degraded: bool,
    /// Executions completed.
    pub executions: u32,
    /// The execution in progress: its first reference `th_ld(0)`, and
    /// `sum (th_ld - th_ld(0))`, `sum (th_ld - th_ld(0))^2` (rad, rad^2).
    pub trace: [T; 3],
    /// The signature of the last execution ([`TASK_TOLERANCE`]).
    pub signature: Option<Signature<T>>,
}

/// What identifies one execution's motion: its samples, and the mean and RMS
/// of its reference relative to the first sample (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Signature<T> {
    /// Samples.
    pub samples: u32,
    /// Mean of `th_ld - th_ld(0)`, rad.
    pub mean: T,
    /// RMS of `th_ld - th_ld(0)`, rad.
    pub rms: T,
}

impl<T: Real> Signature<T> {
    /// `true` if `other` is the same motion within [`TASK_TOLERANCE`].
    pub fn matches(&self, other: &Signature<T>) -> bool {
        let tol = T::of(TASK_TOLERANCE);
        let (a, b) = (self.samples, other.samples);
        let longer = if a > b { a } else { b };
        let scale = self.rms.at_least(other.rms);
        T::of_u32(a.abs_diff(b)) <= tol * T::of_u32(longer)
            && (self.mean - other.mean).abs() <= tol * scale
            && (self.rms - other.rms).abs() <= tol * scale
    }
}

/// What the supervisor decided at the end of an execution.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Transition<T> {
    /// `Theta_m,k` of the execution that ended, rad.
    pub theta: T,
    /// Samples in it.
    pub samples: u32,
    /// Mode during the execution that ended.
    pub from: Mode,
    /// Mode for the next execution.
    pub to: Mode,
    /// The execution's motion differed from the task's last one: the task
    /// restarted in `q0` as a new program ([`TASK_TOLERANCE`]).
    pub changed: bool,
}

impl<T: Real> Supervisor<T> {
    /// The rule in use.
    pub fn rule(&self) -> SupervisorConfig<T> {
        self.rule
    }

    /// Adds one sample of the motor error `e_m = th_m - th_md` (rad) to (30).
    #[inline]
    pub fn accumulate(&self, st: &mut SupervisorState<T>, e_m: T) {
        st.sum_sq += e_m * e_m;
        st.samples = st.samples.saturating_add(1);
    }

    /// Adds one sample's load reference `th_ld` (rad) to the execution's
    /// motion signature.
    #[inline]
    pub fn trace(&self, st: &mut SupervisorState<T>, theta_ld: T) {
        if st.samples == 0 {
            st.trace = [theta_ld, T::zero(), T::zero()];
        }
        let d = theta_ld - st.trace[0];
        st.trace[1] += d;
        st.trace[2] += d * d;
    }

    /// The signature of the execution in progress.
    fn signature(st: &SupervisorState<T>) -> Signature<T> {
        let n = T::of_u32(st.samples.max(1));
        Signature {
            samples: st.samples,
            mean: st.trace[1] / n,
            rms: (st.trace[2] / n).sqrt_fast(),
        }
    }

    /// Ends an execution of a motion without a task: `Theta_m,k` (30) is
    /// computed and reported, nothing is decided (the mode stays), and a new
    /// accumulation starts.
    pub fn end_untracked(&self, st: &mut SupervisorState<T>) -> Transition<T> {
        let t = Transition {
            theta: st.sum_sq.sqrt_fast(),
            samples: st.samples,
            from: st.mode,
            to: st.mode,
            changed: false,
        };
        st.sum_sq = T::zero();
        st.samples = 0;
        st.trace = [T::zero(); 3];
        t
    }

    /// Ends the execution: computes `Theta_m,k` (30), decides the next mode
    /// and starts a new accumulation. An execution whose motion differs from
    /// the last one's ([`Signature::matches`]) restarts the state in `q0`.
    ///
    /// ```
    /// # use hafc_core::supervisor::{Mode, SupervisorConfig, SupervisorState};
    /// let sup = SupervisorConfig::<f64>::recommended().try_build().unwrap();
    /// let mut st = SupervisorState::default();
    /// let mut end = |theta: f64| { sup.accumulate(&mut st, theta); sup.end_execution(&mut st).to };
    /// assert_eq!(end(0.20), Mode::Q0); // the first: nothing to compare with
    /// assert_eq!(end(0.15), Mode::Q0); // -25 %: still improving
    /// assert_eq!(end(0.146), Mode::Q1); // -2.7 %: converged
    /// assert_eq!(end(0.19), Mode::Q1); // the switch's own change ...
    /// assert_eq!(end(0.22), Mode::Q1); // ... while rhat_l adapts
    /// assert_eq!(end(0.21), Mode::Q1); // the level of q1
    /// assert_eq!(end(0.22), Mode::Q1); // +5 % above it: noise
    /// assert_eq!(end(0.40), Mode::Q1); // +90 %: a fault, or ...
    /// assert_eq!(end(0.40), Mode::Q0); // ... the plant changed: re-adapt
    /// ```
    pub fn end_execution(&self, st: &mut SupervisorState<T>) -> Transition<T> {
        let theta = st.sum_sq.sqrt_fast();
        let from = st.mode;
        let signature = Self::signature(st);
        let changed = st.signature.is_some_and(|s| !s.matches(&signature));
        if changed {
            let samples = st.samples;
            *st = SupervisorState {
                executions: st.executions.saturating_add(1),
                signature: Some(signature),
                ..SupervisorState::default()
            };
            return Transition {
                theta,
                samples,
                from,
                to: Mode::Q0,
                changed: true,
            };
        }
        st.signature = Some(signature);
        let to = match self.rule {
            SupervisorConfig::Literal { delta } => match st.last_theta {
                Some(prev) if (theta - prev).abs() < delta => Mode::Q1,
                _ => Mode::Q0,
            },
            SupervisorConfig::Settling { enter, leave } => match (from, st.level) {
                (Mode::Q0, _) => match (st.before_last, st.last_theta) {
                    (Some(prev2), Some(prev))
                        if (theta - prev).abs() <= enter * prev
                            && prev <= (T::one() + enter) * prev2 =>
                    {
                        Mode::Q1
                    }
                    _ => Mode::Q0,
                },
                (Mode::Q1, _) if st.in_mode < SETTLING_EXECUTIONS => Mode::Q1,
                (Mode::Q1, Some(level)) if theta > (T::one() + leave) * level => {
                    if st.degraded {
                        Mode::Q0
                    } else {
                        st.degraded = true;
                        Mode::Q1
                    }
                }
                (Mode::Q1, level) => {
                    st.degraded = false;
                    st.level = Some(level.map_or(theta, |l| l.at_most(theta)));
                    Mode::Q1
                }
            },
        };
        st.in_mode = if to == from {
            st.in_mode.saturating_add(1)
        } else {
            0
        };
        let literal = matches!(self.rule, SupervisorConfig::Literal { .. });
        if to != from && !literal {
            st.last_theta = None;
            st.before_last = None;
            st.level = None;
            st.degraded = false;
        } else {
            st.before_last = st.last_theta;
            st.last_theta = Some(theta);
        }
        let samples = st.samples;
        st.mode = to;
        st.sum_sq = T::zero();
        st.samples = 0;
        st.trace = [T::zero(); 3];
        st.executions = st.executions.saturating_add(1);
        Transition {
            theta,
            samples,
            from,
            to,
            changed: false,
        }
    }
}

/// One task's supervisor state in a [`TaskTable`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TaskEntry<T> {
    /// The task.
    pub id: TaskId,
    /// Its supervisor state (between executions: nothing accumulated).
    pub state: SupervisorState<T>,
    /// When it last ran, in switches of the table's clock.
    pub used: u32,
}

/// The supervisor states of up to [`TASKS`] tasks that are not running (the
/// running one's is the compensator's), allocation-free; see the
/// [module documentation](self).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TaskTable<T> {
    /// The entries; `None` is a free slot.
    pub entries: [Option<TaskEntry<T>>; TASKS],
    /// Switches so far (the age of an entry, for replacing the least
    /// recently run).
    pub clock: u32,
}

impl<T: Real> TaskTable<T> {
    /// Switches from the running task `current` (its state `st`) to `next`.
    /// A tracked task's state is kept in the table and the next one's taken
    /// from it (a task not in it starts in `q0`); a motion without a task
    /// starts in the mode `st` is in, with nothing to compare. The same task
    /// again continues as it is.
    pub fn switch(
        &mut self,
        st: &mut SupervisorState<T>,
        current: &mut Option<TaskId>,
        next: Option<TaskId>,
    ) {
        if *current == next {
            return;
        }
        self.clock = self.clock.wrapping_add(1);
        let mode = st.mode;
        let mut leaving = *st;
        leaving.sum_sq = T::zero();
        leaving.samples = 0;
        leaving.trace = [T::zero(); 3];
        if let Some(id) = *current {
            self.store(id, leaving);
        }
        *st = match next {
            Some(id) => self.take(id).unwrap_or_default(),
            None => SupervisorState {
                mode,
                ..SupervisorState::default()
            },
        };
        *current = next;
    }

    /// Drops task `id`'s state (a program edited): it starts in `q0` when it
    /// runs next. Returns whether it was kept.
    pub fn forget(&mut self, id: TaskId) -> bool {
        let mut found = false;
        for e in self.entries.iter_mut() {
            if e.is_some_and(|e| e.id == id) {
                *e = None;
                found = true;
            }
        }
        found
    }

    /// Task `id`'s kept state, if any.
    pub fn get(&self, id: TaskId) -> Option<&SupervisorState<T>> {
        self.entries
            .iter()
            .flatten()
            .find(|e| e.id == id)
            .map(|e| &e.state)
    }

    fn take(&mut self, id: TaskId) -> Option<SupervisorState<T>> {
        let slot = self
            .entries
            .iter_mut()
            .find(|e| e.is_some_and(|e| e.id == id))?;
        slot.take().map(|e| e.state)
    }

    fn store(&mut self, id: TaskId, state: SupervisorState<T>) {
        let entry = TaskEntry {
            id,
            state,
            used: self.clock,
        };
        // its own slot, else a free one, else the least recently run
        let own = self
            .entries
            .iter()
            .position(|e| e.is_some_and(|e| e.id == id));
        let free = || self.entries.iter().position(Option::is_none);
        let oldest = || {
            let age = |e: &Option<TaskEntry<T>>| e.map_or(0, |e| self.clock.wrapping_sub(e.used));
            (0..TASKS).fold(0, |k, j| {
                if age(&self.entries[j]) > age(&self.entries[k]) {
                    j
                } else {
                    k
                }
            })
        };
        let pick = own.or_else(free).unwrap_or_else(oldest);
        self.entries[pick] = Some(entry);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `thetas` through `sup`, each spread over 4 samples
    /// (`sqrt(4 (th/2)^2) = th`), and returns the decisions.
    fn decide<T: Real>(sup: &Supervisor<T>, thetas: &[f64]) -> std::vec::Vec<Mode> {
        let mut st = SupervisorState::default();
        let mut out = std::vec::Vec::new();
        for th in thetas {
            for _ in 0..4 {
                sup.accumulate(&mut st, T::of(th / 2.0));
            }
            let t = sup.end_execution(&mut st);
            assert!((t.theta.to_f64() - th).abs() < 1e-6 * th.max(1.0));
            assert_eq!(t.samples, 4);
            out.push(t.to);
        }
        assert_eq!(st.executions as usize, thetas.len());
        out
    }

    /// The literal rule: converge, stay, disturbed back to q0, return.
    fn literal<T: Real>() {
        use Mode::*;
        let sup = SupervisorConfig::Literal { delta: T::of(0.01) }
            .try_build()
            .unwrap();
        let thetas = [1.0, 0.5, 0.3, 0.295, 0.296, 0.35, 0.351, 0.352];
        // first: no difference yet; -0.5; -0.2; -0.005; +0.001 stays;
        // +0.054 back to adaptation; +0.001; +0.001
        let want = [Q0, Q0, Q0, Q1, Q1, Q0, Q1, Q1];
        assert_eq!(decide(&sup, &thetas), want);
        // The interval is open: a change of exactly delta (0.5 -> 0.25,
        // delta = 0.25, all exact in binary) keeps adapting.
        let sup = SupervisorConfig::Literal { delta: T::of(0.25) }
            .try_build()
            .unwrap();
        assert_eq!(decide(&sup, &[0.5, 0.25]), [Q0, Q0]);
    }
    #[test]
    fn literal_f32() {
        literal::<f32>();
    }
    #[test]
    fn literal_f64() {
        literal::<f64>();
    }

    /// The settling rule on the sequence that makes the literal rule chatter
    /// (the switch raises Theta_m by 40 %), then a real degradation and the
    /// return.
    fn settling<T: Real>() {
        use Mode::*;
        let sup = SupervisorConfig::Settling {
            enter: T::of(0.05),
            leave: T::of(0.25),
        }
        .try_build()
        .unwrap();
        let thetas = [
            0.22, 0.25, 0.20, 0.15,  // converging (+14 %, -20 %, -25 %)
            0.146, // -2.7 %: enter
            0.205, 0.21, 0.204, 0.212, // q1: the switch's own +40 %, level 0.204
            0.40, 0.205, // a one-off fault: +96 % for one execution
            0.30, 0.31, // +47 %, twice: degraded
            0.28, 0.22, 0.215, // re-adapting; -2.3 %: enter again
            0.20, 0.21, // the new level 0.20, +5 % is noise
        ];
        let want = [
            Q0, Q0, Q0, Q0, Q1, Q1, Q1, Q1, Q1, Q1, Q1, Q1, Q0, Q0, Q0, Q1, Q1, Q1,
        ];
        assert_eq!(decide(&sup, &thetas), want);
        // The literal rule with a delta that separates convergence (< 0.01)
        // from the switch's jump (0.059) chatters on the same sequence.
        let lit = SupervisorConfig::Literal { delta: T::of(0.01) }
            .try_build()
            .unwrap();
        let chatter = decide(&lit, &thetas);
        assert_eq!(&chatter[4..9], [Q1, Q0, Q1, Q1, Q1]);
        // The first executions after leaving are never compared across the
        // switch, even when they happen to equal the one before.
        // In q1, the first two executions are the switch's transient: a
        // jump there sets no level and sends nothing back.
        assert_eq!(
            decide(
                &sup,
                &[0.2, 0.2, 0.2, 0.3, 0.5, 0.3, 0.5, 0.5, 0.5, 0.5, 0.5]
            ),
            [Q0, Q0, Q1, Q1, Q1, Q1, Q1, Q0, Q0, Q0, Q1]
        );
        // The flat top of a rise is not convergence; the flat bottom after
        // it is.
        assert_eq!(
            decide(&sup, &[0.18, 0.24, 0.235, 0.2, 0.16, 0.157]),
            [Q0, Q0, Q0, Q0, Q0, Q1]
        );
        // Zero error counts as converged, and a zero level is kept.
        assert_eq!(decide(&sup, &[0.0; 7]), [Q0, Q0, Q1, Q1, Q1, Q1, Q1]);
    }
    #[test]
    fn settling_f32() {
        settling::<f32>();
    }
    #[test]
    fn settling_f64() {
        settling::<f64>();
    }

    /// One execution of `n` samples of motor error `th / sqrt(n)` on a
    /// reference ramp of slope `slope` (the motion's signature).
    fn run<T: Real>(
        sup: &Supervisor<T>,
        st: &mut SupervisorState<T>,
        th: f64,
        n: u32,
        slope: f64,
    ) -> Transition<T> {
        for i in 0..n {
            sup.trace(st, T::of(slope * f64::from(i)));
            sup.accumulate(st, T::of(th / f64::from(n).sqrt()));
        }
        sup.end_execution(st)
    }

    #[test]
    fn each_task_keeps_its_own_state_and_history() {
        use Mode::*;
        let sup = SupervisorConfig::<f64>::recommended().try_build().unwrap();
        let mut table = TaskTable::default();
        let (mut st, mut task) = (SupervisorState::default(), Some(1));
        // task 1 converges into q1
        let modes: std::vec::Vec<Mode> = [0.3, 0.2, 0.2, 0.2]
            .iter()
            .map(|th| run(&sup, &mut st, *th, 100, 1e-3).to)
            .collect();
        assert_eq!(modes, [Q0, Q0, Q1, Q1]);
        // task 2, a different motion, starts in q0 with no history
        table.switch(&mut st, &mut task, Some(2));
        assert_eq!((st.mode, st.last_theta), (Q0, None));
        assert_eq!(run(&sup, &mut st, 0.5, 80, 2e-3).to, Q0);
        // task 1 again: q1, its level and history as it left them
        table.switch(&mut st, &mut task, Some(1));
        assert_eq!((st.mode, st.executions), (Q1, 4));
        assert_eq!(table.get(2).map(|s| s.executions), Some(1));
        let t = run(&sup, &mut st, 0.2, 100, 1e-3);
        assert_eq!((t.to, t.changed), (Q1, false));
        // a motion without a task runs in the mode left, and decides nothing
        table.switch(&mut st, &mut task, None);
        assert_eq!(st.mode, Q1);
        for _ in 0..10 {
            sup.accumulate(&mut st, 5.0);
        }
        let t = sup.end_untracked(&mut st);
        assert_eq!((t.from, t.to, t.samples), (Q1, Q1, 10));
        assert!((t.theta - 250f64.sqrt()).abs() < 1e-12);
        // task 1's program edited: detected by its signature, restarted alone
        table.switch(&mut st, &mut task, Some(1));
        let t = run(&sup, &mut st, 0.2, 100, 1.5e-3);
        assert!(t.changed && t.to == Q0 && st.last_theta.is_none());
        assert!(!run(&sup, &mut st, 0.2, 100, 1.5e-3).changed);
        assert_eq!(table.get(2).map(|s| s.executions), Some(1));
        // declared instead
        assert!(table.forget(2) && !table.forget(2));
        table.switch(&mut st, &mut task, Some(2));
        assert_eq!(st.executions, 0);
    }

    #[test]
    fn a_full_table_drops_the_least_recently_run_task() {
        let sup = SupervisorConfig::<f32>::recommended().try_build().unwrap();
        let mut table = TaskTable::default();
        let (mut st, mut task) = (SupervisorState::default(), Some(0));
        let visit = |id: TaskId,
                     table: &mut TaskTable<f32>,
                     st: &mut SupervisorState<f32>,
                     task: &mut Option<TaskId>| {
            table.switch(st, task, Some(id));
            run(&sup, st, 0.1, 10, 1e-3);
        };
        for id in 0..=(TASKS as TaskId) {
            visit(id, &mut table, &mut st, &mut task);
        }
        // 9 tasks seen, the running one (8) outside the table: all kept
        assert!((0..TASKS as TaskId).all(|id| table.get(id).is_some()));
        visit(0, &mut table, &mut st, &mut task); // 0 runs again: 8 stored
        visit(9, &mut table, &mut st, &mut task); // 0 stored; 1, the oldest, dropped
        assert!(table.get(1).is_none() && table.get(0).is_some() && table.get(8).is_some());
    }

    #[test]
    fn signatures_compare_within_the_tolerance() {
        let s = |samples, mean: f64, rms: f64| Signature { samples, mean, rms };
        let a = s(1000, 0.02, 0.03);
        assert!(a.matches(&s(1005, 0.0202, 0.0301)));
        assert!(!a.matches(&s(1020, 0.02, 0.03)));
        assert!(!a.matches(&s(1000, 0.021, 0.03)));
        assert!(!a.matches(&s(1000, 0.02, 0.0305)));
        // a motion that does not move matches itself
        assert!(s(10, 0.0, 0.0).matches(&s(10, 0.0, 0.0)));
    }

    #[test]
    fn rejects_bad_thresholds() {
        assert_eq!(
            SupervisorConfig::Literal { delta: 0.0f64 }.try_build(),
            Err(Error::NonPositive("supervisor.delta"))
        );
        let s = |enter, leave| SupervisorConfig::Settling { enter, leave }.try_build();
        assert_eq!(s(0.0f64, 0.2), Err(Error::NonPositive("supervisor.enter")));
        assert_eq!(
            s(1.0, 0.2),
            Err(Error::OutOfRange("supervisor.enter: outside (0, 1)"))
        );
        assert_eq!(s(0.05, f64::NAN), Err(Error::NonFinite("supervisor.leave")));
        assert_eq!(s(0.05, -1.0), Err(Error::NonPositive("supervisor.leave")));
    }
}
