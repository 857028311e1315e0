//! Reproducible random initial configurations: non-overlapping random placement above the plate
//! (or in the whole periodic box), from one seeded stream.

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::boundary::Lateral;
use crate::config::{PLACEMENT_PACKING, Validated};
use crate::engine::ParticleInit;
use crate::error::ConfigError;
use crate::species::Species;

/// Attempts per sphere before the fill region is extended upwards.
const ATTEMPTS: usize = 2000;

/// The random stream `stream` of a run with master seed `seed` (stream 0: placement). Streams are
/// separated by xoshiro256++ jumps (2^128 steps apart), so they never overlap.
pub fn stream(seed: u64, stream: u32) -> Xoshiro256PlusPlus {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    for _ in 0..stream {
        rng.jump();
    }
    rng
}

/// Place the particles of a validated config: large first in the index order, then small; their
/// positions are drawn in a random order of species so the start is mixed.
pub fn place(config: &Validated) -> Result<Vec<ParticleInit>, ConfigError> {
    let s = &config.sample;
    let setup = &config.setup;
    let mut rng = stream(config.seed, 0);
    let n = s.n_large + s.n_small;
    let mut order: Vec<usize> = (0..n).collect();
    // Fisher–Yates with our stream.
    for k in (1..n).rev() {
        let j = rng.random_range(0..=k);
        order.swap(k, j);
    }
    let species = |i: usize| if i < s.n_large { Species::Large } else { Species::Small };
    let radius = |i: usize| 0.5 * if i < s.n_large { s.d_large_m } else { s.d_small_m };
    let solid: f64 = (0..n).map(|i| 4.0 / 3.0 * std::f64::consts::PI * radius(i).powi(3)).sum();
    let w = setup.width_m;
    let periodic_box = setup.boundary == Lateral::PeriodicBox;
    let (z_lo, z_hi, z_max) = if periodic_box {
        if solid > 0.45 * w * w * setup.height_m {
            return Err(ConfigError::DoesNotFit {
                what: format!(
                    "the spheres of sample.n_* / sample.layers_* fill {:.3} of the periodic box (container.width_mm = {}, container.height_mm = {}); at most 0.45",
                    solid / (w * w * setup.height_m),
                    w * 1e3,
                    setup.height_m * 1e3
                ),
            });
        }
        (0.0, setup.height_m, setup.height_m)
    } else {
        let bottom = setup.max_amplitude_m + 1e-6;
        let top = setup.height_m - setup.max_amplitude_m - 1e-6;
        // At least one largest diameter thick, or a sparse sample's layer would be thinner than
        // its spheres.
        let d_max = 2.0 * (0..n).map(radius).fold(0.0, f64::max);
        (bottom, bottom + (solid / (PLACEMENT_PACKING * w * w)).max(d_max * (1.0 + 1e-6)), top)
    };
    let placed: Vec<Option<DVec3>> = if periodic_box {
        fcc_sites(n, w, &order, 2.0 * radius(0).max(radius(n - 1)))?
    } else {
        random_sequential(n, &order, &radius, setup, &mut rng, z_lo, z_hi, z_max)?
    };
    let mut particles: Vec<ParticleInit> = (0..n)
        .map(|i| {
            let d = 2.0 * radius(i);
            let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
            let v = DVec3::new(normal(), normal(), normal()) * s.initial_speed_m_s;
            ParticleInit {
                position_m: placed[i].expect("every sphere placed"),
                velocity_m_s: v,
                angular_velocity_rad_s: DVec3::ZERO,
                radius_m: 0.5 * d,
                mass_kg: s.mass(d),
                species: species(i),
            }
        })
        .collect();
    if s.initial_speed_m_s > 0.0 {
        // Remove the centre-of-mass velocity.
        let m: f64 = particles.iter().map(|p| p.mass_kg).sum();
        let p: DVec3 = particles.iter().map(|p| p.mass_kg * p.velocity_m_s).sum();
        for q in &mut particles {
            q.velocity_m_s -= p / m;
        }
    }
    Ok(particles)
}

/// Random sequential addition in the fill region above the plate, extended upwards until every
/// sphere fits.
#[allow(clippy::too_many_arguments)]
fn random_sequential(
    n: usize,
    order: &[usize],
    radius: &dyn Fn(usize) -> f64,
    setup: &crate::engine::Setup,
    rng: &mut Xoshiro256PlusPlus,
    z_lo: f64,
    z_hi: f64,
    z_max: f64,
) -> Result<Vec<Option<DVec3>>, ConfigError> {
    let cell = 2.0 * (0..n).map(radius).fold(0.0, f64::max);
    let w = setup.width_m;
    let periodic_box = false;
    let mut z_hi = z_hi;
    let mut grid = Grid::new(w, z_max - z_lo + cell, cell, false);
    let mut placed: Vec<Option<DVec3>> = vec![None; n];
    for &i in order {
        let r = radius(i);
        let mut done = false;
        while !done {
            for _ in 0..ATTEMPTS {
                let (lo_xy, hi_xy) = if setup.boundary == Lateral::Walls { (r, w - r) } else { (0.0, w) };
                let x = lo_xy + (hi_xy - lo_xy) * rng.random::<f64>();
                let y = lo_xy + (hi_xy - lo_xy) * rng.random::<f64>();
                let (zl, zh) = if periodic_box { (0.0, setup.height_m) } else { (z_lo + r, z_hi - r) };
                let z = zl + (zh - zl) * rng.random::<f64>();
                let p = DVec3::new(x, y, z);
                if grid.fits(p, r, &placed, radius, setup.boundary, w, setup.height_m, z_lo) {
                    grid.add(i, p, z_lo);
                    placed[i] = Some(p);
                    done = true;
                    break;
                }
            }
            if !done {
                if periodic_box || z_hi >= z_max {
                    return Err(ConfigError::DoesNotFit {
                        what: format!(
                            "{n} spheres (sample.n_* / sample.layers_*) could not be placed without overlap in the container (container.width_mm = {}, container.height_mm = {})",
                            w * 1e3,
                            setup.height_m * 1e3
                        ),
                    });
                }
                z_hi = (z_hi + 0.1 * (z_hi - z_lo)).min(z_max);
            }
        }
    }
    Ok(placed)
}

/// Sites of a face-centred cubic lattice filling a periodic cube of side `side`, the first `n`
/// of them given to the particles in `order` (the standard start of hard-sphere benchmarks:
/// 10976 = 4·14³).
fn fcc_sites(n: usize, side: f64, order: &[usize], sigma: f64) -> Result<Vec<Option<DVec3>>, ConfigError> {
    let k = ((n as f64 / 4.0).cbrt().ceil() as usize).max(1);
    let a = side / k as f64;
    if a / std::f64::consts::SQRT_2 < sigma * (1.0 + 1e-6) {
        return Err(ConfigError::DoesNotFit {
            what: format!(
                "{n} spheres (sample.n_* / sample.layers_*) do not fit an FCC lattice in a periodic box of container.width_mm = {}",
                side * 1e3
            ),
        });
    }
    let basis = [[0.25, 0.25, 0.25], [0.75, 0.75, 0.25], [0.75, 0.25, 0.75], [0.25, 0.75, 0.75]];
    let mut sites = Vec::with_capacity(4 * k * k * k);
    for z in 0..k {
        for y in 0..k {
            for x in 0..k {
                for b in basis {
                    sites.push(DVec3::new((x as f64 + b[0]) * a, (y as f64 + b[1]) * a, (z as f64 + b[2]) * a));
                }
            }
        }
    }
    let mut placed = vec![None; n];
    for (site, &i) in sites.iter().zip(order) {
        placed[i] = Some(*site);
    }
    Ok(placed)
}

/// A coarse hash grid for overlap checks during placement.
struct Grid {
    n_xy: usize,
    n_z: usize,
    cell_xy: f64,
    cell_z: f64,
    members: Vec<Vec<u32>>,
}

impl Grid {
    fn new(width: f64, height: f64, cell: f64, periodic_z: bool) -> Grid {
        let n_xy = ((width / cell).floor() as usize).max(1);
        let n_z = if periodic_z { (height / cell).floor() as usize } else { (height / cell).ceil() as usize }.max(1);
        let cell_z = if periodic_z { height / n_z as f64 } else { cell };
        Grid { n_xy, n_z, cell_xy: width / n_xy as f64, cell_z, members: vec![Vec::new(); n_xy * n_xy * n_z] }
    }

    fn coords(&self, p: DVec3, z_lo: f64) -> [usize; 3] {
        let f = |x: f64, c: f64, n: usize| ((x / c).floor().max(0.0) as usize).min(n - 1);
        [f(p.x, self.cell_xy, self.n_xy), f(p.y, self.cell_xy, self.n_xy), f(p.z - z_lo, self.cell_z, self.n_z)]
    }

    fn add(&mut self, i: usize, p: DVec3, z_lo: f64) {
        let [x, y, z] = self.coords(p, z_lo);
        self.members[(z * self.n_xy + y) * self.n_xy + x].push(i as u32);
    }

    #[allow(clippy::too_many_arguments)]
    fn fits(
        &self,
        p: DVec3,
        r: f64,
        placed: &[Option<DVec3>],
        radius: &dyn Fn(usize) -> f64,
        boundary: Lateral,
        w: f64,
        h: f64,
        z_lo: f64,
    ) -> bool {
        let c = self.coords(p, z_lo);
        let periodic_xy = boundary != Lateral::Walls;
        let periodic_z = boundary == Lateral::PeriodicBox;
        let span = |c: usize, n: usize, periodic: bool| -> Vec<usize> {
            if periodic && n >= 3 {
                vec![(c + n - 1) % n, c, (c + 1) % n]
            } else if periodic {
                (0..n).collect()
            } else {
                (c.saturating_sub(1)..=(c + 1).min(n - 1)).collect()
            }
        };
        for z in span(c[2], self.n_z, periodic_z) {
            for y in span(c[1], self.n_xy, periodic_xy) {
                for x in span(c[0], self.n_xy, periodic_xy) {
                    for &j in &self.members[(z * self.n_xy + y) * self.n_xy + x] {
                        let q = placed[j as usize].expect("members are placed");
                        let mut d = p - q;
                        if periodic_xy {
                            d.x -= w * (d.x / w).round();
                            d.y -= w * (d.y / w).round();
                        }
                        if periodic_z {
                            d.z -= h * (d.z / h).round();
                        }
                        let sigma = r + radius(j as usize);
                        // A small margin keeps the start strictly free of contacts.
                        if d.length_squared() < (sigma * (1.0 + 1e-6)).powi(2) {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use crate::RunConfig;

    fn placed(text: &str) -> Vec<crate::ParticleInit> {
        let (_, v) = RunConfig::parse(text).unwrap();
        super::place(&v).unwrap()
    }

    #[test]
    fn a_sparse_sample_is_placed_above_the_plate_without_overlap() {
        // 60 spheres in a 40 mm tube: the loose fill layer would be thinner than one diameter.
        let text = "seed = 1\n[sample]\nd_small_mm = 1.19\nn_large = 0\nn_small = 60\n[container]\nwidth_mm = 40\n\
                    [[stage]]\nname = \"s\"\nfrequency_hz = 15\ngamma = 2\ncycles = 1\n";
        let p = placed(text);
        let (_, v) = RunConfig::parse(text).unwrap();
        let amplitude = v.setup.max_amplitude_m;
        assert!(p.iter().all(|q| q.position_m.z - q.radius_m >= amplitude));
        crate::Engine::new(v.setup, &p).unwrap();
    }

    #[test]
    fn placement_is_reproducible_from_the_seed() {
        let text = "seed = 9\n[sample]\nd_small_mm = 1.19\nlayers_large = 0.5\nlayers_small = 0.5\n\
                    [[stage]]\nname = \"s\"\nfrequency_hz = 15\ngamma = 2\ncycles = 1\n";
        assert_eq!(placed(text), placed(text));
        assert_ne!(placed(text), placed(&text.replace("seed = 9", "seed = 10")));
    }
}
