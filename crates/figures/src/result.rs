//! `RunResult`: what a figure reads from one finished run (filled from the run cache by the
//! caller, or from [`crate::runner::RunArtifacts`] in process).

use std::collections::BTreeMap;

use granseg_observables::Dataset;

use crate::error::{Error, Result};
use crate::runner::RunArtifacts;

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
    /// The result of an in-process run (without image counts: add them with
    /// [`crate::runner::add_image_counts`]).
    pub fn from_artifacts(a: &RunArtifacts) -> RunResult {
        let s = &a.output.final_state;
        RunResult {
            key: a.key.clone(),
            positions_m: s.positions_m.iter().map(|p| [p.x, p.y, p.z]).collect(),
            radii_m: s.radii_m.clone(),
            species: s.species.iter().map(|sp| sp.index() as u8).collect(),
            n_top: a.segregation.n_top as u64,
            n_bottom: a.segregation.n_bottom as u64,
            came_to_rest: a.output.stages.iter().all(|st| st.came_to_rest != Some(false)),
            events: a.output.counts.total(),
            datasets: a.datasets.iter().map(|d| (d.name.clone(), d.clone())).collect(),
        }
    }

    /// A dataset by name.
    pub fn dataset(&self, name: &str) -> Result<&Dataset> {
        self.datasets.get(name).ok_or_else(|| Error::MissingDataset { key: self.key.clone(), name: name.to_owned() })
    }

    /// The first value of a dataset (a scalar).
    pub fn scalar(&self, name: &str) -> Result<f64> {
        Ok(self.dataset(name)?.values.first().copied().unwrap_or(f64::NAN))
    }

    /// The values of a dataset.
    pub fn values(&self, name: &str) -> Result<&[f64]> {
        Ok(&self.dataset(name)?.values)
    }
}
