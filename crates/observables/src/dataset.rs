//! `Dataset`: a named array with its units, the one form in which observers, figures and the
//! run's results hand values on.
//!
//! The HDF5 crate writes these; nothing here knows about files. The values are an
//! [`ndarray::ArrayD`], so the shape is part of the array and checked where it is made.

use ndarray::{ArrayD, IxDyn};

/// The values of a dataset: floats, or bytes (images).
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// Floating point; NaN marks a missing value.
    F64(ArrayD<f64>),
    /// Bytes (images).
    U8(ArrayD<u8>),
}

/// One result array with its units, a short description and, where NaN may occur, what it
/// means.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Path-like name, e.g. `profiles/temperature_horizontal_large` (groups by `/`).
    pub name: String,
    /// Units of the values, e.g. `m_L g d_L`, `d_L`, `m/s`, `1` for pure numbers.
    pub units: String,
    /// One line saying what the values are.
    pub description: String,
    /// The values, of any shape.
    pub values: Values,
    /// What a NaN means here, written as the attribute `missing`; `None` if nothing is said (a
    /// figure's arrays say it wherever NaN can occur).
    pub missing: Option<String>,
}

/// `values` in the row-major `shape`; a mismatch is a programming error.
fn shaped<T>(name: &str, shape: Vec<usize>, values: Vec<T>) -> ArrayD<T> {
    let len = values.len();
    ArrayD::from_shape_vec(IxDyn(&shape), values)
        .unwrap_or_else(|_| panic!("dataset {name}: {len} values do not fill the shape {shape:?}"))
}

impl Dataset {
    /// A float array of the given row-major shape.
    ///
    /// # Panics
    /// If the number of values is not the product of the shape.
    pub fn shaped(name: &str, units: &str, description: &str, shape: Vec<usize>, values: Vec<f64>) -> Self {
        Dataset {
            name: name.to_owned(),
            units: units.to_owned(),
            description: description.to_owned(),
            values: Values::F64(shaped(name, shape, values)),
            missing: None,
        }
    }

    /// A one-dimensional float array.
    pub fn vector(name: &str, units: &str, description: &str, values: Vec<f64>) -> Self {
        let n = values.len();
        Dataset::shaped(name, units, description, vec![n], values)
    }

    /// A scalar (shape `[]`, one value).
    pub fn scalar(name: &str, units: &str, description: &str, value: f64) -> Self {
        Dataset::shaped(name, units, description, Vec::new(), vec![value])
    }

    /// A byte array of the given row-major shape (e.g. an RGB image, `[height, width, 3]`).
    ///
    /// # Panics
    /// If the number of values is not the product of the shape.
    pub fn bytes(name: &str, units: &str, description: &str, shape: Vec<usize>, values: Vec<u8>) -> Self {
        Dataset {
            name: name.to_owned(),
            units: units.to_owned(),
            description: description.to_owned(),
            values: Values::U8(shaped(name, shape, values)),
            missing: None,
        }
    }

    /// Say what NaN means in this array.
    pub fn missing(mut self, meaning: &str) -> Self {
        self.missing = Some(meaning.to_owned());
        self
    }

    /// The shape (row-major; `[]` for a scalar).
    pub fn shape(&self) -> &[usize] {
        match &self.values {
            Values::F64(a) => a.shape(),
            Values::U8(a) => a.shape(),
        }
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        match &self.values {
            Values::F64(a) => a.len(),
            Values::U8(a) => a.len(),
        }
    }

    /// True if the array holds no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The float values in row-major order; `None` for bytes.
    pub fn f64s(&self) -> Option<&[f64]> {
        match &self.values {
            // Made from a Vec in row-major order, so always contiguous.
            Values::F64(a) => a.as_slice(),
            Values::U8(_) => None,
        }
    }

    /// The byte values in row-major order; `None` for floats.
    pub fn u8s(&self) -> Option<&[u8]> {
        match &self.values {
            Values::U8(a) => a.as_slice(),
            Values::F64(_) => None,
        }
    }
}

/// Anything that can report its results as datasets.
pub trait Datasets {
    /// The results so far, as arrays with units. Names are prefixed by `prefix` and `/`.
    fn datasets(&self, prefix: &str) -> Vec<Dataset>;
}

/// Join a prefix and a name with `/` (no leading slash when the prefix is empty).
pub(crate) fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() { name.to_owned() } else { format!("{prefix}/{name}") }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shape_is_part_of_the_array() {
        let d = Dataset::shaped("a", "m", "two rows", vec![2, 3], (0..6).map(f64::from).collect());
        assert_eq!(d.shape(), [2, 3]);
        assert_eq!(d.len(), 6);
        assert_eq!(d.f64s().unwrap()[4], 4.0);
        assert!(d.u8s().is_none());
        let Values::F64(a) = &d.values else { panic!() };
        // Row-major: row 1, column 1 is the fifth value.
        assert_eq!(a[[1, 1]], 4.0);
        let s = Dataset::scalar("s", "1", "one", 7.0);
        assert_eq!((s.shape(), s.f64s().unwrap()), (&[][..], &[7.0][..]));
        let b = Dataset::bytes("img", "1", "2 × 2 RGB", vec![2, 2, 3], vec![0; 12]).missing("never");
        assert_eq!((b.shape(), b.missing.as_deref()), (&[2, 2, 3][..], Some("never")));
    }

    #[test]
    #[should_panic(expected = "dataset bad: 5 values do not fill the shape [2, 3]")]
    fn a_shape_that_the_values_do_not_fill_is_refused() {
        Dataset::shaped("bad", "1", "", vec![2, 3], vec![0.0; 5]);
    }
}
