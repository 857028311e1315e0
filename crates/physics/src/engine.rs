//! The event-driven engine: its state and the event loop; the phases of an event are in the
//! files under `engine/` (setup, scan, predict, apply, checks).
//!
//! Phases of [`Engine::run_until`], in order, for every popped event:
//! 1. pop the earliest leaf of the event queue (one pending event per particle);
//! 2. re-check it: a pair event whose partner collided since the prediction is stale, and the
//!    particle is re-predicted instead (lazy invalidation by per-particle collision counters),
//!    from its kept collision candidates while one is valid (see `engine/candidates.rs`);
//! 3. advance only the particles involved to the event time (delayed states);
//! 4. apply the rule (collision, a cell move, or in list mode a new box and list);
//! 5. re-predict only the particles involved against their neighbouring cells (or, in list
//!    mode, their neighbour list: `engine/neighbours.rs`), the walls, the plate and the lid;
//! 6. every 64 events per particle, choose between the cell scan and the lists.
//!
//! Nothing here allocates after construction (the lists have a fixed capacity).

use glam::DVec3;

use crate::boundary::Lateral;
use crate::collision::Q_SOLID_SPHERE;
use crate::error::EngineError;
use crate::event::{EventCounts, EventKind};
use crate::observer::{ContainerView, PlateView, StateView};
use crate::queue::EventQueue;
use crate::species::Species;

mod apply;
mod candidates;
mod cells;
mod checks;
mod face;
mod lanes;
mod neighbours;
mod predict;
mod scan;
mod setup;
mod state;
mod storage;

pub use checks::OVERLAP_TOLERANCE;
pub use setup::{Drive, ParticleInit, Setup};
pub use state::EngineState;

use candidates::Candidates;
use cells::{AxisRange, Grid, Region};
use face::{Crossing, Level};
use neighbours::Neighbours;
use predict::{NO_EVENT, Pending, Rescan};
use storage::Kins;

/// The event-driven engine. See the module documentation for the phases of an event.
///
/// Particles have two numbers: their *label*, the index the caller knows (the order of the
/// particles given to [`Engine::new`], of [`StateView`] and [`EngineState`]), and their *slot*,
/// where the engine stores them. The slots follow the cells (see [`Engine::reorder`]), so that
/// neighbours lie close in memory; nothing that decides a trajectory depends on the slots: the
/// queue breaks ties by label (its ranks), the cell lists are relinked in label order and keep
/// their order when the slots change, and sums over particles run in label order.
#[derive(Debug, Clone)]
pub struct Engine {
    setup: Setup,
    gravity: f64,
    time: f64,
    drive: Drive,
    kin: Kins,
    omega: Vec<DVec3>,
    mass: Vec<f64>,
    /// Label of each slot.
    label: Vec<u32>,
    /// Slot of each label.
    slot: Vec<u32>,
    /// Species, by label.
    species: Vec<Species>,
    /// Radii, by label.
    radii: Vec<f64>,
    /// Masses, by label.
    masses: Vec<f64>,
    images: Vec<[i32; 3]>,
    count: Vec<u32>,
    last_collision: Vec<f64>,
    pending: Vec<Pending>,
    /// Earliest collisions (pair or side wall) of the scans since the last full one, kept across
    /// cell crossings, which scan only the cells that entered the region, and stale pops, which
    /// need no scan while one is valid.
    coll: Vec<Candidates>,
    queue: EventQueue,
    /// Grid every particle is tracked in; lists hold the particles not in `coarse`.
    fine: Grid,
    /// Grid of the large particles (two-grid mode only); they are tracked in both.
    coarse: Grid,
    /// Whether particle i is tracked (and linked) in the coarse grid.
    big: Vec<bool>,
    two_grid: bool,
    /// Fine cells a fine-list particle scans for fine-list partners.
    region_ff: Region,
    /// Fine cells a big particle scans for fine-list partners.
    region_bf: Region,
    /// Coarse cells a big particle scans for big partners.
    region_bb: Region,
    /// Coarse rows a fine-list particle scans for big partners, per fine row and axis.
    ranges_fb: [Vec<AxisRange>; 3],
    /// Contact distance between a fine-list and a big particle (upper bound), in m.
    sigma_fb: f64,
    any_periodic: bool,
    /// Box length along periodic axes (0 along closed ones), for the minimum image.
    image_len: [f64; 3],
    /// Half of it (∞ along closed axes).
    image_half: [f64; 3],
    counts: EventCounts,
    box_len: [f64; 3],
    // Scratch buffers for synchronised views (by label).
    view_positions: Vec<DVec3>,
    view_velocities: Vec<DVec3>,
    view_omega: Vec<DVec3>,
    view_images: Vec<[i32; 3]>,
    // Scratch of a reordering: sort keys, the permutation both ways, cycle marks.
    order_keys: Vec<u64>,
    old_of_new: Vec<u32>,
    new_of_old: Vec<u32>,
    order_done: Vec<bool>,
    /// Events since the last reordering.
    events_since_order: u64,
    /// Events between two reorderings (never, for fewer than [`REORDER_FROM`] particles).
    reorder_every: u64,
    d_large: f64,
    m_large: f64,
    paranoid_countdown: u32,
    /// Σ r_ij · J_ij over all pair collisions, in J (collisional virial).
    virial: f64,
    /// Neighbour lists with a shell (`engine/neighbours.rs`), if the engine's grids allow them.
    nbr: Option<Neighbours>,
    /// List mode: the grids track the box centres and predictions scan the lists (else the cell
    /// scan). Chosen by [`Engine::mode_step`].
    lists_on: bool,
    /// Events until the mode is chosen again.
    mode_countdown: u64,
    /// Cell events and collisions at the start of the window of the mode choice.
    mode_mark: (u64, u64),
    /// Windows in a row below the threshold of list mode, in the cell scan.
    mode_low: u32,
    /// Scratch of list making.
    nbr_scratch: Vec<u32>,
    /// Scratch of the pair search: one batch of lanes its pair tests are gathered in.
    pair_lanes: Vec<lanes::Batch>,
    /// Sine and cosine of the plate's last phase a prediction asked for.
    plate_phase: crate::dynamics::PhaseCache,
}

impl Engine {
    /// Collisional virial: the sum over every pair collision so far of r_ij · J_ij (separation
    /// times the impulse on i), in J. The pressure of a homogeneous gas over an interval Δt is
    /// P V = N k T + ΔW / (3 Δt) with ΔW the growth of this sum (Allen & Tildesley, §5.5).
    /// Not part of [`EngineState`]: a restored engine starts it at 0.
    pub fn collision_virial(&self) -> f64 {
        self.virial
    }

    /// Current simulation time, in s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.kin.len()
    }

    /// Always false: an engine holds at least one particle.
    pub fn is_empty(&self) -> bool {
        self.kin.is_empty()
    }

    /// Events processed so far, by kind.
    pub fn counts(&self) -> EventCounts {
        self.counts
    }

    /// The current drive of the plate.
    pub fn drive(&self) -> Drive {
        self.drive
    }

    /// The setup the engine was built with.
    pub fn setup(&self) -> &Setup {
        &self.setup
    }

    /// Change the TC duration (e.g. for the stop stage), in s; 0 switches the model off.
    pub fn set_tc(&mut self, tc_s: f64) {
        self.setup.tc_s = tc_s;
    }

    /// Replace the plate drive now. The caller chooses a time where the plate path stays
    /// continuous (a zero crossing, docs/physics.md). Every particle is re-predicted.
    pub fn set_drive(&mut self, drive: Drive) -> Result<(), EngineError> {
        if drive.amplitude_m > self.setup.max_amplitude_m * (1.0 + 1e-12) {
            return Err(EngineError::Setup {
                what: format!(
                    "amplitude {} m exceeds the largest amplitude {} m the engine was built for",
                    drive.amplitude_m, self.setup.max_amplitude_m
                ),
            });
        }
        self.synchronise();
        self.drive = drive;
        for i in 0..self.kin.len() {
            self.predict(i);
        }
        Ok(())
    }

    /// Process every event before `t_end`, then bring all particles to `t_end`.
    pub fn run_until(&mut self, t_end: f64) -> Result<(), EngineError> {
        self.process_until(t_end)?;
        self.synchronise();
        Ok(())
    }

    /// Process every event before `t_end` and set the clock to `t_end`, leaving each particle
    /// at the time of its last event: the trajectory is bitwise that of one call for the whole
    /// span ([`Engine::run_until`] brings every particle to `t_end`, which changes the rounding
    /// of the trajectory from there on). [`Engine::view_unsynchronised`] shows the state then.
    pub fn process_until(&mut self, t_end: f64) -> Result<(), EngineError> {
        let system = self.kin.len();
        self.queue.update(system, t_end);
        let mut stall_time = self.time;
        let mut stall_events = 0u32;
        loop {
            if self.events_since_order >= self.reorder_every {
                self.reorder();
            }
            let (leaf, t) = self.queue.min();
            if leaf == system {
                break;
            }
            // Written so that a NaN time fails too.
            if t.partial_cmp(&self.time).is_none_or(|o| o == std::cmp::Ordering::Less) {
                return Err(EngineError::NonFiniteTime {
                    time: self.time,
                    particle: self.label[leaf] as usize,
                    event_time: t,
                });
            }
            self.time = t;
            self.process(leaf)?;
            if self.nbr.is_some() {
                self.mode_step();
            }
            self.events_since_order += 1;
            stall_events += 1;
            if stall_events == 1 << 22 {
                if self.time - stall_time <= 1e-12 * (1.0 + self.time.abs()) {
                    let ev = self.pending[leaf];
                    return Err(EngineError::Stalled {
                        time: self.time,
                        events: stall_events as u64,
                        particle: self.label[leaf] as usize,
                        kind: ev.kind,
                    });
                }
                stall_time = self.time;
                stall_events = 0;
            }
        }
        self.queue.update(system, f64::INFINITY);
        self.time = t_end;
        Ok(())
    }

    /// Process the pending event of particle `i` at the current time.
    fn process(&mut self, i: usize) -> Result<(), EngineError> {
        let ev = self.pending[i];
        // In large systems (those whose storage is reordered) the particles' data miss the
        // cache: ask for the lines the event reads first, so that the misses overlap.
        if self.reorder_every != u64::MAX {
            self.prefetch_particle(i);
            if ev.kind == EventKind::Pair {
                self.prefetch_particle(ev.partner as usize);
            }
        }
        match ev.kind {
            EventKind::Pair => {
                let j = ev.partner as usize;
                if self.count[j] != ev.partner_count {
                    self.counts.stale += 1;
                    self.advance(i);
                    self.predict_from(i, Rescan::Stale);
                    return Ok(());
                }
                self.advance(i);
                self.advance(j);
                self.collide_pair(i, j);
                self.counts.pair += 1;
                self.predict(i);
                self.predict(j);
                self.paranoid_check(i, Some(j), ev.kind)?;
            }
            EventKind::Wall | EventKind::Plate | EventKind::Lid => {
                self.advance(i);
                self.collide_wall(i, ev.kind, ev.face);
                self.predict(i);
                self.paranoid_check(i, None, ev.kind)?;
            }
            EventKind::Cell if ev.level == Level::Box => {
                self.advance(i);
                self.relist(i);
                self.counts.cell += 1;
                self.predict(i);
            }
            EventKind::Cell => {
                self.advance(i);
                let crossing = Crossing { face: ev.face, level: ev.level };
                let full = self.cross_cell(i, crossing);
                self.counts.cell += 1;
                self.predict_from(i, if full { Rescan::Full } else { Rescan::Entered(crossing) });
            }
            EventKind::None | EventKind::System => {
                self.advance(i);
                self.predict(i);
            }
        }
        Ok(())
    }

    /// Minimum image of a separation. Positions stay wrapped into the box (a cell crossing at
    /// the edge wraps them), so |d| < L and one comparison per axis suffices; closed axes have
    /// L = 0 and L/2 = ∞.
    #[inline]
    fn minimum_image(&self, d: DVec3) -> DVec3 {
        if !self.any_periodic {
            return d;
        }
        let (l, h) = (self.image_len, self.image_half);
        let fold = |d: f64, l: f64, h: f64| {
            if d > h {
                d - l
            } else if d < -h {
                d + l
            } else {
                d
            }
        };
        DVec3::new(fold(d.x, l[0], h[0]), fold(d.y, l[1], h[1]), fold(d.z, l[2], h[2]))
    }

    /// Translational and rotational kinetic energy of all particles now, in J. Exact at any
    /// time (each particle's velocity is advanced to now).
    pub fn kinetic_energy(&self) -> (f64, f64) {
        let mut trans = 0.0;
        let mut rot = 0.0;
        for &i in &self.slot {
            let i = i as usize;
            let k = &self.kin[i];
            let mut v = k.v;
            v.z -= self.gravity * (self.time - k.t);
            trans += 0.5 * self.mass[i] * v.length_squared();
            rot += 0.5 * Q_SOLID_SPHERE * self.mass[i] * k.radius * k.radius * self.omega[i].length_squared();
        }
        (trans, rot)
    }

    /// Total momentum now, in kg m/s.
    pub fn momentum(&self) -> DVec3 {
        let mut p = DVec3::ZERO;
        for &i in &self.slot {
            let i = i as usize;
            let k = &self.kin[i];
            let mut v = k.v;
            v.z -= self.gravity * (self.time - k.t);
            p += self.mass[i] * v;
        }
        p
    }

    /// A read-only view of the synchronised state (call after [`Engine::run_until`]).
    pub fn view(&mut self) -> StateView<'_> {
        self.synchronise();
        self.fill_view()
    }

    /// The view of [`Engine::view`] without synchronising the particles: each one's free flight
    /// from its own time to the current time computed as [`Engine::view`]'s synchronisation
    /// computes it (the same bits), but only into the view, so that the trajectory stays as it
    /// is (call after [`Engine::process_until`] or [`Engine::run_until`]).
    pub fn view_unsynchronised(&mut self) -> StateView<'_> {
        self.fill_view()
    }

    /// The view of the state at the current time; a particle not yet there is shown where its
    /// free flight takes it ([`Engine::advance`]'s arithmetic).
    fn fill_view(&mut self) -> StateView<'_> {
        for (l, &i) in self.slot.iter().enumerate() {
            let i = i as usize;
            let k = &self.kin[i];
            let (mut r, mut v) = (k.r, k.v);
            let dt = self.time - k.t;
            if dt != 0.0 {
                r += v * dt;
                r.z -= 0.5 * self.gravity * dt * dt;
                v.z -= self.gravity * dt;
            }
            self.view_positions[l] = r;
            self.view_velocities[l] = v;
            self.view_omega[l] = self.omega[i];
            self.view_images[l] = self.images[i];
            // In list mode a centre is wrapped only when it leaves its box, so it may lie up to
            // the shell outside the periodic box: the view wraps it (the cell scan wraps at the
            // crossings, and its views stay as they were).
            for axis in 0..3 {
                let len = self.image_len[axis];
                if self.lists_on && len > 0.0 {
                    let x = self.view_positions[l][axis];
                    if x >= len {
                        self.view_positions[l][axis] = x - len;
                        self.view_images[l][axis] += 1;
                    } else if x < 0.0 {
                        self.view_positions[l][axis] = x + len;
                        self.view_images[l][axis] -= 1;
                    }
                }
            }
        }
        let phase = self.drive.phase(self.time).rem_euclid(2.0 * std::f64::consts::PI);
        let periodic_z = self.setup.boundary == Lateral::PeriodicBox;
        StateView {
            time_s: self.time,
            gravity_m_s2: self.gravity,
            d_large_m: self.d_large,
            m_large_kg: self.m_large,
            plate: PlateView {
                z_m: self.drive.z(self.time),
                velocity_m_s: self.drive.velocity(self.time),
                phase_rad: if self.drive.frequency_hz > 0.0 { phase } else { 0.0 },
                amplitude_m: self.drive.amplitude_m,
                frequency_hz: self.drive.frequency_hz,
            },
            container: ContainerView {
                lx_m: self.setup.width_m,
                ly_m: self.setup.width_m,
                lz_m: self.setup.height_m,
                periodic_lateral: self.setup.boundary != Lateral::Walls,
                periodic_z,
                floor_m: if periodic_z { 0.0 } else { -self.drive.amplitude_m },
            },
            positions_m: &self.view_positions,
            velocities_m_s: &self.view_velocities,
            angular_velocities_rad_s: &self.view_omega,
            images: &self.view_images,
            species: &self.species,
            radii_m: &self.radii,
            masses_kg: &self.masses,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{RunConfig, run::build_engine};

    /// Storage order is not physics: an engine whose particles are re-sorted after every
    /// millisecond gives the same bits as one re-sorted only on its own schedule (two grids, side
    /// walls, a shaken plate: the typical sample).
    #[test]
    fn reordering_the_storage_leaves_the_trajectory_bit_for_bit() {
        let text = "seed = 3\n[sample]\nd_small_mm = 1.19\nlayers_large = 1.0\nlayers_small = 1.0\n\
                    [[stage]]\nname = \"shake\"\nfrequency_hz = 15.0\ngamma = 4.5\ncycles = 10\n";
        let (_, v) = RunConfig::parse(text).unwrap();
        let mut a = build_engine(&v).unwrap();
        assert!(a.two_grid);
        let omega = 2.0 * std::f64::consts::PI * 15.0;
        a.set_drive(Drive { amplitude_m: 4.5 * 9.81 / (omega * omega), frequency_hz: 15.0, origin_s: 0.0 }).unwrap();
        let mut b = a.clone();
        let mut t = 0.0;
        for _ in 0..200 {
            t += 1e-3;
            a.run_until(t).unwrap();
            b.run_until(t).unwrap();
            b.reorder();
        }
        // The slots moved: labels are no longer in slot order.
        assert!(b.label.iter().enumerate().any(|(s, &l)| s != l as usize));
        assert_eq!(a.counts(), b.counts());
        assert!(a.counts().pair > 10_000);
        let (sa, sb) = (a.state(), b.state());
        assert_eq!(sa, sb);
        let bits =
            |s: &EngineState| s.positions_m.iter().flat_map(|p| p.to_array().map(f64::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&sa), bits(&sb));
    }
}
