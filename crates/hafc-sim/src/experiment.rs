//! The paper's experiment: repeated executions of the forward-and-back task
//! for one compensation scheme on the testbed, with the load position from
//! the load estimator (or the true load angle, `oracle`), per-execution
//! metrics and the supervisor's transitions.

use crate::error::SimError;
use crate::plant::PlantState;
use crate::sensors::{FaultInjector, SensorModel};
use crate::testbed::Testbed;
use hafc_core::supervisor::Mode;
use hafc_core::{Scheme, Sensors};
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

/// Every signal of one sample, as logged.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Sample {
    /// Time since the start of the run, s.
    pub t: f64,
    /// Execution index (from 0).
    pub execution: u32,
    /// Plant truth.
    pub plant: PlantSignals,
    /// Sensor readings.
    pub sensors: SensorSignals,
    /// References.
    pub reference: ReferenceSignals,
    /// Compensator terms.
    pub compensator: CompensatorSignals,
    /// Load estimator.
    pub estimator: EstimatorSignals,
}

impl Sample {
    /// Flattened signal names, in the order of [`Sample::flatten`]: the
    /// JSON field paths joined by `.`, array entries with `[i]`, e.g.
    /// `plant.theta_m`, `plant.z[0]`. They match the MCAP log's fields.
    pub fn field_names() -> Vec<String> {
        let mut names = Vec::new();
        let v = serde_json::to_value(Sample::default()).expect("serialisable");
        fn walk(prefix: &str, v: &serde_json::Value, out: &mut Vec<String>) {
            match v {
                serde_json::Value::Object(m) => {
                    for (k, x) in m {
                        let p = if prefix.is_empty() {
                            k.clone()
                        } else {
                            format!("{prefix}.{k}")
                        };
                        walk(&p, x, out);
                    }
                }
                serde_json::Value::Array(a) => {
                    for (i, x) in a.iter().enumerate() {
                        walk(&format!("{prefix}[{i}]"), x, out);
                    }
                }
                _ => out.push(prefix.to_string()),
            }
        }
        walk("", &v, &mut names);
        names
    }

    /// Appends every signal, in the order of [`Sample::field_names`]
    /// (booleans as 0/1), without allocating per sample.
    pub fn flatten(&self, out: &mut Vec<f64>) {
        struct Flat<'a>(&'a mut Vec<f64>);
        impl<'a> serde::Serializer for Flat<'a> {
            type Ok = ();
            type Error = serde::de::value::Error;
            type SerializeSeq = Self;
            type SerializeTuple = Self;
            type SerializeTupleStruct = Self;
            type SerializeTupleVariant = Self;
            type SerializeMap = Self;
            type SerializeStruct = Self;
            type SerializeStructVariant = Self;
            fn serialize_bool(self, v: bool) -> Result<(), Self::Error> {
                self.0.push(if v { 1.0 } else { 0.0 });
                Ok(())
            }
            fn serialize_i8(self, v: i8) -> Result<(), Self::Error> {
                self.serialize_f64(f64::from(v))
            }
            fn serialize_i16(self, v: i16) -> Result<(), Self::Error> {
                self.serialize_f64(f64::from(v))
            }
            fn serialize_i32(self, v: i32) -> Result<(), Self::Error> {
                self.serialize_f64(f64::from(v))
            }
            fn serialize_i64(self, v: i64) -> Result<(), Self::Error> {
                self.serialize_f64(v as f64)
            }
            fn serialize_u8(self, v: u8) -> Result<(), Self::Error> {
                self.serialize_f64(f64::from(v))
            }
            fn serialize_u16(self, v: u16) -> Result<(), Self::Error> {
                self.serialize_f64(f64::from(v))
            }
            fn serialize_u32(self, v: u32) -> Result<(), Self::Error> {
                self.serialize_f64(f64::from(v))
            }
            fn serialize_u64(self, v: u64) -> Result<(), Self::Error> {
                self.serialize_f64(v as f64)
            }
            fn serialize_f32(self, v: f32) -> Result<(), Self::Error> {
                self.serialize_f64(f64::from(v))
            }
            fn serialize_f64(self, v: f64) -> Result<(), Self::Error> {
                self.0.push(v);
                Ok(())
            }
            fn serialize_char(self, _: char) -> Result<(), Self::Error> {
                Err(unsupported())
            }
            fn serialize_str(self, _: &str) -> Result<(), Self::Error> {
                Err(unsupported())
            }
            fn serialize_bytes(self, _: &[u8]) -> Result<(), Self::Error> {
                Err(unsupported())
            }
            fn serialize_none(self) -> Result<(), Self::Error> {
                Err(unsupported())
            }
            fn serialize_some<T: ?Sized + Serialize>(self, v: &T) -> Result<(), Self::Error> {
                v.serialize(self)
            }
            fn serialize_unit(self) -> Result<(), Self::Error> {
                Ok(())
            }
            fn serialize_unit_struct(self, _: &'static str) -> Result<(), Self::Error> {
                Ok(())
            }
            fn serialize_unit_variant(
                self,
                _: &'static str,
                _: u32,
                _: &'static str,
            ) -> Result<(), Self::Error> {
                Err(unsupported())
            }
            fn serialize_newtype_struct<T: ?Sized + Serialize>(
                self,
                _: &'static str,
                v: &T,
            ) -> Result<(), Self::Error> {
                v.serialize(self)
            }
            fn serialize_newtype_variant<T: ?Sized + Serialize>(
                self,
                _: &'static str,
                _: u32,
                _: &'static str,
                _: &T,
            ) -> Result<(), Self::Error> {
                Err(unsupported())
            }
            fn serialize_seq(self, _: Option<usize>) -> Result<Self, Self::Error> {
                Ok(self)
            }
            fn serialize_tuple(self, _: usize) -> Result<Self, Self::Error> {
                Ok(self)
            }
            fn serialize_tuple_struct(
                self,
                _: &'static str,
                _: usize,
            ) -> Result<Self, Self::Error> {
                Ok(self)
            }
            fn serialize_tuple_variant(
                self,
                _: &'static str,
                _: u32,
                _: &'static str,
                _: usize,
            ) -> Result<Self, Self::Error> {
                Err(unsupported())
            }
            fn serialize_map(self, _: Option<usize>) -> Result<Self, Self::Error> {
                Err(unsupported())
            }
            fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self, Self::Error> {
                Ok(self)
            }
            fn serialize_struct_variant(
                self,
                _: &'static str,
                _: u32,
                _: &'static str,
                _: usize,
            ) -> Result<Self, Self::Error> {
                Err(unsupported())
            }
        }
        fn unsupported() -> serde::de::value::Error {
            serde::de::Error::custom("a sample holds numbers and booleans only")
        }
        macro_rules! compound {
            ($tr:ident, $m:ident) => {
                impl<'a> serde::ser::$tr for Flat<'a> {
                    type Ok = ();
                    type Error = serde::de::value::Error;
                    fn $m<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Self::Error> {
                        v.serialize(Flat(self.0))
                    }
                    fn end(self) -> Result<(), Self::Error> {
                        Ok(())
                    }
                }
            };
        }
        compound!(SerializeSeq, serialize_element);
        compound!(SerializeTuple, serialize_element);
        compound!(SerializeTupleStruct, serialize_field);
        impl<'a> serde::ser::SerializeStruct for Flat<'a> {
            type Ok = ();
            type Error = serde::de::value::Error;
            fn serialize_field<T: ?Sized + Serialize>(
                &mut self,
                _: &'static str,
                v: &T,
            ) -> Result<(), Self::Error> {
                v.serialize(Flat(self.0))
            }
            fn end(self) -> Result<(), Self::Error> {
                Ok(())
            }
        }
        impl<'a> serde::ser::SerializeTupleVariant for Flat<'a> {
            type Ok = ();
            type Error = serde::de::value::Error;
            fn serialize_field<T: ?Sized + Serialize>(&mut self, _: &T) -> Result<(), Self::Error> {
                Err(unsupported())
            }
            fn end(self) -> Result<(), Self::Error> {
                Ok(())
            }
        }
        impl<'a> serde::ser::SerializeStructVariant for Flat<'a> {
            type Ok = ();
            type Error = serde::de::value::Error;
            fn serialize_field<T: ?Sized + Serialize>(
                &mut self,
                _: &'static str,
                _: &T,
            ) -> Result<(), Self::Error> {
                Err(unsupported())
            }
            fn end(self) -> Result<(), Self::Error> {
                Ok(())
            }
        }
        impl<'a> serde::ser::SerializeMap for Flat<'a> {
            type Ok = ();
            type Error = serde::de::value::Error;
            fn serialize_key<T: ?Sized + Serialize>(&mut self, _: &T) -> Result<(), Self::Error> {
                Err(unsupported())
            }
            fn serialize_value<T: ?Sized + Serialize>(&mut self, _: &T) -> Result<(), Self::Error> {
                Err(unsupported())
            }
            fn end(self) -> Result<(), Self::Error> {
                Ok(())
            }
        }
        self.serialize(Flat(out))
            .expect("a sample holds numbers and booleans only");
    }
}

/// Plant truth at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PlantSignals {
    /// Motor angle, rad.
    pub theta_m: f64,
    /// Motor speed, rad/s.
    pub omega_m: f64,
    /// Load angle, rad.
    pub theta_l: f64,
    /// Load speed, rad/s.
    pub omega_l: f64,
    /// Bristle states (motor, gear, load), rad.
    pub z: [f64; 3],
    /// Joint torque, N m.
    pub tau_j: f64,
    /// Frictions (motor, gear, load), N m.
    pub friction: [f64; 3],
    /// Total friction referred to the motor side `F` of (3), N m.
    pub friction_total: f64,
    /// Torque applied, N m.
    pub u_applied: f64,
}

/// Sensor readings at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SensorSignals {
    /// Motor encoder, rad.
    pub encoder_m: f64,
    /// Load encoder, rad.
    pub encoder_l: f64,
    /// Gyro, rad/s.
    pub gyro: f64,
    /// Accelerometer at +r, [x, y], m/s^2.
    pub accel_plus: [f64; 2],
    /// Accelerometer at -r, [x, y], m/s^2.
    pub accel_minus: [f64; 2],
}

/// References at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ReferenceSignals {
    /// `th_ld` and its derivatives up to snap.
    pub th_ld: [f64; 5],
    /// `th_md`, `th_md'`, `th_md''`.
    pub th_md: [f64; 3],
}

/// Compensator terms at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct CompensatorSignals {
    /// Torque command, N m.
    pub u: f64,
    /// Feedforward (9), N m.
    pub u_ff: f64,
    /// Feedback (11), N m.
    pub u_fb: f64,
    /// Friction estimate, N m.
    pub f_hat: f64,
    /// `Khat`.
    pub k_hat: [f64; 3],
    /// `[zhat0, zhat1, zhat_d]`, rad.
    pub z_hat: [f64; 3],
    /// Sliding variable, rad/s.
    pub p: f64,
    /// Motor error `th_m - th_md`, rad.
    pub e: f64,
    /// Load friction estimate (28), N m.
    pub f_hat_l: f64,
    /// `rhat_l`.
    pub r_hat_l: f64,
    /// `thhat_l` used by (29), rad.
    pub thhat_l: f64,
    /// Supervisor state (0 = q0, 1 = q1).
    pub mode: u8,
    /// Torque clamped at the limit.
    pub saturated: bool,
}

/// Load estimator at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct EstimatorSignals {
    /// Estimated load angle, rad.
    pub theta_l: f64,
    /// Estimated load rate, rad/s.
    pub omega_l: f64,
    /// Estimated gyro bias, rad/s.
    pub gyro_bias: f64,
    /// Estimated deflection offset, rad.
    pub offset: f64,
    /// Standard deviation of the angle estimate, rad.
    pub std_theta_l: f64,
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

impl SchemeRun {
    /// Norms of the last execution.
    pub fn final_norms(&self) -> Norms {
        self.executions.last().map(|e| e.norms).unwrap_or_default()
    }
}

fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Q0 => "q0",
        Mode::Q1 => "q1",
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

/// Runs `scheme` on the testbed, with its events ([`crate::scenario`]);
/// `sink` sees every sample (for logging); `progress` is called after each
/// execution.
///
/// The compensator is built once, from the testbed as it is at the start;
/// a plant or sensor change takes effect at the first sample of its
/// execution, a fault at its sample.
pub fn run_scheme(
    tb: &Testbed,
    scheme: Scheme,
    opts: RunOptions,
    sink: &mut dyn FnMut(&Sample) -> Result<(), SimError>,
    progress: &dyn Fn(),
) -> Result<SchemeRun, SimError> {
    let dt = tb.timing.dt;
    let mut world = tb.without_events();
    let mut plant = world.plant();
    let axis = tb.axis(scheme)?.try_build()?;
    let comp = axis.compensator();
    let mut sensors = SensorModel::new(tb, opts.seed);
    let stages = tb.stages()?;
    let mut faults = FaultInjector::new(tb, axis.samples_per_execution());
    let u_max = comp.controller().u_max();
    let mut factor = 1.0;
    let mut x = PlantState::default();
    let mut st = axis.state(0.0);
    let per = axis.samples_per_execution() as usize;
    let mut u_applied = 0.0;
    let mut u_prev = 0.0;

    let mut run = SchemeRun {
        scheme,
        executions: Vec::with_capacity(opts.executions as usize),
        last: Traces::default(),
        non_finite_torque: 0,
        torque_limit_violations: 0,
    };
    let n = tb.drive.n;
    for ex in 0..opts.executions {
        crate::output::check_interrupt()?;
        if let Some((_, next)) = stages.iter().find(|(k, _)| *k == ex) {
            sensors.retune(&world, next);
            world = next.clone();
            plant = world.plant();
            plant.u_max = factor * world.drive.u_max;
        }
        let last = ex + 1 == opts.executions;
        let mut acc = [0.0f64; 4];
        let mut est_sq = 0.0;
        let (mut rejected, mut saturated) = (0u32, 0u32);
        if last {
            run.last = Traces::default();
        }
        let mut end = None;
        for i in 0..per {
            let sample = ex as u64 * per as u64 + i as u64;
            let t = sample as f64 * dt;
            let f = faults.torque_factor(sample);
            if f != factor {
                factor = f;
                axis.set_torque_limit(&mut st, factor * u_max);
                plant.u_max = factor * world.drive.u_max;
            }
            let limit = st.compensator.u_limit;
            let forces = plant.forces(&x, u_applied);
            let mut reading = sensors.read(&x, &forces);
            faults.apply(sample, &mut reading);
            let a = axis.step(
                &mut st,
                &Sensors {
                    theta_m: reading.theta_m,
                    gyro: reading.gyro,
                    accel_plus: reading.accel_plus,
                    accel_minus: reading.accel_minus,
                    theta_l: tb.estimator.oracle.then_some(x.theta_l),
                },
            );
            end = a.end.or(end);
            let (r, e_out, out, thhat_l) = (a.reference, a.estimate, a.compensator, a.theta_l_hat);
            let t_local = i as f64 * dt;
            let u_cmd = out.u;
            if !u_cmd.is_finite() {
                run.non_finite_torque += 1;
            } else if u_cmd.abs() > limit {
                run.torque_limit_violations += 1;
            }
            rejected += u32::from(out.flags.rejected);
            saturated += u32::from(out.flags.saturated);
            u_applied = if world.drive.delay { u_prev } else { u_cmd };
            u_prev = u_cmd;
            let e_l = reading.theta_l - r.theta;
            let e_m = out.e;
            acc[0] += e_l * e_l;
            acc[1] = acc[1].max(e_l.abs());
            acc[2] += e_m * e_m;
            acc[3] = acc[3].max(e_m.abs());
            let de = e_out.theta_l - x.theta_l;
            est_sq += de * de;
            let f_total = forces.friction[0] + forces.friction[1] + forces.friction[2] / n;
            if last {
                let tr = &mut run.last;
                tr.t.push(t_local);
                tr.e_l.push(e_l);
                tr.e_m.push(e_m);
                tr.f_hat.push(out.f_hat);
                tr.f_true.push(f_total);
                tr.f_hat_l.push(out.f_hat_l);
            }
            let m = out.motor_reference;
            sink(&Sample {
                t,
                execution: ex,
                plant: PlantSignals {
                    theta_m: x.theta_m,
                    omega_m: x.omega_m,
                    theta_l: x.theta_l,
                    omega_l: x.omega_l,
                    z: x.z,
                    tau_j: forces.tau_j,
                    friction: forces.friction,
                    friction_total: f_total,
                    u_applied,
                },
                sensors: SensorSignals {
                    encoder_m: reading.theta_m,
                    encoder_l: reading.theta_l,
                    gyro: reading.gyro,
                    accel_plus: reading.accel_plus,
                    accel_minus: reading.accel_minus,
                },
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
                    thhat_l,
                    mode: (out.mode == Mode::Q1) as u8,
                    saturated: out.flags.saturated,
                },
                estimator: EstimatorSignals {
                    theta_l: e_out.theta_l,
                    omega_l: e_out.omega_l,
                    gyro_bias: e_out.gyro_bias,
                    offset: e_out.offset,
                    std_theta_l: e_out.var_theta_l.sqrt(),
                },
            })?;
            plant.advance(&mut x, u_applied, dt, tb.timing.integration());
        }
        let k = end.expect("the axis ends an execution every samples_per_execution samples");
        let cs = &st.compensator;
        let k_hat = match scheme {
            Scheme::FbA => cs.feedback.k_hat,
            Scheme::FfA | Scheme::Hybrid => cs.feedforward.k_hat,
            _ => comp.observer().k_initial(),
        };
        run.executions.push(Execution {
            norms: Norms {
                load_2norm: acc[0].sqrt(),
                load_infnorm: acc[1],
                motor_2norm: acc[2].sqrt(),
                motor_infnorm: acc[3],
            },
            theta_m: k.theta,
            mode: mode_name(k.from),
            next_mode: mode_name(k.to),
            k_hat: [k_hat[0], k_hat[1], k_hat[2]],
            r_hat_l: cs.load.r_hat,
            estimator_rms: (est_sq / per as f64).sqrt(),
            estimator_offset: st.estimator.x[3],
            rejected,
            saturated,
        });
        progress();
    }
    Ok(run)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// `flatten` and `field_names` agree with the JSON the logs carry.
    #[test]
    fn flattening_matches_the_logged_json() {
        let mut s = Sample {
            t: 1.5,
            execution: 3,
            ..Default::default()
        };
        s.plant.z = [1.0, 2.0, 3.0];
        s.compensator.saturated = true;
        s.reference.th_ld[4] = -7.0;
        let names = Sample::field_names();
        let mut values = Vec::new();
        s.flatten(&mut values);
        assert_eq!(names.len(), values.len());
        let json = serde_json::to_value(s).unwrap();
        for (n, v) in names.iter().zip(&values) {
            let mut x = &json;
            for part in n.split('.') {
                match part.split_once('[') {
                    Some((key, idx)) => {
                        let i: usize = idx.trim_end_matches(']').parse().unwrap();
                        x = &x[key][i];
                    }
                    None => x = &x[part],
                }
            }
            let want = x
                .as_f64()
                .unwrap_or_else(|| if x.as_bool().unwrap() { 1.0 } else { 0.0 });
            assert_eq!(want, *v, "{n}");
        }
        assert_eq!(names[0], "t");
        assert!(names.contains(&"plant.z[2]".to_string()));
    }
}
