//! Config-attachable observer specifications: `[[observer]]` tables of a run config, e.g.
//!
//! ```toml
//! [[observer]]
//! kind = "profiles"
//! phase_deg = 90.0          # phase-resolved: one sample at this plate phase …
//! every_cycles = 1          # … every this many cycles
//! bin_width_d_large = 0.1
//!
//! [[observer]]
//! kind = "msd"
//! interval_s = 0.001        # or samples_per_cycle = 20, or phase_deg = …
//!
//! [[observer]]
//! kind = "phase_profiles"   # profiles in 20 phase bins and the phase-resolved Eq. 6
//! phases = 20
//!
//! [[observer]]
//! kind = "flow_field"       # mean velocity per species in cells of the x–z and y–z planes
//! cell_d_large = 1.0
//! max_height_d_large = 10.0
//! samples_per_cycle = 20
//! ```
//!
//! `kind = "movie"` records the last cycles of the one shaking stage it names (`stages =
//! ["measure"]`) at the frame rate of a high-speed movie, without synchronising the particles
//! (the run's trajectory is that of the same run without it), with the settings of the camera
//! and the tracker (`fps`, default 1077; `cycles`, default 6 below 40 Hz, 30 above;
//! `px_per_d_large`, default 24; `layer_width_d_large`, default 0.5; the tracker's
//! `search_range_small_radii`, default 2, and `memory`, default 5): `granseg figures` renders,
//! tracks and reduces its frames ([`crate::frames::Film`]); other runs only record them.
//!
//! `kind = "segregation"` also takes `at_stop_ends = true`: one state at the end of every stop
//! stage (the bed at rest), instead of a sampling.
//!
//! `stages = ["shake"]` limits sampling to the named stages (default: every stage).
//! Lengths are in units of d_L (field names say so). Exactly one of `phase_deg`,
//! `samples_per_cycle`, `interval_s` chooses the sampling; `samples_per_cycle = k` means an
//! interval of 1/(k f), k evenly spaced phases per cycle (uniform over phases). Unknown fields
//! are errors; [`ObserverSpec::build`] validates every value and names field and value.

use granseg_physics::config::MAX_SAMPLES;
use granseg_physics::config::StageKind;
use granseg_physics::run::planned_samples;
use granseg_physics::{Observer, Sampling, StateView, Validated};
use serde::Deserialize;

use crate::convection::SidewallConvection;
use crate::dataset::{Dataset, Datasets};
use crate::error::{Error, non_negative, positive};
use crate::flow::FlowField;
use crate::frames::Film;
use crate::msd::Msd;
use crate::phase::PhaseProfiles;
use crate::profiles::Profiles;
use crate::segregation::{HeightRule, SegregationSeries};

/// One `[[observer]]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ObserverSpec {
    /// n(z), T(z) per species ([`Profiles`]).
    Profiles(ProfilesSpec),
    /// Profiles in phase bins of the drive and the phase-resolved Eq. 6 ([`PhaseProfiles`]).
    PhaseProfiles(PhaseProfilesSpec),
    /// n_t, n_b, p and centres of mass over time ([`SegregationSeries`]).
    Segregation(SegregationSpec),
    /// Mean v_z at the side walls ([`SidewallConvection`]).
    SidewallConvection(ConvectionSpec),
    /// Mean-square displacement ([`Msd`]).
    Msd(MsdSpec),
    /// Mean velocity field per species in the x–z and y–z planes ([`FlowField`]).
    FlowField(FlowSpec),
    /// The frames of the last cycles of a stage and the settings of the movie filmed from them
    /// ([`Film`]).
    Movie(MovieSpec),
}

/// When to sample; exactly one of the three ways.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplingSpec {
    /// Fixed plate phase in degrees, 0 at the upward zero crossing, in [0, 360).
    pub phase_deg: Option<f64>,
    /// With `phase_deg`: sample every this many cycles (default 1).
    pub every_cycles: Option<u32>,
    /// This many evenly spaced samples per cycle (needs the drive frequency).
    pub samples_per_cycle: Option<u32>,
    /// A fixed interval of simulated time, in seconds.
    pub interval_s: Option<f64>,
    /// Names of the stages during which to sample (default: every stage).
    pub stages: Option<Vec<String>>,
}

/// Fields of `kind = "profiles"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfilesSpec {
    /// Dataset group name (default: the kind).
    pub name: Option<String>,
    /// Bin width in d_L (default 0.1).
    pub bin_width_d_large: Option<f64>,
    /// Top of the binned range in d_L above the floor (default: the container height).
    pub max_height_d_large: Option<f64>,
    /// Sampling.
    #[serde(flatten)]
    pub sampling: SamplingSpec,
}

/// Fields of `kind = "phase_profiles"`: `phases` samples per cycle, one per phase bin (the
/// sampling is fixed; only `stages` may be given).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseProfilesSpec {
    /// Dataset group name (default: the kind).
    pub name: Option<String>,
    /// Number of phase bins per cycle (default 20).
    pub phases: Option<u32>,
    /// Bin width in d_L (default 1: "a height interval of d_L", Fig. 9 of the paper; each phase
    /// bin holds only 1/K of the samples, so finer bins leave T(z) noisy).
    pub bin_width_d_large: Option<f64>,
    /// Top of the binned range in d_L above the floor (default: the container height).
    pub max_height_d_large: Option<f64>,
    /// Names of the stages during which to sample (default: every stage).
    pub stages: Option<Vec<String>>,
}

/// Fields of `kind = "segregation"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegregationSpec {
    /// Dataset group name (default: the kind).
    pub name: Option<String>,
    /// "Bottom" threshold above the base, in d_L (default 0.7).
    pub bottom_within_d_large: Option<f64>,
    /// "Top" threshold above the small particles' mean height, in d_L (default 0.3).
    pub top_above_small_d_large: Option<f64>,
    /// Record one state at the end of every stop stage instead of sampling (then none of
    /// `phase_deg`, `samples_per_cycle`, `interval_s` may be given).
    pub at_stop_ends: Option<bool>,
    /// Sampling.
    #[serde(flatten)]
    pub sampling: SamplingSpec,
}

/// Fields of `kind = "sidewall_convection"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvectionSpec {
    /// Dataset group name (default: the kind).
    pub name: Option<String>,
    /// Largest surface-to-wall gap of a particle in the layer, in d_L (default 0.5).
    pub layer_width_d_large: Option<f64>,
    /// Sampling.
    #[serde(flatten)]
    pub sampling: SamplingSpec,
}

/// Fields of `kind = "msd"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MsdSpec {
    /// Dataset group name (default: the kind).
    pub name: Option<String>,
    /// Lags per level (default 16).
    pub points_per_level: Option<usize>,
    /// Lag ratio between levels (default 2).
    pub base: Option<u64>,
    /// Number of levels (default 24).
    pub levels: Option<usize>,
    /// Sampling.
    #[serde(flatten)]
    pub sampling: SamplingSpec,
}

/// Fields of `kind = "flow_field"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSpec {
    /// Dataset group name (default: the kind).
    pub name: Option<String>,
    /// Side of the cells in d_L (default 1).
    pub cell_d_large: Option<f64>,
    /// Top of the range in d_L above the floor (default 10).
    pub max_height_d_large: Option<f64>,
    /// Sampling.
    #[serde(flatten)]
    pub sampling: SamplingSpec,
}

/// Fields of `kind = "movie"`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MovieSpec {
    /// Dataset group name (default: the kind).
    pub name: Option<String>,
    /// Frames per second (default 1077).
    pub fps: Option<f64>,
    /// Cycles filmed (default 6 below 40 Hz, 30 above).
    pub cycles: Option<f64>,
    /// Pixels per d_L (default 24).
    pub px_per_d_large: Option<f64>,
    /// Wall layer (surface-to-wall gap) in d_L (default 0.5).
    pub layer_width_d_large: Option<f64>,
    /// Search range of the tracker's linker, in small radii (default 2).
    pub search_range_small_radii: Option<f64>,
    /// Frames a track may miss and still be continued (default 5).
    pub memory: Option<u32>,
    /// The one shaking stage whose last cycles are filmed.
    pub stages: Option<Vec<String>>,
}

/// What a spec needs to know about the run to become an observer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuildContext {
    /// d_L, in metres.
    pub d_large_m: f64,
    /// Frequency of the drive, in Hz (needed for `samples_per_cycle`); `None` without a drive.
    pub frequency_hz: Option<f64>,
    /// Default top of the profiles' range: container height above the floor, in metres.
    pub container_height_m: f64,
    /// Duration of that same stage (the last shaking stage observed), in seconds (needed for
    /// `movie`); `None` without one.
    pub stage_duration_s: Option<f64>,
}

impl SamplingSpec {
    fn resolve(&self, context: &'static str, ctx: &BuildContext) -> Result<Sampling, Error> {
        let given = [self.phase_deg.is_some(), self.samples_per_cycle.is_some(), self.interval_s.is_some()];
        if given.iter().filter(|g| **g).count() != 1 {
            return Err(Error::Conflict {
                context,
                message: "give exactly one of `phase_deg`, `samples_per_cycle`, `interval_s`".into(),
            });
        }
        if self.every_cycles.is_some() && self.phase_deg.is_none() {
            return Err(Error::Conflict { context, message: "`every_cycles` needs `phase_deg`".into() });
        }
        if let Some(phase) = self.phase_deg {
            if !(phase.is_finite() && (0.0..360.0).contains(&phase)) {
                return Err(Error::invalid(context, "phase_deg", phase, "0 <= phase_deg < 360"));
            }
            let every = self.every_cycles.unwrap_or(1);
            if every == 0 {
                return Err(Error::invalid(context, "every_cycles", every, ">= 1"));
            }
            return Ok(Sampling::PlatePhase { phase_rad: phase.to_radians(), every_cycles: every });
        }
        if let Some(k) = self.samples_per_cycle {
            if k == 0 {
                return Err(Error::invalid(context, "samples_per_cycle", k, ">= 1"));
            }
            let f = match ctx.frequency_hz {
                Some(f) if f.is_finite() && f > 0.0 => f,
                other => {
                    return Err(Error::invalid(
                        context,
                        "samples_per_cycle",
                        format!("{k} (drive frequency {other:?})"),
                        "only with a drive of frequency > 0",
                    ));
                }
            };
            return Ok(Sampling::Interval { interval_s: 1.0 / (f * k as f64) });
        }
        let dt = self.interval_s.unwrap_or(f64::NAN);
        positive(context, "interval_s", dt)?;
        Ok(Sampling::Interval { interval_s: dt })
    }
}

impl ObserverSpec {
    /// The sampling part of the spec (`None` for `phase_profiles`, whose sampling is fixed).
    pub fn sampling(&self) -> Option<&SamplingSpec> {
        match self {
            ObserverSpec::Profiles(s) => Some(&s.sampling),
            ObserverSpec::PhaseProfiles(_) => None,
            ObserverSpec::Segregation(s) => Some(&s.sampling),
            ObserverSpec::SidewallConvection(s) => Some(&s.sampling),
            ObserverSpec::Msd(s) => Some(&s.sampling),
            ObserverSpec::FlowField(s) => Some(&s.sampling),
            ObserverSpec::Movie(_) => None,
        }
    }

    /// The stages the observer samples in (`None`: every stage).
    pub fn stages(&self) -> Option<&Vec<String>> {
        match self {
            ObserverSpec::PhaseProfiles(s) => s.stages.as_ref(),
            ObserverSpec::Movie(s) => s.stages.as_ref(),
            other => other.sampling().and_then(|s| s.stages.as_ref()),
        }
    }

    /// The kind as written in configs.
    pub fn kind(&self) -> &'static str {
        match self {
            ObserverSpec::Profiles(_) => "profiles",
            ObserverSpec::PhaseProfiles(_) => "phase_profiles",
            ObserverSpec::Segregation(_) => "segregation",
            ObserverSpec::SidewallConvection(_) => "sidewall_convection",
            ObserverSpec::Msd(_) => "msd",
            ObserverSpec::FlowField(_) => "flow_field",
            ObserverSpec::Movie(_) => "movie",
        }
    }

    /// Validate every field and build the observer.
    pub fn build(&self, ctx: &BuildContext) -> Result<BuiltObserver, Error> {
        let kind = self.kind();
        positive(kind, "d_large_m", ctx.d_large_m)?;
        let d = ctx.d_large_m;
        let (name, observer) = match self {
            ObserverSpec::Profiles(s) => {
                let sampling = s.sampling.resolve(kind, ctx)?;
                let width = positive(kind, "bin_width_d_large", s.bin_width_d_large.unwrap_or(0.1))?;
                let height = match s.max_height_d_large {
                    Some(h) => positive(kind, "max_height_d_large", h)? * d,
                    None => positive(kind, "container_height_m", ctx.container_height_m)?,
                };
                (&s.name, Inner::Profiles(Profiles::new(width * d, height, sampling)?))
            }
            ObserverSpec::PhaseProfiles(s) => {
                let phases = s.phases.unwrap_or(20);
                let f = match ctx.frequency_hz {
                    Some(f) if f.is_finite() && f > 0.0 => f,
                    other => {
                        return Err(Error::invalid(
                            kind,
                            "phases",
                            format!("{phases} (drive frequency {other:?})"),
                            "only during stages with a drive of frequency > 0",
                        ));
                    }
                };
                let width = positive(kind, "bin_width_d_large", s.bin_width_d_large.unwrap_or(1.0))?;
                let height = match s.max_height_d_large {
                    Some(h) => positive(kind, "max_height_d_large", h)? * d,
                    None => positive(kind, "container_height_m", ctx.container_height_m)?,
                };
                (&s.name, Inner::Phase(Box::new(PhaseProfiles::new(phases, f, width * d, height)?)))
            }
            ObserverSpec::Segregation(s) => {
                let sampling = if s.at_stop_ends == Some(true) {
                    let t = &s.sampling;
                    if t.phase_deg.is_some()
                        || t.samples_per_cycle.is_some()
                        || t.interval_s.is_some()
                        || t.every_cycles.is_some()
                    {
                        return Err(Error::Conflict {
                            context: kind,
                            message: "`at_stop_ends = true` takes no `phase_deg`, `every_cycles`, `samples_per_cycle` or `interval_s`".into(),
                        });
                    }
                    Sampling::StageEnds
                } else {
                    s.sampling.resolve(kind, ctx)?
                };
                let rule = HeightRule {
                    bottom_within_d_large: s.bottom_within_d_large.unwrap_or(0.7),
                    top_above_small_d_large: s.top_above_small_d_large.unwrap_or(0.3),
                };
                (&s.name, Inner::Segregation(SegregationSeries::new(rule, sampling)?))
            }
            ObserverSpec::SidewallConvection(s) => {
                let sampling = s.sampling.resolve(kind, ctx)?;
                let width = non_negative(kind, "layer_width_d_large", s.layer_width_d_large.unwrap_or(0.5))?;
                (&s.name, Inner::Convection(SidewallConvection::new(width * d, sampling)?))
            }
            ObserverSpec::Msd(s) => {
                let sampling = s.sampling.resolve(kind, ctx)?;
                let msd =
                    Msd::new(s.points_per_level.unwrap_or(16), s.base.unwrap_or(2), s.levels.unwrap_or(24), sampling)?;
                (&s.name, Inner::Msd(Box::new(msd)))
            }
            ObserverSpec::FlowField(s) => {
                let sampling = s.sampling.resolve(kind, ctx)?;
                let cell = positive(kind, "cell_d_large", s.cell_d_large.unwrap_or(1.0))?;
                let height = positive(kind, "max_height_d_large", s.max_height_d_large.unwrap_or(10.0))?;
                if height / cell > 1e4 {
                    return Err(Error::invalid(
                        kind,
                        "max_height_d_large",
                        height,
                        "at most 10^4 cells of `cell_d_large` in height",
                    ));
                }
                (&s.name, Inner::Flow(Box::new(FlowField::new(cell * d, height * d, sampling)?)))
            }
            ObserverSpec::Movie(s) => {
                let stage = match s.stages.as_deref() {
                    Some([one]) => one.clone(),
                    other => {
                        return Err(Error::invalid(
                            kind,
                            "stages",
                            format!("{other:?}"),
                            "exactly one stage name (the shaking stage filmed)",
                        ));
                    }
                };
                let f = match ctx.frequency_hz {
                    Some(f) if f.is_finite() && f > 0.0 => f,
                    other => {
                        return Err(Error::invalid(
                            kind,
                            "stages",
                            format!("[{stage:?}] (drive frequency {other:?})"),
                            "a shaking stage (frequency > 0)",
                        ));
                    }
                };
                let fps = s.fps.unwrap_or(crate::frames::DEFAULT_MOVIE_FPS);
                if !(fps.is_finite() && fps > 0.0 && fps <= 1e6) {
                    return Err(Error::invalid(kind, "fps", fps, "in (0, 1e6]"));
                }
                let cycles = s.cycles.unwrap_or_else(|| crate::frames::default_movie_cycles(f));
                if !(cycles.is_finite() && cycles > 0.0 && cycles / f * fps <= 20_000.0) {
                    return Err(Error::invalid(kind, "cycles", cycles, "> 0 and at most 20000 frames at `fps`"));
                }
                let px = s.px_per_d_large.unwrap_or(24.0);
                if !(px.is_finite() && (4.0..=200.0).contains(&px)) {
                    return Err(Error::invalid(kind, "px_per_d_large", px, "in [4, 200]"));
                }
                let w = s.layer_width_d_large.unwrap_or(0.5);
                if !(0.0..=crate::frames::MAX_MOVIE_LAYER_WIDTH_D_LARGE).contains(&w) {
                    return Err(Error::invalid(kind, "layer_width_d_large", w, "in [0, 5]"));
                }
                let sr = s.search_range_small_radii.unwrap_or(2.0);
                if !(sr.is_finite() && sr > 0.0 && sr <= 4.0) {
                    return Err(Error::invalid(kind, "search_range_small_radii", sr, "in (0, 4]"));
                }
                let memory = s.memory.unwrap_or(5);
                if memory > 10 {
                    return Err(Error::invalid(kind, "memory", memory, "at most 10 frames"));
                }
                let duration = ctx.stage_duration_s.unwrap_or(f64::NAN);
                let mut film = Film::new(&stage, f, duration, fps, cycles, px, w * d)?;
                film.search_range_small_radii = sr;
                film.memory = memory;
                (&s.name, Inner::Film(Box::new(film)))
            }
        };
        let name = name.clone().unwrap_or_else(|| kind.to_owned());
        // an HDF5 group's name: not `.` or `..`, no '/' (the path separator), no NUL
        if name.is_empty() || name == "." || name == ".." || name.contains(['/', '\0']) {
            return Err(Error::invalid(
                kind,
                "name",
                format!("{name:?}"),
                "non-empty, not \".\" or \"..\", without '/' or NUL",
            ));
        }
        let stages = self.stages().cloned();
        if let Some(list) = &stages
            && list.is_empty()
        {
            return Err(Error::invalid(
                kind,
                "stages",
                "[]",
                "at least one stage name (or leave it out for every stage)",
            ));
        }
        Ok(BuiltObserver { name, inner: observer, stages })
    }
}

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
enum Inner {
    Profiles(Profiles),
    Phase(Box<PhaseProfiles>),
    Segregation(SegregationSeries),
    Convection(SidewallConvection),
    Msd(Box<Msd>),
    Flow(Box<FlowField>),
    Film(Box<Film>),
}

/// An observer built from a spec: observes, and reports datasets under its name.
#[derive(Debug)]
pub struct BuiltObserver {
    name: String,
    inner: Inner,
    stages: Option<Vec<String>>,
}

impl BuiltObserver {
    /// The dataset group name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The results under the observer's name.
    pub fn results(&self) -> Vec<Dataset> {
        self.datasets(&self.name)
    }

    /// The movie's frames and settings, if this is a `movie` observer.
    pub fn film(&self) -> Option<&Film> {
        match &self.inner {
            Inner::Film(f) => Some(f),
            _ => None,
        }
    }
}

impl Observer for BuiltObserver {
    fn sampling(&self) -> Sampling {
        match &self.inner {
            Inner::Profiles(o) => o.sampling(),
            Inner::Phase(o) => o.sampling(),
            Inner::Segregation(o) => o.sampling(),
            Inner::Convection(o) => o.sampling(),
            Inner::Msd(o) => o.sampling(),
            Inner::Flow(o) => o.sampling(),
            Inner::Film(o) => o.sampling(),
        }
    }

    fn observes_stage(&self, stage: &str) -> bool {
        self.stages.as_ref().is_none_or(|list| list.iter().any(|s| s == stage))
    }

    fn synchronises(&self) -> bool {
        match &self.inner {
            Inner::Film(o) => o.synchronises(),
            _ => true,
        }
    }

    fn stage_ended(&mut self, stage: &str, kind: StageKind, view: &StateView<'_>) {
        match &mut self.inner {
            Inner::Profiles(o) => o.stage_ended(stage, kind, view),
            Inner::Phase(o) => o.stage_ended(stage, kind, view),
            Inner::Segregation(o) => o.stage_ended(stage, kind, view),
            Inner::Convection(o) => o.stage_ended(stage, kind, view),
            Inner::Msd(o) => o.stage_ended(stage, kind, view),
            Inner::Flow(o) => o.stage_ended(stage, kind, view),
            Inner::Film(o) => o.stage_ended(stage, kind, view),
        }
    }

    fn observe(&mut self, view: &StateView<'_>) {
        match &mut self.inner {
            Inner::Profiles(o) => o.observe(view),
            Inner::Phase(o) => o.observe(view),
            Inner::Segregation(o) => o.observe(view),
            Inner::Convection(o) => o.observe(view),
            Inner::Msd(o) => o.observe(view),
            Inner::Flow(o) => o.observe(view),
            Inner::Film(o) => o.observe(view),
        }
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        crate::state::save(&self.inner)
    }

    fn restore_state(&mut self, state: &[u8]) -> Result<(), String> {
        let before = std::mem::discriminant(&self.inner);
        let mut inner = self.inner.clone();
        crate::state::restore(&mut inner, state)?;
        if std::mem::discriminant(&inner) != before {
            return Err(format!("the saved state of {:?} is of another observer kind", self.name));
        }
        self.inner = inner;
        Ok(())
    }
}

impl Datasets for BuiltObserver {
    fn datasets(&self, prefix: &str) -> Vec<Dataset> {
        match &self.inner {
            Inner::Profiles(o) => o.datasets(prefix),
            Inner::Phase(o) => o.datasets(prefix),
            Inner::Segregation(o) => o.datasets(prefix),
            Inner::Convection(o) => o.datasets(prefix),
            Inner::Msd(o) => o.datasets(prefix),
            Inner::Flow(o) => o.datasets(prefix),
            Inner::Film(o) => o.datasets(prefix),
        }
    }
}

/// Build the observers of a run config's `[[observer]]` tables (kept opaque by the physics crate
/// in `RunConfig::observers`): parse each, check that the stages it names exist and that names are
/// distinct, and give it the drive frequency of the last shaking stage it observes.
pub fn build_all(tables: &[toml::Table], validated: &Validated) -> Result<Vec<BuiltObserver>, Error> {
    let mut built: Vec<BuiltObserver> = Vec::with_capacity(tables.len());
    for (index, table) in tables.iter().enumerate() {
        let fail = |detail: String| Error::Table { index, detail };
        let spec: ObserverSpec = toml::Value::Table(table.clone())
            .try_into()
            .map_err(|e: toml::de::Error| fail(format!(": {}", e.to_string().trim().replace('\n', " "))))?;
        let stages = spec.stages().cloned();
        for name in stages.iter().flatten() {
            if !validated.stages.iter().any(|s| &s.name == name) {
                return Err(fail(format!(".stages: no stage is named {name:?}")));
            }
        }
        let last_shaking = validated
            .stages
            .iter()
            .filter(|s| s.kind == StageKind::Shake && s.frequency_hz > 0.0)
            .rfind(|s| stages.as_ref().is_none_or(|list| list.contains(&s.name)));
        let ctx = BuildContext {
            d_large_m: validated.sample.d_large_m,
            frequency_hz: last_shaking.map(|s| s.frequency_hz),
            container_height_m: validated.setup.height_m + validated.setup.max_amplitude_m,
            stage_duration_s: last_shaking.map(|s| s.duration_s),
        };
        let observer = spec.build(&ctx).map_err(|e| fail(format!(": {e}")))?;
        let samples = planned_samples(validated, observer.sampling(), &|stage| observer.observes_stage(stage));
        if samples.is_nan() || samples > MAX_SAMPLES {
            let given = spec.sampling().map(|s| (s.interval_s, s.samples_per_cycle, s.phase_deg));
            let key = match given {
                Some((Some(dt), _, _)) => format!("interval_s = {}", granseg_physics::config::show(dt)),
                Some((_, Some(k), _)) => format!("samples_per_cycle = {k}"),
                Some((_, _, Some(_))) => "every_cycles".to_string(),
                _ => match &spec {
                    ObserverSpec::PhaseProfiles(p) => format!("phases = {}", p.phases.unwrap_or(20)),
                    _ => "sampling".to_string(),
                },
            };
            return Err(fail(format!(
                ".{key}: would take {samples:.3e} samples over the stages it observes; at most {MAX_SAMPLES:e} are allowed"
            )));
        }
        if built.iter().any(|o| o.name() == observer.name()) {
            return Err(fail(format!(
                ".name: {:?} is used twice (give each observer a distinct name)",
                observer.name()
            )));
        }
        built.push(observer);
    }
    Ok(built)
}
