//! The few earliest collision candidates of one particle, kept between its predictions so that a
//! stale pop or a cell crossing needs no full neighbour scan while one of them is still valid.
//!
//! Why skipping partners that changed is exact: a partner j that collided after i's last scan was
//! re-predicted then, against i's current path (i's path changes only when i collides, and then
//! i is scanned afresh). If i–j is j's earliest event, j holds it; if not, j has an earlier event
//! and will be re-predicted again before i–j could happen. So i needs the earliest collision only
//! among the partners unchanged since its scan, and for those the times found then still hold.

use super::{NO_EVENT, Pending};
use crate::event::EventKind;

/// How many candidates a particle keeps.
pub(super) const KEPT: usize = 3;

/// The [`KEPT`] earliest collisions (pair or side wall, absolute times) found by the scans since
/// the last full one, earliest first, empty slots at +∞; and the `horizon`: the earliest time of
/// any candidate seen but not kept. Every candidate seen with a time before the horizon is kept.
#[derive(Debug, Clone, Copy)]
pub(super) struct Candidates {
    /// Earliest first; unused slots are [`NO_EVENT`].
    pub list: [Pending; KEPT],
    /// Candidates at or after this time may have been dropped.
    pub horizon: f64,
}

impl Candidates {
    /// No candidates, none dropped (the start of a full scan).
    pub const EMPTY: Candidates = Candidates { list: [NO_EVENT; KEPT], horizon: f64::INFINITY };

    /// Offer a candidate that cannot be kept already (a full scan sees every partner once).
    #[inline(always)]
    pub fn offer(&mut self, c: Pending) {
        let last = self.list[KEPT - 1].time;
        if c.time >= last {
            if c.time < self.horizon {
                self.horizon = c.time;
            }
            return;
        }
        if last < self.horizon {
            self.horizon = last;
        }
        self.insert(c, KEPT - 1);
    }

    /// Offer a candidate that may be kept already with the same partner and partner count (a
    /// small sphere rescans the large ones on every crossing): then the earlier time stays.
    #[inline]
    pub fn offer_again(&mut self, c: Pending) {
        if c.time >= self.list[KEPT - 1].time {
            self.offer(c);
            return;
        }
        for k in 0..KEPT {
            let e = &self.list[k];
            if e.kind == c.kind && e.partner == c.partner && e.partner_count == c.partner_count && e.face == c.face {
                if e.time > c.time {
                    // The new one goes in at or before slot k, which it frees.
                    self.insert(c, k);
                }
                return;
            }
        }
        self.offer(c);
    }

    /// Put `c` in order into the slots up to `free`, shifting later ones into `free`.
    #[inline(always)]
    fn insert(&mut self, c: Pending, free: usize) {
        let mut s = free;
        while s > 0 && self.list[s - 1].time > c.time {
            self.list[s] = self.list[s - 1];
            s -= 1;
        }
        self.list[s] = c;
    }

    /// Drop the pair candidates whose partner collided since (`valid` says whether a pair
    /// candidate still holds) and return the earliest remaining one if it is the earliest of all
    /// unchanged partners seen, i.e. not after the horizon (an empty slot at +∞ with nothing
    /// dropped means no collision at all). `None`: a full scan is needed.
    #[inline]
    pub fn earliest_valid(&mut self, valid: impl Fn(&Pending) -> bool) -> Option<Pending> {
        let mut kept = 0;
        for s in 0..KEPT {
            let e = self.list[s];
            if e.kind == EventKind::None {
                break;
            }
            if e.kind != EventKind::Pair || valid(&e) {
                self.list[kept] = e;
                kept += 1;
            }
        }
        for e in &mut self.list[kept..] {
            *e = NO_EVENT;
        }
        let first = self.list[0];
        (first.time <= self.horizon).then_some(first)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::face::Face;

    fn pair(time: f64, partner: u32, count: u32) -> Pending {
        Pending { time, partner, partner_count: count, kind: EventKind::Pair, ..NO_EVENT }
    }

    fn times(c: &Candidates) -> Vec<f64> {
        c.list.iter().map(|e| e.time).collect()
    }

    #[test]
    fn keeps_the_earliest_in_order_and_the_earliest_dropped_time() {
        let mut c = Candidates::EMPTY;
        c.offer(pair(5.0, 1, 0));
        c.offer(pair(2.0, 2, 0));
        assert_eq!(times(&c), [2.0, 5.0, f64::INFINITY]);
        assert_eq!(c.horizon, f64::INFINITY);
        c.offer(pair(7.0, 3, 0));
        c.offer(pair(3.0, 4, 0));
        // 7 fell off the end; 9 is never kept.
        assert_eq!(times(&c), [2.0, 3.0, 5.0]);
        assert_eq!(c.horizon, 7.0);
        c.offer(pair(9.0, 5, 0));
        assert_eq!(c.horizon, 7.0);
        c.offer(pair(6.0, 6, 0));
        assert_eq!(c.horizon, 6.0);
        assert_eq!(c.list.map(|e| e.partner), [2, 4, 1]);
    }

    #[test]
    fn the_same_pair_seen_again_keeps_one_entry_at_the_earlier_time() {
        let mut c = Candidates::EMPTY;
        c.offer(pair(4.0, 1, 3));
        c.offer(pair(6.0, 2, 0));
        c.offer_again(pair(4.5, 1, 3));
        assert_eq!(times(&c), [4.0, 6.0, f64::INFINITY]);
        c.offer_again(pair(3.0, 2, 0));
        assert_eq!(times(&c), [3.0, 4.0, f64::INFINITY]);
        assert_eq!(c.list.map(|e| e.partner)[..2], [2, 1]);
        // Another collision count of partner 1 is another event.
        c.offer_again(pair(3.5, 1, 4));
        assert_eq!(times(&c), [3.0, 3.5, 4.0]);
        assert_eq!(c.horizon, f64::INFINITY);
        // A later time for a kept pair changes nothing, an earlier one replaces it; one past the
        // last slot counts as dropped.
        c.offer_again(pair(3.7, 1, 4));
        assert_eq!(times(&c), [3.0, 3.5, 4.0]);
        c.offer_again(pair(3.2, 1, 4));
        assert_eq!(times(&c), [3.0, 3.2, 4.0]);
        c.offer_again(pair(4.2, 1, 4));
        assert_eq!(c.horizon, 4.2);
    }

    #[test]
    fn stale_entries_go_and_the_next_one_serves_unless_past_the_horizon() {
        let mut c = Candidates::EMPTY;
        for (t, j) in [(1.0, 1), (2.0, 2), (3.0, 3), (4.0, 4)] {
            c.offer(pair(t, j, 0));
        }
        let wall = Pending { time: 2.5, kind: EventKind::Wall, face: Face::new(0, true), ..NO_EVENT };
        c.offer(wall);
        assert_eq!(times(&c), [1.0, 2.0, 2.5]);
        assert_eq!(c.horizon, 3.0);
        // Partner 1 changed: partner 2 at t = 2 is next.
        let e = c.earliest_valid(|e| e.partner != 1).unwrap();
        assert_eq!((e.time, e.partner), (2.0, 2));
        assert_eq!(times(&c), [2.0, 2.5, f64::INFINITY]);
        // Partner 2 changed too: the wall never goes stale.
        let e = c.earliest_valid(|e| e.partner > 2).unwrap();
        assert_eq!((e.time, e.kind), (2.5, EventKind::Wall));
        // With the wall gone only unknown candidates from t = 3 on remain: a full scan.
        c.list[0] = pair(2.5, 9, 0);
        assert!(c.earliest_valid(|e| e.partner != 9).is_none());
    }

    #[test]
    fn nothing_seen_means_no_collision_without_a_scan() {
        let mut c = Candidates::EMPTY;
        let e = c.earliest_valid(|_| true).unwrap();
        assert_eq!(e.kind, EventKind::None);
        assert_eq!(e.time, f64::INFINITY);
        // One pair, then its partner changes: still exact (nothing was dropped).
        c.offer(pair(1.0, 1, 0));
        assert_eq!(c.earliest_valid(|_| false).unwrap().time, f64::INFINITY);
    }
}
