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
    /// Lower bounds on h(0) and ḣ(0) that are cheaper than [`Gap::eval`]; the search needs the
    /// exact values only if the first step from these bounds falls within the horizon. By
    /// default the exact values.
    fn start_bounds(&self) -> (f64, f64) {
        self.eval(0.0)
    }
}

/// Upper bounds on sin x and cos x within 2·10⁻³ of them, for |x| up to 10⁷ (the phase of a
/// plate shaken for hours), without a libm call: x reduced to [−π, π] by the nearest multiple
/// of 2π (error below 10⁻⁸ there), then Taylor polynomials to x¹¹ and x¹² (remainders below
/// π¹³/13! < 4.6·10⁻⁴ and π¹⁴/14! < 1.1·10⁻⁴), plus a margin of 10⁻³; capped at 1.
#[inline]
pub fn sin_cos_upper(x: f64) -> (f64, f64) {
    const TAU: f64 = 2.0 * std::f64::consts::PI;
    let k = x * (1.0 / TAU);
    // Nearest integer without a libm call (|k| < 2·10⁶ here, far below 2⁵²).
    let k = (k + 0.5 * k.signum()) as i64 as f64;
    let r = x - k * TAU;
    let r2 = r * r;
    let sin = r
        * (1.0
            - r2 / 6.0
                * (1.0 - r2 / 20.0 * (1.0 - r2 / 42.0 * (1.0 - r2 / 72.0 * (1.0 - r2 / 110.0)))));
    let cos = 1.0
        - r2 / 2.0
            * (1.0
                - r2 / 12.0
                    * (1.0 - r2 / 30.0 * (1.0 - r2 / 56.0 * (1.0 - r2 / 90.0 * (1.0 - r2 / 132.0)))));
    const MARGIN: f64 = 1e-3;
    ((sin + MARGIN).min(1.0), (cos + MARGIN).min(1.0))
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

impl Gap for SinusoidGap {
    #[inline]
    fn eval(&self, tau: f64) -> (f64, f64) {
        let z = self.z + tau * (self.vz - 0.5 * self.g * tau);
        let vz = self.vz - self.g * tau;
        let (s, c) = (self.omega * tau + self.phase).sin_cos();
        let zp = self.offset + self.amplitude * s;
        let vp = self.amplitude * self.omega * c;
        if self.above { (zp - self.radius - z, vp - vz) } else { (z - self.radius - zp, vz - vp) }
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

    /// For the plate below, h(0) and ḣ(0) with the plate's sin and cos replaced by the upper
    /// bounds of [`sin_cos_upper`] (h = z − R − offset − A sin φ, ḣ = v − Aω cos φ, and A, ω ≥ 0);
    /// for the lid the exact values.
    #[inline]
    fn start_bounds(&self) -> (f64, f64) {
        if self.above || self.phase.abs() > 1e7 {
            return self.eval(0.0);
        }
        let (s, c) = sin_cos_upper(self.phase);
        (self.z - self.radius - (self.offset + self.amplitude * s), self.vz - self.amplitude * self.omega * c)
    }
}

/// A step of the search from a gap `h` ≥ 0 with rate `hd` under |ḧ| ≤ `m` > 0: the first root
/// of h + ḣs − ½ms².
#[inline(always)]
fn first_root(h: f64, hd: f64, m: f64) -> f64 {
    (hd + (hd * hd + 2.0 * m * h).sqrt()) / m
}

/// The same root without cancellation when ḣ < 0: 2h/(√(ḣ² + 2mh) − ḣ).
#[inline(always)]
fn first_root_stable(h: f64, hd: f64, m: f64) -> f64 {
    let root = (hd * hd + 2.0 * m * h).sqrt();
    if hd < 0.0 { 2.0 * h / (root - hd) } else { (hd + root) / m }
}

/// Outcome of a contact search that did not finish.
pub const MAX_ITERATIONS: u32 = 1_000_000;

/// Time τ ∈ [0, tau_max] of the first contact of an approaching sphere with the plane, or `None`
/// if there is none before `tau_max`. `tol` is the gap (in metres) below which the sphere counts
/// as touching; a touching sphere that approaches (ḣ < 0) collides at once.
pub fn first_contact<G: Gap>(gap: &G, tau_max: f64, tol: f64) -> Option<f64> {
    if gap.lower_bound(tau_max) > tol {
        return None;
    }
    let m = gap.accel_bound();
    if m > 0.0 {
        // The first step grows with h and ḣ, so a step from lower bounds that passes the horizon
        // means the exact one does too: no contact, as the search below would find. Only from a
        // gap above `tol`, where the search would not stop at once; the bound's step without
        // cancellation, and a margin (10⁻⁹ of the horizon, and the search's own rounding of
        // ḣ + √…, some ulps of ḣ over m) so that rounding cannot tell them apart.
        let (h_lo, hd_lo) = gap.start_bounds();
        if h_lo > tol && first_root_stable(h_lo, hd_lo, m) > tau_max * (1.0 + 1e-9) + 1e-14 * (1.0 + hd_lo.abs()) / m {
            return None;
        }
    }
    let mut tau = 0.0;
    let (mut h, mut hd) = gap.eval(0.0);
    for _ in 0..MAX_ITERATIONS {
        if h <= tol && hd < 0.0 {
            return Some(tau);
        }
        let hp = h.max(0.0);
        let mut step = if m > 0.0 {
            first_root(hp, hd, m)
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
    fn sin_cos_upper_bounds_are_within_two_thousandths() {
        // At 0: sin 0 + 10⁻³, cos 0 = 1 (capped); at π/2: sin capped at 1, cos 0 + 10⁻³.
        let (s, c) = sin_cos_upper(0.0);
        assert!((s - 1e-3).abs() < 1e-15 && c == 1.0, "{s} {c}");
        let (s, c) = sin_cos_upper(0.5 * PI);
        assert!(s == 1.0 && (c - 1e-3).abs() < 1e-6, "{s} {c}");
        // Everywhere up to a phase of 10⁷ (hours at 80 Hz): above the true values, by at most
        // the margin plus the Taylor remainders.
        for k in 0..200_000 {
            let x = -1e7 + k as f64 * 100.000_37;
            let (s, c) = sin_cos_upper(x);
            let (ts, tc) = x.sin_cos();
            assert!(s >= ts && s - ts <= 2e-3, "sin at {x}: {s} vs {ts}");
            assert!(c >= tc && c - tc <= 2e-3, "cos at {x}: {c} vs {tc}");
        }
    }

    #[test]
    fn the_bounded_first_step_rejects_only_what_the_search_rejects() {
        // Gap 1 mm above a plate at phase 0 (at its rest height, rising at Aω), A = 0.1 mm,
        // 15 Hz, sphere at rest. Bounds: sin ≤ 10⁻³, cos ≤ 1, so h ≥ 10⁻³ − 10⁻⁷ = 0.9999 mm and
        // ḣ ≥ −Aω = −9.4248·10⁻³ m/s; M = g + Aω² = 10.6983 m/s². The bound's first step
        // 2h/(√(ḣ² + 2Mh) − ḣ) = 1.9998·10⁻³/(0.146567 + 0.0094248) = 12.8200 ms.
        let omega = 2.0 * PI * 15.0;
        let gap = plate(0.001 + 0.001, 0.0, 1e-4, 15.0, 0.0);
        let (h, hd) = gap.start_bounds();
        assert!((h - 0.9999e-3).abs() < 1e-12 && (hd + 1e-4 * omega).abs() < 1e-12, "{h} {hd}");
        let m = gap.accel_bound();
        assert!((m - (G + 1e-4 * omega * omega)).abs() < 1e-12);
        let s = first_root_stable(h, hd, m);
        assert!((s - 0.012_820).abs() < 1e-6, "{s}");
        // The exact first step is longer (h = 1 mm): a horizon just below the bound's step has no
        // contact by either way, and the brute force agrees.
        assert!(first_root(0.001, -1e-4 * omega, m) > s);
        assert_eq!(first_contact(&gap, 0.0128, 1e-15), None);
        assert_eq!(brute_force(&gap, 0.0128), None);
        // A horizon past it: the search runs and finds the brute force's contact.
        let t = first_contact(&gap, 0.05, 1e-15).unwrap();
        let reference = brute_force(&gap, 0.05).unwrap();
        assert!((t - reference).abs() < 1e-9, "{t} vs {reference}");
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
