//! A bracketing root finder (bisection) for the monotone balance equations of the theory module.

use crate::error::Error;

/// Root of `f` in [lower, upper] by bisection to full double precision; `f(lower)` and
/// `f(upper)` must differ in sign.
pub(crate) fn bisect(context: &'static str, f: impl Fn(f64) -> f64, lower: f64, upper: f64) -> Result<f64, Error> {
    let (mut a, mut b) = (lower, upper);
    let fa = f(a);
    let fb = f(b);
    if !(fa.is_finite() && fb.is_finite()) || fa.signum() == fb.signum() {
        return Err(Error::NoRoot { context, lower, upper });
    }
    let a_negative = fa < 0.0;
    for _ in 0..200 {
        let c = 0.5 * (a + b);
        if c == a || c == b {
            break;
        }
        let fc = f(c);
        if fc == 0.0 {
            return Ok(c);
        }
        if (fc < 0.0) == a_negative {
            a = c;
        } else {
            b = c;
        }
    }
    Ok(0.5 * (a + b))
}
