//! The event-driven engine: state, cell list, prediction and the event loop.
//!
//! Phases of [`Engine::run_until`], in order, for every popped event:
//! 1. pop the earliest leaf of the event queue (one pending event per particle);
//! 2. re-check it: a pair event whose partner collided since the prediction is stale, and the
//!    particle is re-predicted instead (lazy invalidation by per-particle collision counters),
//!    from its kept collision candidates while one is valid (see `engine/candidates.rs`);
//! 3. advance only the particles involved to the event time (delayed states);
//! 4. apply the rule (collision, or a cell move);
//! 5. re-predict only the particles involved against their 27 neighbouring cells, the walls,
//!    the plate and the lid.
//!
//! Nothing here allocates after construction.

use glam::DVec3;

use crate::collision::{self, Body, Q_SOLID_SPHERE, Surface};
use crate::dynamics::{self, Gap, SinusoidGap};
use crate::error::EngineError;
use crate::event::{EventCounts, EventKind};
use crate::observer::{ContainerView, PlateView, StateView};
use crate::queue::EventQueue;
use crate::species::Species;

mod candidates;
mod cells;
mod neighbours;
mod state;

pub use state::EngineState;

use crate::boundary::Lateral;
use crate::permutation::permute;
use candidates::Candidates;
use cells::{AxisRange, CellSet, Grid, MAX_REACH, NONE, Region, cross_ranges};
use neighbours::{BOX_FACE, Neighbours, WideRegions};

/// Everything the engine needs to know about the system, in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    /// Container extent in x and y, in m (the cube side for a periodic box).
    pub width_m: f64,
    /// Lid height above z = 0 (the tube length), in m; the cube side for a periodic box.
    pub height_m: f64,
    /// Lateral boundary.
    pub boundary: Lateral,
    /// Gravitational acceleration g, in m/s² (ignored, taken as 0, for a periodic box).
    pub gravity_m_s2: f64,
    /// Particle–particle contact constants.
    pub particle: Surface,
    /// Particle–wall contact constants of the side walls and the lid.
    pub wall: Surface,
    /// Particle–plate contact constants (the wall's unless the config gives the plate its own
    /// μ or β).
    pub plate: Surface,
    /// Use the velocity-dependent restitution e(v_n) of Bizon et al. (1998).
    pub velocity_dependent: bool,
    /// Duration t_c of the TC model (Luding & McNamara 1998), in s; 0 switches it off.
    pub tc_s: f64,
    /// Resting-contact rule at the plate: a sphere never leaves the plate with a relative normal
    /// speed below this; where e·v_n would be slower it leaves at exactly this speed, in m/s
    /// (see docs/physics.md).
    pub rest_speed_m_s: f64,
    /// Largest plate amplitude of the whole run, in m (sizes the cell grid below z = 0).
    pub max_amplitude_m: f64,
    /// Check for overlaps after every event (and the whole system every 1000 events).
    pub paranoid: bool,
}

/// One particle to start from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleInit {
    /// Centre, in m.
    pub position_m: DVec3,
    /// Velocity, in m/s.
    pub velocity_m_s: DVec3,
    /// Angular velocity, in rad/s.
    pub angular_velocity_rad_s: DVec3,
    /// Radius, in m.
    pub radius_m: f64,
    /// Mass, in kg.
    pub mass_kg: f64,
    /// Species.
    pub species: Species,
}

/// The sinusoidal drive of the plate: z_p(t) = A sin(ω (t − t₀)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Amplitude A, in m.
    pub amplitude_m: f64,
    /// Frequency f, in Hz.
    pub frequency_hz: f64,
    /// Time origin t₀ of the phase, in s.
    pub origin_s: f64,
}

impl Drive {
    /// The plate at rest.
    pub const REST: Drive = Drive { amplitude_m: 0.0, frequency_hz: 0.0, origin_s: 0.0 };

    fn omega(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.frequency_hz
    }

    /// Phase ω (t − t₀), in rad (not reduced).
    pub fn phase(&self, t: f64) -> f64 {
        self.omega() * (t - self.origin_s)
    }

    /// Plate height at time t, in m.
    pub fn z(&self, t: f64) -> f64 {
        self.amplitude_m * self.phase(t).sin()
    }

    /// Plate velocity at time t, in m/s.
    pub fn velocity(&self, t: f64) -> f64 {
        self.amplitude_m * self.omega() * self.phase(t).cos()
    }
}

/// Kinematic state of a particle at its own time `t` (delayed states): 64 bytes, what the
/// neighbour scan reads.
#[derive(Debug, Clone, Copy)]
struct Kin {
    r: DVec3,
    v: DVec3,
    t: f64,
    radius: f64,
}

/// A [`Kin`] in a 64-byte-aligned piece of storage, so that each state fills one cache line (a
/// large `Vec` starts 16 bytes past a page, where every state would straddle two). The state's
/// own type stays 8-aligned: copied to the stack, a 64-aligned type makes the compiler realign
/// the stack (measured: +3–6 % of CPU time at N = 1 152).
#[derive(Debug, Clone, Copy)]
#[repr(align(64))]
struct KinSlot(Kin);

/// The particles' states, indexed by slot.
#[derive(Debug, Clone)]
struct Kins(Vec<KinSlot>);

impl std::ops::Index<usize> for Kins {
    type Output = Kin;
    #[inline(always)]
    fn index(&self, i: usize) -> &Kin {
        &self.0[i].0
    }
}

impl std::ops::IndexMut<usize> for Kins {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut Kin {
        &mut self.0[i].0
    }
}

impl Kins {
    fn len(&self) -> usize {
        self.0.len()
    }

    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// The one pending event of a particle.
#[derive(Debug, Clone, Copy)]
struct Pending {
    time: f64,
    partner: u32,
    partner_count: u32,
    kind: EventKind,
    face: u8,
}

const NO_EVENT: Pending =
    Pending { time: f64::INFINITY, partner: NONE, partner_count: 0, kind: EventKind::None, face: 0 };

/// Gap below which a sphere counts as touching the plate or lid, relative to its radius.
const TOUCH_TOLERANCE: f64 = 1e-12;
/// Overlap allowed before paranoid mode reports one, relative to the contact distance.
pub const OVERLAP_TOLERANCE: f64 = 1e-9;

/// Which partners a prediction scans.
#[derive(Debug, Clone, Copy)]
enum Rescan {
    /// All neighbours (after a collision, or when the kept candidates do not serve).
    Full,
    /// Right after a crossing of this face: the cells that entered the region, if a kept
    /// candidate is still valid.
    Entered(u8),
    /// After a stale pop: none, if a kept candidate is still valid.
    Stale,
}

/// Something shown every candidate partner of a particle by [`Engine::visit`], the particle
/// itself included: the scan does not skip it, which would cost a branch per partner (a pair
/// search rejects it anyway: with its state at the current time, zero separation is not an
/// approach).
trait Visitor {
    /// Partner `j` (possibly the particle itself), whose image next to the particle is shifted by
    /// `shift`.
    fn see(&mut self, engine: &Engine, j: usize, shift: DVec3);
}

/// The earliest pair collisions of a particle with state `k` at time `now`; `PERIODIC` says
/// whether image shifts apply (with none, the shift is skipped), `GRAVITY` whether g ≠ 0 (with
/// g = 0, the periodic box, the terms in g are skipped: they are exact zeros there, so the
/// results are the same bits).
struct PairSearch<const PERIODIC: bool, const GRAVITY: bool> {
    /// The particle's centre, velocity and radius.
    r: DVec3,
    v: DVec3,
    radius: f64,
    now: f64,
    g: f64,
    best: Candidates,
    /// Partners may be kept already (an incremental scan).
    again: bool,
}

impl<const PERIODIC: bool, const GRAVITY: bool> Visitor for PairSearch<PERIODIC, GRAVITY> {
    #[inline(always)]
    fn see(&mut self, e: &Engine, j: usize, shift: DVec3) {
        let kj = &e.kin[j];
        let dt = self.now - kj.t;
        let g = self.g;
        // Partner's state now.
        let (dv, rj) = if GRAVITY {
            (
                DVec3::new(self.v.x - kj.v.x, self.v.y - kj.v.y, self.v.z - (kj.v.z - g * dt)),
                DVec3::new(kj.r.x + kj.v.x * dt, kj.r.y + kj.v.y * dt, kj.r.z + kj.v.z * dt - 0.5 * g * dt * dt),
            )
        } else {
            (self.v - kj.v, kj.r + kj.v * dt)
        };
        // The cell's image shift instead of a minimum-image search (the same image for every
        // pair that can reach contact).
        let dr = if PERIODIC { (self.r - rj) + shift } else { self.r - rj };
        // The root without branches; then one branch, taken for a collision that can matter:
        // a candidate at or after the horizon is not needed (`engine/candidates.rs`: the kept
        // ones serve only before it, and a full scan finds it again). Offering those at the
        // horizon too (`<=`, and then `< ∞`) costs 4–8 % (measured).
        let t = self.now + dynamics::pair_time_or_inf(dr, dv, self.radius + kj.radius);
        if t < self.best.horizon {
            let c = Pending { time: t, partner: j as u32, partner_count: e.count[j], kind: EventKind::Pair, face: 0 };
            if self.again { self.best.offer_again(c) } else { self.best.offer(c) }
        }
    }
}

/// The worst overlap of a sphere at `r` of radius `radius` with its neighbours.
struct OverlapSearch {
    /// The particle itself, which the scan shows too.
    me: usize,
    r: DVec3,
    radius: f64,
    worst: (f64, Option<usize>),
}

impl Visitor for OverlapSearch {
    fn see(&mut self, e: &Engine, j: usize, _shift: DVec3) {
        if j == self.me {
            return;
        }
        let sigma = self.radius + e.kin[j].radius;
        let d = e.minimum_image(self.r - e.position_now(j)).length();
        let overlap = (sigma - d) / sigma;
        if overlap > self.worst.0 {
            self.worst = (overlap, Some(j));
        }
    }
}

/// Events between two reorderings of the particle storage, per particle (see
/// [`Engine::reorder`]).
const EVENTS_PER_REORDER: u64 = 8;

/// Fewest particles whose storage is reordered: below, the particle data (about 300 bytes a
/// particle) fit in the private cache of a core and the reordering costs more than it saves
/// (measured: +2–3 % of CPU time at N = 1 152 and 1 372, ±0 at 10 976, −4 to −17 % at 87 808).
const REORDER_FROM: usize = 16_384;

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
}

impl Engine {
    /// Build an engine at time 0 with the plate at rest. Fails if a particle overlaps another
    /// or a boundary, or if a parameter is not physical.
    pub fn new(setup: Setup, particles: &[ParticleInit]) -> Result<Engine, EngineError> {
        let n = particles.len();
        if n == 0 {
            return Err(EngineError::Setup { what: "no particles".into() });
        }
        let max_d = particles.iter().map(|p| 2.0 * p.radius_m).fold(0.0, f64::max);
        let gravity = if setup.boundary == Lateral::PeriodicBox { 0.0 } else { setup.gravity_m_s2 };
        let periodic_xy = setup.boundary != Lateral::Walls;
        let periodic_z = setup.boundary == Lateral::PeriodicBox;
        let w = setup.width_m;
        let (z0, z_extent) = if periodic_z {
            (0.0, setup.height_m)
        } else {
            let below = setup.max_amplitude_m + max_d;
            (-below, setup.height_m + setup.max_amplitude_m + below)
        };
        if periodic_xy && w / (((w / max_d).floor() as usize).max(3) as f64) < max_d {
            return Err(EngineError::Setup {
                what: format!("periodic width {w} m is less than three particle diameters ({max_d} m)"),
            });
        }
        let periodic = [periodic_xy, periodic_xy, periodic_z];
        let box_len = [w, w, if periodic_z { setup.height_m } else { 0.0 }];
        let period: [f64; 3] = std::array::from_fn(|k| if periodic[k] { box_len[k] } else { 0.0 });
        // A grid of cells no smaller than d (with a relative margin against round-off).
        let grid = |d: f64| -> Grid {
            let along = |len: f64, periodic: bool| -> usize {
                let c = (len / (d * (1.0 + 1e-9))).floor() as usize;
                if periodic { c.max(3) } else { c.max(1) }
            };
            let nx = along(w, periodic_xy);
            let nz = along(z_extent, periodic_z);
            Grid::new(
                [nx, nx, nz],
                [w / nx as f64, w / nx as f64, z_extent / nz as f64],
                [0.0, 0.0, z0],
                periodic,
                period,
                n,
            )
        };
        // Two grids when the species differ clearly in size: fine cells for the small spheres,
        // coarse ones (holding only the large) for the large.
        let r_max = 0.5 * max_d;
        let r_of = |sp: Species| particles.iter().filter(|p| p.species == sp).map(|p| p.radius_m).fold(0.0, f64::max);
        let (r_small, r_large) = (r_of(Species::Small), r_of(Species::Large));
        let mut layout = None;
        if r_small > 0.0 && r_large > 1.4 * r_small {
            let fine = grid(2.0 * r_small);
            let coarse = grid(max_d);
            // With a relative margin against round-off in the box bounds.
            let sigma_fb = (r_small + r_large) * (1.0 + 1e-9);
            let ff = Region::new(fine.size, 2.0 * r_small);
            let bf = Region::new(fine.size, sigma_fb);
            let bb = Region::new(coarse.size, max_d);
            let fits = |g: &Grid, r: &Region| {
                (0..3).all(|k| r.reach[k] <= MAX_REACH && (!g.periodic[k] || g.n[k] as i32 > 2 * r.reach[k]))
            };
            if fits(&fine, &ff)
                && fits(&fine, &bf)
                && fits(&coarse, &bb)
                && let Some(ranges) = cross_ranges(&fine, &coarse, sigma_fb, period)
            {
                layout = Some((true, fine, coarse, ff, bf, bb, ranges, sigma_fb));
            }
        }
        let (two_grid, fine, coarse, region_ff, region_bf, region_bb, ranges_fb, sigma_fb) = match layout {
            Some(l) => l,
            None => {
                let fine = grid(max_d);
                let ff = Region::new(fine.size, max_d);
                let coarse = Grid::new([1, 1, 1], [1.0; 3], [0.0; 3], [false; 3], [0.0; 3], 0);
                let empty = Region::new([1.0; 3], 0.5);
                (false, fine, coarse, ff, empty.clone(), empty, Default::default(), 2.0 * r_max)
            }
        };
        let big: Vec<bool> = particles.iter().map(|p| two_grid && p.species == Species::Large).collect();
        let d_large =
            particles.iter().filter(|p| p.species == Species::Large).map(|p| 2.0 * p.radius_m).next().unwrap_or(max_d);
        let m_large = particles
            .iter()
            .filter(|p| p.species == Species::Large)
            .map(|p| p.mass_kg)
            .next()
            .unwrap_or_else(|| particles.iter().map(|p| p.mass_kg).fold(0.0, f64::max));
        let mut engine = Engine {
            gravity,
            time: 0.0,
            drive: Drive::REST,
            kin: Kins(
                particles
                    .iter()
                    .map(|p| KinSlot(Kin { r: p.position_m, v: p.velocity_m_s, t: 0.0, radius: p.radius_m }))
                    .collect(),
            ),
            omega: particles.iter().map(|p| p.angular_velocity_rad_s).collect(),
            mass: particles.iter().map(|p| p.mass_kg).collect(),
            label: (0..n as u32).collect(),
            slot: (0..n as u32).collect(),
            species: particles.iter().map(|p| p.species).collect(),
            radii: particles.iter().map(|p| p.radius_m).collect(),
            masses: particles.iter().map(|p| p.mass_kg).collect(),
            images: vec![[0; 3]; n],
            count: vec![0; n],
            last_collision: vec![f64::NEG_INFINITY; n],
            pending: vec![NO_EVENT; n],
            coll: vec![Candidates::EMPTY; n],
            queue: EventQueue::new(n + 1),
            fine,
            coarse,
            big,
            two_grid,
            region_ff,
            region_bf,
            region_bb,
            ranges_fb,
            sigma_fb,
            any_periodic: periodic.iter().any(|&p| p),
            image_len: std::array::from_fn(|k| if periodic[k] { box_len[k] } else { 0.0 }),
            image_half: std::array::from_fn(|k| if periodic[k] { 0.5 * box_len[k] } else { f64::INFINITY }),
            counts: EventCounts::default(),
            box_len,
            view_positions: vec![DVec3::ZERO; n],
            view_velocities: vec![DVec3::ZERO; n],
            view_omega: vec![DVec3::ZERO; n],
            view_images: vec![[0; 3]; n],
            order_keys: vec![0; n],
            old_of_new: vec![0; n],
            new_of_old: vec![0; n],
            order_done: vec![false; n],
            // The first event loop starts with a reordering.
            events_since_order: EVENTS_PER_REORDER * n as u64,
            reorder_every: if n >= REORDER_FROM { EVENTS_PER_REORDER * n as u64 } else { u64::MAX },
            d_large,
            m_large,
            paranoid_countdown: 0,
            virial: 0.0,
            nbr: None,
            lists_on: false,
            mode_countdown: neighbours::WINDOW * n as u64,
            mode_mark: (0, 0),
            mode_low: 0,
            nbr_scratch: Vec::new(),
            setup,
        };
        for i in 0..n {
            let r = engine.kin[i].r;
            let big = engine.big[i];
            let c = engine.fine.locate(r);
            engine.fine.track(i, c, !big);
            if big {
                let c = engine.coarse.locate(r);
                engine.coarse.track(i, c, true);
            }
        }
        engine.check_all_overlaps()?;
        let min_d = particles.iter().map(|p| 2.0 * p.radius_m).fold(f64::INFINITY, f64::min);
        let sigma_ff = if two_grid { 2.0 * r_small } else { max_d };
        engine.nbr = Neighbours::new(
            n,
            neighbours::SHELL * min_d,
            &engine.fine,
            &engine.coarse,
            two_grid,
            sigma_ff,
            sigma_fb,
            max_d,
            period,
        );
        engine.nbr_scratch = Vec::with_capacity(4 * neighbours::CAP);
        for i in 0..n {
            engine.predict(i);
        }
        Ok(engine)
    }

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
        self.synchronise();
        Ok(())
    }

    /// Process the pending event of particle `i` at the current time.
    fn process(&mut self, i: usize) -> Result<(), EngineError> {
        let ev = self.pending[i];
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
            EventKind::Cell if ev.face == BOX_FACE => {
                self.advance(i);
                self.relist(i);
                self.counts.cell += 1;
                self.predict(i);
            }
            EventKind::Cell => {
                self.advance(i);
                let full = self.cross_cell(i, ev.face);
                self.counts.cell += 1;
                self.predict_from(i, if full { Rescan::Full } else { Rescan::Entered(ev.face) });
            }
            EventKind::None | EventKind::System => {
                self.advance(i);
                self.predict(i);
            }
        }
        Ok(())
    }

    /// Store the particles in the order of their fine cells (z, then y, then x, as the cell
    /// index runs; within a cell by slot), so that the particles of a run of cells along x lie
    /// next to each other in memory and a scan reads few cache lines. Every per-particle array
    /// moves, the partners in pending events and kept candidates are renamed, and the cell lists
    /// keep their order: the trajectory is the same bit for bit (see [`Engine`]). Runs every
    /// [`EVENTS_PER_REORDER`] events per particle, O(N log N), from [`REORDER_FROM`] particles.
    fn reorder(&mut self) {
        self.events_since_order = 0;
        let n = self.kin.len();
        for (s, key) in self.order_keys.iter_mut().enumerate() {
            *key = (u64::from(self.fine.cell_of[s]) << 32) | s as u64;
        }
        self.order_keys.sort_unstable();
        for (new, &key) in self.order_keys.iter().enumerate() {
            let old = key as u32;
            self.old_of_new[new] = old;
            self.new_of_old[old as usize] = new as u32;
        }
        let (order, done) = (&self.old_of_new[..], &mut self.order_done[..]);
        permute(&mut self.kin.0, order, done);
        permute(&mut self.omega, order, done);
        permute(&mut self.mass, order, done);
        permute(&mut self.label, order, done);
        permute(&mut self.images, order, done);
        permute(&mut self.count, order, done);
        permute(&mut self.last_collision, order, done);
        permute(&mut self.pending, order, done);
        permute(&mut self.coll, order, done);
        permute(&mut self.big, order, done);
        self.fine.permute(order, &self.new_of_old, done);
        self.coarse.permute(order, &self.new_of_old, done);
        self.queue.permute(order, &self.new_of_old, done);
        if self.lists_on
            && let Some(nb) = &mut self.nbr
        {
            nb.permute(order, &self.new_of_old, done);
        }
        let rename = |p: &mut Pending, new_of_old: &[u32]| {
            if p.partner != NONE {
                p.partner = new_of_old[p.partner as usize];
            }
        };
        for p in &mut self.pending {
            rename(p, &self.new_of_old);
        }
        for c in &mut self.coll {
            for p in &mut c.list {
                rename(p, &self.new_of_old);
            }
        }
        for s in 0..n {
            self.slot[self.label[s] as usize] = s as u32;
        }
    }

    /// Free flight of particle `i` from its own time to the current time.
    #[inline]
    fn advance(&mut self, i: usize) {
        let k = &mut self.kin[i];
        let dt = self.time - k.t;
        if dt != 0.0 {
            k.r += k.v * dt;
            k.r.z -= 0.5 * self.gravity * dt * dt;
            k.v.z -= self.gravity * dt;
            k.t = self.time;
        }
    }

    /// Bring every particle to the current time.
    fn synchronise(&mut self) {
        for i in 0..self.kin.len() {
            self.advance(i);
        }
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

    fn body(&self, i: usize) -> Body {
        Body { v: self.kin[i].v, w: self.omega[i], m: self.mass[i], r: self.kin[i].radius }
    }

    fn set_body(&mut self, i: usize, b: &Body) {
        self.kin[i].v = b.v;
        self.omega[i] = b.w;
    }

    /// Normal restitution for a contact with normal approach speed `v_n` and length scale `d`.
    fn restitution(&self, e: f64, v_n: f64, d: f64, tc_active: bool) -> f64 {
        if tc_active {
            return 1.0;
        }
        if self.setup.velocity_dependent { collision::restitution(e, v_n, (self.gravity * d).sqrt()) } else { e }
    }

    fn tc_active(&self, i: usize) -> bool {
        self.setup.tc_s > 0.0 && self.time - self.last_collision[i] < self.setup.tc_s
    }

    fn collide_pair(&mut self, i: usize, j: usize) {
        let r_ij = self.minimum_image(self.kin[i].r - self.kin[j].r);
        let n = r_ij.normalize();
        let (mut a, mut b) = (self.body(i), self.body(j));
        let g = collision::pair_contact_velocity(n, &a, &b);
        let v_n = -g.dot(n);
        if v_n > 0.0 {
            let tc = self.tc_active(i) || self.tc_active(j);
            let e = self.restitution(self.setup.particle.e_normal, v_n, a.r + b.r, tc);
            let m = collision::reduced_mass(a.m, b.m);
            let (jv, _) = collision::walton_impulse(n, g, m, m * (1.0 + e) * v_n, &self.setup.particle);
            collision::apply_pair(n, jv, &mut a, &mut b);
            self.set_body(i, &a);
            self.set_body(j, &b);
            self.virial += r_ij.dot(jv);
        }
        self.count[i] = self.count[i].wrapping_add(1);
        self.count[j] = self.count[j].wrapping_add(1);
        self.last_collision[i] = self.time;
        self.last_collision[j] = self.time;
    }

    fn collide_wall(&mut self, i: usize, kind: EventKind, face: u8) {
        let (n, v_wall) = match kind {
            EventKind::Plate => (DVec3::Z, DVec3::new(0.0, 0.0, self.drive.velocity(self.time))),
            EventKind::Lid => (DVec3::NEG_Z, DVec3::new(0.0, 0.0, self.drive.velocity(self.time))),
            _ => {
                // Side walls move with the container.
                let n = match face {
                    0 => DVec3::X,
                    1 => DVec3::NEG_X,
                    2 => DVec3::Y,
                    _ => DVec3::NEG_Y,
                };
                (n, DVec3::new(0.0, 0.0, self.drive.velocity(self.time)))
            }
        };
        let mut a = self.body(i);
        let g = collision::wall_contact_velocity(n, &a, v_wall);
        let v_n = -g.dot(n);
        match kind {
            EventKind::Plate => self.counts.plate += 1,
            EventKind::Lid => self.counts.lid += 1,
            _ => self.counts.wall += 1,
        }
        if v_n > 0.0 || kind == EventKind::Plate {
            let tc = self.tc_active(i);
            let surface = if kind == EventKind::Plate { self.setup.plate } else { self.setup.wall };
            let e = self.restitution(surface.e_normal, v_n, 2.0 * a.r, tc);
            let mut v_out = e * v_n;
            if kind == EventKind::Plate && v_out < self.setup.rest_speed_m_s {
                // Resting-contact rule: a sphere never leaves the plate slower than the rest speed.
                self.counts.plate_resting += 1;
                v_out = self.setup.rest_speed_m_s;
            }
            let (jv, _) = collision::walton_impulse(n, g, a.m, a.m * (v_n + v_out), &surface);
            collision::apply_wall(n, jv, &mut a);
            self.set_body(i, &a);
        }
        self.count[i] = self.count[i].wrapping_add(1);
        self.last_collision[i] = self.time;
    }

    /// Move particle `i` through cell face `face` (0..6 in the fine grid, 6..12 in the coarse
    /// one). Returns true when the whole region must be scanned again: after a coarse crossing
    /// (small spheres test a large one by its coarse cell, so those that came into range while
    /// it was in the old coarse cell have not tested it in the new one), and when both grids
    /// changed (a large particle wrapping around a periodic axis).
    fn cross_cell(&mut self, i: usize, face: u8) -> bool {
        let coarse = face >= 6;
        let f = face % 6;
        let axis = (f / 2) as usize;
        let up = f % 2 == 1;
        let wrap = if coarse { self.coarse.step(i, axis, up) } else { self.fine.step(i, axis, up) };
        if wrap != 0 {
            self.kin[i].r[axis] -= wrap as f64 * self.box_len[axis];
            self.images[i][axis] += wrap;
            if self.big[i] {
                // The other grid's edge is the same box edge: move there too.
                let other = if coarse { &mut self.fine } else { &mut self.coarse };
                let to = if wrap > 0 { 0 } else { other.n[axis] as u32 - 1 };
                other.set_coord(i, axis, to);
                return true;
            }
        }
        coarse
    }

    /// Earliest exit of a centre with state `k` from the cell at coordinates `c` of `grid`:
    /// (time from now, face), +∞ if none.
    #[inline]
    fn exit(grid: &Grid, c: [u32; 3], k: &Kin, g: f64) -> (f64, u8) {
        let mut best = (f64::INFINITY, 0u8);
        for (axis, &ca) in c.iter().enumerate().take(2) {
            let (lo, hi) = grid.bounds(ca, axis);
            if let Some((tau, up)) = dynamics::linear_exit(k.r[axis], k.v[axis], lo, hi) {
                let bound = if up { hi } else { lo };
                if bound.is_finite() && tau < best.0 {
                    best = (tau, (2 * axis + up as usize) as u8);
                }
            }
        }
        let (lo, hi) = grid.bounds(c[2], 2);
        // A centre that rises to the upper face leaves through it before it could fall back to
        // the lower one.
        if hi.is_finite()
            && let Some(tau) = dynamics::parabola_exit_up(k.r.z, k.v.z, g, hi)
        {
            if tau < best.0 {
                best = (tau, 5);
            }
        } else if lo.is_finite()
            && let Some(tau) = dynamics::parabola_exit_down(k.r.z, k.v.z, g, lo)
            && tau < best.0
        {
            best = (tau, 4);
        }
        best
    }

    /// Walk the lists of the cells of `set` around `c` in `grid`, showing every particle in them
    /// to `v`. Where the x rows neither wrap nor end within reach, each run of cells along x is
    /// a stretch of `head`; elsewhere the cells go one by one through the row tables.
    #[inline(always)]
    fn scan_region<V: Visitor>(&self, grid: &Grid, c: [u32; 3], set: &CellSet, v: &mut V) {
        let (rx, ry, rz) = (grid.rows(c[0], 0), grid.rows(c[1], 1), grid.rows(c[2], 2));
        let (sx, sy, sz) = (grid.shifts(c[0], 0), grid.shifts(c[1], 1), grid.shifts(c[2], 2));
        if c[0] >= set.reach_x && (c[0] + set.reach_x) < grid.n[0] as u32 {
            // Offset x of a run is cell c[0] + x − MAX_REACH, at stride 1.
            let x_base = c[0] as u64 - MAX_REACH as u64;
            for run in &set.runs {
                // A row past a closed end is NONE, which puts the sum past the end of `head`.
                let row = ry[run.y as usize] as u64 + rz[run.z as usize] as u64 + x_base;
                let Some(heads) = grid.head.get((row + run.x0 as u64) as usize..=(row + run.x1 as u64) as usize) else {
                    continue;
                };
                let shift = DVec3::new(0.0, sy[run.y as usize], sz[run.z as usize]);
                for &head in heads {
                    let mut j = head;
                    while j != NONE {
                        let ju = j as usize;
                        v.see(self, ju, shift);
                        j = grid.next[ju];
                    }
                }
            }
            return;
        }
        for &[ox, oy, oz] in &set.offsets {
            let cell = rx[ox as usize] as u64 + ry[oy as usize] as u64 + rz[oz as usize] as u64;
            let Some(&head) = grid.head.get(cell as usize) else {
                continue;
            };
            let shift = DVec3::new(sx[ox as usize], sy[oy as usize], sz[oz as usize]);
            let mut j = head;
            while j != NONE {
                let ju = j as usize;
                v.see(self, ju, shift);
                j = grid.next[ju];
            }
        }
    }

    /// Show `v` every possible partner of particle `i`: all of them (`entered` = None), or,
    /// right after `i` crossed face `entered`, those in the cells that entered its region.
    #[inline(always)]
    fn visit<V: Visitor>(&self, i: usize, entered: Option<u8>, v: &mut V) {
        self.visit_with(i, entered, v, None);
    }

    /// As [`Engine::visit`], in the wide regions of list making if `wide` is given.
    #[inline(always)]
    fn visit_with<V: Visitor>(&self, i: usize, entered: Option<u8>, v: &mut V, wide: Option<&WideRegions>) {
        let (region_ff, region_bf, region_bb, ranges_fb, sigma_fb) = match wide {
            Some(w) => (&w.ff, &w.bf, &w.bb, &w.ranges_fb, w.sigma_fb),
            None => (&self.region_ff, &self.region_bf, &self.region_bb, &self.ranges_fb, self.sigma_fb),
        };
        if !self.big[i] {
            let c = self.fine.coords[i];
            let offsets = match entered {
                Some(face) => &region_ff.entering[face as usize],
                None => &region_ff.all,
            };
            self.scan_region(&self.fine, c, offsets, v);
            if self.two_grid {
                // Large partners: the coarse cells within σ of the own fine cell.
                let s2 = sigma_fb * sigma_fb;
                let rx = &ranges_fb[0][c[0] as usize];
                let ry = &ranges_fb[1][c[1] as usize];
                let rz = &ranges_fb[2][c[2] as usize];
                let (nx, ny, nz) = (rx.len as usize, ry.len as usize, rz.len as usize);
                for z in 0..nz {
                    for y in 0..ny {
                        let gyz = rz.gap2[z] + ry.gap2[y];
                        if gyz >= s2 {
                            continue;
                        }
                        let row = (ry.rows[y] + rz.rows[z]) as usize;
                        for x in 0..nx {
                            if gyz + rx.gap2[x] >= s2 {
                                continue;
                            }
                            let shift = DVec3::new(rx.shift[x], ry.shift[y], rz.shift[z]);
                            let mut j = self.coarse.head[row + rx.rows[x] as usize];
                            while j != NONE {
                                v.see(self, j as usize, shift);
                                j = self.coarse.next[j as usize];
                            }
                        }
                    }
                }
            }
        } else {
            let cf = self.fine.coords[i];
            let cc = self.coarse.coords[i];
            let (bf, bb) = (region_bf, region_bb);
            match entered {
                None => {
                    self.scan_region(&self.fine, cf, &bf.all, v);
                    self.scan_region(&self.coarse, cc, &bb.all, v);
                }
                Some(face) if face < 6 => self.scan_region(&self.fine, cf, &bf.entering[face as usize], v),
                Some(face) => self.scan_region(&self.coarse, cc, &bb.entering[face as usize - 6], v),
            }
        }
    }

    /// Predict the earliest event of particle `i` (whose state is at the current time) and
    /// enter it in the queue.
    fn predict(&mut self, i: usize) {
        self.predict_from(i, Rescan::Full);
    }

    /// As [`Engine::predict`], scanning for partners as `rescan` says: the kept candidates serve
    /// while one is valid (see [`candidates`]); else all neighbours are scanned.
    fn predict_from(&mut self, i: usize, rescan: Rescan) {
        let now = self.time;
        let k = self.kin[i];
        // The scan shows `i` to itself, which only a state at `now` rejects (zero separation).
        debug_assert_eq!(k.t, now, "particle {i} predicted from a state not at the current time");
        let g = self.gravity;

        // Cell crossing (of either grid), or in list mode the box exit (the grids track the
        // boxes, and a crossing changes no list: it re-predicts as a stale pop does).
        let listed = self.lists().is_some();
        let rescan = match rescan {
            Rescan::Entered(_) if listed => Rescan::Stale,
            r => r,
        };
        let (mut x_tau, mut x_face) = match self.lists() {
            Some(nb) => (nb.exit(nb.centre[i], &k, g), BOX_FACE),
            None => Self::exit(&self.fine, self.fine.coords[i], &k, g),
        };
        if self.big[i] && !listed {
            let (tau, face) = Self::exit(&self.coarse, self.coarse.coords[i], &k, g);
            if tau < x_tau {
                x_tau = tau;
                x_face = face + 6;
            }
        }

        // Collisions: the kept candidates if one is still valid, else the side walls, then the
        // pairs.
        let mut kept = self.coll[i];
        let reuse = match rescan {
            Rescan::Full => None,
            Rescan::Entered(_) | Rescan::Stale => {
                let count = &self.count;
                kept.earliest_valid(|e| count[e.partner as usize] == e.partner_count)
            }
        };
        let (best, entered) = match (reuse, rescan) {
            (Some(first), Rescan::Stale) => {
                // No scan at all: every unchanged partner was seen, the kept ones are exact.
                self.coll[i] = kept;
                (Some(first), None)
            }
            (Some(_), Rescan::Entered(face)) => (None, Some(face)),
            _ => {
                kept = Candidates::EMPTY;
                // Side walls: planar, moving only vertically, so the times are linear in x and y.
                if self.setup.boundary == Lateral::Walls {
                    let w = self.setup.width_m;
                    for axis in 0..2 {
                        if let Some((tau, up)) = dynamics::linear_exit(k.r[axis], k.v[axis], k.radius, w - k.radius) {
                            kept.offer(Pending {
                                time: now + tau,
                                kind: EventKind::Wall,
                                face: (2 * axis + up as usize) as u8,
                                ..NO_EVENT
                            });
                        }
                    }
                }
                (None, None)
            }
        };
        let mut best = match best {
            Some(first) => first,
            None => {
                let again = entered.is_some();
                let cands = match (self.any_periodic, g != 0.0) {
                    (true, true) => {
                        let mut search =
                            PairSearch::<true, true> { r: k.r, v: k.v, radius: k.radius, now, g, best: kept, again };
                        match self.lists() {
                            Some(nb) => self.visit_list(i, nb, &mut search),
                            None => self.visit(i, entered, &mut search),
                        }
                        search.best
                    }
                    (true, false) => {
                        let mut search =
                            PairSearch::<true, false> { r: k.r, v: k.v, radius: k.radius, now, g, best: kept, again };
                        match self.lists() {
                            Some(nb) => self.visit_list(i, nb, &mut search),
                            None => self.visit(i, entered, &mut search),
                        }
                        search.best
                    }
                    (false, true) => {
                        let mut search =
                            PairSearch::<false, true> { r: k.r, v: k.v, radius: k.radius, now, g, best: kept, again };
                        match self.lists() {
                            Some(nb) => self.visit_list(i, nb, &mut search),
                            None => self.visit(i, entered, &mut search),
                        }
                        search.best
                    }
                    (false, false) => {
                        let mut search =
                            PairSearch::<false, false> { r: k.r, v: k.v, radius: k.radius, now, g, best: kept, again };
                        match self.lists() {
                            Some(nb) => self.visit_list(i, nb, &mut search),
                            None => self.visit(i, entered, &mut search),
                        }
                        search.best
                    }
                };
                self.coll[i] = cands;
                cands.list[0]
            }
        };
        if now + x_tau <= best.time {
            best = Pending { time: now + x_tau, kind: EventKind::Cell, face: x_face, ..NO_EVENT };
        }

        // Plate and lid, searched only up to the best event found so far.
        if self.setup.boundary != Lateral::PeriodicBox {
            let horizon = (best.time - now).min(1e3);
            let mut gap = SinusoidGap {
                z: k.r.z,
                vz: k.v.z,
                g,
                radius: k.radius,
                offset: 0.0,
                amplitude: self.drive.amplitude_m,
                omega: self.drive.omega(),
                phase: self.drive.phase(now),
                above: false,
            };
            let tol = TOUCH_TOLERANCE * k.radius;
            if let Some(tau) = dynamics::first_contact(&gap, horizon, tol)
                && now + tau < best.time
            {
                best = Pending { time: now + tau, kind: EventKind::Plate, ..NO_EVENT };
            }
            gap.above = true;
            gap.offset = self.setup.height_m;
            let horizon = horizon.min(best.time - now);
            if gap.lower_bound(horizon) <= tol
                && let Some(tau) = dynamics::first_contact(&gap, horizon, tol)
                && now + tau < best.time
            {
                best = Pending { time: now + tau, kind: EventKind::Lid, ..NO_EVENT };
            }
        }

        self.pending[i] = best;
        self.queue.update(i, best.time);
    }

    /// Position of particle `i` at the current time without changing its stored state.
    #[inline]
    fn position_now(&self, i: usize) -> DVec3 {
        let k = &self.kin[i];
        let dt = self.time - k.t;
        let mut r = k.r + k.v * dt;
        r.z -= 0.5 * self.gravity * dt * dt;
        r
    }

    /// Largest relative overlap of particle `i` with any neighbour or boundary, and with whom
    /// (`None` for a boundary).
    fn worst_overlap(&self, i: usize) -> (f64, Option<usize>) {
        let ri = self.position_now(i);
        let rad = self.kin[i].radius;
        let mut worst = (0.0, None);
        let mut search = OverlapSearch { me: i, r: ri, radius: rad, worst };
        match self.lists() {
            Some(nb) => self.visit_list(i, nb, &mut search),
            None => self.visit(i, None, &mut search),
        }
        worst = search.worst;
        let mut boundary = |gap: f64| {
            let overlap = -gap / (2.0 * rad);
            if overlap > worst.0 {
                worst = (overlap, None);
            }
        };
        if self.setup.boundary == Lateral::Walls {
            let w = self.setup.width_m;
            boundary(ri.x - rad);
            boundary(w - rad - ri.x);
            boundary(ri.y - rad);
            boundary(w - rad - ri.y);
        }
        if self.setup.boundary != Lateral::PeriodicBox {
            let zp = self.drive.z(self.time);
            boundary(ri.z - rad - zp);
            boundary(self.setup.height_m + zp - rad - ri.z);
        }
        worst
    }

    fn overlap_error(&self, i: usize, worst: (f64, Option<usize>), kind: EventKind) -> EngineError {
        EngineError::Overlap {
            time: self.time,
            particle: self.label[i] as usize,
            partner: worst.1.map(|j| self.label[j] as usize),
            relative_overlap: worst.0,
            last_event: kind,
        }
    }

    fn paranoid_check(&mut self, i: usize, j: Option<usize>, kind: EventKind) -> Result<(), EngineError> {
        if !self.setup.paranoid {
            return Ok(());
        }
        for p in std::iter::once(i).chain(j) {
            let worst = self.worst_overlap(p);
            if worst.0 > OVERLAP_TOLERANCE {
                return Err(self.overlap_error(p, worst, kind));
            }
        }
        if self.paranoid_countdown == 0 {
            self.paranoid_countdown = 1000;
            self.check_all_overlaps()?;
        }
        self.paranoid_countdown -= 1;
        Ok(())
    }

    /// Check every particle for overlaps beyond [`OVERLAP_TOLERANCE`].
    pub fn check_all_overlaps(&self) -> Result<(), EngineError> {
        for &i in &self.slot {
            let i = i as usize;
            let worst = self.worst_overlap(i);
            if worst.0 > OVERLAP_TOLERANCE {
                return Err(self.overlap_error(i, worst, EventKind::None));
            }
        }
        Ok(())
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
        for (l, &i) in self.slot.iter().enumerate() {
            let i = i as usize;
            self.view_positions[l] = self.kin[i].r;
            self.view_velocities[l] = self.kin[i].v;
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
