//! Quality presets: how long each run shakes and how many runs make a point.
//!
//! Durations are given at 15 Hz and 80 Hz (the paper's two frequencies) and interpolated in
//! log f between them, so every figure that asks for the same drive gets the same run.

use std::str::FromStr;

use crate::error::Error;

/// The three presets of `cargo xtask figures --quality` (with the `clap` feature, a
/// `clap::ValueEnum` whose values are the preset names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Quality {
    /// Every figure end to end in a few minutes on 2 cores (CI).
    Smoke,
    /// Curves with the paper's shape in about half an hour on 2 cores (the default).
    Quick,
    /// The paper's cycle counts (1000 at 15 Hz, 40,000 at 80 Hz) and 10 runs per point.
    Paper,
}

impl Quality {
    /// All presets.
    pub const ALL: [Quality; 3] = [Quality::Smoke, Quality::Quick, Quality::Paper];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Quality::Smoke => "smoke",
            Quality::Quick => "quick",
            Quality::Paper => "paper",
        }
    }

    /// The preset's parameters.
    pub fn preset(self) -> Preset {
        match self {
            Quality::Smoke => Preset {
                quality: self,
                mix_s: 0.2,
                shake_cycles: [6, 24],
                measure_cycles: [3, 12],
                runs_per_point: 1,
                full_sweeps: false,
                rebuild_interval_s: 0.1,
            },
            Quality::Quick => Preset {
                quality: self,
                mix_s: 2.0,
                shake_cycles: [60, 240],
                measure_cycles: [20, 80],
                runs_per_point: 2,
                full_sweeps: false,
                rebuild_interval_s: 0.2,
            },
            Quality::Paper => Preset {
                quality: self,
                mix_s: 30.0,
                shake_cycles: [1000, 40_000],
                measure_cycles: [434, 1200],
                runs_per_point: 10,
                full_sweeps: true,
                rebuild_interval_s: 0.2,
            },
        }
    }
}

impl FromStr for Quality {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        Quality::ALL.into_iter().find(|q| q.name() == s).ok_or_else(|| Error::UnknownQuality(s.to_owned()))
    }
}

impl std::fmt::Display for Quality {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Parameters of a preset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preset {
    /// The preset.
    pub quality: Quality,
    /// Mixing stage (15 Hz, Γ 4.5) before the shake, in s (the paper: 30 s).
    pub mix_s: f64,
    /// Shaking cycles (the measuring tail included) at 15 Hz and at 80 Hz.
    pub shake_cycles: [u32; 2],
    /// Cycles at the end of the shake during which the observers sample (profiles,
    /// convection, MSD, the most expanded state), at 15 Hz and at 80 Hz.
    pub measure_cycles: [u32; 2],
    /// Independent runs (seeds) per point.
    pub runs_per_point: u32,
    /// Use the paper's full sweeps of Γ and A (otherwise fewer points).
    pub full_sweeps: bool,
    /// The rebuild points of every run (where a checkpoint may be taken), in s of simulated time,
    /// rounded up to the plate's next upward zero crossing; fixed by the config, so trajectories
    /// do not depend on when checkpoints were written. A rebuild costs about one event per
    /// particle (callgrind: +1.1 % instructions per event at 0.1 s for the typical sample at 80 Hz,
    /// Γ 20): 0.2 s for the long presets (seconds of work for most samples, under two minutes
    /// for the densest, the four-layer ratio-3 bed at 2.4 × 10⁸ events per simulated second), 0.1 s
    /// for the smoke preset, whose stages are 0.2 s long.
    pub rebuild_interval_s: f64,
}

fn interpolate(values: [u32; 2], frequency_hz: f64) -> u32 {
    let t = ((frequency_hz / 15.0).ln() / (80.0f64 / 15.0).ln()).clamp(0.0, 1.0);
    let (a, b) = (f64::from(values[0]).ln(), f64::from(values[1]).ln());
    (a + t * (b - a)).exp().round().max(1.0) as u32
}

impl Preset {
    /// Shaking cycles at `frequency_hz`, the measuring tail included.
    pub fn shake_cycles(&self, frequency_hz: f64) -> u32 {
        interpolate(self.shake_cycles, frequency_hz).max(self.measure_cycles(frequency_hz) + 1)
    }

    /// Measuring cycles at `frequency_hz`.
    pub fn measure_cycles(&self, frequency_hz: f64) -> u32 {
        interpolate(self.measure_cycles, frequency_hz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_preset_has_the_papers_cycle_counts() {
        let p = Quality::Paper.preset();
        assert_eq!(p.shake_cycles(15.0), 1000);
        assert_eq!(p.shake_cycles(80.0), 40_000);
        assert_eq!(p.runs_per_point, 10);
    }

    #[test]
    fn names_round_trip() {
        for q in Quality::ALL {
            assert_eq!(q.name().parse::<Quality>().unwrap(), q);
        }
        assert!("fast".parse::<Quality>().is_err());
    }
}
