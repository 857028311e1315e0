//! `granseg run CONFIG.toml -o OUT.h5`: one simulation, with progress on the terminal.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use granseg_h5::{Provenance, read_checkpoint, write_checkpoint, write_run_file};
use granseg_observables::Dataset;
use granseg_observables::segregation::{HeightRule, segregation_state};
use granseg_observables::spec::build_all;
use granseg_physics::config::MAX_SAMPLES;
use granseg_physics::run::{RunCheckpoint, build_engine, planned_samples, restore_engine, run_engine};
use granseg_physics::{Observer, RunConfig, RunError, Sampling};

use crate::dump::XyzDump;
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
    /// Write a checkpoint (engine, driver, observers) to this file at every checkpoint time
    /// (`output.checkpoint_interval_s`).
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// Continue from the checkpoint file (if it exists) instead of starting over.
    #[arg(long, requires = "checkpoint")]
    resume: bool,
    /// Write extended XYZ frames (OVITO) to this file.
    #[arg(long)]
    dump: Option<PathBuf>,
    /// Interval between dumped frames, in s of simulated time (default 0.01).
    #[arg(long, conflicts_with = "dump_phase_deg")]
    dump_interval_s: Option<f64>,
    /// Dump one frame per cycle at this plate phase, in degrees (0 = upward zero crossing).
    #[arg(long)]
    dump_phase_deg: Option<f64>,
}

/// The sampling of `--dump`.
fn dump_sampling(args: &RunArgs) -> Result<Sampling> {
    Ok(match (args.dump_interval_s, args.dump_phase_deg) {
        (_, Some(p)) if (0.0..360.0).contains(&p) => {
            Sampling::PlatePhase { phase_rad: p.to_radians(), every_cycles: 1 }
        }
        (_, Some(p)) => return Err(UsageError(format!("--dump-phase-deg = {p}: must be in [0, 360)")).into()),
        (Some(dt), None) if dt > 0.0 && dt.is_finite() => Sampling::Interval { interval_s: dt },
        (Some(dt), None) => return Err(UsageError(format!("--dump-interval-s = {dt}: must be > 0")).into()),
        (None, None) => Sampling::Interval { interval_s: 0.01 },
    })
}

/// Check before the first event that a file can be written at `path` (given as `flag`): not a
/// directory, a UTF-8 file name, an existing directory that takes a new file (a probe file is
/// created there and removed).
pub(crate) fn check_writable(flag: &str, path: &Path) -> Result<()> {
    let fail = |why: String| -> anyhow::Error { UsageError(format!("{flag} = {}: {why}", path.display())).into() };
    if path.is_dir() {
        return Err(fail("is a directory; give a file name".into()));
    }
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return Err(fail("needs a file name in UTF-8".into()));
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(fail(format!("the directory {} does not exist", dir.display())));
    }
    let probe = dir.join(format!(".{name}.{}.probe", std::process::id()));
    match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(fail(format!("cannot create a file in {}: {e}", dir.display()))),
    }
}

/// Run errors the user can fix (exit code 2): the config, the checkpoint, a collapse.
fn run_error(config: &Path, e: RunError) -> anyhow::Error {
    match e {
        RunError::Config(c) => anyhow::Error::new(UsageError(format!("{}: {c}", config.display()))),
        e @ (RunError::Resume(_) | RunError::Collapse { .. }) => {
            anyhow::Error::new(UsageError(format!("{}: {e}", config.display())))
        }
        other => anyhow::Error::new(other),
    }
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
    check_writable("-o/--output", &args.output)?;
    if let Some(path) = &args.checkpoint {
        if path == &args.output {
            return Err(UsageError(format!("--checkpoint = {}: must differ from -o/--output", path.display())).into());
        }
        check_writable("--checkpoint", path)?;
    }

    let mut observers =
        build_all(&config.observers, &validated).map_err(|e| UsageError(format!("{}: {e}", args.config.display())))?;
    if args.dump.is_some() {
        let sampling = dump_sampling(args)?;
        let samples = planned_samples(&validated, sampling, &|_| true);
        if samples.is_nan() || samples > MAX_SAMPLES {
            return Err(UsageError(format!(
                "--dump-interval-s = {}: would write {samples:.3e} frames; at most {MAX_SAMPLES:e} are allowed",
                args.dump_interval_s.unwrap_or(0.01)
            ))
            .into());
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
    let mut dump = match &args.dump {
        None => None,
        Some(path) => {
            let sampling = dump_sampling(args)?;
            Some(
                XyzDump::create(path, sampling)
                    .map_err(|e| UsageError(format!("cannot create {}: {e}", path.display())))?,
            )
        }
    };
    let mut attached: Vec<&mut dyn Observer> = observers.iter_mut().map(|o| o as &mut dyn Observer).collect();
    if let Some(d) = dump.as_mut() {
        attached.push(d);
    }
    let config_toml = config.to_toml();
    let resume_from = match (&args.checkpoint, args.resume) {
        (Some(path), true) if path.exists() => {
            let (stored, cp) = read_checkpoint(path).map_err(|e| UsageError(format!("cannot read checkpoint {e}")))?;
            if stored != config_toml {
                return Err(
                    UsageError(format!("checkpoint {} belongs to another config (or seed)", path.display())).into()
                );
            }
            if args.dump.is_some() {
                return Err(UsageError(
                    "--resume cannot continue --dump (the XYZ file is written as the run goes); resume without it"
                        .into(),
                )
                .into());
            }
            Some(cp)
        }
        _ => None,
    };
    let mut engine = match &resume_from {
        Some(cp) => restore_engine(&validated, cp),
        None => build_engine(&validated),
    }
    .map_err(|e| run_error(&args.config, e))?;
    let mut checkpoint_error: Option<anyhow::Error> = None;
    let mut on_checkpoint = |cp: &RunCheckpoint| {
        if let (Some(path), None) = (&args.checkpoint, &checkpoint_error)
            && let Err(e) = write_checkpoint(path, &config_toml, cp)
        {
            checkpoint_error = Some(anyhow::Error::new(e).context(format!("writing checkpoint {}", path.display())));
        }
    };
    let output = run_engine(
        &mut engine,
        &validated,
        &mut attached,
        &mut |p: &granseg_physics::Progress<'_>| {
            if p.stage != current_stage {
                current_stage = p.stage;
                stage_clock = Instant::now();
                stage_events = p.events;
                bar.reset();
                bar.set_prefix(format!("{}/{} {}", p.stage + 1, p.stages, p.stage_name));
            }
            let rate = (p.events - stage_events) as f64 / stage_clock.elapsed().as_secs_f64().max(1e-9);
            bar.set_position((p.fraction * 1000.0) as u64);
            let stage = &validated.stages[p.stage];
            let cycle = if stage.frequency_hz > 0.0 {
                let total = (stage.duration_s * stage.frequency_hz - 1e-9).ceil().max(1.0);
                format!("cycle {:.0}/{total:.0}, ", (p.fraction * total).floor())
            } else {
                String::new()
            };
            bar.set_message(format!(
                "{cycle}t = {:.3} s, {:.2e} events, {:.0}k events/s",
                p.time_s,
                p.events as f64,
                rate / 1e3
            ));
        },
        resume_from.as_ref(),
        &mut on_checkpoint,
    )
    .map_err(|e| run_error(&args.config, e))?;
    bar.finish_and_clear();
    drop(attached);
    if let Some(e) = checkpoint_error {
        return Err(e);
    }
    if let (Some(d), Some(path)) = (dump, &args.dump) {
        let frames = d.finish().with_context(|| format!("writing {}", path.display()))?;
        if !args.quiet {
            eprintln!("wrote {frames} frames to {}", path.display());
        }
    }

    let provenance = Provenance {
        config_toml: &config_toml,
        seed: config.seed,
        version: env!("CARGO_PKG_VERSION"),
        git_revision: env!("GRANSEG_GIT_REV"),
    };
    let results: Vec<Dataset> = observers.iter().flat_map(|o| o.results()).collect();
    let segregation = segregation_state(&engine.view(), &HeightRule::default());
    write_run_file(&args.output, &provenance, &output, &segregation, &results)
        .with_context(|| format!("writing {}", args.output.display()))?;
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
