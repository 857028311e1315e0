//! Phase-resolved profiles and the temperature ratio of Eq. 6 "averaged over the whole cycle"
//! (Schröter et al. 2006, §V D).
//!
//! At 15 Hz and A = 3.25 d_L the profiles depend strongly on the plate phase: the paper's
//! vertical T_L/T_S triples during the shock wave. Its cycle average is read here as Eq. 6
//! evaluated on the profiles of each of K phase bins, then averaged over the bins, with the
//! spread over the bins as the paper's "±" ("the larger standard deviation in vertical direction
//! results from a threefold increase of T_L/T_S during the initial shock wave"). Eq. 6 of the
//! cycle-averaged profiles (all phases pooled) is reported too; it differs, since the ratio of
//! pooled temperatures is not the mean of the ratios.
//!
//! The observer samples K times per cycle (an interval of 1/(K f)) and puts each sample into the
//! phase bin nearest its plate phase, so bin k is centred on the phase 2πk/K.

use std::f64::consts::TAU;

use granseg_physics::{Observer, Sampling, StateView};

use crate::dataset::{Dataset, Datasets, join};
use crate::error::{Error, positive};
use crate::profiles::{Component, Profiles, weighted_temperature_ratio};

/// Profiles in K phase bins of the drive, for the phase-resolved Eq. 6.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct PhaseProfiles {
    interval_s: f64,
    bins: Vec<Profiles>,
    pooled: Profiles,
}

/// Eq. 6 per phase bin, their mean and spread, and Eq. 6 of the pooled profiles.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseRatio {
    /// Bin centres, plate phase in degrees (0 = upward zero crossing).
    pub phase_deg: Vec<f64>,
    /// Eq. 6 in each phase bin (NaN where no height bin holds both species).
    pub per_phase: Vec<f64>,
    /// Mean of the finite per-phase values.
    pub mean: f64,
    /// Sample standard deviation of the finite per-phase values (NaN with fewer than two).
    pub spread: f64,
    /// Eq. 6 of the profiles pooled over all phases.
    pub pooled: f64,
}

impl PhaseProfiles {
    /// `phases` bins of the cycle of a drive at `frequency_hz`, each with profiles in bins of
    /// `bin_width_m` up to `max_height_m` above the floor.
    pub fn new(phases: u32, frequency_hz: f64, bin_width_m: f64, max_height_m: f64) -> Result<Self, Error> {
        const CTX: &str = "phase_profiles";
        if !(2..=360).contains(&phases) {
            return Err(Error::invalid(CTX, "phases", phases, "2 <= phases <= 360"));
        }
        positive(CTX, "frequency_hz", frequency_hz)?;
        let interval_s = 1.0 / (frequency_hz * f64::from(phases));
        let sampling = Sampling::Interval { interval_s };
        let pooled = Profiles::new(bin_width_m, max_height_m, sampling)?;
        Ok(PhaseProfiles { interval_s, bins: vec![pooled.clone(); phases as usize], pooled })
    }

    /// Number of phase bins K.
    pub fn phases(&self) -> usize {
        self.bins.len()
    }

    /// The profiles of phase bin `k` (centred on the phase 2πk/K).
    pub fn bin(&self, k: usize) -> &Profiles {
        &self.bins[k]
    }

    /// The profiles pooled over all phases.
    pub fn pooled(&self) -> &Profiles {
        &self.pooled
    }

    /// Eq. 6 of `component` per phase bin, with mean, spread and the pooled value.
    pub fn ratio(&self, component: Component) -> PhaseRatio {
        let k = self.bins.len() as f64;
        let per_phase: Vec<f64> =
            self.bins.iter().map(|p| weighted_temperature_ratio(&p.result(), component).ratio).collect();
        let finite: Vec<f64> = per_phase.iter().copied().filter(|r| r.is_finite()).collect();
        let n = finite.len() as f64;
        let mean = if finite.is_empty() { f64::NAN } else { finite.iter().sum::<f64>() / n };
        let spread = if finite.len() < 2 {
            f64::NAN
        } else {
            (finite.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        };
        PhaseRatio {
            phase_deg: (0..self.bins.len()).map(|b| 360.0 * b as f64 / k).collect(),
            per_phase,
            mean,
            spread,
            pooled: weighted_temperature_ratio(&self.pooled.result(), component).ratio,
        }
    }
}

impl Observer for PhaseProfiles {
    fn sampling(&self) -> Sampling {
        Sampling::Interval { interval_s: self.interval_s }
    }

    fn observe(&mut self, view: &StateView<'_>) {
        let k = self.bins.len();
        // Nearest bin centre; a phase just below 2π belongs to bin 0.
        let b = ((view.plate.phase_rad / TAU * k as f64).round() as usize) % k;
        self.bins[b].observe(view);
        self.pooled.observe(view);
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        crate::state::save(self)
    }

    fn restore_state(&mut self, state: &[u8]) -> Result<(), String> {
        crate::state::restore(self, state)
    }
}

impl Datasets for PhaseProfiles {
    fn datasets(&self, prefix: &str) -> Vec<Dataset> {
        let h = self.ratio(Component::Horizontal);
        let samples: Vec<f64> = self.bins.iter().map(|p| p.samples() as f64).collect();
        let mut out = vec![
            Dataset::vector(
                &join(prefix, "phase"),
                "deg",
                "centre of each phase bin (0 = upward zero crossing)",
                h.phase_deg.clone(),
            ),
            Dataset::vector(&join(prefix, "samples"), "1", "samples in each phase bin", samples),
        ];
        for (c, r) in [(Component::Horizontal, h), (Component::Vertical, self.ratio(Component::Vertical))] {
            let name = if c == Component::Horizontal { "horizontal" } else { "vertical" };
            let p = |s: &str| join(prefix, &format!("temperature_ratio_{name}{s}"));
            out.push(Dataset::vector(
                &p(""),
                "1",
                "Eq. 6 T_L/T_S in each phase bin; NaN where no height bin holds both species",
                r.per_phase,
            ));
            out.push(Dataset::scalar(
                &p("_mean"),
                "1",
                "mean of Eq. 6 over the phase bins (cycle average, §V D)",
                r.mean,
            ));
            out.push(Dataset::scalar(&p("_spread"), "1", "standard deviation of Eq. 6 over the phase bins", r.spread));
            out.push(Dataset::scalar(&p("_pooled"), "1", "Eq. 6 of the profiles pooled over all phases", r.pooled));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;
    use granseg_physics::Species;

    use super::*;
    use crate::OwnedState;

    #[test]
    fn rejects_bad_parameters_naming_the_field() {
        let e = PhaseProfiles::new(1, 15.0, 1e-4, 1e-2).unwrap_err().to_string();
        assert!(e.contains("phases") && e.contains('1'), "{e}");
        let e = PhaseProfiles::new(20, 0.0, 1e-4, 1e-2).unwrap_err().to_string();
        assert!(e.contains("frequency_hz"), "{e}");
    }

    #[test]
    fn samples_k_times_per_cycle() {
        let p = PhaseProfiles::new(20, 15.0, 1e-4, 1e-2).unwrap();
        assert_eq!(p.phases(), 20);
        match p.sampling() {
            Sampling::Interval { interval_s } => assert!((interval_s - 1.0 / 300.0).abs() < 1e-15),
            other => panic!("{other:?}"),
        }
        let r = p.ratio(Component::Horizontal);
        assert_eq!(r.phase_deg[1], 18.0);
        assert!(r.mean.is_nan() && r.per_phase.iter().all(|x| x.is_nan()));
    }

    /// One height bin, 10 large and 10 small particles with v_x = ±u: T_h = m u²/2 per species.
    fn state(phase_rad: f64, u_large: f64, u_small: f64) -> OwnedState {
        let (d, m_l, m_s) = (2e-3, 8.0, 1.0);
        let mut s = OwnedState::empty(0.1, 0.1, 1.0, true, 9.81, d, m_l);
        s.plate.phase_rad = phase_rad;
        for i in 0..20 {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            let (species, m, u) = if i < 10 { (Species::Large, m_l, u_large) } else { (Species::Small, m_s, u_small) };
            s.push(species, 0.5e-3, m, DVec3::new(0.001 * i as f64, 0.0, 0.5e-3), DVec3::new(sign * u, 0.0, 0.0));
        }
        s
    }

    #[test]
    fn eq6_per_phase_bin_then_mean_and_spread() {
        // Four bins (0°, 90°, 180°, 270°). Bin 0: T_L/T_S = 8·1/(1·1) = 8; bin 1 (phase 85°):
        // 8·1/(1·4) = 2; bins 2 and 3 stay empty. A phase just below 360° falls into bin 0.
        let mut p = PhaseProfiles::new(4, 15.0, 1e-3, 1e-2).unwrap();
        p.observe(&state(0.0, 1.0, 1.0).view());
        p.observe(&state(TAU - 1e-9, 1.0, 1.0).view());
        p.observe(&state(85f64.to_radians(), 1.0, 2.0).view());
        assert_eq!(p.bin(0).samples(), 2);
        assert_eq!(p.bin(1).samples(), 1);
        assert_eq!(p.pooled().samples(), 3);
        let r = p.ratio(Component::Horizontal);
        assert!((r.per_phase[0] - 8.0).abs() < 1e-12, "{:?}", r.per_phase);
        assert!((r.per_phase[1] - 2.0).abs() < 1e-12);
        assert!(r.per_phase[2].is_nan() && r.per_phase[3].is_nan());
        assert!((r.mean - 5.0).abs() < 1e-12);
        assert!((r.spread - 18f64.sqrt()).abs() < 1e-12);
        // Pooled: T_L = 8·1/2 (unchanged), T_S = 1·(1 + 1 + 4)/3/2 = 1: Eq. 6 gives 4.
        assert!((r.pooled - 4.0).abs() < 1e-12, "{}", r.pooled);
    }
}
