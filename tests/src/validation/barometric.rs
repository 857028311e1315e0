//! The barometric profile: a dilute elastic gas of smooth spheres above a resting elastic floor
//! in a laterally periodic tube, whose mean height above contact is compared with hydrostatic
//! equilibrium (barometric λ = kT/(mg), with the Carnahan–Starling excluded-volume correction).
//!
//! Everything is elastic and smooth (e = 1, μ = 0 for particles, plate and lid) and the
//! restitution is velocity independent; the plate is "shaken" at Γ = 0, i.e. rests. The resting-
//! contact rule of the plate (a sphere never leaves slower than 1 mm/s) acts only on spheres
//! arriving slower than that, a vanishing fraction at the speeds used here (≈ 1 m/s).

use granseg_physics::Engine;

use super::stats::mean_and_error;
use super::theory::{barometric_mean_height, microcanonical_height_factor};
use super::{Check, Criterion, Error, Quality, engine_error, engine_from_toml};

const D_MM: f64 = 2.38;
const WIDTH_MM: f64 = 30.0;
const HEIGHT_MM: f64 = 360.0;

fn config(n: usize, speed: f64, seed: u64) -> String {
    format!(
        r#"seed = {seed}
[sample]
d_small_mm = {D_MM}
n_large = {n}
n_small = 0
initial_speed_m_s = {speed}
[container]
lateral = "periodic"
width_mm = {WIDTH_MM}
height_mm = {HEIGHT_MM}
[collisions]
e_normal = 1.0
mu = 0.0
beta_particle = -1.0
e_normal_wall = 1.0
mu_wall = 0.0
beta_wall = -1.0
velocity_dependent = false
[[stage]]
name = "rest"
frequency_hz = 1.0
gamma = 0.0
duration_s = 1.0
"#
    )
}

/// (Σ m v²/(3N − 2), Σ (z − R)/N): kT (x and y momentum are conserved and zero) and the mean
/// height above contact, in J and m.
fn sample(engine: &mut Engine) -> (f64, f64) {
    let view = engine.view();
    let n = view.len() as f64;
    let mut kinetic = 0.0;
    let mut height = 0.0;
    for i in 0..view.len() {
        kinetic += view.masses_kg[i] * view.velocities_m_s[i].length_squared();
        height += view.positions_m[i].z - view.radii_m[i];
    }
    (kinetic / (3.0 * n - 2.0), height / n)
}

/// Run the barometric check.
pub fn run(quality: Quality, events: &mut u64) -> Result<Vec<Check>, Error> {
    // λ ≈ 40 d: kT/m = gλ (the random placement needs a fill layer thicker than d, hence N = 100
    // in 30 mm × 30 mm, and λ large enough for a dilute gas); the gas starts near the floor, so (5/2)kT ≈ (3/2) m v₀².
    let (n, equilibrate_s, measure_s, blocks, seeds) = match quality {
        Quality::Quick => (100usize, 20.0, 100.0, 10usize, 1u64),
        Quality::Full => (100, 20.0, 300.0, 15, 2),
    };
    let check = "barometric";
    let g = 9.81;
    let lambda_target = 40.0 * D_MM * 1e-3;
    let speed = (5.0 / 3.0 * g * lambda_target).sqrt();
    let (mut block_kt, mut block_h) = (Vec::new(), Vec::new());
    let (mut sigma, mut mass) = (0.0, 0.0);
    for seed in 0..seeds {
        let (validated, mut engine) = engine_from_toml(check, &config(n, speed, 1 + seed))?;
        sigma = validated.sample.d_large_m;
        mass = validated.sample.mass(sigma);
        engine.run_until(equilibrate_s).map_err(engine_error(check))?;
        let per_block = measure_s / blocks as f64;
        let interval = 0.05;
        for _ in 0..blocks {
            let (mut kt, mut h, mut k) = (0.0, 0.0, 0.0);
            let start = engine.time();
            let mut t = start;
            while t < start + per_block - 1e-9 {
                t += interval;
                engine.run_until(t).map_err(engine_error(check))?;
                let (a, b) = sample(&mut engine);
                kt += a;
                h += b;
                k += 1.0;
            }
            block_kt.push(kt / k);
            block_h.push(h / k);
        }
        *events += engine.counts().total();
    }
    let kt = block_kt.iter().sum::<f64>() / block_kt.len() as f64;
    let lambda = kt / (mass * g);
    let ratio: Vec<f64> = block_h.iter().zip(&block_kt).map(|(h, t)| h / (t / (mass * g))).collect();
    let area = (WIDTH_MM * 1e-3).powi(2);
    let lid_room = HEIGHT_MM * 1e-3 - sigma;
    // The gas is isolated (elastic, floor at rest): its ensemble is microcanonical, with the
    // kinetic degrees of freedom that kT is measured over.
    let finite_n = microcanonical_height_factor(n, 3 * n - 2, lambda, lid_room);
    let expected = barometric_mean_height(n as f64, sigma, area, lambda, lid_room) / lambda * finite_n;
    let ideal = barometric_mean_height(n as f64, 1e-9 * sigma, area, lambda, lid_room) / lambda * finite_n;
    Ok(vec![Check {
        group: "barometric",
        quantity: format!("mean height above contact ⟨z − R⟩/λ, λ = kT/(mg) = {:.1} d", lambda / sigma),
        expected,
        source: format!(
            "hydrostatics with Carnahan–Starling × the microcanonical finite-N factor {finite_n:.4} (ideal gas: {ideal:.4})"
        ),
        measured: mean_and_error(&ratio),
        error_from: format!("{} blocks of {:.0} s, N = {n}, {seeds} seed(s)", ratio.len(), measure_s / blocks as f64),
        criterion: Criterion::Within { sigmas: 3.0, extra: 0.0 },
        note: "elastic smooth spheres, floor at rest, periodic 30 mm × 30 mm".into(),
    }])
}
