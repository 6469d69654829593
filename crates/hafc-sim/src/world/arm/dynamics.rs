//! The rigid-body part of an arm (method section 12): a serial chain of
//! revolute joints, its joint-space inertia `M(q)` by the composite rigid
//! body algorithm (CRBA), the torques `M q'' + C(q, q') q' + g(q)` by the
//! recursive Newton-Euler algorithm (RNEA), and the forward dynamics by a
//! Cholesky factorisation of `M`, in Featherstone's spatial notation
//! (*Rigid Body Dynamics Algorithms*, 2008: motion vectors `[w; v]`, force
//! vectors `[n; f]`, each body's quantities in its own frame).
//!
//! Written here, on nalgebra, rather than taken from a crate: the Rust
//! rigid-body crates that exist (`k`, kinematics only; `rapier`, contact
//! dynamics in maximal coordinates; `rbda`/`featherstone` ports that are
//! unmaintained) do not give `M`, `C q'` and `g` of a URDF chain; the
//! algorithms are short and are checked against Pinocchio on every shipped
//! arm (`crates/hafc-py/tests/test_arm.py`).

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Matrix6, Rotation3, Unit, Vector3, Vector6};

/// One moving body of the chain and the revolute joint that carries it.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// The joint's name in the URDF.
    pub joint: String,
    /// The name of the link it moves (the first of the links fixed to it).
    pub link: String,
    /// The joint's limits `[lower, upper, effort, velocity]` as the URDF
    /// gives them (rad, N m, rad/s; `None` for a continuous joint).
    pub limits: Option<[f64; 4]>,
    /// The joint frame in the parent body's frame at `q = 0`: rotation.
    pub rotation: Rotation3<f64>,
    /// The joint frame's origin in the parent body's frame, m.
    pub translation: Vector3<f64>,
    /// The joint axis, a unit vector in the body's (the joint's) frame.
    pub axis: Unit<Vector3<f64>>,
    /// Mass, kg (the body and every fixed link on it).
    pub mass: f64,
    /// Centre of mass in the body frame, m.
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, body axes, kg m^2.
    pub inertia: Matrix3<f64>,
}

/// A serial chain of revolute joints on a fixed base, gravity `gravity`
/// (m/s^2, base frame).
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// The bodies from the base outwards.
    pub bodies: Vec<Body>,
    /// Gravity in the base frame, m/s^2.
    pub gravity: Vector3<f64>,
    /// The tool frame (its origin the tool point) in the last body's
    /// frame.
    pub tool: Isometry3<f64>,
    /// The tool frame's link name.
    pub tool_link: String,
}

/// A payload at the flange (the tool frame): mass, centre of mass and the
/// rotational inertia about it, in the tool frame's axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Payload {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the tool frame, m.
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, tool frame axes, kg m^2.
    pub inertia: Matrix3<f64>,
}

impl Payload {
    /// A point mass `mass` at `com` (tool frame).
    pub fn point(mass: f64, com: Vector3<f64>) -> Payload {
        Payload {
            mass,
            com,
            inertia: Matrix3::zeros(),
        }
    }

    /// Checks the payload; the error names the field (`payload.mass`).
    pub fn validate(&self) -> Result<(), crate::error::SimError> {
        let bad = |key: &str, why: &str| {
            Err(crate::error::SimError::invalid(
                format!("payload.{key}"),
                why,
            ))
        };
        if !(self.mass.is_finite() && self.mass >= 0.0) {
            return bad("mass", "must be finite and not negative");
        }
        if !self.com.iter().all(|x| x.is_finite()) {
            return bad("com", "must be finite");
        }
        let i = &self.inertia;
        if !i.iter().all(|x| x.is_finite())
            || (i - i.transpose()).amax() > 1e-12 * i.amax().max(1e-300)
        {
            return bad("inertia", "must be finite and symmetric");
        }
        if i.symmetric_eigenvalues()
            .iter()
            .any(|&e| e < -1e-12 * i.amax())
        {
            return bad("inertia", "must be positive semi-definite");
        }
        Ok(())
    }
}

/// Mass, centre of mass and inertia about it, in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MassProperties {
    pub(crate) mass: f64,
    pub(crate) com: Vector3<f64>,
    pub(crate) inertia: Matrix3<f64>,
}

impl MassProperties {
    pub(crate) const NONE: MassProperties = MassProperties {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// The two bodies as one (parallel-axis theorem about the joint
    /// centre of mass).
    pub(crate) fn plus(self, o: MassProperties) -> MassProperties {
        let mass = self.mass + o.mass;
        if mass == 0.0 {
            return MassProperties::NONE;
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let shift =
            |m: f64, d: Vector3<f64>| m * (Matrix3::identity() * d.dot(&d) - d * d.transpose());
        MassProperties {
            mass,
            com,
            inertia: self.inertia
                + shift(self.mass, self.com - com)
                + o.inertia
                + shift(o.mass, o.com - com),
        }
    }

    /// These properties, given in a frame placed at `at` in another, in
    /// that other frame.
    pub(crate) fn moved(self, at: &Isometry3<f64>) -> MassProperties {
        let r = at.rotation.to_rotation_matrix().into_inner();
        MassProperties {
            mass: self.mass,
            com: at.transform_point(&self.com.into()).coords,
            inertia: r * self.inertia * r.transpose(),
        }
    }
}

/// The skew matrix `x×` of a vector.
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The Plücker transform of motion vectors from frame A to frame B, B
/// rotated by `e` (its axes in A's: `e` maps A coordinates to B's) and its
/// origin at `r` (A coordinates): `[e, 0; -e r×, e]`.
fn plucker(e: &Matrix3<f64>, r: &Vector3<f64>) -> Matrix6<f64> {
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(e);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(e);
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-e * skew(r)));
    x
}

/// `v×` on motion vectors.
fn cross_motion(v: &Vector6<f64>) -> Matrix6<f64> {
    let (w, u) = (
        v.fixed_rows::<3>(0).into_owned(),
        v.fixed_rows::<3>(3).into_owned(),
    );
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&skew(&w));
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&skew(&w));
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&skew(&u));
    x
}

/// `v×*` on force vectors: `-(v×)^T`.
fn cross_force(v: &Vector6<f64>) -> Matrix6<f64> {
    -cross_motion(v).transpose()
}

impl Body {
    /// The spatial inertia about the body frame's origin:
    /// `[Ic + m c× c×^T, m c×; m c×^T, m 1]`.
    pub fn spatial_inertia(&self) -> Matrix6<f64> {
        let c = skew(&self.com);
        let m = self.mass;
        let mut i = Matrix6::zeros();
        i.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(self.inertia + m * c * c.transpose()));
        i.fixed_view_mut::<3, 3>(0, 3).copy_from(&(m * c));
        i.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(m * c.transpose()));
        i.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(m * Matrix3::identity()));
        i
    }

    /// The joint's motion subspace `S = [axis; 0]`.
    fn subspace(&self) -> Vector6<f64> {
        let a = self.axis.into_inner();
        Vector6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0)
    }

    /// The transform from the parent's frame to this body's at angle `q`,
    /// and the rotation and origin of that frame in the parent's.
    fn placement(&self, q: f64) -> (Matrix6<f64>, Rotation3<f64>) {
        let r = self.rotation * Rotation3::from_axis_angle(&self.axis, q);
        (plucker(&r.inverse().into_inner(), &self.translation), r)
    }
}

impl Chain {
    /// The number of joints.
    pub fn dof(&self) -> usize {
        self.bodies.len()
    }

    /// Each body's transform from its parent's frame at `q`.
    fn transforms(&self, q: &[f64]) -> Vec<Matrix6<f64>> {
        self.bodies
            .iter()
            .zip(q)
            .map(|(b, &qi)| b.placement(qi).0)
            .collect()
    }

    /// The joint torques `M(q) q'' + C(q, q') q' + g(q)` (RNEA); `gravity`
    /// false leaves `g` out.
    pub fn inverse_dynamics(
        &self,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        gravity: bool,
    ) -> DVector<f64> {
        let n = self.dof();
        let xs = self.transforms(q);
        let g = if gravity {
            self.gravity
        } else {
            Vector3::zeros()
        };
        // the base accelerates upwards against gravity
        let base = Vector6::new(0.0, 0.0, 0.0, -g.x, -g.y, -g.z);
        let (mut v, mut a, mut f) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for (i, b) in self.bodies.iter().enumerate() {
            let s = b.subspace();
            let (vp, ap) = if i == 0 {
                (Vector6::zeros(), base)
            } else {
                (v[i - 1], a[i - 1])
            };
            let vi = xs[i] * vp + s * qd[i];
            let ai = xs[i] * ap + s * qdd[i] + cross_motion(&vi) * s * qd[i];
            let inertia = b.spatial_inertia();
            f.push(inertia * ai + cross_force(&vi) * inertia * vi);
            v.push(vi);
            a.push(ai);
        }
        let mut tau = DVector::zeros(n);
        for i in (0..n).rev() {
            tau[i] = self.bodies[i].subspace().dot(&f[i]);
            if i > 0 {
                let fi = xs[i].transpose() * f[i];
                f[i - 1] += fi;
            }
        }
        tau
    }

    /// `g(q)`: the torques that hold the arm still.
    pub fn gravity_torques(&self, q: &[f64]) -> DVector<f64> {
        let z = vec![0.0; self.dof()];
        self.inverse_dynamics(q, &z, &z, true)
    }

    /// `C(q, q') q'`: the Coriolis and centrifugal torques.
    pub fn coriolis(&self, q: &[f64], qd: &[f64]) -> DVector<f64> {
        let z = vec![0.0; self.dof()];
        self.inverse_dynamics(q, qd, &z, false)
    }

    /// `M(q)` by the composite rigid body algorithm.
    pub fn mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        let n = self.dof();
        let xs = self.transforms(q);
        let mut ic: Vec<Matrix6<f64>> = self.bodies.iter().map(Body::spatial_inertia).collect();
        for i in (1..n).rev() {
            let add = xs[i].transpose() * ic[i] * xs[i];
            ic[i - 1] += add;
        }
        let mut m = DMatrix::zeros(n, n);
        for i in 0..n {
            let mut force = ic[i] * self.bodies[i].subspace();
            m[(i, i)] = self.bodies[i].subspace().dot(&force);
            for j in (0..i).rev() {
                force = xs[j + 1].transpose() * force;
                let mij = self.bodies[j].subspace().dot(&force);
                m[(i, j)] = mij;
                m[(j, i)] = mij;
            }
        }
        m
    }

    /// `q''` from the joint torques `tau`: `M^-1 (tau - C q' - g)`, by the
    /// Cholesky factors of `M` (`None` where `M` is not positive definite).
    pub fn forward_dynamics(&self, q: &[f64], qd: &[f64], tau: &[f64]) -> Option<DVector<f64>> {
        let z = vec![0.0; self.dof()];
        let bias = self.inverse_dynamics(q, qd, &z, true);
        let rhs = DVector::from_column_slice(tau) - bias;
        self.mass_matrix(q).cholesky().map(|c| c.solve(&rhs))
    }

    /// Each body's frame in the base frame at `q`: rotation and origin.
    pub fn frames(&self, q: &[f64]) -> Vec<(Rotation3<f64>, Vector3<f64>)> {
        let mut out = Vec::with_capacity(self.dof());
        let (mut r, mut p) = (Rotation3::identity(), Vector3::zeros());
        for (b, &qi) in self.bodies.iter().zip(q) {
            let (_, local) = b.placement(qi);
            p += r * b.translation;
            r *= local;
            out.push((r, p));
        }
        out
    }

    /// The tool point in the base frame at `q`, m.
    pub fn tool_position(&self, q: &[f64]) -> Vector3<f64> {
        let t = self.tool.translation.vector;
        match self.frames(q).last() {
            Some((r, p)) => p + r * t,
            None => t,
        }
    }

    /// This chain carrying `payload` at its tool frame (merged into the
    /// last body, as a fixed link is).
    pub fn with_payload(&self, payload: &Payload) -> Chain {
        let mut c = self.clone();
        if let Some(b) = c.bodies.last_mut() {
            let own = MassProperties {
                mass: b.mass,
                com: b.com,
                inertia: b.inertia,
            };
            let carried = MassProperties {
                mass: payload.mass,
                com: payload.com,
                inertia: payload.inertia,
            }
            .moved(&self.tool);
            let m = own.plus(carried);
            (b.mass, b.com, b.inertia) = (m.mass, m.com, m.inertia);
        }
        c
    }

    /// Kinetic and potential energy at `(q, q')`, J (the potential zero at
    /// the base frame's origin).
    pub fn energy(&self, q: &[f64], qd: &[f64]) -> (f64, f64) {
        let v = DVector::from_column_slice(qd);
        let kinetic = 0.5 * v.dot(&(self.mass_matrix(q) * &v));
        let potential = self
            .frames(q)
            .iter()
            .zip(&self.bodies)
            .map(|((r, p), b)| -b.mass * self.gravity.dot(&(p + r * b.com)))
            .sum();
        (kinetic, potential)
    }
}
