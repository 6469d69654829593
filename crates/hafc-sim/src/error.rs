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

/// A core configuration error, which already names its field.
impl From<hafc_core::Error> for SimError {
    fn from(e: hafc_core::Error) -> Self {
        crate::keys::from_core(e)
    }
}
