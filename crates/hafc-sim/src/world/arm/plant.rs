//! The arm's plant: Spong's reduced model of an arm with elastic joints
//! (M. W. Spong, "Modeling and control of elastic joint robots", ASME J.
//! Dyn. Syst. Meas. Control 109(4), 1987), each joint's drive side exactly
//! the single joint's ([`crate::world::plant`]):
//!
//! ```text
//! M(q) q'' + C(q, q') q' + g(q) = tau_J - f_l(q') - tau_e             (link side)
//! Jm_i th_m,i'' + f_m,i + f_h,i = u_i - (1/N_i + e_i') tau_J,i         (1), per joint
//! tau_J,i = k_i (th_m,i/N_i + e_i - q_i) + d_i (th_m,i'/N_i + e_i' th_m,i' - q_i')
//! ```
//!
//! The link side is the rigid-body chain with the payload
//! ([`super::dynamics`]); each joint's load-bearing friction `f_l` acts at
//! its link speed `q_i'`, its motor bearing and gear meshing frictions at
//! its motor speed, each a LuGre element with the single joint's options
//! (levels that rise with the torque carried, ripple with the motor angle,
//! fall with the temperature). In the reduced model the motors' rotors
//! turn about their own axes only: the armature `Jm` is on the motor side,
//! never counted in `M(q)` (a URDF that carries a reflected armature in
//! its link inertias counts it twice: the shipped arms' do not).
//!
//! # Integration
//! The torques are held over each control period, split into `substeps`
//! RK4 substeps of the whole state (every joint's
//! `(th_m, th_m', q, q', z_m, z_h, z_l)`), `q''` from the forward dynamics
//! (a Cholesky factorisation of `M(q)` at each stage). A bristle state
//! that is stiff over the substep (`sigma0 |v| / g h > 1`) is frozen in
//! the RK4 stages and advanced by two exact half steps of its linear ODE
//! around them (Strang splitting), unconditionally stable: the single
//! joint's treatment [`crate::world::plant::Integration::split`].
//!
//! The substeps are at least the configured number, and enough that the
//! arm's stiffest linear mode at the period's start is resolved
//! ([`ArmPlant::substeps`], the single joint's rule,
//! `PlantParams::mode_rates` against the inertia each joint moves,
//! `(M^-1)_ii`, with `w h <= 2`): a light link on a stiff joint with a
//! damped bristle (the Manutec r3's wrist, 0.0035 kg m^2 on 1e5 N m/rad,
//! its bearing's bristle damping 100 N m s/rad) needs twice the single
//! joint's eight substeps; explicit RK4 is unstable past `w h` of about
//! 2.8. The single joint's shortcuts (slaved states, fewer substeps in sliding) are
//! not taken here: with the inertia a matrix, a slaved state's impulse and
//! its lag's inertia act through `M(q)^-1` on every link.

use super::dynamics::Chain;
use crate::error::SimError;
use crate::world::plant::{state, substeps_for, vector, PlantParams, PlantState};
use nalgebra::DVector;

/// An arm's plant: the chain and a drive per joint.
#[derive(Debug, Clone)]
pub struct ArmPlant {
    /// The rigid-body chain, with the payload.
    pub chain: Chain,
    /// Each joint's drive, from the base out (its `j_l` and
    /// `gravity_torque` unused: the chain's).
    pub drives: Vec<PlantParams>,
}

/// The arm's state: every joint's, its `theta_l` and `omega_l` the link's
/// angle `q_i` and speed `q_i'`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ArmState {
    /// Per joint, from the base out.
    pub joints: Vec<PlantState>,
}

impl ArmState {
    /// The link angles `q`, rad.
    pub fn q(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.theta_l).collect()
    }

    /// The link speeds `q'`, rad/s.
    pub fn qd(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.omega_l).collect()
    }
}

/// Per joint `[th_m, th_m', q, q', z_m, z_h, z_l]` (the single joint's
/// vector, its load the link).
type Joint = [f64; 7];

impl ArmPlant {
    /// The plant of `chain` with `drives`, one per joint.
    ///
    /// # Errors
    /// `arm.joints` when the counts differ.
    pub fn new(chain: Chain, drives: Vec<PlantParams>) -> Result<Self, SimError> {
        if drives.len() != chain.dof() {
            return Err(SimError::invalid(
                "arm.joints",
                format!(
                    "{} drives for the {} joints of the chain",
                    drives.len(),
                    chain.dof()
                ),
            ));
        }
        Ok(ArmPlant { chain, drives })
    }

    /// The arm at rest at the link angles `q`, each motor where its joint
    /// holds the link's share of gravity (`tau_J = g(q)`: `th_m = N (q +
    /// g_i / k_i)`, the transmission error aside), the bristles relaxed.
    pub fn at_rest(&self, q: &[f64]) -> ArmState {
        let g = self.chain.gravity_torques(q);
        ArmState {
            joints: self
                .drives
                .iter()
                .zip(q)
                .enumerate()
                .map(|(i, (d, &qi))| PlantState {
                    theta_m: d.n * (qi + g[i] / d.k_j),
                    theta_l: qi,
                    ..PlantState::default()
                })
                .collect(),
        }
    }

    /// The derivative of the joints' vectors `y` (temperatures `temp`) with
    /// the torques `u`, the bristle states `frozen` held; `None` where
    /// `M(q)` is not positive definite.
    fn deriv(
        &self,
        y: &[Joint],
        temp: &[f64],
        u: &[f64],
        frozen: &[[bool; 3]],
    ) -> Option<Vec<Joint>> {
        let n = y.len();
        let mut d = vec![[0.0; 7]; n];
        let mut link = vec![0.0; n];
        for i in 0..n {
            let s = state(&y[i], temp[i]);
            let (alpha_m, tau, zd) = self.drives[i].drive_side(&s, u[i], frozen[i]);
            link[i] = tau;
            d[i] = [y[i][1], alpha_m, y[i][3], 0.0, zd[0], zd[1], zd[2]];
        }
        let q: Vec<f64> = y.iter().map(|j| j[2]).collect();
        let qd: Vec<f64> = y.iter().map(|j| j[3]).collect();
        let qdd = self.chain.forward_dynamics(&q, &qd, &link)?;
        for i in 0..n {
            d[i][3] = qdd[i];
        }
        Some(d)
    }

    /// The accelerations at `s` with the torques `u`: each link's `q''`
    /// and each motor's `th_m''`.
    pub fn accelerations(&self, s: &ArmState, u: &[f64]) -> Option<(DVector<f64>, Vec<f64>)> {
        let y: Vec<Joint> = s.joints.iter().map(vector).collect();
        let temp: Vec<f64> = s.joints.iter().map(|j| j.temperature).collect();
        let d = self.deriv(&y, &temp, u, &vec![[false; 3]; y.len()])?;
        Some((
            DVector::from_iterator(d.len(), d.iter().map(|j| j[3])),
            d.iter().map(|j| j[1]).collect(),
        ))
    }

    /// Advances `s` by `dt` with the torques `u` held (each clamped to its
    /// drive's limit), in `substeps` RK4 substeps (see the module
    /// documentation).
    ///
    /// # Errors
    /// `arm` when `M(q)` stops being positive definite (a chain that is
    /// not a physical one), the state then as it was.
    pub fn advance(
        &self,
        s: &mut ArmState,
        u: &[f64],
        dt: f64,
        substeps: u32,
    ) -> Result<(), SimError> {
        let u: Vec<f64> = u
            .iter()
            .zip(&self.drives)
            .map(|(&u, d)| u.clamp(-d.u_max, d.u_max))
            .collect();
        let start = s.clone();
        let substeps = self.substeps(s, dt, substeps);
        let h = dt / f64::from(substeps);
        for _ in 0..substeps {
            if self.substep(s, &u, h).is_none() {
                *s = start;
                return Err(SimError::invalid(
                    "arm",
                    "the inertia matrix is not positive definite",
                ));
            }
        }
        for ((j, d), &u) in s.joints.iter_mut().zip(&self.drives).zip(&u) {
            d.advance_temperature(j, u, dt);
        }
        Ok(())
    }

    /// The substeps a period of `dt` from `s` takes: `at_least` (at least
    /// 1), or more where a mode's rate `w` (a stiffness's `sqrt(k / J)`, a
    /// damping's `d / J`) exceeds 2 / h.
    pub fn substeps(&self, s: &ArmState, dt: f64, at_least: u32) -> u32 {
        let inverse = self
            .chain
            .mass_matrix(&s.q())
            .cholesky()
            .map(|c| c.inverse());
        let rate = self
            .drives
            .iter()
            .enumerate()
            .map(|(i, d)| {
                // the inertia a link's joint moves: (M^-1)_ii
                let link = inverse.as_ref().map_or(f64::INFINITY, |m| 1.0 / m[(i, i)]);
                d.mode_rates(link).1
            })
            .fold(0.0, f64::max);
        substeps_for(rate, dt).max(at_least)
    }

    fn substep(&self, s: &mut ArmState, u: &[f64], h: f64) -> Option<()> {
        let frozen: Vec<[bool; 3]> = s
            .joints
            .iter()
            .zip(&self.drives)
            .map(|(j, d)| d.stiff_states(j, h))
            .collect();
        let half = |s: &mut ArmState| {
            for ((j, d), f) in s.joints.iter_mut().zip(&self.drives).zip(&frozen) {
                d.advance_frozen(j, *f, 0.5 * h);
            }
        };
        half(s);
        let temp: Vec<f64> = s.joints.iter().map(|j| j.temperature).collect();
        let y: Vec<Joint> = s.joints.iter().map(vector).collect();
        let at = |d: &[Joint], c: f64| -> Vec<Joint> {
            y.iter()
                .zip(d)
                .map(|(y, d)| std::array::from_fn(|i| y[i] + c * d[i]))
                .collect()
        };
        let k1 = self.deriv(&y, &temp, u, &frozen)?;
        let k2 = self.deriv(&at(&k1, 0.5 * h), &temp, u, &frozen)?;
        let k3 = self.deriv(&at(&k2, 0.5 * h), &temp, u, &frozen)?;
        let k4 = self.deriv(&at(&k3, h), &temp, u, &frozen)?;
        for (i, j) in s.joints.iter_mut().enumerate() {
            let y1: Joint = std::array::from_fn(|k| {
                y[i][k] + h / 6.0 * (k1[i][k] + 2.0 * k2[i][k] + 2.0 * k3[i][k] + k4[i][k])
            });
            *j = state(&y1, temp[i]);
        }
        half(s);
        Some(())
    }

    /// The arm's mechanical energy at `s`, J: the links' kinetic and
    /// gravitational energy, the rotors' kinetic energy and the joints'
    /// elastic energy (the transmission error aside: an arm without it
    /// conserves this without friction and damping).
    pub fn energy(&self, s: &ArmState) -> f64 {
        let (kinetic, potential) = self.chain.energy(&s.q(), &s.qd());
        let drives: f64 = s
            .joints
            .iter()
            .zip(&self.drives)
            .map(|(j, d)| {
                let defl = j.theta_m / d.n - j.theta_l;
                0.5 * d.j_m * j.omega_m * j.omega_m + 0.5 * d.k_j * defl * defl
            })
            .sum();
        kinetic + potential + drives
    }
}
