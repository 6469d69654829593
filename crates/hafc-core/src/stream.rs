//! Streamed setpoints: the axis driven by a motion controller, one setpoint
//! per cycle, through a look-ahead buffer.
//!
//! A drive on a fieldbus (CiA 402 cyclic synchronous position, as on
//! EtherCAT or CANopen) receives a position setpoint every cycle, optionally
//! with velocity and torque offsets. [`Stream`] takes those setpoints
//! ([`Stream::push`], one per cycle) and hands the axis one [`Motion`] per
//! cycle ([`Stream::next`], executed by [`crate::Axis::step_motion`]).
//!
//! # The look-ahead is a delay
//! A setpoint is executed `depth` cycles after it arrives ([`StreamConfig`]),
//! so that when it executes the buffer holds the `depth` setpoints that follow
//! it: the future of the motion, which the anticipating load compensation
//! reads [`crate::Compensator::lead_samples`] ahead (about 90 samples at
//! 1 kHz with the default 3 Hz filter of F1). The motion controller must
//! account for that delay (send each setpoint `depth` cycles early, or shift
//! its own timing by `depth dt`); at start-up it may send the first `depth`
//! setpoints at once, before the first cycle. Until `depth + 1` setpoints have
//! arrived the axis holds at rest at the first one (or at the position it was
//! built with), flagged [`StreamFlags::holding`].
//!
//! With a `depth` shorter than the lead (a controller that cannot send
//! early: `depth = 0`), the anticipating form has no future to read: the
//! axis is built with the paper's form of (28)-(29) instead
//! ([`crate::load_compensation::LoadForm::Paper`]) and every sample says so
//! in [`StreamFlags::paper_form`].
//!
//! # Derivatives not sent
//! The compensator needs `th_ld` through its fourth derivative (F1 (10) and
//! F2 (9)). Each derivative a setpoint does not carry is derived from the
//! positions by a central difference, of step `D = h dt` (`h` =
//! [`StreamConfig::derivative_step`] samples) for the velocity and the
//! acceleration and of step `2D` for the jerk and the snap:
//!
//! ```text
//! v = (x(+D) - x(-D)) / (2 D)            a = (x(+D) - 2 x(0) + x(-D)) / D^2
//! j = (x(+2E) - 2 x(+E) + 2 x(-E) - x(-2E)) / (2 E^3)
//! s = (x(+2E) - 4 x(+E) + 6 x(0) - 4 x(-E) + x(-2E)) / E^4,   E = 2 D
//! ```
//!
//! exact for polynomials up to the derivative's order plus one, zero-lag
//! (the future is in the buffer), and evaluated on the differences to the
//! centre sample, so that an `f32` build loses nothing to the absolute
//! position. Positions off by at most `q` (an encoder count, the rounding
//! of `f32`) give errors of at most `q / D` on the velocity, `4 q / D^2` on
//! the acceleration, `3 q / (8 D^3)` on the jerk and `q / D^4` on the snap,
//! where differences of neighbouring samples would give `q / dt` ...
//! `16 q / dt^4` (at `h = 8`, 65,536 times less on the snap). The price is
//! smoothing: a derivative that changes within `2 D` (`4 D` for jerk and
//! snap) is averaged over that span. Where the buffer holds fewer setpoints
//! ahead than a stencil reaches (`depth < 4h`, or a stream that stalled),
//! the newest stencil that fits is used, so that derivative lags by the
//! missing samples; before the first setpoint the motion is taken at rest.
//!
//! # Tasks and executions
//! A setpoint names its task ([`Setpoint::task`], `None` for a motion that
//! never repeats) and marks the first sample of an execution
//! ([`Setpoint::starts`]). An execution ends at the sample before the next
//! one starts, or the task changes: the buffer sees that one setpoint ahead,
//! so the supervisor decides after the last sample as with the axis's own
//! task (at `depth = 0`, at the next execution's first sample).
//!
//! # Bad or missing setpoints
//! A setpoint with a non-finite value is refused with an [`Error`] naming
//! the field, and a lost frame is reported with [`Stream::missed`]; both are
//! replaced by the linear extrapolation of the last two positions (no
//! derivatives, so they are derived), so that the buffer keeps its timing,
//! and counted in [`StreamState::substituted`]. A setpoint that would
//! overwrite the samples the derivatives still need (more than
//! `capacity - 4h` waiting) is refused with `"stream: full"`. When no
//! setpoint is waiting at all, the axis holds the last position at rest
//! ([`StreamFlags::holding`]).

use crate::axis::Motion;
use crate::compensator::Schemes;
use crate::error::Error;
use crate::load_compensation::LoadForm;
use crate::reference::LoadReference;
use crate::supervisor::TaskId;
use crate::{Axis, AxisConfig, Real};

/// The look-ahead buffer's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StreamConfig {
    /// Cycles between a setpoint's arrival and its execution (the preview
    /// the compensator gets); at least [`crate::Compensator::lead_samples`]
    /// for the anticipating load compensation, and `4 derivative_step` for
    /// zero-lag derivatives.
    pub depth: u32,
    /// Step `h` of the central differences that derive what a setpoint does
    /// not carry, samples, at least 1 (`2h` for the jerk and the snap; see
    /// the [module documentation](self)).
    pub derivative_step: u32,
}

impl StreamConfig {
    /// The recommended buffer for an axis whose lead is `lead` samples
    /// ([`crate::Compensator::lead_samples`]) at sample time `dt`: `h` = 8 ms
    /// in samples (at least 1), and as depth the lead plus `h` (at least
    /// `4h`), so that the velocity the preview reads is zero-lag also where
    /// it is derived from positions.
    pub fn recommended<T: Real>(lead: u32, dt: T) -> Self {
        let h = (T::of(0.008) / dt).round().count().unwrap_or(1).max(1);
        StreamConfig {
            depth: lead.saturating_add(h).max(4 * h),
            derivative_step: h,
        }
    }

    /// Samples of the past the derivatives reach back, `4h`.
    fn reach(&self) -> u32 {
        self.derivative_step.saturating_mul(4)
    }

    /// The buffer capacity this configuration needs: `depth + 4h + 1`
    /// setpoints (the future, the one executing, and the past the
    /// derivatives use); a larger one absorbs setpoints that arrive early.
    pub fn capacity(&self) -> u32 {
        self.depth.saturating_add(self.reach()).saturating_add(1)
    }
}

/// One setpoint from the motion controller, load side.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Setpoint<T> {
    /// Position `th_ld`, rad.
    pub position: T,
    /// Velocity, rad/s, if sent (else derived).
    pub velocity: Option<T>,
    /// Acceleration, rad/s^2, if sent (else derived).
    pub acceleration: Option<T>,
    /// Jerk, rad/s^3, if sent (else derived).
    pub jerk: Option<T>,
    /// Snap, rad/s^4, if sent (else derived).
    pub snap: Option<T>,
    /// Torque feed-forward, N m, motor side (0 if none).
    pub torque: T,
    /// The task it belongs to (`None`: a motion that never repeats).
    pub task: Option<TaskId>,
    /// The first setpoint of an execution.
    pub starts: bool,
}

impl<T: Real> Setpoint<T> {
    /// A position alone, of no task.
    pub fn position(position: T) -> Self {
        Setpoint {
            position,
            ..Default::default()
        }
    }

    /// Every derivative given (a planner that has them), of no task.
    pub fn from_reference(r: &LoadReference<T>) -> Self {
        Setpoint {
            position: r.theta,
            velocity: Some(r.velocity),
            acceleration: Some(r.acceleration),
            jerk: Some(r.jerk),
            snap: Some(r.snap),
            ..Default::default()
        }
    }

    /// The same setpoint of task `task`, `starts` marking an execution's
    /// first sample.
    pub fn of_task(mut self, task: Option<TaskId>, starts: bool) -> Self {
        self.task = task;
        self.starts = starts;
        self
    }

    /// The first non-finite field's name.
    fn invalid(&self) -> Option<&'static str> {
        let opt = |x: Option<T>| x.is_some_and(|v| !v.finite());
        if !self.position.finite() {
            Some("setpoint.position")
        } else if opt(self.velocity) {
            Some("setpoint.velocity")
        } else if opt(self.acceleration) {
            Some("setpoint.acceleration")
        } else if opt(self.jerk) {
            Some("setpoint.jerk")
        } else if opt(self.snap) {
            Some("setpoint.snap")
        } else if !self.torque.finite() {
            Some("setpoint.torque")
        } else {
            None
        }
    }
}

/// Conditions of one streamed sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StreamFlags {
    /// The look-ahead is shorter than the lead: the paper's form of the load
    /// compensation runs (the same for every sample of a stream).
    pub paper_form: bool,
    /// Fewer setpoints were waiting than the lead (a stall, or the end of
    /// the stream): the preview is shorter.
    pub short: bool,
    /// Nothing to execute (filling at start-up, or starved): at rest at the
    /// last position.
    pub holding: bool,
}

/// A validated look-ahead buffer of capacity `N` setpoints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stream<T, const N: usize> {
    depth: u32,
    h: u32,
    lead: u32,
    paper_form: bool,
    /// `1/(2D), 1/D^2, 1/(2E^3), 1/E^4` with `E = 2D`.
    scale: [T; 4],
}

/// What a stream holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamState<T, const N: usize> {
    ring: [Setpoint<T>; N],
    /// Setpoints received (the index of the next one).
    pub received: u32,
    /// Setpoints executed (the index of the next one to execute).
    pub executed: u32,
    /// Execution has begun (`depth + 1` setpoints arrived).
    pub started: bool,
    /// Position held while nothing executes, rad.
    pub hold: T,
    /// The task of the last executed setpoint.
    pub task: Option<TaskId>,
    /// Setpoints refused or missed and replaced by extrapolation.
    pub substituted: u32,
}

impl<T: Real> AxisConfig<T> {
    /// [`Self::try_build_for`] for setpoints streamed through a look-ahead
    /// buffer of capacity `N`: the axis and its stream. With `depth` below
    /// the lead the axis runs the paper's form of the load compensation
    /// ([`StreamFlags::paper_form`]).
    ///
    /// # Errors
    /// The axis's errors; `"stream.derivative_step: must be at least 1"`;
    /// `"stream.depth: capacity below depth + 4 derivative_step + 1"`.
    pub fn try_build_streamed<S: Schemes, const N: usize>(
        &self,
        stream: &StreamConfig,
    ) -> Result<(Axis<T, S>, Stream<T, N>), Error> {
        let axis = self.try_build_for::<S>()?;
        if stream.derivative_step == 0 {
            return Err(Error::OutOfRange(
                "stream.derivative_step: must be at least 1",
            ));
        }
        if stream.capacity() as usize > N {
            return Err(Error::OutOfRange(
                "stream.depth: capacity below depth + 4 derivative_step + 1",
            ));
        }
        let lead = axis.compensator().lead_samples();
        let paper_form = stream.depth < lead;
        let axis = if paper_form {
            axis.with_load_form(LoadForm::Paper)
        } else {
            axis
        };
        let d = T::of_u32(stream.derivative_step) * axis.compensator().dt();
        let two = T::of(2.0);
        let e = two * d;
        Ok((
            axis,
            Stream {
                depth: stream.depth,
                h: stream.derivative_step,
                lead: if paper_form { 0 } else { lead },
                paper_form,
                scale: [
                    T::one() / (two * d),
                    T::one() / (d * d),
                    T::one() / (two * e * e * e),
                    T::one() / (e * e * e * e),
                ],
            },
        ))
    }

    /// [`Self::try_build_streamed`] with the recommended stream for this
    /// axis ([`StreamConfig::recommended`]: the depth its look-ahead needs
    /// plus 8 ms, and the recommended derivative step), resolved here from
    /// the axis' own lead ([`Stream::config`] gives it back). Errors as
    /// `try_build_streamed`'s.
    pub fn try_build_recommended_stream<S: Schemes, const N: usize>(
        &self,
    ) -> Result<(Axis<T, S>, Stream<T, N>), Error> {
        let lead = self.try_build_for::<S>()?.compensator().lead_samples();
        self.try_build_streamed::<S, N>(&StreamConfig::recommended(lead, self.compensator.dt))
    }
}

impl<T: Real, const N: usize> Stream<T, N> {
    /// Cycles between arrival and execution.
    pub fn depth(&self) -> u32 {
        self.depth
    }

    /// The configuration it was built from.
    pub fn config(&self) -> StreamConfig {
        StreamConfig {
            depth: self.depth,
            derivative_step: self.h,
        }
    }

    /// The preview the compensator gets, samples (0 in the paper's form).
    pub fn lead(&self) -> u32 {
        self.lead
    }

    /// An empty buffer, the axis at rest at load angle `position` (rad).
    pub fn state(&self, position: T) -> StreamState<T, N> {
        StreamState {
            ring: [Setpoint::position(position); N],
            received: 0,
            executed: 0,
            started: false,
            hold: position,
            task: None,
            substituted: 0,
        }
    }

    /// Setpoints waiting (received, not executed).
    pub fn waiting(&self, st: &StreamState<T, N>) -> u32 {
        st.received.wrapping_sub(st.executed)
    }

    /// Takes the controller's setpoint of this cycle.
    ///
    /// # Errors
    /// `"stream: full"` when more than `N - 4h` setpoints wait (the setpoint
    /// is dropped); a non-finite field's name (`"setpoint.velocity"`), the
    /// setpoint then replaced by an extrapolation.
    pub fn push(&self, st: &mut StreamState<T, N>, sp: &Setpoint<T>) -> Result<(), Error> {
        if self.waiting(st) as usize + 4 * self.h as usize >= N {
            return Err(Error::OutOfRange("stream: full"));
        }
        if let Some(field) = sp.invalid() {
            self.missed(st);
            return Err(Error::NonFinite(field));
        }
        self.insert(st, *sp);
        Ok(())
    }

    /// A cycle without a setpoint (a lost frame): the extrapolation of the
    /// last two positions takes its place.
    pub fn missed(&self, st: &mut StreamState<T, N>) {
        if self.waiting(st) as usize + 4 * self.h as usize >= N {
            return;
        }
        let sp = match st.received {
            0 => Setpoint::position(st.hold),
            1 => self.at(st, 0),
            n => {
                let last = self.at(st, n - 1);
                let before = self.at(st, n - 2);
                Setpoint {
                    position: last.position + (last.position - before.position),
                    torque: last.torque,
                    task: last.task,
                    ..Default::default()
                }
            }
        };
        st.substituted = st.substituted.saturating_add(1);
        self.insert(st, sp);
    }

    fn insert(&self, st: &mut StreamState<T, N>, sp: Setpoint<T>) {
        st.ring[st.received as usize % N] = sp;
        st.received = st.received.wrapping_add(1);
    }

    /// The setpoint of index `i`, clamped to those received (before the
    /// first: at rest at it).
    fn at(&self, st: &StreamState<T, N>, i: u32) -> Setpoint<T> {
        let i = i.min(st.received.saturating_sub(1));
        st.ring[i as usize % N]
    }

    /// Position of index `i` (signed, clamped to what was received).
    fn x(&self, st: &StreamState<T, N>, i: i64) -> T {
        let last = i64::from(st.received.saturating_sub(1));
        self.at(st, i.clamp(0, last) as u32).position
    }

    /// The central differences of orders `1, 2` (step `h`) or `3, 4` (step
    /// `2h`, `high`) of the newest stencil that fits around index `i`.
    fn differences(&self, st: &StreamState<T, N>, i: u32, high: bool) -> [T; 2] {
        let h = i64::from(self.h) << u32::from(high);
        let newest = i64::from(st.received) - 1;
        let c = i64::from(i).min(newest - if high { 2 * h } else { h });
        // differences to the centre: the absolute position cancels exactly
        let x0 = self.x(st, c);
        let x = |o: i64| self.x(st, c + o) - x0;
        let (p, m) = (x(h), x(-h));
        if high {
            let (p2, m2) = (x(2 * h), x(-2 * h));
            [
                (p2 - m2 - T::of(2.0) * (p - m)) * self.scale[2],
                (p2 + m2 - T::of(4.0) * (p + m)) * self.scale[3],
            ]
        } else {
            [(p - m) * self.scale[0], (p + m) * self.scale[1]]
        }
    }

    /// The reference at index `i`: the setpoint's derivatives, and the
    /// central differences of those it does not carry.
    fn reference(&self, st: &StreamState<T, N>, i: u32) -> LoadReference<T> {
        let sp = self.at(st, i);
        let low = match (sp.velocity, sp.acceleration) {
            (Some(v), Some(a)) => [v, a],
            (v, a) => {
                let d = self.differences(st, i, false);
                [v.unwrap_or(d[0]), a.unwrap_or(d[1])]
            }
        };
        let high = match (sp.jerk, sp.snap) {
            (Some(j), Some(s)) => [j, s],
            (j, s) => {
                let d = self.differences(st, i, true);
                [j.unwrap_or(d[0]), s.unwrap_or(d[1])]
            }
        };
        LoadReference {
            theta: sp.position,
            velocity: low[0],
            acceleration: low[1],
            jerk: high[0],
            snap: high[1],
        }
    }

    /// The velocity at index `i` (the setpoint's, or derived).
    fn velocity(&self, st: &StreamState<T, N>, i: u32) -> T {
        match self.at(st, i).velocity {
            Some(v) => v,
            None => {
                let h = i64::from(self.h);
                let c = i64::from(i).min(i64::from(st.received) - 1 - h);
                (self.x(st, c + h) - self.x(st, c - h)) * self.scale[0]
            }
        }
    }

    /// The motion of this cycle, and its conditions.
    pub fn next(&self, st: &mut StreamState<T, N>) -> (Motion<T>, StreamFlags) {
        let mut flags = StreamFlags {
            paper_form: self.paper_form,
            ..StreamFlags::default()
        };
        let waiting = self.waiting(st);
        if !st.started && waiting > self.depth {
            st.started = true;
        }
        if !st.started || waiting == 0 {
            flags.holding = true;
            if st.started {
                flags.short = self.lead > 0;
            }
            let motion = Motion {
                reference: LoadReference::at_rest(st.hold),
                velocity_ahead: (self.lead > 0).then(T::zero),
                task: if st.started { st.task } else { None },
                ..Motion::default()
            };
            return (motion, flags);
        }
        let i = st.executed;
        let sp = self.at(st, i);
        let reference = self.reference(st, i);
        let velocity_ahead = (self.lead > 0).then(|| {
            let newest = st.received - 1;
            let ahead = i.saturating_add(self.lead);
            flags.short = ahead > newest;
            self.velocity(st, ahead.min(newest))
        });
        let ends = waiting > 1 && {
            let next = self.at(st, i + 1);
            next.starts || next.task != sp.task
        };
        st.executed = i.wrapping_add(1);
        st.hold = sp.position;
        st.task = sp.task;
        let motion = Motion {
            reference,
            velocity_ahead,
            torque_feedforward: sp.torque,
            joint_torque: None,
            task: sp.task,
            starts: sp.starts,
            ends,
        };
        (motion, flags)
    }
}

#[cfg(test)]
mod tests;
