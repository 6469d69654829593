//! The testbed's rig: the two-mass plant with its seeded sensors, stepped one
//! control period at a time, with the testbed's events (plant and sensor
//! changes at the start of an execution, faults at their samples) and the
//! drive's computation delay. Every loop that runs the plant (the
//! experiment, each identification experiment, the Python `Plant`) steps
//! this one, so a change to how the plant is stepped is made here once.
//!
//! One control period is, in this order:
//! 1. [`Rig::begin_execution`] at the first sample of an execution (applies
//!    the events of that execution) and [`Rig::derating`] (the torque
//!    limit's fault factor, when it changes);
//! 2. [`Rig::read`]: the sensors at the current state, with the torque
//!    applied during the previous period, faults applied;
//! 3. [`Rig::actuate`]: the controller's command, which reaches the motor at
//!    once or, with `drive.delay`, one period later;
//! 4. [`Rig::advance`]: the plant integrated over the period with the
//!    applied torque held.

use crate::error::SimError;
use crate::world::plant::{Integration, PlantForces, PlantParams, PlantState};
use crate::world::sensors::{FaultInjector, Reading, SensorModel};
use crate::world::testbed::Testbed;

/// The plant, its sensors and the events of one run.
#[derive(Debug)]
pub struct Rig {
    world: Testbed,
    plant: PlantParams,
    sensors: SensorModel,
    faults: FaultInjector,
    stages: Vec<(u32, Testbed)>,
    integration: Integration,
    dt: f64,
    x: PlantState,
    forces: PlantForces,
    sample: u64,
    u_applied: f64,
    u_prev: f64,
    factor: f64,
    load_torque: f64,
    over_limit: u64,
}

impl Rig {
    /// The testbed's plant at rest with its sensors (noise seed `seed`), as
    /// it stands at the start: its events are left out.
    pub fn new(tb: &Testbed, seed: u64) -> Self {
        let world = tb.without_events();
        let plant = world.plant();
        Rig {
            integration: plant.resolving(world.timing.integration(), world.timing.dt),
            plant,
            sensors: SensorModel::new(&world, seed),
            faults: FaultInjector::new(&world, &u64::from),
            stages: Vec::new(),
            dt: world.timing.dt,
            world,
            x: PlantState::default(),
            forces: PlantForces::default(),
            sample: 0,
            u_applied: 0.0,
            u_prev: 0.0,
            factor: 1.0,
            load_torque: 0.0,
            over_limit: 0,
        }
    }

    /// [`Rig::new`] with the testbed's events, for executions whose first
    /// samples `start_of` gives.
    pub fn with_events(
        tb: &Testbed,
        seed: u64,
        start_of: &dyn Fn(u32) -> u64,
    ) -> Result<Self, SimError> {
        Ok(Rig {
            stages: tb.stages()?,
            faults: FaultInjector::new(tb, start_of),
            ..Rig::new(tb, seed)
        })
    }

    /// Applies the plant and sensor changes of execution `ex`'s events, if
    /// it has any (the sensors keep their random state).
    pub fn begin_execution(&mut self, ex: u32) {
        if let Some((_, next)) = self.stages.iter().find(|(k, _)| *k == ex) {
            self.sensors.retune(&self.world, next);
            self.world = next.clone();
            self.plant = self.world.plant();
            self.plant.u_max = self.factor * self.world.drive.u_max;
            self.plant.load_torque = self.load_torque;
            self.integration = self
                .plant
                .resolving(self.world.timing.integration(), self.world.timing.dt);
        }
    }

    /// The torque limit's derating factor when a fault changes it at this
    /// sample (the plant's limit follows; the caller derates its controller).
    pub fn derating(&mut self) -> Option<f64> {
        let f = self.faults.torque_factor(self.sample);
        if f == self.factor {
            return None;
        }
        self.factor = f;
        self.plant.u_max = f * self.world.drive.u_max;
        Some(f)
    }

    /// Reads the sensors at the current state, with the torque applied during
    /// the previous period; the faults active at this sample corrupt the
    /// reading.
    pub fn read(&mut self) -> Reading {
        self.forces = self.plant.forces(&self.x, self.u_applied);
        let mut r = self.sensors.read(&self.x, &self.forces);
        self.faults.apply(self.sample, &mut r);
        r
    }

    /// Takes the controller's command; returns the torque applied over this
    /// period: the command, or with `drive.delay` the previous one. A finite
    /// command above the limit in effect, the derating faults' factor at
    /// this sample times `drive.u_max` (computed here from the events, not
    /// taken from the controller), is counted ([`Rig::over_limit`]); the
    /// plant clamps it.
    pub fn actuate(&mut self, u: f64) -> f64 {
        let limit = self.faults.torque_factor(self.sample) * self.world.drive.u_max;
        if u.is_finite() && u.abs() > limit {
            self.over_limit += 1;
        }
        self.u_applied = if self.world.drive.delay {
            self.u_prev
        } else {
            u
        };
        self.u_prev = u;
        self.u_applied
    }

    /// Integrates the plant over one period with the applied torque held.
    pub fn advance(&mut self) {
        self.plant
            .advance(&mut self.x, self.u_applied, self.dt, self.integration);
        self.sample += 1;
    }

    /// The drive switched off and on: the torque it applied and the one
    /// held for the delay are gone (the plant moves on as it is).
    pub fn power_cycle(&mut self) {
        self.u_applied = 0.0;
        self.u_prev = 0.0;
    }

    /// Puts the plant back at rest (the sensors keep their random state, the
    /// sample count goes on).
    pub fn rest(&mut self) {
        self.x = PlantState::default();
        self.u_applied = 0.0;
        self.u_prev = 0.0;
    }

    /// Puts the plant at rest holding the external load torque `tau_e` of
    /// (2) (N m, load side), as an identification rig's load motor or brake
    /// applies it: the joint starts deflected by `tau_e / k_j`, so that it
    /// transmits `tau_e` in equilibrium (the motor must hold `tau_e / N`).
    pub fn rest_loaded(&mut self, tau_e: f64) {
        self.rest();
        self.load_torque = tau_e;
        self.plant.load_torque = tau_e;
        self.x.theta_l = -tau_e / self.world.drive.k_j;
    }

    /// Finite commands so far above the torque limit in effect when they
    /// were given ([`Rig::actuate`]).
    pub fn over_limit(&self) -> u64 {
        self.over_limit
    }

    /// The torque limit's fault factor in effect (1 without a derating).
    pub fn torque_factor(&self) -> f64 {
        self.factor
    }

    /// The plant's true state.
    pub fn state(&self) -> &PlantState {
        &self.x
    }

    /// Accelerations and forces at the last [`Rig::read`].
    pub fn forces(&self) -> &PlantForces {
        &self.forces
    }

    /// The torque applied over the current period.
    pub fn u_applied(&self) -> f64 {
        self.u_applied
    }

    /// The testbed as it stands now (the events so far applied).
    pub fn world(&self) -> &Testbed {
        &self.world
    }

    /// Samples advanced since the start.
    pub fn sample(&self) -> u64 {
        self.sample
    }

    /// The motor encoder's resolution, rad.
    pub fn motor_resolution(&self) -> f64 {
        self.sensors.motor_resolution()
    }

    /// The total friction referred to the motor side at the last
    /// [`Rig::read`], `F` of (3), N m.
    pub fn friction_total(&self) -> f64 {
        let f = &self.forces.friction;
        f[0] + f[1] + f[2] / self.world.drive.n
    }
}
