//! Height profiles per species: number density n(z) and granular temperature T(z) — total,
//! horizontal and vertical (Schröter et al. 2006, Eq. 1 and Fig. 9) — and the weighted
//! temperature ratio of their Eq. 6.
//!
//! # Conventions
//! Heights are measured from `ContainerView::floor_m`, the lowest plate position. In each bin
//! and for each species the accumulators run over every particle of every sample, so ⟨·⟩ is an
//! average over particles *and* samples in that bin. With u = Σ m v / Σ m the (mass-weighted)
//! mean velocity of the bin and N the number of particle-samples in it, the per-direction
//! temperature is T_k = Σ m (v_k − u_k)² / N, k ∈ {x, y, z}. Then
//! - total T = (T_x + T_y + T_z)/3 — Eq. 1, T = (m/3)⟨(v − ⟨v⟩)²⟩;
//! - horizontal T_h = (T_x + T_y)/2 = (m/2)⟨(v_x−u_x)² + (v_y−u_y)²⟩;
//! - vertical T_v = T_z = m⟨(v_z − u_z)²⟩;
//!
//! each per degree of freedom, so that T = (2 T_h + T_v)/3 and all three agree for an isotropic
//! gas. Within a species all masses are equal in this project, where u is the plain mean.
//!
//! n(z) is the mean number of particles of the species per sample in the bin, divided by the bin
//! width in units of d_L: particles per d_L of height (units `1/d_L`), so Σ n Δz/d_L is the mean
//! number of particles in range. Following the paper (Fig. 9), T is reported as missing (NaN)
//! in bins where n < 1 per d_L (and where the bin holds a single particle-sample, whose spread
//! about its own mean is zero), and in units of m_L g d_L.
//!
//! Phase-resolved or phase-averaged profiles differ only in the [`Sampling`] the observer is
//! built with: `PlatePhase` for one phase over many cycles, `Interval` with an interval of
//! 1/(k f) for k phases evenly spread over every cycle.

use granseg_physics::{Observer, Sampling, Species, StateView};

use crate::dataset::{Dataset, Datasets, join};
use crate::error::{Error, positive};

/// Which part of the granular temperature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Component {
    /// T = (T_x + T_y + T_z)/3 (Eq. 1).
    Total = 0,
    /// T_h = (T_x + T_y)/2.
    Horizontal = 1,
    /// T_v = T_z.
    Vertical = 2,
}

impl Component {
    /// All three, in index order.
    pub const ALL: [Component; 3] = [Component::Total, Component::Horizontal, Component::Vertical];

    fn name(self) -> &'static str {
        match self {
            Component::Total => "total",
            Component::Horizontal => "horizontal",
            Component::Vertical => "vertical",
        }
    }
}

/// Names of the species for dataset paths, indexed by `Species::index()`.
pub(crate) const SPECIES_NAMES: [&str; 2] = ["large", "small"];

/// Streaming accumulator of n(z) and T(z) per species.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Profiles {
    sampling: Sampling,
    bin_width_m: f64,
    n_bins: usize,
    samples: u64,
    outside: u64,
    /// Per species, per bin: [count, Σm, Σm v_x, Σm v_y, Σm v_z, Σm v_x², Σm v_y², Σm v_z²].
    sums: [Vec<[f64; 8]>; 2],
    d_large_m: f64,
    energy_unit_j: f64,
}

impl Profiles {
    /// Profiles in bins of `bin_width_m` covering heights [0, `max_height_m`) above
    /// the floor, sampled as `sampling` says.
    pub fn new(bin_width_m: f64, max_height_m: f64, sampling: Sampling) -> Result<Self, Error> {
        const CTX: &str = "profiles";
        positive(CTX, "bin_width_m", bin_width_m)?;
        positive(CTX, "max_height_m", max_height_m)?;
        let n_bins = (max_height_m / bin_width_m).ceil() as usize;
        if n_bins > 10_000_000 {
            return Err(Error::invalid(CTX, "max_height_m", max_height_m, "at most 1e7 bins"));
        }
        Ok(Profiles {
            sampling,
            bin_width_m,
            n_bins,
            samples: 0,
            outside: 0,
            sums: [vec![[0.0; 8]; n_bins], vec![[0.0; 8]; n_bins]],
            d_large_m: f64::NAN,
            energy_unit_j: f64::NAN,
        })
    }

    /// Profiles with the default bin width d_L/10.
    pub fn with_default_bins(d_large_m: f64, max_height_m: f64, sampling: Sampling) -> Result<Self, Error> {
        positive("profiles", "d_large_m", d_large_m)?;
        Self::new(d_large_m / 10.0, max_height_m, sampling)
    }

    /// Number of samples taken so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The profiles accumulated so far.
    pub fn result(&self) -> ProfileResult {
        let samples = self.samples.max(1) as f64;
        let mut density = [vec![0.0; self.n_bins], vec![0.0; self.n_bins]];
        let mut temperature: [[Vec<f64>; 3]; 2] = Default::default();
        let width_d = self.bin_width_m / self.d_large_m;
        for s in 0..2 {
            for c in &mut temperature[s] {
                *c = vec![f64::NAN; self.n_bins];
            }
            for (b, acc) in self.sums[s].iter().enumerate() {
                let n = acc[0] / samples / width_d;
                density[s][b] = if self.samples == 0 { f64::NAN } else { n };
                // Missing below one particle per d_L (NaN-safe: n is finite here), and where a
                // single particle-sample makes the spread about the bin mean degenerate (zero).
                if self.samples == 0 || n < 1.0 || acc[0] < 2.0 {
                    continue;
                }
                let mut t = [0.0; 3];
                for k in 0..3 {
                    t[k] = ((acc[5 + k] - acc[2 + k] * acc[2 + k] / acc[1]) / acc[0]).max(0.0);
                }
                temperature[s][Component::Total as usize][b] = (t[0] + t[1] + t[2]) / 3.0;
                temperature[s][Component::Horizontal as usize][b] = 0.5 * (t[0] + t[1]);
                temperature[s][Component::Vertical as usize][b] = t[2];
            }
        }
        ProfileResult {
            bin_width_m: self.bin_width_m,
            heights_m: (0..self.n_bins).map(|b| (b as f64 + 0.5) * self.bin_width_m).collect(),
            samples: self.samples,
            outside: self.outside,
            density_per_d_large: density,
            temperature_j: temperature,
            d_large_m: self.d_large_m,
            energy_unit_j: self.energy_unit_j,
        }
    }
}

impl Observer for Profiles {
    fn sampling(&self) -> Sampling {
        self.sampling
    }

    fn observe(&mut self, view: &StateView<'_>) {
        self.samples += 1;
        self.d_large_m = view.d_large_m;
        self.energy_unit_j = view.m_large_kg * view.gravity_m_s2 * view.d_large_m;
        let floor = view.container.floor_m;
        for i in 0..view.len() {
            let h = view.positions_m[i].z - floor;
            let b = (h / self.bin_width_m).floor();
            if !(b >= 0.0 && b < self.n_bins as f64) {
                self.outside += 1;
                continue;
            }
            let acc = &mut self.sums[view.species[i].index()][b as usize];
            let m = view.masses_kg[i];
            let v = view.velocities_m_s[i].to_array();
            acc[0] += 1.0;
            acc[1] += m;
            for k in 0..3 {
                acc[2 + k] += m * v[k];
                acc[5 + k] += m * v[k] * v[k];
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

/// Profiles as plain arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileResult {
    /// Bin width, in metres.
    pub bin_width_m: f64,
    /// Bin centres, heights above the floor, in metres.
    pub heights_m: Vec<f64>,
    /// Number of samples averaged.
    pub samples: u64,
    /// Particle-samples that fell outside the binned height range.
    pub outside: u64,
    /// n(z) per species (index `Species::index()`), particles per d_L of height.
    pub density_per_d_large: [Vec<f64>; 2],
    /// T(z) per species and [`Component`], in joules; NaN where n < 1 per d_L.
    pub temperature_j: [[Vec<f64>; 3]; 2],
    /// d_L of the samples, in metres.
    pub d_large_m: f64,
    /// The paper's unit of temperature m_L g d_L, in joules (NaN without gravity).
    pub energy_unit_j: f64,
}

impl ProfileResult {
    /// T(z) of `species`, `component`, in units of m_L g d_L.
    pub fn temperature_scaled(&self, species: Species, component: Component) -> Vec<f64> {
        self.temperature_j[species.index()][component as usize].iter().map(|t| t / self.energy_unit_j).collect()
    }

    /// Mean height of `species` above the floor from n(z), in metres (NaN if absent).
    pub fn mean_height_m(&self, species: Species) -> f64 {
        let n = &self.density_per_d_large[species.index()];
        let total: f64 = n.iter().sum();
        n.iter().zip(&self.heights_m).map(|(n, z)| n * z).sum::<f64>() / total
    }
}

/// The weighted ratio of Eq. 6 and how much of the large species' weight it covers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightedRatio {
    /// T_L/T_S = Σ_z n_L(z) T_L(z)/T_S(z) with n_L normalised to 1 over the bins used.
    pub ratio: f64,
    /// Fraction of Σ n_L that lies in bins where both temperatures are defined (and used).
    pub weight_used: f64,
}

/// Eq. 6 of Schröter et al. (2006): T_L/T_S = Σ_z n_L(z) T_L(z)/T_S(z), n_L normalised to 1.
///
/// Only bins where both T_L and T_S are defined (neither missing) enter; n_L is normalised over
/// those bins, and [`WeightedRatio::weight_used`] says which fraction of the large particles they
/// hold. The paper uses the horizontal component for Table II.
pub fn weighted_temperature_ratio(profiles: &ProfileResult, component: Component) -> WeightedRatio {
    let c = component as usize;
    let n_large = &profiles.density_per_d_large[Species::Large.index()];
    let t_large = &profiles.temperature_j[Species::Large.index()][c];
    let t_small = &profiles.temperature_j[Species::Small.index()][c];
    let all: f64 = n_large.iter().filter(|n| n.is_finite()).sum();
    let (mut weight, mut sum) = (0.0, 0.0);
    for b in 0..n_large.len() {
        let r = t_large[b] / t_small[b];
        if r.is_finite() {
            weight += n_large[b];
            sum += n_large[b] * r;
        }
    }
    WeightedRatio { ratio: sum / weight, weight_used: weight / all }
}

impl Datasets for Profiles {
    fn datasets(&self, prefix: &str) -> Vec<Dataset> {
        let r = self.result();
        let d = r.d_large_m;
        let mut out = vec![
            Dataset::vector(
                &join(prefix, "height"),
                "d_L",
                "bin centre heights above the lowest plate position",
                r.heights_m.iter().map(|z| z / d).collect(),
            ),
            Dataset::scalar(&join(prefix, "samples"), "1", "number of samples", r.samples as f64),
        ];
        let (t_units, t_scale) = if r.energy_unit_j.is_finite() && r.energy_unit_j > 0.0 {
            ("m_L g d_L", r.energy_unit_j)
        } else {
            ("J", 1.0)
        };
        for (s, name) in SPECIES_NAMES.iter().enumerate() {
            out.push(Dataset::vector(
                &join(prefix, &format!("density_{name}")),
                "1/d_L",
                "mean number of particles per d_L of height",
                r.density_per_d_large[s].clone(),
            ));
            for c in Component::ALL {
                out.push(Dataset::vector(
                    &join(prefix, &format!("temperature_{}_{name}", c.name())),
                    t_units,
                    "granular temperature per degree of freedom; NaN where n < 1/d_L",
                    r.temperature_j[s][c as usize].iter().map(|t| t / t_scale).collect(),
                ));
            }
        }
        for c in [Component::Horizontal, Component::Vertical] {
            let w = weighted_temperature_ratio(&r, c);
            out.push(Dataset::scalar(
                &join(prefix, &format!("temperature_ratio_{}", c.name())),
                "1",
                "weighted T_L/T_S, Eq. 6 of Schröter et al. 2006",
                w.ratio,
            ));
        }
        out
    }
}
