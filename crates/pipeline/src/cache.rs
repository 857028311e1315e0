//! The run cache: one run file per run (`granseg-h5`'s run-file layout, docs/hdf5-layout.md)
//! named by the run's key, written atomically, so a complete file under the final name means
//! "the run is done"; [`check`] tells a damaged file from a finished one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use granseg_figures::{PlanEntry, RunResult};
use granseg_h5::{H5Reader, ObjectKind, Provenance, read_stage_log, write_run_file};
use granseg_observables::Dataset;

/// The cache file of a run.
pub fn path(cache_dir: &Path, key: &str) -> PathBuf {
    cache_dir.join(format!("{key}.h5"))
}

/// What the cache holds for a run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Cached {
    /// A complete run file of this run's config.
    Done,
    /// No file.
    Missing,
    /// A file that is not a complete run file of this config (truncated, foreign, of another
    /// config); the reason.
    Damaged(String),
}

/// Check the cache file of `entry` without reading its datasets: it opens, holds this run's
/// config and a final state.
pub fn check(cache_dir: &Path, entry: &PlanEntry) -> Cached {
    let file = path(cache_dir, &entry.key);
    if !file.exists() {
        return Cached::Missing;
    }
    let verdict = (|| -> Result<(), String> {
        let r = H5Reader::open(&file).map_err(|e| e.to_string())?;
        let config = r.attr_str("/", "config_toml").map_err(|e| e.to_string())?;
        if config != entry.config {
            return Err("it holds the run of another config".into());
        }
        r.shape("final_state/position").map_err(|e| e.to_string())?;
        Ok(())
    })();
    match verdict {
        Ok(()) => Cached::Done,
        Err(reason) => Cached::Damaged(reason),
    }
}

/// Write the cache file of a finished run.
pub fn store(cache_dir: &Path, entry: &PlanEntry, a: &granseg_figures::runner::RunArtifacts) -> Result<()> {
    let provenance = Provenance {
        config_toml: &entry.config,
        seed: a.config.seed,
        version: env!("CARGO_PKG_VERSION"),
        git_revision: "not recorded (figure cache)",
    };
    let target = path(cache_dir, &entry.key);
    write_run_file(&target, &provenance, &a.output, &a.segregation, &a.datasets)
        .with_context(|| format!("writing {}", target.display()))
}

fn walk(r: &H5Reader, group: &str, prefix: &str, out: &mut BTreeMap<String, Dataset>) -> Result<()> {
    for m in r.members(group)? {
        let at = format!("{group}/{m}");
        let name = if prefix.is_empty() { m.clone() } else { format!("{prefix}/{m}") };
        match r.kind(&at)? {
            Some(ObjectKind::Group) => walk(r, &at, &name, out)?,
            Some(ObjectKind::Dataset) => {
                let values = r.read_vec::<f64>(&at)?;
                let description = r.description(&at)?.unwrap_or_default();
                let d = Dataset::shaped(&name, &r.units(&at)?, &description, r.shape(&at)?, values);
                out.insert(name, d);
            }
            None => {}
        }
    }
    Ok(())
}

/// Read a cache file back into a [`RunResult`], with the image counts of its final state
/// (computed now, from the current counter; older cache files may still hold stored ones, which
/// are replaced).
pub fn read(file: &Path, key: &str) -> Result<RunResult> {
    let ctx = || format!("reading {}", file.display());
    let r = H5Reader::open(file).with_context(ctx)?;
    let pos = r.read_vec::<f64>("final_state/position").with_context(ctx)?;
    let mut events = 0;
    let came_to_rest = read_stage_log(&r).with_context(ctx)?.iter().all(|s| s.came_to_rest != Some(false));
    for n in r.attr_names("events")? {
        if n != "stale" {
            events += r.attr_u64("events", &n)?;
        }
    }
    let mut datasets = BTreeMap::new();
    if r.kind("observers")?.is_some() {
        walk(&r, "observers", "", &mut datasets).with_context(ctx)?;
    }
    let config = r.attr_str("/", "config_toml").with_context(ctx)?;
    let mut result = RunResult {
        key: key.to_owned(),
        positions_m: pos.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        radii_m: r.read_vec::<f64>("final_state/radius")?,
        species: r.read_vec::<u8>("final_state/species")?,
        n_top: r.attr_u64("final_state", "n_top")?,
        n_bottom: r.attr_u64("final_state", "n_bottom")?,
        came_to_rest,
        events,
        datasets,
    };
    granseg_figures::runner::add_image_counts(&mut result, &config).with_context(ctx)?;
    Ok(result)
}
