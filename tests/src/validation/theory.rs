//! Expected values of the checks, each from its reference: Carnahan–Starling and the more
//! accurate Kolafa–Labík–Malijevský equation of state, Enskog, Haff with
//! the first Sonine correction, Huthmann–Zippelius, hydrostatics with the Carnahan–Starling
//! equation of state, and the microcanonical kurtosis.

use std::f64::consts::PI;

/// Carnahan–Starling contact value of the pair correlation of hard spheres, χ = (1 − φ/2)/(1 − φ)³
/// (Carnahan & Starling, J. Chem. Phys. 51, 635 (1969)).
pub fn cs_contact(phi: f64) -> f64 {
    (1.0 - 0.5 * phi) / (1.0 - phi).powi(3)
}

/// Carnahan–Starling compressibility factor Z = PV/(NkT) = (1 + φ + φ² − φ³)/(1 − φ)³; equal to
/// 1 + 4φχ (the contact theorem).
pub fn cs_compressibility(phi: f64) -> f64 {
    (1.0 + phi + phi * phi - phi.powi(3)) / (1.0 - phi).powi(3)
}

/// Compressibility factor of the hard-sphere fluid of Kolafa, Labík & Malijevský (Phys. Chem.
/// Chem. Phys. 6, 2335 (2004)): Z = (1 + φ + φ² − (2/3)φ³(1 + φ))/(1 − φ)³. It follows the
/// simulation data to ~1e-4 over the stable fluid, where Carnahan–Starling is low by 0.26 % at
/// φ = 0.3 and 0.3 % at 0.4 (see the test against the virial series).
pub fn kolafa_compressibility(phi: f64) -> f64 {
    (1.0 + phi + phi * phi - 2.0 / 3.0 * phi.powi(3) * (1.0 + phi)) / (1.0 - phi).powi(3)
}

/// Contact value of the pair correlation from [`kolafa_compressibility`] by the contact theorem,
/// χ = (Z − 1)/(4φ).
pub fn kolafa_contact(phi: f64) -> f64 {
    (kolafa_compressibility(phi) - 1.0) / (4.0 * phi)
}

/// Enskog collision frequency per particle of elastic hard spheres, ω = 4√π n σ² χ √(kT/m)
/// (Chapman & Cowling, ch. 16; e.g. Brilliantov & Pöschel, *Kinetic Theory of Granular Gases*,
/// 2004, Eq. 6.16), in units of √(kT/m)/σ: ω σ/√(kT/m) = 24 φ χ/√π, with n σ³ = 6φ/π.
pub fn enskog_collision_frequency_reduced(phi: f64, chi: f64) -> f64 {
    24.0 * phi * chi / PI.sqrt()
}

/// Second Sonine coefficient a₂ of the homogeneous cooling state of smooth inelastic spheres in
/// 3D: a₂ = 16(1 − e)(1 − 2e²)/(81 − 17e + 30e²(1 − e)) (van Noije & Ernst, Granular Matter 1,
/// 57 (1998), Eq. 19 with d = 3).
pub fn sonine_a2_hcs(e: f64) -> f64 {
    16.0 * (1.0 - e) * (1.0 - 2.0 * e * e) / (81.0 - 17.0 * e + 30.0 * e * e * (1.0 - e))
}

/// Haff's law (Haff, J. Fluid Mech. 134, 401 (1983)) for smooth inelastic spheres:
/// dT/dt = −ζ T with ζ = (4/3)√π (1 − e²) n σ² χ √(T/m) (1 + 3a₂/16) (Enskog, with the Sonine
/// correction of van Noije & Ernst 1998), so T(t) = T₀/(1 + t/t₀)², t₀ = 2/ζ(T₀), and T^{−1/2}
/// grows linearly with slope 1/(t₀ √T₀). Returns that slope in units of 1/(σ √m):
/// (4/√π) φ (1 − e²) χ (1 + 3a₂/16).
pub fn haff_slope_reduced(phi: f64, chi: f64, e: f64) -> f64 {
    4.0 / PI.sqrt() * phi * (1.0 - e * e) * chi * (1.0 + 3.0 * sonine_a2_hcs(e) / 16.0)
}

/// Steady ratio T_rot/T_tr of rough spheres in homogeneous cooling with constant normal and
/// tangential restitution e and β (β = −1 smooth, +1 perfectly rough) and q = I/(mR²).
///
/// Huthmann & Zippelius, PRE 56, R6275 (1997); Luding, Huthmann, McNamara & Zippelius, PRE 58,
/// 3416 (1998), Eqs. 9–12: with η = q(1 + β)/(2(1 + q)),
/// A = (1 − e²)/4 + η(1 − η), B = η²/q, C = (η/q)(1 − η/q), the temperatures follow
/// dT_tr/dt = G(−A T_tr + B T_rot)√T_tr and dT_rot/dt = G(B T_tr − C T_rot)√T_tr in 3D
/// (derived again here for the Walton rule of docs/physics.md, which gives the same G for both), so
/// R = T_rot/T_tr is steady where B R² + (C − A) R − B = 0.
pub fn huthmann_zippelius_ratio(e: f64, beta: f64, q: f64) -> f64 {
    let eta = q * (1.0 + beta) / (2.0 * (1.0 + q));
    let a = 0.25 * (1.0 - e * e) + eta * (1.0 - eta);
    let b = eta * eta / q;
    let c = eta / q * (1.0 - eta / q);
    ((a - c) + ((a - c).powi(2) + 4.0 * b * b).sqrt()) / (2.0 * b)
}

/// Kurtosis ⟨v_x⁴⟩/⟨v_x²⟩² of one velocity component in the microcanonical ensemble of N particles
/// with zero total momentum: 3D/(D + 2), D = 3(N − 1) (the marginal of a uniform distribution on
/// the energy sphere; 3 for N → ∞, the Maxwell distribution).
pub fn microcanonical_kurtosis(n: usize) -> f64 {
    let d = 3.0 * (n as f64 - 1.0);
    3.0 * d / (d + 2.0)
}

/// Mean height above contact ⟨z − R⟩ of the centres of `n` hard spheres of diameter `sigma` in
/// equilibrium at temperature kT above a hard floor (centres at z ≥ R) and below a lid (centres
/// at z ≤ `lid_room` + R), in a column of cross-section `area`, under gravity: hydrostatic
/// balance dP/dz = −n m g with the local Carnahan–Starling pressure P = n kT Z(φ) (local-density
/// approximation, valid where the density varies slowly on the scale σ). `lambda` = kT/(mg).
/// For φ → 0 it is the barometric λ (less the lid's tail). Integrated by RK4 on 4000 steps.
pub fn barometric_mean_height(n: f64, sigma: f64, area: f64, lambda: f64, lid_room: f64) -> f64 {
    let v1 = PI / 6.0 * sigma.powi(3);
    // d(φZ)/dφ of Carnahan–Starling: (1 + 4φ + 4φ² − 4φ³ + φ⁴)/(1 − φ)⁴.
    let dpdphi = |p: f64| (1.0 + 4.0 * p + 4.0 * p * p - 4.0 * p.powi(3) + p.powi(4)) / (1.0 - p).powi(4);
    let rhs = |p: f64| -p / (lambda * dpdphi(p));
    let steps = 4000;
    let h = lid_room / steps as f64;
    // Number of centres and first moment for a given contact packing fraction φ₀.
    let profile = |phi0: f64| -> (f64, f64) {
        let (mut p, mut count, mut moment) = (phi0, 0.0, 0.0);
        for s in 0..steps {
            let z = s as f64 * h;
            let k1 = rhs(p);
            let k2 = rhs(p + 0.5 * h * k1);
            let k3 = rhs(p + 0.5 * h * k2);
            let k4 = rhs(p + h * k3);
            let p_next = p + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            // Trapezoid on the density of centres n = φ/v1.
            count += 0.5 * h * (p + p_next) / v1 * area;
            moment += 0.5 * h * (p * z + p_next * (z + h)) / v1 * area;
            p = p_next;
        }
        (count, moment)
    };
    let (mut lo, mut hi) = (0.0, 0.5);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if profile(mid).0 < n {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (count, moment) = profile(0.5 * (lo + hi));
    moment / count
}

/// Finite-N factor of the mean height of an isolated gas: ⟨z⟩/λ in the microcanonical ensemble
/// over ⟨z⟩/λ in the canonical one, for `n` ideal point particles between a floor and a lid
/// `lid_room` above it, with `kinetic_dof` kinetic degrees of freedom, λ = 2⟨K⟩/(f m g) measured
/// in the same ensemble (as a simulation measures kT) and set to `lambda` by the total energy.
/// Canonically ⟨z⟩/λ = 1 − x/(eˣ − 1), x = lid_room/λ. Microcanonically without a lid it is
/// exactly 1 as well (the heights' sum U/mg and K share E as a Beta(N, f/2) split), so the factor
/// measures how the lid and a finite N interact: +0.18 % for N = 100, x = 3.6.
///
/// Computed by Gibbs sampling, seeded so the result is reproducible: given the other heights, a
/// height's density is ∝ (E′ − m g z)^(f/2 − 1) on [0, min(lid, E′/mg)], drawn by inverting its
/// distribution function; 256 chains, 50 sweeps to equilibrate and 200 to measure, the energy
/// adjusted three times to bring λ to `lambda` (statistical error about 2·10⁻⁴).
pub fn microcanonical_height_factor(n: usize, kinetic_dof: usize, lambda: f64, lid_room: f64) -> f64 {
    use rand::{RngExt, SeedableRng};
    let a = kinetic_dof as f64 / 2.0 - 1.0;
    let x = lid_room / lambda;
    let canonical = 1.0 - x / x.exp_m1();
    // Heights in units of λ: the lid at x, energy E/(m g λ).
    let run = |energy: f64, sweeps: usize| -> (f64, f64) {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(20_061_307);
        let chains = 256;
        let (mut z_sum, mut k_sum, mut count) = (0.0, 0.0, 0.0);
        for _ in 0..chains {
            let mut z = vec![0.0; n];
            let mut total = 0.0;
            for s in 0..sweeps + 50 {
                for zi in z.iter_mut() {
                    total -= *zi;
                    let room = energy - total;
                    let top = x.min(room);
                    let u: f64 = rng.random();
                    let q = (1.0 - top / room).max(0.0).powf(a + 1.0);
                    *zi = room * (1.0 - (1.0 - u * (1.0 - q)).powf(1.0 / (a + 1.0)));
                    total += *zi;
                }
                if s >= 50 {
                    z_sum += total;
                    k_sum += energy - total;
                    count += 1.0;
                }
            }
        }
        let lambda_measured = 2.0 * (k_sum / count) / kinetic_dof as f64;
        ((z_sum / count) / n as f64 / lambda_measured, lambda_measured)
    };
    // Without the lid E = (N + f/2) λ; the lid lowers ⟨z⟩, so start there and rescale.
    let mut energy = (n as f64 * canonical + kinetic_dof as f64 / 2.0) * 1.0;
    for _ in 0..3 {
        let (_, l) = run(energy, 60);
        energy /= l;
    }
    run(energy, 200).0 / canonical
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_microcanonical_height_factor_is_one_without_a_lid_and_small_with_one() {
        // Without a lid (x = 50) the ratio is exactly 1 in both ensembles.
        let free = microcanonical_height_factor(100, 298, 1.0, 50.0);
        assert!((free - 1.0).abs() < 1e-3, "{free}");
        // The check's case, against an independent Gibbs sampler (4000 chains): 1.0018.
        let lid = microcanonical_height_factor(100, 298, 1.0, 3.6);
        assert!((lid - 1.0018).abs() < 6e-4, "{lid}");
    }

    #[test]
    fn carnahan_starling_obeys_the_contact_theorem() {
        for phi in [0.1, 0.3, 0.45] {
            assert!((cs_compressibility(phi) - (1.0 + 4.0 * phi * cs_contact(phi))).abs() < 1e-12);
        }
    }

    #[test]
    fn kolafa_equation_of_state_follows_the_virial_series() {
        // Reduced virial coefficients B_n/v^(n−1), n = 2 … 10 (B2–B4 exact; B5–B10 from Clisby &
        // McCoy, J. Stat. Phys. 122, 15 (2006)); beyond B10 the Carnahan–Starling tail
        // (coefficients n² + n − 2). At φ ≤ 0.3 this sum is accurate to ~1e-4.
        let b = [4.0, 10.0, 18.3648, 28.2245, 39.8151, 53.3444, 68.538, 85.813, 105.78];
        for phi in [0.1f64, 0.2, 0.3] {
            let virial: f64 = 1.0 + b.iter().enumerate().map(|(k, b)| b * phi.powi(k as i32 + 1)).sum::<f64>();
            let cs_head: f64 = 1.0 + (2..=10).map(|n| f64::from(n * n + n - 2) * phi.powi(n - 1)).sum::<f64>();
            let series = virial + cs_compressibility(phi) - cs_head;
            assert!(
                (kolafa_compressibility(phi) - series).abs() < 3e-4 * series,
                "φ {phi}: {} vs {series}",
                kolafa_compressibility(phi)
            );
            assert!((kolafa_compressibility(phi) - (1.0 + 4.0 * phi * kolafa_contact(phi))).abs() < 1e-12);
        }
        // At φ = 0.3 CS is low by 0.26 %: a difference the full validation resolves (σ ≈ 0.05 %).
        let low = 1.0 - cs_compressibility(0.3) / kolafa_compressibility(0.3);
        assert!((low - 0.0026).abs() < 2e-4, "{low}");
    }

    #[test]
    fn rough_ratio_limits() {
        // e = 1, β = 1: energy conserved, equipartition T_rot = T_tr.
        assert!((huthmann_zippelius_ratio(1.0, 1.0, 0.4) - 1.0).abs() < 1e-12);
        // A nearly smooth sphere keeps its spin while translation cools: R grows large.
        assert!(huthmann_zippelius_ratio(0.9, -0.99, 0.4) > 10.0);
        // Steady state: both temperatures decay at the same relative rate.
        let (e, beta, q) = (0.8, 0.3, 0.4);
        let r = huthmann_zippelius_ratio(e, beta, q);
        let eta = q * (1.0 + beta) / (2.0 * (1.0 + q));
        let (a, b, c) = (0.25 * (1.0 - e * e) + eta * (1.0 - eta), eta * eta / q, eta / q * (1.0 - eta / q));
        assert!(((-a + b * r) - (b / r - c)).abs() < 1e-12);
    }

    #[test]
    fn dilute_barometric_height_is_the_scale_height() {
        // 10 spheres of 1 mm in 1 m² with λ = 10 mm: φ ~ 5e-8, no lid effect at 50 λ.
        let h = barometric_mean_height(10.0, 1e-3, 1.0, 0.01, 0.5);
        // Trapezoid error ~ (step/λ)²/12 ≈ 1e-5.
        assert!((h / 0.01 - 1.0).abs() < 1e-4, "{h}");
    }

    #[test]
    fn sonine_coefficient_of_van_noije_ernst() {
        // e = 1: a₂ = 0; e = 0.9: 16·0.1·(−0.62)/(81 − 15.3 + 2.43) = −0.014561.
        assert_eq!(sonine_a2_hcs(1.0), 0.0);
        assert!((sonine_a2_hcs(0.9) + 0.992 / 68.13).abs() < 1e-6);
    }
}
