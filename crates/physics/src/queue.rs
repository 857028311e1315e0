//! The future-event set: a complete binary tournament tree over one leaf per particle plus one
//! leaf for system events (sampling, stage changes).
//!
//! Each particle holds exactly one pending event (its earliest), so the set never grows: updates
//! and the minimum are O(log N) on a fixed array, with no allocation after construction.

/// A tournament (winner) tree of f64 times keyed by leaf index.
///
/// Nodes are stored as (time, leaf) pairs in one array, the root at 1 and leaf `l` at
/// `width + l`, so replaying a path reads each sibling once and no indirection.
#[derive(Debug, Clone)]
pub struct EventQueue {
    /// Number of leaves rounded up to a power of two.
    width: usize,
    /// Node k: the earliest (time, leaf) of its subtree; padding leaves hold +∞.
    nodes: Vec<Node>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Node {
    time: f64,
    leaf: u32,
}

impl EventQueue {
    /// A queue of `leaves` leaves, all at +∞.
    pub fn new(leaves: usize) -> Self {
        let width = leaves.max(2).next_power_of_two();
        let mut nodes = vec![Node { time: f64::INFINITY, leaf: 0 }; 2 * width];
        for (l, node) in nodes[width..].iter_mut().enumerate() {
            node.leaf = l as u32;
        }
        for k in (1..width).rev() {
            nodes[k] = Self::winner(nodes[2 * k], nodes[2 * k + 1]);
        }
        EventQueue { width, nodes }
    }

    /// Winner of a left and a right child. Ties go to the left (lower leaf index), which keeps
    /// the order deterministic.
    #[inline]
    fn winner(left: Node, right: Node) -> Node {
        if right.time < left.time { right } else { left }
    }

    /// Set the time of `leaf` and replay its path to the root.
    #[inline]
    pub fn update(&mut self, leaf: usize, time: f64) {
        let nodes = &mut self.nodes[..];
        let mut pos = leaf + self.width;
        nodes[pos].time = time;
        // The winner of the subtree at `pos`, carried up.
        let mut w = nodes[pos];
        while pos > 1 {
            let sib = nodes[pos ^ 1];
            // As `winner(left, right)`: the right child wins only if strictly earlier.
            // (`w.time < sib.time` is false for a NaN too, as in the comparison it mirrors.)
            let sib_wins = if pos & 1 == 1 { w.time.partial_cmp(&sib.time) != Some(std::cmp::Ordering::Less) } else { sib.time < w.time };
            if sib_wins {
                w = sib;
            }
            pos /= 2;
            // A parent that already holds the winner means nothing above changes.
            if nodes[pos] == w {
                break;
            }
            nodes[pos] = w;
        }
    }

    /// The leaf with the earliest time and that time.
    #[inline]
    pub fn min(&self) -> (usize, f64) {
        let n = self.nodes[1];
        (n.leaf as usize, n.time)
    }

    /// Time of a leaf.
    #[inline]
    pub fn time(&self, leaf: usize) -> f64 {
        self.nodes[leaf + self.width].time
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
