//! Closed-form event times: two spheres on straight relative paths, a plane crossed at constant
//! speed, and a horizontal plane crossed on a parabola under gravity.

use glam::DVec3;

/// Time τ ≥ 0 until two spheres with separation `dr = r_i − r_j` and relative velocity
/// `dv = v_i − v_j` reach the contact distance `sigma` while approaching.
///
/// Under uniform gravity the relative motion of two particles is linear, so this is the smaller
/// root of |dr + dv τ|² = σ². Spheres already at or inside contact that approach collide now
/// (τ = 0), which absorbs round-off at contact; receding spheres never collide.
/// The root is computed as c / (−b + √disc), which does not cancel for grazing approaches.
#[inline]
pub fn pair_time(dr: DVec3, dv: DVec3, sigma: f64) -> Option<f64> {
    let t = pair_time_or_inf(dr, dv, sigma);
    (t < f64::INFINITY).then_some(t)
}

/// [`pair_time`] without branches on the data: the same τ, or +∞ where that gives `None`.
///
/// The neighbour scan tests some twenty partners per prediction, and whether a pair approaches
/// is a coin toss for the branch predictor; computing the root for every partner and adding +∞
/// for a miss costs less than the mispredictions (docs/physics.md, "Speed", findings).
#[inline(always)]
pub fn pair_time_or_inf(dr: DVec3, dv: DVec3, sigma: f64) -> f64 {
    let b = dr.dot(dv);
    let c = dr.length_squared() - sigma * sigma;
    // b² − |dv|² c rewritten as |dv|² σ² − |dr × dv|², which cancels less for grazing paths.
    let disc = dv.length_squared() * sigma * sigma - dr.cross(dv).length_squared();
    // At or inside contact (c ≤ 0) the root is ≤ 0 and τ = 0; there the discriminant may round
    // below 0 on a grazing path, and max(disc, −c) ≥ 0 still counts it as a collision now.
    let tau = max_sd(c / (-b + max_sd(disc, 0.0).sqrt()), 0.0);
    let hit = (b < 0.0) & (max_sd(disc, -c) >= 0.0);
    // A miss adds +∞. Written as a select, the compiler turns this back into a branch around
    // the division (more mispredictions, measured).
    let miss = f64::from_bits(f64::INFINITY.to_bits() & (hit as u64).wrapping_sub(1));
    tau + miss
}

/// max(a, b) as one `maxsd`: `f64::max` also orders the signed zeros and tests for NaN, some
/// five instructions. For a NaN `a` both return `b`; a −0 where `f64::max` may give +0 changes
/// no time here (τ is added to the current time).
#[inline(always)]
fn max_sd(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// Time τ ≥ 0 until a coordinate `x` moving at constant speed `v` leaves the interval
/// `[lo, hi]`, together with the side it leaves by (`false` = low, `true` = high).
/// `None` when `v` is zero. A coordinate already outside on the side it moves to leaves now.
#[inline]
pub fn linear_exit(x: f64, v: f64, lo: f64, hi: f64) -> Option<(f64, bool)> {
    if v > 0.0 {
        Some((((hi - x) / v).max(0.0), true))
    } else if v < 0.0 {
        Some((((lo - x) / v).max(0.0), false))
    } else {
        None
    }
}

/// Time τ ≥ 0 at which z(τ) = z + v τ − ½ g τ² first rises to `hi` (z ≤ hi), or `None` if the
/// parabola turns below it. With g = 0 this is the linear case.
#[inline]
pub fn parabola_exit_up(z: f64, v: f64, g: f64, hi: f64) -> Option<f64> {
    if v <= 0.0 {
        return None;
    }
    let gap = (hi - z).max(0.0);
    let disc = v * v - 2.0 * g * gap;
    if disc < 0.0 {
        return None;
    }
    // Stable form of (v − √disc)/g.
    Some(2.0 * gap / (v + disc.sqrt()))
}

/// Time τ ≥ 0 at which z(τ) = z + v τ − ½ g τ² first falls to `lo` (z ≥ lo). With g > 0 it
/// always does; with g = 0 only when moving down.
#[inline]
pub fn parabola_exit_down(z: f64, v: f64, g: f64, lo: f64) -> Option<f64> {
    let gap = (z - lo).max(0.0);
    if g == 0.0 {
        return if v < 0.0 { Some(gap / -v) } else { None };
    }
    let root = (v * v + 2.0 * g * gap).sqrt();
    if v < 0.0 {
        // Stable form of (v + root)/g when v is negative.
        Some(2.0 * gap / (root - v))
    } else {
        Some((v + root) / g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    #[test]
    fn head_on_pair_meets_after_gap_over_speed() {
        // Centres 3 apart, σ = 1, closing at 2: contact after (3 − 1)/2 = 1.
        let t = pair_time(DVec3::new(3.0, 0.0, 0.0), DVec3::new(-2.0, 0.0, 0.0), 1.0).unwrap();
        assert!(close(t, 1.0), "{t}");
    }

    #[test]
    fn offset_pair_meets_at_the_smaller_root() {
        // dr = (4, 0.6, 0), dv = (−1, 0, 0), σ = 1: contact when (4 − τ)² + 0.36 = 1,
        // τ = 4 − √0.64 = 3.2.
        let t = pair_time(DVec3::new(4.0, 0.6, 0.0), DVec3::new(-1.0, 0.0, 0.0), 1.0).unwrap();
        assert!(close(t, 3.2), "{t}");
    }

    #[test]
    fn pair_that_misses_or_recedes_has_no_time() {
        assert_eq!(pair_time(DVec3::new(4.0, 1.5, 0.0), DVec3::new(-1.0, 0.0, 0.0), 1.0), None);
        assert_eq!(pair_time(DVec3::new(3.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0), 1.0), None);
    }

    #[test]
    fn overlapping_approaching_pair_collides_now() {
        let t = pair_time(DVec3::new(0.999, 0.0, 0.0), DVec3::new(-1.0, 0.0, 0.0), 1.0);
        assert_eq!(t, Some(0.0));
    }

    #[test]
    fn pair_at_contact_collides_now_when_the_discriminant_rounds_below_zero() {
        // Exactly at contact (|dr|² − σ² rounds to 0), approaching at 1e-9 on a path nearly
        // tangent to the contact sphere: |dv|² σ² − |dr × dv|² rounds to −1.1e-16 here.
        let dr = DVec3::new(0.5724533726448853, -0.8199372757397337, 0.0);
        let dv = DVec3::new(0.8199372751672803, 0.5724533734648225, 0.0);
        assert!(dr.dot(dv) < 0.0 && dr.length_squared() - 1.0 <= 0.0);
        assert!(dv.length_squared() - dr.cross(dv).length_squared() < 0.0, "the case needs a negative discriminant");
        assert_eq!(pair_time(dr, dv, 1.0), Some(0.0));
        assert_eq!(pair_time_or_inf(dr, dv, 1.0), 0.0);
        // Receding at the same place: never.
        assert_eq!(pair_time_or_inf(dr, -dv, 1.0), f64::INFINITY);
    }

    #[test]
    fn grazing_pair_root_does_not_cancel() {
        // dr = (10, 1 − 1e-9, 0) against σ = 1 moving in −x: tangent crossing near τ = 10.
        let y: f64 = 1.0 - 1e-9;
        let t = pair_time(DVec3::new(10.0, y, 0.0), DVec3::new(-1.0, 0.0, 0.0), 1.0).unwrap();
        // 1 − y² = (1 − y)(1 + y), and 1 − y is exact.
        let expected = 10.0 - ((1.0 - y) * (1.0 + y)).sqrt();
        assert!((t - expected).abs() < 1e-13 * expected, "{t} vs {expected}");
    }

    #[test]
    fn linear_exit_picks_the_side_it_moves_to() {
        assert_eq!(linear_exit(0.25, 0.5, 0.0, 1.0), Some((1.5, true)));
        assert_eq!(linear_exit(0.25, -0.5, 0.0, 1.0), Some((0.5, false)));
        assert_eq!(linear_exit(0.25, 0.0, 0.0, 1.0), None);
        // Already past the high side and moving up: leaves now.
        assert_eq!(linear_exit(1.0 + 1e-17, 1.0, 0.0, 1.0), Some((0.0, true)));
    }

    #[test]
    fn parabola_reaches_a_ceiling_or_turns_below_it() {
        // z = 0, v = 5, g = 10: apex 1.25. Ceiling at 1.2: 1.2 = 5τ − 5τ², τ = (5 − √1)/10 = 0.4.
        assert!(close(parabola_exit_up(0.0, 5.0, 10.0, 1.2).unwrap(), 0.4));
        assert_eq!(parabola_exit_up(0.0, 5.0, 10.0, 1.3), None);
        assert_eq!(parabola_exit_up(0.0, -1.0, 10.0, 0.5), None);
    }

    #[test]
    fn parabola_always_falls_to_a_floor_under_gravity() {
        // z = 1, v = 0, g = 2: 1 − τ² = 0 at τ = 1.
        assert!(close(parabola_exit_down(1.0, 0.0, 2.0, 0.0).unwrap(), 1.0));
        // Thrown up at 3 from z = 0 with g = 2, floor at −4: −4 = 3τ − τ², τ = 4.
        assert!(close(parabola_exit_down(0.0, 3.0, 2.0, -4.0).unwrap(), 4.0));
        // Moving down fast: 1 − 10τ − τ² = 0 at τ = (−10 + √104)/2.
        let expected = (-10.0 + 104f64.sqrt()) / 2.0;
        assert!(close(parabola_exit_down(1.0, -10.0, 2.0, 0.0).unwrap(), expected));
        // No gravity: only when moving down.
        assert_eq!(parabola_exit_down(1.0, 1.0, 0.0, 0.0), None);
        assert!(close(parabola_exit_down(1.0, -0.5, 0.0, 0.0).unwrap(), 2.0));
    }
}
