//! Output directories written atomically, and interruption.
//!
//! Every file is written into a fresh hidden directory beside `DIR` (same
//! file system); only when every file is complete is each one renamed into
//! `DIR`. A failure or an interruption leaves `DIR` as it was, never a
//! half-written file in it: the hidden directory is removed, and so is `DIR`
//! itself if the run created it and it is still empty.
//!
//! An interruption ([`interrupt`], which the `hafc` command line calls on
//! Ctrl-C) makes every long loop of the testbed stop at its next execution
//! with [`SimError::Interrupted`], so that the staging directories are
//! cleaned up on the way out.

use crate::error::SimError;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Asks every running experiment to stop at its next execution (safe to
/// call from a signal handler's thread).
pub fn interrupt() {
    INTERRUPTED.store(true, Ordering::Relaxed);
}

/// Whether [`interrupt`] was called.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}

/// [`SimError::Interrupted`] once [`interrupt`] was called.
pub(crate) fn check_interrupt() -> Result<(), SimError> {
    if interrupted() {
        Err(SimError::Interrupted)
    } else {
        Ok(())
    }
}

/// Writes `text` to `path` atomically: into a temporary file beside it, then
/// renamed over it. A reader sees the old file or the whole new one.
pub fn write_atomic(path: &Path, text: &str) -> Result<(), SimError> {
    use std::io::Write;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut tmp = tempfile::Builder::new()
        .prefix(".hafc-")
        .tempfile_in(dir)
        .map_err(io(dir))?;
    tmp.write_all(text.as_bytes()).map_err(io(path))?;
    tmp.as_file().sync_all().map_err(io(path))?;
    tmp.persist(path).map_err(|e| SimError::Io {
        path: path.to_path_buf(),
        source: e.error,
    })?;
    Ok(())
}

/// The [`SimError::Io`] of `path`.
pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> SimError + '_ {
    move |source| SimError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A progress bar over `len` `unit`s (executions, runs), drawn on stderr
/// when `show`.
pub(crate) fn progress_bar(len: u64, show: bool, unit: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    if show {
        bar.set_style(
            indicatif::ProgressStyle::with_template(&format!(
                "{{bar:40}} {{pos}}/{{len}} {unit} ({{eta}} left)"
            ))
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
    // `out` did not exist before; removed again if left empty
    created: bool,
    committed: bool,
}

impl Staging {
    /// Creates `out` if needed, checks that it accepts files, and makes the
    /// staging directory beside it, so that an unwritable `out` fails before
    /// any work is done.
    pub fn new(out: &Path) -> Result<Self, SimError> {
        let created = !out.exists();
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
            created,
            committed: false,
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
    pub fn commit(mut self, files: &[String]) -> Result<(), SimError> {
        self.committed = true;
        for f in files {
            let dst = self.out.join(f);
            std::fs::rename(self.path().join(f), &dst).map_err(io(&dst))?;
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        // the staging directory goes with `tmp`; an output directory this
        // run created and never filled goes too (fails harmlessly if not empty)
        if self.created && !self.committed {
            let _ = std::fs::remove_dir(&self.out);
        }
    }
}
