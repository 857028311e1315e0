//! Checkpoints: the complete dynamical state of an engine at one time, and the rebuild that makes
//! an engine restored from it continue exactly as the original does.
//!
//! The delayed states, the kept collisions and the queue of a running engine carry round-off
//! history that a restored engine cannot have. So the run driver calls [`Engine::rebuild`] at
//! every checkpoint time, whether or not a checkpoint is written: it synchronises every particle,
//! relinks the cell lists in index order and re-predicts every particle from scratch. An engine
//! restored with [`Engine::from_state`] does the same rebuild, and from then on the two are the
//! same bit for bit.

use glam::DVec3;

use super::{Drive, Engine, NO_EVENT, ParticleInit, Setup};
use crate::error::EngineError;
use crate::event::EventCounts;

/// Everything that evolves in an engine, at one synchronised time.
#[derive(Debug, Clone, PartialEq)]
pub struct EngineState {
    /// Time, in s.
    pub time_s: f64,
    /// The plate drive.
    pub drive: Drive,
    /// TC duration in force, in s.
    pub tc_s: f64,
    /// Centres, in m.
    pub positions_m: Vec<DVec3>,
    /// Velocities, in m/s.
    pub velocities_m_s: Vec<DVec3>,
    /// Angular velocities, in rad/s.
    pub angular_velocities_rad_s: Vec<DVec3>,
    /// Periodic images crossed, per axis.
    pub images: Vec<[i32; 3]>,
    /// Per-particle collision counters (lazy invalidation).
    pub collision_counts: Vec<u32>,
    /// Time of each particle's last collision, in s (TC model; −∞ for none).
    pub last_collision_s: Vec<f64>,
    /// Cell coordinates in the fine grid.
    pub fine_cells: Vec<[u32; 3]>,
    /// Cell coordinates in the coarse grid (large particles in two-grid mode; else unused).
    pub coarse_cells: Vec<[u32; 3]>,
    /// Events so far.
    pub counts: EventCounts,
}

impl Engine {
    /// Synchronise every particle, relink the cell lists in index order and re-predict every
    /// particle. Deterministic: the result depends only on the state that [`Engine::state`]
    /// returns.
    pub fn rebuild(&mut self) {
        self.synchronise();
        // Back to the cell scan, as a restored engine starts (the mode is chosen again).
        self.reset_mode();
        self.fine.relink(&self.slot);
        if self.two_grid {
            self.coarse.relink(&self.slot);
        }
        self.pending.fill(NO_EVENT);
        self.coll.fill(super::candidates::Candidates::EMPTY);
        for i in 0..self.kin.len() {
            self.predict(i);
        }
    }

    /// The complete dynamical state now (synchronises every particle).
    pub fn state(&mut self) -> EngineState {
        self.synchronise();
        // By label: the slots are the engine's storage order.
        let slots = || self.slot.iter().map(|&i| i as usize);
        EngineState {
            time_s: self.time,
            drive: self.drive,
            tc_s: self.setup.tc_s,
            positions_m: slots().map(|i| self.kin[i].r).collect(),
            velocities_m_s: slots().map(|i| self.kin[i].v).collect(),
            angular_velocities_rad_s: slots().map(|i| self.omega[i]).collect(),
            images: slots().map(|i| self.images[i]).collect(),
            collision_counts: slots().map(|i| self.count[i]).collect(),
            last_collision_s: slots().map(|i| self.last_collision[i]).collect(),
            fine_cells: slots().map(|i| self.fine.coords[i]).collect(),
            coarse_cells: slots().map(|i| if self.big[i] { self.coarse.coords[i] } else { [0; 3] }).collect(),
            counts: self.counts,
        }
    }

    /// An engine for `setup` with the particles' sizes, masses and species from `particles`, in
    /// the state `state`, rebuilt (see [`Engine::rebuild`]). The plate must be at z = 0 at
    /// `state.time_s` (checkpoints are taken at upward zero crossings or with the plate at rest).
    pub fn from_state(setup: Setup, particles: &[ParticleInit], state: &EngineState) -> Result<Engine, EngineError> {
        let n = particles.len();
        let lengths = [
            state.positions_m.len(),
            state.velocities_m_s.len(),
            state.angular_velocities_rad_s.len(),
            state.images.len(),
            state.collision_counts.len(),
            state.last_collision_s.len(),
            state.fine_cells.len(),
            state.coarse_cells.len(),
        ];
        if lengths.iter().any(|&l| l != n) {
            return Err(EngineError::Setup { what: format!("checkpoint holds {lengths:?} entries for {n} particles") });
        }
        if state.drive.z(state.time_s).abs() > 1e-12 * (1.0 + state.drive.amplitude_m) {
            return Err(EngineError::Setup {
                what: format!("checkpoint at t = {} s is not at a plate zero crossing", state.time_s),
            });
        }
        let placed: Vec<ParticleInit> =
            particles.iter().zip(&state.positions_m).map(|(p, &r)| ParticleInit { position_m: r, ..*p }).collect();
        let mut engine = Engine::new(setup, &placed)?;
        engine.time = state.time_s;
        engine.drive = state.drive;
        engine.setup.tc_s = state.tc_s;
        // A new engine stores label l in slot l; mapped anyway.
        for l in 0..n {
            let i = engine.slot[l] as usize;
            engine.kin[i].t = state.time_s;
            engine.kin[i].v = state.velocities_m_s[l];
            engine.omega[i] = state.angular_velocities_rad_s[l];
            // Plus any image the new engine's list making wrapped the centre through.
            engine.images[i] = std::array::from_fn(|k| state.images[l][k] + engine.images[i][k]);
            engine.count[i] = state.collision_counts[l];
            engine.last_collision[i] = state.last_collision_s[l];
            engine.fine.coords[i] = state.fine_cells[l];
            if engine.two_grid && engine.big[i] {
                engine.coarse.coords[i] = state.coarse_cells[l];
            }
        }
        engine.counts = state.counts;
        engine.rebuild();
        Ok(engine)
    }
}
