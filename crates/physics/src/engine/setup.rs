//! What an engine is built from ([`Setup`], [`ParticleInit`], the plate's [`Drive`]) and its
//! construction: the cell grids (one, or a fine and a coarse one when the species differ clearly
//! in size), the storage, and the first prediction of every particle.

use glam::DVec3;

use super::Engine;
use super::candidates::Candidates;
use super::cells::{Grid, MAX_REACH, Region, cross_ranges};
use super::neighbours::{self, Neighbours};
use super::predict::NO_EVENT;
use super::storage::{EVENTS_PER_REORDER, Kin, KinSlot, Kins, REORDER_FROM};
use crate::boundary::Lateral;
use crate::collision::Surface;
use crate::error::EngineError;
use crate::event::EventCounts;
use crate::queue::EventQueue;
use crate::species::Species;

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

    pub(super) fn omega(&self) -> f64 {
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
            let ff = Region::new(&fine, 2.0 * r_small);
            let bf = Region::new(&fine, sigma_fb);
            let bb = Region::new(&coarse, max_d);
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
                let ff = Region::new(&fine, max_d);
                let coarse = Grid::new([1, 1, 1], [1.0; 3], [0.0; 3], [false; 3], [0.0; 3], 0);
                let empty = Region::new(&coarse, 0.5);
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
            pair_lanes: vec![Default::default()],
            plate_phase: crate::dynamics::PhaseCache::EMPTY,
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
}
