//! Errors of the testbed and the command line: each names the file, the key
//! and the reason.

use std::path::PathBuf;

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A testbed file is not valid TOML or has an unknown or mistyped key.
    #[error("{path}: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// The parser's message (names the key and its line).
        message: String,
    },
    /// A parameter is out of its valid range.
    #[error("{origin}{key}: {reason}")]
    Invalid {
        /// Where the parameter came from (`"FILE: "` or empty).
        origin: String,
        /// The key, as written in the testbed TOML (e.g. `drive.k_j`).
        key: String,
        /// Why it is invalid.
        reason: String,
    },
    /// The run was interrupted (Ctrl-C) before it finished; nothing was
    /// written for it.
    #[error("interrupted: nothing half-written was left (a sweep keeps its finished runs; rerun it to resume)")]
    Interrupted,
    /// Writing a log failed.
    #[error("{path}: {message}")]
    Log {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

impl SimError {
    /// An invalid parameter or input: the key it was given under and why.
    pub fn invalid(key: impl Into<String>, reason: impl Into<String>) -> Self {
        SimError::Invalid {
            origin: String::new(),
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// Attaches the file a parameter came from.
    pub fn in_file(self, path: &std::path::Path) -> Self {
        match self {
            SimError::Invalid { key, reason, .. } => SimError::Invalid {
                origin: format!("{}: ", path.display()),
                key,
                reason,
            },
            other => other,
        }
    }
}

/// A number as a message prints it: engineering notation (`1.2346e300`,
/// `-3.0000e-9`) outside `1e-3..1e4`, else at most six significant digits
/// (`0.125`, `621.9`), so that a huge or tiny value reads at a glance.
///
/// ```
/// use hafc_sim::error::eng;
/// assert_eq!(eng(1e300), "1.0000e300");
/// assert_eq!(eng(-2.5e-7), "-2.5000e-7");
/// assert_eq!(eng(621.9), "621.9");
/// assert_eq!(eng(0.1 + 0.2), "0.3");
/// assert_eq!(eng(0.0), "0");
/// assert_eq!(eng(f64::NAN), "NaN");
/// ```
pub fn eng(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-3..1e4).contains(&a) {
        let digits = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        s
    } else {
        format!("{x:.4e}")
    }
}

/// `x` finite and positive, else an error naming `key`.
pub(crate) fn positive(key: &str, x: f64) -> Result<(), SimError> {
    if !x.is_finite() {
        Err(SimError::invalid(key, "must be finite"))
    } else if x <= 0.0 {
        Err(SimError::invalid(key, "must be positive"))
    } else {
        Ok(())
    }
}

/// A core configuration error, named by the testbed key its field comes
/// from ([`from_core`]).
impl From<hafc_core::Error> for SimError {
    fn from(e: hafc_core::Error) -> Self {
        from_core(e)
    }
}

// The core validates the configuration it is given (`try_build`), under
// its own field names (`supervisor.enter`, `reference.filter_hz`);
// `from_core` names the testbed key each one comes from, so that
// `hybrid.enter = 1.5` is refused as `hybrid.enter: out of range ...`.

/// The core's configuration fields that the testbed names otherwise, and
/// the testbed keys they are built from (in `setup`). A field built from
/// several keys names them all; one built from the identified map names the
/// map. A field not here is named by its own path where the testbed has a
/// key of that path (`controller.k_p`, `observer.load_torque.gamma`, an
/// array's element `observer.gamma[1]` by the array), so that a parameter
/// of a section that is the core's own type needs no line here.
const CORE_FIELDS: &[(&str, &str)] = &[
    ("dt", "timing.dt"),
    ("joint.n", "drive.n"),
    ("joint.k_j", "drive.k_j"),
    ("joint.d_j", "drive.d_j"),
    ("joint.j_m", "drive.j_m"),
    ("joint.j_l", "drive.j_l"),
    ("controller.u_max", "drive.u_max"),
    (
        "controller",
        "controller.k_p, controller.k_v, controller.k_i",
    ),
    ("lugre.beta", "observer.beta"),
    ("lugre.fc", "identified map: fc"),
    ("lugre.fs", "identified map: fs"),
    ("lugre.vs", "identified map: vs"),
    ("lugre", "identified map"),
    ("coulomb_fc", "identified map: fc"),
    ("reference.filter_hz", "hybrid.filter_hz"),
    ("supervisor.enter", "hybrid.enter"),
    ("supervisor.leave", "hybrid.leave"),
    ("supervisor.delta", "hybrid.delta"),
    ("load.gamma_rl", "hybrid.gamma_rl"),
    ("dob.inertia", "drive.j_m, drive.j_l"),
    ("dob", "dob.bandwidth_hz"),
    ("trajectory.target", "task.distance"),
    ("trajectory.velocity", "task.velocity"),
    ("trajectory.acceleration", "task.acceleration"),
    ("trajectory.jerk", "task.jerk"),
    ("trajectory.snap", "task.snap"),
    ("trajectory.dwell", "task.dwell"),
    ("trajectory", "task.distance"),
    // relations the core states without a field of their own
    ("task.period < dt", "task"),
    ("task.period / dt > u32::MAX", "task"),
    ("jm", "drive.j_m"),
    ("n", "drive.n"),
    ("observer.initial.sigma0", "observer.beta"),
    ("observer.initial.sigma2", "identified map: sigma2"),
    ("static_sigma2", "identified map: sigma2"),
    ("offset.b", "identified map: offset"),
    ("offset", "identified map: offset"),
    ("estimator.gravity_angle_noise", "sensors.accel_noise"),
    ("accelerometers.radius", "sensors.accel_radius"),
    ("axis.sliding_speed", "estimator.sliding_speed"),
    ("estimator.gyro_noise", "sensors.gyro_noise"),
    ("estimator.gyro_bias_walk", "sensors.gyro_bias_walk"),
    ("estimator.accel_noise", "sensors.accel_noise"),
    ("estimator.encoder_resolution", "sensors.encoder_counts"),
    ("estimator.accel_offset_std", "estimator.accel_offset"),
    ("estimator.offsets_start", "estimator.accel_offset_start"),
    ("stream.depth", "program.depth"),
    ("estimator.accel_offset_std[0]", "estimator.accel_offset"),
    ("estimator.accel_offset_std[1]", "estimator.accel_offset"),
    ("estimator.accel_offset_std[2]", "estimator.accel_offset"),
    (
        "estimator.accel_offset_walk[0]",
        "estimator.accel_offset_walk",
    ),
    (
        "estimator.accel_offset_walk[1]",
        "estimator.accel_offset_walk",
    ),
    (
        "estimator.accel_offset_walk[2]",
        "estimator.accel_offset_walk",
    ),
    ("payload.j_min", "payload.min_factor"),
    ("payload.j_max", "payload.max_factor"),
    ("payload", "payload.min_factor, payload.max_factor"),
    ("stream.derivative_step", "program.derivative_step"),
];

/// The testbed key a core field is built from (`None`: a field with no
/// testbed key): the key table's entry (the core fields the testbed names
/// otherwise), else the field's own path (an array's element named by the
/// array) where the testbed has that key.
pub fn testbed_key(core_field: &str) -> Option<String> {
    if let Some((_, k)) = CORE_FIELDS.iter().find(|(f, _)| *f == core_field) {
        return Some((*k).to_string());
    }
    static KEYS: std::sync::OnceLock<toml::Value> = std::sync::OnceLock::new();
    let keys = KEYS.get_or_init(|| {
        toml::Value::try_from(crate::Testbed::default()).expect("the default testbed is TOML")
    });
    let path = core_field.split('[').next().unwrap_or(core_field);
    crate::world::keys::get(keys, path)
        .filter(|v| !v.is_table())
        .map(|_| path.to_string())
}

/// A core configuration error, named by the testbed key the field comes
/// from; the core's own name stays in the reason where it differs.
pub fn from_core(e: hafc_core::Error) -> SimError {
    use hafc_core::Error::*;
    let field = e.field();
    let reason = match e {
        OutOfRange(_) => format!("out of range: {}", e.reason()),
        Unstable(_) => format!("unstable: {}", e.reason()),
        _ => e.reason().to_string(),
    };
    match testbed_key(field) {
        Some(key) if key == field => SimError::invalid(key, reason),
        Some(key) => SimError::invalid(key, format!("{reason} (the core's {field})")),
        None => SimError::invalid("configuration", e.to_string()),
    }
}
