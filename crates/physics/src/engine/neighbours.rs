//! Neighbour lists with a shell: each particle keeps the partners it can reach while both stay
//! in their boxes, so that a prediction tests the partners in its list instead of scanning the
//! cells.
//!
//! Every particle has a *box*: the cube of half-width `s` (the shell) around its centre at the
//! last time its list was made. While the centre stays in the box, particles i and j can touch
//! only if the boxes come within σ_ij of each other: with g_k = max(|c_i,k − c_j,k| − 2s, 0) the
//! per-axis gaps of the box centres c, only if Σ g_k² < σ_ij². Each particle's list holds exactly
//! the partners for which that holds (the relation is symmetric, and so are the lists). A box is
//! a cube, not a sphere, so that leaving it is a linear root in x and y and the parabola of a
//! cell face in z (a sphere under gravity would need a quartic).
//!
//! In list mode the cell grids track the box centres, not the current centres: a particle moves
//! in the grids only when it leaves its box (a box-exit event, counted as a cell event, a
//! [`Crossing`](super::face::Crossing) of [`Level::Box`](super::face::Level::Box)). Then it is taken out of its partners' lists, gets a new box at its current
//! centre, finds its new partners among the particles whose box centres lie in the cells within
//! σ + 2√3 s of its own (the wide regions), and enters their lists. Its own prediction then
//! scans the new list; the new partners need none: each of them was predicted against the
//! particle's unchanged path, and the particle now holds any collision with them that comes
//! first for it (the argument of `engine/candidates.rs`).
//!
//! The engine chooses the mode itself ([`Engine::mode_step`]): the lists pay where particles
//! make many collisions per box (dense beds), the cell scan where they fly (gases, a bed in
//! flight). A list holds at most [`CAP`] partners; if one would overflow, the engine goes back to
//! the cell scan right after that event (deterministic: the same state overflows at the same
//! event). [`Engine::rebuild`] always returns to the cell scan, as a restored engine starts.

use glam::DVec3;

use super::Engine;
use super::cells::{AxisRange, Grid, MAX_REACH, Region, cross_ranges};
use super::scan::Visitor;
use super::storage::Kin;
use crate::dynamics;
use crate::permutation::permute;

/// Most partners in one list.
pub(super) const CAP: usize = 96;

/// The shell s, relative to the smallest diameter.
pub(super) const SHELL: f64 = 0.2;

/// Events per particle between two choices of the mode.
pub(super) const WINDOW: u64 = 64;

/// The cell scan switches to lists below this many cell crossings per collision.
pub(super) const LISTS_ON: f64 = 0.1;

/// Windows in a row below [`LISTS_ON`] before the lists go on (a bed that rests on the plate
/// for part of a window and flies for the next does not switch).
pub(super) const LOW_WINDOWS: u32 = 2;

/// List mode switches back to the cell scan above this many box exits per collision.
pub(super) const LISTS_OFF: f64 = 0.2;

/// Relative margin on the contact distances of the box test and the wide regions, against
/// round-off in positions at a box exit.
const MARGIN: f64 = 1e-9;

/// The scan regions of list making: as the engine's, for contact distances widened by 2√3 s.
#[derive(Debug, Clone)]
pub(super) struct WideRegions {
    /// Fine cells a fine-list particle scans for fine-list partners.
    pub ff: Region,
    /// Fine cells a big particle scans for fine-list partners.
    pub bf: Region,
    /// Coarse cells a big particle scans for big partners.
    pub bb: Region,
    /// Coarse rows a fine-list particle scans for big partners, per fine row and axis.
    pub ranges_fb: [Vec<AxisRange>; 3],
    /// The widened contact distance of those rows, in m.
    pub sigma_fb: f64,
}

/// Every particle's box and list, by slot.
#[derive(Debug, Clone)]
pub(super) struct Neighbours {
    /// Half-width s of every box, in m.
    pub half: f64,
    /// Box centres.
    pub centre: Vec<DVec3>,
    /// List lengths.
    pub len: Vec<u32>,
    /// Lists (the first `len` entries are partners' slots).
    pub list: Vec<[u32; CAP]>,
    /// A list would have overflowed: the engine drops the lists after this event.
    pub overflow: bool,
    /// The regions of list making.
    pub wide: WideRegions,
    /// Box length along periodic axes (0 along closed ones).
    image_len: [f64; 3],
    /// Half of it (∞ along closed axes).
    image_half: [f64; 3],
}

/// Whether the regions of a widened distance fit the grids' tables.
fn fits(g: &Grid, r: &Region) -> bool {
    (0..3).all(|k| r.reach[k] <= MAX_REACH && (!g.periodic[k] || g.n[k] as i32 > 2 * r.reach[k]))
}

impl Neighbours {
    /// Lists for `n` particles with shell `half` (m), given the engine's grids and contact
    /// distances (fine–fine `sigma_ff`, big–fine `sigma_fb`, big–big `sigma_bb`); `None` if the
    /// wide regions do not fit the grids.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        n: usize,
        half: f64,
        fine: &Grid,
        coarse: &Grid,
        two_grid: bool,
        sigma_ff: f64,
        sigma_fb: f64,
        sigma_bb: f64,
        period: [f64; 3],
    ) -> Option<Neighbours> {
        let widen = |s: f64| (s + 2.0 * 3f64.sqrt() * half) * (1.0 + MARGIN);
        let ff = Region::new(fine, widen(sigma_ff));
        if !fits(fine, &ff) {
            return None;
        }
        let wide = if two_grid {
            let bf = Region::new(fine, widen(sigma_fb));
            let bb = Region::new(coarse, widen(sigma_bb));
            if !fits(fine, &bf) || !fits(coarse, &bb) {
                return None;
            }
            let ranges_fb = cross_ranges(fine, coarse, widen(sigma_fb), period)?;
            WideRegions { ff, bf, bb, ranges_fb, sigma_fb: widen(sigma_fb) }
        } else {
            let empty = Region::new(coarse, 0.5);
            WideRegions { ff, bf: empty.clone(), bb: empty, ranges_fb: Default::default(), sigma_fb: widen(sigma_fb) }
        };
        Some(Neighbours {
            half,
            centre: vec![DVec3::ZERO; n],
            len: vec![0; n],
            list: vec![[0; CAP]; n],
            overflow: false,
            wide,
            image_len: std::array::from_fn(|k| period[k]),
            image_half: std::array::from_fn(|k| if period[k] > 0.0 { 0.5 * period[k] } else { f64::INFINITY }),
        })
    }

    /// Whether the boxes around centres `a` and `b` come within `sigma` of each other.
    #[inline(always)]
    pub fn boxes_touch(&self, a: DVec3, b: DVec3, sigma: f64) -> bool {
        let d = a - b;
        let mut gap2 = 0.0;
        for k in 0..3 {
            let mut x = d[k];
            if x > self.image_half[k] {
                x -= self.image_len[k];
            } else if x < -self.image_half[k] {
                x += self.image_len[k];
            }
            let g = (x.abs() - 2.0 * self.half).max(0.0);
            gap2 += g * g;
        }
        let s = sigma * (1.0 + MARGIN);
        gap2 < s * s
    }

    /// Time from now until a centre with state `k` leaves the box around `c`, +∞ if never.
    #[inline]
    pub fn exit(&self, c: DVec3, k: &Kin, g: f64) -> f64 {
        let s = self.half;
        let mut best = f64::INFINITY;
        for axis in 0..2 {
            if let Some((tau, _)) = dynamics::linear_exit(k.r[axis], k.v[axis], c[axis] - s, c[axis] + s) {
                best = best.min(tau);
            }
        }
        // A centre that rises to the upper face leaves through it before it could fall back.
        if let Some(tau) = dynamics::parabola_exit_up(k.r.z, k.v.z, g, c.z + s) {
            best = best.min(tau);
        } else if let Some(tau) = dynamics::parabola_exit_down(k.r.z, k.v.z, g, c.z - s) {
            best = best.min(tau);
        }
        best
    }

    /// The partners of `i`.
    #[inline(always)]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.list[i][..self.len[i] as usize]
    }

    /// Append `j` to the list of `i`; false (and nothing appended) if it is full.
    fn push(&mut self, i: usize, j: u32) -> bool {
        let l = self.len[i] as usize;
        if l == CAP {
            self.overflow = true;
            return false;
        }
        self.list[i][l] = j;
        self.len[i] += 1;
        true
    }

    /// Take `i` out of every partner's list (the last entry fills its place) and empty its own.
    fn unlink(&mut self, i: usize) {
        for a in 0..self.len[i] as usize {
            let j = self.list[i][a] as usize;
            let l = self.len[j] as usize;
            if let Some(b) = self.list[j][..l].iter().position(|&x| x as usize == i) {
                self.list[j][b] = self.list[j][l - 1];
                self.len[j] -= 1;
            }
        }
        self.len[i] = 0;
    }

    /// Move every slot's data to its new slot (`old_of_new[new] = old`) and rename the partners,
    /// keeping each list's order.
    pub fn permute(&mut self, old_of_new: &[u32], new_of_old: &[u32], done: &mut [bool]) {
        permute(&mut self.centre, old_of_new, done);
        permute(&mut self.len, old_of_new, done);
        permute(&mut self.list, old_of_new, done);
        for (l, &len) in self.list.iter_mut().zip(&self.len) {
            for j in &mut l[..len as usize] {
                *j = new_of_old[*j as usize];
            }
        }
    }
}

/// Collects the partners of a particle whose boxes come within contact of its box.
struct ListBuild<'a> {
    nb: &'a Neighbours,
    me: usize,
    centre: DVec3,
    radius: f64,
    found: &'a mut Vec<u32>,
}

impl Visitor for ListBuild<'_> {
    #[inline(always)]
    fn see(&mut self, e: &Engine, j: usize, _shift: DVec3) {
        let nb = self.nb;
        if j != self.me && nb.boxes_touch(self.centre, nb.centre[j], self.radius + e.kin[j].radius) {
            self.found.push(j as u32);
        }
    }
}

impl Engine {
    /// Move particle `i` (in the grids) to the cells of its box centre `c`.
    fn place_box(&mut self, i: usize, c: DVec3) {
        let cf = self.fine.locate(c);
        for (axis, &to) in cf.iter().enumerate() {
            if self.fine.coords[i][axis] != to {
                self.fine.set_coord(i, axis, to);
            }
        }
        if self.big[i] {
            let cc = self.coarse.locate(c);
            for (axis, &to) in cc.iter().enumerate() {
                if self.coarse.coords[i][axis] != to {
                    self.coarse.set_coord(i, axis, to);
                }
            }
        }
    }

    /// Wrap the centre of particle `i` (at the current time) into the box along periodic axes,
    /// counting the image crossed.
    fn wrap_centre(&mut self, i: usize) {
        for axis in 0..3 {
            let l = self.image_len[axis];
            if l == 0.0 {
                continue;
            }
            let x = self.kin[i].r[axis];
            if x >= l {
                self.kin[i].r[axis] = x - l;
                self.images[i][axis] += 1;
            } else if x < 0.0 {
                self.kin[i].r[axis] = x + l;
                self.images[i][axis] -= 1;
            }
        }
    }

    /// The partners whose boxes touch the box of `i`, appended to `found` in scan order.
    fn find_partners(&self, i: usize, found: &mut Vec<u32>) {
        let nb = self.nbr.as_ref().expect("list mode");
        let mut build = ListBuild { nb, me: i, centre: nb.centre[i], radius: self.kin[i].radius, found };
        self.visit_with(i, None, &mut build, Some(&nb.wide));
    }

    /// Particle `i` (at the current time) left its box: a new box at its centre, a new list, and
    /// it in its new partners' lists.
    pub(super) fn relist(&mut self, i: usize) {
        self.wrap_centre(i);
        let c = self.kin[i].r;
        let nb = self.nbr.as_mut().expect("list mode");
        nb.unlink(i);
        nb.centre[i] = c;
        self.place_box(i, c);
        let mut found = std::mem::take(&mut self.nbr_scratch);
        found.clear();
        self.find_partners(i, &mut found);
        let nb = self.nbr.as_mut().expect("list mode");
        for &j in &found {
            if nb.push(i, j) {
                nb.push(j as usize, i as u32);
            }
        }
        if nb.overflow {
            // The mode is chosen after this event.
            self.mode_countdown = 1;
        }
        self.nbr_scratch = found;
    }

    /// Every particle (synchronised) gets a box at its centre and its list, made in label order;
    /// the cell lists are relinked in label order.
    pub(super) fn relist_all(&mut self) {
        let Some(nb) = self.nbr.as_mut() else {
            return;
        };
        nb.overflow = false;
        nb.len.fill(0);
        for i in 0..self.kin.len() {
            self.wrap_centre(i);
            let c = self.kin[i].r;
            self.nbr.as_mut().expect("list mode").centre[i] = c;
            self.fine.coords[i] = self.fine.locate(c);
            if self.big[i] {
                self.coarse.coords[i] = self.coarse.locate(c);
            }
        }
        self.fine.relink(&self.slot);
        if self.two_grid {
            self.coarse.relink(&self.slot);
        }
        let mut found = std::mem::take(&mut self.nbr_scratch);
        for l in 0..self.slot.len() {
            let i = self.slot[l] as usize;
            found.clear();
            self.find_partners(i, &mut found);
            let nb = self.nbr.as_mut().expect("list mode");
            for &j in &found {
                nb.push(i, j);
            }
        }
        self.nbr_scratch = found;
    }

    /// Show `v` every partner in the list of `i`, with the image shift of the nearest image.
    #[inline(always)]
    pub(super) fn visit_list<V: Visitor>(&self, i: usize, nb: &Neighbours, v: &mut V) {
        let ri = self.kin[i].r;
        for &j in nb.of(i) {
            let j = j as usize;
            let shift = if self.any_periodic {
                let d = ri - self.kin[j].r;
                let m = self.minimum_image(d);
                m - d
            } else {
                DVec3::ZERO
            };
            v.see(self, j, shift);
        }
    }

    /// The lists, in list mode.
    #[inline(always)]
    pub(super) fn lists(&self) -> Option<&Neighbours> {
        if self.lists_on { self.nbr.as_ref() } else { None }
    }

    /// After every event: every [`WINDOW`] events per particle (or right after an overflow),
    /// choose the mode by the cell events per collision of the window: lists on after
    /// [`LOW_WINDOWS`] windows in a row below [`LISTS_ON`] crossings per collision, off after one
    /// above [`LISTS_OFF`] box exits per collision.
    #[inline(always)]
    pub(super) fn mode_step(&mut self) {
        self.mode_countdown -= 1;
        if self.mode_countdown == 0 {
            self.choose_mode();
        }
    }

    /// The choice of [`Engine::mode_step`], at the end of a window.
    #[inline(never)]
    fn choose_mode(&mut self) {
        let overflow = self.nbr.as_ref().is_some_and(|nb| nb.overflow);
        let cells = self.counts.cell - self.mode_mark.0;
        let collisions = self.counts.collisions() - self.mode_mark.1;
        let rate = cells as f64 / collisions.max(1) as f64;
        if overflow || (self.lists_on && rate > LISTS_OFF) {
            self.set_lists(false);
        } else if !self.lists_on {
            self.mode_low = if rate < LISTS_ON { self.mode_low + 1 } else { 0 };
            if self.mode_low >= LOW_WINDOWS {
                self.set_lists(true);
                if self.nbr.as_ref().is_some_and(|nb| nb.overflow) {
                    self.set_lists(false);
                }
            }
        }
        self.mark_window();
    }

    fn mark_window(&mut self) {
        self.mode_countdown = WINDOW * self.kin.len() as u64;
        self.mode_mark = (self.counts.cell, self.counts.collisions());
    }

    /// Switch to list mode (`on`) or back to the cell scan, now: every particle synchronised,
    /// placed in the grids (by its box centre or by its centre), its kept candidates dropped, and
    /// re-predicted.
    fn set_lists(&mut self, on: bool) {
        self.synchronise();
        if on {
            self.lists_on = true;
            self.relist_all();
        } else {
            self.reset_mode();
            self.fine.relink(&self.slot);
            if self.two_grid {
                self.coarse.relink(&self.slot);
            }
        }
        self.coll.fill(super::candidates::Candidates::EMPTY);
        for i in 0..self.kin.len() {
            self.predict(i);
        }
    }

    /// Leave list mode (the particles synchronised): every centre wrapped and located in the
    /// grids as the cell scan tracks it; the window of the mode choice starts again. The caller
    /// relinks the cell lists.
    pub(super) fn reset_mode(&mut self) {
        if self.lists_on {
            self.lists_on = false;
            for i in 0..self.kin.len() {
                self.wrap_centre(i);
                let r = self.kin[i].r;
                self.fine.coords[i] = self.fine.locate(r);
                if self.big[i] {
                    self.coarse.coords[i] = self.coarse.locate(r);
                }
            }
        }
        if let Some(nb) = &mut self.nbr {
            nb.overflow = false;
        }
        self.mode_low = 0;
        self.mark_window();
    }
}

#[cfg(test)]
mod tests {
    use super::super::EngineState;
    use super::*;
    use crate::{RunConfig, run::build_engine};

    /// An engine of `text` in list mode, kept there (no mode choice).
    fn forced(text: &str) -> Engine {
        let (_, v) = RunConfig::parse(text).unwrap();
        let mut e = build_engine(&v).unwrap();
        assert!(e.nbr.is_some());
        e.set_lists(true);
        e.mode_countdown = u64::MAX;
        e
    }

    /// The bed of the 10⁵-cycle sample (two grids, side walls, gravity, the shaken plate).
    const DENSE_BED: &str = "seed = 1\n[sample]\nd_large_mm = 2.38\nd_small_mm = 1.19\nlayers_large = 1.2\n\
                             layers_small = 0.8\n[container]\nlateral = \"walls\"\n[[stage]]\nname = \"shake\"\n\
                             frequency_hz = 80.0\namplitude_dl = 0.07\ncycles = 100\n";

    fn shake_80hz(e: &mut Engine) {
        let omega = 2.0 * std::f64::consts::PI * 80.0;
        let a = 0.07 * 2.38e-3;
        e.set_drive(crate::Drive { amplitude_m: a, frequency_hz: 80.0, origin_s: 0.0 }).unwrap();
        assert!(a * omega * omega / 9.81 > 4.0);
    }

    #[test]
    fn list_mode_misses_no_collision_in_the_shaken_dense_bed() {
        // Paranoid: every event checks its particles for overlaps, every 1000 all of them.
        let mut e = forced(&DENSE_BED.replace("[container]", "[engine]\nparanoid = true\n[container]"));
        shake_80hz(&mut e);
        e.run_until(0.15).unwrap();
        assert!(e.lists_on);
        let c = e.counts();
        assert!(c.pair > 50_000 && c.cell > 1_000 && c.plate > 1_000, "{c:?}");
    }

    #[test]
    fn a_restored_engine_continues_a_run_in_list_mode_bit_for_bit() {
        let (_, v) = RunConfig::parse(DENSE_BED).unwrap();
        let mut a = build_engine(&v).unwrap();
        shake_80hz(&mut a);
        // 24 cycles: the plate at a zero crossing, as at every checkpoint.
        a.run_until(0.3).unwrap();
        assert!(a.lists_on);
        a.rebuild();
        let mut b = Engine::from_state(a.setup().clone(), &crate::init::place(&v).unwrap(), &a.state()).unwrap();
        for t in [0.4, 0.5, 0.6] {
            a.run_until(t).unwrap();
            b.run_until(t).unwrap();
        }
        assert!(a.lists_on && b.lists_on);
        assert_eq!(a.counts(), b.counts());
        let bits = |e: &mut Engine| {
            let s = e.state();
            s.positions_m
                .iter()
                .chain(&s.velocities_m_s)
                .flat_map(|p| p.to_array().map(f64::to_bits))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&mut a), bits(&mut b));
    }

    #[test]
    fn reordering_the_storage_in_list_mode_leaves_the_trajectory_bit_for_bit() {
        let mut a = forced(DENSE_BED);
        shake_80hz(&mut a);
        let mut b = a.clone();
        let mut t = 0.0;
        for _ in 0..100 {
            t += 1e-3;
            a.run_until(t).unwrap();
            b.run_until(t).unwrap();
            b.reorder();
        }
        assert!(b.label.iter().enumerate().any(|(s, &l)| s != l as usize));
        assert!(a.lists_on && a.counts().pair > 20_000);
        assert_eq!(a.counts(), b.counts());
        let (sa, sb) = (a.state(), b.state());
        let bits =
            |s: &EngineState| s.positions_m.iter().flat_map(|p| p.to_array().map(f64::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&sa), bits(&sb));
    }

    #[test]
    fn unsynchronised_views_show_the_synchronised_state_and_leave_the_trajectory_bit_for_bit() {
        // a camera's 1077 frames per second over 0.1 s of the shaken dense bed: each view
        // without synchronising equals the synchronised view at its time, bit for bit, and the
        // engine that took them continues exactly as one that ran through
        let mut a = forced(DENSE_BED);
        shake_80hz(&mut a);
        let mut b = a.clone();
        let bits = |v: &[DVec3]| v.iter().flat_map(|p| p.to_array().map(f64::to_bits)).collect::<Vec<_>>();
        for k in 1..=107 {
            let t = k as f64 / 1077.0;
            a.process_until(t).unwrap();
            let view = a.view_unsynchronised();
            let (lazy_r, lazy_v) = (bits(view.positions_m), bits(view.velocities_m_s));
            let mut synced = a.clone();
            let view = synced.view();
            assert_eq!(lazy_r, bits(view.positions_m), "positions at frame {k}");
            assert_eq!(lazy_v, bits(view.velocities_m_s), "velocities at frame {k}");
        }
        a.run_until(0.1).unwrap();
        b.run_until(0.1).unwrap();
        assert!(a.lists_on && a.counts().pair > 10_000);
        assert_eq!(a.counts(), b.counts());
        let positions = |s: &EngineState| bits(&s.positions_m);
        assert_eq!(positions(&a.state()), positions(&b.state()));
        // synchronising at the frames instead changes the trajectory's rounding
        let mut c = forced(DENSE_BED);
        shake_80hz(&mut c);
        for k in 1..=107 {
            c.run_until(k as f64 / 1077.0).unwrap();
        }
        c.run_until(0.1).unwrap();
        assert_ne!(positions(&c.state()), positions(&b.state()));
    }

    #[test]
    fn the_dense_bed_turns_the_lists_on_and_the_dilute_gas_does_not() {
        let (_, v) = RunConfig::parse(DENSE_BED).unwrap();
        let mut e = build_engine(&v).unwrap();
        shake_80hz(&mut e);
        e.run_until(0.5).unwrap();
        assert!(e.lists_on);
        // Elastic spheres at packing 0.05: about ten crossings per collision.
        let text = "seed = 1\n[sample]\nd_small_mm = 2.38\nn_large = 500\nn_small = 0\n[container]\n\
                    lateral = \"periodic_box\"\nwidth_mm = 50.0\nheight_mm = 50.0\n[collisions]\ne_normal = 1.0\n\
                    mu = 0.0\nbeta_particle = -1.0\nvelocity_dependent = false\n[[stage]]\nname = \"run\"\n\
                    duration_s = 1.0\n";
        let (_, v) = RunConfig::parse(text).unwrap();
        let mut e = build_engine(&v).unwrap();
        e.run_until(0.05).unwrap();
        assert!(e.counts().cell > 5 * e.counts().collisions(), "{:?}", e.counts());
        assert!(!e.lists_on);
    }

    #[test]
    fn an_elastic_gas_in_list_mode_keeps_its_energy_and_collision_rate() {
        // 256 elastic smooth spheres at packing 0.30 in a periodic cube, images across every face.
        let d: f64 = 2.38;
        let side = (256.0 * std::f64::consts::PI * d.powi(3) / (6.0 * 0.30)).cbrt();
        let text = format!(
            "seed = 1\n[sample]\nd_small_mm = 2.38\nn_large = 256\nn_small = 0\n[container]\n\
             lateral = \"periodic_box\"\nwidth_mm = {side}\nheight_mm = {side}\n[collisions]\ne_normal = 1.0\n\
             mu = 0.0\nbeta_particle = -1.0\nvelocity_dependent = false\n[engine]\nparanoid = true\n\
             [[stage]]\nname = \"run\"\nduration_s = 1.0\n"
        );
        let (_, v) = RunConfig::parse(&text).unwrap();
        let mut cells = build_engine(&v).unwrap();
        cells.mode_countdown = u64::MAX;
        let mut lists = forced(&text);
        let (e0, _) = lists.kinetic_energy();
        let p0 = lists.momentum();
        let t = 0.15;
        lists.run_until(t).unwrap();
        cells.run_until(t).unwrap();
        assert!(lists.lists_on && !cells.lists_on);
        let (e1, _) = lists.kinetic_energy();
        assert!(((e1 - e0) / e0).abs() < 1e-10, "{e0} {e1}");
        assert!((lists.momentum() - p0).length() < 1e-12 * (1.0 + p0.length()));
        // The same gas, another trajectory (round-off): the same rate within 3 %.
        let (a, b) = (lists.counts().pair as f64, cells.counts().pair as f64);
        assert!(b > 50_000.0 && (a / b - 1.0).abs() < 0.03, "{a} {b}");
        assert!(lists.counts().pair != cells.counts().pair || lists.state() != cells.state());
        assert!(lists.counts().cell > 0);
    }

    fn lists(half: f64, period: [f64; 3]) -> Neighbours {
        let g = Grid::new([8, 8, 8], [1.0; 3], [0.0; 3], [period[0] > 0.0; 3], period, 2);
        Neighbours::new(2, half, &g, &g, false, 1.0, 1.0, 1.0, period).unwrap()
    }

    #[test]
    fn boxes_touch_when_their_gap_is_below_sigma() {
        // s = 0.1: boxes of centres 1.21 apart along x have a gap of 1.01 (out), 1.19 in.
        let nb = lists(0.1, [0.0; 3]);
        assert!(!nb.boxes_touch(DVec3::ZERO, DVec3::new(1.21, 0.0, 0.0), 1.0));
        assert!(nb.boxes_touch(DVec3::ZERO, DVec3::new(1.19, 0.0, 0.0), 1.0));
        // Diagonal: gaps 0.6 and 0.6 in x and y, √0.72 ≈ 0.849 < 1 although the centres are
        // √2 · 0.8 ≈ 1.13 apart.
        assert!(nb.boxes_touch(DVec3::ZERO, DVec3::new(0.8, 0.8, 0.0), 1.0));
        // Gaps 0.8, 0.8: √1.28 > 1.
        assert!(!nb.boxes_touch(DVec3::ZERO, DVec3::new(1.0, 1.0, 0.0), 1.0));
        // Across a periodic edge of length 8: x = 0.1 and 7.3 are 0.8 apart (gap 0.6), 7.0 are
        // 1.1 apart (gap 0.9), 6.8 are 1.3 apart (gap 1.1: out).
        let nb = lists(0.1, [8.0; 3]);
        let a = DVec3::new(0.1, 1.0, 1.0);
        assert!(nb.boxes_touch(a, DVec3::new(7.3, 1.0, 1.0), 1.0));
        assert!(nb.boxes_touch(a, DVec3::new(7.0, 1.0, 1.0), 1.0));
        assert!(!nb.boxes_touch(a, DVec3::new(6.8, 1.0, 1.0), 1.0));
        assert!(!nb.boxes_touch(a, DVec3::new(4.0, 1.0, 1.0), 1.0));
    }

    #[test]
    fn box_exit_is_the_first_face_reached() {
        let nb = lists(0.5, [0.0; 3]);
        let c = DVec3::new(1.0, 1.0, 1.0);
        // From the centre at v = (2, −1, 0), g = 0: x reaches 1.5 at 0.25, y 0.5 at 0.5.
        let k = Kin { r: c, v: DVec3::new(2.0, -1.0, 0.0), t: 0.0, radius: 0.1 };
        assert_eq!(nb.exit(c, &k, 0.0), 0.25);
        // Rising at 1 under g = 10 from z = 1: the top at 1.5 needs v² ≥ 2 g · 0.5 = 10, which
        // 1 is not; it falls to 0.5: 1 + τ − 5 τ² = 0.5, τ = (1 + √11)/10.
        let k = Kin { r: c, v: DVec3::new(0.0, 0.0, 1.0), t: 0.0, radius: 0.1 };
        let tau = nb.exit(c, &k, 10.0);
        assert!((tau - (1.0 + 11f64.sqrt()) / 10.0).abs() < 1e-15);
        // Rising at 4: 1 + 4τ − 5τ² = 1.5, the first root τ = (4 − √6)/10.
        let k = Kin { r: c, v: DVec3::new(0.0, 0.0, 4.0), t: 0.0, radius: 0.1 };
        assert!((nb.exit(c, &k, 10.0) - (4.0 - 6f64.sqrt()) / 10.0).abs() < 1e-15);
        // At rest with g = 0: never.
        let k = Kin { r: c, v: DVec3::ZERO, t: 0.0, radius: 0.1 };
        assert_eq!(nb.exit(c, &k, 0.0), f64::INFINITY);
    }

    #[test]
    fn unlink_removes_a_particle_from_its_partners_lists() {
        let mut nb = lists(0.1, [0.0; 3]);
        nb.centre = vec![DVec3::ZERO; 3];
        nb.len = vec![0; 3];
        nb.list = vec![[0; CAP]; 3];
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            nb.push(i, j as u32);
            nb.push(j, i as u32);
        }
        nb.unlink(0);
        assert_eq!(nb.of(0), &[] as &[u32]);
        assert_eq!(nb.of(1), &[2]);
        assert_eq!(nb.of(2), &[1]);
    }
}
