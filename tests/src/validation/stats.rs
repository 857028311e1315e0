//! Statistics of the checks: means with their standard errors (independent runs or block
//! averages) and least-squares lines.

/// A measured value with its 1σ statistical error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Mean.
    pub mean: f64,
    /// Standard error of the mean (1σ).
    pub sigma: f64,
}

/// Mean and standard error of the mean of independent values (σ = s/√n, s the sample standard
/// deviation); σ is NaN for fewer than two values.
pub fn mean_and_error(values: &[f64]) -> Estimate {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    Estimate { mean, sigma: (var / n).sqrt() }
}

/// Least-squares line y = a + b x; returns (a, b).
pub fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let b = sxy / sxx;
    (my - b * mx, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_error_of_a_hand_computed_set() {
        // 1, 2, 3, 4: mean 2.5, s² = 5/3, σ = √(5/12).
        let e = mean_and_error(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(e.mean, 2.5);
        assert!((e.sigma - (5.0f64 / 12.0).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn a_line_is_fitted_exactly() {
        let x = [0.0, 1.0, 2.0, 5.0];
        let y: Vec<f64> = x.iter().map(|x| 3.0 - 0.5 * x).collect();
        let (a, b) = linear_fit(&x, &y);
        assert!((a - 3.0).abs() < 1e-14 && (b + 0.5).abs() < 1e-14);
    }
}
