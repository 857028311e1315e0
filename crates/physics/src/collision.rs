//! The collision rule: Walton's (1993) model of rough inelastic spheres as used by Bizon et al.
//! (1998), with the velocity-dependent normal restitution of Bizon et al. and the TC model of
//! Luding & McNamara (1998) decided by the caller.
//!
//! Everything here is a pure function of the two bodies at contact; no particle indices, no
//! scheduler. Notation (docs/physics.md): n points from j to i (from the wall into the system), the
//! contact velocity is g = v_i − v_j − (R_i ω_i + R_j ω_j) × n, q = I/(mR²) = 2/5.

use glam::DVec3;

/// q = I/(m R²) of a solid sphere.
pub const Q_SOLID_SPHERE: f64 = 0.4;

/// Material constants of one kind of contact (particle–particle or particle–wall).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// Coefficient of normal restitution e (the lower bound of e(v_n) with velocity dependence).
    pub e_normal: f64,
    /// Coulomb friction coefficient μ.
    pub mu: f64,
    /// Minimum coefficient of tangential restitution β₀ (−1: smooth, 1: perfectly rough).
    pub beta: f64,
}

/// Which branch of the tangential rule a collision took.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Branch {
    /// No tangential impulse (no tangential contact velocity, or smooth spheres).
    NormalOnly,
    /// Rolling contact: g_t' = −β₀ g_t.
    Sticking,
    /// Coulomb sliding: |J_t| = μ |J_n|.
    Sliding,
}

/// Velocity-dependent restitution of Bizon et al. (1998):
/// e(v_n) = max(e, 1 − (1 − e)(v_n/√(g d))^{3/4}), with `v_scale` = √(g d).
/// A `v_scale` of zero (no gravity) gives the constant e.
#[inline]
pub fn restitution(e_normal: f64, v_normal: f64, v_scale: f64) -> f64 {
    if v_scale <= 0.0 {
        return e_normal;
    }
    let u = v_normal / v_scale;
    if u >= 1.0 {
        // (v_n/√(g d))^{3/4} ≥ 1: the maximum is e (saves the root on every fast collision).
        return e_normal;
    }
    // u^{3/4} = √u · ⁴√u, two square roots instead of powf.
    let r = u.sqrt();
    e_normal.max(1.0 - (1.0 - e_normal) * r * r.sqrt())
}

/// The impulse J on body i for a contact with normal `n` (unit, from j into i), contact velocity
/// `g`, reduced mass `m_eff` (m_i m_j/(m_i+m_j), or m for a wall) and normal impulse magnitude
/// `j_normal` = m_eff (1 + e)|g·n| (the caller chooses e, or a resting-contact rule).
///
/// Tangential part (Walton 1993): sticking J_t = −m_eff q/(1+q)(1+β₀) g_t, sliding
/// J_t = −μ j_normal ĝ_t; the branch with the smaller |J_t| applies.
#[inline]
pub fn walton_impulse(n: DVec3, g: DVec3, m_eff: f64, j_normal: f64, surface: &Surface) -> (DVec3, Branch) {
    let gn = g.dot(n);
    let g_t = g - gn * n;
    let gt_len = g_t.length();
    let j_n = j_normal * n;
    let stick = m_eff * Q_SOLID_SPHERE / (1.0 + Q_SOLID_SPHERE) * (1.0 + surface.beta) * gt_len;
    let slide = surface.mu * j_normal;
    if gt_len == 0.0 || stick <= 0.0 {
        return (j_n, Branch::NormalOnly);
    }
    if stick <= slide {
        (j_n - (stick / gt_len) * g_t, Branch::Sticking)
    } else {
        (j_n - (slide / gt_len) * g_t, Branch::Sliding)
    }
}

/// A body at the moment of contact: what the rule reads and changes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Velocity, in m/s.
    pub v: DVec3,
    /// Angular velocity, in rad/s.
    pub w: DVec3,
    /// Mass, in kg.
    pub m: f64,
    /// Radius, in m.
    pub r: f64,
}

/// Contact velocity of a pair, g = v_i − v_j − (R_i ω_i + R_j ω_j) × n.
#[inline]
pub fn pair_contact_velocity(n: DVec3, a: &Body, b: &Body) -> DVec3 {
    a.v - b.v - (a.r * a.w + b.r * b.w).cross(n)
}

/// Contact velocity of a body against a wall moving at `v_wall`, g = v − V_wall − R ω × n.
#[inline]
pub fn wall_contact_velocity(n: DVec3, a: &Body, v_wall: DVec3) -> DVec3 {
    a.v - v_wall - (a.r * a.w).cross(n)
}

/// Apply impulse `j` (on i) to the pair: v_i += J/m_i, v_j −= J/m_j,
/// ω_i −= (R_i/I_i) n×J, ω_j −= (R_j/I_j) n×J.
#[inline]
pub fn apply_pair(n: DVec3, j: DVec3, a: &mut Body, b: &mut Body) {
    let nj = n.cross(j);
    a.v += j / a.m;
    b.v -= j / b.m;
    a.w -= nj / (Q_SOLID_SPHERE * a.m * a.r);
    b.w -= nj / (Q_SOLID_SPHERE * b.m * b.r);
}

/// Apply impulse `j` of a wall to a body.
#[inline]
pub fn apply_wall(n: DVec3, j: DVec3, a: &mut Body) {
    a.v += j / a.m;
    a.w -= n.cross(j) / (Q_SOLID_SPHERE * a.m * a.r);
}

/// Reduced mass m_i m_j/(m_i + m_j).
#[inline]
pub fn reduced_mass(m_i: f64, m_j: f64) -> f64 {
    m_i * m_j / (m_i + m_j)
}

/// Kinetic energy of a body, translational plus rotational, in J.
pub fn kinetic_energy(a: &Body) -> f64 {
    0.5 * a.m * a.v.length_squared() + 0.5 * Q_SOLID_SPHERE * a.m * a.r * a.r * a.w.length_squared()
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER_PAIR: Surface = Surface { e_normal: 0.78, mu: 0.3, beta: 0.5 };

    fn body(v: [f64; 3], w: [f64; 3], m: f64, r: f64) -> Body {
        Body { v: DVec3::from(v), w: DVec3::from(w), m, r }
    }

    fn collide(n: DVec3, a: &mut Body, b: &mut Body, e: f64, s: &Surface) -> Branch {
        let g = pair_contact_velocity(n, a, b);
        let m = reduced_mass(a.m, b.m);
        let (j, branch) = walton_impulse(n, g, m, m * (1.0 + e) * -g.dot(n), s);
        apply_pair(n, j, a, b);
        branch
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1.0)
    }

    #[test]
    fn head_on_normal_only_pair() {
        // Equal masses 2, head-on at ±1 along x, e = 0.5: g·n = −2, J_n = m_ij(1+e)·2 = 1·1.5·2 = 3,
        // so v_i' = −1 + 3/2 = 0.5, v_j' = 1 − 3/2 = −0.5; no spin.
        let n = DVec3::X;
        let mut a = body([-1.0, 0.0, 0.0], [0.0; 3], 2.0, 0.5);
        let mut b = body([1.0, 0.0, 0.0], [0.0; 3], 2.0, 0.5);
        let s = Surface { e_normal: 0.5, mu: 0.3, beta: 0.5 };
        assert_eq!(collide(n, &mut a, &mut b, 0.5, &s), Branch::NormalOnly);
        assert!(close(a.v.x, 0.5, 1e-15) && close(b.v.x, -0.5, 1e-15));
        assert_eq!(a.w, DVec3::ZERO);
    }

    #[test]
    fn oblique_pair_sticks_and_loses_the_stated_energy() {
        // m = 1, R = 0.5, n = x. v_i = (−1, 0.1, 0), v_j = 0: g = (−1, 0.1, 0), |g·n| = 1, |g_t| = 0.1.
        // m_ij = 0.5. Sticking |J_t| = 0.5·(2/7)·1.5·0.1 = 0.0214; sliding μ(1+e)m_ij|g·n| = 0.3·1.78·0.5
        // = 0.267: sticking applies, g_t' = −β g_t = (0, −0.05, 0).
        let n = DVec3::X;
        let mut a = body([-1.0, 0.1, 0.0], [0.0; 3], 1.0, 0.5);
        let mut b = body([0.0; 3], [0.0; 3], 1.0, 0.5);
        let e0 = kinetic_energy(&a) + kinetic_energy(&b);
        let g0 = pair_contact_velocity(n, &a, &b);
        assert_eq!(collide(n, &mut a, &mut b, 0.78, &PAPER_PAIR), Branch::Sticking);
        let g1 = pair_contact_velocity(n, &a, &b);
        assert!(close(g1.x, 0.78, 1e-14), "{g1}");
        assert!(close(g1.y, -0.5 * g0.y, 1e-14), "{g1}");
        // The energy loss of the Walton rule: ΔE = ½m_ij(1−e²)(g·n)² + ½m_ij q/(1+q)(1−β₀²)|g_t|².
        let m = 0.5;
        let q = Q_SOLID_SPHERE;
        let expected = 0.5 * m * (1.0 - 0.78f64.powi(2)) * 1.0 + 0.5 * m * q / (1.0 + q) * (1.0 - 0.25) * 0.01;
        let lost = e0 - kinetic_energy(&a) - kinetic_energy(&b);
        assert!(close(lost, expected, 1e-14), "{lost} vs {expected}");
        // Spins of both spheres are equal (same sign rule, same R and I).
        assert!(close(a.w.z, b.w.z, 1e-14) && a.w.z != 0.0);
    }

    #[test]
    fn glancing_pair_slides_with_coulomb_impulse() {
        // v_i = (−0.1, 1, 0): |g·n| = 0.1, |g_t| = 1. Sticking 0.5·(2/7)·1.5·1 = 0.214 >
        // sliding 0.3·1.78·0.5·0.1 = 0.0267: slides, |J_t| = μ|J_n|.
        let n = DVec3::X;
        let mut a = body([-0.1, 1.0, 0.0], [0.0; 3], 1.0, 0.5);
        let mut b = body([0.0; 3], [0.0; 3], 1.0, 0.5);
        let p0 = a.v + b.v;
        assert_eq!(collide(n, &mut a, &mut b, 0.78, &PAPER_PAIR), Branch::Sliding);
        let jt = (1.0 - a.v.y) * 1.0; // momentum change of i along y
        let jn = a.v.x + 0.1; // along x
        assert!(close(jt, 0.3 * jn, 1e-14), "{jt} vs {jn}");
        assert!(close(jn, 0.5 * 1.78 * 0.1, 1e-14));
        assert!((a.v + b.v - p0).length() < 1e-15, "momentum is conserved");
        // Effective β of the Walton rule: g_t' = −β g_t, β = −1 + μ(1+e)(1+1/q)|g·n|/|g_t| = −1 + 0.3·1.78·3.5·0.1.
        let g1 = pair_contact_velocity(n, &a, &b);
        assert!(close(g1.y, 1.0 - 0.3 * 1.78 * 3.5 * 0.1, 1e-14), "{g1}");
    }

    #[test]
    fn wall_sticking_reverses_spin_slip_by_beta_wall() {
        // Sphere m = 2, R = 0.25 hits a floor (n = z) at v = (0.2, 0, −1), no spin; wall at rest;
        // β_w = 0.9, e = 0.78, μ = 0.3. Sticking |J_t| = 2·(2/7)·1.9·0.2 = 0.217; sliding
        // 0.3·1.78·2·1 = 1.068: sticks, g_t' = −0.9·0.2 = −0.18.
        let wall = Surface { e_normal: 0.78, mu: 0.3, beta: 0.9 };
        let n = DVec3::Z;
        let mut a = body([0.2, 0.0, -1.0], [0.0; 3], 2.0, 0.25);
        let e0 = kinetic_energy(&a);
        let g = wall_contact_velocity(n, &a, DVec3::ZERO);
        let (j, branch) = walton_impulse(n, g, a.m, a.m * 1.78 * 1.0, &wall);
        apply_wall(n, j, &mut a);
        assert_eq!(branch, Branch::Sticking);
        let g1 = wall_contact_velocity(n, &a, DVec3::ZERO);
        assert!(close(g1.x, -0.18, 1e-14) && close(g1.z, 0.78, 1e-14), "{g1}");
        let q = Q_SOLID_SPHERE;
        let expected = 0.5 * 2.0 * (1.0 - 0.78f64.powi(2)) + 0.5 * 2.0 * q / (1.0 + q) * (1.0 - 0.81) * 0.04;
        assert!(close(e0 - kinetic_energy(&a), expected, 1e-14));
    }

    #[test]
    fn moving_plate_uses_relative_velocity() {
        // Plate moving up at 0.5 m/s meets a sphere falling at 0.3 m/s: relative 0.8, e = 0.5,
        // smooth: v' = 0.5 + 0.5·0.8 = 0.9.
        let smooth = Surface { e_normal: 0.5, mu: 0.0, beta: -1.0 };
        let n = DVec3::Z;
        let mut a = body([0.1, 0.0, -0.3], [0.0; 3], 1.0, 0.5);
        let vw = DVec3::new(0.0, 0.0, 0.5);
        let g = wall_contact_velocity(n, &a, vw);
        let (j, branch) = walton_impulse(n, g, a.m, a.m * 1.5 * 0.8, &smooth);
        apply_wall(n, j, &mut a);
        assert_eq!(branch, Branch::NormalOnly);
        assert!(close(a.v.z, 0.9, 1e-14) && close(a.v.x, 0.1, 1e-15));
    }

    #[test]
    fn perfectly_rough_elastic_collision_conserves_energy() {
        let rough = Surface { e_normal: 1.0, mu: 1e9, beta: 1.0 };
        let n = DVec3::new(1.0, 2.0, -0.5).normalize();
        let mut a = body([-1.0, 0.3, 0.7], [3.0, -1.0, 2.0], 1.3, 0.6);
        let mut b = body([0.4, -0.2, 0.1], [-2.0, 0.5, 1.0], 0.7, 0.4);
        let e0 = kinetic_energy(&a) + kinetic_energy(&b);
        let l0 = |a: &Body, b: &Body| a.m * a.v + b.m * b.v;
        let p0 = l0(&a, &b);
        let branch = collide(n, &mut a, &mut b, 1.0, &rough);
        assert_eq!(branch, Branch::Sticking);
        let e1 = kinetic_energy(&a) + kinetic_energy(&b);
        assert!(close(e1, e0, 1e-13), "{e1} vs {e0}");
        assert!((l0(&a, &b) - p0).length() < 1e-14);
    }

    #[test]
    fn bizon_restitution_rises_to_one_at_low_speed() {
        // e(v) = max(e, 1 − (1−e)(v/√(gd))^{3/4}): at v = √(gd) it is e; at v = √(gd)/16,
        // 1 − 0.22·(1/16)^{0.75} = 1 − 0.22/8 = 0.9725; above √(gd) it is e.
        assert!(close(restitution(0.78, 0.1, 0.1), 0.78, 1e-15));
        assert!(close(restitution(0.78, 0.1 / 16.0, 0.1), 0.9725, 1e-14));
        assert_eq!(restitution(0.78, 1.0, 0.1), 0.78);
        assert_eq!(restitution(0.78, 1e-3, 0.0), 0.78);
        // The two-root form agrees with powf(0.75) to round-off over the whole range.
        for k in 0..=1000 {
            let v = 0.1 * f64::from(k) / 1000.0;
            let reference = 0.78f64.max(1.0 - 0.22 * (v / 0.1).powf(0.75));
            assert!((restitution(0.78, v, 0.1) - reference).abs() < 1e-15, "v {v}");
        }
    }
}
