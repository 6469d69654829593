//! Output directories written atomically.
//!
//! Every file is written into a fresh hidden directory beside `DIR` (same
//! file system); only when every file is complete is each one renamed into
//! `DIR`. A failure leaves `DIR` as it was, never a half-written file in it.

use crate::error::SimError;
use std::path::{Path, PathBuf};

/// The [`SimError::Io`] of `path`.
pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> SimError + '_ {
    move |source| SimError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A progress bar over `len` executions, drawn on stderr when `show`.
pub(crate) fn progress_bar(len: u64, show: bool) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    if show {
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} executions ({eta} left)")
                .expect("valid template"),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar
}

/// A staging directory for the files of `DIR`.
#[derive(Debug)]
pub struct Staging {
    out: PathBuf,
    tmp: tempfile::TempDir,
}

impl Staging {
    /// Creates `out` if needed, checks that it accepts files, and makes the
    /// staging directory beside it, so that an unwritable `out` fails before
    /// any work is done.
    pub fn new(out: &Path) -> Result<Self, SimError> {
        std::fs::create_dir_all(out).map_err(io(out))?;
        let parent = out.canonicalize().map_err(io(out))?;
        let parent = parent.parent().unwrap_or(Path::new("/")).to_path_buf();
        let tmp = tempfile::Builder::new()
            .prefix(".hafc-")
            .tempdir_in(&parent)
            .map_err(io(&parent))?;
        let probe = out.join(".hafc-write-probe");
        std::fs::write(&probe, b"").map_err(io(out))?;
        std::fs::remove_file(&probe).map_err(io(out))?;
        Ok(Staging {
            out: out.to_path_buf(),
            tmp,
        })
    }

    /// Where the files are written before [`Staging::commit`].
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// Writes `text` into the staging directory as `name`.
    pub fn write(&self, name: &str, text: &str) -> Result<(), SimError> {
        let path = self.path().join(name);
        std::fs::write(&path, text).map_err(io(&path))
    }

    /// Moves `files` (names in the staging directory) into `DIR`; the
    /// staging directory is removed.
    pub fn commit(self, files: &[String]) -> Result<(), SimError> {
        for f in files {
            let dst = self.out.join(f);
            std::fs::rename(self.path().join(f), &dst).map_err(io(&dst))?;
        }
        Ok(())
    }
}
