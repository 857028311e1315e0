//! Sidewall convection (Schröter et al. 2006, Figs. 8 and 12): the mean vertical velocity of the
//! small and of the large particles in the layer adjacent to the side walls, averaged over all
//! samples (the paper averages over all phases of 6 cycles at 15 Hz, 30 at 80 Hz).
//!
//! A particle belongs to the layer when the gap between its surface and the nearest side wall,
//! min(x, l_x − x, y, l_y − y) − R, is at most the layer width. Measuring the gap rather than the
//! centre distance treats both sizes alike: a sphere touching the wall has gap 0. The average is
//! over particle-samples (Σ v_z / N), what a camera looking at the wall records. Samples taken
//! with periodic lateral boundaries (no walls) are skipped and counted.

use granseg_physics::{Observer, Sampling, StateView};

use crate::dataset::{Dataset, Datasets, join};
use crate::error::{Error, non_negative};
use crate::profiles::SPECIES_NAMES;

/// Streaming mean of v_z near the side walls, per species.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SidewallConvection {
    sampling: Sampling,
    layer_width_m: f64,
    sum_vz: [f64; 2],
    count: [u64; 2],
    samples: u64,
    skipped_periodic: u64,
}

impl SidewallConvection {
    /// Layer of width `layer_width_m` (surface-to-wall gap), sampled as `sampling` says.
    pub fn new(layer_width_m: f64, sampling: Sampling) -> Result<Self, Error> {
        non_negative("sidewall_convection", "layer_width_m", layer_width_m)?;
        Ok(SidewallConvection {
            sampling,
            layer_width_m,
            sum_vz: [0.0; 2],
            count: [0; 2],
            samples: 0,
            skipped_periodic: 0,
        })
    }

    /// Width of the layer (surface-to-wall gap), m.
    pub fn layer_width_m(&self) -> f64 {
        self.layer_width_m
    }

    /// Mean vertical velocity in the layer per species (index `Species::index()`), in m/s;
    /// NaN if no particle of that species was ever in the layer.
    pub fn mean_vertical_velocity_m_s(&self) -> [f64; 2] {
        [0, 1].map(|s| self.sum_vz[s] / self.count[s] as f64)
    }

    /// Particle-samples that entered each mean.
    pub fn counts(&self) -> [u64; 2] {
        self.count
    }

    /// Samples used, and samples skipped because the lateral boundaries were periodic.
    pub fn samples(&self) -> (u64, u64) {
        (self.samples, self.skipped_periodic)
    }
}

impl Observer for SidewallConvection {
    fn sampling(&self) -> Sampling {
        self.sampling
    }

    fn observe(&mut self, view: &StateView<'_>) {
        let c = &view.container;
        if c.periodic_lateral {
            self.skipped_periodic += 1;
            return;
        }
        self.samples += 1;
        for i in 0..view.len() {
            let r = view.positions_m[i];
            let wall = r.x.min(c.lx_m - r.x).min(r.y).min(c.ly_m - r.y);
            if wall - view.radii_m[i] <= self.layer_width_m {
                let s = view.species[i].index();
                self.sum_vz[s] += view.velocities_m_s[i].z;
                self.count[s] += 1;
            }
        }
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        crate::state::save(self)
    }

    fn restore_state(&mut self, state: &[u8]) -> Result<(), String> {
        crate::state::restore(self, state)
    }
}

impl Datasets for SidewallConvection {
    fn datasets(&self, prefix: &str) -> Vec<Dataset> {
        let v = self.mean_vertical_velocity_m_s();
        let mut out = vec![
            Dataset::scalar(&join(prefix, "layer_width"), "m", "surface-to-wall gap", self.layer_width_m),
            Dataset::scalar(&join(prefix, "samples"), "1", "samples used", self.samples as f64),
        ];
        for (s, name) in SPECIES_NAMES.iter().enumerate() {
            out.push(Dataset::scalar(
                &join(prefix, &format!("mean_vertical_velocity_{name}")),
                "m/s",
                "mean v_z in the layer at the side walls",
                v[s],
            ));
        }
        out
    }
}
