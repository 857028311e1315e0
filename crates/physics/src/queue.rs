//! The future-event set: one entry (a time) per leaf, a leaf per particle plus one for system
//! events (sampling, stage changes), kept in time bins (a calendar queue in the manner of Paul's
//! bounded priority queue, J. Comput. Phys. 221, 615 (2007)).
//!
//! Each particle holds exactly one pending event (its earliest), so the set never grows. Bins of
//! equal width cover a window of time from `origin`; each bin is an unsorted doubly linked list of
//! leaves, and times past the window wait in an overflow list, times at +∞ in a list of their
//! own. An update unlinks and relinks one leaf, O(1). The minimum is the earliest (time, leaf) of
//! the first non-empty bin, found by a short scan and cached until an update can change it. When
//! the window is used up, or a bin has grown long, the window and the bin width are rebuilt from
//! all finite times (O(N), amortised over many events).
//!
//! Which leaf is the minimum never depends on the bins: it is the least (time, rank) pair of
//! all entries, ties going to the lower rank, so a queue refilled after a checkpoint pops in the
//! same order as the one it replaces. A leaf's rank is its index until [`EventQueue::permute`]
//! moves the leaves (the engine's particles keep their labels as ranks when their storage
//! moves). Nothing allocates after construction.

/// No leaf (end of a list).
const NIL: u32 = u32::MAX;

/// A calendar queue of f64 times keyed by leaf index. See the module documentation.
#[derive(Debug, Clone)]
pub struct EventQueue {
    /// Time of each leaf.
    time: Vec<f64>,
    /// Rank of each leaf, which breaks ties.
    rank: Vec<u32>,
    /// List of each leaf: a bin `0..bins`, [`EventQueue::overflow`] or [`EventQueue::infinite`].
    list: Vec<u32>,
    next: Vec<u32>,
    prev: Vec<u32>,
    /// First leaf of each list: the bins, then overflow, then +∞.
    head: Vec<u32>,
    /// Entries in each list.
    len: Vec<u32>,
    bins: usize,
    /// Start of bin 0, in the units of the times.
    origin: f64,
    /// 1 / bin width.
    inv_width: f64,
    /// No bin before this one holds an entry.
    cur: usize,
    /// The minimum (leaf, time), when known.
    cached: Option<(u32, f64)>,
    /// Entries scanned in long bins since the last rebuild.
    scanned: usize,
    /// Scratch for rebuilds (capacity: one per leaf).
    scratch: Vec<f64>,
}

/// A bin with more entries than this makes a search rebuild the window, once long-bin scans
/// since the last rebuild have cost as much as a rebuild (N), so that rebuilds are amortised.
const LONG_BIN: u32 = 32;

impl EventQueue {
    /// A queue of `leaves` leaves, all at +∞.
    pub fn new(leaves: usize) -> Self {
        let leaves = leaves.max(1);
        let bins = leaves.next_power_of_two();
        let inf = bins + 1;
        let mut q = EventQueue {
            time: vec![f64::INFINITY; leaves],
            rank: (0..leaves as u32).collect(),
            list: vec![inf as u32; leaves],
            next: vec![NIL; leaves],
            prev: vec![NIL; leaves],
            head: vec![NIL; bins + 2],
            len: vec![0; bins + 2],
            bins,
            origin: 0.0,
            inv_width: 1.0,
            cur: 0,
            cached: None,
            scanned: 0,
            scratch: Vec::with_capacity(leaves),
        };
        for l in (0..leaves).rev() {
            q.link(l, inf);
        }
        q
    }

    fn overflow(&self) -> usize {
        self.bins
    }

    fn infinite(&self) -> usize {
        self.bins + 1
    }

    #[inline]
    fn link(&mut self, leaf: usize, list: usize) {
        let h = self.head[list];
        self.next[leaf] = h;
        self.prev[leaf] = NIL;
        if h != NIL {
            self.prev[h as usize] = leaf as u32;
        }
        self.head[list] = leaf as u32;
        self.list[leaf] = list as u32;
        self.len[list] += 1;
    }

    #[inline]
    fn unlink(&mut self, leaf: usize) {
        let (p, n) = (self.prev[leaf], self.next[leaf]);
        let list = self.list[leaf] as usize;
        if p != NIL {
            self.next[p as usize] = n;
        } else {
            self.head[list] = n;
        }
        if n != NIL {
            self.prev[n as usize] = p;
        }
        self.len[list] -= 1;
    }

    /// The list a time goes to: its bin (never one before `cur`), overflow, or +∞.
    #[inline]
    fn list_of(&self, time: f64) -> usize {
        if time == f64::INFINITY {
            return self.infinite();
        }
        // NaN and times before the window give 0 (then `cur`), so they surface at once.
        let b = ((time - self.origin) * self.inv_width) as usize;
        if b >= self.bins { self.overflow() } else { b.max(self.cur) }
    }

    /// Whether (t, leaf) comes before (u, other): earlier time, or the same time and a lower
    /// rank; a NaN time comes first.
    #[inline]
    fn before(&self, t: f64, leaf: u32, u: f64, other: u32) -> bool {
        t < u || (t == u && self.rank[leaf as usize] < self.rank[other as usize]) || (t.is_nan() && !u.is_nan())
    }

    /// Move leaf `old_of_new[new]` to index `new`, for the first `old_of_new.len()` leaves
    /// (`new_of_old` the inverse; the others stay), with its time, list place and rank: the
    /// same entries in the same order, under new indices. `done` is scratch of one entry per
    /// moved leaf.
    pub fn permute(&mut self, old_of_new: &[u32], new_of_old: &[u32], done: &mut [bool]) {
        let n = old_of_new.len();
        crate::permutation::permute(&mut self.time[..n], old_of_new, done);
        crate::permutation::permute(&mut self.rank[..n], old_of_new, done);
        crate::permutation::permute(&mut self.list[..n], old_of_new, done);
        crate::permutation::permute(&mut self.next[..n], old_of_new, done);
        crate::permutation::permute(&mut self.prev[..n], old_of_new, done);
        let map = |j: &mut u32| {
            if *j != NIL && (*j as usize) < n {
                *j = new_of_old[*j as usize];
            }
        };
        self.next.iter_mut().for_each(map);
        self.prev.iter_mut().for_each(map);
        self.head.iter_mut().for_each(map);
        if let Some((m, _)) = &mut self.cached {
            map(m);
        }
    }

    /// Set the time of `leaf`.
    #[inline]
    pub fn update(&mut self, leaf: usize, time: f64) {
        self.unlink(leaf);
        self.time[leaf] = time;
        let list = self.list_of(time);
        self.link(leaf, list);
        if let Some((m, t)) = self.cached {
            if m as usize == leaf {
                self.cached = None;
            } else if self.before(time, leaf as u32, t, m) {
                self.cached = Some((leaf as u32, time));
            }
        }
    }

    /// The leaf with the earliest time and that time (ties: the lowest rank).
    #[inline]
    pub fn min(&mut self) -> (usize, f64) {
        if let Some((m, t)) = self.cached {
            return (m as usize, t);
        }
        let (m, t) = self.search();
        self.cached = Some((m, t));
        (m as usize, t)
    }

    fn search(&mut self) -> (u32, f64) {
        loop {
            while self.cur < self.bins && self.head[self.cur] == NIL {
                self.cur += 1;
            }
            if self.cur == self.bins {
                if self.len[self.overflow()] > 0 {
                    self.rebuild();
                    continue;
                }
                return self.scan(self.infinite());
            }
            let len = self.len[self.cur];
            if len > LONG_BIN {
                if self.scanned >= self.time.len() {
                    self.rebuild();
                    continue;
                }
                self.scanned += len as usize;
            }
            return self.scan(self.cur);
        }
    }

    /// The least (time, leaf) of a list (the list is not empty: every leaf is in one).
    fn scan(&self, list: usize) -> (u32, f64) {
        let mut j = self.head[list];
        let (mut m, mut t) = (j, self.time[j as usize]);
        while j != NIL {
            let tj = self.time[j as usize];
            if self.before(tj, j, t, m) {
                (m, t) = (j, tj);
            }
            j = self.next[j as usize];
        }
        (m, t)
    }

    /// Choose the window from all finite times and relink every finite leaf. The origin is the
    /// earliest time; the width puts about two entries per bin at the front: if q is the gap from
    /// the origin to the k-th earliest time, the width is 2q/k (k an eighth of the entries).
    fn rebuild(&mut self) {
        self.scanned = 0;
        self.scratch.clear();
        let mut origin = f64::INFINITY;
        for &t in &self.time {
            if t < f64::INFINITY {
                self.scratch.push(t);
                origin = origin.min(t);
            }
        }
        if !self.scratch.is_empty() && origin.is_finite() {
            let k = (self.scratch.len() / 8).max(1).min(self.scratch.len() - 1);
            let (_, q, _) = self.scratch.select_nth_unstable_by(k, f64::total_cmp);
            let gap = *q - origin;
            let width = 2.0 * gap / k as f64;
            self.origin = origin;
            if width > 0.0 && width.is_finite() {
                self.inv_width = 1.0 / width;
            }
        }
        self.cur = 0;
        for leaf in 0..self.time.len() {
            if self.list[leaf] as usize != self.infinite() {
                self.unlink(leaf);
                let list = self.list_of(self.time[leaf]);
                self.link(leaf, list);
            }
        }
    }

    /// Time of a leaf.
    #[inline]
    pub fn time(&self, leaf: usize) -> f64 {
        self.time[leaf]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_follows_updates() {
        let mut q = EventQueue::new(5);
        assert_eq!(q.min().1, f64::INFINITY);
        q.update(3, 2.0);
        q.update(1, 5.0);
        q.update(4, 1.0);
        assert_eq!(q.min(), (4, 1.0));
        q.update(4, 9.0);
        assert_eq!(q.min(), (3, 2.0));
        q.update(1, 0.5);
        assert_eq!(q.min(), (1, 0.5));
        q.update(1, f64::INFINITY);
        q.update(3, f64::INFINITY);
        assert_eq!(q.min(), (4, 9.0));
        assert_eq!(q.time(4), 9.0);
    }

    #[test]
    fn permuted_leaves_keep_their_times_and_break_ties_by_rank() {
        let mut q = EventQueue::new(4);
        q.update(0, 2.0);
        q.update(1, 1.0);
        q.update(2, 1.0);
        // Leaf 3 is not moved. Old 0, 1, 2 go to 2, 0, 1.
        let old_of_new = [1, 2, 0];
        let new_of_old = [2, 0, 1];
        q.permute(&old_of_new, &new_of_old, &mut [false; 3]);
        assert_eq!((q.time(0), q.time(1), q.time(2), q.time(3)), (1.0, 1.0, 2.0, f64::INFINITY));
        // Old 1 (now 0) and old 2 (now 1) tie: the lower rank, old 1's, goes first.
        assert_eq!(q.min(), (0, 1.0));
        q.update(0, 3.0);
        assert_eq!(q.min(), (1, 1.0));
        // A tie the other way round: old 2 (now 1) against old 0 (now 2) at 2.0.
        q.update(1, 2.0);
        assert_eq!(q.min(), (2, 2.0));
    }

    #[test]
    fn ties_go_to_the_lower_leaf_whatever_the_order_of_updates() {
        let mut q = EventQueue::new(4);
        q.update(2, 1.0);
        q.update(0, 3.0);
        q.update(3, 1.0);
        assert_eq!(q.min(), (2, 1.0));
        q.update(1, 1.0);
        assert_eq!(q.min(), (1, 1.0));
        q.update(1, 4.0);
        q.update(2, 4.0);
        assert_eq!(q.min(), (3, 1.0));
        q.update(3, 4.0);
        assert_eq!(q.min(), (0, 3.0));
        q.update(0, 4.0);
        assert_eq!(q.min(), (0, 4.0));
        // All at +∞: the lowest leaf.
        for l in 0..4 {
            q.update(l, f64::INFINITY);
        }
        assert_eq!(q.min(), (0, f64::INFINITY));
    }

    #[test]
    fn a_nan_time_or_one_before_the_window_surfaces_at_once() {
        let mut q = EventQueue::new(3);
        q.update(0, 10.0);
        q.update(1, 20.0);
        assert_eq!(q.min(), (0, 10.0));
        q.update(2, 5.0);
        assert_eq!(q.min(), (2, 5.0));
        q.update(2, f64::NAN);
        let (leaf, t) = q.min();
        assert_eq!(leaf, 2);
        assert!(t.is_nan());
    }

    #[test]
    fn window_rebuilds_keep_the_order_far_past_the_first_window() {
        // An engine-like pattern: pop the minimum, give it a later time; times run far past
        // any first guess of the window.
        let n = 100;
        let mut q = EventQueue::new(n);
        for l in 0..n {
            q.update(l, 1.0 + l as f64 * 0.01);
        }
        let mut last = 0.0;
        for step in 0..10_000 {
            let (leaf, t) = q.min();
            assert!(t >= last);
            last = t;
            // Later by a leaf-dependent amount, so the order keeps changing.
            q.update(leaf, t + 0.37 + (leaf * 7 % 13) as f64 * 0.11 + (step % 3) as f64);
        }
        assert!(last > 100.0);
    }

    #[test]
    fn matches_a_sorted_reference_on_random_updates() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let n = 1000;
        let mut q = EventQueue::new(n);
        let mut reference = vec![f64::INFINITY; n];
        for step in 0..40_000 {
            let leaf = rng.random_range(0..n);
            // Mostly later than the current minimum (as in the engine), sometimes anywhere,
            // sometimes a repeated time, sometimes +∞.
            let t: f64 = match step % 7 {
                0 => rng.random::<f64>() * 100.0,
                1 => (rng.random_range(0..50) as f64) * 0.5,
                2 if step % 35 == 2 => f64::INFINITY,
                _ => q.min().1.min(1e6) + rng.random::<f64>() * 3.0,
            };
            q.update(leaf, t);
            reference[leaf] = t;
            let (best, t_best) = q.min();
            let mut r = (0, f64::INFINITY);
            for (l, &tl) in reference.iter().enumerate() {
                if tl < r.1 {
                    r = (l, tl);
                }
            }
            assert_eq!((best, t_best), r, "step {step}");
        }
    }
}
