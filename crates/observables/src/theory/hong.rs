//! The condensation / void-filling model of D. C. Hong, P. V. Quinn and S. Luding, "Reverse
//! Brazil nut problem: competition between percolation and condensation", Phys. Rev. Lett. 86,
//! 3423 (2001), as written in Schröter et al. (2006), Eqs. 2, 4, 5.

use crate::error::{Error, positive};

/// ε_cond = T^c_L/T^c_S = (d_L/d_S)³ (ρ_L/ρ_S)(h_L/h_S) (Schröter et al., Eq. 2), with h_L/h_S
/// the ratio of the heights of the species filled in separately (= V_L/V_S at constant width).
pub fn epsilon_cond(diameter_ratio: f64, density_ratio: f64, height_ratio: f64) -> Result<f64, Error> {
    positive("epsilon_cond", "diameter_ratio", diameter_ratio)?;
    positive("epsilon_cond", "density_ratio", density_ratio)?;
    positive("epsilon_cond", "height_ratio", height_ratio)?;
    Ok(diameter_ratio.powi(3) * density_ratio * height_ratio)
}

/// ε_vf = (d_L/d_S)³, the control parameter of void filling (Schröter et al., Eq. 4).
pub fn epsilon_vf(diameter_ratio: f64) -> Result<f64, Error> {
    positive("epsilon_vf", "diameter_ratio", diameter_ratio)?;
    Ok(diameter_ratio.powi(3))
}

/// The phase boundary ε_cond = ε_vf: h_L/h_S = ρ_S/ρ_L (Schröter et al., Eq. 5). Takes ρ_L/ρ_S.
pub fn hong_boundary_height_ratio(density_ratio: f64) -> Result<f64, Error> {
    positive("hong_boundary", "density_ratio", density_ratio)?;
    Ok(1.0 / density_ratio)
}

/// What the model of Hong et al. predicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegregationPrediction {
    /// Void filling wins (ε_vf > ε_cond): large particles on top.
    BrazilNut,
    /// Condensation wins (ε_cond > ε_vf): large particles at the bottom.
    ReverseBrazilNut,
    /// On the boundary (equal within a relative 1e-9): a mixed state.
    Boundary,
}

/// Compare ε_cond with ε_vf (RBNE when the left side of Eq. 5 is the larger).
pub fn hong_prediction(epsilon_cond: f64, epsilon_vf: f64) -> SegregationPrediction {
    if (epsilon_cond - epsilon_vf).abs() <= 1e-9 * epsilon_vf.abs().max(epsilon_cond.abs()) {
        SegregationPrediction::Boundary
    } else if epsilon_cond > epsilon_vf {
        SegregationPrediction::ReverseBrazilNut
    } else {
        SegregationPrediction::BrazilNut
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typical_sample_has_both_parameters_equal_to_eight() {
        // Schröter et al. §V E: "the control parameters for both condensation and void filling
        // have the same numerical value of 8" (d_L/d_S = 2, same brass, equal volumes).
        let cond = epsilon_cond(2.0, 1.0, 1.0).unwrap();
        let vf = epsilon_vf(2.0).unwrap();
        assert_eq!((cond, vf), (8.0, 8.0));
        assert_eq!(hong_prediction(cond, vf), SegregationPrediction::Boundary);
    }

    #[test]
    fn predictions_on_either_side_of_the_boundary() {
        let check = |d: f64, rho: f64, h: f64, expected| {
            let p = hong_prediction(epsilon_cond(d, rho, h).unwrap(), epsilon_vf(d).unwrap());
            assert_eq!(p, expected, "d = {d}, ρ = {rho}, h = {h}");
        };
        check(2.0, 1.0, 1.5, SegregationPrediction::ReverseBrazilNut);
        check(2.0, 1.0, 0.33, SegregationPrediction::BrazilNut);
        check(3.0, 0.5, 1.0, SegregationPrediction::BrazilNut);
        check(3.0, 0.5, 2.0, SegregationPrediction::Boundary);
        // Hong et al.'s own case h_L/h_S = d_L/d_S: boundary at d_L/d_S = ρ_S/ρ_L (Eq. 6).
        check(2.0, 0.5, 2.0, SegregationPrediction::Boundary);
        assert_eq!(hong_boundary_height_ratio(0.5).unwrap(), 2.0);
    }

    #[test]
    fn invalid_input_is_named() {
        let err = epsilon_cond(2.0, -1.0, 1.0).unwrap_err().to_string();
        assert!(err.contains("density_ratio") && err.contains("-1"), "{err}");
    }
}
