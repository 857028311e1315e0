//! `granseg figures plan | task | assemble | estimate | submit`: the figure pipeline on a
//! machine that has only this binary (a cluster node) — docs/cluster.md. `cargo xtask figures`
//! runs the same pipeline on the local cores.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use anyhow::{Context, Result};
use granseg_figures::{Plan, Quality};
use granseg_pipeline::task::{CheckpointPolicy, DEFAULT_CHECKPOINT_EVERY_S, Outcome};
use granseg_pipeline::{Layout, estimate, input_error, submit};

/// Subcommands of `granseg figures`.
#[derive(clap::Subcommand)]
pub enum FiguresCommand {
    /// Write the plan of a preset: every run with its full config (TOML).
    Plan(PlanArgs),
    /// Run one run (`--index`) or one packed task (`--task`) of a plan into its cache, with
    /// checkpoints; continues from a checkpoint left by a killed or interrupted run.
    Task(TaskArgs),
    /// Write every figure of a plan from its cache (`DIR/ID.h5`, `DIR/ID.png`).
    Assemble(AssembleArgs),
    /// Estimate the cost of every run of a plan.
    Estimate(EstimateArgs),
    /// Pack a preset's runs into tasks and submit them to Slurm as job arrays, then the assembly.
    Submit(SubmitArgs),
}

/// Which figures, at which quality.
#[derive(clap::Args)]
pub struct Selection {
    /// Quality preset.
    #[arg(long, value_enum, default_value_t = Quality::Quick)]
    quality: Quality,
    /// Only these items (comma-separated ids, docs/figures.md).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
}

impl Selection {
    fn plan(&self) -> Result<Plan> {
        let figures = granseg_figures::select(&self.only).map_err(|e| input_error(format!("--only: {e}")))?;
        Ok(Plan::new(&figures, self.quality)?)
    }
}

/// Arguments of `granseg figures plan`.
#[derive(clap::Args)]
pub struct PlanArgs {
    #[command(flatten)]
    selection: Selection,
    /// The plan file to write.
    #[arg(short, long)]
    output: PathBuf,
}

/// Arguments of `granseg figures task`.
#[derive(clap::Args)]
pub struct TaskArgs {
    /// The plan file.
    #[arg(long)]
    plan: PathBuf,
    /// Run this run of the plan (0-based).
    #[arg(long, conflicts_with = "task", required_unless_present = "task")]
    index: Option<usize>,
    /// Run the runs of this packed task of the plan (0-based; `submit` packs them).
    #[arg(long)]
    task: Option<usize>,
    /// The directory of `cache/` and `checkpoints/` (default: the plan's directory).
    #[arg(long)]
    dir: Option<PathBuf>,
    /// Wall-clock seconds between checkpoints (taken at the run's next rebuild point; 0: at
    /// every rebuild point). SIGUSR1 or SIGTERM also take one, then the task exits with 75.
    #[arg(long, default_value_t = DEFAULT_CHECKPOINT_EVERY_S)]
    checkpoint_every_s: f64,
}

/// Arguments of `granseg figures assemble`.
#[derive(clap::Args)]
pub struct AssembleArgs {
    /// The plan file.
    #[arg(long)]
    plan: PathBuf,
    /// Where the figures go (default: the plan's directory); the cache is read from `cache/`
    /// beside the plan unless `--cache` says otherwise.
    #[arg(long)]
    out: Option<PathBuf>,
    /// The run cache (default: `cache/` beside the plan).
    #[arg(long)]
    cache: Option<PathBuf>,
}

/// Arguments of `granseg figures estimate`.
#[derive(clap::Args)]
pub struct EstimateArgs {
    #[command(flatten)]
    selection: Selection,
    /// Price the runs from the runs cached in this directory (any preset's `DIR/cache`);
    /// without it, from a coarse prior.
    #[arg(long)]
    from: Option<PathBuf>,
    /// Events per second on one core of the nodes.
    #[arg(long, default_value_t = 4.7e5)]
    rate: f64,
    /// Also write the estimate of every run (tab-separated) to this file.
    #[arg(long)]
    table: Option<PathBuf>,
}

/// Arguments of `granseg figures submit`.
#[derive(clap::Args)]
pub struct SubmitArgs {
    #[command(flatten)]
    selection: Selection,
    /// The directory of the plan, cache, checkpoints, job scripts, logs and figures (on a file
    /// system every node sees).
    #[arg(long)]
    out: PathBuf,
    /// Price the runs from the runs cached in this directory (default: the runs already in
    /// OUT/cache, else a coarse prior).
    #[arg(long)]
    estimate_from: Option<PathBuf>,
    /// Events per second on one core of the nodes.
    #[arg(long, default_value_t = 4.7e5)]
    rate: f64,
    /// Longest packed task, in minutes of estimated wall time (longer runs are tasks of their own).
    #[arg(long, default_value_t = 60.0)]
    max_task_minutes: f64,
    /// Each array's time limit is its longest task's estimate times this.
    #[arg(long, default_value_t = 2.0)]
    margin: f64,
    /// Shortest time limit, in minutes.
    #[arg(long, default_value_t = 10.0)]
    min_time_minutes: f64,
    /// The cluster's MaxArraySize (default: from `scontrol show config`, else Slurm's default 1001).
    #[arg(long)]
    max_array_size: Option<usize>,
    /// Times a task whose process was killed outright is requeued.
    #[arg(long, default_value_t = 3)]
    max_restarts: u32,
    /// Wall-clock seconds between checkpoints of a task.
    #[arg(long, default_value_t = DEFAULT_CHECKPOINT_EVERY_S)]
    checkpoint_every_s: f64,
    /// Memory of each task (sbatch --mem).
    #[arg(long, default_value = "1G")]
    mem: String,
    /// Further sbatch options for every job, e.g. `--sbatch-arg=--partition=short` (repeatable).
    #[arg(long = "sbatch-arg", allow_hyphen_values = true)]
    sbatch_args: Vec<String>,
    /// Write the plan and the job scripts, print what would be submitted, submit nothing.
    #[arg(long)]
    dry_run: bool,
}

/// What a command ended with: success, or a task interrupted after a checkpoint.
pub enum Finished {
    /// Done.
    Done,
    /// Stopped after a checkpoint; run again to continue.
    Interrupted,
}

/// Run `granseg figures …`.
pub fn figures(command: &FiguresCommand) -> Result<Finished> {
    match command {
        FiguresCommand::Plan(a) => {
            let plan = a.selection.plan()?;
            granseg_pipeline::write_plan(&a.output, &plan)?;
            eprintln!(
                "wrote {} ({} runs for {} items at quality {})",
                a.output.display(),
                plan.runs.len(),
                plan.items.len(),
                plan.quality
            );
            Ok(Finished::Done)
        }
        FiguresCommand::Task(a) => task(a),
        FiguresCommand::Assemble(a) => {
            let plan = granseg_pipeline::read_plan(&a.plan)?;
            let beside = a.plan.parent().map(|p| p.to_path_buf()).unwrap_or_default();
            let out = a.out.clone().unwrap_or_else(|| beside.clone());
            let cache = a.cache.clone().unwrap_or_else(|| Layout::in_dir(&beside).cache);
            let table = granseg_pipeline::assemble::assemble(&plan, &cache, &out, "headline.md", "", &mut |l| {
                eprintln!("{l}")
            })?;
            eprintln!("{table}");
            eprintln!("{} items at quality {}: figures in {}", plan.items.len(), plan.quality, out.display());
            Ok(Finished::Done)
        }
        FiguresCommand::Estimate(a) => {
            let plan = a.selection.plan()?;
            print!("{}", estimate::estimate(&plan, a.from.as_deref(), a.rate, a.table.as_deref())?);
            Ok(Finished::Done)
        }
        FiguresCommand::Submit(a) => {
            let plan = a.selection.plan()?;
            let own_cache = Layout::in_dir(&a.out).cache;
            let from = a.estimate_from.clone().or_else(|| own_cache.is_dir().then_some(own_cache));
            let pricing = estimate::price(&plan, from.as_deref())?;
            let max_array_size =
                a.max_array_size.or_else(submit::cluster_max_array_size).unwrap_or(submit::DEFAULT_MAX_ARRAY_SIZE);
            let options = submit::Options {
                max_task_s: a.max_task_minutes * 60.0,
                rate: a.rate,
                margin: a.margin,
                min_time_s: a.min_time_minutes * 60.0,
                max_array_size,
                max_restarts: a.max_restarts,
                checkpoint_every_s: a.checkpoint_every_s,
                mem: a.mem.clone(),
                sbatch_args: a.sbatch_args.clone(),
            };
            let granseg = std::env::current_exe().context("locating the granseg binary")?;
            eprint!("{}", estimate::report(&plan, &pricing, a.rate));
            let s = submit::submit(plan, &pricing, &a.out, &granseg, &options, a.dry_run)?;
            eprintln!("plan with {} cached runs in no task: {}", s.cached, s.plan_file.display());
            for ((spec, id), script) in s.arrays.iter().zip(&s.scripts) {
                eprintln!(
                    "array of tasks {} … {}, --time {}: {}",
                    spec.first,
                    spec.first + spec.count - 1,
                    submit::slurm_time(spec.time_s),
                    script.display()
                );
                match id {
                    Some(id) => println!("array {id} {}", spec.count),
                    None => println!("array (dry run) {}", spec.count),
                }
            }
            match &s.assemble {
                Some(id) => println!("assemble {id}"),
                None => println!(
                    "assemble (dry run) {}",
                    s.scripts.last().map(|p| p.display().to_string()).unwrap_or_default()
                ),
            }
            Ok(Finished::Done)
        }
    }
}

fn task(a: &TaskArgs) -> Result<Finished> {
    submit::check_checkpoint_every_s(a.checkpoint_every_s)?;
    let plan = granseg_pipeline::read_plan(&a.plan)?;
    let dir = a.dir.clone().unwrap_or_else(|| a.plan.parent().map(|p| p.to_path_buf()).unwrap_or_default());
    let layout = Layout::in_dir(&dir);
    // Check the arguments before preparing anything.
    if let Some(i) = a.index {
        granseg_pipeline::task::entry(&plan, i)?;
    }
    layout.prepare()?;
    // USR1 (Slurm's end-of-time signal) and TERM (requeue, cancel, preemption) ask for a
    // checkpoint at the next rebuild point and a stop; a second Ctrl-C ends the process at once.
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGUSR1, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop)).context("installing a signal handler")?;
    }
    signal_hook::flag::register_conditional_shutdown(signal_hook::consts::SIGINT, 130, Arc::clone(&stop))
        .context("installing a signal handler")?;
    signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&stop))
        .context("installing a signal handler")?;
    let policy = CheckpointPolicy { every: Duration::from_secs_f64(a.checkpoint_every_s), stop: &stop };
    let outcomes = match (a.index, a.task) {
        (Some(i), _) => vec![(i, granseg_pipeline::task::run_entry(&plan.runs[i], &layout, policy, &mut |_| {})?)],
        (None, Some(t)) => granseg_pipeline::task::run_task(&plan, t, &layout, policy, &mut |_, _| {})?,
        (None, None) => unreachable!("clap requires --index or --task"),
    };
    let mut interrupted = false;
    for (i, outcome) in &outcomes {
        let r = &plan.runs[*i];
        match outcome {
            Outcome::Cached => eprintln!("run {i} {} ({}): already in the cache", r.key, r.label),
            Outcome::Finished { events, seconds, resumed_at_s, checkpoints } => eprintln!(
                "run {i} {} ({}): {events} events in {seconds:.1} s{}, {checkpoints} checkpoints -> {}",
                r.key,
                r.label,
                resumed_at_s.map_or(String::new(), |t| format!(" (continued from t = {t:.3} s)")),
                granseg_pipeline::cache::path(&layout.cache, &r.key).display()
            ),
            Outcome::Interrupted { time_s } => {
                interrupted = true;
                if time_s.is_nan() {
                    eprintln!("run {i} {} ({}): not started (asked to stop)", r.key, r.label);
                } else {
                    eprintln!(
                        "run {i} {} ({}): stopped after a checkpoint at t = {time_s:.3} s; run again to continue",
                        r.key, r.label
                    );
                }
            }
        }
    }
    Ok(if interrupted { Finished::Interrupted } else { Finished::Done })
}
