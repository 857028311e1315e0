//! `cargo xtask figures`: plan the runs of the selected figures, run the missing ones in
//! parallel into the cache (`DIR/cache/KEY.h5`, run files written atomically; checkpoints in
//! `DIR/checkpoints/`, so an interrupted call continues where it stopped), then assemble every
//! figure from the cache into `DIR/ID.h5` and `DIR/ID.png`. The pipeline is
//! `granseg-pipeline`'s, the same as `granseg figures …` runs on a cluster.
//!
//! `--plan FILE` only writes the plan (for a cluster: docs/cluster.md); `--assemble` only
//! assembles, from a cache filled elsewhere.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use granseg_figures::{Plan, Quality};
use granseg_pipeline::task::{CheckpointPolicy, DEFAULT_CHECKPOINT_EVERY_S};
use granseg_pipeline::{Layout, cache, estimate};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rayon::prelude::*;

/// Default output directory (relative to the working directory; `/out` is gitignored).
pub const DEFAULT_OUT: &str = "out/figures";

/// Options of `cargo xtask figures`.
#[derive(Debug, clap::Args)]
pub struct FiguresArgs {
    /// Quality preset.
    #[arg(long, value_enum, default_value_t = Quality::Quick)]
    pub quality: Quality,
    /// Only these items (comma-separated ids, see docs/figures.md).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Output directory (figures in it, the run cache in DIR/cache).
    #[arg(long, default_value = DEFAULT_OUT)]
    pub out: PathBuf,
    /// Parallel runs (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Write the plan (every run: key and config) to this file and stop.
    #[arg(long)]
    pub plan: Option<PathBuf>,
    /// Assemble the figures from the cache only; fail if a run is missing.
    #[arg(long)]
    pub assemble: bool,
    /// Run only shard I of N (0-based: the plan's runs with index ≡ I mod N), e.g. `--shard 3/8`;
    /// figures are assembled only once every run is cached.
    #[arg(long, value_name = "I/N", conflicts_with_all = ["assemble", "plan"])]
    pub shard: Option<Shard>,
    /// Estimate the plan's cost in events from the runs cached in this directory (any preset's
    /// `DIR/cache`, e.g. out/figures/cache after a quick run) and stop.
    #[arg(long, conflicts_with_all = ["assemble", "plan", "shard"])]
    pub estimate_from: Option<PathBuf>,
    /// With --estimate-from: events per second per core for the core-hours (measure it with
    /// `cargo xtask bench`).
    #[arg(long, default_value_t = 4.7e5)]
    pub rate: f64,
    /// With --estimate-from: also write the estimate of every run (plan index, key, label,
    /// events, hours at --rate) to this tab-separated file, e.g. to set a cluster job's time
    /// limit per array task.
    #[arg(long, requires = "estimate_from")]
    pub estimate_table: Option<PathBuf>,
    /// After assembling, also draw the PNGs of the selected items as thumbnails on one image,
    /// e.g. `--contact-sheet docs/images/contact_sheet.png` (with `--assemble`: from the cache,
    /// without running).
    #[arg(long, value_name = "PNG", conflicts_with_all = ["plan", "estimate_from"])]
    pub contact_sheet: Option<PathBuf>,
    /// No progress bars.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `--shard I/N`: the plan's runs with index ≡ I mod N, 0 ≤ I < N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// I, the shard's index.
    pub index: usize,
    /// N, the number of shards.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (i, n) = s.split_once('/').ok_or("expected I/N, e.g. 0/4")?;
        let number = |x: &str| x.trim().parse::<usize>().map_err(|e| format!("{x:?}: {e}"));
        let (index, count) = (number(i)?, number(n)?);
        if index >= count {
            return Err("need 0 <= I < N".into());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Run the command.
pub fn run(args: &FiguresArgs) -> Result<()> {
    let quality = args.quality;
    let figures = granseg_figures::select(&args.only)?;
    let plan = Plan::new(&figures, quality)?;
    if let Some(path) = &args.plan {
        granseg_pipeline::write_plan(path, &plan)?;
        eprintln!(
            "wrote {} ({} runs for {} items at quality {quality})",
            path.display(),
            plan.runs.len(),
            figures.len()
        );
        return Ok(());
    }
    if let Some(dir) = &args.estimate_from {
        print!("{}", estimate::estimate(&plan, Some(dir), args.rate, args.estimate_table.as_deref())?);
        return Ok(());
    }
    let layout = Layout::in_dir(&args.out);
    layout.prepare()?;
    let started = Instant::now();
    let shard = args.shard;
    let missing: Vec<_> = plan
        .runs
        .iter()
        .enumerate()
        .filter(|(i, _)| shard.is_none_or(|s| i % s.count == s.index))
        .map(|(_, r)| r)
        .filter(|r| cache::check(&layout.cache, r) != cache::Cached::Done)
        .collect();
    if args.assemble && !missing.is_empty() {
        bail!(
            "{} of {} runs are not in {} (first: {} {})",
            missing.len(),
            plan.runs.len(),
            layout.cache.display(),
            missing[0].key,
            missing[0].label
        );
    }
    if !missing.is_empty() {
        run_missing(&missing, &layout, args)?;
    }
    let ran = started.elapsed().as_secs_f64();
    if let Some(shard) = shard {
        let left = plan.runs.iter().filter(|r| cache::check(&layout.cache, r) != cache::Cached::Done).count();
        if left > 0 {
            eprintln!(
                "shard {shard}: {} runs done ({ran:.0} s); {left} runs of other shards are not cached yet",
                missing.len()
            );
            return Ok(());
        }
    }
    // Only a run of every item writes the headline file (an `--only` call would overwrite it
    // with a part).
    let headline = if args.only.is_empty() { "headline.md" } else { "headline-only.md" };
    let note = format!(" ({ran:.0} s of runs in this call)");
    let quiet = args.quiet;
    let table = granseg_pipeline::assemble::assemble(&plan, &layout.cache, &args.out, headline, &note, &mut |l| {
        if !quiet {
            eprintln!("{l}");
        }
    })?;
    if !args.quiet {
        eprintln!("{table}");
    }
    if let Some(sheet) = &args.contact_sheet {
        write_contact_sheet(sheet, &figures, &args.out, quality)?;
        eprintln!("wrote {}", sheet.display());
    }
    eprintln!(
        "{} items at quality {quality}: {} runs ({} run now, {:.0} s), figures in {} ({:.0} s in total)",
        figures.len(),
        plan.runs.len(),
        missing.len(),
        ran,
        args.out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Thumbnails of every selected item's `DIR/ID.png`, four to a row, in the registry's order.
fn write_contact_sheet(
    path: &std::path::Path,
    figures: &[&granseg_figures::Figure],
    dir: &std::path::Path,
    quality: Quality,
) -> Result<()> {
    let mut items = Vec::new();
    for f in figures {
        let png = dir.join(format!("{}.png", f.id));
        let img = image::open(&png).with_context(|| format!("reading {}", png.display()))?.to_rgb8();
        items.push((format!("{} ({})", f.id, f.paper), img));
    }
    let title = format!("granseg: the {} items of Schröter et al. (2006), {quality} preset", figures.len());
    let sheet = granseg_figures::plot::contact_sheet(&title, &items, 4)?;
    let mut bytes = Vec::new();
    sheet.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    granseg_pipeline::write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
}

fn run_missing(missing: &[&granseg_figures::PlanEntry], layout: &Layout, args: &FiguresArgs) -> Result<()> {
    let never = AtomicBool::new(false);
    let policy = CheckpointPolicy { every: Duration::from_secs_f64(DEFAULT_CHECKPOINT_EVERY_S), stop: &never };
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build()?;
    let multi = if args.quiet {
        MultiProgress::with_draw_target(indicatif::ProgressDrawTarget::hidden())
    } else {
        MultiProgress::new()
    };
    let total = multi.add(ProgressBar::new(missing.len() as u64));
    total.set_style(
        ProgressStyle::with_template("runs {pos}/{len} [{bar:30}] {elapsed_precise} (eta {eta})")?
            .progress_chars("=> "),
    );
    let run_style = ProgressStyle::with_template("  {prefix:<44} [{bar:20}] {msg}")?.progress_chars("=> ");
    let done = AtomicUsize::new(0);
    let outcome: Vec<Result<()>> = pool.install(|| {
        missing
            .par_iter()
            .map(|entry| {
                let bar = multi.insert_before(&total, ProgressBar::new(1000));
                bar.set_style(run_style.clone());
                bar.set_prefix(entry.label.clone());
                let t = Instant::now();
                let result = granseg_pipeline::task::run_entry(entry, layout, policy, &mut |p| {
                    bar.set_position((((p.stage as f64 + p.fraction) / p.stages as f64) * 1000.0) as u64);
                    bar.set_message(format!("{} t = {:.2} s, {:.1e} events", p.stage_name, p.time_s, p.events as f64));
                });
                let result = result.map(|_| ());
                bar.finish_and_clear();
                multi.remove(&bar);
                total.inc(1);
                done.fetch_add(1, Ordering::Relaxed);
                if args.quiet {
                    // keep quiet
                } else if let Err(e) = &result {
                    let _ = multi.println(format!("run {} failed: {e:#}", entry.label));
                } else {
                    let _ = multi.println(format!("  done {} ({:.1} s)", entry.label, t.elapsed().as_secs_f64()));
                }
                result
            })
            .collect()
    });
    total.finish_and_clear();
    let failures: Vec<String> = outcome.iter().filter_map(|r| r.as_ref().err().map(|e| format!("{e:#}"))).collect();
    if !failures.is_empty() {
        bail!("{} of {} runs failed; the others are cached:\n{}", failures.len(), missing.len(), failures.join("\n"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;

    #[test]
    fn shard_is_i_of_n_with_i_below_n() {
        assert_eq!("3/8".parse::<Shard>(), Ok(Shard { index: 3, count: 8 }));
        assert_eq!(" 0 / 1 ".parse::<Shard>(), Ok(Shard { index: 0, count: 1 }));
        assert_eq!("3/8".parse::<Shard>().unwrap().to_string(), "3/8");
        for bad in ["8/8", "0/0", "3", "a/4", "-1/4", "1/4/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn every_quality_preset_is_a_value_of_the_option() {
        let names: Vec<String> =
            Quality::value_variants().iter().map(|q| q.to_possible_value().unwrap().get_name().to_owned()).collect();
        assert_eq!(names, Quality::ALL.map(|q| q.name().to_owned()));
        assert_eq!(Quality::from_str("paper", false), Ok(Quality::Paper));
    }
}
