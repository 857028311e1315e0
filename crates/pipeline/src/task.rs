//! Running the runs of a plan into the cache, with checkpoints.
//!
//! A run's checkpoint (`checkpoints/KEY.h5`: the engine, the driver and every observer) is taken
//! at one of the run's rebuild points — fixed by its config, so the trajectory never depends on
//! when files were written — once `every` wall-clock seconds have passed since the last one, and
//! at the next rebuild point after a stop was asked for (a batch system's end-of-time signal);
//! the run then returns [`Outcome::Interrupted`]. Run again, it continues from its checkpoint,
//! and its cache file is byte-identical to that of a run that never stopped. A checkpoint that
//! cannot be read, belongs to another config or does not fit the run is reported and the run
//! starts afresh; a damaged cache file is reported and its run done again.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime};

use anyhow::{Context, Result};
use granseg_figures::{Plan, PlanEntry};
use granseg_h5::{read_checkpoint, write_checkpoint};
use granseg_physics::run::{CheckpointSink, RunCheckpoint};
use granseg_physics::{Progress, RunError};

use crate::cache::{self, Cached};
use crate::{Layout, input_error};

/// Default wall-clock time between checkpoint files, in s.
pub const DEFAULT_CHECKPOINT_EVERY_S: f64 = 300.0;

/// When to write checkpoints.
#[derive(Debug, Clone, Copy)]
pub struct CheckpointPolicy<'a> {
    /// Wall-clock time between checkpoint files (zero: at every rebuild point).
    pub every: Duration,
    /// Once set (by a signal handler, say), the run writes a checkpoint at its next rebuild point
    /// and stops; a task starts no further run.
    pub stop: &'a AtomicBool,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Its cache file was there already.
    Cached,
    /// It ran to the end and its cache file was written.
    Finished {
        /// Events of the whole run (stale ones included).
        events: u64,
        /// Wall-clock time of this process, in s.
        seconds: f64,
        /// Simulated time of the checkpoint it continued from, in s.
        resumed_at_s: Option<f64>,
        /// Checkpoint files written by this process.
        checkpoints: u32,
    },
    /// It stopped after writing a checkpoint at this simulated time, in s (or before it started,
    /// at `NaN`).
    Interrupted {
        /// Simulated time of the checkpoint, in s.
        time_s: f64,
    },
}

/// The checkpoint file of a run.
pub fn checkpoint_path(layout: &Layout, key: &str) -> PathBuf {
    layout.checkpoints.join(format!("{key}.h5"))
}

struct FileSink<'a> {
    path: &'a Path,
    config: &'a str,
    policy: CheckpointPolicy<'a>,
    last: Instant,
    written: u32,
}

impl CheckpointSink for FileSink<'_> {
    fn due(&mut self, _time_s: f64) -> bool {
        self.policy.stop.load(Ordering::Relaxed) || self.last.elapsed() >= self.policy.every
    }

    fn store(&mut self, cp: &RunCheckpoint) -> ControlFlow<()> {
        match write_checkpoint(self.path, self.config, cp) {
            Ok(()) => self.written += 1,
            // The run goes on (the previous checkpoint, if any, is still whole); a stop still stops.
            Err(e) => eprintln!("warning: checkpoint not written: {e}"),
        }
        self.last = Instant::now();
        if self.policy.stop.load(Ordering::Relaxed) { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
    }
}

/// Remove temporary files of `KEY.h5` left in `dir` by killed writers (older than ten minutes,
/// so a writer that is still alive elsewhere keeps its own).
fn remove_stale_temporaries(dir: &Path, key: &str) {
    let prefix = format!("{key}.h5.");
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let old = e
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| SystemTime::now().duration_since(t).ok())
            .is_some_and(|age| age > Duration::from_secs(600));
        if name.starts_with(&prefix) && name.ends_with(".tmp") && old {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// The checkpoint to continue `entry` from, if there is a usable one (an unusable one is
/// reported and removed).
fn usable_checkpoint(path: &Path, entry: &PlanEntry) -> Option<RunCheckpoint> {
    if !path.exists() {
        return None;
    }
    match read_checkpoint(path) {
        Ok((config, cp)) if config == entry.config => return Some(cp),
        Ok(_) => eprintln!("warning: {} belongs to another config; {} starts afresh", path.display(), entry.label),
        Err(e) => {
            eprintln!("warning: checkpoint {} is unreadable ({e}); {} starts afresh", path.display(), entry.label)
        }
    }
    let _ = std::fs::remove_file(path);
    None
}

/// Run `entry` into the cache of `layout` (nothing to do if its cache file is complete),
/// continuing from its checkpoint if it has one.
pub fn run_entry(
    entry: &PlanEntry,
    layout: &Layout,
    policy: CheckpointPolicy<'_>,
    progress: &mut dyn FnMut(&Progress<'_>),
) -> Result<Outcome> {
    match cache::check(&layout.cache, entry) {
        Cached::Done => return Ok(Outcome::Cached),
        Cached::Missing => {}
        Cached::Damaged(reason) => {
            let file = cache::path(&layout.cache, &entry.key);
            eprintln!("warning: cache file {} is damaged ({reason}); running {} again", file.display(), entry.label);
            std::fs::remove_file(&file).with_context(|| format!("removing {}", file.display()))?;
        }
    }
    if policy.stop.load(Ordering::Relaxed) {
        return Ok(Outcome::Interrupted { time_s: f64::NAN });
    }
    remove_stale_temporaries(&layout.cache, &entry.key);
    remove_stale_temporaries(&layout.checkpoints, &entry.key);
    let cp_path = checkpoint_path(layout, &entry.key);
    let started = Instant::now();
    let mut resume = usable_checkpoint(&cp_path, entry);
    loop {
        let mut sink = FileSink { path: &cp_path, config: &entry.config, policy, last: Instant::now(), written: 0 };
        let resumed_at_s = resume.as_ref().map(|cp| cp.engine.time_s);
        match granseg_figures::runner::execute_resumable(&entry.config, progress, resume.as_ref(), &mut sink) {
            Ok(a) => {
                cache::store(&layout.cache, entry, &a)?;
                let _ = std::fs::remove_file(&cp_path);
                return Ok(Outcome::Finished {
                    events: a.output.counts.total(),
                    seconds: started.elapsed().as_secs_f64(),
                    resumed_at_s,
                    checkpoints: sink.written,
                });
            }
            Err(granseg_figures::Error::Run { source: RunError::Interrupted { time_s }, .. }) => {
                return Ok(Outcome::Interrupted { time_s });
            }
            Err(granseg_figures::Error::Run { source: RunError::Resume(why), .. }) if resume.is_some() => {
                eprintln!(
                    "warning: checkpoint {} does not fit ({why}); {} starts afresh",
                    cp_path.display(),
                    entry.label
                );
                let _ = std::fs::remove_file(&cp_path);
                resume = None;
            }
            Err(e) => return Err(anyhow::Error::new(e).context(format!("run {} ({})", entry.key, entry.label))),
        }
    }
}

/// Run the runs of task `task` of `plan` one after the other; stops at the first interruption.
/// Returns each run's plan index and outcome.
pub fn run_task(
    plan: &Plan,
    task: usize,
    layout: &Layout,
    policy: CheckpointPolicy<'_>,
    progress: &mut dyn FnMut(usize, &Progress<'_>),
) -> Result<Vec<(usize, Outcome)>> {
    let t = plan.tasks.get(task).ok_or_else(|| {
        input_error(if plan.tasks.is_empty() {
            format!("--task {task}: the plan has no tasks (written by `granseg figures plan`; `submit` packs runs into tasks)")
        } else {
            format!("--task {task}: the plan has {} tasks (0 … {})", plan.tasks.len(), plan.tasks.len() - 1)
        })
    })?;
    let mut outcomes = Vec::new();
    for &i in &t.runs {
        let outcome = run_entry(&plan.runs[i], layout, policy, &mut |p| progress(i, p))?;
        let stop = matches!(outcome, Outcome::Interrupted { .. });
        outcomes.push((i, outcome));
        if stop {
            break;
        }
    }
    Ok(outcomes)
}

/// The plan entry at `index`, or an input error that gives the range.
pub fn entry(plan: &Plan, index: usize) -> Result<&PlanEntry> {
    plan.runs.get(index).ok_or_else(|| {
        input_error(format!(
            "--index {index}: the plan has {} runs (0 … {})",
            plan.runs.len(),
            plan.runs.len().saturating_sub(1)
        ))
    })
}
