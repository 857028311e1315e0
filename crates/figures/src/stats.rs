//! Means and spreads over runs, ignoring missing (NaN) values.

/// Mean of the finite values (NaN if none).
pub fn mean(values: &[f64]) -> f64 {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() { f64::NAN } else { finite.iter().sum::<f64>() / finite.len() as f64 }
}

/// Sample standard deviation of the finite values (n − 1 in the denominator; NaN for fewer than
/// two values): the error bars of the figures, the spread over runs.
pub fn std(values: &[f64]) -> f64 {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.len() < 2 {
        return f64::NAN;
    }
    let m = finite.iter().sum::<f64>() / finite.len() as f64;
    (finite.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (finite.len() - 1) as f64).sqrt()
}

/// p = n_t/(n_t + n_b) of mean counts (the paper's definition, §V B); NaN if both are 0.
pub fn p_of(n_top: f64, n_bottom: f64) -> f64 {
    if n_top + n_bottom > 0.0 { n_top / (n_top + n_bottom) } else { f64::NAN }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_std_skip_missing_values() {
        assert_eq!(mean(&[1.0, f64::NAN, 3.0]), 2.0);
        assert!((std(&[1.0, 3.0]) - 2f64.sqrt()).abs() < 1e-15);
        assert!(std(&[1.0]).is_nan());
        assert!(p_of(0.0, 0.0).is_nan());
        assert_eq!(p_of(3.0, 1.0), 0.75);
    }
}
