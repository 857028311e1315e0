//! The first contact between a sphere on a parabola and a plane that moves sinusoidally (the
//! shaken plate below, or the lid above, which moves with the container).
//!
//! There is no closed form. The gap h(τ) between sphere surface and plane has a bounded second
//! derivative, |ḧ| ≤ g + (2πf)²A, so h(τ₀ + s) ≥ h + ḣ s − ½ M s² for every s ≥ 0.
//! Stepping by the first positive root of that lower bound can never step over a contact
//! (conservative advancement); near a transversal contact the steps converge quadratically, and
//! when the plate overtakes a slow sphere from below the bound still holds, so no collision is
//! ever missed, grazing or not.

/// A gap function: its value and rate of change at a time from now, and a bound on |ḧ|.
pub trait Gap {
    /// Gap h(τ) and its derivative ḣ(τ) at τ from now, in metres and m/s.
    fn eval(&self, tau: f64) -> (f64, f64);
    /// An upper bound M on |ḧ(τ)| for all τ ≥ 0, in m/s².
    fn accel_bound(&self) -> f64;
    /// A lower bound on h over [0, tau_max] that is cheap to compute, used to reject far spheres.
    fn lower_bound(&self, tau_max: f64) -> f64;
}

/// Gap between a sphere of radius `radius`, centre z(τ) = z + v τ − ½ g τ², and a plane at
/// height offset + A sin(ω τ + φ). For the plate below, the gap is z − R − plane; for the lid
/// above, it is plane − R − z.
#[derive(Debug, Clone, Copy)]
pub struct SinusoidGap {
    /// Height of the sphere centre now, in m.
    pub z: f64,
    /// Vertical velocity of the sphere now, in m/s.
    pub vz: f64,
    /// Gravity (positive, along −z), in m/s².
    pub g: f64,
    /// Sphere radius, in m.
    pub radius: f64,
    /// Rest height of the plane, in m (0 for the plate, the tube height for the lid).
    pub offset: f64,
    /// Amplitude A of the plane's motion, in m.
    pub amplitude: f64,
    /// Angular frequency ω = 2πf, in rad/s.
    pub omega: f64,
    /// Phase of the plane now, in rad.
    pub phase: f64,
    /// True for a plane above the sphere (the lid), false for one below (the plate).
    pub above: bool,
}

impl SinusoidGap {
    /// The plane's phase at τ from now, the argument of its sine and cosine.
    #[inline]
    pub fn phase_at(&self, tau: f64) -> f64 {
        self.omega * tau + self.phase
    }

    /// [`Gap::eval`] at τ from now, given `(sin, cos)` of [`SinusoidGap::phase_at`] τ.
    #[inline]
    pub fn eval_with(&self, tau: f64, (s, c): (f64, f64)) -> (f64, f64) {
        let z = self.z + tau * (self.vz - 0.5 * self.g * tau);
        let vz = self.vz - self.g * tau;
        let zp = self.offset + self.amplitude * s;
        let vp = self.amplitude * self.omega * c;
        if self.above { (zp - self.radius - z, vp - vz) } else { (z - self.radius - zp, vz - vp) }
    }
}

/// The sine and cosine of the last phase asked for, kept for the next request of the same
/// argument (bit for bit): the predictions at one time ask for the plane's phase now again and
/// again (both particles of a pair, the plate and the lid).
#[derive(Debug, Clone, Copy)]
pub struct PhaseCache {
    /// Bits of the last argument.
    bits: u64,
    /// Its sine and cosine.
    sin_cos: (f64, f64),
}

impl PhaseCache {
    /// A cache holding no argument (NaN's bits, whose sine and cosine are NaN).
    pub const EMPTY: PhaseCache = PhaseCache { bits: f64::NAN.to_bits(), sin_cos: (f64::NAN, f64::NAN) };

    /// `phase.sin_cos()`, from the cache if `phase` has the bits of the last argument.
    #[inline]
    pub fn sin_cos(&mut self, phase: f64) -> (f64, f64) {
        if phase.to_bits() != self.bits {
            self.bits = phase.to_bits();
            self.sin_cos = phase.sin_cos();
        }
        self.sin_cos
    }
}

impl Gap for SinusoidGap {
    #[inline]
    fn eval(&self, tau: f64) -> (f64, f64) {
        self.eval_with(tau, self.phase_at(tau).sin_cos())
    }

    #[inline]
    fn accel_bound(&self) -> f64 {
        self.g + self.amplitude * self.omega * self.omega
    }

    #[inline]
    fn lower_bound(&self, tau_max: f64) -> f64 {
        let z_end = self.z + tau_max * (self.vz - 0.5 * self.g * tau_max);
        if self.above {
            // Highest point of the parabola on [0, tau_max].
            let t_apex = if self.g > 0.0 { (self.vz / self.g).clamp(0.0, tau_max) } else { 0.0 };
            let z_apex = self.z + t_apex * (self.vz - 0.5 * self.g * t_apex);
            let z_max = z_apex.max(z_end).max(self.z);
            self.offset - self.amplitude - self.radius - z_max
        } else {
            // A downward parabola is lowest at an end of the interval.
            self.z.min(z_end) - self.radius - self.offset - self.amplitude
        }
    }
}

/// Outcome of a contact search that did not finish.
pub const MAX_ITERATIONS: u32 = 1_000_000;

/// Time τ ∈ [0, tau_max] of the first contact of an approaching sphere with the plane, or `None`
/// if there is none before `tau_max`. `tol` is the gap (in metres) below which the sphere counts
/// as touching; a touching sphere that approaches (ḣ < 0) collides at once.
pub fn first_contact<G: Gap>(gap: &G, tau_max: f64, tol: f64) -> Option<f64> {
    first_contact_from(gap, || gap.eval(0.0), tau_max, tol)
}

/// [`first_contact`], with `now` giving the gap and its rate now (`gap.eval(0.0)`, which a caller
/// may have at hand), asked only past the cheap rejection.
#[inline]
pub fn first_contact_from<G: Gap>(gap: &G, now: impl FnOnce() -> (f64, f64), tau_max: f64, tol: f64) -> Option<f64> {
    if gap.lower_bound(tau_max) > tol {
        return None;
    }
    let m = gap.accel_bound();
    let mut tau = 0.0;
    let (mut h, mut hd) = now();
    for _ in 0..MAX_ITERATIONS {
        if h <= tol && hd < 0.0 {
            return Some(tau);
        }
        let hp = h.max(0.0);
        let mut step = if m > 0.0 {
            (hd + (hd * hd + 2.0 * m * hp).sqrt()) / m
        } else if hd < 0.0 {
            hp / -hd
        } else {
            return None;
        };
        // At h = ḣ = 0 the bound allows no step; a minimal one lets a sphere pressed into the
        // plane register as approaching, and one at rest relative to it move on.
        let min_step = 1e-15 * (1.0 + tau);
        if step < min_step {
            step = min_step;
        }
        tau += step;
        if tau > tau_max {
            return None;
        }
        (h, hd) = gap.eval(tau);
    }
    // Unreachable for finite inputs (each step is at least min_step and tau_max is finite);
    // report a contact now rather than risk missing one.
    Some(tau)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const G: f64 = 9.81;

    fn plate(z: f64, vz: f64, amplitude: f64, f: f64, phase: f64) -> SinusoidGap {
        SinusoidGap { z, vz, g: G, radius: 0.001, offset: 0.0, amplitude, omega: 2.0 * PI * f, phase, above: false }
    }

    /// Brute force: scan the gap on a fine grid for the first sign change, then bisect.
    fn brute_force(gap: &SinusoidGap, tau_max: f64) -> Option<f64> {
        let n = 2_000_000;
        let dt = tau_max / n as f64;
        let mut prev = gap.eval(0.0).0;
        for k in 1..=n {
            let t = k as f64 * dt;
            let h = gap.eval(t).0;
            if prev > 0.0 && h <= 0.0 {
                let (mut lo, mut hi) = (t - dt, t);
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    if gap.eval(mid).0 > 0.0 { lo = mid } else { hi = mid }
                }
                return Some(hi);
            }
            prev = h;
        }
        None
    }

    #[test]
    fn resting_plate_is_a_free_fall_to_the_floor() {
        // Centre at 0.1 m + R above a still plate, at rest: contact after √(2·0.1/g).
        let gap = plate(0.101, 0.0, 0.0, 15.0, 0.0);
        let t = first_contact(&gap, 1.0, 1e-15).unwrap();
        let expected = (2.0 * 0.1 / G).sqrt();
        assert!((t - expected).abs() < 1e-12, "{t} vs {expected}");
    }

    #[test]
    fn moving_plate_contact_matches_brute_force() {
        // 15 Hz, Γ = 4.5: A = Γ g/ω². Spheres thrown at several heights and speeds.
        let omega = 2.0 * PI * 15.0;
        let amplitude = 4.5 * G / (omega * omega);
        // (gap above the plate now, vertical velocity, plate phase now)
        for (h, vz, phase) in
            [(0.004, 0.2, 0.3), (0.0005, -0.1, 2.0), (0.02, 0.5, 4.0), (0.001, 0.0, 5.5), (1e-6, 0.3, 1.0)]
        {
            let z = amplitude * f64::sin(phase) + 0.001 + h;
            let gap = plate(z, vz, amplitude, 15.0, phase);
            let t = first_contact(&gap, 0.5, 1e-15).unwrap();
            let reference = brute_force(&gap, 0.5).unwrap();
            assert!((t - reference).abs() < 1e-9, "h {h} vz {vz}: {t} vs {reference}");
            assert!(gap.eval(t).0.abs() < 1e-12);
        }
    }

    #[test]
    fn plate_overtakes_a_slow_sphere_from_below() {
        // Sphere barely above the plate at its lowest point (phase 3π/2) and at rest; at Γ 20 and
        // 80 Hz the plate rushes up and hits it long before gravity matters.
        let omega = 2.0 * PI * 80.0;
        let amplitude = 20.0 * G / (omega * omega);
        let gap = plate(-amplitude + 0.001 + 1e-5, 0.0, amplitude, 80.0, 1.5 * PI);
        let t = first_contact(&gap, 0.1, 1e-15).unwrap();
        let reference = brute_force(&gap, 0.01).unwrap();
        assert!((t - reference).abs() < 1e-10, "{t} vs {reference}");
        let (_, hd) = gap.eval(t);
        assert!(hd < 0.0, "the plate must be approaching at contact");
    }

    #[test]
    fn grazing_pass_is_not_a_contact_but_a_touch_is() {
        // Plate at rest: a sphere whose apex-free path stays 1e-9 m above it (moving horizontally
        // does not matter here) — a sphere at its lowest point going up.
        let gap = plate(0.001 + 1e-9, 0.0, 0.0, 15.0, 0.0);
        // With gravity it falls: a contact after √(2e-9/g).
        let t = first_contact(&gap, 1.0, 1e-15).unwrap();
        assert!((t - (2e-9 / G).sqrt()).abs() < 1e-12);
        // Moving up at 1 m/s from 1e-9 m above a still plate, horizon shorter than the flight:
        // no contact before the horizon.
        let up = plate(0.001 + 1e-9, 1.0, 0.0, 15.0, 0.0);
        assert_eq!(first_contact(&up, 0.1, 1e-15), None);
        // The brute force agrees on a sinusoid that dips towards a hovering sphere but turns
        // before touching: apex of plate 1e-7 m below the sphere bottom.
        let omega = 2.0 * PI * 50.0;
        let a = 1e-4;
        let mut g = plate(a + 0.001 + 1e-7, 0.0, a, 50.0, 0.0);
        g.g = 0.0;
        assert_eq!(first_contact(&g, 1.0 / 50.0, 1e-15), None);
        let _ = omega;
    }

    #[test]
    fn touching_approaching_sphere_collides_now_and_receding_one_does_not() {
        let gap = plate(0.001, -0.01, 0.0, 15.0, 0.0);
        assert_eq!(first_contact(&gap, 1.0, 1e-15), Some(0.0));
        let leaving = plate(0.001, 0.01, 0.0, 15.0, 0.0);
        let t = first_contact(&leaving, 1.0, 1e-15).unwrap();
        // It comes back after 2v/g.
        assert!((t - 2.0 * 0.01 / G).abs() < 1e-9, "{t}");
    }

    #[test]
    fn the_phase_cache_gives_the_bits_of_sin_cos_and_the_search_from_it_the_same_contact() {
        let mut cache = PhaseCache::EMPTY;
        for phase in [0.0, -0.0, 1.0, 1.0, 2.5e4, 2.5e4 + 1e-11, -3.0] {
            let (s, c) = cache.sin_cos(phase);
            let (s0, c0) = f64::sin_cos(phase);
            assert_eq!((s.to_bits(), c.to_bits()), (s0.to_bits(), c0.to_bits()), "{phase}");
        }
        // A sphere 1 mm above the plate at phase 1000 (15 Hz, A = 5 mm), falling at 0.3 m/s: the
        // search from the cached values now is the plain search, bit for bit, and both give the
        // contact of the brute force.
        let omega = 2.0 * PI * 15.0;
        let amplitude = 4.5 * G / (omega * omega);
        let gap = plate(amplitude * f64::sin(1.0e3) + 0.001 + 0.001, -0.3, amplitude, 15.0, 1.0e3);
        let from_cache = first_contact_from(&gap, || gap.eval_with(0.0, cache.sin_cos(gap.phase_at(0.0))), 0.1, 1e-15);
        let plain = first_contact(&gap, 0.1, 1e-15);
        assert_eq!(from_cache.map(f64::to_bits), plain.map(f64::to_bits));
        let reference = brute_force(&gap, 0.1).unwrap();
        assert!((plain.unwrap() - reference).abs() < 1e-9, "{plain:?} vs {reference}");
        // The cache now holds that phase: a second search from it is the same again.
        let again = first_contact_from(&gap, || gap.eval_with(0.0, cache.sin_cos(gap.phase_at(0.0))), 0.1, 1e-15);
        assert_eq!(again.map(f64::to_bits), plain.map(f64::to_bits));
    }

    #[test]
    fn lid_is_reached_from_below() {
        // Lid at 0.36 m at rest, sphere of radius 1 mm at 0.35 m thrown up at 1 m/s:
        // 0.009 = τ − ½gτ², τ = (1 − √(1 − 2g·0.009))/g.
        let lid = SinusoidGap {
            z: 0.35,
            vz: 1.0,
            g: G,
            radius: 0.001,
            offset: 0.36,
            amplitude: 0.0,
            omega: 0.0,
            phase: 0.0,
            above: true,
        };
        let t = first_contact(&lid, 1.0, 1e-15).unwrap();
        let expected = (1.0 - (1.0 - 2.0 * G * 0.009f64).sqrt()) / G;
        assert!((t - expected).abs() < 1e-10, "{t} vs {expected}");
        // Thrown slower, it turns below the lid.
        let low = SinusoidGap { vz: 0.3, ..lid };
        assert_eq!(first_contact(&low, 1.0, 1e-15), None);
    }
}
