//! Property tests of the Walton collision rule (`collision.rs`) on random pairs and wall
//! contacts: linear momentum and angular momentum about the contact point are conserved, the
//! energy lost equals Walton's (1993) formula with the given e and the tangential restitution the
//! rule says applies, and no pair still approaches after the collision.
//!
//! The expected energy loss is computed from the contact velocity alone, independently of the
//! impulse code: with q = I/(mR²), the contact velocity changes by J_n/m_ij along n and by
//! J_t (1+q)/(q m_ij) in the tangent plane, so
//! ΔE = ½ m_ij (1 − e²)(g·n)² + ½ m_ij q/(1+q) (1 − β²)|g_t|², where
//! β = min(β₀, −1 + μ (1+e)(1 + 1/q) |g·n|/|g_t|) (sticking, or Coulomb sliding).

use glam::DVec3;
use granseg_physics::collision::{
    Body, Branch, Q_SOLID_SPHERE, Surface, apply_pair, apply_wall, kinetic_energy, pair_contact_velocity, reduced_mass,
    wall_contact_velocity, walton_impulse,
};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

fn vec3(range: f64) -> impl Strategy<Value = DVec3> {
    prop::array::uniform3(-range..range).prop_map(DVec3::from)
}

/// A unit vector (rejecting the few near-zero draws).
fn unit() -> impl Strategy<Value = DVec3> {
    vec3(1.0).prop_filter("not near zero", |v| v.length() > 0.1).prop_map(DVec3::normalize)
}

/// A body with mass and radius in the range of the paper's brass spheres and beyond, moving and
/// spinning at up to a few m/s of surface speed.
fn body() -> impl Strategy<Value = Body> {
    (vec3(2.0), vec3(1.0), 1e-5..1e-2f64, 2e-4..3e-3f64).prop_map(|(v, w, m, r)| Body { v, w: w * (2.0 / r), m, r })
}

/// Material constants over their whole valid range (e ∈ [0, 1], μ ≥ 0, β₀ ∈ [−1, 1]).
fn surface() -> impl Strategy<Value = Surface> {
    (0.0..=1.0f64, 0.0..2.0f64, -1.0..=1.0f64).prop_map(|(e_normal, mu, beta)| Surface { e_normal, mu, beta })
}

/// Walton's energy loss of a contact with velocity `g`, normal `n`, effective mass `m`.
fn walton_loss(g: DVec3, n: DVec3, m: f64, e: f64, s: &Surface) -> f64 {
    let q = Q_SOLID_SPHERE;
    let gn = g.dot(n);
    let gt = (g - gn * n).length();
    let beta = if gt == 0.0 { -1.0 } else { s.beta.min(-1.0 + s.mu * (1.0 + e) * (1.0 + 1.0 / q) * gn.abs() / gt) };
    0.5 * m * (1.0 - e * e) * gn * gn + 0.5 * m * q / (1.0 + q) * (1.0 - beta * beta) * gt * gt
}

/// Angular momentum of a pair about the contact point, i at +R_i n and j at −R_j n from it.
fn angular_momentum(n: DVec3, a: &Body, b: &Body) -> DVec3 {
    let spin = |x: &Body| Q_SOLID_SPHERE * x.m * x.r * x.r * x.w;
    (a.r * n).cross(a.m * a.v) + (-b.r * n).cross(b.m * b.v) + spin(a) + spin(b)
}

proptest! {
    // Failing cases are kept beside this file (`*.proptest-regressions`) and replayed first.
    #![proptest_config(ProptestConfig {
        cases: 2000,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn pair_collision_conserves_momentum_and_loses_walton_energy(
        n in unit(),
        a0 in body(),
        b0 in body(),
        s in surface(),
    ) {
        // The normal from j to i along which they approach (spin does not enter g·n).
        let n = if (a0.v - b0.v).dot(n) > 0.0 { -n } else { n };
        let g = pair_contact_velocity(n, &a0, &b0);
        prop_assume!(g.dot(n) < -1e-3, "the pair must approach");
        let m = reduced_mass(a0.m, b0.m);
        let (j, branch) = walton_impulse(n, g, m, m * (1.0 + s.e_normal) * -g.dot(n), &s);
        let (mut a, mut b) = (a0, b0);
        apply_pair(n, j, &mut a, &mut b);

        let p0 = a0.m * a0.v + b0.m * b0.v;
        let p1 = a.m * a.v + b.m * b.v;
        let p_scale = a0.m * a0.v.length() + b0.m * b0.v.length() + j.length();
        prop_assert!((p1 - p0).length() <= 1e-12 * p_scale, "momentum {p0} -> {p1}");

        let l0 = angular_momentum(n, &a0, &b0);
        let l1 = angular_momentum(n, &a, &b);
        let l_scale = (a0.r + b0.r) * p_scale + l0.length();
        prop_assert!((l1 - l0).length() <= 1e-12 * l_scale, "angular momentum {l0} -> {l1}");

        let e0 = kinetic_energy(&a0) + kinetic_energy(&b0);
        let lost = e0 - kinetic_energy(&a) - kinetic_energy(&b);
        let expected = walton_loss(g, n, m, s.e_normal, &s);
        prop_assert!((lost - expected).abs() <= 1e-9 * e0, "{branch:?}: lost {lost}, Walton {expected}, of {e0}");
        prop_assert!(lost >= -1e-12 * e0, "energy gained: {lost}");

        // The centres separate at e times the approach speed (the spin does not enter g·n).
        let gn1 = (a.v - b.v).dot(n);
        prop_assert!(gn1 >= 0.0, "still approaching: {gn1}");
        prop_assert!((gn1 + s.e_normal * g.dot(n)).abs() <= 1e-12 * g.length(), "g·n' {gn1} vs −e g·n");
        if s.beta > -1.0 && branch == Branch::NormalOnly {
            prop_assert!((g - g.dot(n) * n).length() == 0.0, "a rough contact with slip took no tangential impulse");
        }
    }

    #[test]
    fn wall_collision_loses_walton_energy_in_the_wall_frame(
        n in unit(),
        a0 in body(),
        v_wall in vec3(1.0),
        s in surface(),
    ) {
        let n = if (a0.v - v_wall).dot(n) > 0.0 { -n } else { n };
        let g = wall_contact_velocity(n, &a0, v_wall);
        prop_assume!(g.dot(n) < -1e-3, "the body must approach the wall");
        let (j, _) = walton_impulse(n, g, a0.m, a0.m * (1.0 + s.e_normal) * -g.dot(n), &s);
        let mut a = a0;
        apply_wall(n, j, &mut a);
        let in_wall_frame = |x: &Body| Body { v: x.v - v_wall, ..*x };
        let e0 = kinetic_energy(&in_wall_frame(&a0));
        let lost = e0 - kinetic_energy(&in_wall_frame(&a));
        let expected = walton_loss(g, n, a0.m, s.e_normal, &s);
        prop_assert!((lost - expected).abs() <= 1e-9 * e0, "lost {lost}, Walton {expected}, of {e0}");
        // Angular momentum about the contact point is conserved: the wall pushes through it.
        let l = |x: &Body| (x.r * n).cross(x.m * x.v) + Q_SOLID_SPHERE * x.m * x.r * x.r * x.w;
        let scale = a0.r * (a0.m * a0.v.length() + j.length()) + l(&a0).length();
        prop_assert!((l(&a) - l(&a0)).length() <= 1e-12 * scale);
        let gn1 = (a.v - v_wall).dot(n);
        prop_assert!(gn1 >= 0.0, "still approaching the wall: {gn1}");
    }
}
