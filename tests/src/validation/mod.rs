//! The physics checks of `cargo xtask validate`: each runs simulations, computes its expected
//! value from the cited reference and compares, with a tolerance set from the measured
//! statistical error (never widened to pass).
//!
//! Groups, in the order they run: elastic hard spheres in a periodic box ([`hard_spheres`]:
//! collision frequency, equation of state, Maxwell distribution), homogeneous cooling
//! ([`cooling`]: Haff's law, rough spheres), the barometric profile ([`barometric`]) and the
//! paper's results ([`paper`]: Table II, segregation). [`Quality::Quick`] fits CI's budget;
//! [`Quality::Full`] adds statistics, packing fractions and the expensive segregation runs.

pub mod barometric;
pub mod cooling;
pub mod hard_spheres;
pub mod paper;
pub mod stats;
pub mod theory;

use std::time::Instant;

use granseg_physics::{ConfigError, EngineError, run::RunError};

pub use stats::Estimate;

/// How much statistics the checks gather.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quality {
    /// The set that runs in CI (a few minutes on one core in release).
    Quick,
    /// More runs, longer runs, and the expensive segregation checks.
    Full,
}

/// Errors of the validation runs (a failing check is not an error: see [`Check::passed`]).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A generated config was rejected.
    #[error("config of check {check}: {source}")]
    Config {
        /// The check.
        check: String,
        /// The error.
        source: ConfigError,
    },
    /// A run stopped on a violated engine invariant.
    #[error("run of check {check}: {source}")]
    Run {
        /// The check.
        check: String,
        /// The error.
        source: RunError,
    },
    /// The engine stopped on a violated invariant.
    #[error("engine in check {check}: {source}")]
    Engine {
        /// The check.
        check: String,
        /// The error.
        source: EngineError,
    },
    /// An observable or theory function rejected its input.
    #[error("observable in check {check}: {source}")]
    Observable {
        /// The check.
        check: String,
        /// The error.
        source: granseg_observables::Error,
    },
}

/// How a measured value is judged against the expected one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Criterion {
    /// |measured − expected| ≤ `sigmas` · σ + `extra`, σ the measured statistical error and
    /// `extra` a stated uncertainty of the expected value (0 for an exact or literature value
    /// whose own error is negligible; the paper's quoted spread for its simulation values).
    Within {
        /// Number of standard errors allowed.
        sigmas: f64,
        /// Uncertainty of the expected value, in the units of the quantity.
        extra: f64,
    },
    /// Agreement of two uncertain values: |measured − expected| ≤ `sigmas` · √(σ² + `other`²),
    /// σ the measured statistical error and `other` the quoted uncertainty of the expected
    /// value (a literature simulation's ±, read as one standard deviation).
    Agrees {
        /// Number of combined standard deviations allowed.
        sigmas: f64,
        /// Uncertainty of the expected value, in the units of the quantity.
        other: f64,
    },
    /// measured − `sigmas` · σ > expected (a significant excess).
    Above {
        /// Number of standard errors.
        sigmas: f64,
    },
    /// measured + `sigmas` · σ < expected (a significant deficit).
    Below {
        /// Number of standard errors.
        sigmas: f64,
    },
}

/// One row of the validation table.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// Group (the physics tested).
    pub group: &'static str,
    /// What is compared, with its units.
    pub quantity: String,
    /// Expected value, computed in code.
    pub expected: f64,
    /// Where the expected value comes from.
    pub source: String,
    /// Measured value and its 1σ statistical error.
    pub measured: Estimate,
    /// How the error was estimated (independent seeds, blocks).
    pub error_from: String,
    /// The pass rule.
    pub criterion: Criterion,
    /// Anything else worth reading beside the numbers.
    pub note: String,
}

impl Check {
    /// Whether the measured value passes the criterion. A NaN anywhere fails.
    pub fn passed(&self) -> bool {
        let (m, s, e) = (self.measured.mean, self.measured.sigma, self.expected);
        let ok = match self.criterion {
            Criterion::Within { sigmas, extra } => (m - e).abs() <= sigmas * s + extra,
            Criterion::Agrees { sigmas, other } => (m - e).abs() <= sigmas * s.hypot(other),
            Criterion::Above { sigmas } => m - sigmas * s > e,
            Criterion::Below { sigmas } => m + sigmas * s < e,
        };
        ok && m.is_finite() && s.is_finite() && e.is_finite()
    }

    /// The pass rule as text, e.g. "within 3σ" (|measured − expected| ≤ 3σ).
    pub fn rule(&self) -> String {
        match self.criterion {
            Criterion::Within { sigmas, extra: 0.0 } => format!("within {sigmas}σ"),
            Criterion::Within { sigmas, extra } => format!("within {sigmas}σ + {extra:.4}"),
            Criterion::Agrees { sigmas, other } => format!("within {sigmas}√(σ² + {other}²)"),
            Criterion::Above { sigmas } => format!("> expected by {sigmas}σ"),
            Criterion::Below { sigmas } => format!("< expected by {sigmas}σ"),
        }
    }

    /// (measured − expected)/σ, with σ combined with the expected value's uncertainty for
    /// [`Criterion::Agrees`].
    pub fn deviation_sigmas(&self) -> f64 {
        let sigma = match self.criterion {
            Criterion::Agrees { other, .. } => self.measured.sigma.hypot(other),
            _ => self.measured.sigma,
        };
        (self.measured.mean - self.expected) / sigma
    }
}

/// The checks of one group and what they cost.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupResult {
    /// Group name.
    pub name: &'static str,
    /// Its checks.
    pub checks: Vec<Check>,
    /// Wall-clock time of the group, in s.
    pub seconds: f64,
    /// Events processed by the engine (collisions and cell crossings).
    pub events: u64,
}

/// Every group that [`run`] knows, in order.
pub const GROUPS: [&str; 6] = ["hard_spheres", "haff", "rough_cooling", "barometric", "table_ii", "segregation"];

/// Run the checks of `quality`, the groups whose name contains `only` (all if None), calling
/// `progress` with each group's result as it finishes.
pub fn run(
    quality: Quality,
    only: Option<&str>,
    progress: &mut dyn FnMut(&GroupResult),
) -> Result<Vec<GroupResult>, Error> {
    let mut out = Vec::new();
    for name in GROUPS {
        if only.is_some_and(|o| !name.contains(o)) {
            continue;
        }
        let started = Instant::now();
        let mut events = 0u64;
        let checks = match name {
            "hard_spheres" => hard_spheres::run(quality, &mut events)?,
            "haff" => cooling::haff(quality, &mut events)?,
            "rough_cooling" => cooling::rough(quality, &mut events)?,
            "barometric" => barometric::run(quality, &mut events)?,
            "table_ii" => paper::table_ii(quality, &mut events)?,
            "segregation" => paper::segregation(quality, &mut events)?,
            _ => unreachable!("GROUPS lists every group"),
        };
        let group = GroupResult { name, checks, seconds: started.elapsed().as_secs_f64(), events };
        progress(&group);
        out.push(group);
    }
    Ok(out)
}

/// Build the engine of a config given as TOML text.
pub(crate) fn engine_from_toml(
    check: &str,
    text: &str,
) -> Result<(granseg_physics::Validated, granseg_physics::Engine), Error> {
    let (_, validated) =
        granseg_physics::RunConfig::parse(text).map_err(|source| Error::Config { check: check.into(), source })?;
    let engine =
        granseg_physics::run::build_engine(&validated).map_err(|source| Error::Run { check: check.into(), source })?;
    Ok((validated, engine))
}

/// Wrap an engine error with the check's name.
pub(crate) fn engine_error(check: &str) -> impl Fn(EngineError) -> Error + '_ {
    move |source| Error::Engine { check: check.into(), source }
}
