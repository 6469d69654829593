//! The step-level classes: one block of the method each (friction model,
//! observers, controller, reference generator, supervisor, trajectory,
//! estimator, whole compensator) and the testbed's plant, advanced one
//! sample at a time.

mod axis;
mod compensator;
mod controller;
mod estimator;
mod friction_model;
mod observer;
mod plant;
mod reference;
mod stream;
mod supervisor;
mod trajectory;

pub(crate) use axis::*;
pub(crate) use compensator::*;
pub(crate) use controller::*;
pub(crate) use estimator::*;
pub(crate) use friction_model::*;
pub(crate) use observer::*;
pub(crate) use plant::*;
pub(crate) use reference::*;
pub(crate) use stream::*;
pub(crate) use supervisor::*;
pub(crate) use trajectory::*;

use crate::convert::real_vector;
use crate::errors::{core_err, finite, positive, scheme_of, sim_err, HafcError};
use crate::testbed::Testbed;

/// `values` as the named tuple `name` of `hafc.result` (`Reference`,
/// `Transition`, `PlantState`, ...): a tuple, so code that unpacks it is
/// unchanged, whose fields also read by name.
fn named<'py, A>(py: Python<'py>, name: &str, values: A) -> PyResult<Bound<'py, PyAny>>
where
    A: pyo3::call::PyCallArgs<'py>,
{
    py.import("hafc.result")?.getattr(name)?.call1(values)
}
use hafc_core::controller::{Controller as CoreController, ControllerConfig, ControllerState};
use hafc_core::estimator::{Estimator, EstimatorInput, EstimatorState};
use hafc_core::feedforward::FeedforwardState;
use hafc_core::joint::JointConfig;
use hafc_core::lugre::{LuGre as CoreLuGre, LuGreConfig};
use hafc_core::observer::{FeedbackState, Observer, ObserverConfig};
use hafc_core::reference::{LoadReference, Reference, ReferenceConfig, ReferenceState};
use hafc_core::supervisor::{Supervisor as CoreSupervisor, SupervisorConfig, SupervisorState};
use hafc_core::trajectory::{Limits, Profile};
use hafc_core::{Compensator as CoreCompensator, CompensatorState, Input};
use hafc_sim::control::setup;
use hafc_sim::world::rig::Rig;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The load reference `(th, th', th'', th''', th'''')`, each element finite.
pub(crate) fn finite_reference(r: (f64, f64, f64, f64, f64)) -> PyResult<LoadReference<f64>> {
    for (i, x) in [r.0, r.1, r.2, r.3, r.4].into_iter().enumerate() {
        finite(&format!("reference[{i}]"), x)?;
    }
    Ok(reference_of(r))
}

pub(crate) fn reference_of(r: (f64, f64, f64, f64, f64)) -> LoadReference<f64> {
    LoadReference {
        theta: r.0,
        velocity: r.1,
        acceleration: r.2,
        jerk: r.3,
        snap: r.4,
    }
}
