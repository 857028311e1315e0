//! `RunSpec`: one run a figure needs (sample, boundary, drive, durations, replicate), its full
//! run config, its key and its seed.
//!
//! Every run follows the paper's protocol (§IV A, §IV C): mix at 15 Hz, Γ 4.5; shake at the
//! chosen drive (`shake`, then `measure`, the last cycles, during which the observers sample);
//! reduce to Γ 0.5 for 2 cycles; stop. The observers attached depend only on the boundary and on
//! whether an MSD is asked for, so figures that use the same drive share the run.

use granseg_physics::RunConfig;
use granseg_physics::config::{Lateral, StageConfig, StageKind};

use crate::error::Result;
use crate::quality::Preset;
use crate::samples::SampleId;

/// Changes whenever the runner computes something different from the same config (the
/// most-expanded snapshot, observers outside the config, the movie's renderer and tracker): part
/// of every key, so a stale cache is never reused. Image counts are not part of a run (they are computed when figures are
/// assembled), so the counter can change without new runs.
pub const RUNNER_VERSION: &str = "granseg-figures-runner/4";

/// How the drive's strength is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Amplitude {
    /// Dimensionless acceleration Γ = (2πf)²A/g.
    Gamma(f64),
    /// Amplitude A in units of d_L.
    DLarge(f64),
}

/// One run a figure needs.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// The sample.
    pub sample: SampleId,
    /// Lateral boundary: walls or periodic.
    pub lateral: Lateral,
    /// Frequency of the shake, in Hz.
    pub frequency_hz: f64,
    /// Strength of the shake.
    pub amplitude: Amplitude,
    /// Mixing time at 15 Hz, Γ 4.5, in s.
    pub mix_s: f64,
    /// Shaking cycles, the measuring tail included.
    pub shake_cycles: u32,
    /// Measuring cycles at the end of the shake.
    pub measure_cycles: u32,
    /// Attach a mean-square-displacement observer.
    pub msd: bool,
    /// Stop stage: TC duration (s), rest threshold (m_S g d_S) and longest duration (s); `None`:
    /// the sample's, i.e. the engine's defaults. The smoke and quick presets use a coarser,
    /// bounded stop to stay fast (a stop that hits its longest duration is recorded as
    /// `came_to_rest = 0`, never hidden).
    pub stop: Option<(f64, f64, f64)>,
    /// Run the reduce stage (Γ 0.5 for 2 cycles) before the stop (the smoke preset skips it).
    pub reduce: bool,
    /// Interrupted shaking (Fig. 4, "the shaker was stopped every 30 s to take images"):
    /// `(segments, cycles)` replaces shake, measure and reduce by `segments` shakes of `cycles`
    /// cycles, each followed by a stop; a segregation observer records the bed at the end of
    /// every stop. `None`: the usual protocol.
    pub interruptions: Option<(u32, u32)>,
    /// Index of the independent run (0, 1, …); the seed derives from it.
    pub replicate: u32,
    /// Rebuild points, in s of simulated time ([`Preset::rebuild_interval_s`]).
    pub rebuild_interval_s: f64,
}

/// FNV-1a, 64 bit: a stable hash (std's hasher may change between Rust versions).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The key of a config text: 16 hex digits of FNV-1a over the runner version and the text.
pub fn key_of(config_toml: &str) -> String {
    format!("{:016x}", fnv1a(format!("{RUNNER_VERSION}\n{config_toml}").as_bytes()))
}

fn table(pairs: &[(&str, toml::Value)]) -> toml::Table {
    pairs.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect()
}

fn stages(names: &[&str]) -> toml::Value {
    toml::Value::Array(names.iter().map(|n| toml::Value::String((*n).to_owned())).collect())
}

impl RunSpec {
    /// A run of `sample` at (`frequency_hz`, `amplitude`) with the durations of `preset`.
    pub fn new(
        preset: &Preset,
        sample: SampleId,
        lateral: Lateral,
        frequency_hz: f64,
        amplitude: Amplitude,
        replicate: u32,
    ) -> RunSpec {
        RunSpec {
            sample,
            lateral,
            frequency_hz,
            amplitude,
            mix_s: preset.mix_s,
            shake_cycles: preset.shake_cycles(frequency_hz),
            measure_cycles: preset.measure_cycles(frequency_hz),
            msd: false,
            stop: match preset.quality {
                crate::Quality::Smoke => Some((1e-4, 1.0, 0.5)),
                crate::Quality::Quick => Some((1e-2, 0.1, 0.5)),
                crate::Quality::Paper => None,
            },
            reduce: preset.quality != crate::Quality::Smoke,
            interruptions: None,
            replicate,
            rebuild_interval_s: preset.rebuild_interval_s,
        }
    }

    /// The same run with its shaking interrupted by a stop every `cycles` cycles, `segments`
    /// times (the last stop ends the run).
    pub fn interrupted(mut self, segments: u32, cycles: u32) -> RunSpec {
        self.interruptions = Some((segments.max(1), cycles.max(1)));
        self
    }

    /// The same run with an MSD observer.
    pub fn with_msd(mut self) -> RunSpec {
        self.msd = true;
        self
    }

    /// The amplitude in units of d_L (from Γ with g = 9.81 m/s² and d_L of the sample).
    pub fn amplitude_d_large(&self) -> f64 {
        match self.amplitude {
            Amplitude::DLarge(a) => a,
            Amplitude::Gamma(gamma) => {
                let d_large_m = self.sample.config().map(|c| c.sample.d_large_mm * 1e-3).unwrap_or(2.38e-3);
                let omega = 2.0 * std::f64::consts::PI * self.frequency_hz;
                gamma * granseg_physics::config::GRAVITY_M_S2 / (omega * omega) / d_large_m
            }
        }
    }

    /// Γ of the drive.
    pub fn gamma(&self) -> f64 {
        match self.amplitude {
            Amplitude::Gamma(g) => g,
            Amplitude::DLarge(_) => {
                let d_large_m = self.sample.config().map(|c| c.sample.d_large_mm * 1e-3).unwrap_or(2.38e-3);
                let omega = 2.0 * std::f64::consts::PI * self.frequency_hz;
                omega * omega * self.amplitude_d_large() * d_large_m / granseg_physics::config::GRAVITY_M_S2
            }
        }
    }

    fn config_with_seed(&self, seed: u64) -> Result<RunConfig> {
        let mut c = self.sample.config()?;
        c.seed = seed;
        c.output.checkpoint_interval_s = self.rebuild_interval_s;
        c.container.lateral = self.lateral;
        let reduce_tc = c.stages.iter().find(|s| s.name == "reduce").and_then(|s| s.tc_s);
        let mut stop = c
            .stages
            .iter()
            .find(|s| s.kind == StageKind::Stop)
            .cloned()
            .unwrap_or_else(|| blank("stop", StageKind::Stop));
        if let Some((tc, rest, longest)) = self.stop {
            stop.tc_s = Some(tc);
            stop.rest_energy = Some(rest);
            stop.duration_s = Some(longest);
        }
        let shake = |name: &str, cycles: u32| {
            let mut s = blank(name, StageKind::Shake);
            s.frequency_hz = Some(self.frequency_hz);
            match self.amplitude {
                Amplitude::Gamma(g) => s.gamma = Some(g),
                Amplitude::DLarge(a) => s.amplitude_dl = Some(a),
            }
            s.cycles = Some(f64::from(cycles));
            s
        };
        let mut list = Vec::new();
        if self.mix_s > 0.0 {
            let mut mix = blank("mix", StageKind::Shake);
            mix.frequency_hz = Some(15.0);
            mix.gamma = Some(4.5);
            mix.duration_s = Some(self.mix_s);
            list.push(mix);
        }
        list.push(shake("shake", self.shake_cycles.saturating_sub(self.measure_cycles).max(1)));
        list.push(shake("measure", self.measure_cycles.max(1)));
        let mut reduce = blank("reduce", StageKind::Shake);
        reduce.frequency_hz = Some(self.frequency_hz);
        reduce.gamma = Some(0.5);
        reduce.cycles = Some(2.0);
        reduce.tc_s = reduce_tc;
        if self.reduce {
            list.push(reduce);
        }
        list.push(stop.clone());
        c.stages = list;
        if let Some((segments, cycles)) = self.interruptions {
            c.stages.truncate(usize::from(self.mix_s > 0.0));
            for k in 0..segments {
                c.stages.push(shake(&format!("shake_{k:02}"), cycles));
                c.stages.push(StageConfig { name: format!("stop_{k:02}"), ..stop.clone() });
            }
            c.observers = vec![table(&[("kind", "segregation".into()), ("at_stop_ends", true.into())])];
            return Ok(c);
        }

        let int = |v: u32| toml::Value::Integer(i64::from(v));
        let every = (self.shake_cycles / 100).max(1);
        let mut obs = vec![
            table(&[
                ("kind", "segregation".into()),
                ("phase_deg", 0.0.into()),
                ("every_cycles", int(every)),
                ("stages", stages(&["shake", "measure"])),
            ]),
            table(&[
                ("kind", "profiles".into()),
                ("name", "profiles_all".into()),
                ("samples_per_cycle", int(20)),
                ("max_height_d_large", 40.0.into()),
                ("stages", stages(&["measure"])),
            ]),
            table(&[
                ("kind", "profiles".into()),
                ("name", "profiles_phase".into()),
                ("phase_deg", 90.0.into()),
                ("max_height_d_large", 40.0.into()),
                ("stages", stages(&["measure"])),
            ]),
        ];
        if self.lateral == Lateral::Periodic {
            // Table II: Eq. 6 in 20 phase bins, averaged over the cycle (§V D).
            obs.push(table(&[
                ("kind", "phase_profiles".into()),
                ("phases", int(20)),
                ("max_height_d_large", 40.0.into()),
                ("stages", stages(&["measure"])),
            ]));
        }
        if self.lateral == Lateral::Walls {
            obs.push(table(&[
                ("kind", "sidewall_convection".into()),
                ("samples_per_cycle", int(20)),
                ("stages", stages(&["measure"])),
            ]));
            if self.sample.filmed() {
                // Figs. 8 and 12 as measured: the sidewall camera films the drive of the
                // measuring stage from its final state (the runner's `film`), the paper's 6
                // or 30 cycles, no more than the measuring stage's own cycles (at least 3: the
                // net velocity's windows span 2)
                let paper = granseg_observables::frames::default_movie_cycles(self.frequency_hz);
                let cycles = paper.min(f64::from(self.measure_cycles.max(3)));
                obs.push(table(&[
                    ("kind", "movie".into()),
                    ("cycles", cycles.into()),
                    ("search_range_small_radii", 2.0.into()),
                    ("memory", int(5)),
                    ("stages", stages(&["measure"])),
                ]));
            }
        }
        if self.msd {
            obs.push(table(&[("kind", "msd".into()), ("samples_per_cycle", int(4)), ("stages", stages(&["measure"]))]));
        }
        c.observers = obs;
        Ok(c)
    }

    /// The seed: a hash of the config without its seed and of the replicate index, so it depends
    /// on what is run, never on when or where.
    pub fn seed(&self) -> Result<u64> {
        let base = self.config_with_seed(0)?.to_toml();
        Ok(fnv1a(format!("seed\n{base}\nreplicate {}", self.replicate).as_bytes()) >> 1)
    }

    /// The complete run config.
    pub fn config(&self) -> Result<RunConfig> {
        self.config_with_seed(self.seed()?)
    }

    /// The run config as TOML text (what is run, hashed and stored).
    pub fn config_toml(&self) -> Result<String> {
        Ok(self.config()?.to_toml())
    }

    /// The key: [`key_of`] the config text.
    pub fn key(&self) -> Result<String> {
        Ok(key_of(&self.config_toml()?))
    }

    /// A short human-readable label, e.g. `typical walls 15 Hz Γ 2.5 #0`.
    pub fn label(&self) -> String {
        let lateral = match self.lateral {
            Lateral::Walls => "walls",
            Lateral::Periodic => "periodic",
            Lateral::PeriodicBox => "box",
        };
        let amp = match self.amplitude {
            Amplitude::Gamma(g) => format!("Γ {g}"),
            Amplitude::DLarge(a) => format!("A {a} d_L"),
        };
        let sample = self.sample.file().trim_end_matches(".toml");
        format!("{sample} {lateral} {} Hz {amp} #{}", self.frequency_hz, self.replicate)
    }
}

fn blank(name: &str, kind: StageKind) -> StageConfig {
    StageConfig {
        name: name.to_owned(),
        kind,
        frequency_hz: None,
        gamma: None,
        amplitude_mm: None,
        amplitude_dl: None,
        cycles: None,
        duration_s: None,
        tc_s: None,
        rest_energy: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Quality;

    fn spec(replicate: u32) -> RunSpec {
        RunSpec::new(
            &Quality::Smoke.preset(),
            SampleId::Typical,
            Lateral::Walls,
            15.0,
            Amplitude::Gamma(2.5),
            replicate,
        )
    }

    #[test]
    fn config_is_valid_and_follows_the_protocol() {
        let c = spec(0).config().unwrap();
        let v = c.validate().unwrap();
        let names: Vec<&str> = v.stages.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["mix", "shake", "measure", "stop"]);
        let quick =
            RunSpec::new(&Quality::Quick.preset(), SampleId::Typical, Lateral::Walls, 15.0, Amplitude::Gamma(2.5), 0);
        let v = quick.config().unwrap().validate().unwrap();
        assert_eq!(
            v.stages.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(),
            ["mix", "shake", "measure", "reduce", "stop"]
        );
        // walls, typical sample: segregation, two profiles, the sidewall convection and the movie
        let kinds: Vec<&str> = c.observers.iter().map(|t| t["kind"].as_str().unwrap()).collect();
        assert_eq!(kinds, ["segregation", "profiles", "profiles", "sidewall_convection", "movie"]);
        let repro = RunSpec { sample: SampleId::Repro, ..spec(0) }.config().unwrap();
        assert_eq!(repro.observers.len(), 4, "only the samples of Figs. 8 and 12 are filmed");
        let periodic = RunSpec { lateral: Lateral::Periodic, ..spec(0) }.config().unwrap();
        let kinds: Vec<&str> = periodic.observers.iter().map(|t| t["kind"].as_str().unwrap()).collect();
        assert_eq!(kinds, ["segregation", "profiles", "profiles", "phase_profiles"]);
    }

    #[test]
    fn interrupted_runs_stop_after_every_segment() {
        let c = spec(0).interrupted(3, 4).config().unwrap();
        let v = c.validate().unwrap();
        let names: Vec<&str> = v.stages.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["mix", "shake_00", "stop_00", "shake_01", "stop_01", "shake_02", "stop_02"]);
        assert!((v.stages[1].duration_s * 15.0 - 4.0).abs() < 1e-9, "{}", v.stages[1].duration_s);
        assert!(v.stages.iter().filter(|s| s.name.starts_with("stop")).all(|s| s.kind == StageKind::Stop));
        assert_eq!(c.observers.len(), 1);
        assert_ne!(spec(0).interrupted(3, 4).key().unwrap(), spec(0).key().unwrap());
    }

    #[test]
    fn keys_and_seeds_are_stable_and_distinct() {
        // the key is the hash of the config text, so any change of the run changes it
        let key = spec(0).key().unwrap();
        assert_eq!(key, key_of(&spec(0).config_toml().unwrap()));
        assert_eq!(key.len(), 16, "{key}");
        let other_drive =
            RunSpec::new(&Quality::Smoke.preset(), SampleId::Typical, Lateral::Walls, 80.0, Amplitude::Gamma(2.5), 0);
        let other_boundary = RunSpec::new(
            &Quality::Smoke.preset(),
            SampleId::Typical,
            Lateral::Periodic,
            15.0,
            Amplitude::Gamma(2.5),
            0,
        );
        let other_quality =
            RunSpec::new(&Quality::Quick.preset(), SampleId::Typical, Lateral::Walls, 15.0, Amplitude::Gamma(2.5), 0);
        for other in [other_drive, other_boundary, other_quality] {
            assert_ne!(other.key().unwrap(), key, "{}", other.label());
        }
        assert_ne!(spec(0).key().unwrap(), spec(1).key().unwrap());
        assert_ne!(spec(0).seed().unwrap(), spec(1).seed().unwrap());
        // Regression guard: the key is a pure function of the spec (FNV-1a of the config text).
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
    }

    #[test]
    fn gamma_and_amplitude_agree() {
        // 15 Hz, Γ 7 is the paper's A = 3.25 d_L; 80 Hz, Γ 20 its 0.33 d_L.
        let a = RunSpec { amplitude: Amplitude::Gamma(7.0), ..spec(0) }.amplitude_d_large();
        assert!((a - 3.25).abs() < 0.01, "{a}");
        let b = RunSpec { amplitude: Amplitude::Gamma(20.0), frequency_hz: 80.0, ..spec(0) }.amplitude_d_large();
        assert!((b - 0.33).abs() < 0.01, "{b}");
    }
}
