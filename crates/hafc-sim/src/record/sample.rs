//! One sample of a run, every signal: what the MCAP logs carry, what
//! `hafc.simulate` returns as arrays and what a [`crate::record::signals::Signals`]
//! selection picks from.
//!
//! Each signal struct is declared through `signals!` ([`crate::flat`]).

use crate::flat::{signals, Flat};
use crate::world::sensors::Reading;

signals! {
    /// Every signal of one sample, as logged.
    pub struct Sample {
        /// Time since the start of the run, s.
        pub t: f64,
        /// Execution index (from 0).
        pub execution: u32,
        /// Plant truth.
        pub plant: PlantSignals,
        /// Sensor readings.
        pub sensors: Reading,
        /// References.
        pub reference: ReferenceSignals,
        /// Compensator terms.
        pub compensator: CompensatorSignals,
        /// Load estimator.
        pub estimator: EstimatorSignals,
    }
}

signals! {
    /// Plant truth at a sample.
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
        /// The drive's temperature rise, K.
        pub temperature: f64,
    }
}

signals! {
    /// References at a sample.
    pub struct ReferenceSignals {
        /// `th_ld` and its derivatives up to snap.
        pub th_ld: [f64; 5],
        /// `th_md`, `th_md'`, `th_md''`.
        pub th_md: [f64; 3],
    }
}

signals! {
    /// Compensator terms at a sample.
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
        /// `muhat` of the load-torque term (7a) (0 with it off).
        pub mu_hat: f64,
        /// `Jlhat` of the payload estimate (9a), kg m^2 (the configured
        /// `J_l` with it off).
        pub j_l_hat: f64,
        /// `Ghat = [G_s, G_c]` of the payload's gravity torque (9b), N m.
        pub g_hat: [f64; 2],
        /// `thhat_l` used by (29), rad.
        pub thhat_l: f64,
        /// Supervisor state (0 = q0, 1 = q1).
        pub mode: u8,
        /// Torque clamped at the limit.
        pub saturated: bool,
    }
}

signals! {
    /// Load estimator at a sample.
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
        /// Estimated accelerometer offsets `[b_a, h_x, h_y]` (rad/s^2, m/s^2,
        /// m/s^2; zero without `[estimator] accel_offset`).
        pub accel_offset: [f64; 3],
    }
}

impl Sample {
    /// Flattened signal names, in the order of [`Sample::flatten`]: the
    /// JSON field paths joined by `.`, array entries with `[i]`, e.g.
    /// `plant.theta_m`, `plant.z[0]`. They match the MCAP log's fields.
    pub fn field_names() -> Vec<String> {
        let mut names = Vec::new();
        <Sample as Flat>::names("", &mut names);
        names
    }

    /// Appends every signal, in the order of [`Sample::field_names`].
    pub fn flatten(&self, out: &mut Vec<f64>) {
        self.push(out);
    }
}
