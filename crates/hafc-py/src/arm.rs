//! `hafc.Arm`: an arm's rigid-body model, read from a URDF, and its
//! dynamics (`hafc_sim::world::arm`), numpy in and numpy out.

use crate::convert::real_vector;
use crate::errors::{sim_err, HafcError};
use hafc_sim::world::arm::{chain_from_urdf, Chain};
use nalgebra::Vector3;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;

/// An arm's rigid-body part (method section 12): a serial chain of
/// revolute joints on a fixed base, read from a URDF.
///
/// Parameters
/// ----------
/// (none: built by ``Arm.from_urdf`` or ``Arm.shipped``)
#[pyclass(module = "hafc._hafc", frozen)]
pub(crate) struct Arm {
    chain: Chain,
    urdf: String,
    /// Each joint's drive as a single-joint testbed (empty: the rigid-body
    /// model alone).
    joints: Vec<hafc_sim::Testbed>,
}

impl Arm {
    /// The arm of an arm file's description.
    fn of(spec: hafc_sim::world::arm::ArmSpec) -> Arm {
        Arm {
            chain: spec.chain,
            urdf: spec.urdf,
            joints: spec.joints,
        }
    }

    /// `x` as the arm's joint vector, named `name`.
    fn joints(&self, py: Python<'_>, name: &str, x: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let v = real_vector(py, name, x)?;
        if v.len() != self.chain.dof() {
            return Err(HafcError::new_err(format!(
                "{name}: expected {} values, one per joint, got {}",
                self.chain.dof(),
                v.len()
            )));
        }
        Ok(v)
    }
}

fn vector<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyAny> {
    PyArray1::from_vec(py, v.to_vec()).into_any()
}

#[pymethods]
impl Arm {
    /// The arm of a URDF's text.
    ///
    /// Parameters
    /// ----------
    /// text : str
    ///     The URDF (revolute, continuous and fixed joints; a serial chain).
    /// tool_link : str, optional
    ///     The link whose origin is the tool point (default: the last link).
    /// gravity : tuple of float
    ///     Gravity in the base frame, m/s^2.
    ///
    /// Returns
    /// -------
    /// Arm
    ///
    /// Raises
    /// ------
    /// HafcError
    ///     An element the model does not take, named.
    #[staticmethod]
    #[pyo3(signature = (text, tool_link=None, gravity=(0.0, 0.0, -hafc_sim::world::plant::GRAVITY)))]
    fn from_urdf(text: &str, tool_link: Option<&str>, gravity: (f64, f64, f64)) -> PyResult<Arm> {
        let g = Vector3::new(gravity.0, gravity.1, gravity.2);
        if !g.iter().all(|x| x.is_finite()) {
            return Err(HafcError::new_err("gravity: must be finite"));
        }
        let chain = chain_from_urdf(text, g, tool_link).map_err(sim_err)?;
        Ok(Arm {
            chain,
            urdf: text.to_string(),
            joints: Vec::new(),
        })
    }

    /// A shipped arm: its rigid-body model and, where it ships with them
    /// (``manutec_r3``), its drives.
    ///
    /// Parameters
    /// ----------
    /// name : {"iiwa14", "manutec_r3"}
    ///     The arm.
    ///
    /// Returns
    /// -------
    /// Arm
    #[staticmethod]
    fn shipped(name: &str) -> PyResult<Arm> {
        if let Ok(spec) = hafc_sim::world::arm::ArmSpec::shipped(name) {
            return Ok(Arm::of(spec));
        }
        let text = hafc_sim::world::arm::shipped(name).map_err(sim_err)?;
        Arm::from_urdf(text, None, (0.0, 0.0, -hafc_sim::world::plant::GRAVITY))
    }

    /// An arm with its drives from a testbed file with an ``[arm]`` section
    /// (docs/arm.md).
    ///
    /// Parameters
    /// ----------
    /// path : str or path-like
    ///     The testbed TOML; a URDF path in it is relative to the file.
    ///
    /// Returns
    /// -------
    /// Arm
    ///
    /// Raises
    /// ------
    /// HafcError
    ///     A key out of range or unknown, named as the file writes it
    ///     (``arm.joints[2].drive.k_j``).
    #[staticmethod]
    fn from_file(path: std::path::PathBuf) -> PyResult<Arm> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| HafcError::new_err(format!("{}: {e}", path.display())))?;
        let spec = hafc_sim::world::arm::ArmSpec::from_toml(&text, path.parent())
            .map_err(|e| sim_err(e.in_file(&path)))?;
        Ok(Arm::of(spec))
    }

    /// Each joint's drive, frictions, sensors and gains as a single-joint
    /// testbed (empty for a rigid-body model alone).
    #[getter]
    fn joint_testbeds(&self) -> Vec<crate::testbed::Testbed> {
        self.joints
            .iter()
            .cloned()
            .map(crate::testbed::Testbed::of)
            .collect()
    }

    /// The URDF text the arm was read from.
    #[getter]
    fn source_urdf(&self) -> String {
        self.urdf.clone()
    }

    /// The arm's rigid-body model written back as a URDF (fixed links and
    /// the payload merged into the bodies they hang on; no visual or
    /// collision elements).
    ///
    /// Parameters
    /// ----------
    /// name : str
    ///     The robot's name in the file.
    ///
    /// Returns
    /// -------
    /// str
    #[pyo3(signature = (name="arm"))]
    fn to_urdf(&self, name: &str) -> PyResult<String> {
        hafc_sim::world::arm::chain_to_urdf(&self.chain, name).map_err(sim_err)
    }

    /// This arm carrying a payload at its tool frame.
    ///
    /// Parameters
    /// ----------
    /// mass : float
    ///     kg.
    /// com : array_like of 3 floats
    ///     The centre of mass in the tool frame, m.
    /// inertia : array_like of shape (3, 3), optional
    ///     About the centre of mass, tool frame axes, kg m^2 (default: a
    ///     point mass).
    ///
    /// Returns
    /// -------
    /// Arm
    ///
    /// Raises
    /// ------
    /// HafcError
    ///     A payload that is not physical, naming the field.
    #[pyo3(signature = (mass, com, inertia=None))]
    fn with_payload(
        &self,
        py: Python<'_>,
        mass: f64,
        com: &Bound<'_, PyAny>,
        inertia: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Arm> {
        let c = real_vector(py, "com", com)?;
        if c.len() != 3 {
            return Err(HafcError::new_err(format!(
                "com: expected 3 values, got {}",
                c.len()
            )));
        }
        let i = match inertia {
            None => nalgebra::Matrix3::zeros(),
            Some(x) => {
                let flat = py.import("numpy")?.call_method1("ravel", (x,))?;
                let v = real_vector(py, "inertia", &flat)?;
                if v.len() != 9 {
                    return Err(HafcError::new_err(format!(
                        "inertia: expected a 3 x 3 matrix, got {} values",
                        v.len()
                    )));
                }
                nalgebra::Matrix3::from_row_slice(&v)
            }
        };
        let p = hafc_sim::world::arm::Payload {
            mass,
            com: Vector3::new(c[0], c[1], c[2]),
            inertia: i,
        };
        p.validate().map_err(sim_err)?;
        Ok(Arm {
            chain: self.chain.with_payload(&p),
            urdf: self.urdf.clone(),
            joints: self.joints.clone(),
        })
    }

    /// The number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// The joints' names, base outwards.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.chain.bodies.iter().map(|b| b.joint.clone()).collect()
    }

    /// ``M(q)`` (CRBA), kg m^2, shape ``(dof, dof)``.
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let q = self.joints(py, "q", q)?;
        let m = self.chain.mass_matrix(&q);
        let n = self.chain.dof();
        // nalgebra is column-major; M is symmetric
        Ok(PyArray1::from_vec(py, m.as_slice().to_vec())
            .reshape([n, n])?
            .into_any())
    }

    /// ``g(q)``: the torques that hold the arm still, N m.
    fn gravity<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let q = self.joints(py, "q", q)?;
        Ok(vector(py, self.chain.gravity_torques(&q).as_slice()))
    }

    /// ``C(q, q') q'``: the Coriolis and centrifugal torques, N m.
    fn coriolis<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (q, qd) = (self.joints(py, "q", q)?, self.joints(py, "qd", qd)?);
        Ok(vector(py, self.chain.coriolis(&q, &qd).as_slice()))
    }

    /// ``M q'' + C q' + g`` (RNEA), N m.
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (q, qd, qdd) = (
            self.joints(py, "q", q)?,
            self.joints(py, "qd", qd)?,
            self.joints(py, "qdd", qdd)?,
        );
        Ok(vector(
            py,
            self.chain.inverse_dynamics(&q, &qd, &qdd, true).as_slice(),
        ))
    }

    /// ``q''`` under the joint torques ``tau`` (Cholesky of ``M``), rad/s^2.
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (q, qd, tau) = (
            self.joints(py, "q", q)?,
            self.joints(py, "qd", qd)?,
            self.joints(py, "tau", tau)?,
        );
        let qdd = self.chain.forward_dynamics(&q, &qd, &tau).ok_or_else(|| {
            HafcError::new_err("q: the mass matrix is not positive definite there")
        })?;
        Ok(vector(py, qdd.as_slice()))
    }

    /// The tool point in the base frame, m.
    fn tool_position<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let q = self.joints(py, "q", q)?;
        Ok(vector(py, self.chain.tool_position(&q).as_slice()))
    }

    /// Kinetic and potential energy, J (potential zero at the base).
    fn energy(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<(f64, f64)> {
        let (q, qd) = (self.joints(py, "q", q)?, self.joints(py, "qd", qd)?);
        Ok(self.chain.energy(&q, &qd))
    }

    fn __repr__(&self) -> String {
        format!(
            "Arm({} joints: {})",
            self.chain.dof(),
            self.joint_names().join(", ")
        )
    }
}

/// Runs an arm in closed loop: a hafc axis in every joint on its own task,
/// the motion controller giving each the joint torque of the rigid-body
/// model along the desired motion (method section 12;
/// ``hafc_sim::runs::arm``, docs/arm.md).
///
/// Parameters
/// ----------
/// arm : Arm
///     An arm with drives (``Arm.shipped("manutec_r3")``,
///     ``Arm.from_file(path)``).
/// scheme : {"No-Comp", "FF-C", "FF-S", "DOB", "FB-A", "FF-A", "Hybrid"}
///     Every joint's scheme.
/// executions : int
///     Executions of the joints' tasks.
/// joint_torque : bool
///     Send each joint the rigid-body model's joint torque (``False``: each
///     axis runs on its own load model).
/// seed : int
///     The sensor noise's seed (joint ``i`` draws from ``seed + i``).
/// substeps : int
///     RK4 substeps per control period at least (more where the arm's
///     stiffest mode needs them).
///
/// Returns
/// -------
/// Result
///     Per execution: ``tool_rms`` and ``tool_max`` (m, the tool point's
///     distance from where the desired motion puts it), and per execution
///     and joint (rows and columns of 2-D arrays) ``load_2norm``,
///     ``load_infnorm`` (rad) and ``mode`` (the supervisor's at the
///     execution's end, 0 for q0 and 1 for q1).
///
/// Raises
/// ------
/// HafcError
///     An arm without drives, a configuration the core refuses (named
///     ``arm.joints[i]``), joints whose tasks differ in period.
#[pyfunction]
#[pyo3(signature = (arm, *, scheme="Hybrid", executions=2, joint_torque=true, seed=1, substeps=8))]
pub(crate) fn simulate_arm<'py>(
    py: Python<'py>,
    arm: &Arm,
    scheme: &str,
    executions: u32,
    joint_torque: bool,
    seed: u64,
    substeps: u32,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    if arm.joints.is_empty() {
        return Err(HafcError::new_err(
            "arm: this arm has no drives (its URDF alone): take Arm.shipped(\"manutec_r3\") or Arm.from_file(path)",
        ));
    }
    let spec = hafc_sim::world::arm::ArmSpec {
        urdf: arm.urdf.clone(),
        chain: arm.chain.clone(),
        // (the arm's payload is in its chain already, which the run reads)
        payload: hafc_sim::world::arm::Payload::point(0.0, Vector3::zeros()),
        joints: arm.joints.clone(),
    };
    let opts = hafc_sim::runs::arm::ArmOptions {
        scheme: crate::errors::scheme_of(scheme)?,
        executions,
        seed,
        joint_torque,
        substeps,
    };
    let runs = py
        .detach(|| hafc_sim::runs::arm::run(&spec, &opts))
        .map_err(sim_err)?;
    let rows = |f: &dyn Fn(&hafc_sim::runs::arm::ArmExecution) -> Vec<f64>| -> Vec<Vec<f64>> {
        runs.iter().map(f).collect()
    };
    let d = pyo3::types::PyDict::new(py);
    d.set_item("scheme", scheme)?;
    d.set_item(
        "tool_rms",
        PyArray1::from_vec(py, runs.iter().map(|r| r.tool_rms).collect()),
    )?;
    d.set_item(
        "tool_max",
        PyArray1::from_vec(py, runs.iter().map(|r| r.tool_max).collect()),
    )?;
    d.set_item(
        "load_2norm",
        numpy::PyArray2::from_vec2(py, &rows(&|r| r.load_2norm.clone()))?,
    )?;
    d.set_item(
        "load_infnorm",
        numpy::PyArray2::from_vec2(py, &rows(&|r| r.load_infnorm.clone()))?,
    )?;
    d.set_item(
        "mode",
        numpy::PyArray2::from_vec2(
            py,
            &runs
                .iter()
                .map(|r| r.mode.iter().map(|&m| i64::from(m)).collect())
                .collect::<Vec<Vec<i64>>>(),
        )?,
    )?;
    Ok(d)
}
