//! The neighbour scan: every particle in the cells within reach of a particle, shown to a
//! [`Visitor`] (the pair search of a prediction, the overlap search of the checks).

use glam::DVec3;

use super::Engine;
use super::cells::{AxisRange, CellSet, Grid, MAX_REACH, NONE};
use super::face::{Crossing, Level};
use super::neighbours::WideRegions;

/// Something shown every candidate partner of a particle by [`Engine::visit`], the particle
/// itself included: the scan does not skip it, which would cost a branch per partner (a pair
/// search rejects it anyway: with its state at the current time, zero separation is not an
/// approach).
pub(super) trait Visitor {
    /// Partner `j` (possibly the particle itself), whose image next to the particle is shifted by
    /// `shift`.
    fn see(&mut self, engine: &Engine, j: usize, shift: DVec3);
}

impl Engine {
    /// Walk the lists of the cells of `set` around `c` in `grid`, showing every particle in them
    /// to `v`. Where no row along any axis wraps or ends within reach, the runs are stretches at
    /// fixed distances from the own cell's index; in a grid without periodic axes, the same
    /// stretches cut at the ends. Else (a periodic grid), where the x rows neither wrap nor end
    /// within reach, each run of cells along x is a stretch of `head`; where they wrap, the cells
    /// go one by one through the row tables. Either way the cells come in the same order (z, y,
    /// x), so a visitor sees the same partners in the same order.
    #[inline(always)]
    pub(super) fn scan_region<V: Visitor>(&self, grid: &Grid, c: [u32; 3], set: &CellSet, v: &mut V) {
        if set.interior(c) {
            self.scan_stretches(grid, c, set, v);
        } else if grid.closed {
            self.scan_closed(grid, c, set, v);
        } else if c[0] >= set.reach[0] && (c[0] + set.reach[0]) < grid.n[0] as u32 {
            self.scan_runs(grid, c, set, v);
        } else {
            self.scan_offsets(grid, c, set, v);
        }
    }

    /// The runs of `set` around a cell in the interior of `grid` (no row wraps or ends within
    /// reach, so no image shifts): each run the stretch of cell indices at a fixed distance from
    /// the own cell's, of which only the occupied cells are walked, in order.
    #[inline(always)]
    fn scan_stretches<V: Visitor>(&self, grid: &Grid, c: [u32; 3], set: &CellSet, v: &mut V) {
        let own = grid.index(c) as i64;
        for group in &set.groups {
            let mut occupied = 0;
            for s in &set.stretches[group.start as usize..group.end as usize] {
                occupied |= grid.occupied_in((own + s.delta) as usize, s.mask) << s.pos;
            }
            self.walk_group(grid, own, &group.delta, occupied, v);
        }
    }

    /// The occupied cells of a group's word (bit p: the cell at `delta[p]` from `own`), in
    /// order.
    #[inline(always)]
    fn walk_group<V: Visitor>(&self, grid: &Grid, own: i64, delta: &[i32; 64], mut occupied: u64, v: &mut V) {
        while occupied != 0 {
            let cell = (own + delta[occupied.trailing_zeros() as usize] as i64) as usize;
            occupied &= occupied - 1;
            self.walk_list(grid, grid.head_of_occupied(cell), DVec3::ZERO, v);
        }
    }

    /// The runs of `set` around a cell of a grid without periodic axes (no image shifts): the
    /// stretches of [`Engine::scan_stretches`], less the runs whose y or z row lies past an end
    /// and the cells of each run past an x end.
    #[inline(always)]
    fn scan_closed<V: Visitor>(&self, grid: &Grid, c: [u32; 3], set: &CellSet, v: &mut V) {
        // Per axis, the offsets (shifted by MAX_REACH) whose rows exist, as bits.
        let inside = |k: usize| {
            let lo = (MAX_REACH as i64 - c[k] as i64).max(0);
            let hi = (grid.n[k] as i64 + MAX_REACH as i64 - c[k] as i64).min(2 * MAX_REACH as i64 + 1);
            if hi <= lo { 0 } else { ((1u64 << hi) - 1) & !((1u64 << lo) - 1) }
        };
        let (bx, by, bz) = (inside(0), inside(1), inside(2));
        let own = grid.index(c) as i64;
        for group in &set.groups {
            let range = group.start as usize..group.end as usize;
            let mut occupied = 0;
            for (run, s) in set.runs[range.clone()].iter().zip(&set.stretches[range]) {
                let cells = (bx >> run.x0) & s.mask & (((by >> run.y) & (bz >> run.z) & 1).wrapping_neg());
                if cells == 0 {
                    continue;
                }
                // The run's first cell may lie before the grid (its row past an end): read
                // from its first cell that exists.
                let skip = cells.trailing_zeros();
                let first = (own + s.delta + skip as i64) as usize;
                occupied |= grid.occupied_in(first, cells >> skip) << (s.pos + skip);
            }
            self.walk_group(grid, own, &group.delta, occupied, v);
        }
    }

    /// The runs of `set` as stretches of `head` (the x rows neither wrap nor end within reach);
    /// of each run only the cells that hold particles (by the occupancy bits), in order.
    #[inline(always)]
    fn scan_runs<V: Visitor>(&self, grid: &Grid, c: [u32; 3], set: &CellSet, v: &mut V) {
        let (ry, rz) = (grid.rows(c[1], 1), grid.rows(c[2], 2));
        let (sy, sz) = (grid.shifts(c[1], 1), grid.shifts(c[2], 2));
        // Offset x of a run is cell c[0] + x − MAX_REACH, at stride 1 (the sum wraps below 0 and
        // back; a run is cut only where it is not inside the row).
        let x_base = (c[0] as u64).wrapping_sub(MAX_REACH as u64);
        for run in &set.runs {
            // A row past a closed end is NONE, which puts the sum past the end of `head`.
            let row = ry[run.y as usize] as u64 + rz[run.z as usize] as u64;
            let (x0, x1) = (x_base.wrapping_add(run.x0 as u64), x_base.wrapping_add(run.x1 as u64));
            let first = (row + x0) as usize;
            if first >= grid.head.len() {
                continue;
            }
            let mut occupied = grid.occupied(first, (x1 - x0) as u32 + 1);
            let shift = DVec3::new(0.0, sy[run.y as usize], sz[run.z as usize]);
            while occupied != 0 {
                let cell = first + occupied.trailing_zeros() as usize;
                occupied &= occupied - 1;
                self.walk_list(grid, grid.head_of_occupied(cell), shift, v);
            }
        }
    }

    /// Show `v` every particle of the list of `grid` that starts at `head`, its image shifted by
    /// `shift`.
    #[inline(always)]
    fn walk_cell<V: Visitor>(&self, grid: &Grid, head: u32, shift: DVec3, v: &mut V) {
        if head != NONE {
            self.walk_list(grid, head, shift, v);
        }
    }

    /// The occupied cells of the gathered coarse rows, in order; empties `slots`.
    #[inline(always)]
    fn walk_slots<V: Visitor>(
        &self,
        slots: &mut CoarseSlots,
        rx: &AxisRange,
        ry: &AxisRange,
        rz: &AxisRange,
        v: &mut V,
    ) {
        let mut occupied = slots.occupied;
        while occupied != 0 {
            let p = occupied.trailing_zeros() as usize;
            occupied &= occupied - 1;
            let (k, x) = (p / 5, p % 5);
            let [y, z] = slots.yz[k];
            let shift = DVec3::new(rx.shift[x], ry.shift[y as usize], rz.shift[z as usize]);
            self.walk_list(&self.coarse, self.coarse.head_of_occupied(slots.first[k] as usize + x), shift, v);
        }
        slots.occupied = 0;
        slots.len = 0;
    }

    /// As [`Engine::walk_cell`] for a list known not to be empty.
    #[inline(always)]
    fn walk_list<V: Visitor>(&self, grid: &Grid, head: u32, shift: DVec3, v: &mut V) {
        let mut j = head;
        loop {
            let ju = j as usize;
            v.see(self, ju, shift);
            j = grid.next_of(ju);
            if j == NONE {
                break;
            }
        }
    }

    /// The cells of `set` one by one through the row tables (rows that wrap along x).
    #[inline(always)]
    fn scan_offsets<V: Visitor>(&self, grid: &Grid, c: [u32; 3], set: &CellSet, v: &mut V) {
        let (rx, ry, rz) = (grid.rows(c[0], 0), grid.rows(c[1], 1), grid.rows(c[2], 2));
        let (sx, sy, sz) = (grid.shifts(c[0], 0), grid.shifts(c[1], 1), grid.shifts(c[2], 2));
        for &[ox, oy, oz] in &set.offsets {
            let cell = rx[ox as usize] as u64 + ry[oy as usize] as u64 + rz[oz as usize] as u64;
            let Some(&head) = grid.head.get(cell as usize) else {
                continue;
            };
            let shift = DVec3::new(sx[ox as usize], sy[oy as usize], sz[oz as usize]);
            self.walk_cell(grid, head, shift, v);
        }
    }

    /// Show `v` every possible partner of particle `i`: all of them (`entered` = None), or,
    /// right after the crossing `entered` of `i`, those in the cells that entered its region.
    #[inline(always)]
    pub(super) fn visit<V: Visitor>(&self, i: usize, entered: Option<Crossing>, v: &mut V) {
        self.visit_with(i, entered, v, None);
    }

    /// As [`Engine::visit`], in the wide regions of list making if `wide` is given.
    #[inline(always)]
    pub(super) fn visit_with<V: Visitor>(
        &self,
        i: usize,
        entered: Option<Crossing>,
        v: &mut V,
        wide: Option<&WideRegions>,
    ) {
        let (region_ff, region_bf, region_bb, ranges_fb, sigma_fb) = match wide {
            Some(w) => (&w.ff, &w.bf, &w.bb, &w.ranges_fb, w.sigma_fb),
            None => (&self.region_ff, &self.region_bf, &self.region_bb, &self.ranges_fb, self.sigma_fb),
        };
        if !self.big[i] {
            let c = self.fine.coords[i];
            let offsets = match entered {
                Some(crossing) => &region_ff.entering[crossing.face.index()],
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
                if rx.contiguous {
                    // Each row within σ (y, z) a slot of five bits in one word: the cells along
                    // x within σ (+∞ gaps past the range never are) that are occupied. The
                    // occupied cells of up to twelve rows are walked in one loop, in order.
                    let mut slots = CoarseSlots { occupied: 0, len: 0, first: [0; 12], yz: [[0; 2]; 12] };
                    for z in 0..nz {
                        for y in 0..ny {
                            let gyz = rz.gap2[z] + ry.gap2[y];
                            if gyz >= s2 {
                                continue;
                            }
                            let first = (ry.rows[y] + rz.rows[z] + rx.rows[0]) as usize;
                            let near = near_mask(gyz, &rx.gap2, s2);
                            slots.occupied |= self.coarse.occupied_in(first, near) << (5 * slots.len);
                            slots.first[slots.len] = first as u32;
                            slots.yz[slots.len] = [y as u8, z as u8];
                            slots.len += 1;
                            if slots.len == 12 {
                                self.walk_slots(&mut slots, rx, ry, rz, v);
                            }
                        }
                    }
                    self.walk_slots(&mut slots, rx, ry, rz, v);
                    return;
                }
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
                            self.walk_cell(&self.coarse, self.coarse.head[row + rx.rows[x] as usize], shift, v);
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
                Some(Crossing { face, level: Level::Fine | Level::Box }) => {
                    self.scan_region(&self.fine, cf, &bf.entering[face.index()], v)
                }
                Some(Crossing { face, level: Level::Coarse }) => {
                    self.scan_region(&self.coarse, cc, &bb.entering[face.index()], v)
                }
            }
        }
    }
}

/// The coarse rows gathered by a small sphere's scan ([`Engine::visit_with`]): slot k holds
/// bits 5k..5k + 5 of `occupied` (the occupied cells along x from `first[k]`), for the row
/// `yz[k]` of the ranges along y and z.
struct CoarseSlots {
    occupied: u64,
    len: usize,
    first: [u32; 12],
    yz: [[u8; 2]; 12],
}

/// Bit x set where gyz + gap2[x] < s2, for the five entries (the same sums and compares in
/// either path).
#[inline(always)]
fn near_mask(gyz: f64, gap2: &[f64; 5], s2: f64) -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_add_pd, _mm_cmplt_pd, _mm_movemask_pd, _mm_set_pd, _mm_set1_pd};
        // SAFETY: SSE2 is part of every x86_64 CPU (the baseline the crate is compiled for).
        #[allow(unsafe_code)]
        let (lo, hi) = unsafe {
            let (g, s) = (_mm_set1_pd(gyz), _mm_set1_pd(s2));
            (
                _mm_movemask_pd(_mm_cmplt_pd(_mm_add_pd(g, _mm_set_pd(gap2[1], gap2[0])), s)) as u64,
                _mm_movemask_pd(_mm_cmplt_pd(_mm_add_pd(g, _mm_set_pd(gap2[3], gap2[2])), s)) as u64,
            )
        };
        lo | hi << 2 | ((gyz + gap2[4] < s2) as u64) << 4
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let mut near = 0;
        for (x, &g) in gap2.iter().enumerate() {
            near |= ((gyz + g < s2) as u64) << x;
        }
        near
    }
}

#[cfg(test)]
mod tests {
    use super::super::face::Face;
    use super::*;
    use crate::{RunConfig, run::build_engine};

    #[test]
    fn the_mask_of_coarse_rows_within_sigma_is_each_sum_below_sigma_squared() {
        // σ² = 1: with gyz = 0.5, gaps 0.25, 0.5 (0.5 + 0.5 = 1 is not below), 0, 0.75, +∞.
        let gap2 = [0.25, 0.5, 0.0, 0.75, f64::INFINITY];
        assert_eq!(near_mask(0.5, &gap2, 1.0), 0b00101);
        assert_eq!(near_mask(0.0, &gap2, 1.0), 0b01111);
        assert_eq!(near_mask(1.0, &gap2, 1.0), 0);
        // A NaN sum is never within σ, as in the scalar compare.
        assert_eq!(near_mask(f64::NAN, &gap2, 1.0), 0);
        // Every entry on its own (the SSE2 pairs and the fifth one).
        for x in 0..5 {
            let mut g = [f64::INFINITY; 5];
            g[x] = 0.1;
            assert_eq!(near_mask(0.2, &g, 0.5), 1 << x);
        }
    }

    /// Collects the partners shown.
    struct Seen(Vec<usize>);

    impl Visitor for Seen {
        fn see(&mut self, _: &Engine, j: usize, _: DVec3) {
            self.0.push(j);
        }
    }

    /// Whether large sphere `j` can touch a small sphere in fine cell `ci` without either
    /// leaving its cell, as the scans see it: its coarse cell within σ of that fine cell, and its
    /// fine cell in the large spheres' region around `ci` (cell boxes, nearest images along
    /// periodic axes).
    fn in_reach(e: &Engine, ci: [i64; 3], j: usize) -> bool {
        let (cj, fj) = (e.coarse.coords[j], e.fine.coords[j]);
        let mut gap2 = 0.0;
        let mut o = [0u8; 3];
        for k in 0..3 {
            let (lo, hi) = e.fine.box_bounds(ci[k], k);
            let images: &[f64] = if e.fine.periodic[k] { &[-1.0, 0.0, 1.0] } else { &[0.0] };
            let len = e.box_len[k];
            let gap = images
                .iter()
                .map(|m| {
                    let (clo, chi) = e.coarse.box_bounds(cj[k] as i64, k);
                    (clo + m * len - hi).max(lo - chi - m * len).max(0.0)
                })
                .fold(f64::INFINITY, f64::min);
            gap2 += gap * gap;
            let n = e.fine.n[k] as i64;
            let mut d = fj[k] as i64 - ci[k];
            if e.fine.periodic[k] {
                d = (d + n / 2).rem_euclid(n) - n / 2;
            }
            o[k] = (d + MAX_REACH as i64).clamp(0, 255) as u8;
        }
        gap2 < e.sigma_fb * e.sigma_fb && e.region_bf.all.offsets.contains(&o)
    }

    /// A small sphere's scan shows it every large sphere in reach of its fine cell, and so does
    /// its scan right after a crossing (which must show every large sphere in reach that was not
    /// in reach of the old cell), in binary mixtures with side walls and periodic.
    #[test]
    fn a_small_spheres_scans_find_every_large_sphere_in_reach() {
        let walls = "seed = 3\n[sample]\nd_small_mm = 1.19\nlayers_large = 1.0\nlayers_small = 1.0\n\
                     [[stage]]\nname = \"shake\"\nfrequency_hz = 15.0\ngamma = 4.5\ncycles = 1\n";
        let periodic = "seed = 3\n[sample]\nd_small_mm = 1.19\nn_large = 432\nn_small = 432\n[container]\n\
                        lateral = \"periodic_box\"\nwidth_mm = 24.0\nheight_mm = 24.0\n[[stage]]\nname = \"run\"\n\
                        duration_s = 1.0\n";
        for text in [walls, periodic] {
            let (_, v) = RunConfig::parse(text).unwrap();
            let e = build_engine(&v).unwrap();
            assert!(e.two_grid);
            let mut checked = 0;
            for i in (0..e.kin.len()).filter(|&i| !e.big[i]) {
                let ci = e.fine.coords[i].map(i64::from);
                let mut all = Seen(Vec::new());
                e.visit(i, None, &mut all);
                for j in (0..e.kin.len()).filter(|&j| e.big[j] && in_reach(&e, ci, j)) {
                    assert!(all.0.contains(&j), "{i} misses {j}");
                }
                for face in (0..6).map(|f| Face::new(f / 2, f % 2 == 1)) {
                    // The old cell, before the crossing through `face` into this one.
                    let (axis, n) = (face.axis(), e.fine.n[face.axis()] as i64);
                    let mut old = ci;
                    old[axis] += if face.up() { -1 } else { 1 };
                    if !(0..n).contains(&old[axis]) {
                        if !e.fine.periodic[axis] {
                            continue;
                        }
                        old[axis] = old[axis].rem_euclid(n);
                    }
                    let mut entered = Seen(Vec::new());
                    e.visit(i, Some(Crossing { face, level: Level::Fine }), &mut entered);
                    for j in (0..e.kin.len()).filter(|&j| e.big[j] && in_reach(&e, ci, j) && !in_reach(&e, old, j)) {
                        assert!(entered.0.contains(&j), "{i} through {face:?} misses {j}");
                        checked += 1;
                    }
                }
            }
            assert!(checked > 1000, "{checked}");
        }
    }
}
