//! Plausible random packings for tests and demos (not physics): sequential deposition in the
//! tube, each sphere dropped at the lowest of several random positions where it rests on the
//! floor or on spheres already placed.

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::error::{Error, Result, positive};
use crate::geometry::{Container, Sphere};

/// `n` spheres scattered uniformly (overlaps allowed) in the box `[0, lx] × [0, ly] × [0, lz]`
/// metres, every `large_every`-th (ids 0, k, 2k, …) of diameter `d_large`, the others `d_small`;
/// reproducible from `seed`. A load for timing the renderer (`cargo xtask bench`) and for
/// id-buffer checks, not a packing.
pub fn scattered(
    n: u32,
    [lx, ly, lz]: [f64; 3],
    [d_large, d_small]: [f64; 2],
    large_every: u32,
    seed: u64,
) -> Vec<Sphere> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n)
        .map(|id| {
            let d = if id % large_every.max(1) == 0 { d_large } else { d_small };
            let center = [lx * rng.random::<f64>(), ly * rng.random::<f64>(), lz * rng.random::<f64>()];
            Sphere { center, radius: 0.5 * d, id }
        })
        .collect()
}

/// Deposits `counts[k]` spheres of diameter `diameters[k]` (metres) in random order on the
/// floor z = 0 of `container`. Each sphere tries `trials` random horizontal positions inside the
/// walls, falls vertically at each until it touches the floor or a placed sphere, and stays at
/// the lowest of them; larger `trials` gives a denser, flatter packing (the tests use 200). There
/// is no rolling, so the packing stays looser than a shaken one and its bottom layer has holes
/// through which deeper spheres show. Ids are assigned `0, 1, …` in the order of `diameters`.
/// Reproducible from `seed`. Cost O(N · trials · neighbours) with a column grid.
pub fn deposit(
    container: Container,
    diameters: &[f64],
    counts: &[usize],
    trials: usize,
    seed: u64,
) -> Result<Vec<Sphere>> {
    if diameters.len() != counts.len() {
        return Err(Error::InvalidParameter {
            field: "counts.len()",
            value: counts.len() as f64,
            reason: "must equal diameters.len()",
        });
    }
    let trials = trials.max(1);
    let mut radii = Vec::new();
    for (&d, &n) in diameters.iter().zip(counts) {
        positive("diameter", d)?;
        if d >= container.lx.min(container.ly) {
            return Err(Error::InvalidParameter {
                field: "diameter",
                value: d,
                reason: "must be smaller than the container",
            });
        }
        radii.extend(std::iter::repeat_n(0.5 * d, n));
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut order: Vec<usize> = (0..radii.len()).collect();
    for i in (1..order.len()).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    // columns of a horizontal grid with cells of the largest diameter: the spheres a falling
    // sphere can touch lie in its own and the eight neighbouring columns
    let cell = 2.0 * radii.iter().cloned().fold(0.0, f64::max);
    let (nx, ny) = ((container.lx / cell).ceil() as usize, (container.ly / cell).ceil() as usize);
    let cell_of = |x: f64, y: f64| (((x / cell) as usize).min(nx - 1), ((y / cell) as usize).min(ny - 1));
    let mut columns: Vec<Vec<usize>> = vec![Vec::new(); nx * ny];
    let mut placed: Vec<Sphere> = Vec::with_capacity(radii.len());
    for &k in &order {
        let r = radii[k];
        let mut best = [0.0, 0.0, f64::INFINITY];
        for _ in 0..trials {
            let x = rng.random_range(r..container.lx - r);
            let y = rng.random_range(r..container.ly - r);
            let (cx, cy) = cell_of(x, y);
            let mut z = r;
            for gy in cy.saturating_sub(1)..(cy + 2).min(ny) {
                for gx in cx.saturating_sub(1)..(cx + 2).min(nx) {
                    for &j in &columns[gy * nx + gx] {
                        let s: &Sphere = &placed[j];
                        let reach = r + s.radius;
                        let d2 = (x - s.center[0]).powi(2) + (y - s.center[1]).powi(2);
                        if d2 < reach * reach {
                            z = z.max(s.center[2] + (reach * reach - d2).sqrt());
                        }
                    }
                }
            }
            if z < best[2] {
                best = [x, y, z];
            }
        }
        let (cx, cy) = cell_of(best[0], best[1]);
        columns[cy * nx + cx].push(placed.len());
        placed.push(Sphere { center: best, radius: r, id: k as u32 });
    }
    placed.sort_by_key(|s| s.id);
    Ok(placed)
}
