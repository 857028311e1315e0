//! The figure pipeline: the files and processes between a figure plan and the figures.
//!
//! `granseg-figures` decides what to run and how results become figures, without touching a
//! file; this crate is where that meets the disk and the batch system, so that `cargo xtask
//! figures` (local, all cores) and `granseg figures …` (a cluster node with only the binary and a
//! plan file) call the same functions:
//!
//! - [`cache`]: one run file per run, `cache/KEY.h5`, written atomically and checked on reading;
//! - [`task`]: run one run (or one batch task of runs) into the cache, checkpointing to
//!   `checkpoints/KEY.h5` and continuing from there, exactly, after a kill or the end of a job;
//! - [`assemble`]: every figure of a plan from the cache (`ID.h5`, `ID.png`, `headline.md`);
//! - [`estimate`]: the cost of every run of a plan, from runs already done or from a prior;
//! - [`submit`]: pack the runs into batch tasks and submit job arrays to Slurm.
//!
//! Errors are `anyhow` chains with the file and run they concern; input the user can fix (a plan
//! of another version, an index out of range, an unwritable directory, a damaged cache file at
//! assembly) is an [`InputError`], which the command line reports with exit code 2.
#![deny(missing_docs)]

pub mod assemble;
pub mod cache;
pub mod estimate;
pub mod headline;
pub mod submit;
pub mod task;
pub mod write;

use std::path::{Path, PathBuf};

/// Bad input the user can fix; the message says what and where (exit code 2 on the command line).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// Shorthand for an [`InputError`] as an `anyhow::Error`.
pub fn input_error(message: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(InputError(message.into()))
}

/// Where the pipeline keeps its files: `DIR/plan.toml`, `DIR/cache/`, `DIR/checkpoints/`, the
/// figures in `DIR/`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    /// The run cache (`KEY.h5` per finished run).
    pub cache: PathBuf,
    /// Checkpoints of unfinished runs (`KEY.h5`).
    pub checkpoints: PathBuf,
}

impl Layout {
    /// `cache/` and `checkpoints/` inside `dir`.
    pub fn in_dir(dir: &Path) -> Layout {
        Layout { cache: dir.join("cache"), checkpoints: dir.join("checkpoints") }
    }

    /// Create both directories and check that they can be written, so a run never finds out at
    /// its end that its result cannot be stored.
    pub fn prepare(&self) -> anyhow::Result<()> {
        for dir in [&self.cache, &self.checkpoints] {
            std::fs::create_dir_all(dir)
                .map_err(|e| input_error(format!("cannot create directory {}: {e}", dir.display())))?;
            let probe = dir.join(format!(".write-test.{}", std::process::id()));
            std::fs::write(&probe, b"")
                .map_err(|e| input_error(format!("directory {} is not writable: {e}", dir.display())))?;
            let _ = std::fs::remove_file(&probe);
        }
        Ok(())
    }
}

/// Read a plan file.
pub fn read_plan(path: &Path) -> anyhow::Result<granseg_figures::Plan> {
    let text =
        std::fs::read_to_string(path).map_err(|e| input_error(format!("cannot read plan {}: {e}", path.display())))?;
    granseg_figures::Plan::from_toml(&text).map_err(|e| input_error(format!("{}: {e}", path.display())))
}

/// Write `bytes` to `path` atomically: into a temporary file `NAME.<pid>.tmp` beside it, which is
/// written, synced and closed before it is renamed onto `path` (the rename then synced through
/// the directory where the file system can). A process killed at any step leaves either the old
/// file (or none) or the complete new one under `path`, at most a `*.tmp` file beside it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!("{name}.{}.tmp", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
        // `f` is closed here, before the rename.
    })();
    if let Err(e) = written.and_then(|()| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    if let Some(dir) = path.parent() {
        let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
        let _ = std::fs::File::open(dir).and_then(|d| d.sync_all());
    }
    Ok(())
}

/// Write a plan file (atomically, [`write_atomic`]).
pub fn write_plan(path: &Path, plan: &granseg_figures::Plan) -> anyhow::Result<()> {
    write_atomic(path, plan.to_toml().as_bytes())
        .map_err(|e| input_error(format!("cannot write {}: {e}", path.display())))
}
