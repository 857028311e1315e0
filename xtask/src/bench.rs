//! `cargo xtask bench`: events per second of the engine on the three reference cases, with the
//! ratio to the stated baselines; results also go to `target/bench/engine.json`.
//!
//! Events are collisions and cell crossings, the count event-driven codes quote. How many of
//! them are cell crossings depends on the cell size, so the bench also prints collisions per
//! second (pair, wall, plate and lid events of the timed stretch): the figure to compare two
//! engines, or two cell sizes, by.

use std::time::Instant;

use anyhow::{Context, Result};
use granseg_physics::{Drive, RunConfig, run::build_engine};

/// A benchmark case.
struct Case {
    name: &'static str,
    config: String,
    /// Drive during the measurement (None: periodic box).
    drive: Option<(f64, f64)>,
    /// Simulated time to reach a steady state before timing, in s.
    warmup_s: f64,
    /// Baseline figures quoted in the issue: (label, events/s).
    baselines: &'static [(&'static str, f64)],
}

fn hard_spheres() -> String {
    // N = 10976 elastic smooth spheres of 2.38 mm at packing fraction 0.30 in a periodic cube.
    let n = 10976.0;
    let d: f64 = 2.38;
    let side = (n * std::f64::consts::PI * d.powi(3) / (6.0 * 0.30)).cbrt();
    format!(
        r#"seed = 1
[sample]
d_small_mm = 2.38
n_large = 10976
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

fn typical(f: f64, gamma: f64) -> String {
    format!(
        r#"seed = 1
[sample]
d_small_mm = 1.19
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

/// Run the benchmarks; `events` is the number of events timed per case, `repeats` the number of
/// timed repetitions (the median is reported).
pub fn run(events: u64, repeats: usize, only: Option<&str>) -> Result<()> {
    let cases = [
        Case {
            name: "hard_spheres_N10976_phi0.30",
            config: hard_spheres(),
            drive: None,
            warmup_s: 0.002,
            baselines: &[("DynamO", 115e3), ("Smallenburg 2022", 550e3), ("target", 1.1e6)],
        },
        Case {
            name: "typical_15Hz_gamma4.5_walls",
            config: typical(15.0, 4.5),
            drive: Some((15.0, 4.5)),
            warmup_s: 2.0,
            baselines: &[("DynamO (simplified)", 90e3), ("target", 1.0e6)],
        },
        Case {
            name: "typical_80Hz_gamma20_walls",
            config: typical(80.0, 20.0),
            drive: Some((80.0, 20.0)),
            warmup_s: 1.0,
            baselines: &[("target", 1.0e6)],
        },
    ];
    let mut json = String::from("{\n  \"unit\": \"events per second\",\n  \"cases\": [\n");
    let cases: Vec<&Case> = cases.iter().filter(|c| only.is_none_or(|o| c.name.contains(o))).collect();
    for (k, case) in cases.iter().enumerate() {
        let (_, validated) = RunConfig::parse(&case.config).context("benchmark config")?;
        let mut engine = build_engine(&validated)?;
        if let Some((f, gamma)) = case.drive {
            let omega = 2.0 * std::f64::consts::PI * f;
            engine.set_drive(Drive { amplitude_m: gamma * 9.81 / (omega * omega), frequency_hz: f, origin_s: 0.0 })?;
        }
        engine.run_until(case.warmup_s)?;
        let mut rates = Vec::with_capacity(repeats);
        let before = engine.counts();
        for _ in 0..repeats {
            let e0 = engine.counts().total();
            let started = Instant::now();
            let mut t = engine.time();
            // Advance in short slices until the event budget is used.
            while engine.counts().total() - e0 < events {
                t += 1e-3;
                engine.run_until(t)?;
            }
            let elapsed = started.elapsed().as_secs_f64();
            rates.push((engine.counts().total() - e0) as f64 / elapsed);
        }
        rates.sort_by(f64::total_cmp);
        let median = rates[rates.len() / 2];
        let ratios: Vec<String> = case
            .baselines
            .iter()
            .map(|(label, base)| format!("{:.2}× {label} ({:.0}k)", median / base, base / 1e3))
            .collect();
        let c = engine.counts();
        // Collisions per event of the timed stretch, times the median event rate.
        let share = (c.collisions() - before.collisions()) as f64 / (c.total() - before.total()) as f64;
        let collision_rate = median * share;
        println!("{:<32} {:>10.0} events/s (median of {repeats})  {}", case.name, median, ratios.join(", "));
        println!("{:<32} {:>10.0} collisions/s ({:.1} % of the events)", "", collision_rate, 100.0 * share);
        println!(
            "{:<32} mix: pair {:.1}%, cell {:.1}%, wall {:.1}%, plate {:.1}%; stale re-predictions {:.1}% of events",
            "",
            100.0 * c.pair as f64 / c.total() as f64,
            100.0 * c.cell as f64 / c.total() as f64,
            100.0 * c.wall as f64 / c.total() as f64,
            100.0 * c.plate as f64 / c.total() as f64,
            100.0 * c.stale as f64 / c.total() as f64
        );
        json.push_str(&format!(
            "    {{\"name\": \"{}\", \"events_per_second\": {:.0}, \"collisions_per_second\": {:.0}, \"runs\": [{}], \"baselines\": {{{}}}}}{}\n",
            case.name,
            median,
            collision_rate,
            rates.iter().map(|r| format!("{r:.0}")).collect::<Vec<_>>().join(", "),
            case.baselines.iter().map(|(l, b)| format!("\"{l}\": {b}")).collect::<Vec<_>>().join(", "),
            if k + 1 < cases.len() { "," } else { "" }
        ));
    }
    json.push_str("  ]\n}\n");
    if only.is_none_or(|o| "render_1e4_spheres".contains(o)) {
        render_bench(repeats)?;
    }
    if !cases.is_empty() {
        let dir = std::path::Path::new("target/bench");
        std::fs::create_dir_all(dir)?;
        std::fs::write(dir.join("engine.json"), json)?;
        println!("wrote target/bench/engine.json");
    }
    Ok(())
}

/// Time one top view of 10⁴ spheres scattered in a 60 mm × 60 mm × 20 mm box at 40 px per d_L
/// (1008 × 1008 px, noisy), the renderer's speed requirement of issue 4 ("well under a second on
/// one core"); prints the median of `repeats`.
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
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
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
