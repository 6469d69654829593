//! Motion programs: what a motion controller streams to the drive, one
//! setpoint per cycle through the look-ahead buffer of
//! [`hafc_core::stream`], instead of the drive's own repeated task.
//!
//! ```toml
//! [program]
//! sequence = ["A", "B", "C"]   # run in turn, one execution each, cycled
//! depth = 98                   # look-ahead, samples (default: the lead plus h, at least 4 h)
//! sends = "all"                # what the controller sends: all, velocity, position
//!
//! [[program.tasks]]            # a repeated snap-limited move, there and back
//! name = "A"                   # limits not given are [task]'s
//! distance = 0.5
//!
//! [[program.tasks]]
//! name = "B"
//! distance = 0.2
//! velocity = 1.2
//!
//! [[program.tasks]]            # point-to-point moves to random targets
//! name = "R"
//! kind = "random"
//! distance = 0.4               # targets uniform in [-0.4, 0.4] rad
//! seed = 7
//!
//! [[program.tasks]]            # at rest
//! name = "P"
//! kind = "pause"
//! duration = 0.5
//! ```
//!
//! # Tasks
//! - `kind = "move"` (the default): the forward-and-back move of [`hafc_core::trajectory`]
//!   from where the joint is, `distance` forward and back with the dwell at
//!   each end; a repeated task, tracked by the supervisor as task number
//!   (its index in `tasks`). Limits (`velocity`, `acceleration`, `jerk`,
//!   `snap`) and `dwell` default to `[task]`'s.
//! - `kind = "random"`: one point-to-point move per execution, from where
//!   the joint is to a target drawn uniformly in `[-distance, distance]` (at
//!   least a tenth of `distance` away), at a velocity limit drawn in
//!   `[0.5, 1]` times `velocity`, then the dwell; seeded by `seed`. Never the
//!   same twice: untracked (no task number).
//! - `kind = "pause"`: at rest for `duration` s; untracked.
//! - `kind = "recorded"`: the setpoints of a CSV file (`file`), another
//!   generator's motion, played from where the joint is; tracked
//!   ([`recorded`]).
//!
//! Each entry of `sequence` is one execution; the sequence is cycled for the
//! run's executions, and an event can replace it from an execution on
//! (`sequence = ["B"]` in an `[[events]]` table, [`crate::world::scenario`]).
//!
//! # The stream
//! The setpoints are generated in advance and pushed one per cycle, `depth`
//! cycles ahead of their execution (the first `depth` before the first
//! cycle). `sends` says what a setpoint carries: `"all"` (position and its
//! four derivatives, as the testbed's own task has them), `"velocity"`
//! (position and velocity, the CiA 402 cyclic-synchronous position mode
//! with a velocity offset), or `"position"`; what is not sent is derived by
//! the stream. With `depth` below the compensator's lead the paper's form of
//! the load compensation runs ([`hafc_core::stream`]).

mod recorded;

pub use recorded::{read_recording, Recording};

use crate::error::{positive, SimError};
use hafc_core::reference::LoadReference;
use hafc_core::supervisor::TaskId;
use hafc_core::trajectory::{Limits, Profile, TaskConfig};
use hafc_core::Setpoint;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

/// What the motion controller sends with each position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sends {
    /// Position and its four derivatives.
    #[default]
    All,
    /// Position and velocity.
    Velocity,
    /// Position only.
    Position,
}

/// The kind of a program's task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskKind {
    /// A repeated forward-and-back move (tracked).
    #[default]
    Move,
    /// Random point-to-point moves (untracked).
    Random,
    /// At rest (untracked).
    Pause,
    /// Another generator's setpoints, from a file (tracked).
    Recorded,
}

/// One task of a program; see the [module documentation](self).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProgramTask {
    /// Its name in `sequence`.
    pub name: String,
    /// What it is.
    #[serde(default)]
    pub kind: TaskKind,
    /// Move: distance forward, rad; random: the range of targets, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance: Option<f64>,
    /// Velocity limit, rad/s (default `task.velocity`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<f64>,
    /// Acceleration limit, rad/s^2 (default `task.acceleration`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceleration: Option<f64>,
    /// Jerk limit, rad/s^3 (default `task.jerk`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jerk: Option<f64>,
    /// Snap limit, rad/s^4 (default `task.snap`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snap: Option<f64>,
    /// Dwell after each move, s (default `task.dwell`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dwell: Option<f64>,
    /// Random: the seed of the targets.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Pause: how long, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    /// Recorded: the setpoint file, relative to the testbed file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Recorded: its setpoints (read from `file` with the testbed, or given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<Recording>,
}

/// A motion program; see the [module documentation](self).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Program {
    /// The tasks.
    pub tasks: Vec<ProgramTask>,
    /// Their order, one execution each, cycled.
    pub sequence: Vec<String>,
    /// Look-ahead, samples (default: the compensator's lead plus
    /// `derivative_step`, at least `4 derivative_step`:
    /// [`hafc_core::StreamConfig::recommended`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth: Option<u32>,
    /// Step of the derivatives the stream derives, samples (default: 8 ms).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub derivative_step: Option<u32>,
    /// What each setpoint carries.
    #[serde(default)]
    pub sends: Sends,
}

/// The repeated task (load side).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// Move distance, rad.
    pub distance: f64,
    /// Velocity limit, rad/s.
    pub velocity: f64,
    /// Acceleration limit, rad/s^2.
    pub acceleration: f64,
    /// Jerk limit, rad/s^3.
    pub jerk: f64,
    /// Snap limit, rad/s^4.
    pub snap: f64,
    /// Dwell at each end, s.
    pub dwell: f64,
}

/// The largest look-ahead the testbed's stream holds, samples.
pub const MAX_DEPTH: u32 = 1600;

/// The stream's capacity in the testbed.
pub const CAPACITY: usize = 2048;

/// The setpoints of a whole run, as the controller sends them.
#[derive(Debug, Clone)]
pub struct Feed {
    /// One per sample, the executions in order (those of the run and those
    /// the controller sends after it), then a tail at rest.
    pub setpoints: Vec<Setpoint<f64>>,
    /// The first sample of each execution, and one past the last.
    pub starts: Vec<u64>,
    /// The program task of each execution (index in `tasks`).
    pub tasks: Vec<usize>,
}

impl ProgramTask {
    /// A move task named `name` with every parameter from `[task]`.
    pub fn named(name: &str) -> Self {
        ProgramTask {
            name: name.into(),
            kind: TaskKind::Move,
            distance: None,
            velocity: None,
            acceleration: None,
            jerk: None,
            snap: None,
            dwell: None,
            seed: None,
            duration: None,
            file: None,
            recording: None,
        }
    }

    fn limits(&self, t: &TaskSpec) -> Limits<f64> {
        Limits {
            velocity: self.velocity.unwrap_or(t.velocity),
            acceleration: self.acceleration.unwrap_or(t.acceleration),
            jerk: self.jerk.unwrap_or(t.jerk),
            snap: self.snap.unwrap_or(t.snap),
        }
    }
}

impl Program {
    /// Checks the program against the testbed's default task `task` (what
    /// a program task leaves out it takes from there); errors name
    /// `program.KEY` (`program.tasks[1].distance`).
    pub fn validate(&self, task: &TaskSpec, dt: f64) -> Result<(), SimError> {
        let bad = |k: String, reason: &str| Err(SimError::invalid(k, reason));
        if self.tasks.is_empty() {
            return bad("program.tasks".into(), "must name at least one task");
        }
        if self.tasks.len() > usize::from(TaskId::MAX) {
            return bad("program.tasks".into(), "too many tasks");
        }
        for (i, t) in self.tasks.iter().enumerate() {
            let key = |k: &str| format!("program.tasks[{i}].{k}");
            if self.tasks[..i].iter().any(|u| u.name == t.name) {
                return bad(key("name"), "is given twice");
            }
            let positive = |k: &str, x: Option<f64>| x.map_or(Ok(()), |v| positive(&key(k), v));
            positive("distance", t.distance)?;
            positive("velocity", t.velocity)?;
            positive("acceleration", t.acceleration)?;
            positive("jerk", t.jerk)?;
            positive("snap", t.snap)?;
            positive("duration", t.duration)?;
            if t.dwell.is_some_and(|d| !(d.is_finite() && d >= 0.0)) {
                return bad(key("dwell"), "must not be negative");
            }
            let not_for = |k: &str, given: bool| {
                if given {
                    bad(key(k), "is not a parameter of this kind of task")
                } else {
                    Ok(())
                }
            };
            if t.kind != TaskKind::Recorded {
                not_for("file", t.file.is_some())?;
                not_for("recording", t.recording.is_some())?;
            }
            // the parameters of a generated motion (move or random), which
            // a pause and a recording do not take
            let motion_keys = [
                ("distance", t.distance.is_some()),
                ("velocity", t.velocity.is_some()),
                ("acceleration", t.acceleration.is_some()),
                ("jerk", t.jerk.is_some()),
                ("snap", t.snap.is_some()),
                ("dwell", t.dwell.is_some()),
                ("seed", t.seed.is_some()),
            ];
            match t.kind {
                TaskKind::Move => {
                    not_for("seed", t.seed.is_some())?;
                    not_for("duration", t.duration.is_some())?;
                    TaskConfig {
                        start: 0.0,
                        target: t.distance.unwrap_or(task.distance),
                        limits: t.limits(task),
                        dwell: t.dwell.unwrap_or(task.dwell),
                    }
                    .try_build()
                    .map_err(|e| SimError::invalid(key("distance"), e.to_string()))?;
                }
                TaskKind::Random => {
                    not_for("duration", t.duration.is_some())?;
                    if t.distance.is_none() {
                        return bad(key("distance"), "is required for random moves");
                    }
                }
                TaskKind::Recorded => {
                    for (k, given) in motion_keys {
                        not_for(k, given)?;
                    }
                    not_for("duration", t.duration.is_some())?;
                    match &t.recording {
                        Some(r) => r.validate(&key("recording"), dt)?,
                        None => {
                            return bad(
                                key("file"),
                                "is required for a recorded task (its setpoints)",
                            )
                        }
                    }
                }
                TaskKind::Pause => {
                    for (k, given) in motion_keys {
                        not_for(k, given)?;
                    }
                    if t.duration.is_none() {
                        return bad(key("duration"), "is required for a pause");
                    }
                }
            }
        }
        self.check_sequence(&self.sequence, "program.sequence")?;
        if self.depth.is_some_and(|d| d > MAX_DEPTH) {
            return bad(
                "program.depth".into(),
                &format!("at most {MAX_DEPTH} samples"),
            );
        }
        if self.derivative_step.is_some_and(|h| h == 0 || h > 100) {
            return bad("program.derivative_step".into(), "must lie in 1..=100");
        }
        Ok(())
    }

    /// Checks that `seq` names tasks of the program.
    pub fn check_sequence(&self, seq: &[String], key: &str) -> Result<(), SimError> {
        if seq.is_empty() {
            return Err(SimError::invalid(key, "must name at least one task"));
        }
        for (i, name) in seq.iter().enumerate() {
            if !self.tasks.iter().any(|t| &t.name == name) {
                return Err(SimError::invalid(
                    format!("{key}[{i}]"),
                    format!("`{name}` is not a task of the program"),
                ));
            }
        }
        Ok(())
    }

    /// The setpoints of `executions` executions, the sequence replaced by
    /// `changes` (`(execution, sequence)`, in execution order) from their
    /// executions on; then the program goes on for at least `tail` samples
    /// (what the look-ahead of the last executions sees: the controller
    /// keeps running the program after the run stops observing), and ends
    /// at rest.
    pub fn feed(
        &self,
        task: &TaskSpec,
        dt: f64,
        executions: u32,
        changes: &[(u32, Vec<String>)],
        tail: u32,
    ) -> Result<Feed, SimError> {
        let mut feed = Feed {
            setpoints: Vec::new(),
            starts: Vec::new(),
            tasks: Vec::new(),
        };
        let mut pos = 0.0;
        let mut draws = vec![0u64; self.tasks.len()];
        let mut ex = 0;
        while ex < executions
            || feed
                .starts
                .get(executions as usize)
                .is_none_or(|&s| (feed.setpoints.len() as u64) < s + u64::from(tail))
        {
            let (from, seq) = changes
                .iter()
                .rev()
                .find(|(k, _)| *k <= ex)
                .map_or((0, &self.sequence), |(k, s)| (*k, s));
            let name = &seq[((ex - from) as usize) % seq.len()];
            let index = self
                .tasks
                .iter()
                .position(|t| &t.name == name)
                .ok_or_else(|| {
                    SimError::invalid("program.sequence", format!("no task `{name}`"))
                })?;
            let t = &self.tasks[index];
            feed.starts.push(feed.setpoints.len() as u64);
            feed.tasks.push(index);
            let dwell = t.dwell.unwrap_or(task.dwell);
            let id =
                matches!(t.kind, TaskKind::Move | TaskKind::Recorded).then_some(index as TaskId);
            if let (TaskKind::Recorded, Some(rec)) = (t.kind, &t.recording) {
                let shift = pos - rec.position[0];
                for i in 0..rec.position.len() {
                    let sp = self.recorded(rec, i, shift);
                    feed.setpoints.push(sp.of_task(id, i == 0));
                }
                pos = rec.position[rec.position.len() - 1] + shift;
                ex += 1;
                continue;
            }
            let samples: Vec<LoadReference<f64>> = match t.kind {
                TaskKind::Move => {
                    let task = TaskConfig {
                        start: pos,
                        target: pos + t.distance.unwrap_or(task.distance),
                        limits: t.limits(task),
                        dwell,
                    }
                    .try_build()?;
                    let n = (task.period() / dt).round() as u32;
                    (0..n).map(|i| task.sample(f64::from(i) * dt)).collect()
                }
                TaskKind::Random => {
                    let range = t.distance.unwrap_or(1.0);
                    let seed = t.seed.unwrap_or(0) ^ (draws[index] << 32);
                    draws[index] += 1;
                    let mut rng = StdRng::seed_from_u64(seed);
                    let target = loop {
                        let x = rng.random_range(-range..=range);
                        if (x - pos).abs() >= 0.1 * range {
                            break x;
                        }
                    };
                    let mut limits = t.limits(task);
                    limits.velocity *= rng.random_range(0.5..=1.0);
                    let p = Profile::try_new(pos, target, &limits)?;
                    let n = ((p.duration() + dwell) / dt).round() as u32;
                    (0..n).map(|i| p.sample(f64::from(i) * dt)).collect()
                }
                TaskKind::Pause | TaskKind::Recorded => {
                    let n = (t.duration.unwrap_or(0.0) / dt).round().max(1.0) as u32;
                    vec![LoadReference::at_rest(pos); n as usize]
                }
            };
            for (i, r) in samples.iter().enumerate() {
                feed.setpoints.push(self.setpoint(r).of_task(id, i == 0));
            }
            pos = samples.last().map_or(pos, |r| r.theta);
            ex += 1;
        }
        feed.starts.push(feed.setpoints.len() as u64);
        for i in 0..tail.max(1) {
            let rest = self.setpoint(&LoadReference::at_rest(pos));
            feed.setpoints.push(rest.of_task(None, i == 0));
        }
        Ok(feed)
    }

    /// What the controller sends of sample `i` of the recording `rec`, its
    /// position shifted by `shift`.
    fn recorded(&self, rec: &Recording, i: usize, shift: f64) -> Setpoint<f64> {
        let at = |c: &Option<Vec<f64>>| c.as_ref().map(|c| c[i]);
        Setpoint {
            velocity: at(&rec.velocity).filter(|_| self.sends != Sends::Position),
            acceleration: at(&rec.acceleration).filter(|_| self.sends == Sends::All),
            torque: at(&rec.torque).unwrap_or(0.0),
            ..Setpoint::position(rec.position[i] + shift)
        }
    }

    /// Reads the setpoint files of the recorded tasks that name one and do
    /// not hold their setpoints yet, relative to `dir`.
    pub fn read_recordings(&mut self, dir: &std::path::Path) -> Result<(), SimError> {
        for (i, t) in self.tasks.iter_mut().enumerate() {
            let (Some(file), None) = (&t.file, &t.recording) else {
                continue;
            };
            let path = dir.join(file);
            let text = std::fs::read_to_string(&path).map_err(|e| {
                SimError::invalid(
                    format!("program.tasks[{i}].file"),
                    format!("{}: {e}", path.display()),
                )
            })?;
            t.recording = Some(read_recording(&text, &path.display().to_string())?);
        }
        Ok(())
    }

    /// What the controller sends of `r`.
    fn setpoint(&self, r: &LoadReference<f64>) -> Setpoint<f64> {
        match self.sends {
            Sends::All => Setpoint::from_reference(r),
            Sends::Velocity => Setpoint {
                velocity: Some(r.velocity),
                ..Setpoint::position(r.theta)
            },
            Sends::Position => Setpoint::position(r.theta),
        }
    }
}
