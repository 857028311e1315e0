//! Frames of a high-speed movie: the state kept at the frame times of the last cycles of one
//! stage (centres, vertical velocities, plate), for a renderer outside this crate to draw and for
//! tracked velocities to be checked against, with the sidewall-convection observer fed exactly
//! the same frames.
//!
//! The recorder samples at a fixed interval (1 / frame rate) during the stage it films and keeps
//! only the samples of the last `cycles` cycles: the first sample of a stage arrives one interval
//! after the stage starts (the driver's `Sampling::Interval`), which fixes the start, and the
//! stage's length in cycles is known from its config. Its samples do not synchronise the
//! particles (`Observer::synchronises`), so a filmed run follows bitwise the trajectory of the
//! same run without the camera.
//!
//! [`Film`] (the `movie` observer of a run config) is a recorder of the last cycles of the stage
//! it names and the settings of the camera and the tracker: the figures render, track and reduce
//! its frames once the run has ended.

use granseg_physics::config::Stage;
use granseg_physics::{Observer, Sampling, StateView};

use crate::convection::SidewallConvection;
use crate::dataset::{Dataset, Datasets, join};
use crate::error::{Error, positive};

/// Default frame rate of a movie: the paper's Phantom camera, frames per second.
pub const DEFAULT_MOVIE_FPS: f64 = 1077.0;

/// Widest wall layer a movie takes, in d_L: its detector is calibrated on isolated spheres
/// that far behind the wall at most (a layer of the whole bed is not a wall layer).
pub const MAX_MOVIE_LAYER_WIDTH_D_LARGE: f64 = 5.0;

/// Default cycles of a movie at `frequency_hz`: the paper's 6 cycles (15 Hz) or 30 (80 Hz),
/// switching at 40 Hz.
pub fn default_movie_cycles(frequency_hz: f64) -> f64 {
    if frequency_hz < 40.0 { 6.0 } else { 30.0 }
}

/// The `movie` observer: a [`FrameRecorder`] of the last `cycles` cycles of one shaking stage
/// and the settings of the camera and the tracker that the figures film it with.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Film {
    /// Pixels per d_L.
    pub px_per_d_large: f64,
    /// Search range of the tracker's linker, in small radii.
    pub search_range_small_radii: f64,
    /// Frames a track may miss and still be continued.
    pub memory: u32,
    recorder: FrameRecorder,
}

impl Film {
    /// Film the last `cycles` cycles of `stage` (shaking at `frequency_hz` for `duration_s`) at
    /// `fps` and `px_per_d_large`, its truth over a layer of `layer_width_m` (tracked with a
    /// search range of 2 small radii and a memory of 5 frames unless the fields are set).
    pub fn new(
        stage: &str,
        frequency_hz: f64,
        duration_s: f64,
        fps: f64,
        cycles: f64,
        px_per_d_large: f64,
        layer_width_m: f64,
    ) -> Result<Self, Error> {
        positive("movie", "px_per_d_large", px_per_d_large)?;
        crate::error::non_negative("movie", "layer_width_d_large", layer_width_m)?;
        let recorder = FrameRecorder::for_stage(stage, frequency_hz, duration_s, fps, cycles, layer_width_m)?;
        Ok(Film { px_per_d_large, search_range_small_radii: 2.0, memory: 5, recorder })
    }

    /// Frames per second.
    pub fn fps(&self) -> f64 {
        self.recorder.fps
    }

    /// Cycles filmed.
    pub fn cycles(&self) -> f64 {
        self.recorder.cycles
    }

    /// Wall layer of the truth and of the detector's calibration (surface-to-wall gap), m.
    pub fn layer_width_m(&self) -> f64 {
        self.recorder.truth.layer_width_m()
    }

    /// The stage filmed.
    pub fn stage(&self) -> &str {
        &self.recorder.stage
    }

    /// The frames recorded so far and their truth.
    pub fn recorder(&self) -> &FrameRecorder {
        &self.recorder
    }
}

impl Observer for Film {
    fn sampling(&self) -> Sampling {
        self.recorder.sampling()
    }

    fn observes_stage(&self, stage: &str) -> bool {
        self.recorder.observes_stage(stage)
    }

    fn observe(&mut self, view: &StateView<'_>) {
        self.recorder.observe(view);
    }

    fn synchronises(&self) -> bool {
        self.recorder.synchronises()
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        crate::state::save(self)
    }

    fn restore_state(&mut self, state: &[u8]) -> Result<(), String> {
        crate::state::restore(self, state)
    }
}

impl Datasets for Film {
    fn datasets(&self, prefix: &str) -> Vec<Dataset> {
        vec![
            Dataset::scalar(&join(prefix, "fps"), "1/s", "frame rate of the movie", self.fps()),
            Dataset::scalar(&join(prefix, "cycles"), "1", "cycles filmed", self.cycles()),
            Dataset::scalar(&join(prefix, "px_per_d_large"), "1", "pixels per d_L", self.px_per_d_large),
        ]
    }
}

/// One recorded frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RecordedFrame {
    /// Simulation time, s.
    pub time_s: f64,
    /// Plate phase in [0, 2π), rad (0 = upward zero crossing).
    pub phase_rad: f64,
    /// Plate height, m.
    pub plate_z_m: f64,
    /// Centres `[x, y, z]`, m, one per particle (the particle's index is its id).
    pub positions_m: Vec<[f64; 3]>,
    /// Vertical velocities, m/s, one per particle.
    pub velocities_z_m_s: Vec<f64>,
}

/// Records frames at `1 / fps` during the last `cycles` cycles of one stage, without
/// synchronising the particles.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FrameRecorder {
    stage: String,
    fps: f64,
    cycles: f64,
    interval_s: f64,
    /// Time from the stage's start to the first filmed frame, s.
    skip_s: f64,
    start_s: Option<f64>,
    radii_m: Vec<f64>,
    species: Vec<u8>,
    frames: Vec<RecordedFrame>,
    truth: SidewallConvection,
}

impl FrameRecorder {
    /// Film the last `cycles` cycles of `stage` (a shaking stage) at `fps` frames per second,
    /// with the convection truth taken over the same frames in a layer of `layer_width_m`.
    pub fn new(stage: &Stage, fps: f64, cycles: f64, layer_width_m: f64) -> Result<Self, Error> {
        FrameRecorder::for_stage(&stage.name, stage.frequency_hz, stage.duration_s, fps, cycles, layer_width_m)
    }

    /// [`FrameRecorder::new`] for the stage named `stage` that shakes at `frequency_hz` for
    /// `duration_s`.
    pub fn for_stage(
        stage: &str,
        frequency_hz: f64,
        duration_s: f64,
        fps: f64,
        cycles: f64,
        layer_width_m: f64,
    ) -> Result<Self, Error> {
        positive("movie", "fps", fps)?;
        positive("movie", "cycles", cycles)?;
        if frequency_hz.is_nan() || frequency_hz <= 0.0 {
            return Err(Error::invalid("movie", "stage", stage, "a shaking stage (frequency_hz > 0)"));
        }
        let stage_cycles = (duration_s * frequency_hz - 1e-9).ceil().max(1.0);
        if cycles > stage_cycles + 1e-9 {
            return Err(Error::invalid("movie", "cycles", cycles, "at most the cycles of the filmed stage"));
        }
        let interval_s = 1.0 / fps;
        Ok(FrameRecorder {
            stage: stage.to_owned(),
            fps,
            cycles,
            interval_s,
            skip_s: (stage_cycles - cycles) / frequency_hz,
            start_s: None,
            radii_m: Vec::new(),
            species: Vec::new(),
            frames: Vec::new(),
            truth: SidewallConvection::new(layer_width_m, Sampling::Interval { interval_s })?,
        })
    }

    /// The frames recorded, in time order.
    pub fn frames(&self) -> &[RecordedFrame] {
        &self.frames
    }

    /// Radii of the particles, m (index = id).
    pub fn radii_m(&self) -> &[f64] {
        &self.radii_m
    }

    /// Species of the particles, 0 = large, 1 = small (`Species::index`).
    pub fn species(&self) -> &[u8] {
        &self.species
    }

    /// The sidewall-convection observer fed exactly the recorded frames.
    pub fn truth(&self) -> &SidewallConvection {
        &self.truth
    }
}

impl Observer for FrameRecorder {
    fn sampling(&self) -> Sampling {
        Sampling::Interval { interval_s: self.interval_s }
    }

    fn observes_stage(&self, stage: &str) -> bool {
        stage == self.stage
    }

    fn synchronises(&self) -> bool {
        false
    }

    fn observe(&mut self, view: &StateView<'_>) {
        let start = *self.start_s.get_or_insert(view.time_s - self.interval_s);
        // half an interval of tolerance: sample times are sums of the interval
        if view.time_s < start + self.skip_s - 0.5 * self.interval_s {
            return;
        }
        if self.radii_m.is_empty() {
            self.radii_m = view.radii_m.to_vec();
            self.species = view.species.iter().map(|s| s.index() as u8).collect();
        }
        self.frames.push(RecordedFrame {
            time_s: view.time_s,
            phase_rad: view.plate.phase_rad,
            plate_z_m: view.plate.z_m,
            positions_m: view.positions_m.iter().map(|p| [p.x, p.y, p.z]).collect(),
            velocities_z_m_s: view.velocities_m_s.iter().map(|v| v.z).collect(),
        });
        self.truth.observe(view);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use granseg_physics::config::StageKind;

    fn stage(cycles: f64) -> Stage {
        Stage {
            name: "shake".into(),
            kind: StageKind::Shake,
            frequency_hz: 15.0,
            amplitude_m: 1e-3,
            duration_s: cycles / 15.0,
            tc_s: 0.0,
            rest_energy_j: 0.0,
        }
    }

    #[test]
    fn refuses_more_cycles_than_the_stage_has_and_a_resting_stage() {
        assert!(FrameRecorder::new(&stage(5.0), 1077.0, 6.0, 1e-3).is_err());
        assert!(FrameRecorder::new(&stage(6.0), 1077.0, 6.0, 1e-3).is_ok());
        let rest = Stage { frequency_hz: 0.0, ..stage(6.0) };
        assert!(FrameRecorder::new(&rest, 1077.0, 1.0, 1e-3).is_err());
        assert!(FrameRecorder::new(&stage(6.0), 0.0, 1.0, 1e-3).is_err());
    }

    #[test]
    fn skips_all_but_the_last_cycles() {
        // 10 cycles at 15 Hz, film the last 4: the first 6 cycles (0.4 s) are skipped
        let r = FrameRecorder::new(&stage(10.0), 1000.0, 4.0, 1e-3).unwrap();
        assert!((r.skip_s - 0.4).abs() < 1e-12);
    }
}
