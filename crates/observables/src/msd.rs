//! Mean-square displacement per species against lag time, horizontal and total, from positions
//! unwrapped across periodic boundaries (Schröter et al. 2006, Fig. 14).
//!
//! # Estimator
//! Streaming, on a logarithmic lag grid, without averaging positions (so no coarse-graining bias):
//! level ℓ = 0, 1, … keeps a ring of the last `points_per_level` (m) unwrapped snapshots taken at
//! sample indices that are multiples of B^ℓ (B = `base`). When sample n arrives, every level ℓ
//! with B^ℓ | n compares it with each snapshot of that level, j = 1 … m steps of B^ℓ back, and adds
//! |r(n) − r(n − j B^ℓ)|² of every particle to the bin of lag j B^ℓ samples; then it stores
//! sample n. Level 0 gives lags 1 … m; a level ℓ ≥ 1 gives only j > m/B (smaller j repeat lags of
//! the level below). Each lag bin is thus an exact average over the origins that are multiples of
//! B^ℓ — fewer origins at longer lags, but unbiased. The lag time of a bin is the mean of the
//! actual time differences of its pairs, so it is right for `Interval` and `PlatePhase`
//! sampling alike. Memory is N m L positions, work about N m B/(B−1) per sample.
//!
//! If the number of particles changes between samples, the history is discarded and counted in
//! `resets` (a run keeps N fixed; this only guards against misuse).

use glam::DVec3;
use granseg_physics::{Observer, Sampling, StateView};

use crate::dataset::{Dataset, Datasets, join};
use crate::error::Error;
use crate::profiles::SPECIES_NAMES;

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Level {
    /// Snapshot slots, each N positions, m slots in a ring.
    positions: Vec<DVec3>,
    times: Vec<f64>,
    head: usize,
    filled: usize,
}

#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
struct LagBin {
    lag_samples: u64,
    pairs: u64,
    sum_dt: f64,
    sum_horizontal: [f64; 2],
    sum_total: [f64; 2],
    count: [u64; 2],
}

/// Streaming multi-level MSD accumulator.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Msd {
    sampling: Sampling,
    m: usize,
    base: u64,
    levels: Vec<Level>,
    bins: Vec<LagBin>,
    n_particles: usize,
    species: Vec<usize>,
    sample_index: u64,
    resets: u64,
    d_large_m: f64,
    scratch: Vec<DVec3>,
}

impl Msd {
    /// An MSD with `points_per_level` (≥ 2) lags per level, lag ratio `base` (≥ 2) between levels
    /// and `levels` (≥ 1) levels: the longest lag is `points_per_level · base^(levels−1)` samples.
    pub fn new(points_per_level: usize, base: u64, levels: usize, sampling: Sampling) -> Result<Self, Error> {
        const CTX: &str = "msd";
        if !(2..=1024).contains(&points_per_level) {
            return Err(Error::invalid(CTX, "points_per_level", points_per_level, "2 ..= 1024"));
        }
        if !(2..=16).contains(&base) {
            return Err(Error::invalid(CTX, "base", base, "2 ..= 16"));
        }
        if points_per_level < base as usize {
            return Err(Error::invalid(CTX, "points_per_level", points_per_level, ">= base"));
        }
        if levels == 0 || (base as f64).powi(levels as i32 - 1) * points_per_level as f64 > 1e15 {
            return Err(Error::invalid(CTX, "levels", levels, ">= 1, longest lag <= 1e15 samples"));
        }
        let m = points_per_level;
        let mut bins = Vec::new();
        for l in 0..levels {
            let step = base.pow(l as u32);
            let j_min = if l == 0 { 1 } else { m / base as usize + 1 };
            for j in j_min..=m {
                bins.push(LagBin { lag_samples: j as u64 * step, ..LagBin::default() });
            }
        }
        Ok(Msd {
            sampling,
            m,
            base,
            levels: Vec::new(),
            bins,
            n_particles: 0,
            species: Vec::new(),
            sample_index: 0,
            resets: 0,
            d_large_m: f64::NAN,
            scratch: Vec::new(),
        })
    }

    /// Index of the first bin of level `l`.
    fn first_bin(&self, l: usize) -> usize {
        if l == 0 { 0 } else { self.m + (l - 1) * (self.m - self.m / self.base as usize) }
    }

    fn n_levels(&self) -> usize {
        let mut n = 1;
        while self.first_bin(n) < self.bins.len() {
            n += 1;
        }
        n
    }

    fn reset(&mut self, view: &StateView<'_>) {
        self.n_particles = view.len();
        self.species = view.species.iter().map(|s| s.index()).collect();
        self.sample_index = 0;
        let n_levels = self.n_levels();
        self.levels = (0..n_levels)
            .map(|_| Level {
                positions: vec![DVec3::ZERO; self.m * self.n_particles],
                times: vec![0.0; self.m],
                head: 0,
                filled: 0,
            })
            .collect();
    }

    /// The MSD so far.
    pub fn result(&self) -> MsdResult {
        let used: Vec<&LagBin> = self.bins.iter().filter(|b| b.pairs > 0).collect();
        let per = |f: &dyn Fn(&LagBin) -> f64| used.iter().map(|b| f(b)).collect::<Vec<f64>>();
        MsdResult {
            lag_samples: used.iter().map(|b| b.lag_samples).collect(),
            lag_time_s: per(&|b| b.sum_dt / b.pairs as f64),
            horizontal_m2: [0, 1].map(|s| per(&|b| b.sum_horizontal[s] / b.count[s] as f64)),
            total_m2: [0, 1].map(|s| per(&|b| b.sum_total[s] / b.count[s] as f64)),
            resets: self.resets,
            d_large_m: self.d_large_m,
        }
    }
}

impl Observer for Msd {
    fn sampling(&self) -> Sampling {
        self.sampling
    }

    fn observe(&mut self, view: &StateView<'_>) {
        self.d_large_m = view.d_large_m;
        if self.levels.is_empty() || view.len() != self.n_particles {
            if !self.levels.is_empty() {
                self.resets += 1;
            }
            self.reset(view);
        }
        let n = self.n_particles;
        let m = self.m;
        self.scratch.clear();
        self.scratch.extend((0..n).map(|i| view.unwrapped_position_m(i)));
        let now = self.sample_index;
        let mut step = 1u64;
        for l in 0..self.levels.len() {
            if !now.is_multiple_of(step) {
                break;
            }
            let first = self.first_bin(l);
            let j_min = if l == 0 { 1 } else { m / self.base as usize + 1 };
            let level = &mut self.levels[l];
            for j in j_min..=level.filled {
                let slot = (level.head + m - j) % m;
                let bin = &mut self.bins[first + j - j_min];
                bin.pairs += 1;
                bin.sum_dt += view.time_s - level.times[slot];
                let old = &level.positions[slot * n..(slot + 1) * n];
                for ((new, old), &s) in self.scratch.iter().zip(old).zip(&self.species) {
                    let d = *new - *old;
                    let h = d.x * d.x + d.y * d.y;
                    bin.sum_horizontal[s] += h;
                    bin.sum_total[s] += h + d.z * d.z;
                    bin.count[s] += 1;
                }
            }
            let head = level.head;
            level.positions[head * n..(head + 1) * n].copy_from_slice(&self.scratch);
            level.times[head] = view.time_s;
            level.head = (head + 1) % m;
            level.filled = (level.filled + 1).min(m);
            step *= self.base;
        }
        self.sample_index += 1;
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        crate::state::save(self)
    }

    fn restore_state(&mut self, state: &[u8]) -> Result<(), String> {
        crate::state::restore(self, state)
    }
}

/// MSD as plain arrays, only lags that have at least one pair.
#[derive(Debug, Clone, PartialEq)]
pub struct MsdResult {
    /// Lag in samples.
    pub lag_samples: Vec<u64>,
    /// Mean lag time of each bin, in seconds.
    pub lag_time_s: Vec<f64>,
    /// ⟨Δx² + Δy²⟩ per species (index `Species::index()`), in m²; NaN if the species is absent.
    pub horizontal_m2: [Vec<f64>; 2],
    /// ⟨|Δr|²⟩ per species, in m².
    pub total_m2: [Vec<f64>; 2],
    /// How often the history was discarded because N changed.
    pub resets: u64,
    /// d_L, in metres.
    pub d_large_m: f64,
}

impl Datasets for Msd {
    fn datasets(&self, prefix: &str) -> Vec<Dataset> {
        let r = self.result();
        let d2 = r.d_large_m * r.d_large_m;
        let mut out = vec![Dataset::vector(
            &join(prefix, "lag_time"),
            "s",
            "mean lag time of each bin (logarithmic grid)",
            r.lag_time_s.clone(),
        )];
        for (s, name) in SPECIES_NAMES.iter().enumerate() {
            out.push(Dataset::vector(
                &join(prefix, &format!("msd_horizontal_{name}")),
                "d_L^2",
                "<dx^2 + dy^2>, unwrapped",
                r.horizontal_m2[s].iter().map(|v| v / d2).collect(),
            ));
            out.push(Dataset::vector(
                &join(prefix, &format!("msd_total_{name}")),
                "d_L^2",
                "<|dr|^2>, unwrapped",
                r.total_m2[s].iter().map(|v| v / d2).collect(),
            ));
        }
        out
    }
}
