//! `granseg run CONFIG.toml -o OUT.h5`: one simulation, with progress on the terminal.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use granseg_h5::{write_run_file, Provenance};
use granseg_physics::{RunConfig, RunError};
use indicatif::{ProgressBar, ProgressStyle};

use crate::UsageError;

/// Arguments of `granseg run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// The run configuration (TOML; see data/samples/ and docs/physics.md).
    config: PathBuf,
    /// The run file to write (HDF5).
    #[arg(short, long)]
    output: PathBuf,
    /// Override the seed of the config.
    #[arg(long)]
    seed: Option<u64>,
    /// Check for overlaps after every event (slow).
    #[arg(long)]
    paranoid: bool,
    /// No progress bar.
    #[arg(short, long)]
    quiet: bool,
}

/// Run the command.
pub fn run(args: &RunArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.config)
        .map_err(|e| UsageError(format!("cannot read config {}: {e}", args.config.display())))?;
    let mut config = RunConfig::from_toml(&text).map_err(|e| UsageError(format!("{}: {e}", args.config.display())))?;
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if args.paranoid {
        config.engine.paranoid = true;
    }
    let validated = config.validate().map_err(|e| UsageError(format!("{}: {e}", args.config.display())))?;
    if let Some(dir) = args.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(UsageError(format!("output directory {} does not exist", dir.display())).into());
        }
    }

    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(1000) };
    bar.set_style(
        ProgressStyle::with_template("{prefix:>14} [{bar:30}] {percent:>3}% {msg} (eta {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let started = Instant::now();
    let mut current_stage = usize::MAX;
    let mut stage_clock = Instant::now();
    let mut stage_events = 0u64;
    let output = granseg_physics::run(&validated, &mut [], &mut |p: &granseg_physics::Progress<'_>| {
        if p.stage != current_stage {
            current_stage = p.stage;
            stage_clock = Instant::now();
            stage_events = p.events;
            bar.reset();
            bar.set_prefix(format!("{}/{} {}", p.stage + 1, p.stages, p.stage_name));
        }
        let rate = (p.events - stage_events) as f64 / stage_clock.elapsed().as_secs_f64().max(1e-9);
        bar.set_position((p.fraction * 1000.0) as u64);
        bar.set_message(format!("t = {:.3} s, {:.2e} events, {:.0}k events/s", p.time_s, p.events as f64, rate / 1e3));
    })
    .map_err(|e| match e {
        RunError::Config(c) => anyhow::Error::new(UsageError(format!("{}: {c}", args.config.display()))),
        other => anyhow::Error::new(other),
    })?;
    bar.finish_and_clear();

    let provenance = Provenance {
        config_toml: &config.to_toml(),
        seed: config.seed,
        version: env!("CARGO_PKG_VERSION"),
        git_revision: env!("GRANSEG_GIT_REV"),
    };
    write_run_file(&args.output, &provenance, &output).with_context(|| format!("writing {}", args.output.display()))?;
    if !args.quiet {
        let secs = started.elapsed().as_secs_f64();
        for st in &output.stages {
            let rest = match st.came_to_rest {
                Some(true) => ", came to rest",
                Some(false) => ", did NOT come to rest within its longest duration",
                None => "",
            };
            eprintln!(
                "  {:<12} t = {:>8.3} … {:>8.3} s, {:>11} events{rest}",
                st.name,
                st.start_s,
                st.end_s,
                st.events.total()
            );
        }
        eprintln!(
            "wrote {} ({} events in {:.1} s, {:.0}k events/s)",
            args.output.display(),
            output.counts.total(),
            secs,
            output.counts.total() as f64 / secs / 1e3
        );
    }
    Ok(())
}
