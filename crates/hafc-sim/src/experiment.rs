//! The paper's experiment: repeated executions of the forward-and-back task
//! for one compensation scheme on the testbed, with the load position from
//! the load estimator (or the true load angle, `oracle`), per-execution
//! metrics and the supervisor's transitions.

use crate::error::SimError;
use crate::rig::Rig;
pub use crate::sample::{
    CompensatorSignals, EstimatorSignals, PlantSignals, ReferenceSignals, Sample,
};
use crate::sensors::Reading;
use crate::setup;
use crate::testbed::{FrictionMap, Testbed};
use hafc_core::supervisor::Mode;
use hafc_core::{AxisOutput, Scheme, Sensors};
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
    /// RMS of the load-angle estimation error over the execution, rad.
    pub estimator_rms: f64,
    /// The load estimator's deflection offset at the end, rad.
    pub estimator_offset: f64,
    /// Samples the compensator rejected (non-finite essential input).
    pub rejected: u32,
    /// Samples whose torque was clamped at the limit in effect.
    pub saturated: u32,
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
    /// Samples whose torque command exceeded the limit in effect.
    pub torque_limit_violations: u64,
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

/// Runs `scheme` on the testbed, with its events ([`crate::scenario`]),
/// its controller built from the friction map `map` ([`crate::setup`]);
/// `sink` sees every sample (for logging); `progress` is called after each
/// execution.
///
/// The controller is built once, from the testbed as it is at the start;
/// a plant or sensor change takes effect at the first sample of its
/// execution, a fault at its sample.
pub fn run_scheme(
    tb: &Testbed,
    map: &FrictionMap,
    scheme: Scheme,
    opts: RunOptions,
    sink: &mut dyn FnMut(&Sample) -> Result<(), SimError>,
    progress: &dyn Fn(),
) -> Result<SchemeRun, SimError> {
    let axis = setup::axis(tb, scheme, map)?.try_build()?;
    let per = axis.samples_per_execution();
    let mut rig = Rig::with_events(tb, opts.seed, per)?;
    let u_max = axis.compensator().controller().u_max();
    let mut st = axis.state(0.0);
    let mut run = SchemeRun {
        scheme,
        executions: Vec::with_capacity(opts.executions as usize),
        last: Traces::default(),
        non_finite_torque: 0,
        torque_limit_violations: 0,
    };
    for ex in 0..opts.executions {
        crate::output::check_interrupt()?;
        rig.begin_execution(ex);
        let last = ex + 1 == opts.executions;
        if last {
            run.last = Traces::default();
        }
        let mut m = ExecutionMetrics::default();
        let mut end = None;
        for i in 0..per {
            if let Some(factor) = rig.derating() {
                axis.set_torque_limit(&mut st, factor * u_max);
            }
            let limit = st.compensator.u_limit;
            let reading = rig.read();
            let truth = *rig.state();
            let a = axis.step(
                &mut st,
                &Sensors {
                    theta_m: reading.encoder_m,
                    gyro: reading.gyro,
                    accel_plus: reading.accel_plus,
                    accel_minus: reading.accel_minus,
                    theta_l: tb.estimator.oracle.then_some(truth.theta_l),
                },
            );
            end = a.end.or(end);
            let u_cmd = a.compensator.u;
            if !u_cmd.is_finite() {
                run.non_finite_torque += 1;
            } else if u_cmd.abs() > limit {
                run.torque_limit_violations += 1;
            }
            rig.actuate(u_cmd);
            let sample = record(&rig, &reading, &a, ex);
            m.add(&sample, a.compensator.flags.rejected);
            if last {
                run.last.push(f64::from(i) * tb.timing.dt, &sample);
            }
            sink(&sample)?;
            rig.advance();
        }
        let k = end.expect("the axis ends an execution every samples_per_execution samples");
        let cs = &st.compensator;
        let k_hat = match scheme {
            Scheme::FbA => cs.feedback.k_hat,
            Scheme::FfA | Scheme::Hybrid => cs.feedforward.k_hat,
            _ => axis.compensator().observer().k_initial(),
        };
        run.executions.push(Execution {
            norms: m.norms(),
            theta_m: k.theta,
            mode: k.from.name(),
            next_mode: k.to.name(),
            k_hat: [k_hat[0], k_hat[1], k_hat[2]],
            r_hat_l: cs.load.r_hat,
            estimator_rms: (m.est_sq / f64::from(per)).sqrt(),
            estimator_offset: st.estimator.x[3],
            rejected: m.rejected,
            saturated: m.saturated,
        });
        progress();
    }
    Ok(run)
}

/// What one execution accumulates, sample by sample.
#[derive(Debug, Default)]
struct ExecutionMetrics {
    sums: [f64; 4],
    est_sq: f64,
    rejected: u32,
    saturated: u32,
}

impl ExecutionMetrics {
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
fn record(rig: &Rig, reading: &Reading, a: &AxisOutput<f64>, execution: u32) -> Sample {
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
