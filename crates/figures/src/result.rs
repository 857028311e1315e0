//! `RunResult`: what a figure reads from one finished run (filled from the run cache by the
//! caller, or in process by [`crate::runner::RunArtifacts::result`]).

use std::collections::BTreeMap;

use granseg_observables::Dataset;

use crate::error::{Error, Result};

/// One finished run, as plain data.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// Key of the run.
    pub key: String,
    /// Final centres, in m.
    pub positions_m: Vec<[f64; 3]>,
    /// Final radii, in m.
    pub radii_m: Vec<f64>,
    /// Species, 0 = large, 1 = small.
    pub species: Vec<u8>,
    /// n_t of the final state by the height rule.
    pub n_top: u64,
    /// n_b of the final state by the height rule.
    pub n_bottom: u64,
    /// Whether the stop stage met its rest criterion.
    pub came_to_rest: bool,
    /// All events of the run.
    pub events: u64,
    /// Observer, expansion and imaging datasets by name (e.g. `imaging/n_top`).
    pub datasets: BTreeMap<String, Dataset>,
}

impl RunResult {
    /// A dataset by name.
    pub fn dataset(&self, name: &str) -> Result<&Dataset> {
        self.datasets.get(name).ok_or_else(|| Error::MissingDataset { key: self.key.clone(), name: name.to_owned() })
    }

    /// The first value of a dataset (a scalar).
    pub fn scalar(&self, name: &str) -> Result<f64> {
        Ok(self.values(name)?.first().copied().unwrap_or(f64::NAN))
    }

    /// The values of a dataset.
    pub fn values(&self, name: &str) -> Result<&[f64]> {
        let d = self.dataset(name)?;
        d.f64s().ok_or_else(|| Error::NotFloats { key: self.key.clone(), name: name.to_owned() })
    }
}
