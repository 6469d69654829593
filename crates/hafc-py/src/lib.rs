//! Python bindings of hafc (`hafc._hafc`): type conversion only; the logic
//! lives in `hafc-core` and `hafc-sim`.
//!
//! Long calls (`simulate`, `reproduce`, `sweep_task`) release the GIL.
//! Configuration errors and invalid arguments become `hafc.HafcError` (a
//! `ValueError`) naming the argument or the key; values of the wrong type
//! become `TypeError`.
//!
//! One module per concept: [`errors`], [`convert`], [`testbed`], [`simulation`],
//! [`identification`], [`steps`].

mod arm;
// the drive's CANopen node, CiA 402 profile and object dictionary: the
// firmware's own files, built for the host
#[path = "../../hafc-firmware/src/bus.rs"]
#[allow(dead_code)]
mod bus;
#[path = "../../hafc-firmware/src/canopen.rs"]
mod canopen;
#[path = "../../hafc-firmware/src/cia402.rs"]
#[allow(dead_code)]
mod cia402;
mod convert;
mod errors;
mod fieldbus;
mod follow;
mod identification;
#[path = "../../hafc-firmware/src/od.rs"]
#[allow(dead_code)]
mod od;
mod simulation;
mod steps;
mod testbed;

use pyo3::prelude::*;

/// The compiled module.
#[pymodule]
fn _hafc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("HafcError", m.py().get_type::<errors::HafcError>())?;
    m.add_class::<testbed::Testbed>()?;
    m.add_class::<steps::FrictionModel>()?;
    m.add_class::<steps::AdaptiveObserver>()?;
    m.add_class::<steps::Controller>()?;
    m.add_class::<steps::ReferenceGenerator>()?;
    m.add_class::<steps::Supervisor>()?;
    m.add_class::<steps::Trajectory>()?;
    m.add_class::<steps::LoadEstimator>()?;
    m.add_class::<steps::Compensator>()?;
    m.add_class::<steps::SetpointStream>()?;
    m.add_class::<steps::Plant>()?;
    m.add_class::<steps::Axis>()?;
    m.add_class::<arm::Arm>()?;
    m.add_class::<fieldbus::VirtualDrive>()?;
    m.add_function(wrap_pyfunction!(simulation::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(follow::follow, m)?)?;
    m.add_function(wrap_pyfunction!(arm::simulate_arm, m)?)?;
    m.add_function(wrap_pyfunction!(simulation::reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(simulation::stress, m)?)?;
    m.add_function(wrap_pyfunction!(identification::identify_static_map, m)?)?;
    m.add_function(wrap_pyfunction!(identification::points_from_log, m)?)?;
    m.add_function(wrap_pyfunction!(identification::replay_log, m)?)?;
    m.add_function(wrap_pyfunction!(simulation::sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(simulation::sweep_task, m)?)?;
    Ok(())
}
