//! Collisional energy exchange between two Maxwellian species of inelastic smooth spheres, and
//! Enskog pair-correlation contact values.
//!
//! # Energy exchange (Garzó & Dufty, PRE 60, 5706 (1999); Barrat & Trizac, Granular Matter 4,
//! 57 (2002))
//! Species i and j have Maxwellian velocity distributions at temperatures T_i, T_j (with
//! T = m⟨v²⟩/3) and no mean flow. In a collision with unit normal n and relative velocity
//! g = v_i − v_j, particle i receives Δv_i = −μ_ji (1 + α_ij)(g·n) n, μ_ji = m_j/(m_i + m_j).
//! For independent Gaussian velocities E[v_i | g] = a_i/(a_i + a_j) g with a = T/m, so the mean
//! kinetic-energy change of i per collision at given g·n is
//! m_i μ_ji (1+α)(g·n)² [½ μ_ji (1+α) − a_i/s²], s² = a_i + a_j.
//! Weighting with the collision rate n_j σ_ij² χ_ij |g·n| Θ(g·n), using ∫dn Θ (ĝ·n)³ = π/2 and
//! ⟨g³⟩ = 8 √(2/π) s³ for the Maxwellian relative velocity, and T_i = (2/3)⟨E_i⟩:
//!
//! dT_i/dt|_j = −(8/3) √(2π) n_j σ_ij² χ_ij m_i μ_ji (1+α_ij) s³ [a_i/s² − ½ μ_ji (1+α_ij)].
//!
//! For one species this is dT/dt = −ζ T with ζ = (4/3)√π (1−α²) n σ² √(T/m), the standard
//! homogeneous-cooling rate (checked in the tests).

/// Rate of change of T_i due to collisions with species j, per particle of i (units of
/// temperature per time, with n in 1/length³, σ in length, T/m in length²/time²).
///
/// `n_j`: number density of j; `sigma_ij` = (d_i + d_j)/2; `chi_ij`: contact value of the pair
/// correlation (1 for a dilute gas); `alpha_ij`: normal restitution; masses and temperatures of
/// both species.
#[allow(clippy::too_many_arguments)]
pub fn temperature_change_rate(
    n_j: f64,
    sigma_ij: f64,
    chi_ij: f64,
    alpha_ij: f64,
    m_i: f64,
    t_i: f64,
    m_j: f64,
    t_j: f64,
) -> f64 {
    let mu_ji = m_j / (m_i + m_j);
    let a_i = t_i / m_i;
    let s2 = a_i + t_j / m_j;
    let prefactor = 8.0 / 3.0 * (2.0 * std::f64::consts::PI).sqrt();
    -prefactor
        * n_j
        * sigma_ij
        * sigma_ij
        * chi_ij
        * m_i
        * mu_ji
        * (1.0 + alpha_ij)
        * s2
        * s2.sqrt()
        * (a_i / s2 - 0.5 * mu_ji * (1.0 + alpha_ij))
}

/// Enskog contact values χ_ij of a binary hard-sphere mixture at packing fraction φ, in the
/// Boublík–Mansoori–Carnahan–Starling–Leland form (Boublík, J. Chem. Phys. 53, 471 (1970)):
/// χ_ij = 1/(1−φ) + 3 ξ₂ q_ij/(1−φ)² + 2 ξ₂² q_ij²/(1−φ)³ with q_ij = d_i d_j/(d_i + d_j) and
/// ξ₂ = φ Σ x_k d_k² / Σ x_k d_k³. Returns [[χ_LL, χ_LS], [χ_SL, χ_SS]] for diameters
/// `[d_L, d_S]` and number fractions `[x_L, x_S]`. For one species it is the Carnahan–Starling
/// value (1 − φ/2)/(1 − φ)³.
pub fn contact_values(diameters: [f64; 2], fractions: [f64; 2], phi: f64) -> [[f64; 2]; 2] {
    let m2 = fractions[0] * diameters[0].powi(2) + fractions[1] * diameters[1].powi(2);
    let m3 = fractions[0] * diameters[0].powi(3) + fractions[1] * diameters[1].powi(3);
    let xi2 = phi * m2 / m3;
    let mut chi = [[1.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            let q = diameters[i] * diameters[j] / (diameters[i] + diameters[j]);
            chi[i][j] =
                1.0 / (1.0 - phi) + 3.0 * xi2 * q / (1.0 - phi).powi(2) + 2.0 * (xi2 * q).powi(2) / (1.0 - phi).powi(3);
        }
    }
    chi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_species_rate_is_the_homogeneous_cooling_rate() {
        // ζ = (4/3)√π (1−α²) n σ² √(T/m): standard HCS cooling rate, Maxwellian approximation.
        let (n, sigma, alpha, m, t) = (0.3, 1.2, 0.78, 2.0, 0.7);
        let rate = temperature_change_rate(n, sigma, 1.0, alpha, m, t, m, t);
        let zeta = 4.0 / 3.0 * std::f64::consts::PI.sqrt() * (1.0 - alpha * alpha) * n * sigma * sigma * (t / m).sqrt();
        assert!((rate + zeta * t).abs() < 1e-12 * zeta * t, "{rate} vs {}", -zeta * t);
    }

    #[test]
    fn elastic_collisions_conserve_energy_between_species() {
        // α = 1: what L loses to S, S gains from L (n_L dT_L + n_S dT_S = 0 for the cross terms).
        let (n_l, n_s) = (0.2, 1.6);
        let (m_l, m_s, t_l, t_s) = (8.0, 1.0, 3.0, 1.0);
        let to_l = n_l * temperature_change_rate(n_s, 0.75, 1.0, 1.0, m_l, t_l, m_s, t_s);
        let to_s = n_s * temperature_change_rate(n_l, 0.75, 1.0, 1.0, m_s, t_s, m_l, t_l);
        assert!(to_l < 0.0, "the hotter species loses energy");
        assert!((to_l + to_s).abs() < 1e-12 * to_l.abs());
    }

    #[test]
    fn contact_value_of_one_species_is_carnahan_starling() {
        for phi in [0.0, 0.1, 0.3, 0.5] {
            let chi = contact_values([1.0, 1.0], [0.4, 0.6], phi);
            let cs = (1.0 - phi / 2.0) / (1.0 - phi).powi(3);
            for row in chi {
                for c in row {
                    assert!((c - cs).abs() < 1e-12, "φ = {phi}: {c} vs {cs}");
                }
            }
        }
    }
}
