//! `cargo xtask figures --quality Q --estimate-from DIR`: the cost of a preset's plan, in events,
//! extrapolated from runs already done (any preset's cache in DIR).
//!
//! Each cached run gives, per stage, events per simulated second while shaking (by sample, lateral
//! boundary, frequency and amplitude), events of the mixing stage per second, and events of each
//! reduce-and-stop. A planned run is priced with the rates of the closest cached runs: the same
//! drive if cached, else the same sample, boundary and frequency, else the same sample, else all
//! runs. The stop's cost is taken as it was measured, not scaled (it depends on the bed, not on
//! how long it shook).

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result, bail};
use granseg_figures::Plan;
use granseg_h5::H5Reader;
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
    for k in r.members("stages")? {
        let g = format!("stages/{k}");
        let mut events = 0.0;
        for n in r.attr_names(&g)? {
            if n.starts_with("events_") && n != "events_stale" {
                events += r.attr_u64(&g, &n)? as f64;
            }
        }
        let (name, kind) = (r.attr_str(&g, "name")?, r.attr_str(&g, "kind")?);
        let seconds = r.attr_f64(&g, "end_s")? - r.attr_f64(&g, "start_s")?;
        match (kind.as_str(), name.as_str()) {
            ("stop", _) => {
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

/// Print the estimated events of `plan` from the cache in `dir` and return the total; with
/// `table`, write each run's estimate there (tab-separated, one line per run in plan order).
pub fn run(plan: &Plan, dir: &Path, rate: f64, table: Option<&Path>) -> Result<f64> {
    let mut by_key: BTreeMap<String, Vec<Rates>> = BTreeMap::new();
    let mut files = 0;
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
    if files == 0 {
        bail!("--estimate-from {}: no cached runs (*.h5) there", dir.display());
    }
    let mean = |list: &[Rates], f: fn(&Rates) -> f64| {
        let v: Vec<f64> = list.iter().map(f).filter(|x| x.is_finite()).collect();
        if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
    };
    let (mut total, mut exact, mut by_level) = (0.0, 0usize, [0usize; 4]);
    let mut by_sample: BTreeMap<String, f64> = BTreeMap::new();
    let mut lines = String::from("index\tkey\tlabel\testimated_events\thours_at_rate\n");
    for (index, run) in plan.runs.iter().enumerate() {
        let (_, v) = RunConfig::parse(&run.config).with_context(|| format!("plan run {}", run.key))?;
        let ks = keys(&v);
        let (level, list) = ks
            .iter()
            .enumerate()
            .find_map(|(i, k)| by_key.get(k).map(|l| (i, l)))
            .expect("the last key matches every cached run");
        by_level[level] += 1;
        exact += usize::from(level == 0);
        let (shake_s, mix_s, stops) = durations(&v);
        let mix_rate = mean(list, |r| r.mix_per_s);
        let events = mean(list, |r| r.shake_per_s) * shake_s
            + if mix_s > 0.0 { mix_rate.max(0.0) * mix_s } else { 0.0 }
            + mean(list, |r| r.stop_events) * stops;
        total += events;
        *by_sample.entry(ks[2].clone()).or_default() += events;
        lines.push_str(&format!("{index}\t{}\t{}\t{events:.4e}\t{:.3}\n", run.key, run.label, events / rate / 3600.0));
    }
    if let Some(path) = table {
        std::fs::write(path, &lines).with_context(|| format!("writing {}", path.display()))?;
        println!("wrote the estimate of each run to {}", path.display());
    }
    println!("| sample | estimated events |\n|---|---|");
    for (sample, events) in &by_sample {
        println!("| {sample} | {events:.3e} |");
    }
    println!(
        "\n{} runs at quality {}: {total:.3e} events estimated from {files} cached runs in {} ({exact} priced by the same drive, {} by sample, boundary and frequency, {} by sample, {} by all runs)",
        plan.runs.len(),
        plan.quality,
        dir.display(),
        by_level[1],
        by_level[2],
        by_level[3]
    );
    println!("at {rate:.3e} events/s per core: {:.1} core-hours", total / rate / 3600.0);
    Ok(total)
}
