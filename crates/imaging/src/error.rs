//! The crate's typed error: every variant names the field and the value that was wrong.

/// Everything that can go wrong while rendering, counting or reading and writing files.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A sphere has a non-finite coordinate or a radius that is not finite and positive.
    #[error("sphere id {id}: {field} = {value} (coordinates must be finite, the radius finite and > 0)")]
    InvalidSphere {
        /// The sphere's id.
        id: u32,
        /// Which field: `x`, `y`, `z` or `radius`.
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// Two spheres handed to the renderer share an id, so the id buffer would be ambiguous.
    #[error("sphere id {id} occurs twice; ids must be unique")]
    DuplicateId {
        /// The repeated id.
        id: u32,
    },
    /// The id [`crate::NO_ID`] is reserved for background pixels.
    #[error("sphere id {id} is reserved for the background")]
    ReservedId {
        /// The reserved id.
        id: u32,
    },
    /// A scalar parameter is out of its range.
    #[error("{field} = {value}: {reason}")]
    InvalidParameter {
        /// Name of the parameter, as in the struct or flag.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What is expected instead.
        reason: &'static str,
    },
    /// Two images that must have the same size do not.
    #[error("{field} is {width}x{height} px, expected {expected_width}x{expected_height} px")]
    SizeMismatch {
        /// Which image.
        field: &'static str,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
        /// The expected width.
        expected_width: u32,
        /// The expected height.
        expected_height: u32,
    },
    /// A line of a CSV file could not be parsed.
    #[error("{source_name}, line {line}: {message}")]
    Csv {
        /// File name or other description of the input.
        source_name: String,
        /// 1-based line number.
        line: usize,
        /// What was wrong.
        message: String,
    },
    /// A file holds something else than it should (e.g. an id buffer that is not 8-bit RGB).
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong, and what is expected.
        message: String,
    },
    /// Reading or writing an image failed.
    #[error("image {path}: {source}")]
    Image {
        /// The file.
        path: String,
        /// The underlying error.
        #[source]
        source: image::ImageError,
    },
    /// Reading or writing a file failed.
    #[error("file {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter { field, value, reason: "must be finite and > 0" })
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn non_negative(field: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter { field, value, reason: "must be finite and >= 0" })
    }
}
