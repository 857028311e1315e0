//! Every figure of a plan from the run cache: `DIR/ID.h5`, `DIR/ID.png` and the headline numbers.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use granseg_figures::{Figure, FigureOutput, Plan, Quality, RunResult};

use crate::cache::{self, Cached};
use crate::{headline, input_error, write};

/// The figures a plan is for, and its quality; an input error if the plan is not the one this
/// version of granseg would write for them (written by another version: its runs would not be
/// the ones the figures read).
pub fn figures_of(plan: &Plan) -> Result<(Vec<&'static Figure>, Quality)> {
    let quality: Quality = plan.quality.parse().map_err(|e| input_error(format!("plan: {e}")))?;
    let figures = plan
        .items
        .iter()
        .map(|id| granseg_figures::find(id).map_err(|e| input_error(format!("plan: {e}"))))
        .collect::<Result<Vec<_>>>()?;
    let current = Plan::new(&figures, quality)?;
    let theirs: Vec<&str> = plan.runs.iter().map(|r| r.key.as_str()).collect();
    let ours: Vec<&str> = current.runs.iter().map(|r| r.key.as_str()).collect();
    if theirs != ours {
        let unknown = theirs.iter().filter(|k| !ours.contains(k)).count();
        let absent = ours.iter().filter(|k| !theirs.contains(k)).count();
        return Err(input_error(format!(
            "the plan was written by another version of granseg: {unknown} of its {} runs are not planned by this version for its items, {absent} of the {} runs this version plans are not in it; write a new plan",
            theirs.len(),
            ours.len()
        )));
    }
    Ok((figures, quality))
}

/// Read every run of `plan` from `cache_dir`; an input error names the missing or damaged runs.
pub fn read_results(plan: &Plan, cache_dir: &Path) -> Result<BTreeMap<String, RunResult>> {
    let mut missing = Vec::new();
    let mut damaged = Vec::new();
    for (i, r) in plan.runs.iter().enumerate() {
        match cache::check(cache_dir, r) {
            Cached::Done => {}
            Cached::Missing => missing.push((i, r)),
            Cached::Damaged(why) => damaged.push((i, r, why)),
        }
    }
    if let Some((i, r, why)) = damaged.first() {
        return Err(input_error(format!(
            "{} of {} cache files in {} are damaged, first {} (index {i}, {}): {why}; run its task again (it is rerun) or delete the file",
            damaged.len(),
            plan.runs.len(),
            cache_dir.display(),
            r.key,
            r.label
        )));
    }
    if let Some((i, r)) = missing.first() {
        return Err(input_error(format!(
            "{} of {} runs are not in {} (first: index {i}, {} {})",
            missing.len(),
            plan.runs.len(),
            cache_dir.display(),
            r.key,
            r.label
        )));
    }
    // each file's image counts (a rendering and a count of two views) dominate; they are
    // independent, so the files are read on every core, and the map is the same in any order
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(plan.runs.len()).max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let read: Vec<Vec<(usize, Result<RunResult>)>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(r) = plan.runs.get(i) else { break };
                        done.push((i, cache::read(&cache::path(cache_dir, &r.key), &r.key)));
                    }
                    done
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    });
    let mut by_index: Vec<(usize, Result<RunResult>)> = read.into_iter().flatten().collect();
    by_index.sort_by_key(|(i, _)| *i);
    let mut results = BTreeMap::new();
    for (i, r) in by_index {
        let run = &plan.runs[i];
        // a file that opens and holds its config and final state, but not what a run writes
        let r = r.map_err(|e| {
            input_error(format!(
                "cache file {} (index {i}, {}) is damaged: {}; delete it and run its task again",
                cache::path(cache_dir, &run.key).display(),
                run.label,
                e.root_cause()
            ))
        })?;
        results.insert(run.key.clone(), r);
    }
    Ok(results)
}

/// Assemble the figures of `plan` from `cache_dir` into `out`; `headline_name` is the file of
/// the headline table (`headline.md` for a run of every item). Returns the table.
pub fn assemble(
    plan: &Plan,
    cache_dir: &Path,
    out: &Path,
    headline_name: &str,
    note: &str,
    log: &mut dyn FnMut(&str),
) -> Result<String> {
    let (figures, quality) = figures_of(plan)?;
    let results = read_results(plan, cache_dir)?;
    let not = results.values().filter(|r| !r.came_to_rest).count();
    if not > 0 {
        log(&format!(
            "note: {not} of {} runs did not meet the stop's rest criterion (stage log `came_to_rest` = 0)",
            results.len()
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| input_error(format!("cannot create {}: {e}", out.display())))?;
    let mut outputs: BTreeMap<&str, FigureOutput> = BTreeMap::new();
    for f in &figures {
        let t = Instant::now();
        let o = granseg_figures::registry::assemble(f, quality, &results)
            .with_context(|| format!("assembling {}", f.id))?;
        write::figure(out, f.id, &o)?;
        log(&format!(
            "{:<22} {} + .png ({:.1} s)",
            f.id,
            out.join(format!("{}.h5", f.id)).display(),
            t.elapsed().as_secs_f64()
        ));
        outputs.insert(f.id, o);
    }
    let table = headline::table(&outputs, &results);
    let text = format!("Headline numbers, quality {quality}, {} runs{note}\n\n{table}", plan.runs.len());
    crate::write_atomic(&out.join(headline_name), text.as_bytes())
        .with_context(|| format!("writing {}", out.join(headline_name).display()))?;
    Ok(table)
}
