//! The most expanded state of a stage: the sampled state of largest mean particle height (the
//! "most expanded" state of the paper's Fig. 2), kept whole for rendering.

use glam::DVec3;
use granseg_physics::{Observer, Sampling, Species, StateView};

use crate::dataset::{Dataset, Datasets, join};

/// Keeps the state of largest mean height seen during one stage.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct MostExpanded {
    stage: String,
    interval_s: f64,
    best_mean_m: f64,
    time_s: f64,
    plate_z_m: f64,
    phase_rad: f64,
    positions: Vec<DVec3>,
    radii: Vec<f64>,
    species: Vec<Species>,
}

impl MostExpanded {
    /// Sample the stage named `stage` every `interval_s` seconds.
    pub fn new(stage: &str, interval_s: f64) -> MostExpanded {
        MostExpanded {
            stage: stage.to_owned(),
            interval_s,
            best_mean_m: f64::NEG_INFINITY,
            time_s: f64::NAN,
            plate_z_m: f64::NAN,
            phase_rad: f64::NAN,
            positions: Vec::new(),
            radii: Vec::new(),
            species: Vec::new(),
        }
    }

    /// Whether a state was sampled.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

impl Observer for MostExpanded {
    fn sampling(&self) -> Sampling {
        Sampling::Interval { interval_s: self.interval_s }
    }

    fn observes_stage(&self, stage: &str) -> bool {
        stage == self.stage
    }

    fn observe(&mut self, view: &StateView<'_>) {
        let n = view.len().max(1) as f64;
        let mean = view.positions_m.iter().map(|p| p.z).sum::<f64>() / n;
        if mean > self.best_mean_m {
            self.best_mean_m = mean;
            self.time_s = view.time_s;
            self.plate_z_m = view.plate.z_m;
            self.phase_rad = view.plate.phase_rad;
            self.positions = view.positions_m.to_vec();
            self.radii = view.radii_m.to_vec();
            self.species = view.species.to_vec();
        }
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        crate::state::save(self)
    }

    fn restore_state(&mut self, state: &[u8]) -> Result<(), String> {
        crate::state::restore(self, state)
    }
}

impl Datasets for MostExpanded {
    fn datasets(&self, prefix: &str) -> Vec<Dataset> {
        let n = self.positions.len();
        let xyz = self.positions.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let name = |n: &str| join(prefix, n);
        vec![
            Dataset::shaped(
                &name("position"),
                "m",
                "particle centres in the most expanded sampled state of the measuring stage",
                vec![n, 3],
                xyz,
            ),
            Dataset::vector(&name("radius"), "m", "particle radii", self.radii.clone()),
            Dataset::vector(
                &name("species"),
                "1",
                "0 = large, 1 = small",
                self.species.iter().map(|s| s.index() as f64).collect(),
            ),
            Dataset::scalar(&name("time"), "s", "time of the most expanded state", self.time_s),
            Dataset::scalar(&name("plate_z"), "m", "plate height at that time", self.plate_z_m),
            Dataset::scalar(&name("phase"), "rad", "plate phase at that time", self.phase_rad),
            Dataset::scalar(&name("mean_height"), "m", "mean centre height of all particles", self.best_mean_m),
        ]
    }
}
