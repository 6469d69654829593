//! The paper's experiment: repeated executions of the forward-and-back task
//! for one compensation scheme on the testbed, with the load position from
//! the load estimator (or the true load angle, `oracle`), per-execution
//! metrics and the supervisor's transitions.
//!
//! Without a `[program]` the drive runs its own task ([`hafc_core::Axis::step`]);
//! with one, the testbed plays the motion controller and streams the
//! program's setpoints through the drive's look-ahead buffer
//! ([`crate::world::program`], [`hafc_core::stream`]). An execution is what the
//! executed motion marks as one (its first sample to the next one's), and
//! its record is closed with the supervisor's decision on it. The drive
//! stores its learned state ([`hafc_core::Axis::snapshot`]) after each
//! decision, which a power-cycle event restores ([`crate::world::scenario`]).

use crate::control::map::FrictionMap;
use crate::control::setup;
use crate::error::SimError;
pub use crate::record::sample::{
    CompensatorSignals, EstimatorSignals, PlantSignals, ReferenceSignals, Sample,
};
use crate::world::program::{Feed, CAPACITY};
use crate::world::rig::Rig;
use crate::world::scenario::PowerCycle;
use crate::world::sensors::Reading;
use crate::world::testbed::Testbed;
use hafc_core::supervisor::{Mode, Transition};
use hafc_core::{AnyScheme, Axis, AxisOutput, Scheme, Stream, StreamConfig, StreamState};
use serde::Serialize;

/// The four norms of one execution (30), rad.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Norms {
    /// `sqrt(sum (th_l - th_ld)^2)` over the execution, load encoder.
    pub load_2norm: f64,
    /// `max |th_l - th_ld|`.
    pub load_infnorm: f64,
    /// `sqrt(sum (th_m - th_md)^2)`, motor encoder.
    pub motor_2norm: f64,
    /// `max |th_m - th_md|`.
    pub motor_infnorm: f64,
}

impl Norms {
    /// The norms' names, in the order of [`Norms::values`].
    pub const NAMES: [&'static str; 4] =
        ["load_2norm", "load_infnorm", "motor_2norm", "motor_infnorm"];

    /// `[load 2-norm, load inf-norm, motor 2-norm, motor inf-norm]`.
    pub fn values(&self) -> [f64; 4] {
        [
            self.load_2norm,
            self.load_infnorm,
            self.motor_2norm,
            self.motor_infnorm,
        ]
    }
}

/// The improvement of `x` over `base` (a norm, an error), percent:
/// `100 (1 - x / base)`.
pub fn improvement(x: f64, base: f64) -> f64 {
    100.0 * (1.0 - x / base)
}

/// What one execution left behind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Execution {
    /// The four norms.
    #[serde(flatten)]
    pub norms: Norms,
    /// `Theta_m,k` as the supervisor computed it, rad.
    pub theta_m: f64,
    /// Supervisor state during the execution.
    pub mode: &'static str,
    /// Supervisor state decided for the next one.
    pub next_mode: &'static str,
    /// `Khat` at the end.
    pub k_hat: [f64; 3],
    /// `rhat_l` at the end.
    pub r_hat_l: f64,
    /// `muhat` of the load-torque term (7a) at the end (0 with it off).
    pub mu_hat: f64,
    /// `Jlhat` of the payload estimate (9a) at the end, kg m^2.
    pub j_l_hat: f64,
    /// `Ghat = [G_s, G_c]` of the payload's gravity torque (9b) at the end,
    /// N m.
    pub g_hat: [f64; 2],
    /// RMS of the load-angle estimation error over the execution, rad.
    pub estimator_rms: f64,
    /// The load estimator's deflection offset at the end, rad.
    pub estimator_offset: f64,
    /// Samples the compensator rejected (non-finite essential input).
    pub rejected: u32,
    /// Samples whose torque was clamped at the limit in effect.
    pub saturated: u32,
    /// The program task it ran (its index in `program.tasks`; 0 for the
    /// drive's own task).
    pub task: u32,
    /// The supervisor found the task's motion changed (a new program).
    pub changed: bool,
    /// Samples whose look-ahead was shorter than the lead (a streamed
    /// motion that stalled or ended).
    pub short_lookahead: u32,
}

/// Traces of the last execution, for figures.
#[derive(Debug, Clone, Default)]
pub struct Traces {
    /// Time within the execution, s.
    pub t: Vec<f64>,
    /// Load error, rad.
    pub e_l: Vec<f64>,
    /// Motor error, rad.
    pub e_m: Vec<f64>,
    /// Friction estimate, N m.
    pub f_hat: Vec<f64>,
    /// True total friction referred to the motor side, N m.
    pub f_true: Vec<f64>,
    /// Load friction estimate, N m.
    pub f_hat_l: Vec<f64>,
}

/// One scheme's run.
#[derive(Debug, Clone)]
pub struct SchemeRun {
    /// The scheme.
    pub scheme: Scheme,
    /// Every execution.
    pub executions: Vec<Execution>,
    /// The last execution's traces.
    pub last: Traces,
    /// Samples whose torque command was not finite.
    pub non_finite_torque: u64,
    /// Samples whose finite torque command exceeded the limit in effect,
    /// counted where the plant takes it ([`crate::world::rig::Rig::over_limit`]:
    /// the derating events' factor times `drive.u_max`, not the
    /// controller's own limit).
    pub torque_limit_violations: u64,
    /// A streamed program ran without enough look-ahead: the load
    /// compensation in the paper's form.
    pub paper_form: bool,
}

impl Traces {
    fn push(&mut self, t: f64, s: &Sample) {
        self.t.push(t);
        self.e_l.push(s.sensors.encoder_l - s.reference.th_ld[0]);
        self.e_m.push(s.compensator.e);
        self.f_hat.push(s.compensator.f_hat);
        self.f_true.push(s.plant.friction_total);
        self.f_hat_l.push(s.compensator.f_hat_l);
    }
}

impl SchemeRun {
    /// Norms of the last execution.
    pub fn final_norms(&self) -> Norms {
        self.executions.last().map(|e| e.norms).unwrap_or_default()
    }
}

/// Options of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Executions of the task.
    pub executions: u32,
    /// Sensor noise seed.
    pub seed: u64,
}

/// The identity the testbed's drive writes into its learned-state records.
pub const DRIVE_IDENTITY: u32 = 1;

/// Where the motion of each sample comes from.
enum Source {
    /// The drive's own task.
    Own { per: u32 },
    /// A program streamed through the look-ahead buffer.
    Streamed {
        stream: Stream<f64, CAPACITY>,
        state: Box<StreamState<f64, CAPACITY>>,
        feed: Feed,
        next: usize,
    },
}

impl Source {
    /// The first sample of execution `ex`, from the run's start.
    fn start_of(&self, ex: u32) -> u64 {
        match self {
            Source::Own { per } => u64::from(ex) * u64::from(*per),
            Source::Streamed { feed, .. } => {
                let last = feed.starts.len() - 1;
                feed.starts[(ex as usize).min(last)]
            }
        }
    }

    /// A streamed program from its execution `ex` on: the buffer emptied and
    /// filled with the `depth` setpoints the controller sends before the
    /// first cycle.
    fn restart(&mut self, ex: u32) {
        if let Source::Streamed {
            stream,
            state,
            feed,
            next,
        } = self
        {
            let from = feed.starts[ex as usize] as usize;
            **state = stream.state(feed.setpoints[from].position);
            *next = from;
            for _ in 0..stream.depth() {
                Self::send(stream, state, feed, next);
            }
        }
    }

    /// The motion of the next sample (`None`: the drive's own task), with
    /// the stream's flags: the controller sends one setpoint, the drive
    /// takes one.
    fn next_motion(
        &mut self,
    ) -> (
        Option<hafc_core::Motion<f64>>,
        hafc_core::stream::StreamFlags,
    ) {
        match self {
            Source::Own { .. } => (None, Default::default()),
            Source::Streamed {
                stream,
                state,
                feed,
                next,
            } => {
                Self::send(stream, state, feed, next);
                let (motion, flags) = stream.next(state);
                (Some(motion), flags)
            }
        }
    }

    /// The program task of execution `k` (0 for the drive's own task).
    fn task_of(&self, k: u32) -> u32 {
        match self {
            Source::Own { .. } => 0,
            Source::Streamed { feed, .. } => feed.tasks[k as usize] as u32,
        }
    }

    /// The drive's own task, or the testbed's program through the stream
    /// (its sequence changed where the events say), with the axis that runs
    /// it.
    fn of(
        tb: &Testbed,
        config: &hafc_core::AxisConfig<f64>,
        own: Axis<f64>,
        executions: u32,
    ) -> Result<(Axis<f64>, Source), SimError> {
        let Some(p) = &tb.program else {
            let per = own.samples_per_execution();
            return Ok((own, Source::Own { per }));
        };
        let lead = own.compensator().lead_samples();
        let rec = StreamConfig::recommended(lead, tb.timing.dt);
        let sc = StreamConfig {
            depth: p.depth.unwrap_or(rec.depth),
            derivative_step: p.derivative_step.unwrap_or(rec.derivative_step),
        };
        let (axis, stream) = config
            .try_build_streamed::<AnyScheme, CAPACITY>(&sc)
            .map_err(crate::error::from_core)?;
        let mut changes: Vec<(u32, Vec<String>)> = tb
            .events
            .iter()
            .filter_map(|e| Some((e.execution, e.sequence.clone()?)))
            .collect();
        changes.sort_by_key(|(k, _)| *k);
        let feed = p.feed(
            &tb.task,
            tb.timing.dt,
            executions,
            &changes,
            sc.capacity() + 2,
        )?;
        let state = Box::new(stream.state(0.0));
        let mut source = Source::Streamed {
            stream,
            state,
            feed,
            next: 0,
        };
        source.restart(0);
        Ok((axis, source))
    }

    /// The controller's setpoint of one cycle.
    fn send(
        stream: &Stream<f64, CAPACITY>,
        state: &mut StreamState<f64, CAPACITY>,
        feed: &Feed,
        next: &mut usize,
    ) {
        match feed.setpoints.get(*next) {
            Some(sp) => {
                // the feed's setpoints are finite and sent at the buffer's pace
                let _ = stream.push(state, sp);
            }
            None => stream.missed(state),
        }
        *next += 1;
    }
}

/// Runs `scheme` on the testbed, with its events ([`crate::world::scenario`]) and
/// its program if it has one ([`crate::world::program`]), its controller built from
/// the friction map `map` ([`crate::control::setup`]); `sink` sees every sample (for
/// logging); `progress` is called after each execution.
///
/// The controller is built once, from the testbed as it is at the start;
/// a plant or sensor change takes effect at the first sample of its
/// execution, a fault at its sample, a power cycle before the first sample.
pub fn run_scheme(
    tb: &Testbed,
    map: &FrictionMap,
    scheme: Scheme,
    opts: RunOptions,
    sink: &mut dyn FnMut(&Sample) -> Result<(), SimError>,
    progress: &dyn Fn(),
) -> Result<SchemeRun, SimError> {
    let config = setup::axis(tb, scheme, map)?;
    let own: Axis<f64> = config.try_build()?;
    let (axis, mut source) = Source::of(tb, &config, own, opts.executions)?;
    let mut rig = Rig::with_events(tb, opts.seed, &|ex| source.start_of(ex))?;
    let power_cycles: Vec<(u32, PowerCycle)> = tb
        .events
        .iter()
        .filter_map(|e| Some((e.execution, e.power_cycle?)))
        .collect();
    let mut drive = Drive::new(axis, config.compensator.snapshot_key(DRIVE_IDENTITY));
    let mut run = SchemeRun {
        scheme,
        executions: Vec::with_capacity(opts.executions as usize),
        last: Traces::default(),
        non_finite_torque: 0,
        torque_limit_violations: 0,
        paper_form: false,
    };
    // the execution in progress and its metrics
    let mut ex: Option<u32> = None;
    let mut m = ExecutionMetrics::default();
    let mut i_in: u32 = 0;
    let mut encoder = 0.0;
    loop {
        let (mut motion, flags) = source.next_motion();
        let starts = match &motion {
            None => drive.st.sample == 0,
            Some(mo) => mo.starts,
        };
        let mut closing = None;
        if starts {
            let next_ex = ex.map_or(0, |k| k + 1);
            if let Some(k) = ex {
                closing = Some((k, std::mem::take(&mut m)));
            }
            ex = Some(next_ex);
            i_in = 0;
            if next_ex < opts.executions {
                crate::output::check_interrupt()?;
                rig.begin_execution(next_ex);
                if let Some((_, kind)) = power_cycles.iter().find(|(k, _)| *k == next_ex && *k > 0)
                {
                    drive.power_cycle(*kind, encoder, &mut rig)?;
                    source.restart(next_ex);
                    if let (Some(mo), _) = source.next_motion() {
                        motion = Some(mo);
                    }
                }
            }
            if next_ex + 1 == opts.executions {
                run.last = Traces::default();
            }
        }
        if let Some(factor) = rig.derating() {
            drive
                .axis
                .set_torque_limit(&mut drive.st, factor * drive.u_max);
        }
        let reading = rig.read();
        encoder = reading.encoder_m;
        let a = drive.step(tb, &reading, rig.state().theta_l, motion.as_ref());
        run.paper_form |= flags.paper_form;
        if let Some((k, done)) = closing {
            let x = rig.state();
            let state = [x.theta_m, x.omega_m, x.theta_l, x.omega_l];
            if !state.iter().chain(&x.z).all(|v| v.is_finite()) {
                return Err(SimError::invalid(
                    "timing.substeps",
                    format!(
                        "the simulated plant diverged in execution {k} (its state is not finite): \
                         a mode of this joint is faster than its integration resolves"
                    ),
                ));
            }
            let d = drive.decision();
            run.executions.push(done.execution(&d, source.task_of(k)));
            progress();
        }
        let k = ex.expect("the first sample starts an execution");
        if k >= opts.executions {
            break;
        }
        let u_cmd = a.compensator.u;
        if !u_cmd.is_finite() {
            run.non_finite_torque += 1;
        }
        rig.actuate(u_cmd);
        run.torque_limit_violations = rig.over_limit();
        let cs = &drive.st.compensator;
        let sample = record_sample(&rig, &reading, &a, k, (cs.j_l_hat, cs.g_hat));
        m.add(&sample, a.compensator.flags.rejected);
        m.short += u32::from(flags.short);
        if k + 1 == opts.executions {
            run.last.push(f64::from(i_in) * tb.timing.dt, &sample);
        }
        i_in += 1;
        sink(&sample)?;
        rig.advance();
    }
    Ok(run)
}

/// The drive under test: its axis and state, the learned-state record it
/// stores at each decision, and the decision on the last execution.
struct Drive {
    axis: Axis<f64>,
    st: hafc_core::AxisState<f64>,
    key: hafc_core::compensator::SnapshotKey,
    decided: Option<Decision>,
    record: Option<[u8; hafc_core::compensator::SNAPSHOT_BYTES]>,
    u_max: f64,
}

impl Drive {
    fn new(axis: Axis<f64>, key: hafc_core::compensator::SnapshotKey) -> Self {
        let u_max = axis.compensator().controller().u_max();
        let st = axis.state(0.0);
        Drive {
            axis,
            st,
            key,
            decided: None,
            record: None,
            u_max,
        }
    }

    /// The supervisor's decision on an execution: kept, and the learned
    /// state stored, as a drive stores it.
    fn decide(&mut self, t: Transition<f64>) {
        self.decided = Some(Decision::of(&self.axis, &self.st, t));
        self.record = Some(self.axis.snapshot(&self.st, &self.key));
    }

    /// The decision on the execution that ended (none where the drive made
    /// none).
    fn decision(&mut self) -> Decision {
        self.decided
            .take()
            .unwrap_or_else(|| Decision::none(&self.axis, &self.st))
    }

    /// Switched off and on: the drive decides on the execution that ended,
    /// stores its record, and starts again from it (`Restore`) or fresh,
    /// with the encoder's reading.
    fn power_cycle(
        &mut self,
        kind: PowerCycle,
        encoder: f64,
        rig: &mut Rig,
    ) -> Result<(), SimError> {
        if self.st.compensator.supervisor.samples > 0 {
            let t = self
                .axis
                .compensator()
                .end_execution(&mut self.st.compensator);
            self.decide(t);
        }
        self.st = match (kind, &self.record) {
            (PowerCycle::Restore, Some(rec)) => self
                .axis
                .restore(rec, &self.key, encoder)
                .map_err(crate::error::from_core)?,
            _ => self.axis.state(encoder),
        };
        rig.power_cycle();
        self.axis
            .set_torque_limit(&mut self.st, rig.torque_factor() * self.u_max);
        Ok(())
    }

    /// One sample of the drive on the sensors' `reading` (the load angle
    /// `theta_l` to the estimator where the testbed gives it an oracle).
    fn step(
        &mut self,
        tb: &Testbed,
        reading: &Reading,
        theta_l: f64,
        motion: Option<&hafc_core::Motion<f64>>,
    ) -> AxisOutput<f64> {
        let sensors = reading.sensors(tb.estimator.oracle.then_some(theta_l));
        let a = match motion {
            None => self.axis.step(&mut self.st, &sensors),
            Some(mo) => self.axis.step_motion(&mut self.st, &sensors, mo),
        };
        if let Some(t) = a.end {
            self.decide(t);
        }
        a
    }
}

/// The supervisor's decision on an execution and what the drive had learned
/// when it took it.
struct Decision {
    transition: Transition<f64>,
    k_hat: [f64; 3],
    r_hat_l: f64,
    mu_hat: f64,
    j_l_hat: f64,
    g_hat: [f64; 2],
    offset: f64,
}

impl Decision {
    fn of(axis: &Axis<f64>, st: &hafc_core::AxisState<f64>, transition: Transition<f64>) -> Self {
        let cs = &st.compensator;
        let (k, mu) = match axis.compensator().scheme() {
            Scheme::FbA => (cs.feedback.k_hat, cs.feedback.mu_hat),
            Scheme::FfA | Scheme::Hybrid => (cs.feedforward.k_hat, cs.feedforward.mu_hat),
            _ => {
                let o = axis.compensator().observer();
                (o.k_initial(), o.mu_initial())
            }
        };
        Decision {
            transition,
            k_hat: [k[0], k[1], k[2]],
            r_hat_l: cs.load.r_hat,
            mu_hat: mu,
            j_l_hat: cs.j_l_hat,
            g_hat: cs.g_hat,
            offset: st.estimator.x[3],
        }
    }

    /// An execution on which nothing was decided (every sample rejected).
    fn none(axis: &Axis<f64>, st: &hafc_core::AxisState<f64>) -> Self {
        let mode = st.compensator.supervisor.mode;
        Decision::of(
            axis,
            st,
            Transition {
                from: mode,
                to: mode,
                ..Transition::default()
            },
        )
    }
}

/// What one execution accumulates, sample by sample.
#[derive(Debug, Default)]
struct ExecutionMetrics {
    sums: [f64; 4],
    est_sq: f64,
    samples: u32,
    rejected: u32,
    saturated: u32,
    short: u32,
}

impl ExecutionMetrics {
    /// The execution's record, with the decision taken on it.
    fn execution(&self, d: &Decision, task: u32) -> Execution {
        let t = &d.transition;
        Execution {
            norms: self.norms(),
            theta_m: t.theta,
            mode: t.from.name(),
            next_mode: t.to.name(),
            k_hat: d.k_hat,
            r_hat_l: d.r_hat_l,
            mu_hat: d.mu_hat,
            j_l_hat: d.j_l_hat,
            g_hat: d.g_hat,
            estimator_rms: (self.est_sq / f64::from(self.samples.max(1))).sqrt(),
            estimator_offset: d.offset,
            rejected: self.rejected,
            saturated: self.saturated,
            task,
            changed: t.changed,
            short_lookahead: self.short,
        }
    }

    fn add(&mut self, s: &Sample, rejected: bool) {
        let e_l = s.sensors.encoder_l - s.reference.th_ld[0];
        let e_m = s.compensator.e;
        let acc = &mut self.sums;
        acc[0] += e_l * e_l;
        acc[1] = acc[1].max(e_l.abs());
        acc[2] += e_m * e_m;
        acc[3] = acc[3].max(e_m.abs());
        let de = s.estimator.theta_l - s.plant.theta_l;
        self.est_sq += de * de;
        self.samples += 1;
        self.rejected += u32::from(rejected);
        self.saturated += u32::from(s.compensator.saturated);
    }

    /// The norms (30).
    fn norms(&self) -> Norms {
        let acc = &self.sums;
        Norms {
            load_2norm: acc[0].sqrt(),
            load_infnorm: acc[1],
            motor_2norm: acc[2].sqrt(),
            motor_infnorm: acc[3],
        }
    }
}

/// The sample of this period: the plant's truth before it advances, the
/// reading, the axis's terms.
fn record_sample(
    rig: &Rig,
    reading: &Reading,
    a: &AxisOutput<f64>,
    execution: u32,
    (j_l_hat, g_hat): (f64, [f64; 2]),
) -> Sample {
    let (x, forces) = (rig.state(), rig.forces());
    let (r, e, out) = (&a.reference, &a.estimate, &a.compensator);
    let m = &out.motor_reference;
    Sample {
        t: rig.sample() as f64 * rig.world().timing.dt,
        execution,
        plant: PlantSignals {
            theta_m: x.theta_m,
            omega_m: x.omega_m,
            theta_l: x.theta_l,
            omega_l: x.omega_l,
            z: x.z,
            tau_j: forces.tau_j,
            friction: forces.friction,
            friction_total: rig.friction_total(),
            u_applied: rig.u_applied(),
            temperature: x.temperature,
        },
        sensors: *reading,
        reference: ReferenceSignals {
            th_ld: [r.theta, r.velocity, r.acceleration, r.jerk, r.snap],
            th_md: [m.theta, m.velocity, m.acceleration],
        },
        compensator: CompensatorSignals {
            u: out.u,
            u_ff: out.u_ff,
            u_fb: out.u_fb,
            f_hat: out.f_hat,
            k_hat: [out.k_hat[0], out.k_hat[1], out.k_hat[2]],
            z_hat: out.z_hat,
            p: out.p,
            e: out.e,
            f_hat_l: out.f_hat_l,
            r_hat_l: out.r_hat_l,
            mu_hat: out.mu_hat,
            j_l_hat,
            g_hat,
            thhat_l: a.theta_l_hat,
            mode: (out.mode == Mode::Q1) as u8,
            saturated: out.flags.saturated,
        },
        estimator: EstimatorSignals {
            theta_l: e.theta_l,
            omega_l: e.omega_l,
            gyro_bias: e.gyro_bias,
            offset: e.offset,
            std_theta_l: e.var_theta_l.sqrt(),
            accel_offset: e.accel_offset,
        },
    }
}

/// `f` over `items` on `threads` threads (at least one), results in the
/// order of `items`. Each item's result depends on the item alone, never on
/// the schedule.
pub fn par_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: std::sync::Mutex<Vec<Option<R>>> =
        std::sync::Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, items.len().max(1)) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if i >= items.len() {
                    break;
                }
                let r = f(&items[i]);
                slots.lock().unwrap_or_else(|e| e.into_inner())[i] = Some(r);
            });
        }
    });
    slots
        .into_inner()
        .unwrap_or_else(|e| e.into_inner())
        .into_iter()
        .map(|r| r.expect("every item ran"))
        .collect()
}
