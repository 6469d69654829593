//! The look-ahead buffer of streamed setpoints.

use super::*;

/// Setpoints streamed through the drive's look-ahead buffer
/// (`hafc_core::stream`), for a testbed's compensator.
///
/// Parameters
/// ----------
/// testbed : Testbed
///     The joint whose compensator the stream feeds.
/// scheme : {"No-Comp", "FF-C", "FF-S", "DOB", "FB-A", "FF-A", "Hybrid"}
///     The compensator's scheme.
/// depth : int, optional
///     The look-ahead in samples (default: the compensator's lead).
/// derivative_step : int, optional
///     Samples between the points the derivatives are taken over.
/// position : float
///     The position the stream starts at, rad (load side).
///
/// Raises
/// ------
/// HafcError
///     A depth or step out of range, named.
#[pyclass(module = "hafc._hafc")]
pub(crate) struct SetpointStream {
    stream: hafc_core::Stream<f64, { hafc_sim::world::program::CAPACITY }>,
    state: Box<hafc_core::StreamState<f64, { hafc_sim::world::program::CAPACITY }>>,
    compensator: CoreCompensator<f64>,
    config: hafc_core::CompensatorConfig<f64>,
}

#[pymethods]
impl SetpointStream {
    #[new]
    #[pyo3(signature = (testbed, scheme="Hybrid", *, depth=None, derivative_step=None, position=0.0))]
    fn new(
        py: Python<'_>,
        testbed: &Testbed,
        scheme: &str,
        depth: Option<u32>,
        derivative_step: Option<u32>,
        position: f64,
    ) -> PyResult<Self> {
        let tb = &testbed.inner;
        let map = crate::testbed::identified(py, testbed)?;
        let axis = setup::axis(tb, scheme_of(scheme)?, &map).map_err(sim_err)?;
        let own = axis.try_build().map_err(core_err)?;
        let rec =
            hafc_core::StreamConfig::recommended(own.compensator().lead_samples(), tb.timing.dt);
        let sc = hafc_core::StreamConfig {
            depth: depth.unwrap_or(rec.depth),
            derivative_step: derivative_step.unwrap_or(rec.derivative_step),
        };
        let (built, stream) = axis
            .try_build_streamed::<hafc_core::AnyScheme, { hafc_sim::world::program::CAPACITY }>(&sc)
            .map_err(core_err)?;
        let position = finite("position", position)?;
        Ok(SetpointStream {
            state: Box::new(stream.state(position)),
            stream,
            compensator: *built.compensator(),
            config: axis.compensator,
        })
    }
    /// Cycles between a setpoint's arrival and its execution.
    #[getter]
    fn depth(&self) -> u32 {
        self.stream.depth()
    }
    /// The preview the compensator gets, samples (0: the paper's form).
    #[getter]
    fn lead(&self) -> u32 {
        self.stream.lead()
    }
    /// Setpoints waiting.
    #[getter]
    fn waiting(&self) -> u32 {
        self.stream.waiting(&self.state)
    }
    /// A compensator that matches the stream (the paper's form of the load
    /// compensation without enough look-ahead).
    fn compensator(&self) -> Compensator {
        Compensator {
            state: self.compensator.state(),
            inner: self.compensator,
            config: self.config,
        }
    }
    /// Takes one setpoint (load side); what is not given is derived. A
    /// non-finite value is refused naming the field (and replaced by an
    /// extrapolation, as the drive does).
    #[pyo3(signature = (position, *, velocity=None, acceleration=None, jerk=None, snap=None, torque=0.0, task=None, starts=false))]
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        position: f64,
        velocity: Option<f64>,
        acceleration: Option<f64>,
        jerk: Option<f64>,
        snap: Option<f64>,
        torque: f64,
        task: Option<u16>,
        starts: bool,
    ) -> PyResult<()> {
        let sp = hafc_core::Setpoint {
            position,
            velocity,
            acceleration,
            jerk,
            snap,
            torque,
            task,
            starts,
        };
        self.stream.push(&mut self.state, &sp).map_err(core_err)
    }
    /// A cycle without a setpoint (a lost frame).
    fn missed(&mut self) {
        self.stream.missed(&mut self.state);
    }
    /// The motion of this cycle: a dict with `reference`
    /// `(th, th', th'', th''', th'''')`, `velocity_ahead`,
    /// `torque_feedforward`, `task`, `starts`, `ends`, and the flags
    /// `paper_form`, `short`, `holding`.
    fn next<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (m, f) = self.stream.next(&mut self.state);
        let r = m.reference;
        let d = PyDict::new(py);
        d.set_item(
            "reference",
            (r.theta, r.velocity, r.acceleration, r.jerk, r.snap),
        )?;
        d.set_item("velocity_ahead", m.velocity_ahead)?;
        d.set_item("torque_feedforward", m.torque_feedforward)?;
        d.set_item("task", m.task)?;
        d.set_item("starts", m.starts)?;
        d.set_item("ends", m.ends)?;
        d.set_item("paper_form", f.paper_form)?;
        d.set_item("short", f.short)?;
        d.set_item("holding", f.holding)?;
        Ok(d)
    }
    /// Streams recorded setpoints (positions, optionally velocities, one per
    /// sample) through the emptied buffer, `depth` of them before the first
    /// cycle, and returns the
    /// executed motion aligned with them: numpy arrays `theta`, `velocity`,
    /// `acceleration`, `jerk`, `snap`, `velocity_ahead` (NaN without a
    /// preview), and the count `short` of samples with a shorter preview.
    #[pyo3(signature = (positions, velocities=None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
        velocities: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let x = real_vector(py, "positions", positions)?;
        let v = velocities
            .map(|v| real_vector(py, "velocities", v))
            .transpose()?;
        if let Some(v) = &v {
            if v.len() != x.len() {
                return Err(HafcError::new_err(format!(
                    "velocities: {} values for {} positions",
                    v.len(),
                    x.len()
                )));
            }
        }
        let sp = |i: usize| hafc_core::Setpoint {
            velocity: v.as_ref().map(|v| v[i]),
            ..hafc_core::Setpoint::position(x[i])
        };
        let s = &self.stream;
        let st = &mut *self.state;
        *st = s.state(x.first().copied().unwrap_or(0.0));
        let mut cols: [Vec<f64>; 6] = Default::default();
        let mut short = 0u32;
        let depth = s.depth() as usize;
        for i in 0..depth.min(x.len()) {
            s.push(st, &sp(i)).map_err(core_err)?;
        }
        for i in 0..x.len() {
            if i + depth < x.len() {
                s.push(st, &sp(i + depth)).map_err(core_err)?;
            }
            let (m, f) = s.next(st);
            let r = m.reference;
            for (c, y) in cols.iter_mut().zip([
                r.theta,
                r.velocity,
                r.acceleration,
                r.jerk,
                r.snap,
                m.velocity_ahead.unwrap_or(f64::NAN),
            ]) {
                c.push(y);
            }
            short += u32::from(f.short);
        }
        let d = PyDict::new(py);
        let names = [
            "theta",
            "velocity",
            "acceleration",
            "jerk",
            "snap",
            "velocity_ahead",
        ];
        for (name, c) in names.iter().zip(cols) {
            d.set_item(*name, PyArray1::from_vec(py, c))?;
        }
        d.set_item("short", short)?;
        Ok(d)
    }
}
