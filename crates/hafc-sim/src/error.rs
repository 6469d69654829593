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

/// A core configuration error, which already names its field.
impl From<hafc_core::Error> for SimError {
    fn from(e: hafc_core::Error) -> Self {
        crate::keys::from_core(e)
    }
}
