//! Shared fixtures of the closed-loop tests: a rigid one-mass plant whose
//! friction is exactly the modified LuGre model, finely integrated, and a
//! smooth repeated load task.
#![allow(dead_code)]

use hafc_core::controller::ControllerConfig;
use hafc_core::dob::DobConfig;
use hafc_core::joint::JointConfig;
use hafc_core::load_compensation::{LoadCompensationConfig, LoadForm};
use hafc_core::lugre::{LuGreConfig, Sigma};
use hafc_core::observer::ObserverConfig;
use hafc_core::reference::{LoadReference, ReferenceConfig};
use hafc_core::supervisor::SupervisorConfig;
use hafc_core::{CompensatorConfig, LoadAcceleration, Real, Scheme};

pub const N: f64 = 80.0;
pub const JM: f64 = 1e-4;
pub const JL: f64 = 0.2;
/// Low enough that RK4 at the plant's substep (1e-5 s) stays stable at the
/// task's peak speed: beta |v| / g h = 100 * 50 / 0.08 * 1e-5 = 0.63.
pub const BETA: f64 = 100.0;
pub const FC: f64 = 0.08;
pub const FS: f64 = 0.12;
pub const VS: f64 = 5.0;
/// True friction parameters of the test plant.
pub const TRUE: Sigma<f64> = Sigma {
    sigma0: 100.0,
    sigma1: 0.01,
    sigma2: 2e-4,
};

/// Rigid joint: `(Jm + Jl/N^2) th'' = u - F`, `F` the modified LuGre (4)-(6)
/// with the true parameters (and, with `mu > 0`, the load-torque term (7a)
/// at the motor-referred transmitted torque `tau`, held over a sample). RK4
/// with `substeps` per control sample.
#[derive(Clone, Copy, Debug)]
pub struct RigidPlant {
    pub theta: f64,
    pub omega: f64,
    pub z: f64,
    pub accel: f64,
    /// `mu` of (7a) (0: the model (7)).
    pub mu: f64,
    /// `tau = tau_l / N` of (7a), N m.
    pub tau: f64,
    /// The payload's gravity torque `G_s sin th_l + G_c cos th_l` (N m,
    /// load side; `th_l = th / N`), (9b)'s model.
    pub gravity: [f64; 2],
    /// A constant torque on the motor, N m: the direction offset of (31b).
    pub offset: f64,
}

impl RigidPlant {
    pub fn new() -> Self {
        RigidPlant {
            theta: 0.0,
            omega: 0.0,
            z: 0.0,
            accel: 0.0,
            mu: 0.0,
            tau: 0.0,
            gravity: [0.0; 2],
            offset: 0.0,
        }
    }

    /// The true friction (6) and the rate (4) at speed `v` and bristle
    /// state `z`, transcribed here from the method (not hafc-core's
    /// `lugre`, whose agreement with this plant the closed-loop tests
    /// claim): `g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2)` (5),
    /// `z' = v - sigma0 |v| z / g` (4), `F = sigma0 z + sigma1 z' + sigma2 v`.
    pub fn friction_and_rate(v: f64, z: f64) -> (f64, f64) {
        let zd = v - TRUE.sigma0 * v.abs() * z / Self::g(v);
        (TRUE.sigma0 * z + TRUE.sigma1 * zd + TRUE.sigma2 * v, zd)
    }

    /// `g(v)` of (5).
    pub fn g(v: f64) -> f64 {
        FC + (FS - FC) * (-(v / VS) * (v / VS)).exp()
    }

    pub fn friction(v: f64, z: f64) -> f64 {
        Self::friction_and_rate(v, z).0
    }

    fn deriv(&self, s: [f64; 3], u: f64) -> [f64; 3] {
        let (v, z) = (s[1], s[2]);
        let (mut f, zd) = Self::friction_and_rate(v, z);
        if self.mu != 0.0 {
            // (7a): mu c z, c = beta |tau| / g(v)
            f += self.mu * BETA * self.tau.abs() / Self::g(v) * z;
        }
        if self.gravity != [0.0; 2] {
            let (sn, cs) = (s[0] / N).sin_cos();
            f += (self.gravity[0] * sn + self.gravity[1] * cs) / N;
        }
        f += self.offset;
        [v, (u - f) / (JM + JL / (N * N)), zd]
    }

    /// Advances by `dt` with torque `u` held (zero-order hold).
    pub fn advance(&mut self, u: f64, dt: f64, substeps: usize) {
        let h = dt / substeps as f64;
        let mut s = [self.theta, self.omega, self.z];
        for _ in 0..substeps {
            let k1 = self.deriv(s, u);
            let k2 = self.deriv(add(s, k1, h / 2.0), u);
            let k3 = self.deriv(add(s, k2, h / 2.0), u);
            let k4 = self.deriv(add(s, k3, h), u);
            for i in 0..3 {
                s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        self.theta = s[0];
        self.omega = s[1];
        self.z = s[2];
        self.accel = self.deriv(s, u)[1];
    }
}

fn add(s: [f64; 3], k: [f64; 3], h: f64) -> [f64; 3] {
    [s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2]]
}

/// Forward-and-back load task of period `period` (s) and amplitude `amp`
/// (rad): `th_ld = amp/2 (1 - cos(w t))`, smooth in all derivatives.
pub fn task<T: Real>(t: f64, amp: f64, period: f64) -> LoadReference<T> {
    let w = 2.0 * core::f64::consts::PI / period;
    let (s, c) = (w * t).sin_cos();
    let a = amp / 2.0;
    LoadReference {
        theta: T::of(a * (1.0 - c)),
        velocity: T::of(a * w * s),
        acceleration: T::of(a * w * w * c),
        jerk: T::of(-a * w * w * w * s),
        snap: T::of(-a * w * w * w * w * c),
    }
}

/// A compensator for the rigid plant: compliance made negligible
/// (`k_j = 1e9`), gains all positive.
pub fn config<T: Real>(scheme: Scheme, dt: f64) -> CompensatorConfig<T> {
    CompensatorConfig {
        dt: T::of(dt),
        scheme,
        joint: JointConfig {
            n: T::of(N),
            k_j: T::of(1e9),
            d_j: T::zero(),
            j_m: T::of(JM),
            j_l: T::of(JL),
        },
        reference: ReferenceConfig {
            filter_hz: T::of(5.0),
        },
        controller: ControllerConfig {
            k_p: T::of(40.0),
            k_v: T::of(0.03),
            k_i: T::of(0.3),
            u_max: T::of(100.0),
        },
        lugre: LuGreConfig {
            beta: T::of(BETA),
            fc: T::of(FC),
            fs: T::of(FS),
            vs: T::of(VS),
        },
        observer: ObserverConfig {
            gamma: [T::of(1e-2), T::of(1e5), T::of(5.0)],
            gamma3: T::of(0.1),
            gamma4: T::of(0.1),
            k_s: T::of(40.0),
            initial: Sigma {
                sigma0: T::of(TRUE.sigma0 / 2.0),
                sigma1: T::of(TRUE.sigma1 / 2.0),
                sigma2: T::of(TRUE.sigma2 / 2.0),
            },
            load_torque: Default::default(),
        },
        coulomb_fc: T::of(FC / 2.0),
        static_sigma2: T::zero(),
        offset: Default::default(),
        dob: DobConfig {
            bandwidth_hz: T::of(20.0),
            inertia: T::of(JM),
        },
        load: LoadCompensationConfig {
            gamma_rl: T::zero(),
            r_l_initial: T::zero(),
            form: LoadForm::Paper,
        },
        supervisor: SupervisorConfig::recommended(),
        load_acceleration: LoadAcceleration::Desired,
        payload: Default::default(),
    }
}
