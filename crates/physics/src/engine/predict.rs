//! Prediction: the earliest event of a particle (cell crossing, side wall, pair, plate, lid),
//! entered in the queue as its one pending event.

use glam::DVec3;

use super::Engine;
use super::candidates::Candidates;
use super::cells::{Grid, NONE};
use super::face::{Crossing, Face, Level};
use super::lanes::{self, Batch, LANES, Tester};
use super::scan::Visitor;
use super::storage::Kin;
use crate::boundary::Lateral;
use crate::dynamics::{self, Gap, SinusoidGap};
use crate::event::EventKind;

/// The one pending event of a particle.
#[derive(Debug, Clone, Copy)]
pub(super) struct Pending {
    pub(super) time: f64,
    pub(super) partner: u32,
    pub(super) partner_count: u32,
    pub(super) kind: EventKind,
    /// The side wall hit, or the cell face left.
    pub(super) face: Face,
    /// What a crossing leaves (fine cell, coarse cell or box).
    pub(super) level: Level,
}

pub(super) const NO_EVENT: Pending = Pending {
    time: f64::INFINITY,
    partner: NONE,
    partner_count: 0,
    kind: EventKind::None,
    face: Face::NONE,
    level: Level::Fine,
};

/// Gap below which a sphere counts as touching the plate or lid, relative to its radius.
pub(super) const TOUCH_TOLERANCE: f64 = 1e-12;

/// Which partners a prediction scans.
#[derive(Debug, Clone, Copy)]
pub(super) enum Rescan {
    /// All neighbours (after a collision, or when the kept candidates do not serve).
    Full,
    /// Right after this crossing: the cells that entered the region, if a kept
    /// candidate is still valid.
    Entered(Crossing),
    /// After a stale pop: none, if a kept candidate is still valid.
    Stale,
}

/// The earliest pair collisions of a particle at time `now`; `PERIODIC` says whether image
/// shifts apply (with none, the shift is skipped), `GRAVITY` whether g ≠ 0 (with g = 0, the
/// periodic box, the terms in g are skipped: they are exact zeros there, so the results are the
/// same bits).
///
/// The partners shown are gathered (`batch`, up to [`lanes::CAPACITY`] at a time) and their
/// roots computed together (`engine/lanes.rs`, in SIMD lanes where the CPU has them); then the
/// candidates are offered in the order the partners were shown, so the kept candidates are the
/// same bits as one root at a time gives.
pub(super) struct PairSearch<'b, const PERIODIC: bool, const GRAVITY: bool> {
    me: Tester,
    best: Candidates,
    /// Partners may be kept already (an incremental scan).
    again: bool,
    /// Gathered partners, `n` of them.
    batch: &'b mut Batch,
    n: usize,
    /// Whether the AVX2 lanes serve ([`lanes::simd`]).
    simd: bool,
}

impl<const PERIODIC: bool, const GRAVITY: bool> Visitor for PairSearch<'_, PERIODIC, GRAVITY> {
    #[inline(always)]
    fn see(&mut self, e: &Engine, j: usize, shift: DVec3) {
        // The partner's state is read by the lanes at the flush: ask for its cache line now,
        // while the scan walks on.
        e.kin.prefetch(j);
        let n = self.n % lanes::CAPACITY;
        self.batch.j[n] = j as u32;
        if PERIODIC {
            let c = &mut self.batch.chunks[n / LANES];
            for axis in 0..3 {
                c.shift[axis][n % LANES] = shift[axis];
            }
        }
        self.n = n + 1;
        if self.n == lanes::CAPACITY {
            self.flush(e);
        }
    }
}

impl<const PERIODIC: bool, const GRAVITY: bool> PairSearch<'_, PERIODIC, GRAVITY> {
    /// The roots of the gathered pairs, offered in order: the roots carry no branch on the data,
    /// and only a collision that can matter is offered: a candidate at or after the horizon is
    /// not needed (`engine/candidates.rs`: the kept ones serve only before it, and a full scan
    /// finds it again). Offering those at the horizon too (`<=`, and then `< ∞`) costs 4–8 %
    /// (measured). The lanes say which pairs come before the horizon as it was at the start of
    /// the flush; offers only lower it, so each of those is checked against it again.
    #[inline(always)]
    fn flush(&mut self, e: &Engine) {
        let n = self.n;
        let used = n.div_ceil(LANES);
        let (js, chunks) = (&self.batch.j[..used * LANES], &mut self.batch.chunks[..used]);
        // The hits of all chunks in one word (bit 4 c + l: lane l of chunk c, the order the
        // partners were shown), of the n partners gathered, walked in one loop.
        let mut hits =
            lanes::pair_times::<PERIODIC, GRAVITY>(self.simd, &e.kin, &self.me, js, chunks, self.best.horizon);
        hits &= ((1u64 << n) - 1) as u32;
        while hits != 0 {
            let b = hits.trailing_zeros() as usize;
            hits &= hits - 1;
            let t = chunks[b / LANES].time[b % LANES];
            if t < self.best.horizon {
                let j = js[b];
                let p = Pending {
                    time: t,
                    partner: j,
                    partner_count: e.count[j as usize],
                    kind: EventKind::Pair,
                    ..NO_EVENT
                };
                if self.again { self.best.offer_again(p) } else { self.best.offer(p) }
            }
        }
        self.n = 0;
    }
}

impl Engine {
    /// The earliest pair candidates of particle `i` with state `k` at the current time, added to
    /// `best`: every possible partner shown to a [`PairSearch`] (its neighbour list in list mode,
    /// else the cells, only those that entered its region after the crossing `entered`).
    #[inline(always)]
    fn pair_search<const PERIODIC: bool, const GRAVITY: bool>(
        &self,
        i: usize,
        k: &Kin,
        best: Candidates,
        again: bool,
        entered: Option<Crossing>,
        batch: &mut Batch,
    ) -> Candidates {
        let (now, g) = (self.time, self.gravity);
        let me = Tester { r: k.r, v: k.v, radius: k.radius, now, g };
        let mut search = PairSearch::<PERIODIC, GRAVITY> { me, best, again, batch, n: 0, simd: lanes::simd() };
        match self.lists() {
            Some(nb) => self.visit_list(i, nb, &mut search),
            None => self.visit(i, entered, &mut search),
        }
        search.flush(self);
        search.best
    }

    /// Earliest exit of a centre with state `k` from the cell at coordinates `c` of `grid`:
    /// (time from now, face), +∞ if none.
    #[inline]
    pub(super) fn exit(grid: &Grid, c: [u32; 3], k: &Kin, g: f64) -> (f64, Face) {
        let mut best = (f64::INFINITY, Face::NONE);
        for (axis, &ca) in c.iter().enumerate().take(2) {
            let (lo, hi) = grid.bounds(ca, axis);
            if let Some((tau, up)) = dynamics::linear_exit(k.r[axis], k.v[axis], lo, hi) {
                let bound = if up { hi } else { lo };
                if bound.is_finite() && tau < best.0 {
                    best = (tau, Face::new(axis, up));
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
                best = (tau, Face::new(2, true));
            }
        } else if lo.is_finite()
            && let Some(tau) = dynamics::parabola_exit_down(k.r.z, k.v.z, g, lo)
            && tau < best.0
        {
            best = (tau, Face::new(2, false));
        }
        best
    }

    /// Predict the earliest event of particle `i` (whose state is at the current time) and
    /// enter it in the queue.
    pub(super) fn predict(&mut self, i: usize) {
        self.predict_from(i, Rescan::Full);
    }

    /// As [`Engine::predict`], scanning for partners as `rescan` says: the kept candidates serve
    /// while one is valid (see [`candidates`]); else all neighbours are scanned.
    pub(super) fn predict_from(&mut self, i: usize, rescan: Rescan) {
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
        let (mut x_tau, mut x_face, mut x_level) = match self.lists() {
            Some(nb) => (nb.exit(nb.centre[i], &k, g), Face::NONE, Level::Box),
            None => {
                let (tau, face) = Self::exit(&self.fine, self.fine.coords[i], &k, g);
                (tau, face, Level::Fine)
            }
        };
        if self.big[i] && !listed {
            let (tau, face) = Self::exit(&self.coarse, self.coarse.coords[i], &k, g);
            if tau < x_tau {
                x_tau = tau;
                x_level = Level::Coarse;
                x_face = face;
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
            (Some(_), Rescan::Entered(crossing)) => (None, Some(crossing)),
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
                                face: Face::new(axis, up),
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
                let mut lanes = std::mem::take(&mut self.pair_lanes);
                let b = &mut lanes[0];
                let cands = match (self.any_periodic, g != 0.0) {
                    (true, true) => self.pair_search::<true, true>(i, &k, kept, again, entered, b),
                    (true, false) => self.pair_search::<true, false>(i, &k, kept, again, entered, b),
                    (false, true) => self.pair_search::<false, true>(i, &k, kept, again, entered, b),
                    (false, false) => self.pair_search::<false, false>(i, &k, kept, again, entered, b),
                };
                self.pair_lanes = lanes;
                self.coll[i] = cands;
                cands.list[0]
            }
        };
        if now + x_tau <= best.time {
            best = Pending { time: now + x_tau, kind: EventKind::Cell, face: x_face, level: x_level, ..NO_EVENT };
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
            // The gap now from the sine and cosine of the phase now, which the other predictions
            // at this time (and the lid's) reuse: the same bits as `gap.eval(0.0)`.
            let cache = &mut self.plate_phase;
            if let Some(tau) = dynamics::first_contact_from(
                &gap,
                || gap.eval_with(0.0, cache.sin_cos(gap.phase_at(0.0))),
                horizon,
                tol,
            ) && now + tau < best.time
            {
                best = Pending { time: now + tau, kind: EventKind::Plate, ..NO_EVENT };
            }
            gap.above = true;
            gap.offset = self.setup.height_m;
            let horizon = horizon.min(best.time - now);
            if gap.lower_bound(horizon) <= tol
                && let Some(tau) = dynamics::first_contact_from(
                    &gap,
                    || gap.eval_with(0.0, cache.sin_cos(gap.phase_at(0.0))),
                    horizon,
                    tol,
                )
                && now + tau < best.time
            {
                best = Pending { time: now + tau, kind: EventKind::Lid, ..NO_EVENT };
            }
        }

        self.pending[i] = best;
        self.queue.update(i, best.time);
    }
}
