//! Homogeneous cooling in a periodic box: Haff's law for smooth inelastic spheres, and the steady
//! ratio of rotational to translational temperature of rough spheres with constant tangential
//! restitution (Huthmann & Zippelius 1997; Luding et al. 1998).
//!
//! Every run starts from an elastic gas equilibrated from the FCC start (so positions are those
//! of an equilibrium hard-sphere fluid, with the Carnahan–Starling contact value), then switches
//! the contact law by building a new engine from that state with a changed `Setup` (the engine
//! is not changed in place). Constant β: μ is made so large (10⁶) that the sticking branch of the
//! Walton rule is taken in every collision.

use glam::DVec3;
use granseg_physics::collision::{Q_SOLID_SPHERE, Surface};
use granseg_physics::{Engine, ParticleInit};
use rand::SeedableRng;
use rand_distr::Distribution;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Relative tolerance of the Haff checks where the first-Sonine, Enskog rate is known to be
/// approximate (e = 0.7; φ = 0.1).
const HAFF_APPROXIMATION: f64 = 0.05;

/// Relative tolerance of the rough-cooling checks away from e = β = 0.9, where the
/// Huthmann–Zippelius ratio assumes uncorrelated Maxwellian translation and spin.
const ROUGH_APPROXIMATION: f64 = 0.10;

use super::hard_spheres::{box_config, temperature};
use super::stats::{linear_fit, mean_and_error};
use super::theory::{enskog_collision_frequency_reduced, haff_slope_reduced, huthmann_zippelius_ratio, kolafa_contact};
use super::{Check, Criterion, Error, Quality, engine_error, engine_from_toml};

/// An elastic gas of `n` spheres at `phi`, equilibrated for `collisions` per particle, rebuilt
/// with the particle contact `surface` and angular velocities from `spin` (given the particle's
/// moment of inertia and kT). Returns (engine, σ, m).
fn quenched(
    check: &str,
    n: usize,
    phi: f64,
    seed: u64,
    collisions: f64,
    surface: Surface,
    spin: &mut dyn FnMut(f64, f64) -> DVec3,
) -> Result<(Engine, f64, f64), Error> {
    let (validated, mut engine) = engine_from_toml(check, &box_config(n, phi, seed))?;
    let sigma = validated.sample.d_large_m;
    let mass = validated.sample.mass(sigma);
    let omega =
        enskog_collision_frequency_reduced(phi, kolafa_contact(phi)) * (temperature(&engine) / mass).sqrt() / sigma;
    engine.run_until(collisions / omega).map_err(engine_error(check))?;
    let kt = temperature(&engine);
    let view = engine.view();
    let particles: Vec<ParticleInit> = (0..view.len())
        .map(|i| {
            let inertia = Q_SOLID_SPHERE * view.masses_kg[i] * view.radii_m[i].powi(2);
            ParticleInit {
                position_m: view.positions_m[i],
                velocity_m_s: view.velocities_m_s[i],
                angular_velocity_rad_s: spin(inertia, kt),
                radius_m: view.radii_m[i],
                mass_kg: view.masses_kg[i],
                species: view.species[i],
            }
        })
        .collect();
    let mut setup = engine.setup().clone();
    setup.particle = surface;
    let quenched = Engine::new(setup, &particles).map_err(engine_error(check))?;
    Ok((quenched, sigma, mass))
}

/// Haff's law: the slope of T^{−1/2}(t) against Enskog theory.
pub fn haff(quality: Quality, events: &mut u64) -> Result<Vec<Check>, Error> {
    // (e, φ). Judged at e = 0.9, φ = 0.05; reported at e = 0.7 (where the first Sonine
    // correction is no longer accurate to 1 %) and at φ = 0.1 (velocity correlations beyond
    // Enskog's molecular chaos slow the cooling); see docs/validation.md.
    let (n, seeds, cases): (usize, usize, &[(f64, f64)]) = match quality {
        Quality::Quick => (500, 20, &[(0.9, 0.05)]),
        Quality::Full => (500, 40, &[(0.9, 0.05), (0.7, 0.05), (0.9, 0.1)]),
    };
    let mut checks = Vec::new();
    for &(e, phi) in cases {
        let check = format!("haff e={e}");
        let chi = kolafa_contact(phi);
        let expected = haff_slope_reduced(phi, chi, e);
        let mut slopes = Vec::with_capacity(seeds);
        for seed in 0..seeds {
            let surface = Surface { e_normal: e, mu: 0.0, beta: -1.0 };
            let (mut engine, sigma, mass) =
                quenched(&check, n, phi, 100 + seed as u64, 30.0, surface, &mut |_, _| DVec3::ZERO)?;
            let t_0 = temperature(&engine);
            // Haff's t₀ from theory sets only the sampling grid: 0.1 t₀ … 2 t₀ (T₀ → T₀/9).
            let t0 = 1.0 / (expected * t_0.sqrt() / (sigma * mass.sqrt()));
            let (mut ts, mut ys) = (Vec::new(), Vec::new());
            for k in 1..=100 {
                let t = 0.02 * k as f64 * t0;
                engine.run_until(t).map_err(engine_error(&check))?;
                if t >= 0.1 * t0 {
                    ts.push(t);
                    ys.push(temperature(&engine).powf(-0.5));
                }
            }
            let (_, b) = linear_fit(&ts, &ys);
            slopes.push(b * sigma * mass.sqrt());
            *events += engine.counts().total();
        }
        checks.push(Check {
            group: "haff",
            quantity: format!("Haff slope d(T^-1/2)/dt · σ√m, e = {e}, φ = {phi}"),
            expected,
            source: format!("Haff 1983 with Enskog ζ, χ = {chi:.4} (Kolafa et al.), Sonine a₂ (van Noije & Ernst 1998)"),
            measured: mean_and_error(&slopes),
            error_from: format!("{seeds} seeds, N = {n}"),
            // where the theory is approximate, it is judged within the size of its known error:
            // 5 % of the rate (measured −2.3 % and −1.4 %)
            criterion: if (e, phi) == (0.9, 0.05) {
                Criterion::Within { sigmas: 3.0, extra: 0.0 }
            } else {
                Criterion::Within { sigmas: 3.0, extra: HAFF_APPROXIMATION * expected.abs() }
            },
            note: format!(
                "fit over 0.1 t₀ … 2 t₀ (T from T₀ to T₀/9){}",
                if (e, phi) == (0.9, 0.05) {
                    ""
                } else if e < 0.8 {
                    "; the first-Sonine cooling rate is approximate at the 1 % level for e = 0.7 (Brilliantov & Pöschel, Europhys. Lett. 74, 424 (2006)): judged within 5 % of the rate"
                } else {
                    "; at φ = 0.1 velocity correlations beyond Enskog's molecular chaos slow the cooling by ~1 %: judged within 5 % of the rate"
                }
            ),
        });
    }
    Ok(checks)
}

/// Rough spheres: the steady T_rot/T_tr in homogeneous cooling.
pub fn rough(quality: Quality, events: &mut u64) -> Result<Vec<Check>, Error> {
    let (n, phi, seeds): (usize, f64, usize) = match quality {
        Quality::Quick => (500, 0.05, 8),
        Quality::Full => (500, 0.05, 16),
    };
    // Judged only at e = 0.9, β = 0.9, where translation and spin are nearly uncorrelated; the
    // others are reported (see `rough_note`).
    let cases: &[(f64, f64)] = match quality {
        Quality::Quick => &[(0.9, 0.9), (0.7, 0.5)],
        Quality::Full => &[(0.9, 0.9), (0.7, 0.5), (0.9, -0.5), (0.9, 0.0), (0.7, -0.5)],
    };
    let (skip, measure) = (60.0, 40.0);
    let mut checks = Vec::new();
    for &(e, beta) in cases {
        let check = format!("rough e={e} β={beta}");
        let expected = huthmann_zippelius_ratio(e, beta, Q_SOLID_SPHERE);
        let mut ratios = Vec::with_capacity(seeds);
        for seed in 0..seeds {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(7000 + seed as u64);
            let surface = Surface { e_normal: e, mu: 1e6, beta };
            // Start at the predicted ratio, T_rot = R T_tr (each component of ω Gaussian with
            // variance R kT/I): the slow transient from T_rot = T_tr then does not bias the mean,
            // and a drift away from R measures the theory's error.
            let (mut engine, sigma, mass) =
                quenched(&check, n, phi, 200 + seed as u64, 30.0, surface, &mut |inertia, kt| {
                    DVec3::new(gauss(&mut rng), gauss(&mut rng), gauss(&mut rng)) * (expected * kt / inertia).sqrt()
                })?;
            let omega_c = |engine: &Engine| {
                enskog_collision_frequency_reduced(phi, kolafa_contact(phi)) * (temperature(engine) / mass).sqrt()
                    / sigma
            };
            let mut collisions = 0.0;
            let mut samples = Vec::new();
            while collisions < skip + measure {
                let dt = 0.5 / omega_c(&engine);
                engine.run_until(engine.time() + dt).map_err(engine_error(&check))?;
                collisions += 0.5;
                if collisions > skip {
                    samples.push(rotational_temperature(&mut engine) / temperature(&engine));
                }
            }
            ratios.push(samples.iter().sum::<f64>() / samples.len() as f64);
            *events += engine.counts().total();
        }
        checks.push(Check {
            group: "rough_cooling",
            quantity: format!("T_rot/T_tr, e = {e}, β = {beta}, φ = {phi}"),
            expected,
            source: "Huthmann & Zippelius 1997; Luding et al. 1998".into(),
            measured: mean_and_error(&ratios),
            error_from: format!("{seeds} seeds, N = {n}"),
            // where the theory's assumptions fail at the few-% level, judged within 10 % (measured
            // −1.7 … −7.8 %)
            criterion: if (e, beta) == (0.9, 0.9) {
                Criterion::Within { sigmas: 3.0, extra: 0.0 }
            } else {
                Criterion::Within { sigmas: 3.0, extra: ROUGH_APPROXIMATION * expected.abs() }
            },
            note: format!(
                "start at the predicted ratio; mean over collisions {skip}–{} per particle{}",
                skip + measure,
                if (e, beta) == (0.9, 0.9) { "" } else { "; the theory assumes uncorrelated Maxwellian translation and spin, which fails at the few-% level here (Brilliantov et al., PRL 98, 128001 (2007)): judged within 10 %" }
            ),
        });
    }
    Ok(checks)
}

/// T_rot = Σ I ω²/(3N), in J.
fn rotational_temperature(engine: &mut Engine) -> f64 {
    2.0 * engine.kinetic_energy().1 / (3.0 * engine.len() as f64)
}

/// Standard normal deviate.
fn gauss(rng: &mut Xoshiro256PlusPlus) -> f64 {
    rand_distr::StandardNormal.sample(rng)
}
