//! The typed run configuration (TOML, units in the field names) and its validation.
//!
//! Parsing is `serde` with unknown fields rejected; [`RunConfig::validate`] then checks every
//! value and names the field, the value and what is allowed. Nothing here reads files: callers
//! pass the TOML text.
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "a limit written `!(x <= MAX)` rejects NaN as well, which `x > MAX` would let through"
)]

use serde::{Deserialize, Serialize};

pub use crate::boundary::Lateral;
use crate::collision::Surface;
use crate::engine::Setup;
use crate::error::ConfigError;
pub use crate::stage::StageKind;

/// Packing fraction of the random loose placement in a tube (the bed then settles under
/// gravity): a config whose spheres need more room than that is refused, and `init` places them
/// at it.
pub const PLACEMENT_PACKING: f64 = 0.25;

/// Diameter of the large spheres in the paper, in mm.
pub const D_LARGE_MM: f64 = 2.38;
/// Density of brass 260, in g/cm³.
pub const DENSITY_G_CM3: f64 = 8.4;
/// Side of the paper's square tube, in mm.
pub const TUBE_WIDTH_MM: f64 = 25.0;
/// Length of the paper's tube, in mm.
pub const TUBE_HEIGHT_MM: f64 = 360.0;
/// Gravitational acceleration, in m/s².
pub const GRAVITY_M_S2: f64 = 9.81;
/// TC duration of a stop stage unless set, in s (docs/physics.md, "The stop").
pub const STOP_TC_S: f64 = 1e-3;
/// Rest criterion of a stop stage unless set: kinetic energy per particle in m_S g d_S.
pub const STOP_REST_ENERGY: f64 = 1e-2;

/// Most particles a run may have (both species together).
pub const MAX_PARTICLES: usize = 2_000_000;
/// Most cells the engine's fine cell grid may have (cells ≥ d_S over the tube and the plate's
/// travel): it bounds the container in units of the small diameter.
pub const MAX_CELLS: f64 = 5e7;
/// Most samples a time series or an observer may take in one run (estimated from the stage
/// durations before the first event): 10⁷ samples of the energy series hold 800 MB.
pub const MAX_SAMPLES: f64 = 1e7;
/// Most engine rebuilds (checkpoint times, `output.checkpoint_interval_s`) in one run; without a
/// drive (a stop stage, a periodic box) a checkpoint time is not rounded to a whole cycle.
pub const MAX_REBUILDS: f64 = 1e6;
/// Highest drive frequency, in Hz.
pub const MAX_FREQUENCY_HZ: f64 = 1e4;
/// Highest dimensionless peak acceleration Γ = (2πf)²A/g of a shaking stage.
pub const MAX_GAMMA: f64 = 1e3;
/// Longest simulated duration of one stage, in s.
pub const MAX_STAGE_S: f64 = 1e6;
/// Below this Γ the plate counts as still: a shaking stage with such a drive and inelastic
/// collisions needs the TC model (`tc_s` > 0), or the bed resting on it collapses.
pub const STILL_GAMMA: f64 = 1e-6;

/// A whole run: the sample, the container, the contact model and the stages.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Master seed of the run (initial placement and every other random choice).
    pub seed: u64,
    /// The particles.
    pub sample: SampleConfig,
    /// The container.
    #[serde(default)]
    pub container: ContainerConfig,
    /// The contact model.
    #[serde(default)]
    pub collisions: CollisionConfig,
    /// Engine options.
    #[serde(default)]
    pub engine: EngineConfig,
    /// Output options.
    #[serde(default)]
    pub output: OutputConfig,
    /// The stages, run in order.
    #[serde(rename = "stage")]
    pub stages: Vec<StageConfig>,
    /// `[[observer]]` tables, kept as TOML here and interpreted by the observables crate
    /// (the physics crate knows no observer kinds).
    #[serde(default, rename = "observer", skip_serializing_if = "Vec::is_empty")]
    pub observers: Vec<toml::Table>,
}

/// The particles: sizes, material and how many of each species.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleConfig {
    /// Diameter of the large spheres, in mm.
    #[serde(default = "default_d_large")]
    pub d_large_mm: f64,
    /// Diameter of the small spheres, in mm.
    pub d_small_mm: f64,
    /// Density of both species, in g/cm³.
    #[serde(default = "default_density")]
    pub density_g_cm3: f64,
    /// Number of large spheres (or give `layers_large`).
    pub n_large: Option<u32>,
    /// Number of small spheres (or give `layers_small`).
    pub n_small: Option<u32>,
    /// Solid volume of the large spheres as a number of layers (the paper, §IV A: one layer is the
    /// volume of 128 spheres of 2.38 mm in a 25 mm × 25 mm tube, scaled with the tube area).
    pub layers_large: Option<f64>,
    /// Solid volume of the small spheres as a number of layers.
    pub layers_small: Option<f64>,
    /// Standard deviation of each initial velocity component, in m/s (default: 0 in a tube,
    /// 1 m/s in a periodic box).
    pub initial_speed_m_s: Option<f64>,
}

fn default_d_large() -> f64 {
    D_LARGE_MM
}
fn default_density() -> f64 {
    DENSITY_G_CM3
}

/// The container.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContainerConfig {
    /// Side of the square tube, in mm.
    #[serde(default = "default_width")]
    pub width_mm: f64,
    /// Height of the lid above the plate's rest position, in mm.
    #[serde(default = "default_height")]
    pub height_mm: f64,
    /// Lateral boundary.
    #[serde(default = "default_lateral")]
    pub lateral: Lateral,
    /// Gravitational acceleration, in m/s².
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: f64,
}

fn default_width() -> f64 {
    TUBE_WIDTH_MM
}
fn default_height() -> f64 {
    TUBE_HEIGHT_MM
}
fn default_lateral() -> Lateral {
    Lateral::Walls
}
fn default_gravity() -> f64 {
    GRAVITY_M_S2
}

impl Default for ContainerConfig {
    fn default() -> Self {
        ContainerConfig {
            width_mm: TUBE_WIDTH_MM,
            height_mm: TUBE_HEIGHT_MM,
            lateral: Lateral::Walls,
            gravity_m_s2: GRAVITY_M_S2,
        }
    }
}

/// The contact model (Walton 1993 with the paper's fitted constants as defaults, §IV C).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollisionConfig {
    /// Normal restitution e, particle–particle.
    pub e_normal: f64,
    /// Friction μ, particle–particle.
    pub mu: f64,
    /// Minimum tangential restitution β_p, particle–particle.
    pub beta_particle: f64,
    /// Normal restitution e, particle–wall (side walls, plate, lid).
    pub e_normal_wall: f64,
    /// Friction μ, particle–wall.
    pub mu_wall: f64,
    /// Minimum tangential restitution β_w, particle–wall.
    pub beta_wall: f64,
    /// Friction μ of the plate alone (default: `mu_wall`, the same surface as the side walls).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mu_plate: Option<f64>,
    /// Minimum tangential restitution β of the plate alone (default: `beta_wall`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beta_plate: Option<f64>,
    /// Use the velocity-dependent restitution of Bizon et al. (1998).
    pub velocity_dependent: bool,
    /// TC model duration t_c in s (Luding & McNamara 1998); 0 is off.
    pub tc_s: f64,
}

impl Default for CollisionConfig {
    fn default() -> Self {
        CollisionConfig {
            e_normal: 0.78,
            mu: 0.3,
            beta_particle: 0.5,
            e_normal_wall: 0.78,
            mu_wall: 0.3,
            beta_wall: 0.9,
            mu_plate: None,
            beta_plate: None,
            velocity_dependent: true,
            tc_s: 0.0,
        }
    }
}

/// Engine options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineConfig {
    /// Resting-contact threshold at the plate, in m/s (docs/physics.md).
    pub rest_speed_m_s: f64,
    /// Check for overlaps after every event.
    pub paranoid: bool,
}

impl Default for EngineConfig {
    fn default() -> Self {
        EngineConfig { rest_speed_m_s: 1e-3, paranoid: false }
    }
}

/// Output options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Interval of the kinetic-energy and event-count time series, in s.
    pub series_interval_s: f64,
    /// Interval between checkpoints, in s of simulated time (rounded up to the next upward zero
    /// crossing of the plate). The engine is rebuilt at these times whether or not a checkpoint
    /// file is written, so a resumed run gives the same bytes as one that never stopped.
    pub checkpoint_interval_s: f64,
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig { series_interval_s: 0.01, checkpoint_interval_s: 10.0 }
    }
}

/// One stage of the protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageConfig {
    /// Name, used in the stage log.
    pub name: String,
    /// Shake or stop.
    #[serde(default)]
    pub kind: StageKind,
    /// Frequency f, in Hz (shake).
    pub frequency_hz: Option<f64>,
    /// Dimensionless acceleration Γ = (2πf)²A/g (shake; or give an amplitude).
    pub gamma: Option<f64>,
    /// Amplitude A, in mm.
    pub amplitude_mm: Option<f64>,
    /// Amplitude A in units of d_L.
    pub amplitude_dl: Option<f64>,
    /// Duration in plate cycles.
    pub cycles: Option<f64>,
    /// Duration in seconds (for a stop: the longest it may take).
    pub duration_s: Option<f64>,
    /// TC duration for this stage, in s (default: the collision model's; for a stop
    /// [`STOP_TC_S`]).
    pub tc_s: Option<f64>,
    /// Stop: ends when the kinetic energy per particle is below this many m_S g d_S (default
    /// [`STOP_REST_ENERGY`] = 1e-2: a sphere with that energy hops 0.01 d_S high, far below the
    /// 0.3 d_L the height rule resolves).
    pub rest_energy: Option<f64>,
}

/// A validated stage in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Stage {
    /// Name.
    pub name: String,
    /// Shake or stop.
    pub kind: StageKind,
    /// Frequency, in Hz (0 for a stop).
    pub frequency_hz: f64,
    /// Amplitude, in m (0 for a stop).
    pub amplitude_m: f64,
    /// Duration (the longest, for a stop), in s.
    pub duration_s: f64,
    /// TC duration, in s (0: off).
    pub tc_s: f64,
    /// Stop criterion: kinetic energy per particle, in J (0 for a shake).
    pub rest_energy_j: f64,
}

/// The sample as particle counts and sizes, in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Number of large spheres.
    pub n_large: usize,
    /// Number of small spheres.
    pub n_small: usize,
    /// Large diameter, in m.
    pub d_large_m: f64,
    /// Small diameter, in m.
    pub d_small_m: f64,
    /// Density, in kg/m³.
    pub density_kg_m3: f64,
    /// Standard deviation of each initial velocity component, in m/s.
    pub initial_speed_m_s: f64,
}

impl Sample {
    /// Mass of a sphere of diameter `d` (m), in kg: ρπd³/6.
    pub fn mass(&self, d: f64) -> f64 {
        self.density_kg_m3 * std::f64::consts::PI * d * d * d / 6.0
    }
}

/// Solid volume of one layer in a tube of side `width_m`, in m³: the volume of 128 spheres of
/// 2.38 mm in 25 mm × 25 mm (the paper, §IV A), scaled with the cross-section.
pub fn layer_volume_m3(width_m: f64) -> f64 {
    let d = D_LARGE_MM * 1e-3;
    let w = TUBE_WIDTH_MM * 1e-3;
    128.0 * std::f64::consts::PI * d * d * d / 6.0 * (width_m / w).powi(2)
}

/// A config value as an error message shows it: as written for ordinary magnitudes, in
/// scientific notation for very large or small ones (`1e300`, not 301 digits).
pub fn show(value: f64) -> String {
    if value != 0.0 && value.is_finite() && !(1e-4..1e7).contains(&value.abs()) {
        format!("{value:e}")
    } else {
        value.to_string()
    }
}

fn range(field: String, value: f64, ok: bool, allowed: &str) -> Result<(), ConfigError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange { field, value: show(value), allowed: allowed.to_string() })
    }
}

impl RunConfig {
    /// Parse TOML text (no validation beyond the types; see [`RunConfig::validate`]).
    pub fn from_toml(text: &str) -> Result<RunConfig, ConfigError> {
        toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string().trim_end().replace('\n', " ")))
    }

    /// Parse and validate.
    pub fn parse(text: &str) -> Result<(RunConfig, Validated), ConfigError> {
        let config = RunConfig::from_toml(text)?;
        let validated = config.validate()?;
        Ok((config, validated))
    }

    /// The configuration as TOML text (stored with every run file).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a RunConfig always serialises")
    }

    /// Check every value and convert to SI.
    pub fn validate(&self) -> Result<Validated, ConfigError> {
        let s = &self.sample;
        range("sample.d_large_mm".into(), s.d_large_mm, s.d_large_mm > 0.0, "must be > 0")?;
        range(
            "sample.d_small_mm".into(),
            s.d_small_mm,
            s.d_small_mm > 0.0 && s.d_small_mm <= s.d_large_mm,
            "must be > 0 and ≤ sample.d_large_mm",
        )?;
        range("sample.density_g_cm3".into(), s.density_g_cm3, s.density_g_cm3 > 0.0, "must be > 0")?;
        let c = &self.container;
        range("container.width_mm".into(), c.width_mm, c.width_mm > 0.0, "must be > 0")?;
        range("container.height_mm".into(), c.height_mm, c.height_mm > 0.0, "must be > 0")?;
        range("container.gravity_m_s2".into(), c.gravity_m_s2, c.gravity_m_s2 >= 0.0, "must be ≥ 0")?;
        if c.lateral != Lateral::PeriodicBox && c.gravity_m_s2 == 0.0 {
            return Err(ConfigError::OutOfRange {
                field: "container.gravity_m_s2".into(),
                value: "0".into(),
                allowed: "must be > 0 for a tube (use lateral = \"periodic_box\" for no gravity)".into(),
            });
        }
        let width_m = c.width_mm * 1e-3;
        let count = |n: Option<u32>, layers: Option<f64>, d_mm: f64, name: &str| -> Result<usize, ConfigError> {
            match (n, layers) {
                (Some(n), None) => Ok(n as usize),
                (None, Some(l)) => {
                    range(format!("sample.layers_{name}"), l, l >= 0.0, "must be ≥ 0")?;
                    let d = d_mm * 1e-3;
                    let v = std::f64::consts::PI * d * d * d / 6.0;
                    let n = (l * layer_volume_m3(width_m) / v).round();
                    if !(n <= MAX_PARTICLES as f64) {
                        return Err(ConfigError::OutOfRange {
                            field: format!("sample.layers_{name}"),
                            value: show(l),
                            allowed: format!(
                                "gives {n:.3e} spheres of d_{name}_mm = {} in a {} mm tube; at most {MAX_PARTICLES} particles are allowed",
                                show(d_mm),
                                c.width_mm
                            ),
                        });
                    }
                    Ok(n as usize)
                }
                (Some(_), Some(_)) => Err(ConfigError::Conflict {
                    field: format!("sample.n_{name}"),
                    problem: format!("give either n_{name} or layers_{name}, not both"),
                }),
                (None, None) => Err(ConfigError::Conflict {
                    field: format!("sample.n_{name}"),
                    problem: format!("missing: give n_{name} or layers_{name}"),
                }),
            }
        };
        let sample = Sample {
            n_large: count(s.n_large, s.layers_large, s.d_large_mm, "large")?,
            n_small: count(s.n_small, s.layers_small, s.d_small_mm, "small")?,
            d_large_m: s.d_large_mm * 1e-3,
            d_small_m: s.d_small_mm * 1e-3,
            density_kg_m3: s.density_g_cm3 * 1e3,
            initial_speed_m_s: s.initial_speed_m_s.unwrap_or(if c.lateral == Lateral::PeriodicBox { 1.0 } else { 0.0 }),
        };
        range(
            "sample.initial_speed_m_s".into(),
            sample.initial_speed_m_s,
            sample.initial_speed_m_s >= 0.0,
            "must be ≥ 0",
        )?;
        if sample.n_large + sample.n_small == 0 {
            return Err(ConfigError::Conflict { field: "sample".into(), problem: "no particles".into() });
        }
        if sample.n_large + sample.n_small > MAX_PARTICLES {
            let field = if s.n_small.is_some() { "sample.n_small" } else { "sample.n_large" };
            return Err(ConfigError::Conflict {
                field: field.into(),
                problem: format!(
                    "{} large + {} small particles; at most {MAX_PARTICLES} are allowed",
                    sample.n_large, sample.n_small
                ),
            });
        }
        let k = &self.collisions;
        for (name, v) in [("e_normal", k.e_normal), ("e_normal_wall", k.e_normal_wall)] {
            range(format!("collisions.{name}"), v, (0.0..=1.0).contains(&v), "must be in [0, 1]")?;
        }
        let (mu_plate, beta_plate) = (k.mu_plate.unwrap_or(k.mu_wall), k.beta_plate.unwrap_or(k.beta_wall));
        for (name, v) in [("mu", k.mu), ("mu_wall", k.mu_wall), ("mu_plate", mu_plate)] {
            range(format!("collisions.{name}"), v, v >= 0.0, "must be ≥ 0")?;
        }
        for (name, v) in [("beta_particle", k.beta_particle), ("beta_wall", k.beta_wall), ("beta_plate", beta_plate)] {
            range(format!("collisions.{name}"), v, (-1.0..=1.0).contains(&v), "must be in [−1, 1]")?;
        }
        range("collisions.tc_s".into(), k.tc_s, k.tc_s >= 0.0, "must be ≥ 0 (0 is off)")?;
        let e = &self.engine;
        range("engine.rest_speed_m_s".into(), e.rest_speed_m_s, e.rest_speed_m_s > 0.0, "must be > 0")?;
        range(
            "output.series_interval_s".into(),
            self.output.series_interval_s,
            self.output.series_interval_s > 0.0,
            "must be > 0",
        )?;
        let cp = self.output.checkpoint_interval_s;
        range("output.checkpoint_interval_s".into(), cp, cp > 0.0, "must be > 0")?;

        if self.stages.is_empty() {
            return Err(ConfigError::Conflict {
                field: "stage".into(),
                problem: "at least one [[stage]] is needed".into(),
            });
        }
        let gravity = if c.lateral == Lateral::PeriodicBox { 0.0 } else { c.gravity_m_s2 };
        let mut stages = Vec::with_capacity(self.stages.len());
        for (n, st) in self.stages.iter().enumerate() {
            stages.push(self.validate_stage(n, st, &sample, gravity)?);
        }
        let max_amplitude_m = stages.iter().map(|s| s.amplitude_m).fold(0.0, f64::max);
        if c.lateral != Lateral::PeriodicBox && max_amplitude_m * 2.0 >= c.height_mm * 1e-3 {
            let n = stages.iter().position(|s| s.amplitude_m == max_amplitude_m).unwrap_or(0);
            let (key, value) = drive_key(&self.stages[n]);
            return Err(ConfigError::OutOfRange {
                field: format!("stage[{n}].{key}"),
                value: show(value),
                allowed: format!(
                    "gives a plate amplitude of {:.4} mm; twice the amplitude must be less than container.height_mm = {}",
                    max_amplitude_m * 1e3,
                    c.height_mm
                ),
            });
        }
        let setup = Setup {
            width_m,
            height_m: c.height_mm * 1e-3,
            boundary: c.lateral,
            gravity_m_s2: gravity,
            particle: Surface { e_normal: k.e_normal, mu: k.mu, beta: k.beta_particle },
            wall: Surface { e_normal: k.e_normal_wall, mu: k.mu_wall, beta: k.beta_wall },
            plate: Surface { e_normal: k.e_normal_wall, mu: mu_plate, beta: beta_plate },
            velocity_dependent: k.velocity_dependent && gravity > 0.0,
            tc_s: k.tc_s,
            rest_speed_m_s: e.rest_speed_m_s,
            max_amplitude_m,
            paranoid: e.paranoid,
        };
        if setup.boundary != Lateral::Walls && width_m < 3.0 * sample.d_large_m {
            return Err(ConfigError::OutOfRange {
                field: "container.width_mm".into(),
                value: c.width_mm.to_string(),
                allowed: format!(
                    "a periodic width must be at least three large diameters (3 × sample.d_large_mm = {} mm)",
                    3.0 * s.d_large_mm
                ),
            });
        }
        if width_m < sample.d_large_m {
            return Err(ConfigError::OutOfRange {
                field: "sample.d_large_mm".into(),
                value: show(s.d_large_mm),
                allowed: format!("must be at most container.width_mm = {}", c.width_mm),
            });
        }
        // The engine's fine cell grid: cells no smaller than the smallest diameter over the tube
        // and the plate's travel (engine.rs, `Engine::new`).
        let (d_min_m, d_key, d_mm) = if sample.n_small > 0 {
            (sample.d_small_m, "sample.d_small_mm", s.d_small_mm)
        } else {
            (sample.d_large_m, "sample.d_large_mm", s.d_large_mm)
        };
        let z_extent = if setup.boundary == Lateral::PeriodicBox {
            setup.height_m
        } else {
            setup.height_m + 2.0 * max_amplitude_m + 2.0 * sample.d_large_m
        };
        let cells = (width_m / d_min_m).floor().max(1.0).powi(2) * (z_extent / d_min_m).floor().max(1.0);
        if !(cells <= MAX_CELLS) {
            return Err(ConfigError::OutOfRange {
                field: d_key.into(),
                value: show(d_mm),
                allowed: format!(
                    "a {} mm × {:.1} mm container in cells of this diameter needs {cells:.3e} cells; at most {MAX_CELLS:e} are allowed (a diameter of at least {:.3} mm here)",
                    c.width_mm,
                    z_extent * 1e3,
                    (width_m * width_m * z_extent / MAX_CELLS).cbrt() * 1e3
                ),
            });
        }
        if setup.boundary != Lateral::PeriodicBox {
            // Placement is a loose random packing (PLACEMENT_PACKING) between the plate's and
            // the lid's extreme positions; refuse at once what cannot fit rather than search.
            let solid_large = std::f64::consts::PI / 6.0 * sample.n_large as f64 * sample.d_large_m.powi(3);
            let solid_small = std::f64::consts::PI / 6.0 * sample.n_small as f64 * sample.d_small_m.powi(3);
            let room = width_m * width_m * (setup.height_m - 2.0 * max_amplitude_m);
            if solid_large + solid_small > PLACEMENT_PACKING * room {
                let (name, n, layers) = if solid_large >= solid_small {
                    ("large", s.n_large, s.layers_large)
                } else {
                    ("small", s.n_small, s.layers_small)
                };
                let (key, value) = match (n, layers) {
                    (Some(n), _) => (format!("sample.n_{name}"), n.to_string()),
                    (None, Some(l)) => (format!("sample.layers_{name}"), show(l)),
                    (None, None) => (format!("sample.n_{name}"), "?".to_string()),
                };
                return Err(ConfigError::OutOfRange {
                    field: key,
                    value,
                    allowed: format!(
                        "{} large + {} small spheres fill {:.0} mm³, more than the {:.0} mm³ a loose packing (φ = {}) can place in the tube (container.width_mm = {}, container.height_mm = {}, less twice the largest plate amplitude)",
                        sample.n_large,
                        sample.n_small,
                        (solid_large + solid_small) * 1e9,
                        PLACEMENT_PACKING * room * 1e9,
                        PLACEMENT_PACKING,
                        c.width_mm,
                        c.height_mm
                    ),
                });
            }
        }
        let mut total_s = 0.0;
        for st in &stages {
            total_s += st.duration_s;
        }
        let rebuilds = total_s / cp;
        if !(rebuilds <= MAX_REBUILDS) {
            return Err(ConfigError::OutOfRange {
                field: "output.checkpoint_interval_s".into(),
                value: show(cp),
                allowed: format!(
                    "{} s of stages would rebuild the engine {rebuilds:.3e} times; at most {MAX_REBUILDS:e} are allowed (an interval of at least {:.3e} s)",
                    show(total_s),
                    total_s / MAX_REBUILDS
                ),
            });
        }
        let series = total_s / self.output.series_interval_s + stages.len() as f64 + 1.0;
        if !(series <= MAX_SAMPLES) {
            return Err(ConfigError::OutOfRange {
                field: "output.series_interval_s".into(),
                value: show(self.output.series_interval_s),
                allowed: format!(
                    "{} s of stages would take {series:.3e} samples; at most {MAX_SAMPLES:e} are allowed (an interval of at least {:.3e} s)",
                    show(total_s),
                    total_s / (MAX_SAMPLES - stages.len() as f64 - 1.0)
                ),
            });
        }
        Ok(Validated {
            seed: self.seed,
            sample,
            setup,
            stages,
            series_interval_s: self.output.series_interval_s,
            checkpoint_interval_s: cp,
        })
    }

    /// Whether any collision loses energy (the normal restitution of pairs or walls below 1).
    fn inelastic(&self) -> bool {
        self.collisions.e_normal < 1.0 || self.collisions.e_normal_wall < 1.0
    }

    fn validate_stage(&self, n: usize, st: &StageConfig, sample: &Sample, gravity: f64) -> Result<Stage, ConfigError> {
        let field = |name: &str| format!("stage[{n}].{name}");
        let periodic_box = self.container.lateral == Lateral::PeriodicBox;
        let tc_default = self.collisions.tc_s;
        if st.name.is_empty() || st.name.chars().any(char::is_control) || st.name.chars().count() > 64 {
            return Err(ConfigError::OutOfRange {
                field: field("name"),
                value: format!("{:?}", st.name),
                allowed: "must be 1 to 64 characters, none of them a control character".into(),
            });
        }
        match st.kind {
            StageKind::Stop => {
                for (name, v) in [
                    ("frequency_hz", st.frequency_hz),
                    ("gamma", st.gamma),
                    ("amplitude_mm", st.amplitude_mm),
                    ("amplitude_dl", st.amplitude_dl),
                    ("cycles", st.cycles),
                ] {
                    if v.is_some() {
                        return Err(ConfigError::Conflict {
                            field: field(name),
                            problem: "a stop stage has no drive or cycles".into(),
                        });
                    }
                }
                let duration = st.duration_s.unwrap_or(5.0);
                range(
                    field("duration_s"),
                    duration,
                    duration > 0.0 && duration <= MAX_STAGE_S,
                    "must be > 0 and ≤ 1e6",
                )?;
                let tc = st.tc_s.unwrap_or(STOP_TC_S);
                range(field("tc_s"), tc, tc >= 0.0, "must be ≥ 0 (0 only with elastic collisions)")?;
                range(
                    field("tc_s"),
                    tc,
                    tc > 0.0 || !self.inelastic(),
                    "must be > 0: a bed coming to rest with inelastic collisions collapses without the TC model",
                )?;
                let rest = st.rest_energy.unwrap_or(STOP_REST_ENERGY);
                range(field("rest_energy"), rest, rest > 0.0, "must be > 0")?;
                let scale = sample.mass(sample.d_small_m) * gravity.max(GRAVITY_M_S2) * sample.d_small_m;
                Ok(Stage {
                    name: st.name.clone(),
                    kind: StageKind::Stop,
                    frequency_hz: 0.0,
                    amplitude_m: 0.0,
                    duration_s: duration,
                    tc_s: tc,
                    rest_energy_j: rest * scale,
                })
            }
            StageKind::Shake => {
                if st.rest_energy.is_some() {
                    return Err(ConfigError::Conflict {
                        field: field("rest_energy"),
                        problem: "only a stop stage has a rest criterion".into(),
                    });
                }
                let tc = st.tc_s.unwrap_or(tc_default);
                range(field("tc_s"), tc, tc >= 0.0, "must be ≥ 0")?;
                let (frequency, amplitude) = if periodic_box {
                    for (name, v) in [
                        ("frequency_hz", st.frequency_hz),
                        ("gamma", st.gamma),
                        ("amplitude_mm", st.amplitude_mm),
                        ("amplitude_dl", st.amplitude_dl),
                        ("cycles", st.cycles),
                    ] {
                        if v.is_some() {
                            return Err(ConfigError::Conflict {
                                field: field(name),
                                problem: "a periodic box has no plate; give duration_s only".into(),
                            });
                        }
                    }
                    (0.0, 0.0)
                } else {
                    let f = st.frequency_hz.ok_or_else(|| ConfigError::Conflict {
                        field: field("frequency_hz"),
                        problem: "missing".into(),
                    })?;
                    range(field("frequency_hz"), f, f > 0.0 && f <= MAX_FREQUENCY_HZ, "must be > 0 and ≤ 1e4")?;
                    let omega = 2.0 * std::f64::consts::PI * f;
                    let amplitude = match (st.gamma, st.amplitude_mm, st.amplitude_dl) {
                        (Some(gm), None, None) => {
                            range(field("gamma"), gm, gm >= 0.0, "must be ≥ 0")?;
                            gm * gravity / (omega * omega)
                        }
                        (None, Some(a), None) => {
                            range(field("amplitude_mm"), a, a >= 0.0, "must be ≥ 0")?;
                            a * 1e-3
                        }
                        (None, None, Some(a)) => {
                            range(field("amplitude_dl"), a, a >= 0.0, "must be ≥ 0")?;
                            a * sample.d_large_m
                        }
                        (None, None, None) => {
                            return Err(ConfigError::Conflict {
                                field: field("gamma"),
                                problem: "missing: give gamma, amplitude_mm or amplitude_dl".into(),
                            });
                        }
                        _ => {
                            return Err(ConfigError::Conflict {
                                field: field("gamma"),
                                problem: "give only one of gamma, amplitude_mm, amplitude_dl".into(),
                            });
                        }
                    };
                    (f, amplitude)
                };
                let duration = match (st.cycles, st.duration_s) {
                    (Some(cy), None) if !periodic_box => {
                        range(field("cycles"), cy, cy > 0.0, "must be > 0")?;
                        let d = cy / frequency;
                        range(
                            field("cycles"),
                            cy,
                            d <= MAX_STAGE_S,
                            &format!("lasts {d:.3e} s at frequency_hz = {frequency}; a stage may last at most 1e6 s"),
                        )?;
                        d
                    }
                    (None, Some(d)) => {
                        range(field("duration_s"), d, d > 0.0 && d <= MAX_STAGE_S, "must be > 0 and ≤ 1e6")?;
                        d
                    }
                    (Some(_), Some(_)) => {
                        return Err(ConfigError::Conflict {
                            field: field("cycles"),
                            problem: "give either cycles or duration_s, not both".into(),
                        });
                    }
                    _ => {
                        return Err(ConfigError::Conflict {
                            field: field("duration_s"),
                            problem: "missing: give cycles or duration_s".into(),
                        });
                    }
                };
                if !periodic_box {
                    let omega = 2.0 * std::f64::consts::PI * frequency;
                    let gamma = omega * omega * amplitude / gravity;
                    let (key, value) = drive_key(st);
                    if !(gamma <= MAX_GAMMA) {
                        return Err(ConfigError::OutOfRange {
                            field: field(key),
                            value: show(value),
                            allowed: format!(
                                "gives Γ = {gamma:.3e} at frequency_hz = {frequency}; at most Γ = {MAX_GAMMA} is allowed"
                            ),
                        });
                    }
                    if gamma < STILL_GAMMA && tc == 0.0 && self.inelastic() {
                        return Err(ConfigError::OutOfRange {
                            field: field(key),
                            value: show(value),
                            allowed: format!(
                                "gives Γ = {gamma:.3e} at frequency_hz = {frequency}: the plate stands still and a bed of inelastic spheres on it collapses without the TC model; set {} > 0 (e.g. 1e-4) or use kind = \"stop\"",
                                field("tc_s")
                            ),
                        });
                    }
                }
                Ok(Stage {
                    name: st.name.clone(),
                    kind: StageKind::Shake,
                    frequency_hz: frequency,
                    amplitude_m: amplitude,
                    duration_s: duration,
                    tc_s: tc,
                    rest_energy_j: 0.0,
                })
            }
        }
    }
}

/// The key that set a shaking stage's amplitude, and its value.
fn drive_key(st: &StageConfig) -> (&'static str, f64) {
    match (st.gamma, st.amplitude_mm, st.amplitude_dl) {
        (Some(g), _, _) => ("gamma", g),
        (_, Some(a), _) => ("amplitude_mm", a),
        (_, _, Some(a)) => ("amplitude_dl", a),
        _ => ("gamma", 0.0),
    }
}

/// A validated configuration in SI units: what the run driver needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Validated {
    /// Master seed.
    pub seed: u64,
    /// Particle counts and sizes.
    pub sample: Sample,
    /// Engine setup.
    pub setup: Setup,
    /// Stages.
    pub stages: Vec<Stage>,
    /// Interval of the time series, in s.
    pub series_interval_s: f64,
    /// Interval between checkpoints (engine rebuilds), in s.
    pub checkpoint_interval_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    const TYPICAL: &str = r#"
seed = 1
[sample]
d_small_mm = 1.19
layers_large = 1.0
layers_small = 1.0
[[stage]]
name = "shake"
frequency_hz = 15.0
gamma = 4.5
cycles = 10
"#;

    #[test]
    fn one_layer_of_each_is_128_large_and_1024_small() {
        let (_, v) = RunConfig::parse(TYPICAL).unwrap();
        assert_eq!((v.sample.n_large, v.sample.n_small), (128, 1024));
        // A = Γ g/(2πf)² = 4.5·9.81/(30π)² = 4.970 mm.
        assert!((v.stages[0].amplitude_m - 4.5 * 9.81 / (30.0 * std::f64::consts::PI).powi(2)).abs() < 1e-15);
        assert!((v.stages[0].duration_s - 10.0 / 15.0).abs() < 1e-15);
    }

    #[test]
    fn paper_64_1540_is_half_and_one_and_a_half_layers() {
        let text = TYPICAL
            .replace("layers_large = 1.0", "layers_large = 0.5")
            .replace("layers_small = 1.0", "layers_small = 1.5");
        let (_, v) = RunConfig::parse(&text).unwrap();
        // The paper says 1540; 1.5 layers of 1.19 mm spheres are 1536.
        assert_eq!((v.sample.n_large, v.sample.n_small), (64, 1536));
    }

    fn error(text: &str) -> String {
        RunConfig::parse(text).unwrap_err().to_string()
    }

    #[test]
    fn errors_name_field_value_and_range() {
        let e = error(&TYPICAL.replace("gamma = 4.5", "gamma = -1"));
        assert_eq!(e, "stage[0].gamma = -1: must be ≥ 0");
        let e = error(&TYPICAL.replace("seed = 1", "seed = 1\n[collisions]\ne_normal = 1.5"));
        assert_eq!(e, "collisions.e_normal = 1.5: must be in [0, 1]");
        let e = error(&TYPICAL.replace("layers_large = 1.0", "layers_large = 1.0\nn_large = 3"));
        assert!(e.contains("sample.n_large") && e.contains("not both"), "{e}");
        let e = error(&TYPICAL.replace("cycles = 10", "cycles = 10\nduration_s = 3"));
        assert!(e.contains("stage[0].cycles"), "{e}");
    }

    #[test]
    fn every_bound_is_checked_before_the_run_and_names_its_key() {
        let cases: &[(&str, &str, &str)] = &[
            // Tiny equal diameters: ~10³⁰⁰ particles (once a capacity overflow).
            ("d_small_mm = 1.19", "d_small_mm = 1e-300\nd_large_mm = 1e-300", "sample.layers_large = 1: gives"),
            // 10¹² particles (once an abort in the allocator).
            ("d_small_mm = 1.19", "d_small_mm = 0.001\nd_large_mm = 0.001", "at most 2000000 particles"),
            ("layers_small = 1.0", "n_small = 4000000000", "sample.n_small: 128 large + 4000000000 small"),
            // Given counts of tiny spheres: the cell grid.
            ("layers_small = 1.0", "n_small = 10", ""),
            ("seed = 1", "seed = 1\n[output]\nseries_interval_s = 1e-12", "output.series_interval_s = 1e-12:"),
            ("seed = 1", "seed = 1\n[output]\ncheckpoint_interval_s = 1e-12", "output.checkpoint_interval_s = 1e-12:"),
            ("gamma = 4.5", "gamma = 0.0", "stage[0].gamma = 0: gives Γ = 0.000e0 at frequency_hz = 15"),
            ("frequency_hz = 15.0", "frequency_hz = 1e300", "stage[0].frequency_hz = 1e300: must be > 0 and ≤ 1e4"),
            ("gamma = 4.5", "gamma = 1e5", "stage[0].gamma = 100000: gives Γ = 1.000e5"),
            ("gamma = 4.5", "gamma = 900.0", "stage[0].gamma = 900: gives a plate amplitude of 993.9608 mm"),
            ("cycles = 10", "cycles = 1e300", "stage[0].cycles = 1e300: lasts"),
            ("name = \"shake\"", "name = \"a\\u0000b\"", "stage[0].name = \"a\\0b\""),
            ("layers_large = 1.0", "layers_large = 400.0", "sample.layers_large = 400: 51200 large + 1024 small"),
        ];
        for (from, to, expected) in cases {
            let text = TYPICAL.replace(from, to);
            assert_ne!(text, TYPICAL, "{from}");
            match RunConfig::parse(&text) {
                Err(e) => assert!(e.to_string().contains(expected), "{to}: {e}"),
                Ok(_) if expected.is_empty() => {}
                Ok(_) => panic!("{to} is accepted"),
            }
        }
        let tiny = TYPICAL.replace("layers_large = 1.0", "n_large = 10").replace("layers_small = 1.0", "n_small = 10");
        let e = error(&tiny.replace("d_small_mm = 1.19", "d_small_mm = 1e-6"));
        assert!(e.starts_with("sample.d_small_mm = 1e-6: a 25 mm × ") && e.contains("at most 5e7"), "{e}");
        let stop = format!("{TYPICAL}[[stage]]\nname = \"stop\"\nkind = \"stop\"\ntc_s = 0.0\n");
        assert!(error(&stop).starts_with("stage[1].tc_s = 0: must be > 0"), "{}", error(&stop));
        // A still plate is fine with the TC model, or with elastic collisions.
        assert!(RunConfig::parse(&TYPICAL.replace("gamma = 4.5", "gamma = 0.0\ntc_s = 1e-4")).is_ok());
        let elastic = TYPICAL.replace("seed = 1", "seed = 1\n[collisions]\ne_normal = 1.0\ne_normal_wall = 1.0");
        assert!(RunConfig::parse(&elastic.replace("gamma = 4.5", "gamma = 0.0")).is_ok());
    }

    #[test]
    fn the_plate_has_the_walls_surface_unless_given_its_own() {
        let (c, v) = RunConfig::parse(TYPICAL).unwrap();
        assert_eq!(v.setup.plate, v.setup.wall);
        // the default writes no plate keys: stored configs stay as they were
        assert!(!c.to_toml().contains("plate"));
        let own = TYPICAL.replace("seed = 1", "seed = 1\n[collisions]\nmu_plate = 0.0\nbeta_plate = -1.0");
        let (c, v) = RunConfig::parse(&own).unwrap();
        assert_eq!((v.setup.plate.mu, v.setup.plate.beta), (0.0, -1.0));
        assert_eq!((v.setup.wall.mu, v.setup.wall.beta), (0.3, 0.9));
        assert_eq!(v.setup.plate.e_normal, v.setup.wall.e_normal);
        assert_eq!(RunConfig::from_toml(&c.to_toml()).unwrap(), c);
        let e = error(&TYPICAL.replace("seed = 1", "seed = 1\n[collisions]\nbeta_plate = 2"));
        assert_eq!(e, "collisions.beta_plate = 2: must be in [−1, 1]");
        let e = error(&TYPICAL.replace("seed = 1", "seed = 1\n[collisions]\nmu_plate = -0.1"));
        assert_eq!(e, "collisions.mu_plate = -0.1: must be ≥ 0");
    }

    #[test]
    fn unknown_fields_are_errors() {
        let e = error(&TYPICAL.replace("gamma = 4.5", "gamma = 4.5\ngama = 3"));
        assert!(e.contains("unknown field") && e.contains("gama"), "{e}");
    }

    #[test]
    fn round_trips_through_toml() {
        let (c, _) = RunConfig::parse(TYPICAL).unwrap();
        let again = RunConfig::from_toml(&c.to_toml()).unwrap();
        assert_eq!(c, again);
    }
}
