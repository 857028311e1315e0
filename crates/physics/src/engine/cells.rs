//! Cell grids of the neighbour search and the regions of cells a particle scans.
//!
//! A grid is uniform; its end rows along a closed (non-periodic) axis are open, so a centre never
//! leaves the grid (in practice the plate, lid and side walls keep every centre inside the
//! finite boxes, which is what the scan regions below rely on). A particle is *tracked* in a grid
//! when its cell coordinates there are kept up to date by cell-crossing events, and *linked* when
//! it is also in that cell's list (so that others find it).

use crate::permutation::permute;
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
    /// No axis is periodic.
    pub closed: bool,
    /// First particle of each cell's list.
    pub head: Vec<u32>,
    /// One bit per cell, set where its list is not empty, in cell index order (bit `c % 64` of
    /// word `c / 64`), with one spare word at the end so that any run of cells reads two words
    /// ([`Grid::occupied`]).
    occupancy: Vec<u64>,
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
    /// Lower and upper face of every row along each axis ([`Grid::bounds`]), computed once.
    bounds_tables: [Vec<[f64; 2]>; 3],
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
    pub fn new(
        n: [usize; 3],
        size: [f64; 3],
        origin: [f64; 3],
        periodic: [bool; 3],
        period: [f64; 3],
        particles: usize,
    ) -> Grid {
        Grid {
            n,
            size,
            origin,
            periodic,
            closed: !periodic.contains(&true),
            head: vec![NONE; n[0] * n[1] * n[2]],
            occupancy: vec![0; (n[0] * n[1] * n[2]).div_ceil(64) + 1],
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
            bounds_tables: std::array::from_fn(|k| {
                (0..n[k])
                    .map(|c| {
                        let lo = origin[k] + c as f64 * size[k];
                        let hi = lo + size[k];
                        let lo = if c == 0 && !periodic[k] { f64::NEG_INFINITY } else { lo };
                        let hi = if c + 1 == n[k] && !periodic[k] { f64::INFINITY } else { hi };
                        [lo, hi]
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

    /// Rebuild every cell list from the tracked coordinates, inserting the particles in the
    /// order `order` (the engine's slots in label order), so the lists depend only on the
    /// coordinates and the labels (a checkpoint restores exactly these).
    pub fn relink(&mut self, order: &[u32]) {
        if self.coords.is_empty() {
            return;
        }
        self.head.fill(NONE);
        self.occupancy.fill(0);
        for &i in order {
            let i = i as usize;
            self.cell_of[i] = self.index(self.coords[i]) as u32;
            if self.linked[i] {
                self.insert(i, self.cell_of[i] as usize);
            }
        }
    }

    /// Move the tracking data of every particle from its old slot to its new one
    /// (`old_of_new[new] = old`, `new_of_old` the inverse), keeping every list's order; `done` is
    /// scratch of one entry per particle. Nothing else changes.
    pub fn permute(&mut self, old_of_new: &[u32], new_of_old: &[u32], done: &mut [bool]) {
        if self.coords.is_empty() {
            return;
        }
        permute(&mut self.next, old_of_new, done);
        permute(&mut self.prev, old_of_new, done);
        permute(&mut self.cell_of, old_of_new, done);
        permute(&mut self.coords, old_of_new, done);
        permute(&mut self.linked, old_of_new, done);
        let map = |j: &mut u32| {
            if *j != NONE {
                *j = new_of_old[*j as usize];
            }
        };
        self.next.iter_mut().for_each(map);
        self.prev.iter_mut().for_each(map);
        // The heads of the occupied cells only (the tube holds far more cells than particles).
        for s in 0..self.coords.len() {
            if self.linked[s] && self.prev[s] == NONE {
                self.head[self.cell_of[s] as usize] = s as u32;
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
        self.occupancy[cell / 64] |= 1 << (cell % 64);
    }

    fn remove(&mut self, i: usize) {
        let (p, n) = (self.prev[i], self.next[i]);
        if p != NONE {
            self.next[p as usize] = n;
        } else {
            let cell = self.cell_of[i] as usize;
            self.head[cell] = n;
            if n == NONE {
                self.occupancy[cell / 64] &= !(1 << (cell % 64));
            }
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

    /// Which of the `len` ≤ 64 cells from index `first` on hold particles: bit k for cell
    /// `first + k`.
    #[inline(always)]
    pub fn occupied(&self, first: usize, len: u32) -> u64 {
        let (w, off) = (first / 64, first % 64);
        let two = (self.occupancy[w] as u128) | ((self.occupancy[w + 1] as u128) << 64);
        let bits = (two >> off) as u64;
        bits & (u64::MAX >> (64 - len))
    }

    /// First particle of the list of `cell`, a cell whose occupancy bit a scan found set.
    #[inline(always)]
    pub fn head_of_occupied(&self, cell: usize) -> u32 {
        // Occupancy bits are set only for cells of the grid (the bits past the last cell and the
        // spare word stay clear), so a cell found by its bit is one of `head`.
        debug_assert!(cell < self.head.len(), "cell {cell} of {}", self.head.len());
        // SAFETY: `cell < head.len()` by the invariant above.
        #[allow(unsafe_code)]
        unsafe {
            *self.head.get_unchecked(cell)
        }
    }

    /// The particle after `j` in its cell's list, `j` a particle of a list of this grid.
    #[inline(always)]
    pub fn next_of(&self, j: usize) -> u32 {
        // A list holds only particle indices, and `next` has one entry per particle.
        debug_assert!(j < self.next.len(), "particle {j} of {}", self.next.len());
        // SAFETY: `j < next.len()` by the invariant above.
        #[allow(unsafe_code)]
        unsafe {
            *self.next.get_unchecked(j)
        }
    }

    /// As [`Grid::occupied`] for the cells of `mask` (its low bits) from index `first` on.
    #[inline(always)]
    pub fn occupied_in(&self, first: usize, mask: u64) -> u64 {
        let (w, off) = (first / 64, first % 64);
        let two = (self.occupancy[w] as u128) | ((self.occupancy[w + 1] as u128) << 64);
        ((two >> off) as u64) & mask
    }

    /// Lower and upper face of cell row `c` along axis k; open (±∞) where the grid ends without
    /// periodicity.
    #[inline]
    pub fn bounds(&self, c: u32, k: usize) -> (f64, f64) {
        let [lo, hi] = self.bounds_tables[k][c as usize];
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

/// A run of cells along x at one (y, z) offset: offsets `x0..=x1` (all shifted by
/// [`MAX_REACH`]), which are neighbours in memory when the row does not wrap or end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Run {
    /// y offset.
    pub y: u8,
    /// z offset.
    pub z: u8,
    /// First x offset.
    pub x0: u8,
    /// Last x offset (inclusive).
    pub x1: u8,
}

/// A run of [`Run`] in the interior of a grid: its first cell's index less the own cell's, and
/// the bits of its cells in an occupancy word that starts at its first cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Stretch {
    /// Index of the run's first cell less the own cell's index.
    pub delta: i64,
    /// The low x1 − x0 + 1 bits.
    pub mask: u64,
    /// Where the run's bits start in its group's word ([`StretchGroup`]).
    pub pos: u32,
}

/// Consecutive runs of a [`CellSet`] whose cells fit one 64-bit word together, each run's bits
/// at its [`Stretch::pos`], so that a scan walks the occupied cells of the whole group in one
/// loop (one loop end for several runs).
#[derive(Debug, Clone)]
pub(super) struct StretchGroup {
    /// The group's runs, `start..end` of [`CellSet::runs`] and [`CellSet::stretches`].
    pub start: u32,
    pub end: u32,
    /// For each bit of the word, the index of its cell less the own cell's (in the interior).
    pub delta: [i32; 64],
}

/// A set of cell offsets from a particle's own cell, one by one and as runs along x, for the
/// cells of one grid.
#[derive(Debug, Clone)]
pub(super) struct CellSet {
    /// The offsets, each shifted by [`MAX_REACH`] (an index into a [`RowTable`]), z-major.
    pub offsets: Vec<[u8; 3]>,
    /// The same cells as runs along x.
    pub runs: Vec<Run>,
    /// The runs as stretches of the grid's cell indices, for a cell in its interior
    /// ([`CellSet::interior`]).
    pub stretches: Vec<Stretch>,
    /// The stretches in groups of at most 64 cells, in order.
    pub groups: Vec<StretchGroup>,
    /// Largest |offset| along each axis (unshifted).
    pub reach: [u32; 3],
    /// Along each axis, how many rows of the grid are interior: a row c is if
    /// reach ≤ c < n − reach.
    inner: [u32; 3],
}

impl CellSet {
    /// From shifted offsets in z, y, x order, for a grid of `n` cells.
    fn new(offsets: Vec<[u8; 3]>, n: [usize; 3]) -> CellSet {
        let mut runs: Vec<Run> = Vec::new();
        for &[x, y, z] in &offsets {
            match runs.last_mut() {
                Some(r) if r.y == y && r.z == z && r.x1 + 1 == x => r.x1 = x,
                _ => runs.push(Run { y, z, x0: x, x1: x }),
            }
        }
        let reach: [u32; 3] = std::array::from_fn(|k| {
            offsets.iter().map(|o| (o[k] as i32 - MAX_REACH).unsigned_abs()).max().unwrap_or(0)
        });
        let inner = std::array::from_fn(|k| (n[k] as u32).saturating_sub(2 * reach[k]));
        let (sy, sz) = (n[0] as i64, (n[0] * n[1]) as i64);
        let mut stretches: Vec<Stretch> = runs
            .iter()
            .map(|r| {
                let o = |x: u8| x as i64 - MAX_REACH as i64;
                Stretch {
                    delta: o(r.z) * sz + o(r.y) * sy + o(r.x0),
                    mask: u64::MAX >> (63 - (r.x1 - r.x0) as u32),
                    pos: 0,
                }
            })
            .collect();
        let mut groups: Vec<StretchGroup> = Vec::new();
        let mut used = 64;
        for (k, s) in stretches.iter_mut().enumerate() {
            let len = s.mask.count_ones();
            if used + len > 64 {
                groups.push(StretchGroup { start: k as u32, end: k as u32, delta: [0; 64] });
                used = 0;
            }
            let g = groups.last_mut().expect("a group");
            s.pos = used;
            for b in 0..len {
                g.delta[(used + b) as usize] = i32::try_from(s.delta + b as i64).expect("cell offset fits i32");
            }
            g.end = k as u32 + 1;
            used += len;
        }
        CellSet { offsets, runs, stretches, groups, reach, inner }
    }

    /// Whether every cell of the set around cell `c` lies inside the grid, none across a
    /// periodic edge or past a closed end (then its runs are its [`CellSet::stretches`], with
    /// no image shift).
    #[inline(always)]
    pub fn interior(&self, c: [u32; 3]) -> bool {
        (c[0].wrapping_sub(self.reach[0]) < self.inner[0])
            & (c[1].wrapping_sub(self.reach[1]) < self.inner[1])
            & (c[2].wrapping_sub(self.reach[2]) < self.inner[2])
    }
}

/// The cells a particle scans for partners of contact distance σ, as offsets from its own cell:
/// every cell whose box comes closer than σ to the own cell's box. Partners in other cells cannot
/// reach contact before one of the two leaves its cell.
#[derive(Debug, Clone)]
pub(super) struct Region {
    /// All cells.
    pub all: CellSet,
    /// After a move through face f (2 × axis + up), the cells that were not in the region of
    /// the old cell.
    pub entering: [CellSet; 6],
    /// Largest |offset| along each axis.
    pub reach: [i32; 3],
}

impl Region {
    /// The region for the cells of `grid` and contact distance `sigma`.
    pub fn new(grid: &Grid, sigma: f64) -> Region {
        let (size, n) = (grid.size, grid.n);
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
            CellSet::new(
                all.iter()
                    .filter(|o| {
                        let mut old = **o;
                        old[axis] += e;
                        !inside(old)
                    })
                    .map(shift)
                    .collect(),
                n,
            )
        });
        let all = CellSet::new(all.iter().map(shift).collect(), n);
        Region { all, entering, reach }
    }
}

/// Along one axis, for one fine row: the coarse rows whose boxes come within σ of it, and the
/// squared gaps.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct AxisRange {
    /// Coarse rows (wrapped), times the coarse grid's stride along the axis, so that a cell
    /// index is the sum of three entries.
    pub rows: [u32; 5],
    /// Squared gap between the fine row's box and each coarse row's box, in m² (+∞ past `len`).
    pub gap2: [f64; 5],
    /// Image shift of each coarse row (0 or ±period).
    pub shift: [f64; 5],
    /// Number of rows.
    pub len: u8,
    /// Whether the rows are neighbours in memory along x (each entry the previous one plus 1:
    /// the range does not wrap), so that their cells are a stretch of the grid's cells.
    pub contiguous: bool,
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
            let mut r = AxisRange { gap2: [f64::INFINITY; 5], ..AxisRange::default() };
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
                let stride = [1, coarse.n[0], coarse.n[0] * coarse.n[1]][k];
                r.rows[r.len as usize] = (row as usize * stride) as u32;
                r.gap2[r.len as usize] = gap * gap;
                r.len += 1;
            }
            r.contiguous = (1..r.len as usize).all(|e| r.rows[e] == r.rows[0] + e as u32);
            out[k].push(r);
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn region_of_cells_as_large_as_sigma_is_the_27_cells_in_9_runs() {
        let r = Region::new(&Grid::new([8; 3], [1.0; 3], [0.0; 3], [false; 3], [0.0; 3], 0), 1.0);
        assert_eq!(r.reach, [2, 2, 2]);
        // Reach 2 along an axis only with 0 along both others would need a gap < σ: the gap of
        // offset ±2 is one cell, exactly σ, so it is out; the region is the 3×3×3 block.
        assert_eq!(r.all.offsets.len(), 27);
        assert_eq!(r.all.runs.len(), 9);
        assert!(r.all.runs.iter().all(|run| run.x0 == 3 && run.x1 == 5));
        assert_eq!(r.all.reach[0], 1);
        // Moving up in x brings in the plane x = +1: 9 runs of one cell.
        let up_x = &r.entering[1];
        assert_eq!(up_x.offsets.len(), 9);
        assert!(up_x.runs.iter().all(|run| run.x0 == 5 && run.x1 == 5));
        // Moving up in z brings in the plane z = +1: three runs of three.
        let up_z = &r.entering[5];
        assert_eq!(
            up_z.runs,
            vec![Run { y: 3, z: 5, x0: 3, x1: 5 }, Run { y: 4, z: 5, x0: 3, x1: 5 }, Run { y: 5, z: 5, x0: 3, x1: 5 }]
        );
    }

    #[test]
    fn runs_are_packed_into_groups_of_at_most_64_cells() {
        // Nine runs of nine cells (x offsets −4..=4, y −4..=4, z 0) in a grid 20 × 20 × 20:
        // seven fill 63 bits of the first word, the eighth would pass 64, so the second group
        // holds the last two.
        let offsets = (0..9u8).flat_map(|y| (0..9u8).map(move |x| [x, y, 4])).collect();
        let set = CellSet::new(offsets, [20; 3]);
        assert_eq!(set.runs.len(), 9);
        assert_eq!(set.groups.len(), 2);
        assert_eq!((set.groups[0].start, set.groups[0].end), (0, 7));
        assert_eq!((set.groups[1].start, set.groups[1].end), (7, 9));
        let pos: Vec<u32> = set.stretches.iter().map(|s| s.pos).collect();
        assert_eq!(pos, [0, 9, 18, 27, 36, 45, 54, 0, 9]);
        // Bit b of a group is cell (x, y) = (b % 9 − 4, run − 4) of the run: index x + 20 y.
        for (k, g) in set.groups.iter().enumerate() {
            for b in 0..(g.end - g.start) * 9 {
                let run = 7 * k as i32 + (b / 9) as i32;
                assert_eq!(g.delta[b as usize], (b % 9) as i32 - 4 + 20 * (run - 4), "group {k} bit {b}");
            }
        }
    }

    #[test]
    fn permute_moves_each_entry_to_its_new_slot() {
        // new slot 0 takes old 2, 1 takes old 0, 2 takes old 3, 3 takes old 1, 4 stays.
        let old_of_new = [2, 0, 3, 1, 4];
        let mut v = ['a', 'b', 'c', 'd', 'e'];
        permute(&mut v, &old_of_new, &mut [false; 5]);
        assert_eq!(v, ['c', 'a', 'd', 'b', 'e']);
    }

    #[test]
    fn a_permuted_grid_keeps_every_list_in_order() {
        let mut g = Grid::new([2, 1, 1], [1.0; 3], [0.0; 3], [false; 3], [0.0; 3], 4);
        // Cell 0 holds 2 then 0 (inserted 0, 2); cell 1 holds 3 then 1.
        for i in 0..4 {
            g.track(i, [(i % 2) as u32, 0, 0], true);
        }
        let list = |g: &Grid, cell: usize| {
            let mut out = Vec::new();
            let mut j = g.head[cell];
            while j != NONE {
                out.push(j);
                j = g.next[j as usize];
            }
            out
        };
        assert_eq!((list(&g, 0), list(&g, 1)), (vec![2, 0], vec![3, 1]));
        // Old 0, 1, 2, 3 go to 3, 0, 1, 2.
        let old_of_new = [1, 2, 3, 0];
        let new_of_old = [3, 0, 1, 2];
        g.permute(&old_of_new, &new_of_old, &mut [false; 4]);
        assert_eq!((list(&g, 0), list(&g, 1)), (vec![1, 3], vec![2, 0]));
        assert_eq!(g.coords[3], [0, 0, 0]);
        assert_eq!(g.cell_of[0], 1);
    }

    #[test]
    fn runs_cover_exactly_the_offsets() {
        let r = Region::new(&Grid::new([8; 3], [1.0, 1.0, 0.8], [0.0; 3], [false; 3], [0.0; 3], 0), 1.5);
        for set in std::iter::once(&r.all).chain(r.entering.iter()) {
            let mut from_runs: Vec<[u8; 3]> = Vec::new();
            for run in &set.runs {
                for x in run.x0..=run.x1 {
                    from_runs.push([x, run.y, run.z]);
                }
            }
            assert_eq!(from_runs, set.offsets);
        }
    }
}
