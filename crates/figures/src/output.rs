//! `FigureOutput`: the datasets, attributes and plot of one figure — what the caller writes to
//! `ID.h5` and `ID.png`.

use granseg_observables::Dataset;

use crate::plot::Plot;

/// An RGB image as a dataset of bytes, shape `[height, width, 3]`, units `1`.
pub fn rgb_image(name: &str, description: &str, image: &image::RgbImage) -> Dataset {
    let shape = vec![image.height() as usize, image.width() as usize, 3];
    Dataset::bytes(name, "1", description, shape, image.as_raw().clone())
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
    pub arrays: Vec<Dataset>,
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
    pub fn array(&self, name: &str) -> Option<&Dataset> {
        self.arrays.iter().find(|a| a.name == name)
    }
}
