//! Scenarios: what changes during a run. The testbed's `[[events]]` array
//! (TOML) or `events=[...]` (Python), each event taking effect from the start
//! of an execution (`execution = K`, counted from 0 like the logs'
//! `execution` field), optionally `at` seconds into it:
//!
//! ```toml
//! [[events]]                 # the motor-side friction rises by 50 %
//! execution = 20
//! friction.motor.fc = 0.015
//! friction.motor.fs = 0.0225
//!
//! [[events]]                 # a jump of 40 counts for one sample
//! execution = 25
//! at = 0.6
//! fault = "encoder_spike"
//! counts = 40
//! ```
//!
//! # Plant changes
//! Any key of the sections that describe the world (`drive`, `friction`,
//! `transmission_error`, `sensors`), as dotted keys or nested tables, set from
//! then on; the changed testbed is validated like a testbed file, and an
//! error names the event (`events[1].friction.motor.fc: must be positive`).
//! The controller's sections (`timing`, `task`, `controller`, `observer`,
//! `hybrid`, `estimator`, `identify`) configure the firmware, built once
//! before the run, and are refused, as are `drive.n` (a joint does not change
//! its gear ratio while it runs) and `drive.u_max` (a drive that derates its
//! torque knows it: use the `torque_derating` fault).
//!
//! # Faults
//! `fault = KIND` with its parameters; `duration` in seconds (at least one
//! sample):
//!
//! | kind | parameters | what the firmware reads |
//! |---|---|---|
//! | `encoder_stuck` | `duration` | the motor encoder holds its reading |
//! | `encoder_spike` | `counts` (integer, non-zero) | the motor encoder jumps by `counts` for one sample |
//! | `non_finite` | `sensor` (`encoder`, `gyro`, `accel`, `all`), `duration` | NaN, +inf, -inf in turn |
//! | `gyro_dropout` | `duration` | the gyro reads 0 |
//! | `accel_saturation` | `limit` (m/s^2, positive), `duration` | each accelerometer axis clipped at `+-limit` |
//! | `accel_dropout` | `duration` | both accelerometers read 0 |
//! | `torque_derating` | `factor` in `(0, 1]`, optional `duration` (default: for good) | the amplifier delivers at most `factor u_max`, and the drive's firmware is told ([`hafc_core::Axis::set_torque_limit`]) |
//! | `accel_stuck` | `duration` | both accelerometers hold their readings (a sensor that stopped updating) |
//! | `accel_bias_step` | `bias` (m/s^2, non-zero), optional `duration` (default: for good) | the tangential axis of the accelerometer at `+r` reads `bias` more |
//! | `gyro_bias_step` | `bias` (rad/s, non-zero), optional `duration` (default: for good) | the gyro reads `bias` more |
//! | `encoder_count_loss` | `fraction` in `(0, 1]`, `duration` | the motor encoder's counter misses that fraction of the counts (a dirty disc); the counts lost stay lost |
//!
//! # Program changes
//! `sequence = ["B", "A"]` replaces the motion program's sequence from the
//! start of the execution on (`at` must be 0; the testbed needs a
//! `[program]` naming those tasks, [`crate::world::program`]): the motion
//! controller switches to other tasks.
//!
//! # Power cycles
//! `power_cycle = "restore"` or `"lost"` switches the drive off and on at the
//! start of the execution (`at` must be 0): the plant stays where it is (at
//! rest), the drive's controller restarts, its load estimator from the
//! encoder reading and its compensator either from the learned-state record
//! it stored after its last completed execution
//! ([`hafc_core::Compensator::snapshot`], `"restore"`) or from the
//! configuration, as a drive without non-volatile memory does (`"lost"`).
//! A streamed motion ([`crate::world::program`]) is sent again from that
//! execution's first setpoint, the look-ahead filled before the first cycle.

use crate::error::SimError;
use serde::{Deserialize, Serialize};

/// Which sensor a `non_finite` fault corrupts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultSensor {
    /// The motor encoder.
    Encoder,
    /// The load gyroscope.
    Gyro,
    /// Both accelerometers.
    Accel,
    /// Every sensor the firmware reads.
    All,
}

/// A sensor or actuator fault; see the [module documentation](self).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// The motor encoder holds its reading for `duration` s.
    EncoderStuck {
        /// s.
        duration: f64,
    },
    /// The motor encoder jumps by `counts` for one sample.
    EncoderSpike {
        /// Counts (non-zero).
        counts: i64,
    },
    /// Non-finite readings of `sensor` for `duration` s.
    NonFinite {
        /// Which sensor.
        sensor: FaultSensor,
        /// s.
        duration: f64,
    },
    /// The gyro reads 0 for `duration` s.
    GyroDropout {
        /// s.
        duration: f64,
    },
    /// Accelerometer axes clipped at `+-limit` for `duration` s.
    AccelSaturation {
        /// m/s^2.
        limit: f64,
        /// s.
        duration: f64,
    },
    /// Both accelerometers read 0 for `duration` s.
    AccelDropout {
        /// s.
        duration: f64,
    },
    /// The torque limit derated to `factor u_max`, for `duration` s or for
    /// good.
    TorqueDerating {
        /// In `(0, 1]`.
        factor: f64,
        /// s; `None`: until the end of the run.
        duration: Option<f64>,
    },
    /// Both accelerometers hold their readings for `duration` s.
    AccelStuck {
        /// s.
        duration: f64,
    },
    /// The `+r` accelerometer's tangential axis reads `bias` more.
    AccelBiasStep {
        /// m/s^2, non-zero.
        bias: f64,
        /// s; `None`: until the end of the run.
        duration: Option<f64>,
    },
    /// The gyro reads `bias` more.
    GyroBiasStep {
        /// rad/s, non-zero.
        bias: f64,
        /// s; `None`: until the end of the run.
        duration: Option<f64>,
    },
    /// The motor encoder misses `fraction` of its counts for `duration` s.
    EncoderCountLoss {
        /// In `(0, 1]`.
        fraction: f64,
        /// s.
        duration: f64,
    },
}

impl Fault {
    /// The kind's name, as written in `fault = ...`.
    pub fn kind(&self) -> &'static str {
        match self {
            Fault::EncoderStuck { .. } => "encoder_stuck",
            Fault::EncoderSpike { .. } => "encoder_spike",
            Fault::NonFinite { .. } => "non_finite",
            Fault::GyroDropout { .. } => "gyro_dropout",
            Fault::AccelSaturation { .. } => "accel_saturation",
            Fault::AccelDropout { .. } => "accel_dropout",
            Fault::TorqueDerating { .. } => "torque_derating",
            Fault::AccelStuck { .. } => "accel_stuck",
            Fault::AccelBiasStep { .. } => "accel_bias_step",
            Fault::GyroBiasStep { .. } => "gyro_bias_step",
            Fault::EncoderCountLoss { .. } => "encoder_count_loss",
        }
    }

    /// How long it lasts, s (`None`: for good; a spike lasts one sample).
    pub fn duration(&self) -> Option<f64> {
        match *self {
            Fault::EncoderStuck { duration }
            | Fault::NonFinite { duration, .. }
            | Fault::GyroDropout { duration }
            | Fault::AccelSaturation { duration, .. }
            | Fault::AccelDropout { duration }
            | Fault::AccelStuck { duration }
            | Fault::EncoderCountLoss { duration, .. } => Some(duration),
            Fault::EncoderSpike { .. } => Some(0.0),
            Fault::TorqueDerating { duration, .. }
            | Fault::AccelBiasStep { duration, .. }
            | Fault::GyroBiasStep { duration, .. } => duration,
        }
    }
}

/// What a power cycle keeps; see the [module documentation](self).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PowerCycle {
    /// The learned state restored from the last record.
    Restore,
    /// Nothing kept: the drive starts from its configuration.
    Lost,
}

/// One event of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "toml::Table", into = "toml::Table")]
pub struct Event {
    /// The execution it takes effect in (from 0).
    pub execution: u32,
    /// Seconds into that execution, `>= 0` (below the task's period).
    pub at: f64,
    /// Testbed keys (dotted) and their new values.
    pub changes: Vec<(String, toml::Value)>,
    /// A fault, if any.
    pub fault: Option<Fault>,
    /// A power cycle of the drive at the start of the execution, if any.
    pub power_cycle: Option<PowerCycle>,
    /// The program's sequence from this execution on, if it changes
    /// ([`crate::world::program`]).
    pub sequence: Option<Vec<String>>,
}

/// Sections an event may change: the plant and the sensors.
pub const WORLD_SECTIONS: [&str; 4] = ["drive", "friction", "transmission_error", "sensors"];

/// The fault of an event (its `fault` key and the fault's parameters),
/// removed from `t`; errors name the key through `key`.
fn parse_fault(
    t: &mut toml::Table,
    key: &dyn Fn(&str) -> String,
) -> Result<Option<Fault>, SimError> {
    let bad = |k: &str, reason: &str| SimError::invalid(key(k), reason);
    let keys = FaultKeys::take(t, &bad)?;
    let fault = keys.fault(&bad)?;
    keys.check_unused(&fault, &bad)?;
    Ok(fault)
}

/// An event's fault keys, each taken from its table where present.
struct FaultKeys {
    kind: Option<String>,
    duration: Option<f64>,
    limit: Option<f64>,
    factor: Option<f64>,
    bias: Option<f64>,
    fraction: Option<f64>,
    counts: Option<i64>,
    sensor: Option<FaultSensor>,
}

type Bad<'a> = dyn Fn(&str, &str) -> SimError + 'a;

impl FaultKeys {
    /// Takes the fault keys out of `t`, checking each one's type.
    fn take(t: &mut toml::Table, bad: &Bad<'_>) -> Result<Self, SimError> {
        let number = |t: &mut toml::Table, k: &str| -> Result<Option<f64>, SimError> {
            match t.remove(k) {
                None => Ok(None),
                Some(toml::Value::Float(x)) if x.is_finite() => Ok(Some(x)),
                Some(toml::Value::Integer(i)) => Ok(Some(i as f64)),
                Some(toml::Value::Float(_)) => Err(bad(k, "must be finite")),
                Some(_) => Err(bad(k, "must be a number")),
            }
        };
        let kind = match t.remove("fault") {
            None => None,
            Some(toml::Value::String(s)) => Some(s),
            Some(_) => return Err(bad("fault", "must be a string")),
        };
        let duration = number(t, "duration")?;
        let limit = number(t, "limit")?;
        let factor = number(t, "factor")?;
        let bias = number(t, "bias")?;
        let fraction = number(t, "fraction")?;
        let counts = match t.remove("counts") {
            None => None,
            Some(toml::Value::Integer(0)) => return Err(bad("counts", "must not be zero")),
            Some(toml::Value::Integer(i)) => Some(i),
            Some(_) => return Err(bad("counts", "must be an integer")),
        };
        let sensor = match t.remove("sensor") {
            None => None,
            Some(v) => Some(
                FaultSensor::deserialize(v)
                    .map_err(|_| bad("sensor", "must be one of encoder, gyro, accel, all"))?,
            ),
        };
        Ok(FaultKeys {
            kind,
            duration,
            limit,
            factor,
            bias,
            fraction,
            counts,
            sensor,
        })
    }

    /// The fault the keys describe (`None`: the event has none).
    fn fault(&self, bad: &Bad<'_>) -> Result<Option<Fault>, SimError> {
        let FaultKeys {
            kind,
            duration,
            limit,
            factor,
            bias,
            fraction,
            counts,
            sensor,
        } = self;
        let (duration, limit, factor, bias, fraction, counts, sensor) = (
            *duration, *limit, *factor, *bias, *fraction, *counts, *sensor,
        );
        let optional_duration = || {
            duration
                .map(|d| {
                    if d > 0.0 {
                        Ok(d)
                    } else {
                        Err(bad("duration", "must be positive"))
                    }
                })
                .transpose()
        };
        let need_duration = || match duration {
            Some(d) if d > 0.0 => Ok(d),
            Some(_) => Err(bad("duration", "must be positive")),
            None => Err(bad("duration", "is required for this fault")),
        };
        let fault = match kind.as_deref() {
            None => None,
            Some("encoder_stuck") => Some(Fault::EncoderStuck {
                duration: need_duration()?,
            }),
            Some("encoder_spike") => Some(Fault::EncoderSpike {
                counts: counts.ok_or_else(|| bad("counts", "is required for this fault"))?,
            }),
            Some("non_finite") => Some(Fault::NonFinite {
                sensor: sensor.ok_or_else(|| bad("sensor", "is required for this fault"))?,
                duration: need_duration()?,
            }),
            Some("gyro_dropout") => Some(Fault::GyroDropout {
                duration: need_duration()?,
            }),
            Some("accel_saturation") => Some(Fault::AccelSaturation {
                limit: match limit {
                    Some(l) if l > 0.0 => l,
                    Some(_) => return Err(bad("limit", "must be positive")),
                    None => return Err(bad("limit", "is required for this fault")),
                },
                duration: need_duration()?,
            }),
            Some("accel_dropout") => Some(Fault::AccelDropout {
                duration: need_duration()?,
            }),
            Some("torque_derating") => Some(Fault::TorqueDerating {
                factor: match factor {
                    Some(f) if f > 0.0 && f <= 1.0 => f,
                    Some(_) => return Err(bad("factor", "must lie in (0, 1]")),
                    None => return Err(bad("factor", "is required for this fault")),
                },
                duration: optional_duration()?,
            }),
            Some("accel_stuck") => Some(Fault::AccelStuck {
                duration: need_duration()?,
            }),
            Some(kind @ ("accel_bias_step" | "gyro_bias_step")) => {
                let bias = match bias {
                    Some(b) if b != 0.0 => b,
                    Some(_) => return Err(bad("bias", "must not be zero")),
                    None => return Err(bad("bias", "is required for this fault")),
                };
                let duration = optional_duration()?;
                Some(if kind == "accel_bias_step" {
                    Fault::AccelBiasStep { bias, duration }
                } else {
                    Fault::GyroBiasStep { bias, duration }
                })
            }
            Some("encoder_count_loss") => Some(Fault::EncoderCountLoss {
                fraction: match fraction {
                    Some(f) if f > 0.0 && f <= 1.0 => f,
                    Some(_) => return Err(bad("fraction", "must lie in (0, 1]")),
                    None => return Err(bad("fraction", "is required for this fault")),
                },
                duration: need_duration()?,
            }),
            Some(other) => {
                return Err(bad(
                    "fault",
                    &format!(
                        "unknown fault `{other}` (encoder_stuck, encoder_spike, non_finite, \
                         gyro_dropout, accel_saturation, accel_dropout, torque_derating, \
                         accel_stuck, accel_bias_step, gyro_bias_step, encoder_count_loss)"
                    ),
                ))
            }
        };
        Ok(fault)
    }

    /// Refuses the keys that belong to no parameter of `fault`.
    fn check_unused(&self, fault: &Option<Fault>, bad: &Bad<'_>) -> Result<(), SimError> {
        let FaultKeys {
            duration,
            limit,
            factor,
            bias,
            fraction,
            counts,
            sensor,
            ..
        } = self;
        // parameters that belong to no fault of this event
        let used: &[&str] = match fault {
            None => &[],
            Some(Fault::EncoderSpike { .. }) => &["counts"],
            Some(Fault::NonFinite { .. }) => &["sensor", "duration"],
            Some(Fault::AccelSaturation { .. }) => &["limit", "duration"],
            Some(Fault::TorqueDerating { .. }) => &["factor", "duration"],
            Some(Fault::AccelBiasStep { .. } | Fault::GyroBiasStep { .. }) => &["bias", "duration"],
            Some(Fault::EncoderCountLoss { .. }) => &["fraction", "duration"],
            Some(_) => &["duration"],
        };
        for (k, present) in [
            ("duration", duration.is_some()),
            ("limit", limit.is_some()),
            ("factor", factor.is_some()),
            ("bias", bias.is_some()),
            ("fraction", fraction.is_some()),
            ("counts", counts.is_some()),
            ("sensor", sensor.is_some()),
        ] {
            if present && !used.contains(&k) {
                return Err(bad(k, "is not a parameter of this event's fault"));
            }
        }
        Ok(())
    }
}

/// The testbed keys an event changes, as dotted keys (a quoted `"a.b.c"`
/// key and nested tables alike), each checked to be one an event may change.
fn parse_changes(
    t: toml::Table,
    key: &dyn Fn(&str) -> String,
) -> Result<Vec<(String, toml::Value)>, SimError> {
    let bad = |k: &str, reason: &str| SimError::invalid(key(k), reason);
    let mut changes = Vec::new();
    for (k, v) in t {
        crate::world::keys::flatten(&k, v, &mut changes);
    }
    for (k, _) in &changes {
        let section = k.split('.').next().unwrap_or_default();
        if !WORLD_SECTIONS.contains(&section) {
            return Err(SimError::invalid(
                key(k),
                "not a key an event can change: events change the plant and the sensors \
                 (drive, friction, transmission_error, sensors); the controller's sections \
                 are built once before the run",
            ));
        }
        if k == "drive.n" {
            return Err(bad(k, "the gear ratio cannot change during a run"));
        }
        if k == "drive.u_max" {
            return Err(bad(
                k,
                "a derated torque limit is a fault the drive knows of: use \
                 fault = \"torque_derating\" with a factor",
            ));
        }
    }
    Ok(changes)
}

impl Event {
    /// Parses one event table; errors name `events[index].KEY`.
    pub fn parse(index: usize, table: toml::Table) -> Result<Self, SimError> {
        let key = |k: &str| format!("events[{index}].{k}");
        let bad = |k: &str, reason: &str| SimError::invalid(key(k), reason);
        let mut t = table;
        let execution = match t.remove("execution") {
            Some(toml::Value::Integer(i)) if (0..=i64::from(u32::MAX)).contains(&i) => i as u32,
            Some(toml::Value::Integer(_)) => {
                return Err(bad("execution", "must be an execution index >= 0"))
            }
            Some(_) => return Err(bad("execution", "must be an integer")),
            None => return Err(bad("execution", "is required")),
        };
        let at = match t.remove("at") {
            None => 0.0,
            Some(toml::Value::Float(x)) if x.is_finite() => x,
            Some(toml::Value::Integer(i)) => i as f64,
            Some(toml::Value::Float(_)) => return Err(bad("at", "must be finite")),
            Some(_) => return Err(bad("at", "must be a number")),
        };
        if at < 0.0 {
            return Err(bad("at", "must not be negative"));
        }
        let fault = parse_fault(&mut t, &key)?;
        let power_cycle = match t.remove("power_cycle") {
            None => None,
            Some(v) => Some(
                PowerCycle::deserialize(v)
                    .map_err(|_| bad("power_cycle", "must be \"restore\" or \"lost\""))?,
            ),
        };
        if power_cycle.is_some() && at != 0.0 {
            return Err(bad(
                "at",
                "a power cycle happens at the start of an execution (at = 0)",
            ));
        }
        let sequence = match t.remove("sequence") {
            None => None,
            Some(toml::Value::Array(items)) => Some(
                items
                    .into_iter()
                    .map(|v| match v {
                        toml::Value::String(s) => Ok(s),
                        _ => Err(bad("sequence", "must be an array of task names")),
                    })
                    .collect::<Result<Vec<_>, _>>()?,
            ),
            Some(_) => return Err(bad("sequence", "must be an array of task names")),
        };
        if sequence.is_some() && at != 0.0 {
            return Err(bad(
                "at",
                "a program's sequence changes at the start of an execution (at = 0)",
            ));
        }
        let changes = parse_changes(t, &key)?;
        if changes.is_empty() && fault.is_none() && power_cycle.is_none() && sequence.is_none() {
            return Err(SimError::invalid(
                format!("events[{index}]"),
                "changes nothing: give testbed keys, a fault, a power cycle or a sequence",
            ));
        }
        // a key given both as a value and as a section
        crate::world::keys::nest(changes.iter().map(|(k, v)| (k.as_str(), v.clone())))
            .map_err(|e| SimError::invalid(format!("events[{index}]"), e))?;
        Ok(Event {
            execution,
            at,
            changes,
            fault,
            power_cycle,
            sequence,
        })
    }

    /// Parses the `events` array; errors name the event and the key.
    pub fn parse_all(v: toml::Value) -> Result<Vec<Self>, SimError> {
        let toml::Value::Array(items) = v else {
            return Err(SimError::invalid("events", "must be an array of tables"));
        };
        items
            .into_iter()
            .enumerate()
            .map(|(i, item)| match item {
                toml::Value::Table(t) => Event::parse(i, t),
                _ => Err(SimError::invalid(format!("events[{i}]"), "must be a table")),
            })
            .collect()
    }

    /// The changed testbed keys as one nested table (what
    /// [`crate::Testbed::overridden`] takes).
    pub fn changes_table(&self) -> toml::Value {
        crate::world::keys::nest(self.changes.iter().map(|(k, v)| (k.as_str(), v.clone())))
            .expect("an event's keys are checked when it is parsed")
    }
}

impl TryFrom<toml::Table> for Event {
    type Error = String;
    fn try_from(t: toml::Table) -> Result<Self, String> {
        Event::parse(0, t).map_err(|e| e.to_string())
    }
}

impl From<Event> for toml::Table {
    fn from(e: Event) -> Self {
        let mut t = match e.changes_table() {
            toml::Value::Table(t) => t,
            _ => toml::Table::new(),
        };
        t.insert("execution".into(), toml::Value::Integer(e.execution.into()));
        if e.at != 0.0 {
            t.insert("at".into(), toml::Value::Float(e.at));
        }
        if let Some(p) = e.power_cycle {
            let v = toml::Value::try_from(p).expect("a unit variant serialises");
            t.insert("power_cycle".into(), v);
        }
        if let Some(seq) = e.sequence {
            let v = seq.into_iter().map(toml::Value::String).collect();
            t.insert("sequence".into(), toml::Value::Array(v));
        }
        if let Some(f) = e.fault {
            t.insert("fault".into(), toml::Value::String(f.kind().into()));
            let mut put = |k: &str, v: toml::Value| {
                t.insert(k.into(), v);
            };
            match f {
                Fault::EncoderSpike { counts } => put("counts", toml::Value::Integer(counts)),
                Fault::NonFinite { sensor, duration } => {
                    let s = toml::Value::try_from(sensor).expect("a unit variant serialises");
                    put("sensor", s);
                    put("duration", toml::Value::Float(duration));
                }
                Fault::AccelSaturation { limit, duration } => {
                    put("limit", toml::Value::Float(limit));
                    put("duration", toml::Value::Float(duration));
                }
                Fault::TorqueDerating { factor, duration } => {
                    put("factor", toml::Value::Float(factor));
                    if let Some(d) = duration {
                        put("duration", toml::Value::Float(d));
                    }
                }
                Fault::AccelBiasStep { bias, duration }
                | Fault::GyroBiasStep { bias, duration } => {
                    put("bias", toml::Value::Float(bias));
                    if let Some(d) = duration {
                        put("duration", toml::Value::Float(d));
                    }
                }
                Fault::EncoderCountLoss { fraction, duration } => {
                    put("fraction", toml::Value::Float(fraction));
                    put("duration", toml::Value::Float(duration));
                }
                Fault::EncoderStuck { duration }
                | Fault::GyroDropout { duration }
                | Fault::AccelDropout { duration }
                | Fault::AccelStuck { duration } => put("duration", toml::Value::Float(duration)),
            }
        }
        t
    }
}
