//! The compensator's configuration: the scheme, the acceleration F2 uses,
//! and every block's parameters, validated into a [`Compensator`].

use super::Compensator;
use crate::controller::ControllerConfig;
use crate::dob::DobConfig;
use crate::error::{check, Error};
use crate::feedforward::{Coulomb, StaticMap};
use crate::joint::JointConfig;
use crate::load_compensation::LoadCompensationConfig;
use crate::lugre::LuGreConfig;
use crate::observer::ObserverConfig;
use crate::offset::OffsetConfig;
use crate::payload::PayloadConfig;
use crate::reference::ReferenceConfig;
use crate::supervisor::SupervisorConfig;
use crate::Real;
use core::marker::PhantomData;

/// The compensation schemes: the paper's five and two industrial baselines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core))]
pub enum Scheme {
    /// No friction compensation (F1, F2 without `Fhat`, and `Cfb`).
    #[cfg_attr(feature = "serde", serde(rename = "No-Comp"))]
    NoComp,
    /// Coulomb feedforward `Fchat sgn(th_md')`.
    #[cfg_attr(feature = "serde", serde(rename = "FF-C"))]
    FfC,
    /// The identified static map (31) on `th_md'` as torque feedforward (a
    /// drive's friction table; [`crate::feedforward::StaticMap`]).
    #[cfg_attr(feature = "serde", serde(rename = "FF-S"))]
    FfS,
    /// A motor-side disturbance observer, its estimate fed back as torque
    /// ([`crate::dob`]).
    #[cfg_attr(feature = "serde", serde(rename = "DOB"))]
    Dob,
    /// Adaptive observer, feedback form (16)-(18).
    #[cfg_attr(feature = "serde", serde(rename = "FB-A"))]
    FbA,
    /// Adaptive observer, feedforward form (27).
    #[cfg_attr(feature = "serde", serde(rename = "FF-A"))]
    FfA,
    /// FF-A plus the supervisor, with load-side compensation in `q1`.
    #[cfg_attr(feature = "serde", serde(rename = "Hybrid"))]
    Hybrid,
}

impl Scheme {
    /// All seven: the baselines, then the paper's adaptive schemes in its
    /// order.
    pub const ALL: [Scheme; 7] = [
        Scheme::NoComp,
        Scheme::FfC,
        Scheme::FfS,
        Scheme::Dob,
        Scheme::FbA,
        Scheme::FfA,
        Scheme::Hybrid,
    ];

    /// Its position in [`Scheme::ALL`] (what records store).
    pub const fn index(self) -> u8 {
        self as u8
    }

    /// The name: `"No-Comp"`, `"FF-C"`, `"FF-S"`, `"DOB"`, `"FB-A"`, `"FF-A"`,
    /// `"Hybrid"`.
    pub const fn name(self) -> &'static str {
        match self {
            Scheme::NoComp => "No-Comp",
            Scheme::FfC => "FF-C",
            Scheme::FfS => "FF-S",
            Scheme::Dob => "DOB",
            Scheme::FbA => "FB-A",
            Scheme::FfA => "FF-A",
            Scheme::Hybrid => "Hybrid",
        }
    }
}

/// The schemes a compensator's code contains, chosen at compile time.
///
/// The testbed and the Python bindings build [`AnyScheme`] compensators,
/// whose scheme is the configuration's, chosen at run time. A drive's
/// firmware runs one scheme: with [`HybridOnly`] the scheme is a constant,
/// every branch of the other schemes folds away, and the image contains no
/// FF-C, FF-S, DOB or FB-A code (see the firmware report's flash figure).
/// The arithmetic of the scheme kept is the same in both. Likewise the
/// extensions, the load-torque term (7a) ([`crate::observer`]) and the
/// payload estimate (9a) ([`crate::payload`]): [`HybridOnly`] contains none
/// of them, [`HybridExtended`] does.
pub trait Schemes: Copy + core::fmt::Debug + PartialEq {
    /// `Some(s)`: the build contains `s` only, and refuses a configuration
    /// of another scheme; `None`: every scheme, the configuration's at run
    /// time.
    const ONLY: Option<Scheme>;
    /// The build contains the extensions (the load-torque term (7a), the
    /// payload estimate (9a), the estimator's accelerometer offsets);
    /// without them, a configuration that turns one on is refused.
    const EXTENSIONS: bool;
}

/// Every scheme, the configuration's chosen at run time (the default).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AnyScheme;

impl Schemes for AnyScheme {
    const ONLY: Option<Scheme> = None;
    const EXTENSIONS: bool = true;
}

/// The Hybrid scheme only: what a drive running the paper's method compiles
/// ([`CompensatorConfig::try_build_for`], [`crate::AxisConfig::try_build_for`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HybridOnly;

impl Schemes for HybridOnly {
    const ONLY: Option<Scheme> = Some(Scheme::Hybrid);
    const EXTENSIONS: bool = false;
}

/// The Hybrid scheme with the extensions, the load-torque term (7a), the
/// payload estimate (9a) and the estimator's accelerometer offsets: a drive
/// whose friction grows with the torque its gear carries, that picks up
/// loads it is not told of, or whose accelerometers may be offset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HybridExtended;

impl Schemes for HybridExtended {
    const ONLY: Option<Scheme> = Some(Scheme::Hybrid);
    const EXTENSIONS: bool = true;
}

/// Which load acceleration F2 (9) uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum LoadAcceleration {
    /// The desired `th_ld''` (the paper's experiments).
    #[default]
    Desired,
    /// The measured `th_l''` from [`crate::Input::load_acceleration`] (Theorem 1);
    /// falls back to `th_ld''` for a sample without a valid measurement.
    Measured,
}

/// The lumped static friction map (31) with its direction offset (31b),
/// referred to the motor side: what an identification produces and what a
/// compensator starts from. Its five numbers enter a configuration in one
/// place, [`CompensatorConfig::set_friction_map`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "T: serde::Serialize + Default + PartialEq",
        deserialize = "T: serde::Deserialize<'de> + Default"
    ))
)]
pub struct FrictionMap<T> {
    /// Coulomb level `Fc`, N m.
    pub fc: T,
    /// Static level `Fs`, N m.
    pub fs: T,
    /// Stribeck velocity `vs`, rad/s (motor side).
    pub vs: T,
    /// Viscous coefficient `sigma2`, N m s/rad.
    pub sigma2: T,
    /// The direction offset `b` of (31b), N m (0: a symmetric map).
    #[cfg_attr(feature = "serde", serde(default, skip_serializing_if = "is_default"))]
    pub offset: T,
}

impl<T: Real> FrictionMap<T> {
    /// The map (31) with its offset (31b) at the motor speed `v`, rad/s:
    /// N m, by (5) and (31).
    pub fn torque(&self, v: T) -> T {
        let dfs = self.fs - self.fc;
        let g = crate::lugre::stribeck(self.fc, dfs, T::one() / (self.vs * self.vs), v);
        crate::lugre::static_map(g, self.sigma2, v) + self.offset
    }
}

/// A field at its default (serde leaves a symmetric map's offset out).
#[cfg(feature = "serde")]
fn is_default<T: Default + PartialEq>(x: &T) -> bool {
    *x == T::default()
}

/// Complete configuration, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bake", derive(databake::Bake), databake(path = hafc_core))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct CompensatorConfig<T> {
    /// Sample time, s.
    pub dt: T,
    /// Compensation scheme.
    pub scheme: Scheme,
    /// The joint's nominal parameters (F1/F2, the controller's and DOB's
    /// motor inertia, and, in an [`crate::AxisConfig`], the load estimator).
    pub joint: JointConfig<T>,
    /// F1's load-friction filter.
    pub reference: ReferenceConfig<T>,
    /// Gains of (11) and the torque limit.
    pub controller: ControllerConfig<T>,
    /// The modified LuGre model (4)-(5).
    pub lugre: LuGreConfig<T>,
    /// Observer gains and initial parameters (FB-A, FF-A, Hybrid).
    pub observer: ObserverConfig<T>,
    /// FF-C's Coulomb level `Fchat`, N m.
    pub coulomb_fc: T,
    /// FF-S's viscous coefficient `sigma2` of (31), N m s/rad (its `Fc`,
    /// `Fs`, `vs` are the friction model's).
    pub static_sigma2: T,
    /// The direction offset `b` of (31b) ([`crate::offset`];
    /// [`OffsetConfig::off`]: none).
    pub offset: OffsetConfig<T>,
    /// The disturbance observer (DOB; validated only for that scheme).
    pub dob: DobConfig<T>,
    /// Load-side compensation (Hybrid).
    pub load: LoadCompensationConfig<T>,
    /// The payload estimate (9a) ([`PayloadConfig::off`]: the configured
    /// `Jl`).
    pub payload: PayloadConfig<T>,
    /// Supervisor rule (Hybrid).
    pub supervisor: SupervisorConfig<T>,
    /// Acceleration used in (9).
    pub load_acceleration: LoadAcceleration,
}

impl<T: Real> CompensatorConfig<T> {
    /// Starts every scheme from the friction map `map`: the friction
    /// model's levels and Stribeck velocity (4)-(5) (the observers' start,
    /// F1), FF-C's Coulomb level, FF-S's map (31) with its offset (31b), and
    /// the FF-A observer's viscous estimate at half the map's (`sigma2 /
    /// 2`; its `sigma0` and `sigma1` are the observer's own). Validated
    /// when the configuration is built, like every other value.
    pub fn set_friction_map(&mut self, map: &FrictionMap<T>) {
        self.lugre.fc = map.fc;
        self.lugre.fs = map.fs;
        self.lugre.vs = map.vs;
        self.observer.initial.sigma2 = map.sigma2 * T::of(0.5);
        self.coulomb_fc = map.fc;
        self.static_sigma2 = map.sigma2;
        self.offset.b = map.offset;
    }

    /// The friction map the configuration starts from (what
    /// [`Self::set_friction_map`] set).
    pub fn friction_map(&self) -> FrictionMap<T> {
        FrictionMap {
            fc: self.lugre.fc,
            fs: self.lugre.fs,
            vs: self.lugre.vs,
            sigma2: self.static_sigma2,
            offset: self.offset.b,
        }
    }

    /// The Theorem 1 setting: gains from `(h, k_s)` by (21) with the
    /// observer's `k_s`, `k_i = 0`, and the measured load acceleration in (9).
    pub fn theorem1(mut self, h: T) -> Self {
        self.controller = ControllerConfig::from_h_ks(
            h,
            self.observer.k_s,
            self.joint.j_m,
            T::zero(),
            self.controller.u_max,
        );
        self.load_acceleration = LoadAcceleration::Measured;
        self
    }

    /// What a learned state's record ([`Compensator::snapshot`]) is tied
    /// to: the drive's `identity` (a serial number, an axis index) and the
    /// [`Self::fingerprint`] of this configuration, the one the compensator
    /// is built from. Computed where a drive stores or restores a record,
    /// so that a firmware without records carries no checksum code.
    pub fn snapshot_key(&self, identity: u32) -> super::SnapshotKey {
        super::SnapshotKey {
            identity,
            configuration: self.fingerprint(),
        }
    }

    /// A CRC-32 of every value of the configuration (as `f32`, so that the
    /// `f32` and `f64` builds of one configuration agree).
    pub fn fingerprint(&self) -> u32 {
        let mut d = super::snapshot::CRC.digest();
        let mut put = |xs: &[T]| {
            for x in xs {
                d.update(&x.to_f32().to_le_bytes());
            }
        };
        let (j, c, l, o) = (&self.joint, &self.controller, &self.lugre, &self.observer);
        put(&[
            self.dt,
            j.n,
            j.k_j,
            j.d_j,
            j.j_m,
            j.j_l,
            self.reference.filter_hz,
        ]);
        put(&[c.k_p, c.k_v, c.k_i, c.u_max, l.beta, l.fc, l.fs, l.vs]);
        put(&o.gamma);
        let s = &o.initial;
        put(&[o.gamma3, o.gamma4, o.k_s, s.sigma0, s.sigma1, s.sigma2]);
        let t = &o.load_torque;
        put(&[t.gamma, t.gamma5, t.initial]);
        let w = &self.payload;
        put(&[w.gamma, w.j_min, w.j_max, w.min_acceleration]);
        put(&[w.gravity_gamma, w.gravity_max, w.gravity[0], w.gravity[1]]);
        put(&[self.coulomb_fc, self.static_sigma2, self.offset.b]);
        put(&[self.dob.bandwidth_hz, self.dob.inertia]);
        put(&[self.load.gamma_rl, self.load.r_l_initial]);
        let (rule, a, b) = match self.supervisor {
            SupervisorConfig::Settling { enter, leave } => (0u8, enter, leave),
            SupervisorConfig::Literal { delta } => (1, delta, T::zero()),
        };
        put(&[a, b]);
        let tags = [
            self.scheme.index(),
            self.load.form as u8,
            rule,
            self.load_acceleration as u8,
        ];
        d.update(&tags);
        d.finalize()
    }

    /// Validates every block and precomputes the discrete coefficients.
    pub fn try_build(&self) -> Result<Compensator<T>, Error> {
        self.try_build_for::<AnyScheme>()
    }

    /// [`Self::try_build`] for a build that contains the schemes `S` only.
    ///
    /// # Errors
    /// As [`Self::try_build`], and `"scheme: not the scheme this build
    /// contains"` when `S` does not contain [`Self::scheme`],
    /// `"observer.load_torque: not in this build"`, `"payload: not in this
    /// build"`, `"payload.gravity: not in this build"` or `"offset: not in
    /// this build"` when the configuration turns an extension on and `S`
    /// does not contain the extensions.
    pub fn try_build_for<S: Schemes>(&self) -> Result<Compensator<T, S>, Error> {
        if S::ONLY.is_some_and(|s| s != self.scheme) {
            return Err(Error::OutOfRange(
                "scheme: not the scheme this build contains",
            ));
        }
        if !S::EXTENSIONS && self.observer.load_torque.is_on() {
            return Err(Error::OutOfRange("observer.load_torque: not in this build"));
        }
        if !S::EXTENSIONS && self.payload.is_on() {
            return Err(Error::OutOfRange("payload: not in this build"));
        }
        if !S::EXTENSIONS && self.payload.has_gravity() {
            return Err(Error::OutOfRange("payload.gravity: not in this build"));
        }
        if !S::EXTENSIONS && self.offset.is_on() {
            return Err(Error::OutOfRange("offset: not in this build"));
        }
        let dt = check::positive(self.dt, "dt")?;
        let lugre = self.lugre.try_build()?;
        let joint = self.joint.try_build()?;
        let reference = self.reference.try_build(dt, &joint)?;
        let controller = self.controller.try_build(dt, joint.j_m())?;
        let dob = match self.scheme {
            Scheme::Dob => Some(self.dob.try_build(dt, joint.j_m(), &controller)?),
            _ => None,
        };
        Ok(Compensator {
            scheme: self.scheme,
            dt,
            reference,
            controller,
            observer: self.observer.try_build(lugre, dt)?,
            coulomb: Coulomb::try_new(self.coulomb_fc)?,
            static_map: StaticMap::try_new(self.static_sigma2)?,
            dob,
            load: self.load.try_build(dt, joint.n())?,
            payload: self.payload.try_build(dt, joint.j_l())?,
            supervisor: self.supervisor.try_build()?,
            load_acceleration: self.load_acceleration,
            offset: if S::EXTENSIONS {
                self.offset.try_build(self.scheme)?
            } else {
                crate::offset::Offset::none()
            },
            schemes: PhantomData,
        })
    }
}
