//! `granseg task --plan FILE --index I`: run one run of a figure plan (written by
//! `cargo xtask figures --plan FILE`) into the figure cache, for cluster job arrays
//! (docs/cluster.md). The cache file is the run's run file, named by its key; it is written
//! atomically, and a run whose file exists is skipped.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use granseg_figures::Plan;
use granseg_h5::{Provenance, write_run_file};

use crate::UsageError;

/// Arguments of `granseg task`.
#[derive(clap::Args)]
pub struct TaskArgs {
    /// The plan file (TOML, from `cargo xtask figures --plan FILE`).
    #[arg(long)]
    plan: PathBuf,
    /// Index of the run in the plan, from 0 (a Slurm array's `$SLURM_ARRAY_TASK_ID`).
    #[arg(long)]
    index: usize,
    /// The cache directory (default: `cache/` beside the plan file; `cargo xtask figures
    /// --out DIR --assemble` reads DIR/cache).
    #[arg(long)]
    cache: Option<PathBuf>,
}

/// Run the command.
pub fn task(args: &TaskArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.plan)
        .map_err(|e| UsageError(format!("cannot read plan {}: {e}", args.plan.display())))?;
    let plan = Plan::from_toml(&text).map_err(|e| UsageError(format!("{}: {e}", args.plan.display())))?;
    let entry = plan.runs.get(args.index).ok_or_else(|| {
        UsageError(format!(
            "--index {}: the plan has {} runs (0 … {})",
            args.index,
            plan.runs.len(),
            plan.runs.len().saturating_sub(1)
        ))
    })?;
    let cache = match &args.cache {
        Some(c) => c.clone(),
        None => args.plan.parent().map(|p| p.join("cache")).unwrap_or_else(|| PathBuf::from("cache")),
    };
    std::fs::create_dir_all(&cache).with_context(|| format!("creating {}", cache.display()))?;
    let target = cache.join(format!("{}.h5", entry.key));
    if target.exists() {
        eprintln!("{} ({}) is already in {}", entry.key, entry.label, cache.display());
        return Ok(());
    }
    let started = Instant::now();
    let a = granseg_figures::runner::execute(&entry.config, &mut |_| {})?;
    // The same provenance as `cargo xtask figures` writes, so cache files do not depend on
    // which of the two ran them.
    let provenance = Provenance {
        config_toml: &entry.config,
        seed: a.config.seed,
        version: env!("CARGO_PKG_VERSION"),
        git_revision: "not recorded (figure cache)",
    };
    write_run_file(&target, &provenance, &a.output, &a.segregation, &a.datasets)
        .with_context(|| format!("writing {}", target.display()))?;
    eprintln!(
        "{} ({}): {} events in {:.1} s -> {}",
        entry.key,
        entry.label,
        a.output.counts.total(),
        started.elapsed().as_secs_f64(),
        target.display()
    );
    Ok(())
}
