//! The integration of a control period: RK4 substeps with each bristle
//! state slow, fast or slaved by its rate (the [plant's
//! documentation](super), "Integration").

use super::friction::{Curves, FastLuGre, FrictionElement, Level, NOMINAL};
use super::{PlantForces, PlantParams, PlantState};
use hafc_core::lugre;

/// The plant with its divisions precomputed.
#[derive(Debug, Clone, Copy)]
pub(super) struct Fast<'a> {
    pub(super) p: &'a PlantParams,
    pub(super) inv_n: f64,
    pub(super) inv_jm: f64,
    pub(super) inv_jl: f64,
    // motor bearing, gear meshing (at th_m'), load bearing (at th_l')
    pub(super) el: [FastLuGre; 3],
    /// Some element's friction depends on the state.
    pub(super) modulated: bool,
    /// The curves carry their slopes (for the slaved states' lag).
    pub(super) slopes: bool,
}

/// How a substep treats each bristle state (see [`Fast::substep`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct Treatment {
    /// Frozen in the RK4 stages (fast, advanced exactly around them, or
    /// slaved).
    pub(super) frozen: [bool; 3],
    /// On its (quasi-)steady state.
    pub(super) slaved: [bool; 3],
    /// The slaved states keep their lag.
    pub(super) lag: bool,
}

/// What a substep may meet (see [`Fast::substep`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Allow {
    /// Every bristle state slaved.
    Slaved,
    /// No fast state.
    SlavedOrSlow,
    /// Anything.
    Any,
}

/// How [`PlantParams::advance`] integrates a control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Integration {
    /// Substeps per period where a bristle state is fast: neither slaved
    /// nor slow enough for RK4 (`1 < a h`).
    pub substeps: u32,
    /// Substeps per period where every bristle state is slaved or slow
    /// (stick, pre-sliding, reversals); a divisor of `substeps`, which
    /// disables the shortcut.
    pub slow_substeps: u32,
    /// Substeps per period when every bristle state is slaved throughout
    /// (sliding); `slow_substeps` or more disables the shortcut.
    pub sliding_substeps: u32,
    /// A bristle state is slaved when its rate `sigma0 |v| / g` times the
    /// fine substep (`dt / substeps`) exceeds this; infinite: never (the
    /// states are then integrated, or frozen and advanced exactly).
    pub slaved_rate: f64,
    /// A slaved state keeps its first-order lag behind the steady state
    /// (and the inertia the lag adds); `false`: it sits on the steady state.
    pub lag: bool,
}

impl Integration {
    /// `substeps` RK4 substeps with the stiff bristle states frozen and
    /// advanced exactly (Strang splitting), never slaved.
    pub const fn split(substeps: u32) -> Self {
        Integration {
            substeps,
            slow_substeps: substeps,
            sliding_substeps: substeps,
            slaved_rate: f64::INFINITY,
            lag: false,
        }
    }

    /// The slaved states with their lag, the testbed's default: periods
    /// where no bristle state is fast in 4 substeps, 8 where one is, sliding
    /// periods in 1; slaved from `a h_f > 1` (`h_f = dt / 8`).
    pub const fn lagged() -> Self {
        Integration {
            substeps: 8,
            slow_substeps: 4,
            sliding_substeps: 1,
            slaved_rate: 1.0,
            lag: true,
        }
    }

    /// The slaved states on their steady state, without the lag: 8
    /// substeps wherever a state is not slaved, sliding periods in 1,
    /// slaved from `a h_f > 5` (the baseline the lagged integration is
    /// measured against).
    pub const fn steady() -> Self {
        Integration {
            substeps: 8,
            slow_substeps: 8,
            sliding_substeps: 1,
            slaved_rate: 5.0,
            lag: false,
        }
    }
}

impl Default for Integration {
    fn default() -> Self {
        Integration::lagged()
    }
}

impl Fast<'_> {
    /// The joint torque `tau_j` and the transmission ratio `1/N + e'`.
    #[inline]
    pub(super) fn joint_torque(&self, s: &PlantState) -> (f64, f64) {
        let p = self.p;
        let (e, de) = p.te(s.theta_m);
        let ratio = self.inv_n + de;
        let defl = s.theta_m * self.inv_n + e - s.theta_l;
        let rate = ratio * s.omega_m - s.omega_l;
        (p.k_j * defl + p.d_j * rate, ratio)
    }

    /// The payload's gravity torque `m g l cos(th_l + alpha)` of (2), N m.
    #[inline]
    pub(super) fn gravity(&self, theta_l: f64) -> f64 {
        let p = self.p;
        if p.gravity_torque == 0.0 {
            0.0
        } else {
            p.gravity_torque * (theta_l + p.gravity_offset).cos()
        }
    }

    /// Each element's modulation at the state `s`.
    #[inline]
    pub(super) fn levels(&self, s: &PlantState) -> [Level; 3] {
        if !self.modulated {
            return [NOMINAL; 3];
        }
        let p = self.p;
        let tau = self.joint_torque(s).0.abs();
        let carried = [tau * self.inv_n, tau * self.inv_n, tau];
        let el = [&p.motor, &p.gear, &p.load];
        std::array::from_fn(|i| el[i].level(carried[i], s.theta_m, s.temperature))
    }

    /// `1 / (J + m)` of a side of inertia `J` (`1 / J` given) with the slaved
    /// states' added inertia `m`, at least `J / 2`.
    #[inline]
    pub(super) fn inverse_inertia(&self, inv_j: f64, j: f64, m: f64) -> f64 {
        if m == 0.0 {
            inv_j
        } else {
            1.0 / (j + m).max(0.5 * j)
        }
    }

    /// The elements' curves at the state `s`.
    #[inline]
    pub(super) fn curves(&self, s: &PlantState) -> Curves {
        let lv = self.levels(s);
        let speeds = [s.omega_m, s.omega_m, s.omega_l];
        let mut c = Curves {
            lv,
            g: [0.0; 3],
            slope: [0.0; 3],
        };
        for i in 0..3 {
            if self.el[i].bristles {
                let (e, v) = (&self.el[i], speeds[i]);
                if self.slopes {
                    (c.g[i], c.slope[i]) = e.curve(v, self.p.asymmetry, &lv[i]);
                } else {
                    c.g[i] = e.g(v, self.p.asymmetry, &lv[i]);
                }
            }
        }
        c
    }

    /// Accelerations and the bristle rates `z'` at the curves `c` of the
    /// state `s`; the states marked `slaved` sit on their steady state, with
    /// the added inertia `inertia`.
    #[inline]
    pub(super) fn forces_and_rates(
        &self,
        s: &PlantState,
        u: f64,
        slaved: [bool; 3],
        inertia: [f64; 3],
        c: &Curves,
    ) -> (PlantForces, [f64; 3]) {
        let p = self.p;
        let (tau_j, ratio) = self.joint_torque(s);
        let eval = |i: usize, v: f64| {
            let e = &self.el[i];
            if slaved[i] {
                // on the steady state: sigma0 z_ss = sign(v) g(v), z' = 0
                (e.sigma.sigma0 * s.z[i] + e.sigma2(&c.lv[i]) * v, 0.0)
            } else {
                e.eval(v, s.z[i], c.g[i], &c.lv[i])
            }
        };
        let (f_m, zd_m) = eval(0, s.omega_m);
        let (f_h, zd_h) = eval(1, s.omega_m);
        let (f_l, zd_l) = eval(2, s.omega_l);
        (
            PlantForces {
                alpha_m: (u - f_m - f_h - p.offset_torque - ratio * tau_j)
                    * self.inverse_inertia(self.inv_jm, p.j_m, inertia[0] + inertia[1]),
                alpha_l: (tau_j - f_l - p.load_torque - self.gravity(s.theta_l))
                    * self.inverse_inertia(self.inv_jl, p.j_l, inertia[2]),
                tau_j,
                friction: [f_m, f_h, f_l],
            },
            [zd_m, zd_h, zd_l],
        )
    }

    /// One RK4 substep of `h` from `s`, whose curves are `c` (updated to
    /// the end's). A bristle state whose rate `a = sigma0 |v| / g` exceeds
    /// `slaved_above` is slaved, one with `a h > 1` otherwise is *fast*:
    /// frozen in the RK4 stages and advanced exactly around them. Returns
    /// `false`, the state untouched, when `allow` refuses what it found.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn substep(
        &self,
        s: &mut PlantState,
        c: &mut Curves,
        u: f64,
        h: f64,
        slaved_above: f64,
        lag: bool,
        allow: Allow,
    ) -> bool {
        let speeds = [s.omega_m, s.omega_m, s.omega_l];
        let rates: [f64; 3] = std::array::from_fn(|i| {
            if self.el[i].bristles {
                lugre::decay_rate(self.el[i].sigma.sigma0, c.g[i], speeds[i])
            } else {
                0.0
            }
        });
        let slaved: [bool; 3] =
            std::array::from_fn(|i| self.el[i].bristles && rates[i] > slaved_above);
        let frozen: [bool; 3] =
            std::array::from_fn(|i| slaved[i] || (self.el[i].bristles && rates[i] * h > 1.0));
        let t = Treatment {
            frozen,
            slaved,
            lag,
        };
        let refused = match allow {
            Allow::Slaved => (0..3).any(|i| self.el[i].bristles && !slaved[i]),
            Allow::SlavedOrSlow => (0..3).any(|i| frozen[i] && !slaved[i]),
            Allow::Any => false,
        };
        if refused {
            return false;
        }
        // a slaved state's distance d from its (quasi-)steady state decays
        // within the substep as the exact step of (4) says (by its E); its
        // force (sigma0 - sigma1 a) d acts as one impulse, of the integral
        // (1 - E) / a of the decay, at the substep's start. With the lag the
        // quasi-steady state needs the acceleration, which the first RK4
        // stage gives before the impulse (its speeds then take the impulse);
        // without it the impulse comes first, as it always did, so that the
        // integration without the lag is what it was to the bit.
        let impulses = |s: &mut PlantState, accel: [f64; 3]| {
            let mut dev = [0.0; 3];
            let mut dv = [0.0; 2];
            for i in 0..3 {
                if slaved[i] {
                    let e = &self.el[i];
                    let (sg, v) = (&e.sigma, speeds[i]);
                    let step = lugre::exact_step(sg.sigma0, e.inv_sigma0, c.g[i], v, h);
                    let mut z_q = step.z_ss;
                    if lag {
                        z_q += e.slaved(v, c.g[i], c.slope[i]).lag * accel[i];
                    }
                    let d = s.z[i] - z_q;
                    let impulse = (sg.sigma0 - sg.sigma1 * rates[i]) * d * step.hold;
                    if i < 2 {
                        s.omega_m -= impulse * self.inv_jm;
                        dv[0] -= impulse * self.inv_jm;
                    } else {
                        s.omega_l -= impulse * self.inv_jl;
                        dv[1] -= impulse * self.inv_jl;
                    }
                    dev[i] = d * step.decay;
                }
            }
            (dev, dv)
        };
        let (dev, y, k1) = if lag {
            // the half step moves only the fast states: the curves stay
            self.exact_half_steps(s, c, 0.5 * h, &t);
            let y0 = vector(s);
            let mut k1 = self.deriv_at(&y0, c, u, &t, s.temperature);
            let (dev, dv) = impulses(s, [k1[1], k1[1], k1[3]]);
            k1[0] += dv[0];
            k1[2] += dv[1];
            (dev, vector(s), k1)
        } else {
            let (dev, _) = impulses(s, [0.0; 3]);
            if slaved.iter().any(|&x| x) {
                *c = self.curves(s);
            }
            self.exact_half_steps(s, c, 0.5 * h, &t);
            let y = vector(s);
            let k1 = self.deriv_at(&y, c, u, &t, s.temperature);
            (dev, y, k1)
        };
        let at = |d: &[f64; 7], c: f64| -> [f64; 7] { std::array::from_fn(|i| y[i] + c * d[i]) };
        let k2 = self.deriv(&at(&k1, 0.5 * h), u, &t, s.temperature);
        let k3 = self.deriv(&at(&k2, 0.5 * h), u, &t, s.temperature);
        let k4 = self.deriv(&at(&k3, h), u, &t, s.temperature);
        let y1: [f64; 7] =
            std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        s.theta_m = y1[0];
        s.omega_m = y1[1];
        s.theta_l = y1[2];
        s.omega_l = y1[3];
        s.z = [y1[4], y1[5], y1[6]];
        *c = self.curves(s);
        self.exact_half_steps(s, c, 0.5 * h, &t);
        let speeds = [s.omega_m, s.omega_m, s.omega_l];
        let accel = [k4[1], k4[1], k4[3]];
        for i in 0..3 {
            if slaved[i] {
                let q = self.el[i].slaved(speeds[i], c.g[i], c.slope[i]);
                s.z[i] = q.z_ss + dev[i];
                if lag {
                    s.z[i] += q.lag * accel[i];
                }
            }
        }
        true
    }

    /// Derivative of `[th_m, th_m', th_l, th_l', z0, z1, z2]` at the
    /// temperature rise `temperature`; the bristle states `t` marks frozen
    /// get a zero derivative, and those it marks slaved sit on their steady
    /// state at the current speed, with their lag's inertia if it says so.
    #[inline]
    pub(super) fn deriv(&self, y: &[f64; 7], u: f64, t: &Treatment, temperature: f64) -> [f64; 7] {
        let x = state(y, temperature);
        self.deriv_at(y, &self.curves(&x), u, t, temperature)
    }

    /// [`Self::deriv`] at the curves `c` of `y`.
    #[inline]
    pub(super) fn deriv_at(
        &self,
        y: &[f64; 7],
        c: &Curves,
        u: f64,
        t: &Treatment,
        temperature: f64,
    ) -> [f64; 7] {
        let Treatment {
            frozen,
            slaved,
            lag,
        } = *t;
        let mut x = state(y, temperature);
        let speeds = [x.omega_m, x.omega_m, x.omega_l];
        let mut inertia = [0.0; 3];
        for i in 0..3 {
            if slaved[i] {
                let q = self.el[i].slaved(speeds[i], c.g[i], c.slope[i]);
                x.z[i] = q.z_ss;
                if lag {
                    inertia[i] = q.inertia;
                }
            }
        }
        let (f, zd) = self.forces_and_rates(&x, u, slaved, inertia, c);
        let mut d = [y[1], f.alpha_m, y[3], f.alpha_l, 0.0, 0.0, 0.0];
        for i in 0..3 {
            if !frozen[i] {
                d[4 + i] = zd[i];
            }
        }
        d
    }

    /// The fast states (frozen, not slaved) advanced exactly over `h` at
    /// the curves `c` of `s`.
    pub(super) fn exact_half_steps(&self, s: &mut PlantState, c: &Curves, h: f64, t: &Treatment) {
        let speeds = [s.omega_m, s.omega_m, s.omega_l];
        for (i, &v) in speeds.iter().enumerate() {
            if t.frozen[i] && !t.slaved[i] {
                s.z[i] = self.el[i].advance_z(s.z[i], v, h, c.g[i]);
            }
        }
    }
}

/// `[th_m, th_m', th_l, th_l', z0, z1, z2]` of `s`.
#[inline]
pub(crate) fn vector(s: &PlantState) -> [f64; 7] {
    [
        s.theta_m, s.omega_m, s.theta_l, s.omega_l, s.z[0], s.z[1], s.z[2],
    ]
}

/// The state of `[th_m, th_m', th_l, th_l', z0, z1, z2]` at the temperature
/// rise `temperature`.
#[inline]
pub(crate) fn state(y: &[f64; 7], temperature: f64) -> PlantState {
    PlantState {
        theta_m: y[0],
        omega_m: y[1],
        theta_l: y[2],
        omega_l: y[3],
        z: [y[4], y[5], y[6]],
        temperature,
    }
}

/// The largest `w h` of a linear mode that a substep `h` takes (a
/// stiffness's `w = sqrt(k / J)`, a damping's `w = d / J`): RK4 is stable
/// to about 2.8 on either axis; 2 leaves a margin.
pub(crate) const RESOLVED: f64 = 2.0;

/// The substeps of a period `dt` that resolve a mode of rate `rate` (1/s):
/// at least 1.
pub(crate) fn substeps_for(rate: f64, dt: f64) -> u32 {
    let n = (rate * dt / RESOLVED).ceil();
    if (1.0..1e6).contains(&n) {
        n as u32
    } else {
        1
    }
}

impl PlantParams {
    /// The rates of the joint's stiffest linear modes against the link
    /// inertia `j_link` (kg m^2), 1/s: the structure's (the joint's
    /// stiffness and damping, the viscous frictions), which every regime
    /// integrates, and with the bristles' stiffness and damping (stick and
    /// pre-sliding, where the states are not slaved), each on the motor's
    /// side and the link's.
    pub(crate) fn mode_rates(&self, j_link: f64) -> (f64, f64) {
        let (m, g, l) = (&self.motor, &self.gear, &self.load);
        let b = |e: &FrictionElement| if e.has_bristles() { 1.0 } else { 0.0 };
        let n2 = self.n * self.n;
        let rate = |k: f64, d: f64, j: f64| (k / j).sqrt().max(d / j);
        let structure = rate(self.k_j, self.d_j + l.sigma2, j_link).max(rate(
            self.k_j / n2,
            self.d_j / n2 + m.sigma2 + g.sigma2,
            self.j_m,
        ));
        let bristles = rate(
            self.k_j + b(l) * l.sigma0,
            self.d_j + b(l) * l.sigma1 + l.sigma2,
            j_link,
        )
        .max(rate(
            self.k_j / n2 + b(m) * m.sigma0 + b(g) * g.sigma0,
            self.d_j / n2 + b(m) * m.sigma1 + m.sigma2 + b(g) * g.sigma1 + g.sigma2,
            self.j_m,
        ));
        (structure, structure.max(bristles))
    }

    /// `integration` with at least the substeps that resolve the joint's
    /// modes over a period `dt` ([`RESOLVED`]): sliding periods the
    /// structure's, the others every mode's (as it was where it already
    /// does). The rig ([`crate::world::rig`]) steps its plant so, computed
    /// when the plant is made or changed; [`PlantParams::advance`] takes
    /// the integration it is given.
    pub fn resolving(&self, integration: Integration, dt: f64) -> Integration {
        let (structure, all) = self.mode_rates(self.j_l);
        let need = |rate: f64| substeps_for(rate, dt);
        let slow = integration.slow_substeps.max(need(all));
        let fine = integration.substeps.max(need(all));
        Integration {
            // a multiple of the slow count, which must divide it
            substeps: fine.div_ceil(slow) * slow,
            slow_substeps: slow,
            sliding_substeps: integration.sliding_substeps.max(need(structure)),
            ..integration
        }
    }
}

/// One joint of an arm (`crate::world::arm::plant`): the two-mass plant's
/// drive side, its link side the arm's, coupled to the other joints. A
/// joint's `theta_l` and `omega_l` are its link's angle and speed, and its
/// `j_l`, `gravity_torque` play no part (the arm's inertia and gravity are
/// its links').
impl PlantParams {
    /// The bristle states that are stiff over a substep of `h` at `s`
    /// (`sigma0 |v| / g h > 1`): frozen in the RK4 stages and advanced
    /// exactly around them, as [`Integration::split`] treats them.
    pub(crate) fn stiff_states(&self, s: &PlantState, h: f64) -> [bool; 3] {
        let k = self.fast();
        let c = k.curves(s);
        let speeds = [s.omega_m, s.omega_m, s.omega_l];
        std::array::from_fn(|i| {
            k.el[i].bristles && lugre::decay_rate(k.el[i].sigma.sigma0, c.g[i], speeds[i]) * h > 1.0
        })
    }

    /// The states `frozen` advanced exactly over `h` at `s`'s speeds.
    pub(crate) fn advance_frozen(&self, s: &mut PlantState, frozen: [bool; 3], h: f64) {
        let k = self.fast();
        let c = k.curves(s);
        let t = Treatment {
            frozen,
            slaved: [false; 3],
            lag: false,
        };
        k.exact_half_steps(s, &c, h, &t);
    }

    /// At the state `s` with the torque `u` (N m, clamped to the limit):
    /// the motor's acceleration (1), the torque the joint applies to its
    /// link, `tau_j - f_l - tau_e` (the right-hand side of the link's row
    /// of the arm's dynamics), and the bristle rates, zero for the states
    /// `frozen`.
    pub(crate) fn drive_side(
        &self,
        s: &PlantState,
        u: f64,
        frozen: [bool; 3],
    ) -> (f64, f64, [f64; 3]) {
        let k = self.fast();
        let u = u.clamp(-self.u_max, self.u_max);
        let (f, mut zd) = k.forces_and_rates(s, u, [false; 3], [0.0; 3], &k.curves(s));
        for (z, frozen) in zd.iter_mut().zip(frozen) {
            if frozen {
                *z = 0.0;
            }
        }
        (f.alpha_m, f.tau_j - f.friction[2] - self.load_torque, zd)
    }

    /// The drive's thermal state over a period `dt` that ends at `s` with
    /// the torque `u` (first order, driven by the friction power at the
    /// period's end, as [`PlantParams::advance`] advances it).
    pub(crate) fn advance_temperature(&self, s: &mut PlantState, u: f64, dt: f64) {
        let th = &self.thermal;
        if th.resistance > 0.0 {
            let k = self.fast();
            let f = k
                .forces_and_rates(s, u, [false; 3], [0.0; 3], &k.curves(s))
                .0
                .friction;
            let power =
                (f[0] * s.omega_m).abs() + (f[1] * s.omega_m).abs() + (f[2] * s.omega_l).abs();
            let target = th.resistance * power;
            s.temperature = target + (s.temperature - target) * (-dt / th.time_constant).exp();
        }
    }
}
