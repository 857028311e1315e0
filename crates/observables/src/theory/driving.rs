//! Γ ↔ A for the sinusoidal drive z_p = A sin(2πft): Γ = (2πf)² A / g (Schröter et al. 2006, §IV A).

use crate::error::{Error, non_negative, positive};

/// Γ = (2πf)² A / g for amplitude A in metres, f in Hz, g in m/s².
pub fn gamma_from_amplitude(amplitude_m: f64, frequency_hz: f64, gravity_m_s2: f64) -> Result<f64, Error> {
    non_negative("gamma", "amplitude_m", amplitude_m)?;
    positive("gamma", "frequency_hz", frequency_hz)?;
    positive("gamma", "gravity_m_s2", gravity_m_s2)?;
    let omega = 2.0 * std::f64::consts::PI * frequency_hz;
    let gamma = omega * omega * amplitude_m / gravity_m_s2;
    if !gamma.is_finite() {
        return Err(Error::Conflict {
            context: "gamma",
            message: format!(
                "Γ of A = {amplitude_m:e} m at f = {frequency_hz:e} Hz is {gamma}: beyond a double's range"
            ),
        });
    }
    Ok(gamma)
}

/// A = Γ g / (2πf)², in metres.
pub fn amplitude_from_gamma_m(gamma: f64, frequency_hz: f64, gravity_m_s2: f64) -> Result<f64, Error> {
    non_negative("amplitude", "gamma", gamma)?;
    positive("amplitude", "frequency_hz", frequency_hz)?;
    positive("amplitude", "gravity_m_s2", gravity_m_s2)?;
    let omega = 2.0 * std::f64::consts::PI * frequency_hz;
    let amplitude = gamma * gravity_m_s2 / (omega * omega);
    if !amplitude.is_finite() {
        return Err(Error::Conflict {
            context: "amplitude",
            message: format!("A of Γ = {gamma:e} at f = {frequency_hz:e} Hz is {amplitude} m: beyond a double's range"),
        });
    }
    Ok(amplitude)
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.81;
    const D_LARGE_M: f64 = 2.38e-3;

    #[test]
    fn paper_driving_points() {
        // Fig. 2 caption: (80 Hz, A = 0.33 d_L) ↔ Γ ≈ 20 and (15 Hz, A = 3.25 d_L) ↔ Γ ≈ 7.
        let check = |f: f64, a_d: f64, gamma: f64| {
            let got = gamma_from_amplitude(a_d * D_LARGE_M, f, G).unwrap();
            assert!((got - gamma).abs() < 0.05 * gamma, "{f} Hz, A = {a_d} d_L: Γ = {got}");
        };
        check(80.0, 0.33, 20.0);
        check(15.0, 3.25, 7.0);
        check(15.0, 1.16, 2.5);
    }

    #[test]
    fn conversions_are_inverse() {
        for (gamma, f) in [(0.5, 15.0), (4.5, 15.0), (20.0, 80.0)] {
            let a = amplitude_from_gamma_m(gamma, f, G).unwrap();
            let back = gamma_from_amplitude(a, f, G).unwrap();
            assert!((back - gamma).abs() < 1e-12 * gamma);
        }
        let err = gamma_from_amplitude(1e-3, 0.0, G).unwrap_err().to_string();
        assert!(err.contains("frequency_hz") && err.contains('0'), "{err}");
        // results beyond a double's range are errors, not infinities
        let err = amplitude_from_gamma_m(1.0, 1e-300, G).unwrap_err().to_string();
        assert!(err.contains("f = 1e-300 Hz is inf m"), "{err}");
        assert!(gamma_from_amplitude(1e300, 1e300, G).is_err());
    }
}
