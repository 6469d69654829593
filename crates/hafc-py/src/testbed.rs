//! `hafc.Testbed`: the virtual testbed's configuration, as TOML, dicts and
//! dotted keys.

use crate::convert::json_of;
use crate::errors::{sim_err, HafcError};
use hafc_sim::control::map::FrictionMap;
use hafc_sim::runs::identify::MapCache;
use hafc_sim::world::keys;
use hafc_sim::Testbed as SimTestbed;
use pyo3::exceptions::{PyKeyError, PyTypeError};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

pub(crate) fn json<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (v.to_string(),))
}

/// The friction map identified on `tb` (once per testbed object and the
/// copies made from it: its cache).
pub(crate) fn identified(py: Python<'_>, tb: &Testbed) -> PyResult<FrictionMap> {
    py.detach(|| tb.maps.get(&tb.inner)).map_err(sim_err)
}

/// The default testbed, for the functions called without one: its cache
/// holds the default testbed's identification (events do not enter it).
fn default_testbed() -> &'static Testbed {
    static DEFAULT: std::sync::OnceLock<Testbed> = std::sync::OnceLock::new();
    DEFAULT.get_or_init(Testbed::new)
}

/// The virtual testbed's complete configuration: the default testbed (the
/// paper's setup); ``from_toml``, ``from_file`` and ``from_dict`` read
/// others, ``set`` and ``updated`` change keys.
///
/// Parameters
/// ----------
/// (none: ``Testbed()`` is the default testbed)
#[pyclass(name = "Testbed", module = "hafc._hafc")]
#[derive(Clone)]
pub(crate) struct Testbed {
    pub(crate) inner: SimTestbed,
    /// The friction maps identified on this testbed (and on the testbeds
    /// derived from it, which share the cache): each identified once, as a
    /// real joint is; `clear_identified()` empties it.
    pub(crate) maps: Arc<MapCache>,
}

impl Testbed {
    /// A testbed with a cache of its own.
    pub(crate) fn of(inner: SimTestbed) -> Self {
        Testbed {
            inner,
            maps: Arc::new(MapCache::bounded(MAPS_PER_TESTBED)),
        }
    }

    /// `inner`, derived from this testbed: it shares the cache.
    pub(crate) fn derived(&self, inner: SimTestbed) -> Self {
        Testbed {
            inner,
            maps: self.maps.clone(),
        }
    }
}

/// The most identifications one testbed's cache (it and the testbeds derived
/// from it) holds.
const MAPS_PER_TESTBED: usize = 16;

#[pymethods]
impl Testbed {
    /// The default testbed (the paper's setup).
    #[new]
    fn new() -> Self {
        Testbed::of(SimTestbed::default())
    }

    /// Parses TOML over the default.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        SimTestbed::from_toml(text)
            .map(Testbed::of)
            .map_err(sim_err)
    }

    /// Reads a TOML file over the default.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        SimTestbed::from_file(&path)
            .map(Testbed::of)
            .map_err(sim_err)
    }

    /// A nested dict (any subset of the sections) over the default.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::new().updated(d)
    }

    /// The complete testbed as TOML.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The complete testbed as a nested dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json(
            py,
            &serde_json::to_value(&self.inner).expect("serialisable"),
        )
    }

    /// A copy with the keys of the nested dict `d` replaced, validated.
    pub(crate) fn updated(&self, d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let v = json_of(d, "")?;
        let t: toml::Value =
            toml::Value::try_from(v).map_err(|e| PyTypeError::new_err(e.to_string()))?;
        self.inner
            .overridden(t)
            .map(|inner| self.derived(inner))
            .map_err(sim_err)
    }

    /// Forgets the friction maps identified on this testbed (and on those
    /// derived from it): the next run identifies again.
    fn clear_identified(&self) {
        self.maps.clear();
    }

    /// How many identified maps this testbed's cache holds (it and the
    /// testbeds derived from it; at most 16, the oldest forgotten first).
    fn identifications(&self) -> usize {
        self.maps.len()
    }

    /// The value at a dotted key such as `"drive.k_j"`.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let root = toml::Value::try_from(&self.inner).expect("a testbed is TOML");
        let v = keys::get(&root, key)
            .ok_or_else(|| PyKeyError::new_err(format!("unknown key `{key}`")))?;
        json(py, &serde_json::to_value(v).expect("TOML values are JSON"))
    }

    /// Sets the value at a dotted key; the testbed is validated and left
    /// unchanged if the value is invalid.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let v: toml::Value = toml::Value::try_from(json_of(value, key)?)
            .map_err(|e| PyTypeError::new_err(format!("{key}: {e}")))?;
        let user = keys::nest([(key, v)]).map_err(HafcError::new_err)?;
        self.inner = self.inner.overridden(user).map_err(sim_err)?;
        Ok(())
    }

    /// Anti-resonance and resonance, Hz.
    fn resonances(&self) -> (f64, f64) {
        self.inner.resonances()
    }

    /// The plant's exact lumped static map (the truth an identification is
    /// compared with).
    fn lumped_static_map<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json(
            py,
            &serde_json::to_value(self.inner.lumped_static_map()).expect("serialisable"),
        )
    }

    /// The static map identified on this testbed, which the observers start
    /// from (at half of it); runs the identification once per testbed.
    fn identified<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let m = identified(py, self)?;
        json(py, &serde_json::to_value(m).expect("serialisable"))
    }

    fn __eq__(&self, other: &Testbed) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        let (fa, fr) = self.inner.resonances();
        format!(
            "Testbed(N={}, anti-resonance {fa:.1} Hz, resonance {fr:.1} Hz)",
            self.inner.drive.n
        )
    }
}

pub(crate) fn testbed_or_default(t: Option<&Testbed>) -> Testbed {
    t.unwrap_or_else(|| default_testbed()).clone()
}
