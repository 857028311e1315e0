//! One definition per figure and table of Schröter et al., PRE 74, 011307 (2006): which runs
//! each needs, and how their results become datasets and a plot.
//!
//! # Design
//! **This crate decides what to run, never how to write it.** A figure ([`figure::Figure`])
//! lists [`RunSpec`]s for a [`Quality`] preset and reduces the results of those runs
//! ([`RunResult`]s, plain arrays) to a [`FigureOutput`]: arrays with units, parameters as
//! attributes, and a [`plot::Plot`] rendered into an in-memory image. Files — the run cache,
//! `ID.h5`, `ID.png` — are written by `granseg-pipeline` (for `cargo xtask figures` and
//! `granseg figures`), the only code that knows paths and HDF5.
//!
//! **A run is a function of its config text.** A [`RunSpec`] becomes a complete run config
//! (TOML, observers included); its key is a hash of that text ([`RunSpec::key`]), and the seed
//! inside it is derived from the spec, never from scheduling. [`runner::execute`] runs a config
//! text and returns everything the figures use, so a plan can be shipped to a cluster as lines of
//! (key, config) and the results assembled anywhere. Runs that several figures share have the
//! same spec, hence the same key, and run once ([`plan::Plan`]).
//!
//! # Modules, bottom up
//! Each uses only those before it: `error`, `stats`; `quality`, `samples`, `spec` (a run's
//! definition); `result` (a finished run as plain data); `runner` (a config text run in
//! process, and the image counts of its final state); `plot`, `output` (a figure's arrays and
//! plot); `figure` (what a figure is, and its assembly); `items` (the definitions, and their
//! list); `registry` (lookup by id); `plan` (the de-duplicated runs of a selection).
#![deny(missing_docs)]

pub mod error;
pub mod figure;
pub mod items;
pub mod output;
pub mod plan;
pub mod plot;
pub mod quality;
pub mod registry;
pub mod result;
pub mod runner;
pub mod samples;
pub mod spec;
pub mod stats;

pub use error::{Error, Result};
pub use output::{Attr, FigureOutput, rgb_image};
pub use plan::{Plan, PlanEntry, PlanTask};
pub use quality::{Preset, Quality};
pub use registry::{Figure, all, find, select};
pub use result::RunResult;
pub use spec::{Amplitude, RunSpec};
