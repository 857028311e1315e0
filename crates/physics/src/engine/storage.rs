//! How the particles' states are stored: one 64-byte line per state, in slots that follow the
//! cells, re-sorted now and then ([`Engine::reorder`]).

use glam::DVec3;

use super::Engine;
use super::cells::NONE;
use super::predict::Pending;
use crate::permutation::permute;

/// Kinematic state of a particle at its own time `t` (delayed states): 64 bytes, what the
/// neighbour scan reads.
#[derive(Debug, Clone, Copy)]
pub(super) struct Kin {
    pub(super) r: DVec3,
    pub(super) v: DVec3,
    pub(super) t: f64,
    pub(super) radius: f64,
}

/// A [`Kin`] in a 64-byte-aligned piece of storage, so that each state fills one cache line (a
/// large `Vec` starts 16 bytes past a page, where every state would straddle two). The state's
/// own type stays 8-aligned: copied to the stack, a 64-aligned type makes the compiler realign
/// the stack (measured: +3–6 % of CPU time at N = 1 152).
#[derive(Debug, Clone, Copy)]
#[repr(align(64))]
pub(super) struct KinSlot(pub(super) Kin);

/// The particles' states, indexed by slot.
#[derive(Debug, Clone)]
pub(super) struct Kins(pub(super) Vec<KinSlot>);

impl std::ops::Index<usize> for Kins {
    type Output = Kin;
    #[inline(always)]
    fn index(&self, i: usize) -> &Kin {
        &self.0[i].0
    }
}

impl std::ops::IndexMut<usize> for Kins {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut Kin {
        &mut self.0[i].0
    }
}

impl Kins {
    /// Ask the CPU to bring the state in slot `i` into its cache ([`prefetch`]).
    #[inline(always)]
    pub(super) fn prefetch(&self, i: usize) {
        prefetch(&self.0, i);
    }

    pub(super) fn len(&self) -> usize {
        self.0.len()
    }

    pub(super) fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// Ask the CPU to bring the cache line of `slice[i]` into its cache (no effect on any value; an
/// index past the end fetches nothing useful and faults nothing).
#[inline(always)]
pub(super) fn prefetch<T>(slice: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let p = slice.as_ptr().wrapping_add(i).cast::<i8>();
        // SAFETY: a prefetch reads nothing architecturally and never faults.
        #[allow(unsafe_code)]
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(p)
        };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (slice, i);
}

/// Events between two reorderings of the particle storage, per particle (see
/// [`Engine::reorder`]).
pub(super) const EVENTS_PER_REORDER: u64 = 8;

/// Fewest particles whose storage is reordered: below, the particle data (about 300 bytes a
/// particle) fit in the private cache of a core and the reordering costs more than it saves
/// (measured: +2–3 % of CPU time at N = 1 152 and 1 372, ±0 at 10 976, −4 to −17 % at 87 808).
pub(super) const REORDER_FROM: usize = 16_384;

impl Engine {
    /// Prefetch what an event of the particle in slot `s` reads first from arrays of its own
    /// (its state, cell, mass, spin and kept candidates), so that those misses overlap.
    #[inline(always)]
    pub(super) fn prefetch_particle(&self, s: usize) {
        self.kin.prefetch(s);
        prefetch(&self.fine.coords, s);
        prefetch(&self.omega, s);
        prefetch(&self.mass, s);
        prefetch(&self.coll, s);
    }

    /// Store the particles in the order of their fine cells (z, then y, then x, as the cell
    /// index runs; within a cell by slot), so that the particles of a run of cells along x lie
    /// next to each other in memory and a scan reads few cache lines. Every per-particle array
    /// moves, the partners in pending events and kept candidates are renamed, and the cell lists
    /// keep their order: the trajectory is the same bit for bit (see [`Engine`]). Runs every
    /// [`EVENTS_PER_REORDER`] events per particle, O(N log N), from [`REORDER_FROM`] particles.
    pub(super) fn reorder(&mut self) {
        self.events_since_order = 0;
        let n = self.kin.len();
        for (s, key) in self.order_keys.iter_mut().enumerate() {
            *key = (u64::from(self.fine.cell_of[s]) << 32) | s as u64;
        }
        self.order_keys.sort_unstable();
        for (new, &key) in self.order_keys.iter().enumerate() {
            let old = key as u32;
            self.old_of_new[new] = old;
            self.new_of_old[old as usize] = new as u32;
        }
        let (order, done) = (&self.old_of_new[..], &mut self.order_done[..]);
        permute(&mut self.kin.0, order, done);
        permute(&mut self.omega, order, done);
        permute(&mut self.mass, order, done);
        permute(&mut self.label, order, done);
        permute(&mut self.images, order, done);
        permute(&mut self.count, order, done);
        permute(&mut self.last_collision, order, done);
        permute(&mut self.pending, order, done);
        permute(&mut self.coll, order, done);
        permute(&mut self.big, order, done);
        self.fine.permute(order, &self.new_of_old, done);
        self.coarse.permute(order, &self.new_of_old, done);
        self.queue.permute(order, &self.new_of_old, done);
        if self.lists_on
            && let Some(nb) = &mut self.nbr
        {
            nb.permute(order, &self.new_of_old, done);
        }
        let rename = |p: &mut Pending, new_of_old: &[u32]| {
            if p.partner != NONE {
                p.partner = new_of_old[p.partner as usize];
            }
        };
        for p in &mut self.pending {
            rename(p, &self.new_of_old);
        }
        for c in &mut self.coll {
            for p in &mut c.list {
                rename(p, &self.new_of_old);
            }
        }
        for s in 0..n {
            self.slot[self.label[s] as usize] = s as u32;
        }
    }
}
