//! `FigureOutput`: the arrays (with units), attributes and plot of one figure — what the caller
//! writes to `ID.h5` and `ID.png`.

use crate::plot::Plot;

/// Values of an array.
#[derive(Debug, Clone, PartialEq)]
pub enum Data {
    /// Floating point; NaN marks a missing value where the array's `missing` says so.
    F64(Vec<f64>),
    /// Bytes (images).
    U8(Vec<u8>),
}

/// One dataset of a figure file.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    /// Path-like name, e.g. `f15/p_heights` (groups by `/`).
    pub name: String,
    /// Units (`1` for pure numbers).
    pub units: String,
    /// One sentence saying what the values are.
    pub description: String,
    /// Shape, row-major.
    pub shape: Vec<usize>,
    /// The values.
    pub data: Data,
    /// When NaN may occur: what it means (written as the attribute `missing`); `None` means
    /// every value is finite.
    pub missing: Option<String>,
}

impl Array {
    /// A 1-D float array.
    pub fn vector(name: &str, units: &str, description: &str, values: Vec<f64>) -> Array {
        Array {
            name: name.to_owned(),
            units: units.to_owned(),
            description: description.to_owned(),
            shape: vec![values.len()],
            data: Data::F64(values),
            missing: None,
        }
    }

    /// A float array of any shape.
    pub fn shaped(name: &str, units: &str, description: &str, shape: Vec<usize>, values: Vec<f64>) -> Array {
        Array { shape, ..Array::vector(name, units, description, values) }
    }

    /// A scalar.
    pub fn scalar(name: &str, units: &str, description: &str, value: f64) -> Array {
        Array { shape: Vec::new(), ..Array::vector(name, units, description, vec![value]) }
    }

    /// An RGB image, shape `[height, width, 3]`.
    pub fn image(name: &str, description: &str, image: &image::RgbImage) -> Array {
        Array {
            name: name.to_owned(),
            units: "1".into(),
            description: description.to_owned(),
            shape: vec![image.height() as usize, image.width() as usize, 3],
            data: Data::U8(image.as_raw().clone()),
            missing: None,
        }
    }

    /// Say what NaN means in this array (and so allow it).
    pub fn missing(mut self, meaning: &str) -> Array {
        self.missing = Some(meaning.to_owned());
        self
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        match &self.data {
            Data::F64(v) => v.len(),
            Data::U8(v) => v.len(),
        }
    }

    /// True if the array holds no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// An attribute value.
#[derive(Debug, Clone, PartialEq)]
pub enum Attr {
    /// Text.
    Str(String),
    /// A number.
    F64(f64),
    /// An integer.
    I64(i64),
    /// A list of numbers.
    F64s(Vec<f64>),
}

/// Everything a figure produced.
#[derive(Debug, Clone)]
pub struct FigureOutput {
    /// Root attributes (parameters): name, value.
    pub attrs: Vec<(String, Attr)>,
    /// Datasets.
    pub arrays: Vec<Array>,
    /// The plot.
    pub plot: Plot,
}

impl FigureOutput {
    /// An output with the given plot and nothing else yet.
    pub fn new(plot: Plot) -> FigureOutput {
        FigureOutput { attrs: Vec::new(), arrays: Vec::new(), plot }
    }

    /// Add a text attribute.
    pub fn attr_str(&mut self, name: &str, value: &str) {
        self.attrs.push((name.to_owned(), Attr::Str(value.to_owned())));
    }

    /// Add a numeric attribute.
    pub fn attr_f64(&mut self, name: &str, value: f64) {
        self.attrs.push((name.to_owned(), Attr::F64(value)));
    }

    /// Add an integer attribute.
    pub fn attr_i64(&mut self, name: &str, value: i64) {
        self.attrs.push((name.to_owned(), Attr::I64(value)));
    }

    /// An array by name.
    pub fn array(&self, name: &str) -> Option<&Array> {
        self.arrays.iter().find(|a| a.name == name)
    }
}
