//! The future-event set: a complete binary tournament tree over one leaf per particle plus one
//! leaf for system events (sampling, stage changes).
//!
//! Each particle holds exactly one pending event (its earliest), so the set never grows: updates
//! and the minimum are O(log N) on a fixed array, with no allocation after construction.

/// A tournament (winner) tree of f64 times keyed by leaf index.
#[derive(Debug, Clone)]
pub struct EventQueue {
    /// Number of leaves rounded up to a power of two.
    width: usize,
    /// Time of each leaf (padding leaves hold +∞).
    times: Vec<f64>,
    /// Internal nodes 1..width hold the winning leaf of their subtree; node 1 is the root.
    winners: Vec<u32>,
}

impl EventQueue {
    /// A queue of `leaves` leaves, all at +∞.
    pub fn new(leaves: usize) -> Self {
        let width = leaves.max(2).next_power_of_two();
        let mut q = EventQueue { width, times: vec![f64::INFINITY; width], winners: vec![0; width] };
        for node in (1..width).rev() {
            q.winners[node] = q.play(node);
        }
        q
    }

    #[inline]
    fn child_winner(&self, child: usize) -> u32 {
        if child >= self.width { (child - self.width) as u32 } else { self.winners[child] }
    }

    #[inline]
    fn play(&self, node: usize) -> u32 {
        let a = self.child_winner(2 * node);
        let b = self.child_winner(2 * node + 1);
        // Ties go to the lower index, which keeps the order deterministic.
        if self.times[b as usize] < self.times[a as usize] { b } else { a }
    }

    /// Set the time of `leaf` and replay its path to the root.
    #[inline]
    pub fn update(&mut self, leaf: usize, time: f64) {
        self.times[leaf] = time;
        let mut node = (leaf + self.width) / 2;
        while node >= 1 {
            let old = self.winners[node];
            let w = self.play(node);
            self.winners[node] = w;
            // An unchanged winner that is not the updated leaf means nothing above changes.
            if w == old && old as usize != leaf {
                break;
            }
            node /= 2;
        }
    }

    /// The leaf with the earliest time and that time.
    #[inline]
    pub fn min(&self) -> (usize, f64) {
        let leaf = self.winners[1] as usize;
        (leaf, self.times[leaf])
    }

    /// Time of a leaf.
    #[inline]
    pub fn time(&self, leaf: usize) -> f64 {
        self.times[leaf]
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
    }

    #[test]
    fn matches_a_sorted_reference_on_random_updates() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let n = 1000;
        let mut q = EventQueue::new(n);
        let mut reference = vec![f64::INFINITY; n];
        for _ in 0..20_000 {
            let leaf = rng.random_range(0..n);
            let t: f64 = rng.random();
            q.update(leaf, t);
            reference[leaf] = t;
            let (best, t_best) = q.min();
            let t_ref = reference.iter().cloned().fold(f64::INFINITY, f64::min);
            assert_eq!(t_best, t_ref);
            assert_eq!(reference[best], t_ref);
        }
    }
}
