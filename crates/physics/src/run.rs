//! The run driver: stages of a protocol, the time series, observer sampling and the stop.
//!
//! A run goes through its stages in order. Each shaking stage starts at an upward zero crossing
//! of the plate and lasts a whole number of cycles, so every change of drive happens at z_p = 0
//! and the plate path stays continuous (SPEC §2). A stop stage halts the plate there, switches
//! the TC model on and ends when the kinetic energy per particle falls below its threshold (or,
//! failing that, at its longest duration — recorded in the stage log, never silently).

use glam::DVec3;

use crate::config::{StageKind, Validated};
use crate::engine::{Drive, Engine, EngineState};
use crate::error::{ConfigError, EngineError};
use crate::event::EventCounts;
use crate::init;
use crate::observer::{Observer, Sampling, StateView};
use crate::species::Species;

/// Interval at which a stop stage checks its rest criterion, in s.
const STOP_CHECK_S: f64 = 0.005;

/// Errors of a run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The configuration is invalid or the sample does not fit.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The engine stopped on a violated invariant.
    #[error("stage {stage:?}: {source}")]
    Engine {
        /// Stage during which it happened.
        stage: String,
        /// The engine error.
        source: EngineError,
    },
}

/// What happened in one stage.
#[derive(Debug, Clone, PartialEq)]
pub struct StageRecord {
    /// Stage name.
    pub name: String,
    /// Shake or stop.
    pub kind: StageKind,
    /// Frequency, in Hz.
    pub frequency_hz: f64,
    /// Amplitude, in m.
    pub amplitude_m: f64,
    /// Start time, in s.
    pub start_s: f64,
    /// End time, in s.
    pub end_s: f64,
    /// Events during the stage, by kind.
    pub events: EventCounts,
    /// For a stop: whether the rest criterion was met before the longest duration.
    pub came_to_rest: Option<bool>,
    /// Kinetic energy (translational + rotational) per particle at the end, in J.
    pub final_energy_per_particle_j: f64,
}

/// A time series sampled every `series_interval_s`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Sample times, in s.
    pub time_s: Vec<f64>,
    /// Translational kinetic energy of all particles, in J.
    pub energy_translational_j: Vec<f64>,
    /// Rotational kinetic energy of all particles, in J.
    pub energy_rotational_j: Vec<f64>,
    /// Cumulative events by kind at each sample (columns in the order of [`EventCounts::named`]).
    pub events: Vec<[u64; 7]>,
}

/// The state of every particle at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Time, in s.
    pub time_s: f64,
    /// Centres, in m.
    pub positions_m: Vec<DVec3>,
    /// Velocities, in m/s.
    pub velocities_m_s: Vec<DVec3>,
    /// Angular velocities, in rad/s.
    pub angular_velocities_rad_s: Vec<DVec3>,
    /// Species.
    pub species: Vec<Species>,
    /// Radii, in m.
    pub radii_m: Vec<f64>,
}

impl Snapshot {
    /// Copy a synchronised view.
    pub fn from_view(view: &StateView<'_>) -> Snapshot {
        Snapshot {
            time_s: view.time_s,
            positions_m: view.positions_m.to_vec(),
            velocities_m_s: view.velocities_m_s.to_vec(),
            angular_velocities_rad_s: view.angular_velocities_rad_s.to_vec(),
            species: view.species.to_vec(),
            radii_m: view.radii_m.to_vec(),
        }
    }
}

/// Everything a run produces (deterministic for a given config and seed).
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// One record per stage.
    pub stages: Vec<StageRecord>,
    /// Time series of energies and event counts.
    pub series: Series,
    /// The final state.
    pub final_state: Snapshot,
    /// All events of the run.
    pub counts: EventCounts,
}

/// Progress reported to the caller (who decides how to show it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress<'a> {
    /// Index of the current stage.
    pub stage: usize,
    /// Number of stages.
    pub stages: usize,
    /// Name of the current stage.
    pub stage_name: &'a str,
    /// Fraction of the current stage done, in [0, 1].
    pub fraction: f64,
    /// Simulation time, in s.
    pub time_s: f64,
    /// Events so far.
    pub events: u64,
}

fn next_sample_time(sampling: Sampling, last: f64, now: f64, drive: &Drive) -> f64 {
    match sampling {
        Sampling::Interval { interval_s } => {
            let mut t = last + interval_s;
            if t <= now {
                t = now + interval_s;
            }
            t
        }
        Sampling::PlatePhase { phase_rad, every_cycles } => {
            if drive.frequency_hz <= 0.0 {
                return f64::INFINITY;
            }
            let period = 1.0 / drive.frequency_hz;
            let earliest =
                if last.is_finite() { (last + (every_cycles.max(1) as f64 - 0.5) * period).max(now) } else { now };
            let cycles = (earliest - drive.origin_s) / period - phase_rad / (2.0 * std::f64::consts::PI);
            let k = cycles.ceil();
            let t = drive.origin_s + (k + phase_rad / (2.0 * std::f64::consts::PI)) * period;
            if t <= now { t + period } else { t }
        }
        Sampling::StageEnds => f64::INFINITY,
    }
}

/// Everything needed to continue a run from a checkpoint time: where the driver stands and the
/// engine's state. Taken at upward zero crossings of the plate (or with the plate at rest).
#[derive(Debug, Clone, PartialEq)]
pub struct RunCheckpoint {
    /// Index of the current stage.
    pub stage: usize,
    /// Start of the current stage, in s.
    pub stage_start_s: f64,
    /// Event counts at the start of the current stage.
    pub stage_counts_before: EventCounts,
    /// Next time-series sample, in s.
    pub next_series_s: f64,
    /// Next rest check of a stop stage, in s (∞ in a shaking stage).
    pub next_stop_check_s: f64,
    /// Stages finished so far.
    pub records: Vec<StageRecord>,
    /// Time series so far.
    pub series: Series,
    /// The engine.
    pub engine: EngineState,
}

/// Build the engine of a validated config at its initial placement.
pub fn build_engine(config: &Validated) -> Result<Engine, RunError> {
    let particles = init::place(config)?;
    Engine::new(config.setup.clone(), &particles).map_err(|source| RunError::Engine { stage: "setup".into(), source })
}

/// Rebuild the engine of a run from a checkpoint (sizes, masses and species come from the
/// config's placement, which the seed fixes).
pub fn restore_engine(config: &Validated, checkpoint: &RunCheckpoint) -> Result<Engine, RunError> {
    let particles = init::place(config)?;
    Engine::from_state(config.setup.clone(), &particles, &checkpoint.engine)
        .map_err(|source| RunError::Engine { stage: "resume".into(), source })
}

/// Run every stage of `config`, feeding `observers` and reporting progress.
pub fn run(
    config: &Validated,
    observers: &mut [&mut dyn Observer],
    progress: &mut dyn FnMut(&Progress<'_>),
) -> Result<RunOutput, RunError> {
    let mut engine = build_engine(config)?;
    run_engine(&mut engine, config, observers, progress, None, &mut |_| {})
}

/// First upward zero crossing of `drive` at or after `t` (any time for a plate at rest).
fn next_zero_crossing(drive: &Drive, t: f64) -> f64 {
    if drive.frequency_hz <= 0.0 || drive.amplitude_m == 0.0 {
        return t;
    }
    let period = 1.0 / drive.frequency_hz;
    drive.origin_s + ((t - drive.origin_s) / period - 1e-9).ceil() * period
}

/// Run the stages of `config` on an engine built for it (or restored from `resume`), calling
/// `checkpoint` at every checkpoint time (every `checkpoint_interval_s`, at zero crossings).
pub fn run_engine(
    engine: &mut Engine,
    config: &Validated,
    observers: &mut [&mut dyn Observer],
    progress: &mut dyn FnMut(&Progress<'_>),
    resume: Option<&RunCheckpoint>,
    checkpoint: &mut dyn FnMut(&RunCheckpoint),
) -> Result<RunOutput, RunError> {
    let n = engine.len() as f64;
    let (mut series, mut records, mut next_series, first_stage) = match resume {
        Some(cp) => (cp.series.clone(), cp.records.clone(), cp.next_series_s, cp.stage),
        None => {
            let mut series = Series::default();
            record_series(engine, &mut series);
            (series, Vec::with_capacity(config.stages.len()), engine.time() + config.series_interval_s, 0)
        }
    };
    let mut last_obs = vec![f64::NEG_INFINITY; observers.len()];

    for (index, stage) in config.stages.iter().enumerate().skip(first_stage) {
        let wrap = |source| RunError::Engine { stage: stage.name.clone(), source };
        let resumed = resume.filter(|cp| cp.stage == index);
        let (start, counts_before, mut next_stop_check) = match resumed {
            Some(cp) => (cp.stage_start_s, cp.stage_counts_before, cp.next_stop_check_s),
            None => {
                let t = engine.time();
                (t, engine.counts(), if stage.kind == StageKind::Stop { t + STOP_CHECK_S } else { f64::INFINITY })
            }
        };
        let (drive, end) = match stage.kind {
            StageKind::Shake => {
                let drive = Drive { amplitude_m: stage.amplitude_m, frequency_hz: stage.frequency_hz, origin_s: start };
                let end = if stage.frequency_hz > 0.0 {
                    let cycles = (stage.duration_s * stage.frequency_hz - 1e-9).ceil().max(1.0);
                    start + cycles / stage.frequency_hz
                } else {
                    start + stage.duration_s
                };
                (drive, end)
            }
            StageKind::Stop => (Drive { origin_s: start, ..Drive::REST }, start + stage.duration_s),
        };
        if resumed.is_none() {
            engine.set_drive(drive).map_err(wrap)?;
            engine.set_tc(stage.tc_s);
        }
        let mut next_checkpoint = next_zero_crossing(&drive, engine.time() + config.checkpoint_interval_s);
        let mut came_to_rest = None;
        let active: Vec<bool> = observers.iter().map(|o| o.observes_stage(&stage.name)).collect();
        let mut next_obs: Vec<f64> = observers
            .iter()
            .zip(&last_obs)
            .zip(&active)
            .map(
                |((o, &l), &on)| {
                    if on { next_sample_time(o.sampling(), l, engine.time(), &drive) } else { f64::INFINITY }
                },
            )
            .collect();
        loop {
            let t_obs = next_obs.iter().cloned().fold(f64::INFINITY, f64::min);
            let t_next = end.min(next_series).min(t_obs).min(next_stop_check).min(next_checkpoint);
            engine.run_until(t_next).map_err(wrap)?;
            let now = engine.time();
            if now >= next_series {
                record_series(engine, &mut series);
                next_series += config.series_interval_s;
                progress(&Progress {
                    stage: index,
                    stages: config.stages.len(),
                    stage_name: &stage.name,
                    fraction: ((now - start) / (end - start)).clamp(0.0, 1.0),
                    time_s: now,
                    events: engine.counts().total(),
                });
            }
            if t_obs <= now {
                let view = engine.view();
                for (k, o) in observers.iter_mut().enumerate() {
                    if next_obs[k] <= now {
                        o.observe(&view);
                        last_obs[k] = now;
                        next_obs[k] = next_sample_time(o.sampling(), now, now, &drive);
                    }
                }
            }
            if now >= next_stop_check {
                let (et, er) = engine.kinetic_energy();
                if (et + er) / n < stage.rest_energy_j {
                    came_to_rest = Some(true);
                    break;
                }
                next_stop_check += STOP_CHECK_S;
            }
            if now >= end {
                if stage.kind == StageKind::Stop {
                    came_to_rest = Some(false);
                }
                break;
            }
            if now >= next_checkpoint {
                engine.rebuild();
                next_checkpoint = next_zero_crossing(&drive, now + config.checkpoint_interval_s);
                checkpoint(&RunCheckpoint {
                    stage: index,
                    stage_start_s: start,
                    stage_counts_before: counts_before,
                    next_series_s: next_series,
                    next_stop_check_s: next_stop_check,
                    records: records.clone(),
                    series: series.clone(),
                    engine: engine.state(),
                });
            }
        }
        if active.iter().any(|&on| on) {
            let view = engine.view();
            for (o, _) in observers.iter_mut().zip(&active).filter(|(_, on)| **on) {
                o.stage_ended(&stage.name, stage.kind, &view);
            }
        }
        let (et, er) = engine.kinetic_energy();
        let after = engine.counts();
        records.push(StageRecord {
            name: stage.name.clone(),
            kind: stage.kind,
            frequency_hz: stage.frequency_hz,
            amplitude_m: stage.amplitude_m,
            start_s: start,
            end_s: engine.time(),
            events: difference(&after, &counts_before),
            came_to_rest,
            final_energy_per_particle_j: (et + er) / n,
        });
    }
    record_series(engine, &mut series);
    let view = engine.view();
    Ok(RunOutput { stages: records, series, final_state: Snapshot::from_view(&view), counts: engine.counts() })
}

fn record_series(engine: &Engine, series: &mut Series) {
    let (et, er) = engine.kinetic_energy();
    series.time_s.push(engine.time());
    series.energy_translational_j.push(et);
    series.energy_rotational_j.push(er);
    let named = engine.counts().named();
    series.events.push(std::array::from_fn(|k| named[k].1));
}

fn difference(a: &EventCounts, b: &EventCounts) -> EventCounts {
    EventCounts {
        pair: a.pair - b.pair,
        wall: a.wall - b.wall,
        plate: a.plate - b.plate,
        plate_resting: a.plate_resting - b.plate_resting,
        lid: a.lid - b.lid,
        cell: a.cell - b.cell,
        stale: a.stale - b.stale,
    }
}
