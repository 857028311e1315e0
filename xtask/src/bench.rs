//! `cargo xtask bench`: collisions per second of the engine on the three reference cases, the
//! reference code run beside case (a) in the same call, the scaling cases in nanoseconds per
//! collision, and a render time; results also go to `target/bench/engine.json` and the table of
//! docs/physics.md ("Speed") to `target/bench/speed.md`.
//!
//! Collisions (pair, side wall, plate and lid events: the events that change velocities) are the
//! measure of speed between codes and between cell sizes. Events (collisions and cell crossings)
//! are printed beside them as information only: how many crossings there are depends on the cell
//! method, so more events per second need not mean a faster simulation.
//!
//! The reference is Smallenburg's event-driven hard-sphere code (EDMD, EPJE 45, 22 (2022)), run
//! by a script that prints one line `reference_collisions_per_second <value> collisions <n>
//! seconds <wall>` for case (a)'s state (N = 10976 elastic spheres at packing 0.30, periodic,
//! FCC start). With `--reference SCRIPT` (or the default location, when it exists) the bench
//! alternates one timed repetition of case (a) with one run of the script and prints the measured
//! ratio of the medians; beside the scaling cases of hard spheres it runs a copy of the script
//! set to their N (for as many collisions), where the script sets N and the run's length as the
//! reference script does. Without it, it prints no ratio.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use granseg_physics::{Drive, Engine, RunConfig, run::build_engine};

/// Default location of the reference script, relative to the repository root.
pub const DEFAULT_REFERENCE: &str = "../shared/anchors/edmd-single/run.sh";

/// Options of `cargo xtask bench`.
pub struct Options<'a> {
    /// Events timed per case and repetition.
    pub events: u64,
    /// Timed repetitions per case (the median is reported).
    pub repeats: usize,
    /// Only the cases whose name contains one of these comma-separated texts.
    pub only: Option<&'a str>,
    /// The reference script, if given.
    pub reference: Option<PathBuf>,
    /// Do not run the reference even if found at the default location.
    pub no_reference: bool,
}

/// A benchmark case.
struct Case {
    name: String,
    what: String,
    config: String,
    /// Drive during the measurement (None: periodic box).
    drive: Option<(f64, f64)>,
    /// Simulated time to reach a steady state before timing, in s.
    warmup_s: f64,
    /// Figures stated elsewhere, not measured here: (label, collisions/s, what they count).
    stated: &'static [(&'static str, f64, &'static str)],
    /// The reference code runs beside this case, alternating, on the same state of this many
    /// hard spheres (case (a) and its scaling cases).
    reference_n: Option<u32>,
}

fn hard_spheres(n: u32) -> String {
    // n elastic smooth spheres of 2.38 mm at packing fraction 0.30 in a periodic cube (FCC start).
    let d: f64 = 2.38;
    let side = (f64::from(n) * std::f64::consts::PI * d.powi(3) / (6.0 * 0.30)).cbrt();
    format!(
        r#"seed = 1
[sample]
d_small_mm = 2.38
n_large = {n}
n_small = 0
[container]
lateral = "periodic_box"
width_mm = {side}
height_mm = {side}
[collisions]
e_normal = 1.0
mu = 0.0
beta_particle = -1.0
velocity_dependent = false
[[stage]]
name = "run"
duration_s = 1.0
"#
    )
}

/// The typical sample (one layer of each species) in a tube `width_mm` wide, with `lateral`
/// boundaries; the layers scale the counts with the area.
fn typical(f: f64, gamma: f64, width_mm: f64, lateral: &str) -> String {
    format!(
        r#"seed = 1
[sample]
d_small_mm = 1.19
layers_large = 1.0
layers_small = 1.0
[container]
lateral = "{lateral}"
width_mm = {width_mm}
[[stage]]
name = "shake"
frequency_hz = {f}
gamma = {gamma}
cycles = 100
"#
    )
}

/// The typical sample's drive, side walls and collision rules on one size: two layers of
/// 2.38 mm spheres (the typical bed's volume of material), one grid. Beside (b) and (c) it
/// shows what the second size costs, apart from the granular physics.
fn one_size(f: f64, gamma: f64) -> String {
    format!(
        r#"seed = 1
[sample]
d_large_mm = 2.38
d_small_mm = 2.38
layers_large = 1.0
layers_small = 1.0
[[stage]]
name = "shake"
frequency_hz = {f}
gamma = {gamma}
cycles = 100
"#
    )
}

fn cases() -> Vec<Case> {
    let mut v = vec![
        Case {
            name: "hard_spheres_N10976_phi0.30".into(),
            what: "(a) elastic hard spheres, N = 10976, φ 0.30, periodic".into(),
            config: hard_spheres(10976),
            drive: None,
            warmup_s: 0.002,
            stated: &[("DynamO", 115e3, "pair collisions per second on this state")],
            reference_n: Some(REFERENCE_N),
        },
        Case {
            name: "typical_15Hz_gamma4.5_walls".into(),
            what: "(b) typical sample, 15 Hz, Γ 4.5, walls".into(),
            config: typical(15.0, 4.5, 25.0, "walls"),
            drive: Some((15.0, 4.5)),
            warmup_s: 2.0,
            stated: &[],
            reference_n: None,
        },
        Case {
            name: "typical_80Hz_gamma20_walls".into(),
            what: "(c) typical sample, 80 Hz, Γ 20, walls".into(),
            config: typical(80.0, 20.0, 25.0, "walls"),
            drive: Some((80.0, 20.0)),
            warmup_s: 1.0,
            stated: &[],
            reference_n: None,
        },
        Case {
            name: "one_size_15Hz_gamma4.5_walls".into(),
            what: "(d) as (b) on one size (2 layers of 2.38 mm)".into(),
            config: one_size(15.0, 4.5),
            drive: Some((15.0, 4.5)),
            warmup_s: 2.0,
            stated: &[],
            reference_n: None,
        },
        Case {
            name: "one_size_80Hz_gamma20_walls".into(),
            what: "(e) as (c) on one size (2 layers of 2.38 mm)".into(),
            config: one_size(80.0, 20.0),
            drive: Some((80.0, 20.0)),
            warmup_s: 1.0,
            stated: &[],
            reference_n: None,
        },
    ];
    for n in [1372, 10976, 87808] {
        v.push(Case {
            name: format!("scaling_hard_spheres_N{n}"),
            what: format!("(a) at N = {n}"),
            config: hard_spheres(n),
            drive: None,
            warmup_s: 0.002,
            stated: &[],
            reference_n: Some(n),
        });
    }
    for lateral in ["walls", "periodic"] {
        for area in [1u32, 4, 16] {
            let width = 25.0 * f64::from(area).sqrt();
            v.push(Case {
                name: format!("scaling_typical_{lateral}_area{area}"),
                what: format!("(b), {lateral}, {area}× the area ({width} mm wide)"),
                config: typical(15.0, 4.5, width, lateral),
                drive: Some((15.0, 4.5)),
                // Shorter than (b)'s warm-up: the cost per collision settles within a second.
                warmup_s: 1.0,
                stated: &[],
                reference_n: None,
            });
        }
    }
    v
}

/// What one case measured.
struct Measured {
    particles: usize,
    /// Collisions/s and events/s of each timed repetition, by the wall clock; collisions per
    /// CPU second of the engine's thread.
    collision_rates: Vec<f64>,
    event_rates: Vec<f64>,
    cpu_collision_rates: Vec<f64>,
    /// Event mix of the timed stretch, as fractions of its events: pair, cell, wall, plate; and
    /// stale re-predictions per event.
    mix: [f64; 5],
}

/// CPU time of the calling thread, in s (Linux: the first field of /proc/thread-self/schedstat,
/// in ns; NaN elsewhere).
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

/// CPU time (user and system) of the waited-for children of this process, in s (Linux: cutime and
/// cstime of /proc/self/stat, in clock ticks of 1/100 s; NaN elsewhere).
fn children_cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the command name (which ends with the last ')'): cutime and cstime are the
    // 14th and 15th of them.
    let rest: Vec<&str> = stat.rsplit_once(')').map_or(vec![], |(_, r)| r.split_whitespace().collect());
    let tick = |k: usize| rest.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
    (tick(13) + tick(14)) / 100.0
}

/// A rate by the wall clock and by CPU time.
#[derive(Debug, Clone, Copy)]
struct Rate {
    wall: f64,
    cpu: f64,
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() { f64::NAN } else { s[s.len() / 2] }
}

impl Measured {
    fn collisions_per_second(&self) -> f64 {
        median(&self.collision_rates)
    }
    fn events_per_second(&self) -> f64 {
        median(&self.event_rates)
    }
    fn collisions_per_cpu_second(&self) -> f64 {
        median(&self.cpu_collision_rates)
    }
}

/// An engine for `case`, warmed up.
fn prepare(case: &Case) -> Result<Engine> {
    let (_, validated) = RunConfig::parse(&case.config).context("benchmark config")?;
    let mut engine = build_engine(&validated)?;
    if let Some((f, gamma)) = case.drive {
        let omega = 2.0 * std::f64::consts::PI * f;
        engine.set_drive(Drive { amplitude_m: gamma * 9.81 / (omega * omega), frequency_hz: f, origin_s: 0.0 })?;
    }
    engine.run_until(case.warmup_s)?;
    Ok(engine)
}

/// One timed repetition of `events` events: (collisions/s, events/s, collisions per CPU second).
fn time_once(engine: &mut Engine, events: u64) -> Result<(f64, f64, f64)> {
    let c0 = engine.counts();
    let cpu0 = thread_cpu_s();
    let started = Instant::now();
    let mut t = engine.time();
    // Advance in short slices until the event budget is used.
    while engine.counts().total() - c0.total() < events {
        t += 1e-3;
        engine.run_until(t)?;
    }
    let elapsed = started.elapsed().as_secs_f64();
    let cpu = thread_cpu_s() - cpu0;
    let c = engine.counts();
    let collisions = (c.collisions() - c0.collisions()) as f64;
    Ok((collisions / elapsed, (c.total() - c0.total()) as f64 / elapsed, collisions / cpu))
}

/// Time `case`, calling `between` after every repetition (the reference runs there).
fn measure(case: &Case, events: u64, repeats: usize, mut between: impl FnMut() -> Result<()>) -> Result<Measured> {
    let mut engine = prepare(case)?;
    let before = engine.counts();
    let mut m = Measured {
        particles: engine.len(),
        collision_rates: vec![],
        event_rates: vec![],
        cpu_collision_rates: vec![],
        mix: [0.0; 5],
    };
    for _ in 0..repeats.max(1) {
        let (c, e, cpu) = time_once(&mut engine, events)?;
        m.collision_rates.push(c);
        m.event_rates.push(e);
        m.cpu_collision_rates.push(cpu);
        between()?;
    }
    let c = engine.counts();
    let total = (c.total() - before.total()) as f64;
    m.mix = [
        (c.pair - before.pair) as f64 / total,
        (c.cell - before.cell) as f64 / total,
        (c.wall - before.wall) as f64 / total,
        (c.plate - before.plate) as f64 / total,
        (c.stale - before.stale) as f64 / total,
    ];
    Ok(m)
}

/// Run the reference script once (building into `work`): its collisions per second as it prints
/// them (wall clock), and its collisions per CPU second (the script's process tree).
fn run_reference(script: &Path, work: &Path) -> Result<Rate> {
    let cpu0 = children_cpu_s();
    let out = Command::new("bash")
        .arg(script)
        .arg(work)
        .output()
        .with_context(|| format!("running the reference {}", script.display()))?;
    if !out.status.success() {
        bail!("the reference {} failed: {}", script.display(), String::from_utf8_lossy(&out.stderr).trim());
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("reference_collisions_per_second"))
        .with_context(|| format!("the reference printed no reference_collisions_per_second line: {text}"))?;
    let cpu = children_cpu_s() - cpu0;
    let words: Vec<&str> = line.split_whitespace().collect();
    let field = |name: &str| {
        words
            .iter()
            .position(|w| *w == name)
            .and_then(|k| words.get(k + 1))
            .and_then(|v| v.parse::<f64>().ok())
            .with_context(|| format!("cannot read {name} in the reference's line {line:?}"))
    };
    Ok(Rate { wall: field("reference_collisions_per_second")?, cpu: field("collisions")? / cpu })
}

/// The number of spheres the reference script runs (case (a)).
const REFERENCE_N: u32 = 10976;

/// The reference script's run of case (a), 200 time units of N = [`REFERENCE_N`] spheres, made
/// a run of `n` spheres for as many collisions (200 · 10976 / n time units), written to
/// `work/run.sh` with the script's own directory for its sources; `None` when the script does not
/// set N, the run's length and its directory the way the reference script does.
fn scaled_reference(script: &Path, n: u32, work: &Path) -> Result<Option<PathBuf>> {
    if n == REFERENCE_N {
        return Ok(Some(script.to_path_buf()));
    }
    let text = std::fs::read_to_string(script)?;
    let dir = script.parent().context("the reference script has no directory")?;
    let (set_n, set_time, here) = ("int N = 10976;", "double maxtime = 200;", r#"here=$(cd "$(dirname "$0")" && pwd)"#);
    if !(text.contains(set_n) && text.contains(set_time) && text.contains(here)) {
        return Ok(None);
    }
    let time = 200.0 * f64::from(REFERENCE_N) / f64::from(n);
    let scaled = text
        .replace(set_n, &format!("int N = {n};"))
        .replace(set_time, &format!("double maxtime = {time};"))
        .replace(here, &format!("here='{}'", dir.display()));
    std::fs::create_dir_all(work)?;
    let path = work.join("run.sh");
    std::fs::write(&path, scaled)?;
    Ok(Some(path))
}

/// The reference script to run, if any: the one given (which must exist), else the default
/// location next to the repository, if it exists.
fn reference_script(opts: &Options<'_>) -> Result<Option<PathBuf>> {
    if opts.no_reference {
        return Ok(None);
    }
    if let Some(p) = &opts.reference {
        if !p.is_file() {
            bail!("reference script {} not found", p.display());
        }
        return Ok(Some(p.canonicalize()?));
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let p = root.join(DEFAULT_REFERENCE);
    Ok(if p.is_file() { Some(p.canonicalize()?) } else { None })
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn json_list(v: &[f64]) -> String {
    v.iter().map(|r| format!("{r:.0}")).collect::<Vec<_>>().join(", ")
}

fn mega(x: f64) -> String {
    format!("{:.3} M", x / 1e6)
}

/// Run the benchmarks.
pub fn run(opts: &Options<'_>) -> Result<()> {
    let all = cases();
    let wanted = |name: &str| opts.only.is_none_or(|o| o.split(',').any(|w| name.contains(w)));
    let cases: Vec<&Case> = all.iter().filter(|c| wanted(&c.name)).collect();
    let reference = if cases.iter().any(|c| c.reference_n.is_some()) { reference_script(opts)? } else { None };
    let bench_dir = std::env::current_dir()?.join("target/bench");
    let load_before = load_average();
    println!("load average before: {load_before}; {} events per repetition, {} repetitions", opts.events, opts.repeats);
    // per case with a reference: the script for its size and the directory it builds in
    let mut references: BTreeMap<&str, (PathBuf, PathBuf)> = BTreeMap::new();
    if let Some(r) = &reference {
        println!("reference: {} (Smallenburg's EDMD), alternating with the cases of hard spheres", r.display());
        for case in cases.iter().filter(|c| c.reference_n.is_some()) {
            let n = case.reference_n.unwrap_or(REFERENCE_N);
            let work =
                if n == REFERENCE_N { bench_dir.join("reference") } else { bench_dir.join(format!("reference_N{n}")) };
            match scaled_reference(r, n, &work)? {
                Some(script) => {
                    if !work.join("md").exists() {
                        // The script builds the reference on its first run: that run is not timed.
                        println!("building the reference at N = {n} (one untimed run)…");
                        run_reference(&script, &work)?;
                    }
                    references.insert(case.name.as_str(), (script, work));
                }
                None => {
                    println!("{}: the reference script cannot be set to N = {n}; no reference beside it", case.name)
                }
            }
        }
    }

    let mut entries = Vec::new();
    let mut table = vec![
        "| case | N | collisions/s | per CPU second | ns per collision (CPU) | events/s (information) | reference collisions/s (per CPU second) | ratio (by CPU time) |".to_string(),
        "|---|---|---|---|---|---|---|---|".to_string(),
    ];
    for case in &cases {
        let mut reference_rates: Vec<Rate> = Vec::new();
        let m = match references.get(case.name.as_str()) {
            Some((script, work)) => measure(case, opts.events, opts.repeats, || {
                reference_rates.push(run_reference(script, work)?);
                Ok(())
            })?,
            None => measure(case, opts.events, opts.repeats, || Ok(()))?,
        };
        let (cps, eps, cpu) = (m.collisions_per_second(), m.events_per_second(), m.collisions_per_cpu_second());
        let ns = 1e9 / cpu;
        println!(
            "{:<32} {:>9.0} collisions/s, {:>9.0} per CPU second ({:.0} ns per collision); {:.0} events/s (information); median of {}, N = {}",
            case.name,
            cps,
            cpu,
            ns,
            eps,
            m.collision_rates.len(),
            m.particles
        );
        println!(
            "{:<32} {}; mix: pair {:.1}%, cell {:.1}%, wall {:.1}%, plate {:.1}%; stale re-predictions {:.1}% of events",
            "",
            case.what,
            100.0 * m.mix[0],
            100.0 * m.mix[1],
            100.0 * m.mix[2],
            100.0 * m.mix[3],
            100.0 * m.mix[4]
        );
        let mut extra = String::new();
        let (mut ref_cell, mut ratio_cell) = ("—".to_string(), "—".to_string());
        if !reference_rates.is_empty() {
            let wall: Vec<f64> = reference_rates.iter().map(|r| r.wall).collect();
            let per_cpu: Vec<f64> = reference_rates.iter().map(|r| r.cpu).collect();
            let (r, rc) = (median(&wall), median(&per_cpu));
            let (ratio, ratio_cpu) = (cps / r, cpu / rc);
            println!(
                "{:<32} reference (Smallenburg's EDMD, same state, alternating runs, median of {}): {:.0} collisions/s, {:.0} per CPU second",
                "",
                reference_rates.len(),
                r,
                rc
            );
            println!(
                "{:<32} measured ratio granseg / reference: {ratio:.2} (wall clock), {ratio_cpu:.2} (CPU time)",
                ""
            );
            extra.push_str(&format!(
                ", \"reference_collisions_per_second\": {r:.0}, \"ratio_to_reference\": {ratio:.3}, \"reference_collisions_per_cpu_second\": {rc:.0}, \"ratio_to_reference_cpu\": {ratio_cpu:.3}, \"reference_runs\": [{}], \"reference_cpu_runs\": [{}]",
                json_list(&wall),
                json_list(&per_cpu)
            ));
            ref_cell = format!("{} ({})", mega(r), mega(rc));
            ratio_cell = format!("{ratio:.2} ({ratio_cpu:.2})");
        }
        for (label, rate, what) in case.stated {
            println!("{:<32} stated, not measured here: {label} {:.0} k {what}", "", rate / 1e3);
        }
        if !case.stated.is_empty() {
            let s: Vec<String> = case
                .stated
                .iter()
                .map(|(l, r, w)| format!("{{\"label\": \"{l}\", \"collisions_per_second\": {r}, \"counts\": \"{w}\"}}"))
                .collect();
            extra.push_str(&format!(", \"stated_not_measured\": [{}]", s.join(", ")));
        }
        table.push(format!(
            "| {} | {} | {} | {} | {:.0} | {} | {} | {} |",
            case.what,
            m.particles,
            mega(cps),
            mega(cpu),
            ns,
            mega(eps),
            ref_cell,
            ratio_cell
        ));
        entries.push(format!(
            "    {{\"name\": \"{}\", \"particles\": {}, \"collisions_per_second\": {:.0}, \"collisions_per_cpu_second\": {:.0}, \"ns_per_collision\": {:.1}, \"events_per_second\": {:.0}, \"collision_runs\": [{}], \"cpu_collision_runs\": [{}], \"event_runs\": [{}]{extra}}}",
            case.name,
            m.particles,
            cps,
            cpu,
            ns,
            eps,
            json_list(&m.collision_rates),
            json_list(&m.cpu_collision_rates),
            json_list(&m.event_rates)
        ));
    }
    let load_after = load_average();
    if !cases.is_empty() {
        println!("load average after: {load_after}");
        let json = format!(
            "{{\n  \"unit\": \"collisions (pair, wall, plate, lid) per second of wall clock and per CPU second of the engine's thread (ns_per_collision: CPU time); events (collisions and cell crossings) per second as information\",\n  \"events_per_repetition\": {},\n  \"repetitions\": {},\n  \"load_average_before\": \"{load_before}\",\n  \"load_average_after\": \"{load_after}\",\n  \"cases\": [\n{}\n  ]\n}}\n",
            opts.events,
            opts.repeats,
            entries.join(",\n")
        );
        let dir = Path::new("target/bench");
        std::fs::create_dir_all(dir)?;
        std::fs::write(dir.join("engine.json"), json)?;
        let md = format!(
            "`cargo xtask bench --events {} --repeats {}` (one core, medians; load average {load_before} before, {load_after} after):\n\n{}\n",
            opts.events,
            opts.repeats,
            table.join("\n")
        );
        std::fs::write(dir.join("speed.md"), &md)?;
        println!("\n{md}");
        println!("wrote target/bench/engine.json and target/bench/speed.md");
    }
    if opts.only.is_none_or(|o| o.split(',').any(|w| "render_1e4_spheres".contains(w))) {
        render_bench(opts.repeats)?;
    }
    Ok(())
}

/// Time one top view of 10⁴ spheres scattered in a 60 mm × 60 mm × 20 mm box at 40 px per d_L
/// (1008 × 1008 px, noisy), the renderer's speed requirement ("well under a second on one
/// core"); prints the median of `repeats`.
fn render_bench(repeats: usize) -> Result<()> {
    use granseg_imaging::{Camera, Container, RenderOptions, render};
    let (d_large, d_small) = (2.38e-3, 1.19e-3);
    let spheres = granseg_imaging::packing::scattered(10_000, [0.06, 0.06, 0.02], [d_large, d_small], 9, 12345);
    let camera = Camera::top(Container { lx: 0.06, ly: 0.06 }, 40.0 / d_large)?;
    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let started = Instant::now();
        render(&spheres, &camera, &RenderOptions::noisy(1))?;
        times.push(started.elapsed().as_secs_f64());
    }
    let median = median(&times);
    println!(
        "{:<32} {:>10.3} s per view (median of {}), {}×{} px; target: well under 1 s",
        "render_1e4_spheres",
        median,
        times.len(),
        camera.width,
        camera.height
    );
    Ok(())
}
