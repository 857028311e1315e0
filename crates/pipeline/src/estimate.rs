//! The cost of a plan's runs, in events, extrapolated from runs already done (any preset's
//! cache), or from a coarse prior per particle and simulated second where none was done.
//!
//! Each cached run gives, per stage, events per simulated second while shaking (by sample, lateral
//! boundary, frequency and amplitude), events of the mixing stage per second, and events of each
//! reduce-and-stop. A planned run is priced with the rates of the closest cached runs: the same
//! drive if cached, else the same sample, boundary and frequency, else the same sample, else all
//! runs, else the prior. The stop's cost is taken as it was measured, not scaled (it depends on the bed, not on
//! how long it shook).

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use granseg_figures::Plan;
use granseg_h5::{H5Reader, read_stage_log};
use granseg_physics::config::StageKind;
use granseg_physics::{RunConfig, Validated};

/// Measured costs of one cached run.
#[derive(Debug, Clone, Copy, Default)]
struct Rates {
    /// Events per simulated second while shaking at the run's drive.
    shake_per_s: f64,
    /// Events per simulated second of the mixing stage (NaN without one).
    mix_per_s: f64,
    /// Events of one reduce + stop.
    stop_events: f64,
}

/// Keys from the most to the least specific.
fn keys(v: &Validated) -> [String; 4] {
    let s = &v.sample;
    let sample = format!("{}L {}S d_S {:.4} mm", s.n_large, s.n_small, s.d_small_m * 1e3);
    let lateral = format!("{:?}", v.setup.boundary);
    let drive = v.stages.iter().find(|s| s.kind == StageKind::Shake && s.name != "mix" && s.name != "reduce");
    let (f, a) = drive.map_or((0.0, 0.0), |d| (d.frequency_hz, d.amplitude_m));
    [
        format!("{sample} {lateral} {f:.3} Hz {:.4} mm", a * 1e3),
        format!("{sample} {lateral} {f:.3} Hz"),
        sample,
        String::new(),
    ]
}

/// Simulated seconds of shaking (mix and reduce excluded), of mixing, and the number of stops.
fn durations(v: &Validated) -> (f64, f64, f64) {
    let mut shake = 0.0;
    let mut mix = 0.0;
    let mut stops = 0.0;
    for s in &v.stages {
        match (s.kind, s.name.as_str()) {
            (StageKind::Stop, _) => stops += 1.0,
            (_, "mix") => mix += s.duration_s,
            (_, "reduce") => {}
            _ => shake += s.duration_s,
        }
    }
    (shake, mix, stops)
}

fn measured(file: &Path) -> Result<(Validated, Rates)> {
    let r = H5Reader::open(file)?;
    let (_, v) = RunConfig::parse(&r.attr_str("/", "config_toml")?)?;
    let (mut shake_ev, mut shake_s, mut mix_ev, mut mix_s, mut stop_ev, mut stops) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0f64);
    for s in read_stage_log(&r)? {
        // Every kind the stage log lists but stale re-predictions (a resting plate contact
        // counts as a plate event and again as a resting one).
        let events: u64 = s.events.named().iter().filter(|(n, _)| *n != "stale").map(|(_, v)| v).sum();
        let events = events as f64;
        let seconds = s.end_s - s.start_s;
        match (s.kind, s.name.as_str()) {
            (StageKind::Stop, _) => {
                stop_ev += events;
                stops += 1.0;
            }
            (_, "reduce") => stop_ev += events,
            (_, "mix") => {
                mix_ev += events;
                mix_s += seconds;
            }
            _ => {
                shake_ev += events;
                shake_s += seconds;
            }
        }
    }
    let per = |e: f64, s: f64| if s > 0.0 { e / s } else { f64::NAN };
    Ok((
        v,
        Rates {
            shake_per_s: per(shake_ev, shake_s),
            mix_per_s: per(mix_ev, mix_s),
            stop_events: stop_ev / stops.max(1.0),
        },
    ))
}

/// Events per particle per simulated second of a run priced without measured runs: a coarse
/// prior (the smoke preset's runs span 400 to 10,000, most below 2,000; dense beds at low Γ
/// are the expensive ones).
pub const PRIOR_EVENTS_PER_PARTICLE_S: f64 = 2000.0;

/// Simulated seconds a stop is priced at by the prior.
const PRIOR_STOP_S: f64 = 0.3;

/// What a run was priced by, from the most to the least specific.
pub const LEVELS: [&str; 5] =
    ["same drive", "same sample, boundary and frequency", "same sample", "all cached runs", "prior"];

/// The estimated cost of one run of a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunPrice {
    /// Estimated events.
    pub events: f64,
    /// Index into [`LEVELS`]: what it was priced by.
    pub level: usize,
}

/// The price of every run of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Pricing {
    /// One per run of the plan, in plan order.
    pub runs: Vec<RunPrice>,
    /// Cached runs the rates were measured on.
    pub measured_runs: usize,
    /// Estimated events by sample.
    pub by_sample: BTreeMap<String, f64>,
}

impl Pricing {
    /// Estimated events of all runs.
    pub fn total_events(&self) -> f64 {
        self.runs.iter().map(|r| r.events).sum()
    }
}

/// Price every run of `plan` from the runs cached in `dir` (any preset's cache), or by the
/// prior where `dir` is `None` or holds no runs.
pub fn price(plan: &Plan, dir: Option<&Path>) -> Result<Pricing> {
    let mut by_key: BTreeMap<String, Vec<Rates>> = BTreeMap::new();
    let mut files = 0;
    if let Some(dir) = dir {
        for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
            let path = entry?.path();
            if path.extension().is_some_and(|e| e == "h5") {
                let (v, rates) = measured(&path).with_context(|| format!("reading {}", path.display()))?;
                for k in keys(&v) {
                    by_key.entry(k).or_default().push(rates);
                }
                files += 1;
            }
        }
    }
    let mean = |list: &[Rates], f: fn(&Rates) -> f64| {
        let v: Vec<f64> = list.iter().map(f).filter(|x| x.is_finite()).collect();
        if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
    };
    let mut runs = Vec::with_capacity(plan.runs.len());
    let mut by_sample: BTreeMap<String, f64> = BTreeMap::new();
    for run in &plan.runs {
        let (_, v) = RunConfig::parse(&run.config).with_context(|| format!("plan run {}", run.key))?;
        let ks = keys(&v);
        let (shake_s, mix_s, stops) = durations(&v);
        let found = ks.iter().enumerate().find_map(|(i, k)| by_key.get(k).map(|l| (i, l)));
        let price = match found {
            Some((level, list)) => {
                let mix_rate = mean(list, |r| r.mix_per_s);
                let events = mean(list, |r| r.shake_per_s) * shake_s
                    + if mix_s > 0.0 { mix_rate.max(0.0) * mix_s } else { 0.0 }
                    + mean(list, |r| r.stop_events) * stops;
                RunPrice { events, level }
            }
            None => {
                let n = (v.sample.n_large + v.sample.n_small) as f64;
                RunPrice {
                    events: PRIOR_EVENTS_PER_PARTICLE_S * n * (shake_s + mix_s + PRIOR_STOP_S * stops),
                    level: 4,
                }
            }
        };
        *by_sample.entry(ks[2].clone()).or_default() += price.events;
        runs.push(price);
    }
    Ok(Pricing { runs, measured_runs: files, by_sample })
}

/// The estimate of every run as a tab-separated table (plan index, key, label, events, hours at
/// `rate` events per second), one line per run in plan order.
pub fn table(plan: &Plan, pricing: &Pricing, rate: f64) -> String {
    let mut lines = String::from("index\tkey\tlabel\testimated_events\thours_at_rate\tpriced_by\n");
    for (index, (run, p)) in plan.runs.iter().zip(&pricing.runs).enumerate() {
        lines.push_str(&format!(
            "{index}\t{}\t{}\t{:.4e}\t{:.3}\t{}\n",
            run.key,
            run.label,
            p.events,
            p.events / rate / 3600.0,
            LEVELS[p.level]
        ));
    }
    lines
}

/// A summary: events by sample, how the runs were priced, core-hours at `rate`.
pub fn report(plan: &Plan, pricing: &Pricing, rate: f64) -> String {
    let mut out = String::from("| sample | estimated events |\n|---|---|\n");
    for (sample, events) in &pricing.by_sample {
        out.push_str(&format!("| {sample} | {events:.3e} |\n"));
    }
    let mut levels = [0usize; 5];
    for r in &pricing.runs {
        levels[r.level] += 1;
    }
    let how: Vec<String> =
        LEVELS.iter().zip(levels).filter(|(_, n)| *n > 0).map(|(l, n)| format!("{n} by {l}")).collect();
    let total = pricing.total_events();
    out.push_str(&format!(
        "\n{} runs at quality {}: {total:.3e} events estimated from {} cached runs ({})\n",
        plan.runs.len(),
        plan.quality,
        pricing.measured_runs,
        how.join(", ")
    ));
    out.push_str(&format!("at {rate:.3e} events/s per core: {:.1} core-hours\n", total / rate / 3600.0));
    let mut unpriced: Vec<&str> = plan
        .runs
        .iter()
        .zip(&pricing.runs)
        .filter(|(_, p)| p.level >= 3)
        .map(|(r, _)| r.label.split(' ').next().unwrap_or(""))
        .collect();
    unpriced.sort_unstable();
    unpriced.dedup();
    if !unpriced.is_empty() {
        out.push_str(&format!(
            "warning: no cached run of the samples {} — their runs are priced by other samples' rates or the prior, which can be off by an order of magnitude (a deep ratio-3 bed takes ten times the events per particle of the typical sample); cache one run of each first\n",
            unpriced.join(", ")
        ));
    }
    out
}

/// `--rate` (of `figures estimate` and `figures submit`): a finite number of events per second
/// per core, at least one.
pub fn check_rate(rate: f64) -> Result<()> {
    if !(rate.is_finite() && rate >= 1.0) {
        return Err(crate::input_error(format!("--rate = {rate}: must be a finite number of events per second ≥ 1")));
    }
    Ok(())
}

/// Price `plan` (from the runs cached in `from`, or the prior), write the per-run table to `table`
/// if given, and return the summary ([`report`]).
pub fn estimate(plan: &Plan, from: Option<&Path>, rate: f64, table_file: Option<&Path>) -> Result<String> {
    check_rate(rate)?;
    let pricing = price(plan, from)?;
    let mut out = String::new();
    if let Some(path) = table_file {
        crate::write_atomic(path, table(plan, &pricing, rate).as_bytes())
            .map_err(|e| crate::input_error(format!("cannot write {}: {e}", path.display())))?;
        out.push_str(&format!("wrote the estimate of each run to {}\n", path.display()));
    }
    out.push_str(&report(plan, &pricing, rate));
    Ok(out)
}
