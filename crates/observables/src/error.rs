//! The crate's typed error: every variant names the field and the value that was wrong.

use thiserror::Error;

/// Errors of observer construction and of the theory functions.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A parameter is outside its allowed range.
    #[error("{context}: `{field}` = {value} is invalid (allowed: {allowed})")]
    InvalidField {
        /// Where the parameter was given (an observer kind or a theory function).
        context: &'static str,
        /// The field name, as written in a config.
        field: &'static str,
        /// The offending value, formatted.
        value: String,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// One `[[observer]]` table of a run config is invalid; `detail` starts with `.field: ` or `: `.
    #[error("observer[{index}]{detail}")]
    Table {
        /// Position of the table in the config.
        index: usize,
        /// What is wrong.
        detail: String,
    },
    /// Two fields that exclude each other were both given, or neither of two required ones.
    #[error("{context}: {message}")]
    Conflict {
        /// Where the fields were given.
        context: &'static str,
        /// What is wrong, naming the fields.
        message: String,
    },
    /// A root finder found no root in its bracket.
    #[error("{context}: no root of the balance equation in [{lower}, {upper}]")]
    NoRoot {
        /// The theory function.
        context: &'static str,
        /// Lower end of the bracket.
        lower: f64,
        /// Upper end of the bracket.
        upper: f64,
    },
}

impl Error {
    /// Shorthand for [`Error::InvalidField`].
    pub(crate) fn invalid(
        context: &'static str,
        field: &'static str,
        value: impl std::fmt::Display,
        allowed: &'static str,
    ) -> Self {
        Error::InvalidField { context, field, value: value.to_string(), allowed }
    }
}

/// Check that `value` is finite and strictly positive.
pub(crate) fn positive(context: &'static str, field: &'static str, value: f64) -> Result<f64, Error> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::invalid(context, field, value, "finite and > 0"))
    }
}

/// Check that `value` is finite and ≥ 0.
pub(crate) fn non_negative(context: &'static str, field: &'static str, value: f64) -> Result<f64, Error> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::invalid(context, field, value, "finite and >= 0"))
    }
}
