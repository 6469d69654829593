//! The virtual testbed: every parameter of the plant, the sensors, the task
//! and the compensator, with a default that mirrors the paper's setup.
//!
//! `hafc testbed` prints the complete default as TOML; any subset of keys
//! can be overridden from a file (`hafc reproduce --testbed FILE`); unknown
//! keys are rejected.
//!
//! # Where the default values come from
//! - **Drive**: gear ratio 80 and 1 kHz control as in the paper. Motor-side
//!   inertia `Jm = 1e-4 kg m^2` (a 400 W servo motor with a harmonic drive's
//!   wave generator). The load inertia and joint stiffness follow from the
//!   paper's anti-resonance (11 Hz) and resonance (19 Hz):
//!   `w_a^2 = k_j / Jl` and `w_r^2 = w_a^2 (1 + Jl / (N^2 Jm))`, so
//!   `Jl = N^2 Jm ((19/11)^2 - 1) = 1.2694 kg m^2` and
//!   `k_j = Jl (2 pi 11)^2 = 6064 N m/rad` (a harmonic drive of the 25 size
//!   class in its low-torque range, in series with the payload's structure).
//!   Joint damping `d_j = 2 * 0.05 * sqrt(k_j Jl) = 8.8 N m s/rad` (5 %).
//!   Torque limit 2 N m (peak torque of such a motor).
//! - **Friction**: motor bearing `Fc = 0.01 N m` (datasheet friction torque of
//!   a 400 W servo), gear meshing `Fc = 0.055 N m` at the input (the no-load
//!   running torque of a harmonic drive of that size), load bearing
//!   `Fc = 1.2 N m` on the load side (a crossed-roller bearing with seals);
//!   static levels 1.5 times the Coulomb levels; Stribeck velocities of a few
//!   rad/s on the motor side; bristle stiffnesses giving pre-sliding
//!   displacements of 1e-5 to 5e-5 rad; bristle damping well below critical.
//!   The load friction deflects the joint by `1.2 / 6064 = 2e-4 rad`: the
//!   offset the load-side compensation removes. Its dependence on the state
//!   ([`crate::world::plant`]: load torque, motor angle, temperature) is off
//!   (`load_coefficient = ripple = thermal_sensitivity = 0`;
//!   `[friction.thermal]` `resistance = 0`, `time_constant = 600 s`); the
//!   stress suite's `load_dependent` and `warm_up` cases switch it on.
//! - **Sensors**: 20,000 count/rev motor encoder and 1,440,000 count/rev load
//!   encoder (the paper's); MEMS gyroscope with 0.05 deg/s/sqrt(Hz) noise,
//!   0.5 deg/s bias, 1e-4 rad/s/sqrt(s) bias random walk; low-noise MEMS
//!   accelerometers (25 ug/sqrt(Hz), the ADXL355 class) at 0.2 m from the axis; horizontal joint axis, so the
//!   accelerometers see gravity in the plane of motion.
//! - **Task**: a 0.5 rad forward move and back with 0.3 s dwells, at
//!   0.8 rad/s, 8 rad/s^2, 150 rad/s^3, 5000 rad/s^4 (load side).
//! - **Identification** (`[identify]`): the velocity sweep of 16 speeds per
//!   direction from 0.2 to 80 rad/s, each for 4 s at its speed up to 100
//!   rad (125 s of motion in all; `duration = 0`: 100 rad each, 3041 s,
//!   every parameter within 0.05 standard errors of it), no settling time
//!   beyond the 20 % of each constant-velocity part that is always skipped
//!   (see [`IdentifySpec`]); with `--load-dependence` the sweep is repeated
//!   against external load torques of 0, 10 and 20 N m (about twice the
//!   task's peak transmitted torque).
//! - **Compensator**: gains chosen for this plant (velocity loop well below the
//!   19 Hz resonance) and the observer initialised at half the identified
//!   values, as in the paper (see [`crate::control::setup::compensator`]).
//! - **FB-A's dual observer** (`observer.gamma3`, `gamma4`): positive, as in
//!   the paper's FB-A experiment. `gamma3 = 0.01` corrects `zhat0` by the
//!   sliding variable: the knee of FB-A's load 2-norm over `gamma3`, the
//!   smallest gain with all but a point of the benefit (docs/changing-world.md gives the
//!   sweep). `gamma4` corrects `zhat1`, which enters `Fhat` only through
//!   `k2 = beta sigma1`; with the paper's `gamma2 = 0` and `sigma1 = 0` that
//!   term is zero and `gamma4` has no effect (0.01, for a configuration that
//!   adapts `k2`).
//! - **The load-torque term** (`[observer.load_torque]`: `gamma`, `gamma5`,
//!   `initial`; [`hafc_core::observer`]): off (all zero), so that the
//!   paper's reproduction runs the paper's model. On a joint whose friction
//!   grows with the torque it carries, `gamma = 100` is the best of 10, 30,
//!   100 and 300 on the default joint, and within 4.2 points of the best of
//!   30, 100 and 300 on six plants of the family (docs/changing-world.md, "The stress
//!   suite").
//! - **The payload estimate** (`[payload]`: `gamma`, `min_factor`,
//!   `max_factor`, `min_acceleration`; [`hafc_core::payload`]): off, so
//!   that the paper's reproduction runs with the configured `J_l`. The
//!   bounds are factors of `drive.j_l` (0.5 and 4 by default) and
//!   `min_acceleration` (1 rad/s^2) is an eighth of the task's peak. Its
//!   gravity torque (9b) (`gravity_gamma`, `gravity_max`, `gravity`) is off
//!   too; `gravity_gamma = 100` is the configuration of docs/changing-world.md (FF-A
//!   diverges at 1000 on 8 of the family's 9 plants with an unbalanced
//!   payload), `gravity_max = 50` N m a third of the joint's peak torque.
//! - **Gravity on the load** (`drive.gravity_torque`, `gravity_offset`): 0,
//!   a balanced load, as the paper's joint.
//! - **Baselines**: FF-S evaluates the identified map (31); DOB's Q-filter at
//!   12 Hz is the best of 8-40 Hz on the default testbed's load 2-norm (the
//!   docs/changing-world.md gives the sweep).

use crate::error::{positive, SimError};
use crate::world::plant::{FrictionElement, Integration, PlantParams, Thermal};
use crate::world::program::Program;
pub use crate::world::program::TaskSpec;
use crate::world::scenario::Event;
use hafc_core::trajectory::{Limits, Task, TaskConfig};
use serde::{Deserialize, Serialize};

mod sections;
pub use sections::*;

/// The complete testbed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Testbed {
    /// Sample time and integration.
    pub timing: Timing,
    /// Drive train.
    pub drive: DriveSpec,
    /// Frictions.
    pub friction: Friction,
    /// Transmission error.
    pub transmission_error: TransmissionError,
    /// Sensors.
    pub sensors: SensorSpec,
    /// Task.
    pub task: TaskSpec,
    /// Feedback gains.
    pub controller: ControllerGains,
    /// Observer gains.
    pub observer: ObserverGains,
    /// Hybrid scheme.
    pub hybrid: Hybrid,
    /// The payload estimate (9a) (`[payload]`; off unless `gamma` is set).
    #[serde(default)]
    pub payload: PayloadGains,
    /// DOB baseline.
    pub dob: DobTuning,
    /// Load estimator.
    pub estimator: EstimatorTuning,
    /// The friction identification the compensators start from.
    pub identify: IdentifySpec,
    /// The motion program a motion controller streams ([`crate::world::program`]);
    /// without one the drive runs its own task (`[task]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub program: Option<Program>,
    /// What changes during a run ([`crate::world::scenario`]); empty by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<Event>,
}

impl Default for Testbed {
    fn default() -> Self {
        let n = 80.0;
        let j_m = 1e-4;
        // (x * x, not powi: powi's result may differ between optimisation levels)
        let ratio = (19.0f64 / 11.0) * (19.0 / 11.0) - 1.0;
        let j_l = n * n * j_m * ratio;
        let w_a = 2.0 * std::f64::consts::PI * 11.0;
        let k_j = j_l * w_a * w_a;
        Testbed {
            timing: {
                let i = Integration::default();
                Timing {
                    dt: 1e-3,
                    substeps: i.substeps,
                    slow_substeps: i.slow_substeps,
                    sliding_substeps: i.sliding_substeps,
                    slaved_rate: i.slaved_rate,
                    slaved_lag: i.lag,
                }
            },
            drive: DriveSpec {
                n,
                j_m,
                j_l,
                k_j,
                d_j: 2.0 * 0.05 * (k_j * j_l).sqrt(),
                u_max: 2.0,
                delay: false,
                gravity_torque: 0.0,
                gravity_offset: 0.0,
            },
            friction: Friction {
                motor: FrictionElement::constant(0.010, 0.015, 10.0, 1000.0, 0.05, 2e-5),
                gear: FrictionElement::constant(0.055, 0.085, 4.0, 2000.0, 0.1, 1.5e-4),
                load: FrictionElement::constant(1.2, 1.8, 0.05, 2e5, 100.0, 0.3),
                asymmetry: 1.0,
                offset: 0.0,
                thermal: Thermal::default(),
            },
            transmission_error: TransmissionError {
                amplitude: 0.0,
                harmonic: 2.0,
                phase: 0.0,
            },
            sensors: SensorSpec {
                encoder_counts: 20_000,
                load_encoder_counts: 1_440_000,
                gyro_noise: 8.7e-4,
                gyro_bias: 8.7e-3,
                gyro_bias_walk: 1e-4,
                accel_noise: 2.5e-4,
                accel_radius: 0.2,
                gravity_in_plane: true,
                ideal: false,
            },
            task: TaskSpec {
                distance: 0.5,
                velocity: 0.8,
                acceleration: 8.0,
                jerk: 150.0,
                snap: 5000.0,
                dwell: 0.3,
            },
            controller: ControllerGains {
                k_p: 40.0,
                k_v: 0.05,
                k_i: 1.0,
            },
            observer: ObserverGains {
                beta: 2000.0,
                gamma: [1e-3, 2e7, 0.0],
                gamma3: 0.01,
                gamma4: 0.01,
                k_s: 30.0,
                load_torque: hafc_core::observer::LoadTorqueConfig::off(),
            },
            hybrid: Hybrid {
                gamma_rl: 1e5,
                filter_hz: 3.0,
                load_form: hafc_core::load_compensation::LoadForm::Anticipating,
                rule: SupervisorRule::Settling,
                enter: hafc_core::supervisor::DEFAULT_ENTER,
                leave: hafc_core::supervisor::DEFAULT_LEAVE,
                delta: hafc_core::supervisor::DEFAULT_DELTA,
            },
            payload: PayloadGains::default(),
            dob: DobTuning { bandwidth_hz: 12.0 },
            estimator: EstimatorTuning {
                offset_walk: 3e-5,
                accel_offset: sections::default_accel_offset(),
                accel_offset_walk: sections::default_accel_offset_walk(),
                accel_offset_start: hafc_core::estimator::OffsetStart::OnBias,
                sliding_speed: 0.05,
                oracle: false,
            },
            identify: IdentifySpec::default(),
            program: None,
            events: Vec::new(),
        }
    }
}

fn non_negative(key: &str, x: f64) -> Result<(), SimError> {
    if !x.is_finite() {
        Err(SimError::invalid(key, "must be finite"))
    } else if x < 0.0 {
        Err(SimError::invalid(key, "must not be negative"))
    } else {
        Ok(())
    }
}

fn lugre(key: &str, f: &FrictionElement, allow_zero: bool) -> Result<(), SimError> {
    let k = |s: &str| format!("{key}.{s}");
    if allow_zero && f.fs == 0.0 && f.fc == 0.0 {
        non_negative(&k("sigma2"), f.sigma2)?;
        return state_dependence(key, f);
    }
    positive(&k("fc"), f.fc)?;
    positive(&k("fs"), f.fs)?;
    if f.fs < f.fc {
        return Err(SimError::invalid(k("fs"), "must not be below fc"));
    }
    positive(&k("vs"), f.vs)?;
    positive(&k("sigma0"), f.sigma0)?;
    non_negative(&k("sigma1"), f.sigma1)?;
    non_negative(&k("sigma2"), f.sigma2)?;
    state_dependence(key, f)
}

/// The keys of an element's load, position and temperature dependence.
fn state_dependence(key: &str, f: &FrictionElement) -> Result<(), SimError> {
    let k = |s: &str| format!("{key}.{s}");
    non_negative(&k("load_coefficient"), f.load_coefficient)?;
    non_negative(&k("ripple"), f.ripple)?;
    if f.ripple >= 1.0 {
        return Err(SimError::invalid(k("ripple"), "must be below 1"));
    }
    positive(&k("ripple_harmonic"), f.ripple_harmonic)?;
    if !f.ripple_phase.is_finite() {
        return Err(SimError::invalid(k("ripple_phase"), "must be finite"));
    }
    non_negative(&k("thermal_sensitivity"), f.thermal_sensitivity)
}

impl Testbed {
    /// [`Testbed::overridden`] before its validation: the keys present in
    /// `user` replaced, its events and program parsed.
    pub(crate) fn overridden_unchecked(&self, mut user: toml::Value) -> Result<Self, SimError> {
        let (events, program) = match &mut user {
            toml::Value::Table(t) => (
                t.remove("events").map(Event::parse_all).transpose()?,
                t.remove("program"),
            ),
            _ => (None, None),
        };
        let program = program
            .map(|v| {
                let mut p = Program::deserialize(v)
                    .map_err(|e| toml_err(format!("program: {}", e.message())))?;
                p.read_recordings(std::path::Path::new("."))?;
                Ok::<_, SimError>(p)
            })
            .transpose()?;
        let mut tb = self.merged(user)?;
        if let Some(events) = events {
            tb.events = events;
        }
        if program.is_some() {
            tb.program = program;
        }
        Ok(tb)
    }

    /// This testbed with `user`'s keys replaced, events kept, not validated.
    fn merged(&self, mut user: toml::Value) -> Result<Self, SimError> {
        // `timing.slow_substeps` follows a `timing.substeps` set without it
        if let Some(t) = user.get_mut("timing").and_then(|t| t.as_table_mut()) {
            if let (Some(n), false) = (t.get("substeps").cloned(), t.contains_key("slow_substeps"))
            {
                t.insert("slow_substeps".into(), n);
            }
        }
        let world = Testbed {
            program: None,
            ..self.without_events()
        };
        let mut base = toml::Value::try_from(world).map_err(|e| toml_err(e.to_string()))?;
        crate::world::keys::merge(&mut base, user, "").map_err(toml_err)?;
        let mut tb: Testbed = base
            .try_into()
            .map_err(|e: toml::de::Error| toml_err(e.to_string()))?;
        tb.events = self.events.clone();
        tb.program = self.program.clone();
        Ok(tb)
    }

    /// This testbed without its events: the world as it is at the start.
    pub fn without_events(&self) -> Self {
        Testbed {
            events: Vec::new(),
            ..self.clone()
        }
    }

    /// The testbed in effect during each execution at which an event takes
    /// effect: `(execution, testbed)` in execution order, each with every
    /// earlier change applied (events of one execution in the order given).
    /// Faults do not change the testbed; their executions appear too.
    pub fn stages(&self) -> Result<Vec<(u32, Testbed)>, SimError> {
        let mut order: Vec<usize> = (0..self.events.len()).collect();
        order.sort_by_key(|&i| self.events[i].execution);
        let mut cur = self.without_events();
        let mut out: Vec<(u32, Testbed)> = Vec::new();
        let period = self.task()?.period();
        for i in order {
            let e = &self.events[i];
            let name = |k: &str| format!("events[{i}].{k}");
            if e.at >= period && self.program.is_none() {
                return Err(SimError::invalid(
                    name("at"),
                    format!("must be below the task's period, {period} s"),
                ));
            }
            if !e.changes.is_empty() {
                cur = cur
                    .merged(e.changes_table())
                    .and_then(|t| {
                        t.validate_world()?;
                        Ok(t)
                    })
                    .map_err(|err| match err {
                        SimError::Invalid {
                            origin,
                            key,
                            reason,
                        } => SimError::Invalid {
                            origin,
                            key: name(&key),
                            reason,
                        },
                        SimError::Toml { path, message } => SimError::Toml {
                            path,
                            message: format!("events[{i}]: {message}"),
                        },
                        other => other,
                    })?;
            }
            match out.last_mut() {
                Some((k, t)) if *k == e.execution => *t = cur.clone(),
                _ => out.push((e.execution, cur.clone())),
            }
        }
        Ok(out)
    }

    /// The complete testbed as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a testbed always serialises")
    }

    /// Checks every section the testbed declares, and every event against
    /// the testbed as it stands when the event takes effect; the error names
    /// the key. [`Testbed::validate`] adds the controller built from them.
    pub(crate) fn check_sections(&self) -> Result<(), SimError> {
        self.validate_world()?;
        positive("timing.dt", self.timing.dt)?;
        if self.timing.sliding_substeps == 0 {
            return Err(SimError::invalid(
                "timing.sliding_substeps",
                "must be at least 1",
            ));
        }
        if self.timing.slaved_rate.is_nan() || self.timing.slaved_rate <= 0.0 {
            return Err(SimError::invalid(
                "timing.slaved_rate",
                "must be positive (inf: never slave)",
            ));
        }
        if self.timing.substeps == 0 {
            return Err(SimError::invalid("timing.substeps", "must be at least 1"));
        }
        let slow = self.timing.slow_substeps;
        if slow == 0 || !self.timing.substeps.is_multiple_of(slow) {
            return Err(SimError::invalid(
                "timing.slow_substeps",
                "must be a divisor of timing.substeps",
            ));
        }
        positive("task.distance", self.task.distance)?;
        self.identify.validate()?;
        let held = self.identify.load_torque / self.drive.n;
        if held > 0.5 * self.drive.u_max {
            return Err(SimError::invalid(
                "identify.load_torque",
                format!(
                    "{} N m needs {held:.3} N m of the motor to hold, more than half of drive.u_max ({}): no room for friction and control",
                    self.identify.load_torque, self.drive.u_max
                ),
            ));
        }
        self.task()?;
        if let Some(p) = &self.program {
            p.validate(&self.task, self.timing.dt)?;
        }
        for (i, e) in self.events.iter().enumerate() {
            if let Some(seq) = &e.sequence {
                let Some(p) = &self.program else {
                    return Err(SimError::invalid(
                        format!("events[{i}].sequence"),
                        "changes a program: the testbed has no [program]",
                    ));
                };
                p.check_sequence(seq, &format!("events[{i}].sequence"))?;
            }
        }
        self.stages()?;
        Ok(())
    }

    /// Checks the plant and the sensors (what events may change).
    fn validate_world(&self) -> Result<(), SimError> {
        let d = &self.drive;
        positive("drive.n", d.n)?;
        positive("drive.j_m", d.j_m)?;
        positive("drive.j_l", d.j_l)?;
        positive("drive.k_j", d.k_j)?;
        non_negative("drive.d_j", d.d_j)?;
        positive("drive.u_max", d.u_max)?;
        non_negative("drive.gravity_torque", d.gravity_torque)?;
        if !d.gravity_offset.is_finite() {
            return Err(SimError::invalid("drive.gravity_offset", "must be finite"));
        }
        if d.gravity_torque > 0.0 && !self.sensors.gravity_in_plane {
            return Err(SimError::invalid(
                "drive.gravity_torque",
                "gravity exerts no torque on a vertical joint axis (sensors.gravity_in_plane = false)",
            ));
        }
        if d.gravity_torque / d.n > 0.5 * d.u_max {
            return Err(SimError::invalid(
                "drive.gravity_torque",
                format!(
                    "{} N m needs {:.3} N m of the motor to hold, more than half of drive.u_max ({})",
                    d.gravity_torque,
                    d.gravity_torque / d.n,
                    d.u_max
                ),
            ));
        }
        lugre("friction.motor", &self.friction.motor, true)?;
        lugre("friction.gear", &self.friction.gear, true)?;
        lugre("friction.load", &self.friction.load, true)?;
        positive("friction.asymmetry", self.friction.asymmetry)?;
        let o = self.friction.offset;
        if !(o.is_finite() && o.abs() < 0.5 * self.drive.u_max) {
            return Err(SimError::invalid(
                "friction.offset",
                format!(
                    "{} N m: must be finite and below half of drive.u_max ({})",
                    crate::error::eng(o),
                    crate::error::eng(self.drive.u_max)
                ),
            ));
        }
        positive(
            "friction.thermal.time_constant",
            self.friction.thermal.time_constant,
        )?;
        non_negative(
            "friction.thermal.resistance",
            self.friction.thermal.resistance,
        )?;
        let te = &self.transmission_error;
        non_negative("transmission_error.amplitude", te.amplitude)?;
        non_negative("transmission_error.harmonic", te.harmonic)?;
        if !te.phase.is_finite() {
            return Err(SimError::invalid(
                "transmission_error.phase",
                "must be finite",
            ));
        }
        let s = &self.sensors;
        if s.encoder_counts == 0 {
            return Err(SimError::invalid(
                "sensors.encoder_counts",
                "must be positive",
            ));
        }
        if s.load_encoder_counts == 0 {
            return Err(SimError::invalid(
                "sensors.load_encoder_counts",
                "must be positive",
            ));
        }
        positive("sensors.gyro_noise", s.gyro_noise)?;
        if !s.gyro_bias.is_finite() {
            return Err(SimError::invalid("sensors.gyro_bias", "must be finite"));
        }
        non_negative("sensors.gyro_bias_walk", s.gyro_bias_walk)?;
        positive("sensors.accel_noise", s.accel_noise)?;
        positive("sensors.accel_radius", s.accel_radius)?;
        Ok(())
    }

    /// The plant.
    pub fn plant(&self) -> PlantParams {
        let d = &self.drive;
        let te = &self.transmission_error;
        PlantParams {
            n: d.n,
            j_m: d.j_m,
            j_l: d.j_l,
            k_j: d.k_j,
            d_j: d.d_j,
            motor: self.friction.motor,
            gear: self.friction.gear,
            load: self.friction.load,
            asymmetry: self.friction.asymmetry,
            te_amplitude: te.amplitude,
            te_harmonic: te.harmonic,
            te_phase: te.phase,
            u_max: d.u_max,
            thermal: self.friction.thermal,
            load_torque: 0.0,
            gravity_torque: d.gravity_torque,
            gravity_offset: d.gravity_offset,
            offset_torque: self.friction.offset,
        }
    }

    /// Anti-resonance and resonance frequencies of the rigid-body-free
    /// two-mass model, Hz.
    pub fn resonances(&self) -> (f64, f64) {
        let d = &self.drive;
        let w_a = (d.k_j / d.j_l).sqrt();
        let w_r = w_a * (1.0 + d.j_l / (d.n * d.n * d.j_m)).sqrt();
        let tau = 2.0 * std::f64::consts::PI;
        (w_a / tau, w_r / tau)
    }

    /// The task's parameters.
    pub fn task_config(&self) -> TaskConfig<f64> {
        let t = &self.task;
        TaskConfig {
            start: 0.0,
            target: t.distance,
            limits: Limits {
                velocity: t.velocity,
                acceleration: t.acceleration,
                jerk: t.jerk,
                snap: t.snap,
            },
            dwell: t.dwell,
        }
    }

    /// The task.
    pub fn task(&self) -> Result<Task<f64>, SimError> {
        Ok(self.task_config().try_build()?)
    }

    /// The load coefficients summed as they act on the motor side: the rise
    /// of the lumped Coulomb level per N m of `|tau_j| / N`, the observers'
    /// `mu` of (7a) for this plant. A sweep against an external load torque
    /// `T` sees this over `1 - mu_l` per N m of `T / N` (the load bearing's
    /// own rise `mu_l` adds to what the joint transmits).
    pub fn lumped_load_coefficient(&self) -> f64 {
        let f = &self.friction;
        f.motor.load_coefficient + f.gear.load_coefficient + f.load.load_coefficient
    }

    /// The friction torque that holds the motor at the constant speed `v`
    /// (rad/s) in steady state: the static maps of the motor bearing and the
    /// gear at `v`, and the load bearing's at `v / N` referred to the motor
    /// side (transmission error left out). What the velocity sweep measures,
    /// without noise or settling.
    pub fn steady_friction(&self, v: f64) -> f64 {
        self.steady_friction_loaded(v, 0.0)
    }

    /// [`Self::steady_friction`] while the joint also holds the external
    /// load torque `tau_e` of (2) (N m, load side; the motor's `tau_e / N`
    /// not included): each element carries its share of the transmitted
    /// torque `tau_j = f_l + tau_e`, which the load bearing's own
    /// load-dependent friction makes implicit (solved by fixed-point
    /// iteration, a contraction for a load coefficient below 1).
    pub fn steady_friction_loaded(&self, v: f64, tau_e: f64) -> f64 {
        let n = self.drive.n;
        let (f, a) = (&self.friction, self.friction.asymmetry);
        let mut f_l = f.load.steady_carrying(v / n, a, tau_e);
        for _ in 0..100 {
            let next = f.load.steady_carrying(v / n, a, f_l + tau_e);
            let done = (next - f_l).abs() <= 1e-15 * next.abs();
            f_l = next;
            if done {
                break;
            }
        }
        let carried = (f_l + tau_e) / n;
        f.motor.steady_carrying(v, a, carried)
            + f.gear.steady_carrying(v, a, carried)
            + f_l / n
            + f.offset
    }
}

/// A TOML error of text that did not come from a file (`from_file` puts the
/// file's name in its place).
pub(crate) fn toml_err(message: String) -> SimError {
    SimError::Toml {
        path: "<testbed>".into(),
        message,
    }
}
