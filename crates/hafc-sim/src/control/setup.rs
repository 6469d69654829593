//! The controller of the testbed's joint, built in one place from two
//! explicit values: the [`Testbed`] (gains, drive, sensors, task) and the
//! friction map the observers start from (an identification's result, or
//! the exact [`Testbed::lumped_static_map`]).
//!
//! Nothing here runs an experiment or keeps a cache: a caller that builds
//! several controllers for one testbed identifies it once and passes the
//! map (the identification keeps a cache for such callers). Errors of the
//! core's validation are named by the testbed key they come from
//! ([`crate::error`]).

use crate::control::map::FrictionMap;
use crate::error::{eng, SimError};
use crate::world::testbed::{SupervisorRule, Testbed};
use hafc_core::controller::ControllerConfig;
use hafc_core::dob::DobConfig;
use hafc_core::estimator::{EstimatorConfig, Gain};
use hafc_core::joint::JointConfig;
use hafc_core::load_compensation::LoadCompensationConfig;
use hafc_core::lugre::{LuGreConfig, Sigma};
use hafc_core::observer::ObserverConfig;
use hafc_core::offset::OffsetConfig;
use hafc_core::payload::PayloadConfig;
use hafc_core::reference::ReferenceConfig;
use hafc_core::supervisor::SupervisorConfig;
use hafc_core::{AxisConfig, CompensatorConfig, LoadAcceleration, Scheme};

/// The compensator for `scheme` from the friction map `map`: the controller
/// gains, the compensator's friction model `g(v)` from `map`, and the
/// observer initialised at half of it (`sigma0 = beta / 2`, `sigma2 / 2`,
/// `sigma1 = 0`: a coarse motor encoder resolves neither the pre-sliding
/// stiffness nor the bristle damping, so `sigma0` takes the nominal
/// `beta`). FF-C uses the map's Coulomb level, FF-S the whole map (31), DOB
/// the rigid-body inertia `Jm + Jl/N^2` as its nominal model. The map is
/// taken as it is: one outside the physical region is refused, never
/// altered.
pub fn compensator(
    tb: &Testbed,
    scheme: Scheme,
    map: &FrictionMap,
) -> Result<CompensatorConfig<f64>, SimError> {
    check_map(map)?;
    let (d, o, c, h) = (&tb.drive, &tb.observer, &tb.controller, &tb.hybrid);
    let mut config = CompensatorConfig {
        dt: tb.timing.dt,
        scheme,
        joint: joint(tb),
        reference: ReferenceConfig {
            filter_hz: h.filter_hz,
        },
        controller: ControllerConfig {
            k_p: c.k_p,
            k_v: c.k_v,
            k_i: c.k_i,
            u_max: d.u_max,
        },
        // the map's numbers are the friction map's, set below by
        // `set_friction_map`, the one place a map enters a configuration
        lugre: LuGreConfig {
            beta: o.beta,
            fc: 0.0,
            fs: 0.0,
            vs: 0.0,
        },
        observer: ObserverConfig {
            gamma: o.gamma,
            gamma3: o.gamma3,
            gamma4: o.gamma4,
            k_s: o.k_s,
            initial: Sigma {
                sigma0: o.beta / 2.0,
                sigma1: 0.0,
                sigma2: 0.0,
            },
            load_torque: o.load_torque,
        },
        coulomb_fc: 0.0,
        static_sigma2: 0.0,
        offset: OffsetConfig { b: 0.0 },
        dob: DobConfig {
            bandwidth_hz: tb.dob.bandwidth_hz,
            inertia: d.j_m + d.j_l / (d.n * d.n),
        },
        load: LoadCompensationConfig {
            gamma_rl: h.gamma_rl,
            r_l_initial: 0.0,
            form: h.load_form,
        },
        supervisor: match h.rule {
            SupervisorRule::Settling => SupervisorConfig::Settling {
                enter: h.enter,
                leave: h.leave,
            },
            SupervisorRule::Literal => SupervisorConfig::Literal { delta: h.delta },
        },
        load_acceleration: LoadAcceleration::Desired,
        payload: PayloadConfig {
            gamma: tb.payload.gamma,
            j_min: tb.payload.min_factor * d.j_l,
            j_max: tb.payload.max_factor * d.j_l,
            min_acceleration: tb.payload.min_acceleration,
            gravity_gamma: tb.payload.gravity_gamma,
            gravity_max: tb.payload.gravity_max,
            gravity: tb.payload.gravity,
        },
    };
    config.set_friction_map(map);
    Ok(config)
}

/// The map's physical region, which the core's `try_build` does not check
/// in full (it takes `sigma2 >= 0` and `fs >= fc` as given by the caller).
fn check_map(m: &FrictionMap) -> Result<(), SimError> {
    let bad = |key: &str, reason: String| {
        Err(SimError::invalid(format!("identified map: {key}"), reason))
    };
    if !(m.fc.is_finite() && m.fc > 0.0) {
        return bad(
            "fc",
            format!("the Coulomb level must be positive (is {})", eng(m.fc)),
        );
    }
    if !(m.fs.is_finite() && m.fs >= m.fc) {
        return bad(
            "fs",
            format!(
                "the static level must be at least fc = {} (is {})",
                eng(m.fc),
                eng(m.fs)
            ),
        );
    }
    if !(m.sigma2.is_finite() && m.sigma2 >= 0.0) {
        return bad(
            "sigma2",
            format!(
                "the viscous coefficient must not be negative (is {})",
                eng(m.sigma2)
            ),
        );
    }
    Ok(())
}

/// The whole controller of one joint for `scheme` on the map `map`:
/// [`compensator`], [`estimator`] and the testbed's task with the sensors'
/// geometry.
pub fn axis(tb: &Testbed, scheme: Scheme, map: &FrictionMap) -> Result<AxisConfig<f64>, SimError> {
    Ok(AxisConfig {
        compensator: compensator(tb, scheme, map)?,
        estimator: estimator(tb),
        task: tb.task_config(),
        accel_radius: tb.sensors.accel_radius,
        sliding_speed: tb.estimator.sliding_speed,
        gravity_in_plane: tb.sensors.gravity_in_plane,
    })
}

/// The drive train's nominal parameters, as the compensator and the load
/// estimator take them (one description for both).
pub fn joint(tb: &Testbed) -> JointConfig<f64> {
    let d = &tb.drive;
    JointConfig {
        n: d.n,
        k_j: d.k_j,
        d_j: d.d_j,
        j_m: d.j_m,
        j_l: d.j_l,
    }
}

/// The load estimator matched to the sensors (it takes the joint from the
/// compensator it runs with).
pub fn estimator(tb: &Testbed) -> EstimatorConfig<f64> {
    let s = &tb.sensors;
    let g = crate::world::plant::GRAVITY;
    // decoded angular acceleration: difference of two tangential axes / 2r
    let accel = s.accel_noise * std::f64::consts::SQRT_2 / (2.0 * s.accel_radius);
    // gravity angle: half-sum of two axes / g, per sample
    let grav = s.accel_noise / std::f64::consts::SQRT_2 * (0.5 / tb.timing.dt).sqrt() / g;
    // one axis's offset in the decoded difference and in the half-sum
    let offsets = |axis: f64| {
        let half = axis / std::f64::consts::SQRT_2;
        [
            axis * std::f64::consts::SQRT_2 / (2.0 * s.accel_radius),
            half,
            half,
        ]
    };
    EstimatorConfig {
        gyro_noise: s.gyro_noise,
        gyro_bias_walk: s.gyro_bias_walk,
        accel_noise: accel,
        encoder_resolution: 2.0 * std::f64::consts::PI / f64::from(s.encoder_counts),
        offset_walk: tb.estimator.offset_walk,
        gravity_angle_noise: if s.gravity_in_plane { grav } else { 0.0 },
        initial_std: [1e-3, 1e-2, (s.gyro_bias.abs() * 2.0).max(1e-3), 1e-3],
        accel_offset_std: offsets(tb.estimator.accel_offset),
        accel_offset_walk: offsets(tb.estimator.accel_offset_walk),
        offsets_start: tb.estimator.accel_offset_start,
        gain: Gain::Full,
    }
}

/// Checks that the testbed's controller sections build, for every scheme,
/// with the exact lumped map (the identification is an experiment, run when
/// a controller is built, not when a testbed is read); the error names the
/// testbed key.
pub fn check(tb: &Testbed) -> Result<(), SimError> {
    let map = tb.lumped_static_map();
    for scheme in Scheme::ALL {
        axis(tb, scheme, &map)?.try_build()?;
    }
    Ok(())
}
