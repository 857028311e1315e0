//! T_L/T_S of a binary mixture of inelastic smooth spheres heated by white noise:
//! A. Barrat and E. Trizac, "Lack of energy equipartition in homogeneous heated binary granular
//! mixtures", Granular Matter 4, 57 (2002); the prediction quoted in Schröter et al. (2006),
//! §V D and Table II.
//!
//! # Balance
//! Every particle receives independent random kicks with the same acceleration variance ξ² per
//! unit time for both species (the "stochastic thermostat"), so d⟨v²⟩/dt = 3ξ² and the heating
//! of species i is dT_i/dt = m_i ξ²: the injected power is proportional to the mass. In the
//! steady state it balances the collisional loss of [`super::kinetic::temperature_change_rate`]
//! (Maxwellian partial distributions):
//!
//! m_i ξ² = −Σ_j dT_i/dt|_j, i ∈ {L, S}.
//!
//! Eliminating ξ² leaves one equation, homogeneous in the temperatures, for γ = T_L/T_S:
//! (1/m_L) Σ_j dT_L/dt|_j = (1/m_S) Σ_j dT_S/dt|_j, solved here by bisection in log γ on (l − s)/(|l| + |s|), l and s the two sides.
//! (Barrat & Trizac write it as a polynomial equation after squaring.) Dilute: χ_ij = 1; with a
//! packing fraction φ > 0, the Enskog contact values of [`super::kinetic::contact_values`].
//!
//! # Table II
//! For e = 0.78, m ∝ d³ and 128 large with n_S = 1040 (d_L/d_S / 2)³ small particles — the
//! paper's "128 large and approx. 1040 small spheres (corresponding to equal volumes)" of
//! Fig. 2, scaled to the other diameter ratios — this gives 1.507, 2.618, 9.112 for
//! d_L/d_S = 1.5, 2, 3: the paper's 1.51, 2.62, 9.11. With the exact equal-volume fractions
//! n_S/n_L = (d_L/d_S)³ it gives 1.506, 2.613, 9.077 (the last two 0.3 % below the table).
//! The ratio is that sensitive to composition because T_L/T_S grows with the fraction of small
//! particles (tests check the trend).

use crate::error::{Error, non_negative, positive};

use super::kinetic::{contact_values, temperature_change_rate};
use super::roots::bisect;

/// Mechanical properties and composition of a binary mixture (any consistent units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinaryMixture {
    /// Diameter of a large particle d_L.
    pub d_large: f64,
    /// Diameter of a small particle d_S.
    pub d_small: f64,
    /// Mass of a large particle m_L.
    pub m_large: f64,
    /// Mass of a small particle m_S.
    pub m_small: f64,
    /// Number fraction of large particles x_L = N_L/(N_L + N_S), in (0, 1).
    pub x_large: f64,
    /// Normal restitution of large–large collisions.
    pub e_ll: f64,
    /// Normal restitution of large–small collisions.
    pub e_ls: f64,
    /// Normal restitution of small–small collisions.
    pub e_ss: f64,
    /// Packing fraction φ for the Enskog contact values; 0 for the dilute limit.
    pub packing_fraction: f64,
}

impl BinaryMixture {
    /// Same material (m ∝ d³), d_L = 1, m_L = 1, one restitution `e_normal` for all pairs,
    /// `n_large` and `n_small` particles, dilute.
    pub fn same_material(diameter_ratio: f64, e_normal: f64, n_large: f64, n_small: f64) -> Self {
        BinaryMixture {
            d_large: 1.0,
            d_small: 1.0 / diameter_ratio,
            m_large: 1.0,
            m_small: diameter_ratio.powi(-3),
            x_large: n_large / (n_large + n_small),
            e_ll: e_normal,
            e_ls: e_normal,
            e_ss: e_normal,
            packing_fraction: 0.0,
        }
    }

    /// Check every field is in range.
    pub fn validate(&self) -> Result<(), Error> {
        const CTX: &str = "barrat_trizac";
        positive(CTX, "d_large", self.d_large)?;
        positive(CTX, "d_small", self.d_small)?;
        positive(CTX, "m_large", self.m_large)?;
        positive(CTX, "m_small", self.m_small)?;
        if !(self.x_large > 0.0 && self.x_large < 1.0) {
            return Err(Error::invalid(CTX, "x_large", self.x_large, "0 < x_large < 1"));
        }
        for (field, e) in [("e_ll", self.e_ll), ("e_ls", self.e_ls), ("e_ss", self.e_ss)] {
            if !(e > 0.0 && e <= 1.0) {
                return Err(Error::invalid(CTX, field, e, "0 < e <= 1"));
            }
        }
        if self.e_ll == 1.0 && self.e_ls == 1.0 && self.e_ss == 1.0 {
            return Err(Error::invalid(CTX, "e_ls", 1.0, "at least one e < 1 (no steady state)"));
        }
        non_negative(CTX, "packing_fraction", self.packing_fraction)?;
        if self.packing_fraction >= 0.6 {
            return Err(Error::invalid(CTX, "packing_fraction", self.packing_fraction, "0 <= φ < 0.6"));
        }
        Ok(())
    }

    /// Collisional loss rate per unit mass, −(1/m_i) Σ_j dT_i/dt|_j, at temperatures
    /// `[T_L, T_S]`; in the steady state both species' values equal ξ².
    pub fn loss_per_mass(&self, temperatures: [f64; 2]) -> [f64; 2] {
        let d = [self.d_large, self.d_small];
        let m = [self.m_large, self.m_small];
        let x = [self.x_large, 1.0 - self.x_large];
        let e = [[self.e_ll, self.e_ls], [self.e_ls, self.e_ss]];
        let chi = if self.packing_fraction > 0.0 { contact_values(d, x, self.packing_fraction) } else { [[1.0; 2]; 2] };
        [0, 1].map(|i| {
            let loss: f64 = (0..2)
                .map(|j| {
                    -temperature_change_rate(
                        x[j],
                        0.5 * (d[i] + d[j]),
                        chi[i][j],
                        e[i][j],
                        m[i],
                        temperatures[i],
                        m[j],
                        temperatures[j],
                    )
                })
                .sum();
            loss / m[i]
        })
    }
}

/// T_L/T_S of the white-noise heated mixture (Barrat & Trizac 2002; see the module docs).
pub fn barrat_trizac_temperature_ratio(mixture: &BinaryMixture) -> Result<f64, Error> {
    mixture.validate()?;
    let balance = |log_gamma: f64| {
        // l grows and s falls with γ (s turns negative when L heats S), so l − s is monotone.
        let [l, s] = mixture.loss_per_mass([log_gamma.exp(), 1.0]);
        (l - s) / (l.abs() + s.abs())
    };
    let log_gamma = bisect("barrat_trizac", balance, -20.0, 20.0)?;
    Ok(log_gamma.exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's sample: 128 large and 1040 (r/2)³ small (Fig. 2 caption, Table II).
    fn paper_sample(ratio: f64) -> BinaryMixture {
        BinaryMixture::same_material(ratio, 0.78, 128.0, 1040.0 * (ratio / 2.0).powi(3))
    }

    fn check(mixture: BinaryMixture, expected: f64, tolerance: f64) {
        let got = barrat_trizac_temperature_ratio(&mixture).unwrap();
        assert!((got - expected).abs() <= tolerance, "{mixture:?}: got {got}, expected {expected}");
    }

    #[test]
    fn reproduces_table_ii_of_schroeter_2006() {
        // Table II, row "Barrat and Trizac": 1.51, 2.62, 9.11 (rounded to the quoted digits).
        check(paper_sample(1.5), 1.51, 0.005);
        check(paper_sample(2.0), 2.62, 0.005);
        check(paper_sample(3.0), 9.11, 0.005);
    }

    #[test]
    fn exact_equal_volumes_are_within_half_a_percent_of_table_ii() {
        // n_S/n_L = r³ exactly: 1.5063, 2.6129, 9.0766 (independent evaluation of the same
        // balance in double precision).
        for (ratio, table, exact) in [(1.5, 1.51, 1.5063), (2.0, 2.62, 2.6129), (3.0, 9.11, 9.0766)] {
            let m = BinaryMixture::same_material(ratio, 0.78, 1.0, ratio.powi(3));
            check(m, exact, 1e-4);
            check(m, table, 0.005 * table);
        }
    }

    #[test]
    fn equal_species_share_one_temperature() {
        for e in [0.3, 0.78, 0.99] {
            for x in [0.1, 0.5, 0.9] {
                let mut m = BinaryMixture::same_material(1.0, e, x, 1.0 - x);
                check(m, 1.0, 1e-12);
                m.packing_fraction = 0.3;
                check(m, 1.0, 1e-12);
            }
        }
    }

    #[test]
    fn ratio_grows_with_the_fraction_of_small_particles_and_with_inelasticity() {
        let r = |n_small: f64, e: f64| {
            barrat_trizac_temperature_ratio(&BinaryMixture::same_material(2.0, e, 1.0, n_small)).unwrap()
        };
        assert!(r(4.0, 0.78) < r(8.0, 0.78) && r(8.0, 0.78) < r(16.0, 0.78));
        assert!(r(8.0, 0.95) < r(8.0, 0.78) && r(8.0, 0.78) < r(8.0, 0.5));
        // Nearly elastic: close to equipartition.
        assert!((r(8.0, 0.9999) - 1.0).abs() < 0.05);
    }

    #[test]
    fn solution_balances_both_species() {
        let m = paper_sample(2.0);
        let gamma = barrat_trizac_temperature_ratio(&m).unwrap();
        let [l, s] = m.loss_per_mass([gamma, 1.0]);
        assert!((l - s).abs() < 1e-12 * s);
    }

    #[test]
    fn enskog_contact_values_lower_the_ratio() {
        // Denser: the large–small contact value grows less than the small–small one here.
        let mut m = paper_sample(2.0);
        let dilute = barrat_trizac_temperature_ratio(&m).unwrap();
        m.packing_fraction = 0.2;
        let dense = barrat_trizac_temperature_ratio(&m).unwrap();
        assert!(dense < dilute && dense > 2.0, "{dense} vs {dilute}");
    }

    #[test]
    fn invalid_fields_are_named() {
        let mut m = paper_sample(2.0);
        m.e_ls = 1.5;
        let err = barrat_trizac_temperature_ratio(&m).unwrap_err().to_string();
        assert!(err.contains("e_ls") && err.contains("1.5"), "{err}");
        let mut m = paper_sample(2.0);
        m.x_large = 0.0;
        let err = barrat_trizac_temperature_ratio(&m).unwrap_err().to_string();
        assert!(err.contains("x_large"), "{err}");
    }
}
