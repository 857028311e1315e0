//! The read-only view of the state that observers receive, and the observer trait.
//!
//! The engine hands a [`StateView`] to observers at a sampling time, every particle shown at
//! that time: synchronised (brought there in the engine's own state), or, when the sample is
//! taken only for observers that answer [`Observer::synchronises`] with `false` (no series
//! sample, checkpoint or stage end falls then), computed into the view only, which leaves the
//! trajectory as it is. Observers cannot change the state or push work into the
//! engine (the invariant DynamO's output plugins keep).

use glam::DVec3;

use crate::species::Species;

/// The plate at the moment of a view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateView {
    /// Plate height z_p(t) = A sin(2π f t'), in metres (t' counts from the current drive's origin).
    pub z_m: f64,
    /// Plate velocity V_p(t), in m/s.
    pub velocity_m_s: f64,
    /// Plate phase 2π f t' reduced to [0, 2π), in radians; 0 is the upward zero crossing.
    pub phase_rad: f64,
    /// Amplitude A of the current drive, in metres (0 when the plate rests).
    pub amplitude_m: f64,
    /// Frequency f of the current drive, in Hz (0 when the plate rests).
    pub frequency_hz: f64,
}

/// Geometry of the container as observers need it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContainerView {
    /// Extent in x, in metres (the container spans 0 ≤ x ≤ lx).
    pub lx_m: f64,
    /// Extent in y, in metres.
    pub ly_m: f64,
    /// Extent in z for a fully periodic box; the lid height above z = 0 for a tube, in metres.
    pub lz_m: f64,
    /// True when x and y are periodic (no side walls).
    pub periodic_lateral: bool,
    /// True for the fully periodic validation box (no gravity, no plate, z periodic too).
    pub periodic_z: bool,
    /// Lowest plate position −A of the current drive, in metres: the zero of heights (the paper's height rule, §IV C).
    pub floor_m: f64,
}

/// A read-only view of every particle at one common time.
#[derive(Debug, Clone, Copy)]
pub struct StateView<'a> {
    /// Simulation time, in seconds.
    pub time_s: f64,
    /// Gravitational acceleration g (positive; acts along −z), in m/s².
    pub gravity_m_s2: f64,
    /// Diameter of the large species d_L, in metres (the paper's unit of length).
    pub d_large_m: f64,
    /// Mass of a large particle m_L, in kg (with g and d_L, the paper's unit of temperature).
    pub m_large_kg: f64,
    /// The plate.
    pub plate: PlateView,
    /// The container.
    pub container: ContainerView,
    /// Centres, in metres, wrapped into the box for periodic directions.
    pub positions_m: &'a [DVec3],
    /// Velocities, in m/s.
    pub velocities_m_s: &'a [DVec3],
    /// Angular velocities, in rad/s.
    pub angular_velocities_rad_s: &'a [DVec3],
    /// How many times each particle has been wrapped across each periodic direction
    /// (unwrapped position = position + images · (lx, ly, lz)).
    pub images: &'a [[i32; 3]],
    /// Species of each particle.
    pub species: &'a [Species],
    /// Radius of each particle, in metres.
    pub radii_m: &'a [f64],
    /// Mass of each particle, in kg.
    pub masses_kg: &'a [f64],
}

impl StateView<'_> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions_m.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.positions_m.is_empty()
    }

    /// Position of particle `i` unwrapped across periodic boundaries, in metres.
    pub fn unwrapped_position_m(&self, i: usize) -> DVec3 {
        let [ix, iy, iz] = self.images[i];
        let c = &self.container;
        self.positions_m[i] + DVec3::new(ix as f64 * c.lx_m, iy as f64 * c.ly_m, iz as f64 * c.lz_m)
    }
}

/// When an observer wants to see the state.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Sampling {
    /// Every `interval_s` seconds of simulated time.
    Interval {
        /// Time between samples, in seconds.
        interval_s: f64,
    },
    /// At a fixed plate phase, once every `every_cycles` cycles (phase-resolved averages).
    PlatePhase {
        /// Plate phase in radians, 0 at the upward zero crossing.
        phase_rad: f64,
        /// Take one sample every this many cycles (at least 1).
        every_cycles: u32,
    },
    /// Never during a stage; only [`Observer::stage_ended`] sees the state.
    StageEnds,
}

/// A read-only observer of the simulation.
pub trait Observer {
    /// When this observer wants samples.
    fn sampling(&self) -> Sampling;
    /// Receive one view of the state (every particle at the view's time).
    fn observe(&mut self, view: &StateView<'_>);
    /// Whether a sample taken for this observer alone synchronises the particles (brings every
    /// one to the sample's time in the engine's own state, which changes the rounding of the
    /// trajectory from there on). An observer that answers `false` sees the same views but
    /// leaves the trajectory bitwise what it is without it ([`crate::Engine::view_unsynchronised`]).
    /// Default: `true`.
    fn synchronises(&self) -> bool {
        true
    }
    /// Whether the observer samples during the stage named `stage` (default: every stage).
    fn observes_stage(&self, stage: &str) -> bool {
        let _ = stage;
        true
    }
    /// Receive the synchronised state at the end of a stage it observes (a stop stage: the
    /// bed at rest, as the experiment imaged it). Default: nothing.
    fn stage_ended(&mut self, stage: &str, kind: crate::stage::StageKind, view: &StateView<'_>) {
        let _ = (stage, kind, view);
    }
    /// Everything the observer has accumulated, as opaque bytes for a checkpoint, such that
    /// [`Observer::restore_state`] on an observer built from the same config continues exactly.
    /// Default: `None`, the observer cannot be checkpointed (a run with it cannot be resumed).
    fn save_state(&self) -> Option<Vec<u8>> {
        None
    }
    /// Continue from bytes of [`Observer::save_state`]; an error names what does not fit.
    fn restore_state(&mut self, state: &[u8]) -> Result<(), String> {
        let _ = state;
        Err("this observer cannot be restored from a checkpoint".into())
    }
}
