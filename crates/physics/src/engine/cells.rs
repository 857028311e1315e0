//! Cell grids of the neighbour search and the regions of cells a particle scans.
//!
//! A grid is uniform; its end rows along a closed (non-periodic) axis are open, so a centre never
//! leaves the grid (in practice the plate, lid and side walls keep every centre inside the
//! finite boxes, which is what the scan regions below rely on). A particle is *tracked* in a grid
//! when its cell coordinates there are kept up to date by cell-crossing events, and *linked* when
//! it is also in that cell's list (so that others find it).

use glam::DVec3;

/// No particle (end of a list); also marks a row past a closed end in a row table.
pub(super) const NONE: u32 = u32::MAX;

/// Largest reach (in cells, along one axis) of a scan region.
pub(super) const MAX_REACH: i32 = 4;

/// Along one axis, the rows at offsets −MAX_REACH..=MAX_REACH from a row, as multiples of the
/// axis stride (so that a cell index is the sum of three entries), or [`NONE`] past a closed end.
pub(super) type RowTable = [u32; 2 * MAX_REACH as usize + 1];

/// A uniform grid with one doubly linked list of particles per cell.
#[derive(Debug, Clone)]
pub(super) struct Grid {
    /// Cells along each axis.
    pub n: [usize; 3],
    /// Cell size along each axis, in m.
    pub size: [f64; 3],
    /// Lower corner of the grid, in m.
    pub origin: [f64; 3],
    /// Periodic axes.
    pub periodic: [bool; 3],
    /// First particle of each cell's list.
    pub head: Vec<u32>,
    /// Next particle in the same list.
    pub next: Vec<u32>,
    prev: Vec<u32>,
    /// Cell index of each tracked particle.
    pub cell_of: Vec<u32>,
    /// Cell coordinates of each tracked particle.
    pub coords: Vec<[u32; 3]>,
    linked: Vec<bool>,
    /// Row tables of every row along each axis.
    row_tables: [Vec<RowTable>; 3],
    /// For each row table entry, the image shift (0 or ±period) that brings a partner in that
    /// row next to a particle in the row of the table.
    shift_tables: [Vec<[f64; 2 * MAX_REACH as usize + 1]>; 3],
}

/// Largest integer not above `x`, without a libm call.
#[inline]
pub(super) fn floor_i(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x { t - 1 } else { t }
}

impl Grid {
    /// A grid of `n` cells of `size` from `origin`, for `particles` particles, none tracked;
    /// `period` is the box length along periodic axes.
    pub fn new(n: [usize; 3], size: [f64; 3], origin: [f64; 3], periodic: [bool; 3], period: [f64; 3], particles: usize) -> Grid {
        Grid {
            n,
            size,
            origin,
            periodic,
            head: vec![NONE; n[0] * n[1] * n[2]],
            next: vec![NONE; particles],
            prev: vec![NONE; particles],
            cell_of: vec![0; particles],
            coords: vec![[0; 3]; particles],
            linked: vec![false; particles],
            row_tables: std::array::from_fn(|k| {
                let stride = [1, n[0] as u32, (n[0] * n[1]) as u32];
                (0..n[k] as i32)
                    .map(|c| {
                        std::array::from_fn(|s| {
                            let nk = n[k] as i32;
                            let mut x = c + s as i32 - MAX_REACH;
                            if x < 0 || x >= nk {
                                if !periodic[k] {
                                    return NONE;
                                }
                                x = x.rem_euclid(nk);
                            }
                            x as u32 * stride[k]
                        })
                    })
                    .collect()
            }),
            shift_tables: std::array::from_fn(|k| {
                (0..n[k] as i32)
                    .map(|c| {
                        std::array::from_fn(|s| {
                            let x = c + s as i32 - MAX_REACH;
                            if !periodic[k] || (0..n[k] as i32).contains(&x) {
                                0.0
                            } else if x < 0 {
                                period[k]
                            } else {
                                -period[k]
                            }
                        })
                    })
                    .collect()
            }),
        }
    }

    #[inline]
    pub fn index(&self, c: [u32; 3]) -> usize {
        (c[2] as usize * self.n[1] + c[1] as usize) * self.n[0] + c[0] as usize
    }

    /// Cell coordinates of a point (clamped to the grid).
    pub fn locate(&self, r: DVec3) -> [u32; 3] {
        let mut c = [0u32; 3];
        for (k, ck) in c.iter_mut().enumerate() {
            let x = floor_i((r[k] - self.origin[k]) / self.size[k]);
            *ck = x.clamp(0, self.n[k] as i64 - 1) as u32;
        }
        c
    }

    /// Rebuild every cell list from the tracked coordinates, inserting in index order, so the
    /// lists depend only on the coordinates (a checkpoint restores exactly these).
    pub fn relink(&mut self) {
        self.head.fill(NONE);
        for i in 0..self.coords.len() {
            self.cell_of[i] = self.index(self.coords[i]) as u32;
            if self.linked[i] {
                self.insert(i, self.cell_of[i] as usize);
            }
        }
    }

    /// Start tracking particle `i` at cell coordinates `c`, linking it if `link`.
    pub fn track(&mut self, i: usize, c: [u32; 3], link: bool) {
        self.coords[i] = c;
        self.linked[i] = link;
        let cell = self.index(c);
        self.cell_of[i] = cell as u32;
        if link {
            self.insert(i, cell);
        }
    }

    fn insert(&mut self, i: usize, cell: usize) {
        let h = self.head[cell];
        self.next[i] = h;
        self.prev[i] = NONE;
        if h != NONE {
            self.prev[h as usize] = i as u32;
        }
        self.head[cell] = i as u32;
    }

    fn remove(&mut self, i: usize) {
        let (p, n) = (self.prev[i], self.next[i]);
        if p != NONE {
            self.next[p as usize] = n;
        } else {
            self.head[self.cell_of[i] as usize] = n;
        }
        if n != NONE {
            self.prev[n as usize] = p;
        }
    }

    /// Move tracked particle `i` to coordinate `to` along `axis`.
    pub fn set_coord(&mut self, i: usize, axis: usize, to: u32) {
        let mut c = self.coords[i];
        c[axis] = to;
        self.coords[i] = c;
        let cell = self.index(c);
        if self.linked[i] {
            self.remove(i);
            self.cell_of[i] = cell as u32;
            self.insert(i, cell);
        } else {
            self.cell_of[i] = cell as u32;
        }
    }

    /// Move tracked particle `i` one cell along `axis` (up or down). Returns the wrap: +1 if it
    /// left the top row of a periodic axis for row 0, −1 for the reverse, 0 otherwise.
    pub fn step(&mut self, i: usize, axis: usize, up: bool) -> i32 {
        let c = self.coords[i][axis];
        let n = self.n[axis] as u32;
        let (to, wrap) = if up {
            if c + 1 == n { (0, 1) } else { (c + 1, 0) }
        } else if c == 0 {
            (n - 1, -1)
        } else {
            (c - 1, 0)
        };
        self.set_coord(i, axis, to);
        wrap
    }

    /// Lower and upper face of cell row `c` along axis k; open (±∞) where the grid ends without
    /// periodicity.
    #[inline]
    pub fn bounds(&self, c: u32, k: usize) -> (f64, f64) {
        let lo = self.origin[k] + c as f64 * self.size[k];
        let hi = lo + self.size[k];
        let lo = if c == 0 && !self.periodic[k] { f64::NEG_INFINITY } else { lo };
        let hi = if c as usize + 1 == self.n[k] && !self.periodic[k] { f64::INFINITY } else { hi };
        (lo, hi)
    }

    /// Finite box of cell row `c` along axis k.
    #[inline]
    pub fn box_bounds(&self, c: i64, k: usize) -> (f64, f64) {
        let lo = self.origin[k] + c as f64 * self.size[k];
        (lo, lo + self.size[k])
    }

    /// The row table of row `c` along axis k.
    #[inline]
    pub fn rows(&self, c: u32, k: usize) -> &RowTable {
        &self.row_tables[k][c as usize]
    }

    /// The image shifts of the row table of row `c` along axis k.
    #[inline]
    pub fn shifts(&self, c: u32, k: usize) -> &[f64; 2 * MAX_REACH as usize + 1] {
        &self.shift_tables[k][c as usize]
    }
}

/// The cells a particle scans for partners of contact distance σ, as offsets from its own cell:
/// every cell whose box comes closer than σ to the own cell's box. Partners in other cells cannot
/// reach contact before one of the two leaves its cell.
#[derive(Debug, Clone)]
pub(super) struct Region {
    /// All offsets, each shifted by [`MAX_REACH`] (an index into a [`RowTable`]).
    pub all: Vec<[u8; 3]>,
    /// After a move through face f (2 × axis + up), the offsets that were not in the region of
    /// the old cell (shifted as `all`).
    pub entering: [Vec<[u8; 3]>; 6],
    /// Largest |offset| along each axis.
    pub reach: [i32; 3],
}

impl Region {
    /// The region for cells of `size` and contact distance `sigma`.
    pub fn new(size: [f64; 3], sigma: f64) -> Region {
        let reach: [i32; 3] = std::array::from_fn(|k| floor_i(sigma / size[k]) as i32 + 1);
        let gap = |o: i32, k: usize| ((o.abs() - 1).max(0)) as f64 * size[k];
        let inside = |o: [i32; 3]| {
            o.iter().zip(reach).all(|(&x, r)| x.abs() <= r)
                && (0..3).map(|k| gap(o[k], k).powi(2)).sum::<f64>() < sigma * sigma
        };
        let mut all = Vec::new();
        for z in -reach[2]..=reach[2] {
            for y in -reach[1]..=reach[1] {
                for x in -reach[0]..=reach[0] {
                    if inside([x, y, z]) {
                        all.push([x, y, z]);
                    }
                }
            }
        }
        let shift = |o: &[i32; 3]| -> [u8; 3] { std::array::from_fn(|k| (o[k] + MAX_REACH) as u8) };
        let entering = std::array::from_fn(|face| {
            let axis = face / 2;
            let e = if face % 2 == 1 { 1 } else { -1 };
            all.iter()
                .filter(|o| {
                    let mut old = **o;
                    old[axis] += e;
                    !inside(old)
                })
                .map(shift)
                .collect()
        });
        let all = all.iter().map(shift).collect();
        Region { all, entering, reach }
    }
}

/// Along one axis, for one fine row: the coarse rows whose boxes come within σ of it, and the
/// squared gaps.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct AxisRange {
    /// Coarse rows (wrapped).
    pub rows: [u32; 5],
    /// Squared gap between the fine row's box and each coarse row's box, in m².
    pub gap2: [f64; 5],
    /// Image shift of each coarse row (0 or ±period).
    pub shift: [f64; 5],
    /// Number of rows.
    pub len: u8,
}

/// For every fine row along each axis, the coarse rows within σ; `None` if a range would visit a
/// periodic coarse row twice or needs more than five rows.
pub(super) fn cross_ranges(fine: &Grid, coarse: &Grid, sigma: f64, period: [f64; 3]) -> Option<[Vec<AxisRange>; 3]> {
    let mut out: [Vec<AxisRange>; 3] = Default::default();
    for k in 0..3 {
        for cf in 0..fine.n[k] {
            let (lo, hi) = fine.box_bounds(cf as i64, k);
            let a = floor_i((lo - sigma - coarse.origin[k]) / coarse.size[k]);
            let b = floor_i((hi + sigma - coarse.origin[k]) / coarse.size[k]);
            let mut r = AxisRange::default();
            let nc = coarse.n[k] as i64;
            if coarse.periodic[k] && b - a + 1 > nc {
                return None;
            }
            for cc in a..=b {
                let (clo, chi) = coarse.box_bounds(cc, k);
                let gap = (clo - hi).max(lo - chi).max(0.0);
                if gap >= sigma {
                    continue;
                }
                let (row, shift) = if cc < 0 || cc >= nc {
                    if !coarse.periodic[k] {
                        continue;
                    }
                    (cc.rem_euclid(nc), if cc < 0 { period[k] } else { -period[k] })
                } else {
                    (cc, 0.0)
                };
                if r.len as usize == r.rows.len() {
                    return None;
                }
                r.shift[r.len as usize] = shift;
                r.rows[r.len as usize] = row as u32;
                r.gap2[r.len as usize] = gap * gap;
                r.len += 1;
            }
            out[k].push(r);
        }
    }
    Some(out)
}
