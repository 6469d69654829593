//! The stress suite: every scheme through a built-in set of plant changes
//! and sensor faults ([`crate::world::scenario`]), each taking effect in the same
//! execution of an otherwise unchanged run, with what each scheme made of
//! it (`hafc stress`).
//!
//! # The cases
//! Built from the testbed in use, so that they scale with it; each starts
//! in execution [`StressOptions::event_execution`], faults a quarter of a
//! period into it (during the forward move):
//!
//! | case | event |
//! |---|---|
//! | `friction_up`, `friction_down` | motor bearing and gear meshing friction (`fc`, `fs`, `sigma2`) x1.5 / x0.5 |
//! | `load_friction_up` | load bearing friction x1.5 |
//! | `payload_x2` | load inertia `J_l` x2 (and the gravity torque `drive.gravity_torque` with it), unknown to the controller |
//! | `encoder_spike` | the motor encoder jumps by 100 counts for one sample |
//! | `encoder_stuck` | the motor encoder holds its reading for 20 ms |
//! | `non_finite_burst` | every sensor reads NaN / +-inf for 20 ms |
//! | `gyro_dropout` | the gyro reads 0 for 0.5 s |
//! | `accel_fault` | both accelerometers read 0 for 0.5 s |
//! | `torque_derating` | the torque limit derated to 60 % for good |
//! | `accel_stuck` | both accelerometers hold their readings for 0.5 s |
//! | `accel_bias_step` | the `+r` accelerometer's tangential axis reads 0.2 m/s^2 more, for good |
//! | `gyro_bias_step` | the gyro reads 0.01 rad/s more, for good |
//! | `encoder_count_loss` | the motor encoder misses one count in 1000 for 0.5 s (the counts stay lost) |
//! | `task_switch` | the testbed's task streamed by a motion controller ([`crate::world::program`]), switched to another (40 % of the distance at 1.5 times the velocity) from the event, and back to the first at twice the event's execution |
//! | `random_moves` | the task streamed, then random point-to-point moves (targets within the task's distance) from the event |
//! | `power_cycle` | the drive switched off and on before the event's execution, its learned state restored from its record |
//! | `no_lookahead` | the task streamed without look-ahead (`depth = 0`): the load compensation in the paper's form for the whole run |
//! | `load_dependent` | the gear meshing's and the load bearing's Coulomb and static levels rise with the torque they carry, by their Coulomb level at the task's peak joint torque (`J_l` times the task's acceleration plus the load's Coulomb level): Coulomb doubles at the peak |
//! | `warm_up` | the drive starts warming up: its friction levels and viscous coefficients fall with the temperature, towards -40 % at the task's friction power (time constant a third of 100 executions: 95 % of the fall within 100) |
//!
//! # What is reported, per case and scheme
//! - `non_finite_torque`, `torque_limit_violations`: samples whose torque
//!   command was not finite, or exceeded the limit in effect.
//! - `peak_load_error`: the largest `|th_l - th_ld|` from the event on, rad.
//! - `load_2norm_before`, `load_2norm_after`: the load 2-norm of the
//!   execution before the event and of the last one, rad.
//! - `recovered_executions`: executions from the event until the load 2-norm
//!   stays within 10 % of its new steady level (the median of the last five
//!   executions); `null` when the last five are not themselves within 10 %
//!   of it (no steady level).
//! - `transitions`: supervisor switches over the run (Hybrid).
//! - `readapted_executions`: executions from the event until the supervisor
//!   is back in `q1` for good (0: it never left; `null`: it did not return,
//!   or the scheme has none).

use crate::error::SimError;
use crate::output::Staging;
use crate::runs::experiment::{par_map, run_scheme, RunOptions, SchemeRun};
use crate::runs::figures::{line_chart, Series};
use crate::world::scenario::{Event, Fault, FaultSensor};
use crate::world::testbed::Testbed;
use hafc_core::Scheme;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Names of the built-in cases, in the order they run.
pub const CASES: [&str; 20] = [
    "friction_up",
    "friction_down",
    "load_friction_up",
    "payload_x2",
    "encoder_spike",
    "encoder_stuck",
    "non_finite_burst",
    "gyro_dropout",
    "accel_fault",
    "torque_derating",
    "accel_stuck",
    "accel_bias_step",
    "gyro_bias_step",
    "encoder_count_loss",
    "task_switch",
    "random_moves",
    "power_cycle",
    "no_lookahead",
    "load_dependent",
    "warm_up",
];

/// The cases that change the motion or power-cycle the drive.
pub const MOTION_CASES: [&str; 4] = ["task_switch", "random_moves", "power_cycle", "no_lookahead"];

/// The cases whose friction comes to depend on the load torque or the
/// temperature.
pub const STATE_DEPENDENT: [&str; 2] = ["load_dependent", "warm_up"];

/// The cases that change the plant by a fixed amount (the others are
/// faults, motion and [`STATE_DEPENDENT`]).
pub const PLANT_CHANGES: [&str; 4] = [
    "friction_up",
    "friction_down",
    "load_friction_up",
    "payload_x2",
];

/// Options of a stress run.
#[derive(Debug, Clone)]
pub struct StressOptions {
    /// Executions per run (at least 6).
    pub executions: u32,
    /// Sensor noise seed.
    pub seed: u64,
    /// Output directory for `stress.json` and the figures; `None` writes
    /// nothing.
    pub out: Option<PathBuf>,
    /// Show a progress bar.
    pub progress: bool,
}

impl StressOptions {
    /// The execution in which every case's event takes effect: a third of the
    /// run, so that Hybrid has settled before and has room to recover after.
    pub fn event_execution(&self) -> u32 {
        self.executions / 3
    }
}

/// One cell of the table: one scheme in one case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Cell {
    /// Samples whose torque command was not finite.
    pub non_finite_torque: u64,
    /// Samples whose torque command exceeded the limit in effect.
    pub torque_limit_violations: u64,
    /// Largest load error from the event on, rad.
    pub peak_load_error: f64,
    /// Load 2-norm of the execution before the event, rad.
    pub load_2norm_before: f64,
    /// Load 2-norm of the last execution, rad.
    pub load_2norm_after: f64,
    /// Executions from the event until the load 2-norm stays within 10 % of
    /// its new steady level; `None` without a steady level.
    pub recovered_executions: Option<u32>,
    /// Supervisor switches over the run.
    pub transitions: u32,
    /// Executions from the event until the supervisor is back in `q1` for
    /// good (Hybrid): 0 when it never left `q1`; `None` when it did not
    /// return, or for a scheme without a supervisor.
    pub readapted_executions: Option<u32>,
}

/// One scheme's run in one case.
#[derive(Debug, Clone)]
pub struct SchemeResult {
    /// The scheme.
    pub scheme: Scheme,
    /// What the run says about the event.
    pub cell: Cell,
    /// The load 2-norm of every execution, rad.
    pub load_2norm: Vec<f64>,
}

/// Every scheme in one case.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// The case's name.
    pub name: String,
    /// One entry per scheme, in the order of [`Scheme::ALL`].
    pub schemes: Vec<SchemeResult>,
}

/// A finished stress run.
#[derive(Debug, Clone)]
pub struct StressReport {
    /// Execution in which the events take effect.
    pub event_execution: u32,
    /// Executions per run.
    pub executions: u32,
    /// One entry per case, in the order of [`CASES`].
    pub cases: Vec<CaseResult>,
    /// Files written.
    pub files: Vec<String>,
}

/// The testbed of case `name` on `tb`, its event at execution `k`.
pub fn case_testbed(tb: &Testbed, name: &str, k: u32) -> Result<Testbed, SimError> {
    let program = |extra: &str| -> Result<Testbed, SimError> {
        let t = &tb.task;
        let text = format!(
            "[program]\nsequence = [\"A\"]\n{extra}\n\
             [[program.tasks]]\nname = \"A\"\n\
             [[program.tasks]]\nname = \"B\"\ndistance = {}\nvelocity = {}\n\
             [[program.tasks]]\nname = \"R\"\nkind = \"random\"\ndistance = {}\nseed = 1\n",
            0.4 * t.distance,
            1.5 * t.velocity,
            t.distance,
        );
        let user: toml::Value =
            toml::from_str(&text).map_err(|e| SimError::invalid("program", e.to_string()))?;
        Testbed {
            events: Vec::new(),
            ..tb.clone()
        }
        .overridden(user)
    };
    let event = |power_cycle, sequence: Option<&str>, at: u32| Event {
        execution: at,
        at: 0.0,
        changes: Vec::new(),
        fault: None,
        power_cycle,
        sequence: sequence.map(|s| vec![s.to_string()]),
    };
    let mut t = match name {
        "task_switch" => {
            let mut t = program("")?;
            t.events = vec![event(None, Some("B"), k), event(None, Some("A"), 2 * k)];
            t
        }
        "random_moves" => {
            let mut t = program("")?;
            t.events = vec![event(None, Some("R"), k)];
            t
        }
        "no_lookahead" => program("depth = 0")?,
        "power_cycle" => Testbed {
            events: vec![event(
                Some(crate::world::scenario::PowerCycle::Restore),
                None,
                k,
            )],
            ..tb.clone()
        },
        _ => Testbed {
            events: case_events(tb, name, k)?,
            ..tb.clone()
        },
    };
    t.validate()?;
    t.events.sort_by_key(|e| e.execution);
    Ok(t)
}

/// The events of the plant-change and fault case `name` on `tb` at
/// execution `k`.
pub fn case_events(tb: &Testbed, name: &str, k: u32) -> Result<Vec<Event>, SimError> {
    let at = tb.task()?.period() / 4.0;
    let f = &tb.friction;
    let scaled = |section: &str, p: &crate::world::plant::FrictionElement, x: f64| {
        [
            (format!("friction.{section}.fc"), p.fc * x),
            (format!("friction.{section}.fs"), p.fs * x),
            (format!("friction.{section}.sigma2"), p.sigma2 * x),
        ]
    };
    let change = |pairs: Vec<(String, f64)>| Event {
        execution: k,
        at: 0.0,
        changes: pairs
            .into_iter()
            .map(|(key, v)| (key, toml::Value::Float(v)))
            .collect(),
        fault: None,
        power_cycle: None,
        sequence: None,
    };
    let fault = |fault: Fault| Event {
        execution: k,
        at,
        changes: Vec::new(),
        fault: Some(fault),
        power_cycle: None,
        sequence: None,
    };
    let motor = |x: f64| {
        let mut v = scaled("motor", &f.motor, x).to_vec();
        v.extend(scaled("gear", &f.gear, x));
        v
    };
    Ok(vec![match name {
        "friction_up" => change(motor(1.5)),
        "friction_down" => change(motor(0.5)),
        "load_friction_up" => change(scaled("load", &f.load, 1.5).to_vec()),
        "payload_x2" => change(vec![
            ("drive.j_l".into(), 2.0 * tb.drive.j_l),
            ("drive.gravity_torque".into(), 2.0 * tb.drive.gravity_torque),
        ]),
        "load_dependent" => {
            let peak = tb.drive.j_l * tb.task.acceleration + f.load.fc;
            change(vec![
                (
                    "friction.gear.load_coefficient".into(),
                    f.gear.fc * tb.drive.n / peak,
                ),
                ("friction.load.load_coefficient".into(), f.load.fc / peak),
            ])
        }
        "warm_up" => {
            // k_th = exp(-kappa R P) with the power P itself k_th times the
            // cold power P0 (levels and viscous parts fall together): -40 %
            // at the fixed point kappa R P0 0.6 = ln(1 / 0.6)
            const FALL: f64 = 0.6;
            const RESISTANCE: f64 = 1.0;
            let kappa = (1.0 / FALL).ln() / (FALL * RESISTANCE * friction_power(tb)?);
            let mut pairs = vec![
                ("friction.thermal.resistance".into(), RESISTANCE),
                (
                    "friction.thermal.time_constant".into(),
                    100.0 * tb.task()?.period() / 3.0,
                ),
            ];
            for section in ["motor", "gear", "load"] {
                pairs.push((format!("friction.{section}.thermal_sensitivity"), kappa));
            }
            change(pairs)
        }
        "encoder_spike" => fault(Fault::EncoderSpike { counts: 100 }),
        "encoder_stuck" => fault(Fault::EncoderStuck { duration: 0.02 }),
        "non_finite_burst" => fault(Fault::NonFinite {
            sensor: FaultSensor::All,
            duration: 0.02,
        }),
        "gyro_dropout" => fault(Fault::GyroDropout { duration: 0.5 }),
        "accel_fault" => fault(Fault::AccelDropout { duration: 0.5 }),
        "accel_stuck" => fault(Fault::AccelStuck { duration: 0.5 }),
        "accel_bias_step" => fault(Fault::AccelBiasStep {
            bias: 0.2,
            duration: None,
        }),
        "gyro_bias_step" => fault(Fault::GyroBiasStep {
            bias: 0.01,
            duration: None,
        }),
        "encoder_count_loss" => fault(Fault::EncoderCountLoss {
            fraction: 1e-3,
            duration: 0.5,
        }),
        "torque_derating" => fault(Fault::TorqueDerating {
            factor: 0.6,
            duration: None,
        }),
        other => {
            return Err(SimError::invalid(
                "case",
                format!("unknown stress case `{other}`"),
            ))
        }
    }])
}

/// The mean friction power of the task on `tb`'s cold plant, W: the three
/// elements' static maps at the reference's speeds, over one period.
fn friction_power(tb: &Testbed) -> Result<f64, SimError> {
    let task = tb.task()?;
    let (f, n, a) = (&tb.friction, tb.drive.n, tb.friction.asymmetry);
    let samples = (task.period() / tb.timing.dt).round().max(1.0) as u32;
    let mut sum = 0.0;
    for i in 0..samples {
        let v = task.sample(f64::from(i) * tb.timing.dt).velocity;
        let vm = n * v;
        sum += ((f.motor.steady(vm, a) + f.gear.steady(vm, a)) * vm).abs()
            + (f.load.steady(v, a) * v).abs();
    }
    Ok(sum / f64::from(samples))
}

/// What one run says about the event at execution `k`.
pub fn cell(run: &SchemeRun, k: u32) -> Cell {
    let ex = &run.executions;
    let k = k as usize;
    let l2: Vec<f64> = ex.iter().map(|e| e.norms.load_2norm).collect();
    let tail = &l2[l2.len().saturating_sub(5)..];
    let mut sorted = tail.to_vec();
    sorted.sort_by(f64::total_cmp);
    let steady = sorted[sorted.len() / 2];
    let within = |x: f64| (x - steady).abs() <= 0.1 * steady;
    let recovered = tail.iter().all(|&x| within(x)).then(|| {
        let last_out = (k..l2.len()).rev().find(|&j| !within(l2[j]));
        last_out.map_or(0, |j| (j + 1 - k) as u32)
    });
    Cell {
        non_finite_torque: run.non_finite_torque,
        torque_limit_violations: run.torque_limit_violations,
        peak_load_error: ex[k..]
            .iter()
            .map(|e| e.norms.load_infnorm)
            .fold(0.0, f64::max),
        load_2norm_before: l2[k.saturating_sub(1)],
        load_2norm_after: l2[l2.len() - 1],
        recovered_executions: recovered,
        transitions: ex.iter().filter(|e| e.mode != e.next_mode).count() as u32,
        readapted_executions: match ex.iter().rposition(|e| e.mode == "q0") {
            _ if !matches!(ex.last(), Some(e) if e.mode == "q1") => None,
            Some(j) if j >= k => Some((j + 1 - k) as u32),
            _ => Some(0),
        },
    }
}

/// Runs every case on every scheme (two runs at a time) and, with an
/// output directory, writes `stress.json` and one figure per case there
/// atomically.
pub fn stress(tb: &Testbed, opts: &StressOptions) -> Result<StressReport, SimError> {
    tb.validate()?;
    if opts.executions < 6 {
        return Err(SimError::invalid("--executions", "must be at least 6"));
    }
    let staging = opts.out.as_deref().map(Staging::new).transpose()?;
    let k = opts.event_execution();
    let mut jobs = Vec::new();
    // each case's testbed at its start identified once (the cases differ
    // by their events, so this is one identification of `tb`)
    let maps = crate::runs::identify::MapCache::new();
    for case in CASES {
        let t = case_testbed(tb, case, k)?;
        let map = maps.get(&t)?;
        for scheme in Scheme::ALL {
            jobs.push((case, scheme, t.clone(), map));
        }
    }
    let bar = crate::output::progress_bar(
        jobs.len() as u64 * u64::from(opts.executions),
        opts.progress,
        "executions",
    );
    let run_opts = RunOptions {
        executions: opts.executions,
        seed: opts.seed,
    };
    let runs = par_map(&jobs, 2, |(_, scheme, t, map)| {
        run_scheme(t, map, *scheme, run_opts, &mut |_| Ok(()), &|| bar.inc(1))
    });
    bar.finish_and_clear();
    let mut report = StressReport {
        event_execution: k,
        executions: opts.executions,
        cases: Vec::new(),
        files: Vec::new(),
    };
    for ((case, scheme, _, _), run) in jobs.iter().zip(runs) {
        let run = run?;
        if report.cases.last().map(|c| c.name.as_str()) != Some(*case) {
            report.cases.push(CaseResult {
                name: case.to_string(),
                schemes: Vec::new(),
            });
        }
        let result = SchemeResult {
            scheme: *scheme,
            cell: cell(&run, k),
            load_2norm: run.executions.iter().map(|e| e.norms.load_2norm).collect(),
        };
        report
            .cases
            .last_mut()
            .expect("pushed")
            .schemes
            .push(result);
    }
    if let Some(staging) = staging {
        staging.write(
            "stress.json",
            &(serde_json::to_string_pretty(&report.json()).expect("serialisable") + "\n"),
        )?;
        let mut files = vec!["stress.json".to_string()];
        for case in &report.cases {
            let name = format!("stress_{}.svg", case.name);
            let mut series: Vec<Series> = case
                .schemes
                .iter()
                .map(|r| Series {
                    name: r.scheme.name().into(),
                    x: (0..r.load_2norm.len()).map(|i| i as f64).collect(),
                    y: r.load_2norm.clone(),
                    markers: false,
                })
                .collect();
            let (lo, hi) = case
                .schemes
                .iter()
                .flat_map(|r| r.load_2norm.iter().copied())
                .fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
            series.push(Series {
                name: "event".into(),
                x: vec![f64::from(k); 2],
                y: vec![lo, hi],
                markers: false,
            });
            line_chart(
                &staging.path().join(&name),
                &format!("Load 2-norm per execution, case {}", case.name),
                "execution (from 0)",
                "rad",
                &series,
            )?;
            files.push(name);
        }
        staging.commit(&files)?;
        report.files = files;
    }
    Ok(report)
}

impl StressReport {
    /// The cell of `case` and `scheme`.
    pub fn cell(&self, case: &str, scheme: Scheme) -> Option<&Cell> {
        self.cases
            .iter()
            .find(|c| c.name == case)
            .and_then(|c| c.schemes.iter().find(|r| r.scheme == scheme))
            .map(|r| &r.cell)
    }

    /// `stress.json`'s content.
    pub fn json(&self) -> serde_json::Value {
        let mut cases = serde_json::Map::new();
        for case in &self.cases {
            let m: BTreeMap<&str, &Cell> = case
                .schemes
                .iter()
                .map(|r| (r.scheme.name(), &r.cell))
                .collect();
            let v = serde_json::to_value(m).expect("serialisable");
            cases.insert(case.name.clone(), v);
        }
        serde_json::json!({
            "cases": cases,
            "executions": self.executions,
            "event_execution": self.event_execution,
        })
    }

    /// The table, as text.
    pub fn table(&self) -> String {
        let mut t = format!(
            "{:<17} {:<8} {:>9} {:>10} {:>11} {:>11} {:>11} {:>9} {:>11} {:>9}\n",
            "case",
            "scheme",
            "non-fin.",
            "limit viol",
            "peak (rad)",
            "before",
            "after",
            "recovered",
            "transitions",
            "back in q1"
        );
        for case in &self.cases {
            for SchemeResult {
                scheme: s, cell: c, ..
            } in &case.schemes
            {
                let rec = c
                    .recovered_executions
                    .map_or("never".to_string(), |r| r.to_string());
                let back = c
                    .readapted_executions
                    .map_or("-".to_string(), |r| r.to_string());
                t.push_str(&format!(
                    "{:<17} {:<8} {:>9} {:>10} {:>11.3e} {:>11.3e} {:>11.3e} {:>9} {:>11} {:>9}\n",
                    case.name,
                    s.name(),
                    c.non_finite_torque,
                    c.torque_limit_violations,
                    c.peak_load_error,
                    c.load_2norm_before,
                    c.load_2norm_after,
                    rec,
                    c.transitions,
                    back
                ));
            }
        }
        t.push_str(&format!(
            "(events in execution {} of {}; before/after: load 2-norm of the execution before the event and of the last one; recovered: executions until the load 2-norm stays within 10 % of its new steady level; back in q1: executions until Hybrid is in q1 again for good)\n",
            self.event_execution, self.executions
        ));
        t
    }
}
