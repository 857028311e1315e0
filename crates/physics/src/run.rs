//! The run driver: stages of a protocol, the time series, observer sampling and the stop.
//!
//! A run goes through its stages in order. Each shaking stage starts at an upward zero crossing
//! of the plate and lasts a whole number of cycles, so every change of drive happens at z_p = 0
//! and the plate path stays continuous (docs/physics.md). A stop stage halts the plate there, switches
//! the TC model on and ends when the kinetic energy per particle falls below its threshold (or,
//! failing that, at its longest duration — recorded in the stage log, never silently).

use std::ops::ControlFlow;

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

/// Collapse criterion: in a stage without the TC model and with inelastic collisions (normal
/// restitution of pairs or walls below 1), more pair collisions per particle per
/// simulated second than this, averaged over at least [`COLLAPSE_WINDOW_S`], stop the run with
/// [`RunError::Collapse`] (docs/physics.md, "Inelastic collapse").
pub const COLLAPSE_PAIR_RATE: f64 = 5e4;
/// Shortest window of simulated time over which the collapse criterion averages, in s. The
/// driver checks at its own stops (time-series samples, observer samples, checkpoints), so a
/// window is at least this long and at most this plus `output.series_interval_s`.
pub const COLLAPSE_WINDOW_S: f64 = 0.1;
/// Consecutive windows above [`COLLAPSE_PAIR_RATE`] that make a collapse: a bed that lands hard
/// on the plate can pass the rate for one window; a collapsed one stays above it.
pub const COLLAPSE_WINDOWS: u32 = 3;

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
    /// A checkpoint does not fit the run it is to continue (another config, stage or observer
    /// set); nothing was run.
    #[error("cannot resume: {0}")]
    Resume(String),
    /// Inelastic collapse: a stage without the TC model made more pair collisions per particle
    /// per simulated second than [`COLLAPSE_PAIR_RATE`].
    #[error(
        "stage {stage:?} (stage[{index}]): inelastic collapse at t = {time_s:.4} s: {rate:.3e} pair collisions per particle per simulated second averaged over the last {window_s:.3} s (the limit without the TC model is {COLLAPSE_PAIR_RATE:e} over {COLLAPSE_WINDOWS} windows of {COLLAPSE_WINDOW_S} s in a row); switch the TC model on with stage[{index}].tc_s or collisions.tc_s (e.g. 1e-4)"
    )]
    Collapse {
        /// Stage name.
        stage: String,
        /// Stage index.
        index: usize,
        /// Time of the check, in s.
        time_s: f64,
        /// Pair collisions per particle per simulated second in the window.
        rate: f64,
        /// Length of the window, in s.
        window_s: f64,
    },
    /// The checkpoint sink asked the run to stop after storing a checkpoint at `time_s` (e.g. at
    /// the end of a batch job's time); the run continues from that checkpoint when resumed.
    #[error("interrupted after a checkpoint at t = {time_s} s")]
    Interrupted {
        /// Time of the checkpoint, in s.
        time_s: f64,
    },
}

/// The collapse criterion of one stage: windows of at least [`COLLAPSE_WINDOW_S`], the pair
/// collisions per particle per second in each, and how many in a row were above
/// [`COLLAPSE_PAIR_RATE`].
#[derive(Debug, Clone, Copy)]
struct CollapseWatch {
    start_s: f64,
    start_pairs: u64,
    above: u32,
}

impl CollapseWatch {
    fn new(time_s: f64, pairs: u64) -> CollapseWatch {
        CollapseWatch { start_s: time_s, start_pairs: pairs, above: 0 }
    }

    /// At a driver stop at `time_s` with `pairs` pair collisions so far among `n` particles: the
    /// last window's rate and length once [`COLLAPSE_WINDOWS`] windows in a row were above the
    /// limit.
    fn check(&mut self, time_s: f64, pairs: u64, n: f64) -> Option<(f64, f64)> {
        let window = time_s - self.start_s;
        if window < COLLAPSE_WINDOW_S {
            return None;
        }
        let rate = pairs.saturating_sub(self.start_pairs) as f64 / (n * window);
        self.above = if rate > COLLAPSE_PAIR_RATE { self.above + 1 } else { 0 };
        *self = CollapseWatch { start_s: time_s, start_pairs: pairs, above: self.above };
        (self.above >= COLLAPSE_WINDOWS).then_some((rate, window))
    }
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

/// How many samples `sampling` takes over the stages of `config` for which `observes` holds (an
/// upper estimate: a stop stage counted at its longest duration, one extra sample per stage).
/// Callers refuse samplings above [`crate::config::MAX_SAMPLES`] before the first event.
pub fn planned_samples(config: &Validated, sampling: Sampling, observes: &dyn Fn(&str) -> bool) -> f64 {
    config
        .stages
        .iter()
        .filter(|s| observes(&s.name))
        .map(|s| match sampling {
            Sampling::Interval { interval_s } => s.duration_s / interval_s + 1.0,
            Sampling::PlatePhase { every_cycles, .. } => {
                if s.frequency_hz > 0.0 {
                    s.duration_s * s.frequency_hz / every_cycles.max(1) as f64 + 1.0
                } else {
                    0.0
                }
            }
            Sampling::StageEnds => 1.0,
        })
        .sum()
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
    /// One entry per observer, in the order the run was given them.
    pub observers: Vec<ObserverCheckpoint>,
}

/// Where one observer stands at a checkpoint: its own state and the driver's schedule for it.
#[derive(Debug, Clone, PartialEq)]
pub struct ObserverCheckpoint {
    /// [`Observer::save_state`] (`None`: the observer cannot be checkpointed, and a run with it
    /// cannot be resumed).
    pub state: Option<Vec<u8>>,
    /// Time of its last sample, in s (−∞ before the first).
    pub last_sample_s: f64,
    /// Time of its next sample in the current stage, in s (∞ when it does not sample there).
    pub next_sample_s: f64,
}

/// Where checkpoints go. The driver rebuilds the engine at every checkpoint time of the config
/// (`output.checkpoint_interval_s`, at upward zero crossings) whether or not a checkpoint is
/// taken there, so a run's trajectory does not depend on when, or whether, checkpoints were
/// stored; the sink only decides which of these rebuild points to keep.
pub trait CheckpointSink {
    /// Whether to take a checkpoint at the rebuild point at `time_s`.
    fn due(&mut self, time_s: f64) -> bool;
    /// Store a checkpoint taken because [`CheckpointSink::due`] said so. `ControlFlow::Break`
    /// ends the run here with [`RunError::Interrupted`].
    fn store(&mut self, checkpoint: &RunCheckpoint) -> ControlFlow<()>;
}

/// Takes no checkpoints.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoCheckpoints;

impl CheckpointSink for NoCheckpoints {
    fn due(&mut self, _time_s: f64) -> bool {
        false
    }
    fn store(&mut self, _checkpoint: &RunCheckpoint) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
}

/// A closure receives a checkpoint at every rebuild point and never stops the run.
impl<F: FnMut(&RunCheckpoint)> CheckpointSink for F {
    fn due(&mut self, _time_s: f64) -> bool {
        true
    }
    fn store(&mut self, checkpoint: &RunCheckpoint) -> ControlFlow<()> {
        self(checkpoint);
        ControlFlow::Continue(())
    }
}

impl RunCheckpoint {
    /// Check that this checkpoint can continue `config` with `observers` observers: a stage that
    /// exists, the records of every stage before it, one entry per observer, each with a state.
    pub fn check_fits(&self, config: &Validated, observers: usize) -> Result<(), RunError> {
        let stages = config.stages.len();
        if self.stage >= stages {
            return Err(RunError::Resume(format!("stage index {} of a run with {stages} stages", self.stage)));
        }
        if self.records.len() != self.stage {
            return Err(RunError::Resume(format!(
                "{} stage records at stage index {} (expected {})",
                self.records.len(),
                self.stage,
                self.stage
            )));
        }
        for (k, (r, s)) in self.records.iter().zip(&config.stages).enumerate() {
            if r.name != s.name {
                return Err(RunError::Resume(format!(
                    "stage {k} is {:?} in the checkpoint, {:?} in the config",
                    r.name, s.name
                )));
            }
        }
        if self.observers.len() != observers {
            return Err(RunError::Resume(format!(
                "{} observer states for a run with {observers} observers",
                self.observers.len()
            )));
        }
        if let Some(k) = self.observers.iter().position(|o| o.state.is_none()) {
            return Err(RunError::Resume(format!("observer {k} has no saved state (it cannot be checkpointed)")));
        }
        if self.series.time_s.len() != self.series.events.len()
            || self.series.time_s.len() != self.series.energy_translational_j.len()
            || self.series.time_s.len() != self.series.energy_rotational_j.len()
        {
            return Err(RunError::Resume("the time series' columns differ in length".into()));
        }
        Ok(())
    }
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
    let n = checkpoint.engine.positions_m.len();
    if n != particles.len() {
        return Err(RunError::Resume(format!(
            "the checkpoint holds {n} particles, the config places {}",
            particles.len()
        )));
    }
    Engine::from_state(config.setup.clone(), &particles, &checkpoint.engine).map_err(|source| {
        let source = match source {
            // The overlap check runs on the checkpoint's positions before its time is set.
            EngineError::Overlap { particle, partner, relative_overlap, last_event, .. } => {
                EngineError::Overlap { time: checkpoint.engine.time_s, particle, partner, relative_overlap, last_event }
            }
            other => other,
        };
        RunError::Resume(format!("the checkpoint's state at t = {} s is invalid: {source}", checkpoint.engine.time_s))
    })
}

/// Run every stage of `config`, feeding `observers` and reporting progress.
pub fn run(
    config: &Validated,
    observers: &mut [&mut dyn Observer],
    progress: &mut dyn FnMut(&Progress<'_>),
) -> Result<RunOutput, RunError> {
    let mut engine = build_engine(config)?;
    run_engine(&mut engine, config, observers, progress, None, &mut NoCheckpoints)
}

/// First upward zero crossing of `drive` at or after `t` (any time for a plate at rest).
fn next_zero_crossing(drive: &Drive, t: f64) -> f64 {
    if drive.frequency_hz <= 0.0 || drive.amplitude_m == 0.0 {
        return t;
    }
    let period = 1.0 / drive.frequency_hz;
    drive.origin_s + ((t - drive.origin_s) / period - 1e-9).ceil() * period
}

/// Run the stages of `config` on an engine built for it (or restored from `resume`, with the
/// observers' states), offering `checkpoints` every rebuild point (every
/// `checkpoint_interval_s`, at zero crossings).
pub fn run_engine(
    engine: &mut Engine,
    config: &Validated,
    observers: &mut [&mut dyn Observer],
    progress: &mut dyn FnMut(&Progress<'_>),
    resume: Option<&RunCheckpoint>,
    checkpoints: &mut dyn CheckpointSink,
) -> Result<RunOutput, RunError> {
    let n = engine.len() as f64;
    if let Some(cp) = resume {
        cp.check_fits(config, observers.len())?;
        if cp.engine.time_s != engine.time() {
            return Err(RunError::Resume(format!(
                "the engine is at t = {} s, the checkpoint at {} s",
                engine.time(),
                cp.engine.time_s
            )));
        }
        for (k, (o, saved)) in observers.iter_mut().zip(&cp.observers).enumerate() {
            let state = saved.state.as_deref().unwrap_or_default();
            o.restore_state(state).map_err(|e| RunError::Resume(format!("observer {k}: {e}")))?;
        }
    }
    let (mut series, mut records, mut next_series, first_stage) = match resume {
        Some(cp) => (cp.series.clone(), cp.records.clone(), cp.next_series_s, cp.stage),
        None => {
            let mut series = Series::default();
            record_series(engine, &mut series);
            (series, Vec::with_capacity(config.stages.len()), engine.time() + config.series_interval_s, 0)
        }
    };
    let mut last_obs: Vec<f64> = match resume {
        Some(cp) => cp.observers.iter().map(|o| o.last_sample_s).collect(),
        None => vec![f64::NEG_INFINITY; observers.len()],
    };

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
        // Only inelastic collisions can collapse.
        let watch_collapse =
            stage.tc_s == 0.0 && (config.setup.particle.e_normal < 1.0 || config.setup.wall.e_normal < 1.0);
        let mut collapse = CollapseWatch::new(engine.time(), engine.counts().pair);
        let mut next_obs: Vec<f64> = match resumed {
            Some(cp) => cp.observers.iter().map(|o| o.next_sample_s).collect(),
            None => observers
                .iter()
                .zip(&last_obs)
                .zip(&active)
                .map(
                    |((o, &l), &on)| {
                        if on { next_sample_time(o.sampling(), l, engine.time(), &drive) } else { f64::INFINITY }
                    },
                )
                .collect(),
        };
        loop {
            let t_obs = next_obs.iter().cloned().fold(f64::INFINITY, f64::min);
            // the samples of observers that do not synchronise leave the trajectory as it is
            let t_sync_obs = next_obs
                .iter()
                .zip(observers.iter())
                .filter(|(_, o)| o.synchronises())
                .map(|(&t, _)| t)
                .fold(f64::INFINITY, f64::min);
            let t_sync = end.min(next_series).min(t_sync_obs).min(next_stop_check).min(next_checkpoint);
            let t_next = t_sync.min(t_obs);
            let synchronised = t_next >= t_sync;
            if synchronised {
                engine.run_until(t_next).map_err(wrap)?;
            } else {
                engine.process_until(t_next).map_err(wrap)?;
            }
            let now = engine.time();
            if watch_collapse && let Some((rate, window_s)) = collapse.check(now, engine.counts().pair, n) {
                return Err(RunError::Collapse { stage: stage.name.clone(), index, time_s: now, rate, window_s });
            }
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
                let view = if synchronised { engine.view() } else { engine.view_unsynchronised() };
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
                if checkpoints.due(now) {
                    let cp = RunCheckpoint {
                        stage: index,
                        stage_start_s: start,
                        stage_counts_before: counts_before,
                        next_series_s: next_series,
                        next_stop_check_s: next_stop_check,
                        records: records.clone(),
                        series: series.clone(),
                        engine: engine.state(),
                        observers: observers
                            .iter()
                            .zip(last_obs.iter().zip(&next_obs))
                            .map(|(o, (&last, &next))| ObserverCheckpoint {
                                state: o.save_state(),
                                last_sample_s: last,
                                next_sample_s: next,
                            })
                            .collect(),
                    };
                    if checkpoints.store(&cp).is_break() {
                        return Err(RunError::Interrupted { time_s: now });
                    }
                }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collapse_needs_three_windows_in_a_row_above_the_rate() {
        let n = 1000.0;
        // Windows of 0.125 s (exact in binary, so every one is at least the minimum).
        let dt = 0.125;
        assert!(dt >= COLLAPSE_WINDOW_S);
        let step = |rate: f64| (rate * n * dt) as u64;
        let mut w = CollapseWatch::new(0.0, 0);
        let mut pairs = 0;
        let mut t = 0.0;
        let mut feed = |w: &mut CollapseWatch, rate: f64| {
            t += dt;
            pairs += step(rate);
            w.check(t, pairs, n)
        };
        // A hard landing: two windows above, one below, two above: no collapse.
        for rate in [8e4, 8e4, 1e3, 8e4, 8e4] {
            assert_eq!(feed(&mut w, rate), None);
        }
        // The third window in a row above the limit is a collapse, with that window's rate.
        let (rate, window) = feed(&mut w, 8e4).expect("collapse");
        assert!((rate - 8e4).abs() < 1.0 && window == dt, "{rate} {window}");
        // A window shorter than the minimum is not judged.
        let mut w = CollapseWatch::new(0.0, 0);
        assert_eq!(w.check(0.5 * COLLAPSE_WINDOW_S, 1 << 40, n), None);
        assert_eq!(w.above, 0);
    }
}
