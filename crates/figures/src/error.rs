//! `Error`: everything that can go wrong in defining, running or assembling a figure.

/// Errors of the figures crate.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A run config (built here, or read from a plan) is invalid.
    #[error("run config: {0}")]
    Config(#[from] granseg_physics::ConfigError),
    /// A run failed.
    #[error("run {key}: {source}")]
    Run {
        /// Key of the run.
        key: String,
        /// What the engine reported.
        source: granseg_physics::RunError,
    },
    /// An observer table could not be built.
    #[error("observer: {0}")]
    Observer(String),
    /// Imaging failed.
    #[error("imaging: {0}")]
    Imaging(#[from] granseg_imaging::Error),
    /// A figure needs a run whose result is not available.
    #[error("figure {figure}: result of run {key} is missing")]
    MissingRun {
        /// Figure id.
        figure: String,
        /// Key of the run.
        key: String,
    },
    /// A run result lacks a dataset the figure reads.
    #[error("run {key}: dataset {name:?} is missing")]
    MissingDataset {
        /// Key of the run.
        key: String,
        /// Dataset name.
        name: String,
    },
    /// A dataset a figure reads as numbers holds bytes.
    #[error("run {key}: dataset {name:?} holds bytes, not numbers")]
    NotFloats {
        /// Key of the run.
        key: String,
        /// Dataset name.
        name: String,
    },
    /// An unknown figure id.
    #[error("unknown figure id {0:?} (see docs/figures.md)")]
    UnknownFigure(String),
    /// An unknown quality preset.
    #[error("unknown quality {0:?}: smoke, quick or paper")]
    UnknownQuality(String),
    /// A plan file could not be read.
    #[error("plan: {0}")]
    Plan(String),
    /// Drawing a plot failed.
    #[error("plot {figure}: {message}")]
    Plot {
        /// Figure id.
        figure: String,
        /// What failed.
        message: String,
    },
}

/// Result with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
