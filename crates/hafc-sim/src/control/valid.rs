//! What makes a testbed valid: its sections, each checked where it is
//! declared ([`crate::world::testbed`]), and the controller the core builds
//! from them, checked here where that controller is built
//! ([`super::setup`]). Every way to make a testbed (the default overridden,
//! a TOML text, a file) validates it so.

use super::setup::check;
use crate::error::SimError;
use crate::world::testbed::Testbed;
use std::path::Path;

impl Testbed {
    /// Reads a testbed TOML file over the default (every key optional).
    pub fn from_file(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::from_toml_in(&text, dir).map_err(|e| match e {
            SimError::Toml { message, .. } => SimError::Toml {
                path: path.to_path_buf(),
                message,
            },
            other => other.in_file(path),
        })
    }

    /// Parses TOML over the default: keys present override, unknown keys are
    /// an error, and the result is validated.
    pub fn from_toml(text: &str) -> Result<Self, SimError> {
        Self::from_toml_in(text, Path::new("."))
    }

    /// [`Testbed::from_toml`] with the files it names (a recorded task's
    /// setpoints) relative to `dir`.
    pub fn from_toml_in(text: &str, dir: &Path) -> Result<Self, SimError> {
        let mut user: toml::Value =
            toml::from_str(text).map_err(|e| crate::world::testbed::toml_err(e.to_string()))?;
        let tasks = user
            .get_mut("program")
            .and_then(|p| p.get_mut("tasks"))
            .and_then(|t| t.as_array_mut());
        for t in tasks.into_iter().flatten() {
            if let Some(toml::Value::String(f)) = t.get_mut("file") {
                *f = dir.join(&*f).display().to_string();
            }
        }
        Testbed::default().overridden(user)
    }

    /// This testbed with the keys present in `user` (a TOML table of any
    /// subset of the sections) replaced, validated. Unknown keys and values of
    /// the wrong type are [`SimError::Toml`] errors naming the key.
    ///
    /// An `events` array replaces this testbed's events (see
    /// [`crate::world::scenario`]); each event is checked against the testbed as it
    /// stands at that execution, and errors name the event. A `[program]`
    /// replaces this testbed's program as a whole ([`crate::world::program`]).
    pub fn overridden(&self, user: toml::Value) -> Result<Self, SimError> {
        let tb = self.overridden_unchecked(user)?;
        tb.validate()?;
        Ok(tb)
    }

    /// Checks every parameter (each section, then the task, the controller
    /// and the estimator as the core validates them, named by the testbed
    /// keys), and every event against the testbed as it stands when the
    /// event takes effect; the error names the key.
    pub fn validate(&self) -> Result<(), SimError> {
        self.check_sections()?;
        check(self)
    }
}
