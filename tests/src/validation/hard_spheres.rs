//! Elastic smooth hard spheres in a fully periodic box: collision frequency against Enskog with
//! the Carnahan–Starling contact value, the equation of state from the collisional virial
//! against Carnahan–Starling, and the Maxwell distribution (kurtosis of a velocity component).
//!
//! # The virial
//! `Engine::collision_virial` is the running sum W = Σ_coll r_ij · J_ij over pair collisions;
//! over an interval t, (virial theorem) PV = (2/3)K + ΔW/(3t), Z = PV/(N kT), kT = 2K/(3(N − 1)).

use granseg_physics::Engine;

use super::stats::mean_and_error;
use super::theory::{
    cs_compressibility, enskog_collision_frequency_reduced, kolafa_compressibility, kolafa_contact,
    microcanonical_kurtosis,
};
use super::{Check, Criterion, Error, Quality, engine_error, engine_from_toml};

const D_MM: f64 = 2.38;

struct Params {
    n: usize,
    phis: &'static [f64],
    /// Mean collisions per particle before measuring (melting the FCC start).
    equilibrate: f64,
    /// Mean collisions per particle measured.
    measure: f64,
    blocks: usize,
    /// Samples per mean free time.
    samples_per_collision: f64,
}

fn params(q: Quality) -> Params {
    match q {
        Quality::Quick => Params {
            n: 2048,
            phis: &[0.1, 0.2, 0.3, 0.4],
            equilibrate: 50.0,
            measure: 400.0,
            blocks: 10,
            samples_per_collision: 100.0,
        },
        Quality::Full => Params {
            n: 6912,
            phis: &[0.05, 0.1, 0.2, 0.3, 0.4, 0.45],
            equilibrate: 100.0,
            measure: 1000.0,
            blocks: 20,
            samples_per_collision: 100.0,
        },
    }
}

/// Config of `n` elastic smooth spheres of 2.38 mm at packing fraction `phi` in a periodic cube.
pub fn box_config(n: usize, phi: f64, seed: u64) -> String {
    let side = (n as f64 * std::f64::consts::PI * D_MM.powi(3) / (6.0 * phi)).cbrt();
    format!(
        r#"seed = {seed}
[sample]
d_small_mm = {D_MM}
n_large = {n}
n_small = 0
initial_speed_m_s = 1.0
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

/// kT = 2K/(3(N − 1)) of the translational motion (total momentum zero), in J.
pub fn temperature(engine: &Engine) -> f64 {
    2.0 * engine.kinetic_energy().0 / (3.0 * (engine.len() as f64 - 1.0))
}

struct Block {
    collision_frequency: f64,
    compressibility: f64,
    kurtosis: f64,
}

/// Measure one block of `steps` samples `dt` apart.
fn measure_block(
    engine: &mut Engine,
    check: &str,
    sigma: f64,
    mass: f64,
    steps: usize,
    dt: f64,
    kurtosis_every: usize,
) -> Result<Block, Error> {
    let n = engine.len();
    let (t0, pairs0, w0) = (engine.time(), engine.counts().pair, engine.collision_virial());
    let kinetic = engine.kinetic_energy().0;
    let (mut s2, mut s4) = (0.0, 0.0);
    for step in 1..=steps {
        engine.run_until(t0 + step as f64 * dt).map_err(engine_error(check))?;
        if step % kurtosis_every == 0 {
            for v in engine.view().velocities_m_s {
                for c in v.to_array() {
                    s2 += c * c;
                    s4 += c.powi(4);
                }
            }
        }
    }
    let t = engine.time() - t0;
    let pairs = engine.counts().pair - pairs0;
    let kt = 2.0 * kinetic / (3.0 * (n as f64 - 1.0));
    let pv = 2.0 / 3.0 * kinetic + (engine.collision_virial() - w0) / (3.0 * t);
    let samples = (3 * n * (steps / kurtosis_every)) as f64;
    Ok(Block {
        collision_frequency: 2.0 * pairs as f64 / (n as f64 * t) * sigma / (kt / mass).sqrt(),
        compressibility: pv / (n as f64 * kt),
        kurtosis: (s4 / samples) / (s2 / samples).powi(2),
    })
}

/// Run the hard-sphere checks.
pub fn run(quality: Quality, events: &mut u64) -> Result<Vec<Check>, Error> {
    let p = params(quality);
    let mut checks = Vec::new();
    let mut kurtosis_blocks = Vec::new();
    for (k, &phi) in p.phis.iter().enumerate() {
        let check = format!("hard_spheres φ={phi}");
        let (validated, mut engine) = engine_from_toml(&check, &box_config(p.n, phi, 1 + k as u64))?;
        let sigma = validated.sample.d_large_m;
        let mass = validated.sample.mass(sigma);
        let chi = kolafa_contact(phi);
        let omega_reduced = enskog_collision_frequency_reduced(phi, chi);
        let kt = temperature(&engine);
        let omega = omega_reduced * (kt / mass).sqrt() / sigma;
        engine.run_until(p.equilibrate / omega).map_err(engine_error(&check))?;
        let dt = 1.0 / (omega * p.samples_per_collision);
        let steps = (p.measure / p.blocks as f64 * p.samples_per_collision).round() as usize;
        let mut blocks = Vec::with_capacity(p.blocks);
        for _ in 0..p.blocks {
            blocks.push(measure_block(&mut engine, &check, sigma, mass, steps, dt, p.samples_per_collision as usize)?);
        }
        *events += engine.counts().total();
        let col = |f: &dyn Fn(&Block) -> f64| blocks.iter().map(f).collect::<Vec<f64>>();
        kurtosis_blocks.extend(col(&|b| b.kurtosis));
        let error_from =
            format!("{} blocks of {:.0} collisions/particle, N = {}", p.blocks, p.measure / p.blocks as f64, p.n);
        checks.push(Check {
            group: "hard_spheres",
            quantity: format!("collision frequency ωσ/√(kT/m), φ = {phi}"),
            expected: omega_reduced,
            source: format!("Enskog 4√π nσ²χ√(kT/m), χ = {chi:.4} (Kolafa et al. 2004)"),
            measured: mean_and_error(&col(&|b| b.collision_frequency)),
            error_from: error_from.clone(),
            criterion: Criterion::Within { sigmas: 3.0, extra: 0.0 },
            note: String::new(),
        });
        checks.push(Check {
            group: "hard_spheres",
            quantity: format!("equation of state PV/(NkT), φ = {phi}"),
            expected: kolafa_compressibility(phi),
            source: format!("Kolafa, Labík & Malijevský (2004); Carnahan–Starling {:.4}", cs_compressibility(phi)),
            measured: mean_and_error(&col(&|b| b.compressibility)),
            error_from,
            criterion: Criterion::Within { sigmas: 3.0, extra: 0.0 },
            note: "virial from Engine::collision_virial".into(),
        });
    }
    let n = p.n;
    checks.push(Check {
        group: "hard_spheres",
        quantity: "kurtosis ⟨v_x⁴⟩/⟨v_x²⟩² (all φ)".into(),
        expected: microcanonical_kurtosis(n),
        source: format!("Maxwell: 3; microcanonical N = {n}: 3D/(D+2), D = 3(N−1)"),
        measured: mean_and_error(&kurtosis_blocks),
        error_from: format!("{} blocks over {} packing fractions", kurtosis_blocks.len(), p.phis.len()),
        criterion: Criterion::Within { sigmas: 3.0, extra: 0.0 },
        note: "one sample per mean free time".into(),
    });
    Ok(checks)
}
