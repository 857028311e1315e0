//! `Dataset`: a named, unit-carrying array, the plain form in which observers hand results on.
//!
//! The HDF5 crate writes these; nothing here knows about files.

/// One result array, row-major, with its units and a short description.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Path-like name, e.g. `profiles/temperature_horizontal_large`.
    pub name: String,
    /// Units of the values, e.g. `m_L g d_L`, `d_L`, `m/s`, `1` for pure numbers.
    pub units: String,
    /// One line saying what the values are.
    pub description: String,
    /// Shape (row-major); the product equals `values.len()`.
    pub shape: Vec<usize>,
    /// The values; missing entries are NaN.
    pub values: Vec<f64>,
}

impl Dataset {
    /// A one-dimensional dataset.
    pub fn vector(name: &str, units: &str, description: &str, values: Vec<f64>) -> Self {
        Dataset {
            name: name.to_owned(),
            units: units.to_owned(),
            description: description.to_owned(),
            shape: vec![values.len()],
            values,
        }
    }

    /// A scalar (shape `[]`, one value).
    pub fn scalar(name: &str, units: &str, description: &str, value: f64) -> Self {
        Dataset {
            name: name.to_owned(),
            units: units.to_owned(),
            description: description.to_owned(),
            shape: Vec::new(),
            values: vec![value],
        }
    }
}

/// Anything that can report its results as datasets.
pub trait Datasets {
    /// The results so far, as plain arrays with units. Names are prefixed by `prefix` and `/`.
    fn datasets(&self, prefix: &str) -> Vec<Dataset>;
}

/// Join a prefix and a name with `/` (no leading slash when the prefix is empty).
pub(crate) fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() { name.to_owned() } else { format!("{prefix}/{name}") }
}
