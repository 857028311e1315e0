//! Event-rate driver for profiling the engine (callgrind, perf) and for long paranoid checks.
//!
//! Runs as a test so it needs no harness settings: `cargo bench -p granseg-physics --bench events
//! --no-run`, then run the binary with `--ignored --nocapture drive` and these variables:
//! `GS_CASE` (`hs`, `mix`, `15`, `80`, `15m` and `80m` (one size), `bne`), `GS_N` (particles of `hs` and `mix`, default 10976, FCC needs
//! 4k³), `GS_WARM` (warm-up in simulated s), `GS_EVENTS` (events timed)
//! or `GS_SECONDS` (simulated seconds timed), `GS_PARANOID` (1 to check overlaps after every
//! event). It prints the rate, the event mix and a checksum of the final state.

use std::time::Instant;

use granseg_physics::{Drive, RunConfig, run::build_engine};

fn hard_spheres(n_small: u32) -> String {
    let n_total = var("GS_N", 10976.0) as u32;
    let n = f64::from(n_total);
    let d: f64 = 2.38;
    let n_large = n_total - n_small;
    let side = (n * std::f64::consts::PI * d.powi(3) / (6.0 * 0.30)).cbrt();
    format!(
        "seed = 1\n[sample]\nd_small_mm = {d_small}\nn_large = {n_large}\nn_small = {n_small}\n[container]\nlateral = \"periodic_box\"\n\
         width_mm = {side}\nheight_mm = {side}\n[collisions]\ne_normal = 1.0\nmu = 0.0\nbeta_particle = -1.0\n\
         velocity_dependent = false\n[[stage]]\nname = \"run\"\nduration_s = 1.0\n",
        d_small = if n_small > 0 { 1.19 } else { 2.38 }
    )
}

fn typical(f: f64, gamma: f64) -> String {
    format!(
        "seed = 1\n[sample]\nd_small_mm = 1.19\nlayers_large = 1.0\nlayers_small = 1.0\n[[stage]]\nname = \"shake\"\n\
         frequency_hz = {f}\ngamma = {gamma}\ncycles = 100\n"
    )
}

/// The typical sample's drive, walls and collision rules on one size: `GS_LAYERS` layers (default
/// 2, the typical bed's volume of material) of `GS_D` mm spheres (default 2.38), so one grid. Against `15` and `80` it separates what
/// the binary mixture costs from what the granular physics costs.
fn typical_one_size(f: f64, gamma: f64) -> String {
    let (d, layers) = (var("GS_D", 2.38), 0.5 * var("GS_LAYERS", 2.0));
    format!(
        "seed = 1\n[sample]\nd_large_mm = {d}\nd_small_mm = {d}\nlayers_large = {layers}\nlayers_small = {layers}\n\
         [[stage]]\nname = \"shake\"\nfrequency_hz = {f}\ngamma = {gamma}\ncycles = 100\n"
    )
}

/// The bed of the 10⁵-cycle sample (`data/samples/bne_80Hz_1e5_cycles.toml`): 1.2 + 0.8 layers,
/// d_L/d_S = 2, walls, shaken at 80 Hz, Γ 4.29 (A = 0.07 d_L) from placement, without the mix.
fn bne() -> String {
    "seed = 1\n[sample]\nd_large_mm = 2.38\nd_small_mm = 1.19\nlayers_large = 1.2\nlayers_small = 0.8\n\
     [container]\nlateral = \"walls\"\n[[stage]]\nname = \"shake\"\nfrequency_hz = 80.0\namplitude_dl = 0.07\n\
     cycles = 100\n"
        .into()
}

fn var(name: &str, default: f64) -> f64 {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

#[test]
#[ignore = "a profiling driver, run on purpose with --ignored"]
fn drive() {
    let case = std::env::var("GS_CASE").unwrap_or_else(|_| "15".into());
    let (config, drive, warm) = match case.as_str() {
        "hs" => (hard_spheres(0), None, 0.002),
        // Binary mixture (half the spheres 1.19 mm) in the periodic box: both grids, with wraps.
        "mix" => (hard_spheres(5488), None, 0.002),
        "80" => (typical(80.0, 20.0), Some((80.0, 20.0)), 1.0),
        "15m" => (typical_one_size(15.0, 4.5), Some((15.0, 4.5)), 2.0),
        "80m" => (typical_one_size(80.0, 20.0), Some((80.0, 20.0)), 1.0),
        "bne" => (bne(), Some((80.0, 0.07 * 2.38e-3 * (2.0 * std::f64::consts::PI * 80.0).powi(2) / 9.81)), 1.0),
        _ => (typical(15.0, 4.5), Some((15.0, 4.5)), 2.0),
    };
    let warm = var("GS_WARM", warm);
    let events = var("GS_EVENTS", 1e6) as u64;
    let seconds = var("GS_SECONDS", 0.0);
    let (_, mut validated) = RunConfig::parse(&config).expect("config");
    validated.setup.paranoid = var("GS_PARANOID", 0.0) != 0.0;
    let mut engine = build_engine(&validated).expect("engine");
    if let Some((f, gamma)) = drive {
        let omega = 2.0 * std::f64::consts::PI * f;
        engine
            .set_drive(Drive { amplitude_m: gamma * 9.81 / (omega * omega), frequency_hz: f, origin_s: 0.0 })
            .expect("drive");
    }
    let t0 = Instant::now();
    engine.run_until(warm).expect("warm-up");
    let c0 = engine.counts();
    println!("warm-up: {} events in {:.3} s", c0.total(), t0.elapsed().as_secs_f64());
    let started = Instant::now();
    let mut t = engine.time();
    if seconds > 0.0 {
        let end = t + seconds;
        while t < end {
            t += 1e-3;
            engine.run_until(t).expect("run");
        }
    } else {
        while engine.counts().total() - c0.total() < events {
            t += 1e-3;
            engine.run_until(t).expect("run");
        }
    }
    let elapsed = started.elapsed().as_secs_f64();
    let c = engine.counts();
    let n = c.total() - c0.total();
    let (et, er) = engine.kinetic_energy();
    let view = engine.view();
    let mut sum = 0.0;
    for p in view.positions_m {
        sum += p.x + 2.0 * p.y + 3.0 * p.z;
    }
    println!(
        "case {case} (N = {}): {n} events in {elapsed:.3} s = {:.0} events/s, {:.0} collisions/s; t = {t:.4}; pair {} cell {} wall {} plate {} lid {} stale {}",
        engine.len(),
        n as f64 / elapsed,
        (c.pair + c.wall + c.plate + c.lid - c0.pair - c0.wall - c0.plate - c0.lid) as f64 / elapsed,
        c.pair - c0.pair,
        c.cell - c0.cell,
        c.wall - c0.wall,
        c.plate - c0.plate,
        c.lid - c0.lid,
        c.stale - c0.stale
    );
    println!("checksum {sum:.17e} energy {et:.17e} {er:.17e}");
}
