//! The pair tests of a prediction in lanes: the partners a scan shows are gathered (slot and
//! image shift), then their states now, their roots and whether each comes before the kept
//! candidates' horizon are computed four at a time, in SIMD registers where the CPU has AVX2
//! (checked at run time, so one binary runs on any x86-64), else by the same code for the
//! baseline CPU. Both compute every lane by the same IEEE operations in the same order as one
//! pair at a time would (Rust fuses no multiply-adds on its own), so the times are the same bits
//! whichever runs (tested below).

use glam::DVec3;

use super::storage::Kins;
use crate::dynamics;

/// Pairs in one [`Lanes`].
pub(super) const LANES: usize = 4;

/// Chunks of [`LANES`] a [`Batch`] holds.
pub(super) const CHUNKS: usize = 8;

/// Pairs in one [`Batch`].
pub(super) const CAPACITY: usize = CHUNKS * LANES;

/// Four gathered partners' image shifts (by axis, then lane) and the times found (+∞ for none);
/// their slots are in the [`Batch`] (so that a chunk is 128 bytes, and the place of partner n
/// is found by shifts).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Lanes {
    pub(super) shift: [[f64; LANES]; 3],
    pub(super) time: [f64; LANES],
}

/// The gathered partners of one pair search: their slots, in order, and their chunks.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Batch {
    pub(super) j: [u32; CAPACITY],
    pub(super) chunks: [Lanes; CHUNKS],
}

/// The particle whose partners are tested: its state at `now`, and gravity.
#[derive(Debug, Clone, Copy)]
pub(super) struct Tester {
    pub(super) r: DVec3,
    pub(super) v: DVec3,
    pub(super) radius: f64,
    pub(super) now: f64,
    pub(super) g: f64,
}

/// Whether the AVX2 lanes serve on this CPU (the standard library caches the answer).
#[inline(always)]
pub(super) fn simd() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Collision times of the lanes of `chunks` (absolute, +∞ for none; see the module
/// documentation), and a mask with bit 4c + l set where lane l of chunk c has its time before
/// `horizon` (all chunks in one word, for one loop over the hits). `PERIODIC`: the shifts apply; `GRAVITY`: g ≠ 0 (with g = 0 the terms in g
/// are skipped, exact zeros). `simd` as [`simd`] gives it.
#[inline(always)]
pub(super) fn pair_times<const PERIODIC: bool, const GRAVITY: bool>(
    simd: bool,
    kin: &Kins,
    me: &Tester,
    j: &[u32],
    chunks: &mut [Lanes],
    horizon: f64,
) -> u32 {
    #[cfg(target_arch = "x86_64")]
    if simd {
        // SAFETY: `simd` says the CPU has AVX2, the one feature the function is compiled for.
        #[allow(unsafe_code)]
        return unsafe { lanes_avx2::<PERIODIC, GRAVITY>(kin, me, j, chunks, horizon) };
    }
    let _ = simd;
    lanes_baseline::<PERIODIC, GRAVITY>(kin, me, j, chunks, horizon)
}

/// [`pair_times`] for the baseline CPU.
#[inline(never)]
pub(super) fn lanes_baseline<const PERIODIC: bool, const GRAVITY: bool>(
    kin: &Kins,
    me: &Tester,
    j: &[u32],
    chunks: &mut [Lanes],
    horizon: f64,
) -> u32 {
    lanes_chunks::<PERIODIC, GRAVITY>(kin, me, j, chunks, horizon)
}

/// [`lanes_baseline`] compiled for AVX2 (the four lanes of a chunk in one register).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
pub(super) fn lanes_avx2<const PERIODIC: bool, const GRAVITY: bool>(
    kin: &Kins,
    me: &Tester,
    j: &[u32],
    chunks: &mut [Lanes],
    horizon: f64,
) -> u32 {
    lanes_chunks::<PERIODIC, GRAVITY>(kin, me, j, chunks, horizon)
}

/// The chunks' lanes one chunk after the other, their hits in one word (bit 4c + l): the body
/// of [`lanes_baseline`] and [`lanes_avx2`], inlined into each and compiled for its CPU.
#[inline(always)]
fn lanes_chunks<const PERIODIC: bool, const GRAVITY: bool>(
    kin: &Kins,
    me: &Tester,
    j: &[u32],
    chunks: &mut [Lanes],
    horizon: f64,
) -> u32 {
    let mut hits = 0;
    for (ci, (c, j)) in chunks.iter_mut().zip(j.as_chunks::<LANES>().0).enumerate() {
        hits |= lanes_body::<PERIODIC, GRAVITY>(kin, me, j, c, horizon) << (ci * LANES);
    }
    hits
}

/// The partner's state now, the separation with the cell's image shift (the same image for
/// every pair that can reach contact, instead of a minimum-image search), the root
/// ([`dynamics::pair_time_or_inf`]) and its comparison with the horizon.
#[inline(always)]
fn lanes_body<const PERIODIC: bool, const GRAVITY: bool>(
    kin: &Kins,
    me: &Tester,
    j: &[u32; LANES],
    c: &mut Lanes,
    horizon: f64,
) -> u32 {
    let j = j.map(|j| j as usize);
    let ks = [&kin[j[0]], &kin[j[1]], &kin[j[2]], &kin[j[3]]];
    let mut mask = 0;
    for (l, kj) in ks.into_iter().enumerate() {
        let dt = me.now - kj.t;
        let g = me.g;
        let (dv, rj) = if GRAVITY {
            (
                DVec3::new(me.v.x - kj.v.x, me.v.y - kj.v.y, me.v.z - (kj.v.z - g * dt)),
                DVec3::new(kj.r.x + kj.v.x * dt, kj.r.y + kj.v.y * dt, kj.r.z + kj.v.z * dt - 0.5 * g * dt * dt),
            )
        } else {
            (me.v - kj.v, kj.r + kj.v * dt)
        };
        let dr =
            if PERIODIC { (me.r - rj) + DVec3::new(c.shift[0][l], c.shift[1][l], c.shift[2][l]) } else { me.r - rj };
        let t = me.now + dynamics::pair_time_or_inf(dr, dv, me.radius + kj.radius);
        c.time[l] = t;
        mask |= u32::from(t < horizon) << l;
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::storage::{Kin, KinSlot};

    /// A small deterministic generator (xorshift), enough to spread test states.
    fn rng(seed: &mut u64) -> f64 {
        *seed ^= *seed << 13;
        *seed ^= *seed >> 7;
        *seed ^= *seed << 17;
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    fn states(n: usize, seed: &mut u64) -> Kins {
        let mut v = Vec::new();
        for _ in 0..n {
            let mut p = || DVec3::new(rng(seed), rng(seed), rng(seed));
            let (r, vel) = (p() * 1.5, p() * 2.0 - DVec3::ONE);
            v.push(KinSlot(Kin { r, v: vel, t: rng(seed) * 0.1, radius: 0.3 + 0.2 * rng(seed) }));
        }
        Kins(v)
    }

    /// Every lane gives the bits of one pair at a time (the scan's formulas, written out here),
    /// with and without shifts and gravity, and the mask says which lanes come before the
    /// horizon.
    fn check<const P: bool, const G: bool>(simd: bool) {
        let mut seed = 0x9e37_79b9_7f4a_7c15;
        let kin = states(64, &mut seed);
        let mut found = 0;
        for round in 0..2000 {
            let me = Tester {
                r: DVec3::new(rng(&mut seed), rng(&mut seed), rng(&mut seed)) * 1.5,
                v: DVec3::new(rng(&mut seed), rng(&mut seed), rng(&mut seed)) - DVec3::splat(0.5),
                radius: 0.4,
                now: 0.1 + rng(&mut seed),
                g: if G { 9.81 } else { 0.0 },
            };
            let mut c = Lanes::default();
            let mut j = [0; LANES];
            for l in 0..LANES {
                j[l] = (round * 7 + l * 13) as u32 % 64;
                for axis in 0..3 {
                    c.shift[axis][l] = [-0.25, 0.0, 0.25][(round + l + axis) % 3];
                }
            }
            let horizon = me.now + rng(&mut seed);
            let mask = pair_times::<P, G>(simd, &kin, &me, &j, std::slice::from_mut(&mut c), horizon);
            for l in 0..LANES {
                let kj = &kin[j[l] as usize];
                let dt = me.now - kj.t;
                let g = me.g;
                let dv = DVec3::new(me.v.x - kj.v.x, me.v.y - kj.v.y, me.v.z - (kj.v.z - g * dt));
                let rj =
                    DVec3::new(kj.r.x + kj.v.x * dt, kj.r.y + kj.v.y * dt, kj.r.z + kj.v.z * dt - 0.5 * g * dt * dt);
                let shift = DVec3::new(c.shift[0][l], c.shift[1][l], c.shift[2][l]);
                let dr = if P { (me.r - rj) + shift } else { me.r - rj };
                let t = me.now + dynamics::pair_time_or_inf(dr, dv, me.radius + kj.radius);
                assert_eq!(c.time[l].to_bits(), t.to_bits(), "lane {l} of round {round}");
                assert_eq!(mask >> l & 1 == 1, t < horizon);
                found += usize::from(t < f64::INFINITY);
            }
        }
        // Hits and misses both occur.
        assert!(found > 400 && found < 7600, "{found}");
    }

    /// Four pairs computed by hand, under gravity and with an image shift: the particle at the
    /// origin, v = (1, 0, −g), radius ½, at t = 2; partners of radius ½ last updated at t = 1
    /// (so they have fallen g/2 and sped up by g: relative motion without gravity).
    fn hand_computed(simd: bool) {
        let g = 9.81;
        let me = Tester { r: DVec3::ZERO, v: DVec3::new(1.0, 0.0, -g), radius: 0.5, now: 2.0, g };
        let at = |x: f64, y: f64, vx: f64, vy: f64| {
            KinSlot(Kin { r: DVec3::new(x, y, 0.5 * g), v: DVec3::new(vx, vy, 0.0), t: 1.0, radius: 0.5 })
        };
        let kin = Kins(vec![
            // Now at (3, 0, 0) closing at 2: contact (gap 1 of 3) after 1.
            at(4.0, 0.0, -1.0, 0.0),
            // Now at (7, 0, 0) and faster in +x: receding, never.
            at(4.0, 0.0, 3.0, 0.0),
            // Now at (13, 0, 0); its image r − shift, with shift (10, 0, 0), at (3, 0, 0): as the
            // first, after 1.
            at(14.0, 0.0, -1.0, 0.0),
            // Now at (1, 2, 0), relative velocity (0, 1, 0): tangent at (−1, 0, 0) after 2.
            at(0.0, 3.0, 1.0, -1.0),
        ]);
        let mut c = Lanes::default();
        c.shift[0][2] = 10.0;
        let mask = pair_times::<true, true>(simd, &kin, &me, &[0, 1, 2, 3], std::slice::from_mut(&mut c), 3.5);
        assert_eq!(c.time, [3.0, f64::INFINITY, 3.0, 4.0]);
        // Before the horizon 3.5: lanes 0 and 2.
        assert_eq!(mask, 0b0101);
        // Three chunks, the partners in the order 3, 2, 1, 0 | 0, 0, 1, 1 | 2, 3, 3, 3, the image
        // shift on every lane of partner 2: times 4, 3, ∞, 3 | 3, 3, ∞, ∞ | 3, 4, 4, 4, so
        // below 3.5 the bits 1, 3 of the first chunk, 4 + 0, 4 + 1 of the second and 8 + 0 of
        // the third, in one word.
        let mut chunks = [Lanes::default(); 3];
        let order = [3, 2, 1, 0, 0, 0, 1, 1, 2, 3, 3, 3];
        for (b, &j) in order.iter().enumerate() {
            if j == 2 {
                chunks[b / LANES].shift[0][b % LANES] = 10.0;
            }
        }
        let mask = pair_times::<true, true>(simd, &kin, &me, &order, &mut chunks, 3.5);
        assert_eq!(mask, 0b0001_0011_1010);
        assert_eq!(chunks[1].time, [3.0, 3.0, f64::INFINITY, f64::INFINITY]);
    }

    #[test]
    fn lanes_give_the_hand_computed_times() {
        hand_computed(false);
        if simd() {
            hand_computed(true);
        }
    }

    #[test]
    fn lanes_give_the_bits_of_one_pair_at_a_time_on_the_baseline_cpu() {
        check::<true, false>(false);
        check::<true, true>(false);
        check::<false, true>(false);
        check::<false, false>(false);
    }

    #[test]
    fn lanes_give_the_bits_of_one_pair_at_a_time_with_avx2() {
        if !simd() {
            return;
        }
        check::<true, false>(true);
        check::<true, true>(true);
        check::<false, true>(true);
        check::<false, false>(true);
    }
}
