//! The sample configs of `data/samples/` (one per sample of the paper; docs/samples.md),
//! compiled in so that a figure's runs do not depend on the working directory.

use granseg_physics::RunConfig;

use crate::error::Result;

/// A sample of the paper, by its file in `data/samples/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SampleId {
    /// `typical.toml`: 128 L + 1024 S, d_L/d_S = 2 (the typical sample, §V).
    Typical,
    /// `typical_ratio1.5.toml`: one layer each, d_L/d_S = 1.5.
    TypicalRatio15,
    /// `typical_ratio3.toml`: one layer each, d_L/d_S = 3 (TC model).
    TypicalRatio3,
    /// `repro_64L_1540S.toml`: 64 L + 1536 S, d_L/d_S = 2 (Fig. 3).
    Repro,
    /// `intruder_ratio1.5.toml`: one large in 2 layers of small, d_L/d_S = 1.5.
    IntruderRatio15,
    /// `intruder_ratio2.toml`: one large in 2 layers of small, d_L/d_S = 2.
    IntruderRatio2,
    /// `intruder_ratio3.toml`: one large in 2 layers of small, d_L/d_S = 3 (TC model).
    IntruderRatio3,
    /// `volume_ratio0.25.toml`: 2 layers, V_L/V_S = 0.25.
    VolumeRatio025,
    /// `volume_ratio1.5.toml`: 2 layers, V_L/V_S = 1.5.
    VolumeRatio15,
    /// `layers4_ratio1.5.toml`: 2 + 2 layers, d_L/d_S = 1.5.
    Layers4Ratio15,
    /// `layers4_ratio3.toml`: 2 + 2 layers, d_L/d_S = 3 (TC model).
    Layers4Ratio3,
}

impl SampleId {
    /// Whether its runs with side walls are filmed by the sidewall camera (the samples of
    /// Figs. 8 and 12).
    pub fn filmed(self) -> bool {
        matches!(self, SampleId::Typical | SampleId::TypicalRatio15 | SampleId::TypicalRatio3)
    }

    /// Every sample.
    pub const ALL: [SampleId; 11] = [
        SampleId::Typical,
        SampleId::TypicalRatio15,
        SampleId::TypicalRatio3,
        SampleId::Repro,
        SampleId::IntruderRatio15,
        SampleId::IntruderRatio2,
        SampleId::IntruderRatio3,
        SampleId::VolumeRatio025,
        SampleId::VolumeRatio15,
        SampleId::Layers4Ratio15,
        SampleId::Layers4Ratio3,
    ];

    /// File name in `data/samples/`.
    pub fn file(self) -> &'static str {
        match self {
            SampleId::Typical => "typical.toml",
            SampleId::TypicalRatio15 => "typical_ratio1.5.toml",
            SampleId::TypicalRatio3 => "typical_ratio3.toml",
            SampleId::Repro => "repro_64L_1540S.toml",
            SampleId::IntruderRatio15 => "intruder_ratio1.5.toml",
            SampleId::IntruderRatio2 => "intruder_ratio2.toml",
            SampleId::IntruderRatio3 => "intruder_ratio3.toml",
            SampleId::VolumeRatio025 => "volume_ratio0.25.toml",
            SampleId::VolumeRatio15 => "volume_ratio1.5.toml",
            SampleId::Layers4Ratio15 => "layers4_ratio1.5.toml",
            SampleId::Layers4Ratio3 => "layers4_ratio3.toml",
        }
    }

    /// The config text of the file.
    pub fn toml(self) -> &'static str {
        match self {
            SampleId::Typical => include_str!("../../../data/samples/typical.toml"),
            SampleId::TypicalRatio15 => include_str!("../../../data/samples/typical_ratio1.5.toml"),
            SampleId::TypicalRatio3 => include_str!("../../../data/samples/typical_ratio3.toml"),
            SampleId::Repro => include_str!("../../../data/samples/repro_64L_1540S.toml"),
            SampleId::IntruderRatio15 => include_str!("../../../data/samples/intruder_ratio1.5.toml"),
            SampleId::IntruderRatio2 => include_str!("../../../data/samples/intruder_ratio2.toml"),
            SampleId::IntruderRatio3 => include_str!("../../../data/samples/intruder_ratio3.toml"),
            SampleId::VolumeRatio025 => include_str!("../../../data/samples/volume_ratio0.25.toml"),
            SampleId::VolumeRatio15 => include_str!("../../../data/samples/volume_ratio1.5.toml"),
            SampleId::Layers4Ratio15 => include_str!("../../../data/samples/layers4_ratio1.5.toml"),
            SampleId::Layers4Ratio3 => include_str!("../../../data/samples/layers4_ratio3.toml"),
        }
    }

    /// The parsed config of the file.
    pub fn config(self) -> Result<RunConfig> {
        Ok(RunConfig::from_toml(self.toml())?)
    }

    /// Composition of the sample: (d_L/d_S, N_L, N_S, V_L/V_S).
    pub fn composition(self) -> Result<Composition> {
        let v = self.config()?.validate()?;
        let s = v.sample;
        let ratio = s.d_large_m / s.d_small_m;
        Ok(Composition {
            diameter_ratio: ratio,
            n_large: s.n_large,
            n_small: s.n_small,
            volume_ratio: s.n_large as f64 / (s.n_small as f64) * ratio.powi(3),
        })
    }
}

/// Counts and ratios of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Composition {
    /// d_L/d_S.
    pub diameter_ratio: f64,
    /// Number of large spheres.
    pub n_large: usize,
    /// Number of small spheres.
    pub n_small: usize,
    /// Solid volume ratio V_L/V_S.
    pub volume_ratio: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_sample_parses_and_has_its_composition() {
        for s in SampleId::ALL {
            let c = s.composition().unwrap();
            assert!(c.n_large >= 1 && c.n_small > 0, "{s:?}");
        }
        let c = SampleId::Typical.composition().unwrap();
        assert_eq!((c.n_large, c.n_small), (128, 1024));
        assert!((c.volume_ratio - 1.0).abs() < 1e-12);
    }
}
