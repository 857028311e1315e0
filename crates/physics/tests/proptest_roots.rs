//! Property tests of the root finders (`dynamics/`) on random kinematics, against a brute force
//! that knows nothing of their algebra: sample the gap on a grid for its first sign change, then
//! bisect it.
//!
//! The brute force can miss a dip below contact that is shorter than its grid step; the checks
//! are written so that such a miss cannot fail them wrongly: a time the finder returns must be a
//! true contact (gap ≈ 0, approaching), and it may never come after the first contact the brute
//! force found (a finder that steps over a contact fails).

use glam::DVec3;
use granseg_physics::dynamics::{Gap, SinusoidGap, first_contact, pair_time, parabola_exit_down, parabola_exit_up};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use std::f64::consts::PI;

const G: f64 = 9.81;

/// First τ in [0, horizon] where `f` changes sign from positive to ≤ 0, by sampling `steps`
/// points and bisecting the bracketing step to round-off.
fn first_crossing(f: impl Fn(f64) -> f64, horizon: f64, steps: usize) -> Option<f64> {
    let dt = horizon / steps as f64;
    if f(0.0) <= 0.0 {
        return Some(0.0);
    }
    for k in 1..=steps {
        let t = k as f64 * dt;
        if f(t) <= 0.0 {
            let (mut lo, mut hi) = (t - dt, t);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if f(mid) > 0.0 { lo = mid } else { hi = mid }
            }
            return Some(hi);
        }
    }
    None
}

fn vec3(range: f64) -> impl Strategy<Value = DVec3> {
    prop::array::uniform3(-range..range).prop_map(DVec3::from)
}

proptest! {
    // Failing cases are kept beside this file (`*.proptest-regressions`) and replayed first.
    #![proptest_config(ProptestConfig {
        cases: 1000,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn pair_time_is_the_first_contact_of_the_straight_paths(
        dir in vec3(1.0).prop_filter("direction", |v| v.length() > 0.1),
        gap in 1e-4..5.0f64,
        dv in vec3(3.0).prop_filter("moving", |v| v.length() > 1e-3),
        sigma in 0.1..2.0f64,
    ) {
        // Start outside contact, at distance σ + gap.
        let dr = dir.normalize() * (sigma + gap);
        let dist = |t: f64| (dr + dv * t).length() - sigma;
        // A contact comes before the closest approach, which is no later than |dr|/|dv|.
        let horizon = dr.length() / dv.length();
        let brute = first_crossing(dist, horizon, 20_000);
        // A pass whose closest approach is within round-off of σ is a coin toss for both.
        let closest = dr.cross(dv).length() / dv.length();
        prop_assume!(dr.dot(dv) >= 0.0 || (closest - sigma).abs() > 1e-4 * sigma);
        match (pair_time(dr, dv, sigma), brute) {
            (Some(t), Some(b)) => {
                prop_assert!((t - b).abs() <= 1e-9 * horizon.max(1.0), "pair_time {t}, brute force {b}");
                prop_assert!(dist(t).abs() <= 1e-12 * (sigma + gap), "gap at the contact {}", dist(t));
                prop_assert!((dr + dv * t).dot(dv) < 0.0, "not approaching at the contact");
            }
            (None, None) => {}
            (t, b) => prop_assert!(false, "pair_time {t:?}, brute force {b:?} (closest {closest}, σ {sigma})"),
        }
    }

    #[test]
    fn parabola_exits_match_the_brute_force(
        z in -1.0..1.0f64,
        v in -3.0..3.0f64,
        g in prop_oneof![Just(0.0), 0.1..20.0f64],
        gap in 1e-6..1.0f64,
    ) {
        let height = |t: f64| z + v * t - 0.5 * g * t * t;
        // Up: to a ceiling `gap` above, reached before the apex (at v/g) if at all.
        let hi = z + gap;
        let up_horizon = if g > 0.0 { (v / g).max(0.0) } else if v > 0.0 { gap / v * 1.5 + 1e-9 } else { 0.0 };
        let apex = if g > 0.0 { z + v * v / (2.0 * g) } else { f64::INFINITY };
        prop_assume!(v <= 0.0 || (apex - hi).abs() > 1e-9, "grazing apex");
        let brute_up = if up_horizon > 0.0 { first_crossing(|t| hi - height(t), up_horizon, 20_000) } else { None };
        match (parabola_exit_up(z, v, g, hi), brute_up) {
            (Some(t), Some(b)) => prop_assert!((t - b).abs() <= 1e-9 * (1.0 + b), "up {t} vs {b}"),
            (None, None) => {}
            (t, b) => prop_assert!(false, "up: {t:?} vs brute force {b:?}"),
        }
        // Down: to a floor `gap` below; under gravity it always comes, within (v + √(v² + 2 g gap))/g.
        let lo = z - gap;
        let down_horizon = if g > 0.0 {
            (v.max(0.0) + (v * v + 2.0 * g * gap).sqrt()) / g * 1.01 + 1e-9
        } else if v < 0.0 {
            gap / -v * 1.01 + 1e-9
        } else {
            1.0
        };
        let brute_down = first_crossing(|t| height(t) - lo, down_horizon, 20_000);
        match (parabola_exit_down(z, v, g, lo), brute_down) {
            (Some(t), Some(b)) => prop_assert!((t - b).abs() <= 1e-9 * (1.0 + b), "down {t} vs {b}"),
            (None, None) => prop_assert!(g == 0.0 && v >= 0.0, "under gravity a floor is always reached"),
            (t, b) => prop_assert!(false, "down: {t:?} vs brute force {b:?}"),
        }
    }

    #[test]
    fn plate_and_lid_contacts_are_never_stepped_over(
        f in 10.0..100.0f64,
        gamma in 0.0..20.0f64,
        phase in 0.0..(2.0 * PI),
        height_mm in 1e-6..20.0f64,
        vz in -1.0..1.0f64,
        above in any::<bool>(),
    ) {
        let omega = 2.0 * PI * f;
        let amplitude = gamma * G / (omega * omega);
        let radius = 1e-3;
        // Offset the plane's rest height so that the gap now is `height_mm`.
        let plane_now = amplitude * phase.sin();
        let z = if above { -height_mm * 1e-3 - radius + plane_now } else { height_mm * 1e-3 + radius + plane_now };
        let gap = SinusoidGap { z, vz, g: G, radius, offset: 0.0, amplitude, omega, phase, above };
        let horizon = 3.0 / f;
        let tol = 1e-15;
        let found = first_contact(&gap, horizon, tol);
        let brute = first_crossing(|t| gap.eval(t).0, horizon, 100_000);
        if let Some(t) = found {
            let (h, hd) = gap.eval(t);
            prop_assert!((-1e-9..=1e-12).contains(&h), "gap at the contact {h} (τ {t})");
            prop_assert!(hd < 0.0, "not approaching at the contact: ḣ {hd}");
        }
        match (found, brute) {
            (Some(t), Some(b)) => {
                // An earlier contact than the brute force's is a dip between its samples (and
                // a true contact, checked above); a later one is a contact stepped over.
                prop_assert!(t <= b + 1e-9, "stepped over the contact at {b}, returned {t}");
            }
            (None, Some(b)) => prop_assert!(false, "missed the contact at {b}"),
            _ => {}
        }
    }
}
