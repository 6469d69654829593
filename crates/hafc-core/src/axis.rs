//! One joint's controller, sample by sample: the desired motion, the load
//! estimator ([`crate::estimator`]) and the compensator
//! ([`crate::compensator`]), wired as a drive runs them.
//!
//! The desired motion of a sample is a [`Motion`]: the load reference, the
//! load velocity a lead ahead, a torque feed-forward, the task it belongs to
//! and whether it starts or ends an execution. It comes from one of two
//! sources, both executed by [`Axis::step_motion`]:
//! - the axis's own repeated task ([`Axis::step`], [`Axis::motion`]): the
//!   snap-limited forward-and-back task of the configuration, task 0, each
//!   execution `round(period / dt)` samples;
//! - setpoints streamed by a motion controller through a look-ahead buffer
//!   ([`crate::stream`]).
//!
//! # One sample
//! 0. Where the motion starts an execution or changes task, the execution in
//!    progress is ended (if the source could not say so at its last sample)
//!    and the compensator switches task ([`Compensator::begin_task`]).
//! 1. The reference `th_ld` of the motion.
//! 2. The accelerometer pair is decoded into `th_l''` (and, where the motion
//!    plane contains gravity, the absolute load angle).
//!    The pair is tested for plausibility first: where the motion plane
//!    contains gravity, the half-sum's magnitude must lie within
//!    [`GRAVITY_TOLERANCE`] of standard gravity (a dropout reads 0, a
//!    saturated axis clips gravity); and while the load moves, readings
//!    that repeat bit for bit for [`STUCK_SAMPLES`] samples are a sensor
//!    that stopped updating (stuck from then on while they repeat, at rest
//!    too: readings frozen mid-motion are not taken at the next dwell). An
//!    implausible pair is gated: the estimator predicts with the
//!    reference's acceleration instead and takes no gravity angle from it
//!    ([`EstimatorOutput::gated`]).
//! 3. The estimator updates `thhat_l`. Its friction direction `s` is the sign
//!    of the previous sample's load-rate estimate while that exceeds
//!    [`AxisConfig::sliding_speed`] in magnitude, and `0` below it, where
//!    stiction holds an unknown deflection.
//! 4. The compensator runs on `th_m`, the reference, the decoded `th_l''`
//!    (the reference's where the pair is gated, so that an implausible pair
//!    reaches F2 no more than the estimator under
//!    [`crate::LoadAcceleration::Measured`]),
//!    `thhat_l` (or a load angle supplied in [`Sensors::theta_l`]) and, for
//!    the anticipating load compensation, the motion's load velocity
//!    [`Compensator::lead_time`] ahead (the own task's wraps into its next
//!    execution).
//! 5. After the last sample of an execution, the supervisor's decision
//!    ([`Compensator::end_execution`]) is taken and reported.
//!
//! Non-finite sensor values are handled by the blocks themselves: the
//! estimator skips the affected update and the compensator ignores or rejects
//! the sample as its documentation says.

use crate::compensator::{
    AnyScheme, Compensator, CompensatorConfig, CompensatorState, Input, Output, Schemes,
    SnapshotKey, SNAPSHOT_BYTES,
};
use crate::error::{check, Error};
use crate::estimator::{
    AccelerometerPair, Estimator, EstimatorConfig, EstimatorInput, EstimatorOutput, EstimatorState,
    PairReading,
};
use crate::reference::LoadReference;
use crate::supervisor::{TaskId, Transition};
use crate::trajectory::{Task, TaskConfig};
use crate::Real;

/// Relative deviation of the accelerometer pair's gravity magnitude from
/// standard gravity beyond which the pair is implausible (5 %: a MEMS
/// accelerometer's offset and scale errors are a fraction of it; a dropout,
/// a clipped axis or a gross fault are far outside).
pub const GRAVITY_TOLERANCE: f64 = 0.05;

/// Samples in a row of identical accelerometer readings, while the load
/// moves, that make the pair a stuck sensor.
pub const STUCK_SAMPLES: u16 = 3;

/// Standard gravity, m/s^2.
const G0: f64 = 9.806_65;

/// Everything one joint's controller needs.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core::axis))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct AxisConfig<T> {
    /// The compensator; its sample time is the axis's.
    pub compensator: CompensatorConfig<T>,
    /// The load estimator.
    pub estimator: EstimatorConfig<T>,
    /// The repeated task.
    pub task: TaskConfig<T>,
    /// Distance of the accelerometers from the axis, m, positive.
    pub accel_radius: T,
    /// Load-rate estimate, rad/s (`>= 0`), above which the load is taken to
    /// slide (friction direction known).
    pub sliding_speed: T,
    /// The motion plane contains gravity: the accelerometers' half-sum gives
    /// the absolute load angle to the estimator.
    pub gravity_in_plane: bool,
}

/// Validated axis: the built blocks and the task's length in samples. `S`:
/// the schemes its compensator's code contains ([`Schemes`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis<T, S: Schemes = AnyScheme> {
    compensator: Compensator<T, S>,
    estimator: Estimator<T>,
    pair: AccelerometerPair<T>,
    task: Task<T>,
    sliding_speed: T,
    gravity_in_plane: bool,
    samples: u32,
    lead: u32,
}

/// State of an axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisState<T> {
    /// Compensator.
    pub compensator: CompensatorState<T>,
    /// Load estimator.
    pub estimator: EstimatorState<T>,
    /// Load-rate estimate of the last sample, rad/s.
    pub omega_l_hat: T,
    /// Index of the next sample within the execution.
    pub sample: u32,
    /// The last accelerometer readings `[+r x, +r y, -r x, -r y]`, m/s^2,
    /// and the samples in a row they repeated (the stuck test).
    pub accel_last: ([T; 4], u16),
}

/// Measurements of one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sensors<T> {
    /// Motor encoder angle `th_m`, rad (motor side).
    pub theta_m: T,
    /// Load gyroscope rate, rad/s.
    pub gyro: T,
    /// Specific force `[x, y]` of the accelerometer at `+r`, m/s^2.
    pub accel_plus: [T; 2],
    /// Specific force `[x, y]` of the accelerometer at `-r`, m/s^2.
    pub accel_minus: [T; 2],
    /// A load angle measured directly (a load encoder, or a simulation's
    /// true angle), rad: replaces the estimate in (29) when present.
    pub theta_l: Option<T>,
}

impl Sensors<f32> {
    /// Bytes of one recorded sample ([`Sensors::to_record`]).
    pub const RECORD_BYTES: usize = 24;

    /// The sample as a recorded input sequence stores it (the host's
    /// recording, the firmware's replay): `theta_m`, `gyro`, `accel_plus`,
    /// `accel_minus` as little-endian `f32`; `theta_l` is not recorded.
    pub fn to_record(&self) -> [u8; Self::RECORD_BYTES] {
        let mut b = [0u8; Self::RECORD_BYTES];
        let words = [
            self.theta_m,
            self.gyro,
            self.accel_plus[0],
            self.accel_plus[1],
            self.accel_minus[0],
            self.accel_minus[1],
        ];
        for (chunk, w) in b.chunks_exact_mut(4).zip(words) {
            chunk.copy_from_slice(&w.to_le_bytes());
        }
        b
    }

    /// The sample of a record of [`Sensors::to_record`].
    pub fn from_record(b: &[u8; Self::RECORD_BYTES]) -> Self {
        let w = |k: usize| f32::from_le_bytes([b[4 * k], b[4 * k + 1], b[4 * k + 2], b[4 * k + 3]]);
        Sensors {
            theta_m: w(0),
            gyro: w(1),
            accel_plus: [w(2), w(3)],
            accel_minus: [w(4), w(5)],
            theta_l: None,
        }
    }
}

/// The desired motion of one sample, from the axis's own task
/// ([`Axis::motion`]) or a setpoint stream ([`crate::stream`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion<T> {
    /// The load reference.
    pub reference: LoadReference<T>,
    /// The desired load velocity [`Compensator::lead_time`] ahead, rad/s
    /// (`None`: no preview).
    pub velocity_ahead: Option<T>,
    /// Torque feed-forward from the motion controller, N m, motor side
    /// ([`Input::torque_feedforward`]).
    pub torque_feedforward: T,
    /// The joint torque the motion needs with its first two derivatives,
    /// N m, load side (an arm's rigid-body torque,
    /// [`Input::joint_torque`]): with the extensions, it replaces the joint's
    /// own load model in F1, F2 and the estimator's joint model.
    pub joint_torque: Option<[T; 3]>,
    /// The task the sample belongs to (`None`: a motion without one).
    pub task: Option<TaskId>,
    /// The first sample of an execution.
    pub starts: bool,
    /// The last sample of an execution (`false` where the source does not
    /// know yet: the execution then ends when the next one starts).
    pub ends: bool,
}

/// Every result of one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisOutput<T> {
    /// The task's reference at this sample.
    pub reference: LoadReference<T>,
    /// The decoded accelerometer pair.
    pub accel: PairReading<T>,
    /// The load estimator's results.
    pub estimate: EstimatorOutput<T>,
    /// The load angle given to the compensator, rad.
    pub theta_l_hat: T,
    /// The load velocity ahead given to the compensator, rad/s.
    pub load_velocity_ahead: Option<T>,
    /// The compensator's results; `compensator.u` is the torque command.
    pub compensator: Output<T>,
    /// The supervisor's decision on the execution that ended at this
    /// sample (after its last sample, or before the first of the next).
    pub end: Option<Transition<T>>,
}

impl<T: Real> AxisConfig<T> {
    /// Validates and builds every block at the compensator's sample time.
    ///
    /// # Errors
    /// The first block's [`Error`]; `"task.period < dt"` or
    /// `"task.period / dt > u32::MAX"` when the task is not a usable number
    /// of samples.
    pub fn try_build(&self) -> Result<Axis<T>, Error> {
        self.try_build_for::<AnyScheme>()
    }

    /// [`Self::try_build`] for a build that contains the schemes `S` only
    /// ([`CompensatorConfig::try_build_for`]): a Hybrid drive's firmware
    /// builds `try_build_for::<HybridOnly>()`.
    ///
    /// [`HybridOnly`]: crate::compensator::HybridOnly
    pub fn try_build_for<S: Schemes>(&self) -> Result<Axis<T, S>, Error> {
        let compensator = self.compensator.try_build_for::<S>()?;
        let task = self.task.try_build()?;
        let dt = compensator.dt();
        if task.period() < dt {
            return Err(Error::OutOfRange("task.period < dt"));
        }
        let Some(samples) = (task.period() / dt).round().count() else {
            return Err(Error::OutOfRange("task.period / dt > u32::MAX"));
        };
        let estimator = self.estimator.try_build(dt, compensator.joint())?;
        if !S::EXTENSIONS && estimator.offsets_from_start() {
            return Err(Error::OutOfRange(
                "estimator.accel_offset_std: not in this build (from the start)",
            ));
        }
        Ok(Axis {
            compensator,
            estimator,
            pair: AccelerometerPair::try_new(self.accel_radius)?,
            task,
            sliding_speed: check::non_negative(self.sliding_speed, "axis.sliding_speed")?,
            gravity_in_plane: self.gravity_in_plane,
            samples,
            lead: compensator.lead_samples(),
        })
    }
}

impl<T: Real, S: Schemes> Axis<T, S> {
    /// Samples in one execution of the task: `round(period / dt)`.
    pub fn samples_per_execution(&self) -> u32 {
        self.samples
    }

    /// What the drive has learned ([`Compensator::learned`]).
    pub fn learned(&self, st: &AxisState<T>) -> crate::compensator::Learned<T> {
        self.compensator().learned(&st.compensator)
    }

    /// The compensator.
    pub fn compensator(&self) -> &Compensator<T, S> {
        &self.compensator
    }

    /// The load estimator.
    pub fn estimator(&self) -> &Estimator<T> {
        &self.estimator
    }

    /// The same axis with the load compensation's form `form`.
    pub(crate) fn with_load_form(mut self, form: crate::load_compensation::LoadForm) -> Self {
        self.compensator = self.compensator.with_load_form(form);
        self.lead = self.compensator.lead_samples();
        self
    }

    /// The task.
    pub fn task(&self) -> &Task<T> {
        &self.task
    }

    /// The state at start-up, at rest with the motor encoder at `theta_m`:
    /// the first execution's first sample comes next.
    pub fn state(&self, theta_m: T) -> AxisState<T> {
        AxisState {
            compensator: self.compensator.state(),
            estimator: self.estimator.state(theta_m),
            omega_l_hat: T::zero(),
            sample: 0,
            accel_last: ([T::zero(); 4], 0),
        }
    }

    /// The learned part of the state as a record for non-volatile memory
    /// ([`Compensator::snapshot`]; `key` from
    /// [`CompensatorConfig::snapshot_key`] of this axis's compensator).
    pub fn snapshot(&self, st: &AxisState<T>, key: &SnapshotKey) -> [u8; SNAPSHOT_BYTES] {
        self.compensator.snapshot(&st.compensator, key)
    }

    /// The state at start-up (at rest, the motor encoder at `theta_m`) with
    /// what `record` kept, if it is valid for `key`
    /// ([`Compensator::restore`]); the own task starts a new execution.
    ///
    /// # Errors
    /// Why the record is refused; the drive then starts from
    /// [`Self::state`].
    pub fn restore(
        &self,
        record: &[u8],
        key: &SnapshotKey,
        theta_m: T,
    ) -> Result<AxisState<T>, Error> {
        Ok(AxisState {
            compensator: self.compensator.restore(record, key)?,
            ..self.state(theta_m)
        })
    }

    /// Sets the torque limit in effect (derating); see
    /// [`Compensator::set_torque_limit`].
    pub fn set_torque_limit(&self, st: &mut AxisState<T>, limit: T) -> T {
        self.compensator
            .set_torque_limit(&mut st.compensator, limit)
    }

    /// Step 1: the task's reference at sample `sample` of an execution.
    #[inline]
    pub fn reference(&self, sample: u32) -> LoadReference<T> {
        self.task.sample(T::of_u32(sample) * self.compensator.dt())
    }

    /// Steps 2 and 3 up to the filter: the decoded accelerometer pair and
    /// the estimator's input, given the previous sample's load-rate estimate.
    #[inline]
    pub fn estimator_input(
        &self,
        omega_l_hat: T,
        sensors: &Sensors<T>,
    ) -> (PairReading<T>, EstimatorInput<T>) {
        let accel = self.pair.decode(sensors.accel_plus, sensors.accel_minus);
        let friction_direction = if omega_l_hat.abs() > self.sliding_speed {
            omega_l_hat.sgn()
        } else {
            T::zero()
        };
        let input = EstimatorInput {
            theta_m: sensors.theta_m,
            gyro: sensors.gyro,
            angular_acceleration: accel.angular_acceleration,
            friction_direction,
            gravity: self.gravity_in_plane.then_some(accel.gravity),
        };
        (accel, input)
    }

    /// The own task's motion at sample `sample` of an execution: task 0,
    /// the velocity [`Compensator::lead_samples`] ahead for the anticipating
    /// load compensation (into the next execution at the end, which starts
    /// after `samples_per_execution` samples).
    #[inline]
    pub fn motion(&self, sample: u32) -> Motion<T> {
        let dt = self.compensator.dt();
        let ahead = |k: u32| T::of_u32(k.checked_rem(self.samples).unwrap_or(0)) * dt;
        Motion {
            reference: self.task.sample(T::of_u32(sample) * dt),
            velocity_ahead: (self.lead > 0)
                .then(|| self.task.velocity(ahead(sample.saturating_add(self.lead)))),
            torque_feedforward: T::zero(),
            joint_torque: None,
            task: Some(0),
            starts: sample == 0,
            ends: sample.saturating_add(1) >= self.samples,
        }
    }

    /// Step 2's plausibility test of the accelerometer pair (see the
    /// [module documentation](self)); advances the stuck test's state.
    /// Non-finite readings are not implausible: the estimator skips them.
    #[inline]
    fn implausible(&self, st: &mut AxisState<T>, s: &Sensors<T>, accel: &PairReading<T>) -> bool {
        let [sx, sy] = accel.gravity;
        let m2 = sx * sx + sy * sy;
        // (non-finite when any of the four readings is)
        if !m2.finite() {
            return false;
        }
        let raw = [
            s.accel_plus[0],
            s.accel_plus[1],
            s.accel_minus[0],
            s.accel_minus[1],
        ];
        let (last, same) = &mut st.accel_last;
        let moving = st.omega_l_hat.abs() > self.sliding_speed;
        // repeats count while the load moves; at rest a run already stuck
        // goes on (readings frozen mid-motion are not taken at the dwell)
        // and a shorter one waits for the motion
        if raw != *last {
            *same = 0;
        } else if moving || *same + 1 >= STUCK_SAMPLES {
            *same = same.saturating_add(1);
        }
        *last = raw;
        let stuck = *same + 1 >= STUCK_SAMPLES;
        let off_gravity = self.gravity_in_plane && {
            let (lo, hi) = (
                T::of(G0 * (1.0 - GRAVITY_TOLERANCE)),
                T::of(G0 * (1.0 + GRAVITY_TOLERANCE)),
            );
            !(m2 >= lo * lo && m2 <= hi * hi)
        };
        stuck || off_gravity
    }

    /// One sample of the own task; see the [module documentation](self).
    /// The own task runs as whichever task the compensator is running (task
    /// 0 from [`Self::state`]): it never switches, and it ends each
    /// execution at its last sample. Inlined into its caller: a drive's
    /// interrupt reads the torque, and the outputs nobody reads are then not
    /// computed.
    #[inline(always)]
    pub fn step(&self, st: &mut AxisState<T>, sensors: &Sensors<T>) -> AxisOutput<T> {
        let motion = self.motion(st.sample);
        st.sample = if motion.ends { 0 } else { st.sample + 1 };
        self.execute(st, sensors, &motion, None)
    }

    /// One sample of the desired motion `motion`; see the
    /// [module documentation](self).
    pub fn step_motion(
        &self,
        st: &mut AxisState<T>,
        sensors: &Sensors<T>,
        motion: &Motion<T>,
    ) -> AxisOutput<T> {
        let c = &self.compensator;
        let mut end = None;
        if motion.starts || motion.task != st.compensator.task {
            if st.compensator.supervisor.samples > 0 {
                end = Some(c.end_execution(&mut st.compensator));
            }
            c.begin_task(&mut st.compensator, motion.task);
        }
        self.execute(st, sensors, motion, end)
    }

    /// Steps 1 to 5 of a sample whose execution and task are settled;
    /// `end`: the decision taken before it.
    #[inline(always)]
    fn execute(
        &self,
        st: &mut AxisState<T>,
        sensors: &Sensors<T>,
        motion: &Motion<T>,
        end: Option<Transition<T>>,
    ) -> AxisOutput<T> {
        let c = &self.compensator;
        let reference = motion.reference;
        let (accel, mut input) = self.estimator_input(st.omega_l_hat, sensors);
        let implausible = self.implausible(st, sensors, &accel);
        if implausible {
            input.angular_acceleration = reference.acceleration;
            input.gravity = None;
        }
        // the payload estimate's Jl, and the gravity torque's deflection, in
        // the encoder measurement (the joint's Jl and none without them): one
        // call, so that the filter's body is compiled once
        let known = if S::EXTENSIONS {
            motion.joint_torque.filter(|t| crate::all_finite(*t))
        } else {
            None
        };
        let (jl_over_kj, deflection) = if let Some(t) = known {
            // the motion's joint torque deflects the joint (method section
            // 12), in place of `Jl` times the measured acceleration
            (T::zero(), t[0] / c.joint().k_j())
        } else if S::EXTENSIONS && (c.payload().is_on() || c.payload().gravity().is_on()) {
            let inv_kj = T::one() / c.joint().k_j();
            (
                st.compensator.j_l_hat * inv_kj,
                c.gravity_torque(&st.compensator, reference.theta) * inv_kj,
            )
        } else {
            (c.joint().jl_over_kj(), T::zero())
        };
        let mut estimate = self.estimator.step_for(
            &mut st.estimator,
            &input,
            jl_over_kj,
            deflection,
            S::EXTENSIONS,
        );
        estimate.gated[2] = implausible;
        st.omega_l_hat = estimate.omega_l;
        let theta_l_hat = sensors.theta_l.unwrap_or(estimate.theta_l);
        let load_velocity_ahead = motion.velocity_ahead;
        // the compensator's output written in place (no copy of it)
        let mut out = AxisOutput {
            reference,
            accel,
            estimate,
            theta_l_hat,
            load_velocity_ahead,
            compensator: c.step_inline(
                &mut st.compensator,
                &Input {
                    theta_m: sensors.theta_m,
                    omega_m: None,
                    reference,
                    // the gated acceleration: the reference's where the pair
                    // is implausible
                    load_acceleration: Some(input.angular_acceleration),
                    theta_l_hat: Some(theta_l_hat),
                    load_velocity_ahead,
                    torque_feedforward: motion.torque_feedforward,
                    joint_torque: motion.joint_torque,
                },
            ),
            end,
        };
        if motion.ends {
            out.end = Some(c.end_execution(&mut st.compensator));
        }
        out
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::compensator::{tests::config as compensator, Scheme};
    use crate::estimator::Gain;
    use crate::trajectory::Limits;

    pub(crate) fn config<T: Real>() -> AxisConfig<T> {
        AxisConfig {
            compensator: compensator(Scheme::Hybrid),
            estimator: EstimatorConfig {
                gyro_noise: T::of(8.7e-4),
                gyro_bias_walk: T::of(1e-4),
                accel_noise: T::of(8.7e-4),
                encoder_resolution: T::of(3.1e-4),
                offset_walk: T::of(1e-6),
                gravity_angle_noise: T::of(4e-4),
                initial_std: [T::of(1e-3), T::of(1e-2), T::of(1e-2), T::of(1e-3)],
                accel_offset_std: [T::zero(); 3],
                accel_offset_walk: [T::zero(); 3],
                offsets_start: crate::estimator::OffsetStart::Always,
                gain: Gain::Full,
            },
            task: TaskConfig {
                start: T::zero(),
                target: T::of(0.05),
                limits: Limits {
                    velocity: T::of(0.5),
                    acceleration: T::of(20.0),
                    jerk: T::of(1e3),
                    snap: T::of(1e5),
                },
                dwell: T::of(0.02),
            },
            accel_radius: T::of(0.2),
            sliding_speed: T::of(0.05),
            gravity_in_plane: true,
        }
    }

    /// The load at rest at angle `th` (rad), as the sensors see it.
    pub(crate) fn at_rest<T: Real>(th: f64) -> Sensors<T> {
        let f = [T::of(9.81 * th.sin()), T::of(9.81 * th.cos())];
        Sensors {
            theta_m: T::of(80.0 * th),
            accel_plus: f,
            accel_minus: f,
            ..Default::default()
        }
    }

    fn executions_and_reference<T: Real>() {
        let axis = config::<T>().try_build().unwrap();
        let per = axis.samples_per_execution();
        let want = (axis.task().period() / axis.compensator().dt())
            .round()
            .to_f64();
        assert_eq!(f64::from(per), want);
        let mut st = axis.state(T::zero());
        let mut ends = 0;
        for i in 0..3 * per {
            let o = axis.step(&mut st, &at_rest(0.0));
            let t = T::of_u32(i % per) * axis.compensator().dt();
            assert_eq!(o.reference, axis.task().sample(t));
            if let Some(tr) = o.end {
                ends += 1;
                assert_eq!((i + 1) % per, 0);
                assert_eq!(tr.samples, per);
            }
        }
        assert_eq!(ends, 3);
        assert_eq!(st.sample, 0);
    }

    #[test]
    fn an_execution_ends_every_period_and_the_reference_follows_the_task() {
        executions_and_reference::<f32>();
        executions_and_reference::<f64>();
    }

    #[test]
    fn a_given_load_angle_replaces_the_estimate() {
        let axis = config::<f64>().try_build().unwrap();
        let mut st = axis.state(0.0);
        let mut s = at_rest(0.0);
        let o = axis.step(&mut st, &s);
        assert_eq!(o.theta_l_hat, o.estimate.theta_l);
        s.theta_l = Some(0.25);
        assert_eq!(axis.step(&mut st, &s).theta_l_hat, 0.25);
    }

    #[test]
    fn the_friction_direction_follows_the_estimated_load_rate() {
        let axis = config::<f64>().try_build().unwrap();
        let s = at_rest(0.0);
        for (w, want) in [(0.2, 1.0), (-0.2, -1.0), (0.04, 0.0), (-0.05, 0.0)] {
            assert_eq!(axis.estimator_input(w, &s).1.friction_direction, want);
        }
    }

    /// The load swinging `0.1 (1 - cos 2t)` rad from rest: its reference.
    fn swing(t: f64) -> LoadReference<f64> {
        LoadReference {
            theta: 0.1 * (1.0 - (2.0 * t).cos()),
            velocity: 0.2 * (2.0 * t).sin(),
            acceleration: 0.4 * (2.0 * t).cos(),
            jerk: -0.8 * (2.0 * t).sin(),
            snap: -1.6 * (2.0 * t).cos(),
        }
    }

    /// The swing as ideal sensors see it (rigid joint, `N = 80` as in the
    /// test configuration).
    fn swinging(t: f64) -> Sensors<f64> {
        let r = swing(t);
        let (th, w, a) = (r.theta, r.velocity, r.acceleration);
        let g = 9.81;
        let f = |r: f64| [-r * w * w + g * th.sin(), r * a + g * th.cos()];
        Sensors {
            theta_m: 80.0 * th,
            gyro: w,
            accel_plus: f(0.2),
            accel_minus: f(-0.2),
            theta_l: None,
        }
    }

    /// Runs the axis on `sensors(i)` for `n` samples; the largest load
    /// angle error and the samples each sensor was gated, over `window`.
    fn gated_run(
        n: usize,
        window: core::ops::Range<usize>,
        sensors: impl Fn(usize) -> Sensors<f64>,
    ) -> (f64, [u32; 4]) {
        let axis = config::<f64>().try_build().unwrap();
        let mut st = axis.state(0.0);
        let (mut err, mut gated) = (0.0f64, [0u32; 4]);
        for i in 0..n {
            let s = sensors(i);
            let motion = Motion {
                reference: swing(i as f64 * 1e-3),
                task: Some(0),
                ..Motion::default()
            };
            let o = axis.step_motion(&mut st, &s, &motion);
            if window.contains(&i) {
                let truth = swinging(i as f64 * 1e-3).theta_m / 80.0;
                err = err.max((o.theta_l_hat - truth).abs());
                for (g, x) in gated.iter_mut().zip(o.estimate.gated) {
                    *g += u32::from(x);
                }
            }
        }
        (err, gated)
    }

    /// With the measured load acceleration in F2, what a gated pair reads
    /// does not reach the torque: the compensator takes the reference's
    /// acceleration in its place, as the estimator does.
    #[test]
    fn a_gated_pair_does_not_reach_the_torque() {
        let mut cfg = config::<f64>();
        cfg.compensator.load_acceleration = crate::LoadAcceleration::Measured;
        let axis = cfg.try_build().unwrap();
        let t = |i: usize| i as f64 * 1e-3;
        let (mut a, mut b) = (axis.state(0.0), axis.state(0.0));
        let mut gated = 0;
        for i in 0..1500 {
            let (mut sa, mut sb) = (swinging(t(i)), swinging(t(i)));
            if i >= 1000 {
                // both pairs implausible (no gravity in the half-sum), one
                // of them decoding to 25 rad/s^2
                sa.accel_plus = [0.0; 2];
                sa.accel_minus = [0.0; 2];
                sb.accel_plus = [0.0, 5.0];
                sb.accel_minus = [0.0, -5.0];
            }
            let motion = Motion {
                reference: swing(t(i)),
                task: Some(0),
                ..Motion::default()
            };
            let oa = axis.step_motion(&mut a, &sa, &motion);
            let ob = axis.step_motion(&mut b, &sb, &motion);
            gated += u32::from(oa.estimate.gated[2] && ob.estimate.gated[2]);
            assert_eq!(oa.compensator.u, ob.compensator.u, "sample {i}");
        }
        assert_eq!(gated, 500);
    }

    #[test]
    fn plausible_readings_are_never_gated() {
        let t = |i: usize| i as f64 * 1e-3;
        let (err, gated) = gated_run(6000, 0..6000, |i| swinging(t(i)));
        assert_eq!(gated, [0; 4], "good readings gated");
        assert!(err < 2e-4, "{err:e}");
    }

    #[test]
    fn a_gated_sensor_is_taken_again_when_it_recovers() {
        let t = |i: usize| i as f64 * 1e-3;
        // the gyro reads 0 for 2 s while the load swings (up to 0.2 rad/s)
        let dead_gyro = |i: usize| {
            let mut s = swinging(t(i));
            if (1000..3000).contains(&i) {
                s.gyro = 0.0;
            }
            s
        };
        let (_, during) = gated_run(3000, 1000..3000, dead_gyro);
        assert!(during[1] > 1000, "the dead gyro was believed: {during:?}");
        let (err, after) = gated_run(6000, 3100..6000, dead_gyro);
        assert_eq!(after[1], 0, "latched out after it recovered: {after:?}");
        assert!(err < 2e-4, "{err:e}");
        // both accelerometers stuck for 1 s, and zero for 0.5 s
        let bad_pair = |i: usize| {
            let mut s = swinging(t(i));
            if (1000..2000).contains(&i) {
                let held = swinging(1.0);
                s.accel_plus = held.accel_plus;
                s.accel_minus = held.accel_minus;
            }
            if (3000..3500).contains(&i) {
                s.accel_plus = [0.0; 2];
                s.accel_minus = [0.0; 2];
            }
            s
        };
        let (_, stuck) = gated_run(2000, 1000..2000, bad_pair);
        let (_, zero) = gated_run(3500, 3000..3500, bad_pair);
        // stuck from the third identical reading on, through the dwells too
        assert!(
            stuck[2] == 1000 - u32::from(STUCK_SAMPLES - 1) && zero[2] == 500,
            "{stuck:?} {zero:?}"
        );
        let (err, after) = gated_run(6000, 3600..6000, bad_pair);
        assert_eq!(after[2], 0, "{after:?}");
        assert!(err < 2e-4, "{err:e}");
    }

    #[test]
    fn non_finite_sensors_never_enter_the_state() {
        let axis = config::<f32>().try_build().unwrap();
        let mut st = axis.state(0.0);
        for _ in 0..20 {
            axis.step(&mut st, &at_rest(0.01));
        }
        let mut bad = at_rest(0.01);
        bad.gyro = f32::NAN;
        bad.accel_plus[1] = f32::INFINITY;
        let o = axis.step(&mut st, &bad);
        assert!(o.estimate.skipped[1] && o.estimate.skipped[2]);
        assert!(o.compensator.u.is_finite() && o.theta_l_hat.is_finite());
        bad.theta_m = f32::NAN;
        let o = axis.step(&mut st, &bad);
        assert!(o.compensator.flags.rejected && o.compensator.u == 0.0);
        let ok = |x: &f32| x.is_finite();
        assert!(st.estimator.x.iter().all(ok) && st.estimator.p.iter().all(ok));
    }

    #[test]
    fn bad_configurations_name_the_field() {
        let mut c = config::<f64>();
        c.sliding_speed = -1.0;
        assert_eq!(c.try_build(), Err(Error::Negative("axis.sliding_speed")));
        let mut c = config::<f64>();
        c.accel_radius = 0.0;
        assert_eq!(
            c.try_build(),
            Err(Error::NonPositive("accelerometers.radius"))
        );
        let mut c = config::<f64>();
        c.task.target = 1e-12;
        c.task.dwell = 0.0;
        assert_eq!(c.try_build(), Err(Error::OutOfRange("task.period < dt")));
        let mut c = config::<f64>();
        c.task.dwell = f64::NAN;
        assert_eq!(c.try_build(), Err(Error::NonFinite("trajectory.dwell")));
        // the offsets' stage is an extension: a Hybrid-only build refuses it
        // from the start, and takes it to start on a bias (holding a biased
        // angle out instead)
        let mut c = config::<f64>();
        c.estimator.accel_offset_std = [0.3, 0.05, 0.05];
        assert!(c.try_build().is_ok());
        assert_eq!(
            c.try_build_for::<crate::compensator::HybridOnly>().err(),
            Some(Error::OutOfRange(
                "estimator.accel_offset_std: not in this build (from the start)"
            ))
        );
        c.estimator.offsets_start = crate::estimator::OffsetStart::OnBias;
        assert!(c.try_build_for::<crate::compensator::HybridOnly>().is_ok());
        c.estimator.offsets_start = crate::estimator::OffsetStart::Always;
        c.estimator.accel_offset_std[2] = -1.0;
        assert_eq!(
            c.try_build().err(),
            Some(Error::Negative("estimator.accel_offset_std[2]"))
        );
    }
}
