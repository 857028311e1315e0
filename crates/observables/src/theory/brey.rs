//! A single intruder in a dilute granular gas: J. J. Brey, M. J. Ruiz-Montero and F. Moreno,
//! "Energy partition and segregation for an intruder in a vibrated granular system under
//! gravity", Phys. Rev. Lett. 95, 098001 (2005); quoted in Schröter et al. (2006), Eq. 3 and §V D.
//!
//! Brey et al. show that in the bulk of an open vibrated system the intruder's temperature is a
//! fixed multiple of the local gas temperature that depends only on the mechanical properties:
//! the intruder is in local equilibrium with the gas at the zeroth (Chapman–Enskog) order, whose
//! condition is that both cool at the same relative rate, ζ_0 = ζ (the tracer limit of Garzó &
//! Dufty, PRE 60, 5706 (1999)). With Maxwellian distributions and the energy exchange of
//! [`super::kinetic`], in terms of the ratio of mean-square velocities
//! φ = ⟨v_0²⟩/⟨v²⟩ = m T_0/(m_0 T) (Schröter et al., Eq. 3):
//!
//! (σ_0/σ)² μ (1+α_0) √(1+φ) [φ − c(1+φ)] / φ = (√2/4)(1 − α²),
//!
//! with σ_0 = (d_0 + d)/2, σ = d, μ = m/(m + m_0), c = μ(1+α_0)/2, α the gas–gas and α_0 the
//! intruder–gas restitution. Squaring gives the cubic A²(1+φ)[(1−c)φ − c]² = B²φ² of the paper
//! ("the cubic equation for the ratio of the mean square velocities"); the left side is
//! increasing for φ > c/(1−c), so the physical root is unique. T_0/T = φ m_0/m.
//!
//! For a brass intruder with d_0/d = 2 (m_0/m = 8) and α = α_0 = 0.78 this gives φ = 0.1615 and
//! T_L/T_S = 1.292; Schröter et al. quote 1.28. The remaining 1 % is not explained by Sonine
//! corrections to the gas cooling rate (they move it to 1.291); it corresponds to α ≈ 0.787.

use crate::error::{Error, positive};

use super::roots::bisect;

/// Brey et al.'s prediction for one intruder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BreyIntruder {
    /// Ratio of mean-square velocities φ = m T_0/(m_0 T) (Schröter et al., Eq. 3).
    pub phi: f64,
    /// Temperature ratio T_0/T = φ m_0/m (T_L/T_S for a large intruder among small particles).
    pub temperature_ratio: f64,
}

/// Solve the intruder balance for diameter ratio d_0/d, mass ratio m_0/m, gas–gas restitution
/// `e_gas` and intruder–gas restitution `e_intruder` (see the module docs).
pub fn brey_intruder(diameter_ratio: f64, mass_ratio: f64, e_gas: f64, e_intruder: f64) -> Result<BreyIntruder, Error> {
    const CTX: &str = "brey";
    positive(CTX, "diameter_ratio", diameter_ratio)?;
    positive(CTX, "mass_ratio", mass_ratio)?;
    if !(e_gas > 0.0 && e_gas < 1.0) {
        return Err(Error::invalid(CTX, "e_gas", e_gas, "0 < e < 1 (the gas must cool)"));
    }
    if !(e_intruder > 0.0 && e_intruder <= 1.0) {
        return Err(Error::invalid(CTX, "e_intruder", e_intruder, "0 < e <= 1"));
    }
    let sigma_ratio_sq = (0.5 * (1.0 + diameter_ratio)).powi(2);
    let mu = 1.0 / (1.0 + mass_ratio);
    let c = 0.5 * mu * (1.0 + e_intruder);
    let rhs = std::f64::consts::SQRT_2 / 4.0 * (1.0 - e_gas * e_gas);
    let lhs = |phi: f64| sigma_ratio_sq * mu * (1.0 + e_intruder) * (1.0 + phi).sqrt() * (phi - c * (1.0 + phi)) / phi;
    let lower = c / (1.0 - c);
    let mut upper = lower.max(1.0);
    while lhs(upper) < rhs {
        upper *= 2.0;
        if upper > 1e12 {
            return Err(Error::NoRoot { context: CTX, lower, upper });
        }
    }
    let phi = bisect(CTX, |p| lhs(p) - rhs, lower, upper)?;
    Ok(BreyIntruder { phi, temperature_ratio: phi * mass_ratio })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(diameter_ratio: f64, e: f64, expected_ratio: f64, tolerance: f64) {
        let got = brey_intruder(diameter_ratio, diameter_ratio.powi(3), e, e).unwrap();
        assert!(
            (got.temperature_ratio - expected_ratio).abs() <= tolerance,
            "d0/d = {diameter_ratio}, e = {e}: got {got:?}, expected T0/T = {expected_ratio}"
        );
    }

    #[test]
    fn ratio_two_is_near_the_papers_1_28() {
        // Schröter et al. 2006, §V D: "results in T_L/T_S = 1.28". Ours: 1.2918.
        check(2.0, 0.78, 1.2918, 1e-4);
        check(2.0, 0.78, 1.28, 0.015);
    }

    #[test]
    fn equal_particles_share_the_gas_temperature() {
        for e in [0.3, 0.78, 0.99] {
            check(1.0, e, 1.0, 1e-12);
        }
    }

    #[test]
    fn phi_solves_the_cubic_and_falls_with_diameter_ratio() {
        // Brey et al.: for equal densities φ < 1 and φ decreases with d_L/d_S (Schröter §II C).
        let mut last = 1.0 + 1e-12;
        for r in [1.0, 1.5, 2.0, 3.0, 4.0] {
            let b = brey_intruder(r, r.powi(3), 0.78, 0.78).unwrap();
            assert!(b.phi < last, "φ({r}) = {} not below {last}", b.phi);
            last = b.phi;
            let mu = 1.0 / (1.0 + r.powi(3));
            let c = 0.5 * mu * 1.78;
            let a = (0.5 * (1.0 + r)).powi(2) * mu * 1.78;
            let bb = std::f64::consts::SQRT_2 / 4.0 * (1.0 - 0.78f64.powi(2));
            let p = b.phi;
            let cubic = a * a * (1.0 + p) * ((1.0 - c) * p - c).powi(2) - bb * bb * p * p;
            assert!(cubic.abs() < 1e-12, "cubic residual {cubic} at r = {r}");
        }
    }

    #[test]
    fn invalid_restitution_is_named() {
        let err = brey_intruder(2.0, 8.0, 1.0, 0.78).unwrap_err().to_string();
        assert!(err.contains("e_gas") && err.contains('1'), "{err}");
    }
}
