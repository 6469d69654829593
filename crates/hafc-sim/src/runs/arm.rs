//! An arm in closed loop (the method's section 12): the elastic-joint
//! plant ([`crate::world::arm::plant`]) with a hafc axis in every joint,
//! the unchanged `hafc_core::Axis` in `f64`, and the motion controller that
//! gives each joint its motion and, from the rigid-body model along the
//! desired motion, the joint torque `tau_Jd = M(q_d) q_d'' + C(q_d, q_d')
//! q_d' + g(q_d)` with the configured payload (`Motion::joint_torque`,
//! its two time derivatives by central differences over one sample).
//!
//! The motion: each joint's own task (its testbed's `[task]`), all of one
//! period, from the URDF's zero pose, repeated as the task Hybrid learns;
//! the arm starts at rest there, each joint holding its link's gravity.
//!
//! What each joint's drive reads (the choice, written down here): its
//! motor encoder, and a load-side gyro and accelerometer pair that measure
//! the joint's own motion `q_i`, `q_i'`, `q_i''` with the single joint's
//! noise models, as a pair of inertial sensors on the joint's two links
//! gives it by differencing (a link-mounted pair alone measures the link's
//! absolute motion, the parents' included). Gravity's direction in a
//! joint's plane changes with the pose of the joints inboard of it, so no
//! joint's estimator is given a gravity angle (`sensors.gravity_in_plane
//! = false` for every joint). Each drive starts from its plant's own
//! lumped friction map (the identification on the arm, joint by joint, is
//! not here), applies its torque at once (no computation delay), and
//! takes `Jl` as its testbed gives it (`M_ii` at the zero pose unless the
//! file says otherwise); with the joint torque, no part of the axis uses
//! `Jl` (F1, F2 and the estimator take `tau_Jd`).

use crate::error::SimError;
use crate::world::arm::spec::of_joint;
use crate::world::arm::ArmSpec;
use crate::world::plant::PlantForces;
use crate::world::sensors::SensorModel;
use hafc_core::{AnyScheme, Axis, Scheme};

/// How an arm runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmOptions {
    /// Every joint's scheme.
    pub scheme: Scheme,
    /// Executions of the task.
    pub executions: u32,
    /// The sensor noise's seed (joint `i` draws from `seed + i`).
    pub seed: u64,
    /// The motion controller sends each joint the rigid-body model's joint
    /// torque (`false`: each axis runs on its own load model, `Jl th_ld''`).
    pub joint_torque: bool,
    /// RK4 substeps per control period at least (more where the arm's
    /// stiffest mode needs them, `ArmPlant::substeps`).
    pub substeps: u32,
}

/// One execution of the task on the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmExecution {
    /// Each joint's load error `q_i - q_d,i`: 2-norm over the execution,
    /// rad.
    pub load_2norm: Vec<f64>,
    /// ... its largest magnitude, rad.
    pub load_infnorm: Vec<f64>,
    /// The tool point's distance from where the desired motion puts it:
    /// RMS and largest, m.
    pub tool_rms: f64,
    /// See `tool_rms`.
    pub tool_max: f64,
    /// Each joint's supervisor mode at the execution's end (0: q0, 1: q1).
    pub mode: Vec<u8>,
}

/// The arm's joints' axes, built from each joint's testbed.
fn axes(spec: &ArmSpec, scheme: Scheme) -> Result<Vec<Axis<f64, AnyScheme>>, SimError> {
    spec.joints
        .iter()
        .enumerate()
        .map(|(i, tb)| {
            let cfg = crate::control::setup::axis(tb, scheme, &tb.lumped_static_map())
                .map_err(|e| of_joint(i, e))?;
            cfg.try_build().map_err(|e| of_joint(i, e.into()))
        })
        .collect()
}

/// Runs the arm `spec` as `opts` says: one result per execution.
///
/// # Errors
/// A joint's configuration the core refuses (named `arm.joints[i]`), joints
/// whose tasks differ in period, or a chain whose inertia stops being
/// positive definite.
pub fn run(spec: &ArmSpec, opts: &ArmOptions) -> Result<Vec<ArmExecution>, SimError> {
    let plant = spec.plant();
    let axes = axes(spec, opts.scheme)?;
    let per = axes[0].samples_per_execution();
    if let Some(i) = axes.iter().position(|a| a.samples_per_execution() != per) {
        return Err(SimError::invalid(
            format!("arm.joints[{i}].task"),
            "every joint's task must have the first joint's period",
        ));
    }
    let n = axes.len();
    let dt = spec.joints[0].timing.dt;
    let mut sensors: Vec<SensorModel> = spec
        .joints
        .iter()
        .enumerate()
        .map(|(i, tb)| {
            let mut tb = tb.clone();
            tb.sensors.gravity_in_plane = false;
            SensorModel::new(&tb, opts.seed + i as u64)
        })
        .collect();
    let desired = |k: u32| -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let r: Vec<_> = axes.iter().map(|a| a.motion(k % per).reference).collect();
        (
            r.iter().map(|r| r.theta).collect(),
            r.iter().map(|r| r.velocity).collect(),
            r.iter().map(|r| r.acceleration).collect(),
        )
    };
    let torque = |k: u32| {
        let (q, qd, qdd) = desired(k);
        plant.chain.inverse_dynamics(&q, &qd, &qdd, true)
    };
    let mut s = plant.at_rest(&desired(0).0);
    let mut st: Vec<_> = axes
        .iter()
        .zip(&s.joints)
        .map(|(a, j)| a.state(j.theta_m))
        .collect();
    let mut u = vec![0.0; n];
    // tau_Jd at the samples k - 1, k and k + 1
    let mut window = [torque(per - 1), torque(0), torque(1)];
    let mut out = Vec::new();
    for _ in 0..opts.executions {
        let (mut sum, mut inf) = (vec![0.0; n], vec![0.0f64; n]);
        let (mut tool_sq, mut tool_max) = (0.0, 0.0f64);
        for k in 0..per {
            let (qd_pos, _, _) = desired(k);
            let (qdd, _) = plant.accelerations(&s, &u).ok_or_else(|| {
                SimError::invalid("arm", "the inertia matrix is not positive definite")
            })?;
            let q = s.q();
            let d = (plant.chain.tool_position(&q) - plant.chain.tool_position(&qd_pos)).norm();
            tool_sq += d * d;
            tool_max = tool_max.max(d);
            for i in 0..n {
                let e = q[i] - qd_pos[i];
                sum[i] += e * e;
                inf[i] = inf[i].max(e.abs());
                let j = &s.joints[i];
                let reading = sensors[i].read(
                    j,
                    &PlantForces {
                        alpha_l: qdd[i],
                        ..PlantForces::default()
                    },
                );
                let mut motion = axes[i].motion(k);
                if opts.joint_torque {
                    let [a, b, c] = [window[0][i], window[1][i], window[2][i]];
                    motion.joint_torque =
                        Some([b, (c - a) / (2.0 * dt), (c - 2.0 * b + a) / (dt * dt)]);
                }
                let o = axes[i].step_motion(&mut st[i], &reading.sensors(None), &motion);
                u[i] = o.compensator.u;
            }
            plant.advance(&mut s, &u, dt, opts.substeps)?;
            window = [window[1].clone(), window[2].clone(), torque(k + 2)];
        }
        out.push(ArmExecution {
            load_2norm: sum.iter().map(|x| x.sqrt()).collect(),
            load_infnorm: inf,
            tool_rms: (tool_sq / f64::from(per)).sqrt(),
            tool_max,
            mode: st
                .iter()
                .map(|s| s.compensator.supervisor.mode as u8)
                .collect(),
        });
    }
    Ok(out)
}
