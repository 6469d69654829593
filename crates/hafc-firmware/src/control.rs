//! The board-independent half of a drive's control interrupt: what the
//! integration guide of hafc-core (`crates/hafc-core/README.md`) asks the
//! firmware to do around [`Axis::step`], written once for every board.
//!
//! A board supplies three things and calls [`ControlLoop::sample`] from its
//! timer interrupt:
//! - the motor encoder's raw counter (a timer in encoder mode, 16 or 32
//!   bits, wrapping), which [`Encoder`] unwraps into an angle;
//! - the load-side gyroscope and accelerometer pair, behind [`Imu`];
//! - the torque output stage (a current command or a PWM duty), behind
//!   [`TorqueStage`].
//!
//! A drive whose motion comes from a motion controller builds the loop with
//! [`ControlLoop::try_new_streamed`] and calls [`ControlLoop::sample_motion`]
//! with the motion its setpoint stream gives each cycle; a drive with
//! non-volatile memory stores [`ControlLoop::snapshot`] and resumes with
//! [`ControlLoop::restore`] at power-up.
//!
//! Faults are handled as the guide's table says: a run of rejected samples
//! (a dead or implausible encoder) trips the loop, which then holds the
//! output stage disabled until [`ControlLoop::clear_trip`]; ignored inputs
//! (a non-finite IMU reading) and saturated samples are counted in
//! [`Faults`] for the application to judge.

use crate::bus::{Actual, Command, Learned, NO_TASK};
use crate::cia402::ERROR_ENCODER;
use hafc_core::compensator::{SnapshotKey, SNAPSHOT_BYTES};
use hafc_core::supervisor::{Mode, Transition};
use hafc_core::{
    Axis, AxisConfig, AxisState, Error, HybridOnly, Motion, Schemes, Sensors, Stream, StreamConfig,
};

/// One reading of the load-side inertial sensors, as the axis takes them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    /// Gyroscope rate about the joint axis, rad/s.
    pub gyro: f32,
    /// Accelerometer at `+r` from the axis, `[x, y]` in its frame, m/s^2.
    pub accel_plus: [f32; 2],
    /// Accelerometer at `-r`, `[x, y]`, m/s^2.
    pub accel_minus: [f32; 2],
}

impl Inertial {
    /// No reading (a sensor not yet up, a bus error): every value NaN, which
    /// the axis flags as an ignored input rather than use.
    pub const MISSING: Inertial = Inertial {
        gyro: f32::NAN,
        accel_plus: [f32::NAN; 2],
        accel_minus: [f32::NAN; 2],
    };
}

/// The load-side gyroscope and accelerometers, implemented by the board's
/// sensor driver. `read` is called once per control sample from the
/// interrupt, so it must not block: return the latest reading the driver
/// has (a DMA buffer, a mailbox filled by the sensor's data-ready
/// interrupt), or [`Inertial::MISSING`].
pub trait Imu {
    /// The latest reading.
    fn read(&mut self) -> Inertial;
}

/// The motor's torque output stage, implemented by the board: a current
/// command to the current loop (`i = u / K_t`) or a PWM duty.
pub trait TorqueStage {
    /// Applies the motor-side torque `u`, N m (finite, within the axis's
    /// torque limit).
    fn command(&mut self, u: f32);
    /// Switches the power stage off (zero torque, bridge disabled).
    fn disable(&mut self);
}

/// Unwraps a wrapping encoder counter (16 or 32 bits) into a continuous
/// motor angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoder {
    rad_per_count: f32,
    shift: u32,
    last: u32,
    count: i32,
}

impl Encoder {
    /// `counts_per_rev` counts per motor revolution (four per line in
    /// quadrature), a counter of `bits` bits (1..=32), and its reading at
    /// start-up, taken as angle 0.
    ///
    /// # Errors
    /// [`Error::OutOfRange`] for zero counts or a width outside 1..=32.
    pub fn try_new(counts_per_rev: u32, bits: u32, raw: u32) -> Result<Self, Error> {
        if counts_per_rev == 0 {
            return Err(Error::OutOfRange(
                "encoder.counts_per_rev: must be at least 1",
            ));
        }
        if !(1..=32).contains(&bits) {
            return Err(Error::OutOfRange("encoder.bits: must be 1 to 32"));
        }
        let shift = 32 - bits;
        Ok(Encoder {
            rad_per_count: core::f32::consts::TAU / counts_per_rev as f32,
            shift,
            last: raw << shift,
            count: 0,
        })
    }

    /// The angle at the counter reading `raw`, rad: the counts moved since
    /// the last reading, taken as the shortest way round the counter (the
    /// motor must move less than half the counter's range per sample).
    pub fn angle(&mut self, raw: u32) -> f32 {
        let now = raw << self.shift;
        // the difference in the counter's top bits, sign-extended
        let moved = (now.wrapping_sub(self.last) as i32) >> self.shift;
        self.last = now;
        self.count = self.count.wrapping_add(moved);
        self.current()
    }

    /// The angle at the last reading, rad.
    pub fn current(&self) -> f32 {
        self.count as f32 * self.rad_per_count
    }
}

/// What went wrong, counted since start-up (saturating).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Faults {
    /// Samples the compensator rejected (zero torque applied).
    pub rejected: u32,
    /// Rejected samples in a row, up to now.
    pub rejected_in_a_row: u32,
    /// Samples whose torque was clamped at the limit.
    pub saturated: u32,
    /// Samples with a non-finite optional input (a load-side sensor).
    pub ignored_input: u32,
    /// Readings gated as implausible, per sensor (encoder, gyro,
    /// accelerometer pair, gravity angle; `estimate.gated`): the sensors'
    /// health counters.
    pub gated: [u32; 4],
    /// The loop tripped on `trip_after` rejections in a row: the output
    /// stage is held disabled.
    pub tripped: bool,
}

/// The control loop of one axis: the validated [`Axis`], its state, the
/// encoder, and the fault bookkeeping. `S`: the schemes compiled in, the
/// Hybrid scheme only unless a board asks for more.
#[derive(Debug, Clone, Copy)]
pub struct ControlLoop<S: Schemes = HybridOnly> {
    axis: Axis<f32, S>,
    state: AxisState<f32>,
    encoder: Encoder,
    trip_after: u32,
    faults: Faults,
    end: Option<Transition<f32>>,
    /// The last sample's values (`Self::actual`).
    last: Last,
}

/// What a sample leaves for the fieldbus.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Last {
    omega_m: f32,
    theta_l_hat: f32,
    f_hat: f32,
    u: f32,
    task: u16,
}

impl<S: Schemes> Learned for ControlLoop<S> {
    fn snapshot(&self, key: &SnapshotKey) -> [u8; SNAPSHOT_BYTES] {
        ControlLoop::snapshot(self, key)
    }

    fn restore(&mut self, record: &[u8], key: &SnapshotKey) -> Result<(), Error> {
        ControlLoop::restore(self, record, key)
    }
}

/// A torque stage behind the CiA 402 profile's [`Command`]: the axis's
/// torque, the target torque of cyclic synchronous torque, or the stage
/// disabled.
pub struct Gated<'a, G: TorqueStage> {
    stage: &'a mut G,
    command: Command<f32>,
    applied: f32,
}

impl<'a, G: TorqueStage> Gated<'a, G> {
    /// `stage` as `command` allows.
    pub fn new(stage: &'a mut G, command: Command<f32>) -> Self {
        Gated {
            stage,
            command,
            applied: 0.0,
        }
    }
}

impl<G: TorqueStage> TorqueStage for Gated<'_, G> {
    fn command(&mut self, u: f32) {
        match self.command.apply(u) {
            Some(u) => {
                self.applied = u;
                self.stage.command(u)
            }
            None => self.disable(),
        }
    }

    fn disable(&mut self) {
        self.applied = 0.0;
        self.stage.disable();
    }
}

impl<S: Schemes> ControlLoop<S> {
    /// Builds the axis from `config` (at start-up, before the control
    /// interrupt is enabled), with the load at rest at angle 0. The loop
    /// trips after `trip_after` rejected samples in a row (at least 1).
    ///
    /// # Errors
    /// The configuration's [`Error`] (it names the field; a scheme `S` does
    /// not contain is refused), or [`Error::OutOfRange`] for
    /// `trip_after = 0`.
    pub fn try_new(
        config: &AxisConfig<f32>,
        encoder: Encoder,
        trip_after: u32,
    ) -> Result<Self, Error> {
        if trip_after == 0 {
            return Err(Error::OutOfRange("control.trip_after: must be at least 1"));
        }
        let axis = config.try_build_for::<S>()?;
        Ok(ControlLoop {
            state: axis.state(0.0),
            axis,
            encoder,
            trip_after,
            faults: Faults::default(),
            end: None,
            last: Last::default(),
        })
    }

    /// [`Self::try_new`] for setpoints streamed by a motion controller: the
    /// loop and the look-ahead buffer of `N` setpoints its samples take
    /// their motion from ([`Self::sample_motion`], `hafc_core::stream`).
    ///
    /// # Errors
    /// As [`Self::try_new`], and the stream's (`stream.depth`,
    /// `stream.derivative_step`).
    pub fn try_new_streamed<const N: usize>(
        config: &AxisConfig<f32>,
        stream: &StreamConfig,
        encoder: Encoder,
        trip_after: u32,
    ) -> Result<(Self, Stream<f32, N>), Error> {
        let mut lp = Self::try_new(config, encoder, trip_after)?;
        let (axis, stream) = config.try_build_streamed::<S, N>(stream)?;
        lp.axis = axis;
        lp.state = axis.state(0.0);
        Ok((lp, stream))
    }

    /// The axis.
    pub fn axis(&self) -> &Axis<f32, S> {
        &self.axis
    }

    /// One control sample of the axis's own task: reads the sensors, steps
    /// the axis, commands the torque (or disables the stage when tripped)
    /// and returns the torque applied, N m.
    pub fn sample(
        &mut self,
        encoder_raw: u32,
        imu: &mut impl Imu,
        stage: &mut impl TorqueStage,
    ) -> f32 {
        self.run(encoder_raw, None, imu, stage)
    }

    /// [`Self::sample`] on the motion `motion` of a setpoint stream
    /// (`Stream::next`), for a loop of [`Self::try_new_streamed`].
    pub fn sample_motion(
        &mut self,
        encoder_raw: u32,
        motion: &Motion<f32>,
        imu: &mut impl Imu,
        stage: &mut impl TorqueStage,
    ) -> f32 {
        self.run(encoder_raw, Some(motion), imu, stage)
    }

    /// The learned state as a record for non-volatile memory
    /// (`Axis::snapshot`; `key` from the configuration's
    /// `compensator.snapshot_key(identity)`).
    pub fn snapshot(&self, key: &SnapshotKey) -> [u8; SNAPSHOT_BYTES] {
        self.axis.snapshot(&self.state, key)
    }

    /// At start-up, before the first sample: resumes from `record`
    /// (`Axis::restore`, at the encoder's current angle).
    ///
    /// # Errors
    /// Why the record is refused; the loop's state is then unchanged (as
    /// from the configuration).
    pub fn restore(&mut self, record: &[u8], key: &SnapshotKey) -> Result<(), Error> {
        self.state = self.axis.restore(record, key, self.encoder.current())?;
        Ok(())
    }

    #[inline(always)]
    fn run(
        &mut self,
        encoder_raw: u32,
        motion: Option<&Motion<f32>>,
        imu: &mut impl Imu,
        stage: &mut impl TorqueStage,
    ) -> f32 {
        let theta_m = self.encoder.angle(encoder_raw);
        if self.faults.tripped {
            stage.disable();
            return 0.0;
        }
        let i = imu.read();
        let sensors = Sensors {
            theta_m,
            gyro: i.gyro,
            accel_plus: i.accel_plus,
            accel_minus: i.accel_minus,
            theta_l: None,
        };
        let out = match motion {
            None => self.axis.step(&mut self.state, &sensors),
            Some(m) => self.axis.step_motion(&mut self.state, &sensors, m),
        };
        let c = &out.compensator;
        self.last = Last {
            omega_m: c.omega_m,
            theta_l_hat: out.theta_l_hat,
            f_hat: c.f_hat,
            u: c.u,
            task: motion.and_then(|m| m.task).unwrap_or(NO_TASK),
        };
        let f = &mut self.faults;
        if c.flags.rejected {
            f.rejected = f.rejected.saturating_add(1);
            f.rejected_in_a_row = f.rejected_in_a_row.saturating_add(1);
        } else {
            f.rejected_in_a_row = 0;
        }
        f.saturated = f.saturated.saturating_add(u32::from(c.flags.saturated));
        f.ignored_input = f
            .ignored_input
            .saturating_add(u32::from(c.flags.ignored_input));
        for (n, g) in f.gated.iter_mut().zip(out.estimate.gated) {
            *n = n.saturating_add(u32::from(g));
        }
        if out.end.is_some() {
            self.end = out.end;
        }
        if f.rejected_in_a_row >= self.trip_after {
            f.tripped = true;
            stage.disable();
            return 0.0;
        }
        stage.command(c.u);
        c.u
    }

    /// [`Self::sample_motion`] behind the CiA 402 profile's `command`
    /// ([`Gated`]): returns the torque applied, N m (0 with the stage off).
    pub fn sample_gated(
        &mut self,
        encoder_raw: u32,
        motion: &Motion<f32>,
        imu: &mut impl Imu,
        stage: &mut impl TorqueStage,
        command: Command<f32>,
    ) -> f32 {
        let mut gated = Gated::new(stage, command);
        self.run(encoder_raw, Some(motion), imu, &mut gated);
        self.last.u = gated.applied;
        gated.applied
    }

    /// The last sample's values for the fieldbus ([`crate::bus`]): a
    /// tripped loop is an encoder fault (0x7305).
    pub fn actual(&self) -> Actual<f32> {
        let f = &self.faults;
        let l = &self.last;
        Actual {
            theta_m: self.encoder.current(),
            omega_m: l.omega_m,
            u: l.u,
            theta_l_hat: l.theta_l_hat,
            f_hat: l.f_hat,
            k_hat: self.state.compensator.feedforward.k_hat.into(),
            mode: self.mode() as u8,
            task: l.task,
            health: [f.rejected, f.gated[1], f.gated[3], f.saturated],
            fault: f.tripped.then_some(ERROR_ENCODER),
        }
    }

    /// The load angle estimate of the last sample, rad.
    pub fn theta_l_hat(&self) -> f32 {
        self.last.theta_l_hat
    }

    /// Takes `axis` (a configuration written over the bus,
    /// `BusDrive::reconfigured`): its learned state starts from its own
    /// configuration, at the encoder's angle.
    pub fn reconfigure(&mut self, axis: Axis<f32, S>) {
        self.axis = axis;
        self.state = axis.state(self.encoder.current());
    }

    /// The fault counters.
    pub fn faults(&self) -> Faults {
        self.faults
    }

    /// The supervisor's mode for the coming samples.
    pub fn mode(&self) -> Mode {
        self.state.compensator.supervisor.mode
    }

    /// The supervisor's last decision at the end of an execution, once (for
    /// a background task to log).
    pub fn take_end(&mut self) -> Option<Transition<f32>> {
        self.end.take()
    }

    /// Re-arms a tripped loop (after the fault is cleared): the counters of
    /// rejections in a row restart; the axis state is kept.
    pub fn clear_trip(&mut self) {
        self.faults.tripped = false;
        self.faults.rejected_in_a_row = 0;
    }

    /// Derates the torque limit (N m) from the next sample on; returns the
    /// limit in effect (see `Axis::set_torque_limit`).
    pub fn set_torque_limit(&mut self, limit: f32) -> f32 {
        self.axis.set_torque_limit(&mut self.state, limit)
    }
}
