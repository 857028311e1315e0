//! Engine invariants on whole runs: conservation in the elastic limits, the bouncing ball,
//! no overlaps (paranoid mode) in the paper's typical sample, determinism.

use glam::DVec3;
use granseg_physics::collision::Surface;
use granseg_physics::{Drive, Engine, Lateral, ParticleInit, RunConfig, Setup, Species, run::build_engine};

fn periodic_gas(n: usize, phi: f64, particle: Surface, seed: u64) -> Engine {
    let d: f64 = 2.38;
    let side = (n as f64 * std::f64::consts::PI * d.powi(3) / (6.0 * phi)).cbrt();
    let text = format!(
        "seed = {seed}\n[sample]\nd_small_mm = 1.19\nn_large = {}\nn_small = {}\n[container]\nlateral = \"periodic_box\"\n\
         width_mm = {side}\nheight_mm = {side}\n[collisions]\ne_normal = {}\nmu = {}\nbeta_particle = {}\nvelocity_dependent = false\n\
         [[stage]]\nname = \"run\"\nduration_s = 1.0\n",
        n / 2,
        n / 2,
        particle.e_normal,
        particle.mu,
        particle.beta
    );
    let (_, v) = RunConfig::parse(&text).unwrap();
    build_engine(&v).unwrap()
}

fn run_events(engine: &mut Engine, events: u64) {
    let start = engine.counts().total();
    let mut t = engine.time();
    while engine.counts().total() - start < events {
        t += 1e-3;
        engine.run_until(t).unwrap();
    }
}

#[test]
fn elastic_smooth_gas_conserves_energy_and_momentum_over_a_million_collisions() {
    let mut engine = periodic_gas(1000, 0.3, Surface { e_normal: 1.0, mu: 0.0, beta: -1.0 }, 11);
    let (e0, r0) = engine.kinetic_energy();
    assert_eq!(r0, 0.0);
    let p_scale = engine.momentum().length() + (2.0 * e0 * 1e-3).sqrt();
    let mut t = 0.0;
    while engine.counts().pair < 1_000_000 {
        t += 1e-3;
        engine.run_until(t).unwrap();
    }
    let (e1, r1) = engine.kinetic_energy();
    // n × (J_n n) is zero only up to round-off, so smooth spheres pick up ~1e-16 rad/s of spin.
    assert!(r1 < 1e-20 * e0, "smooth spheres do not spin: {r1} J");
    assert!((((e1 + r1) - e0) / e0).abs() < 1e-12, "relative energy drift {}", (e1 + r1 - e0) / e0);
    assert!(engine.momentum().length() / p_scale < 1e-12, "momentum {}", engine.momentum());
    engine.check_all_overlaps().unwrap();
}

#[test]
fn elastic_perfectly_rough_gas_conserves_energy_with_rotation() {
    let mut engine = periodic_gas(500, 0.25, Surface { e_normal: 1.0, mu: 1e6, beta: 1.0 }, 5);
    let (t0, r0) = engine.kinetic_energy();
    run_events(&mut engine, 200_000);
    let (t1, r1) = engine.kinetic_energy();
    assert!(r1 > 0.1 * t1, "rotation must take up energy: {r1} vs {t1}");
    assert!((((t1 + r1) - (t0 + r0)) / (t0 + r0)).abs() < 1e-12);
}

fn single_ball(h0: f64, e: f64, velocity_dependent: bool) -> Engine {
    let setup = Setup {
        width_m: 0.025,
        height_m: 0.36,
        boundary: Lateral::Walls,
        gravity_m_s2: 9.81,
        particle: Surface { e_normal: e, mu: 0.0, beta: -1.0 },
        wall: Surface { e_normal: e, mu: 0.0, beta: -1.0 },
        plate: Surface { e_normal: e, mu: 0.0, beta: -1.0 },
        velocity_dependent,
        tc_s: 0.0,
        rest_speed_m_s: 1e-3,
        max_amplitude_m: 0.0,
        paranoid: true,
    };
    let r = 0.00119;
    let ball = ParticleInit {
        position_m: DVec3::new(0.0125, 0.0125, r + h0),
        velocity_m_s: DVec3::ZERO,
        angular_velocity_rad_s: DVec3::ZERO,
        radius_m: r,
        mass_kg: 1e-4,
        species: Species::Large,
    };
    Engine::new(setup, &[ball]).unwrap()
}

#[test]
fn ball_on_a_resting_plate_reaches_apex_heights_e_to_the_2k() {
    let (g, e, h0, r) = (9.81, 0.78, 0.05, 0.00119);
    let mut engine = single_ball(h0, e, false);
    // k-th bounce at t_k; speed after it v_k = e^k v0; apex at t_k + v_k/g, height e^{2k} h0.
    let v0 = (2.0 * g * h0).sqrt();
    let mut t = (2.0 * h0 / g).sqrt();
    let mut v = v0;
    let mut k = 0;
    while e * v > 1e-3 {
        v *= e;
        k += 1;
        let apex = t + v / g;
        engine.run_until(apex).unwrap();
        let z = engine.view().positions_m[0].z - r;
        let expected = e.powi(2 * k) * h0;
        assert!((z - expected).abs() < 1e-9 * h0, "bounce {k}: apex {z} vs {expected}");
        assert_eq!(engine.counts().plate, k as u64);
        t += 2.0 * v / g;
    }
    assert!(k > 20);
    // Below the rest speed, the ball leaves the plate at exactly the rest speed: apex
    // (1e-3)²/(2g) and bounces every 2·1e-3/g, forever, without stalling.
    engine.run_until(t + 1.0).unwrap();
    let resting = engine.counts().plate_resting;
    assert!(resting > 1000, "resting bounces {resting}");
    let rate = 9.81 / (2.0 * 1e-3);
    assert!((resting as f64 - rate).abs() < 0.01 * rate, "{resting} bounces in 1 s vs {rate}");
    let vz = engine.view().velocities_m_s[0].z.abs();
    assert!(vz <= 1e-3 * (1.0 + 1e-9));
}

/// A ball thrown sideways at `vx` from `h0` above a resting plate with `plate`'s friction;
/// smooth side walls and particles.
fn sliding_ball(h0: f64, vx: f64, plate: Surface) -> Engine {
    let smooth = Surface { e_normal: 0.78, mu: 0.0, beta: -1.0 };
    let setup = Setup {
        width_m: 0.025,
        height_m: 0.36,
        boundary: Lateral::Walls,
        gravity_m_s2: 9.81,
        particle: smooth,
        wall: smooth,
        plate,
        velocity_dependent: false,
        tc_s: 0.0,
        rest_speed_m_s: 1e-3,
        max_amplitude_m: 0.0,
        paranoid: true,
    };
    let r = 0.00119;
    let ball = ParticleInit {
        position_m: DVec3::new(0.0125, 0.0125, r + h0),
        velocity_m_s: DVec3::new(vx, 0.0, 0.0),
        angular_velocity_rad_s: DVec3::ZERO,
        radius_m: r,
        mass_kg: 1e-4,
        species: Species::Large,
    };
    Engine::new(setup, &[ball]).unwrap()
}

#[test]
fn the_plate_uses_its_own_friction() {
    // Dropped from 5 cm (v_n = 0.99 m/s) with v_x = 0.05 m/s and no spin: the contact point slips
    // at g_t = v_x. Rough plate (μ 0.3, β 0.9): sticking needs m q/(1+q)(1+β) v_x = m (2/7)(1.9)
    // (0.05) = 0.0271 m, below μ J_n = 0.3 (1.78)(0.99) m = 0.53 m, so it sticks and
    // v_x' = v_x (1 − 3.8/7) = 0.022857 m/s. A smooth plate (μ 0) leaves v_x alone.
    let (g, h0, vx): (f64, f64, f64) = (9.81, 0.05, 0.05);
    let t = (2.0 * h0 / g).sqrt() * 1.01;
    let mut rough = sliding_ball(h0, vx, Surface { e_normal: 0.78, mu: 0.3, beta: 0.9 });
    let mut smooth = sliding_ball(h0, vx, Surface { e_normal: 0.78, mu: 0.0, beta: -1.0 });
    rough.run_until(t).unwrap();
    smooth.run_until(t).unwrap();
    assert_eq!((rough.counts().plate, smooth.counts().plate), (1, 1));
    let expected = vx * (1.0 - 2.0 / 7.0 * 1.9);
    let v_rough = rough.view().velocities_m_s[0];
    assert!((v_rough.x - expected).abs() < 1e-12, "rough plate: v_x {} vs {expected}", v_rough.x);
    assert!((smooth.view().velocities_m_s[0].x - vx).abs() < 1e-15);
    // the normal rule is the same: e = 0.78 on both
    assert!((v_rough.z - smooth.view().velocities_m_s[0].z).abs() < 1e-12);
}

#[test]
fn velocity_dependent_restitution_bounces_higher_than_constant_e() {
    // With Bizon's e(v) ≥ e, every apex is at least the constant-e apex.
    let (g, h0) = (9.81, 0.0005);
    let mut constant = single_ball(h0, 0.78, false);
    let mut bizon = single_ball(h0, 0.78, true);
    let t = (2.0 * h0 / g).sqrt() * 1.001;
    constant.run_until(t).unwrap();
    bizon.run_until(t).unwrap();
    assert!(bizon.view().velocities_m_s[0].z > constant.view().velocities_m_s[0].z);
}

fn typical(frequency: f64, gamma: f64) -> Engine {
    let text = format!(
        "seed = 2\n[sample]\nd_small_mm = 1.19\nlayers_large = 1.0\nlayers_small = 1.0\n[engine]\nparanoid = true\n\
         [[stage]]\nname = \"shake\"\nfrequency_hz = {frequency}\ngamma = {gamma}\ncycles = 100\n"
    );
    let (_, v) = RunConfig::parse(&text).unwrap();
    let mut engine = build_engine(&v).unwrap();
    let omega = 2.0 * std::f64::consts::PI * frequency;
    engine
        .set_drive(Drive { amplitude_m: gamma * 9.81 / (omega * omega), frequency_hz: frequency, origin_s: 0.0 })
        .unwrap();
    engine
}

#[test]
fn no_overlap_in_the_typical_sample_at_15_hz_gamma_4_5() {
    let mut engine = typical(15.0, 4.5);
    engine.run_until(1.0).unwrap();
    engine.check_all_overlaps().unwrap();
    assert!(engine.counts().plate > 1000 && engine.counts().wall > 1000 && engine.counts().pair > 100_000);
}

#[test]
fn no_overlap_in_the_typical_sample_at_80_hz_gamma_20() {
    let mut engine = typical(80.0, 20.0);
    engine.run_until(0.4).unwrap();
    engine.check_all_overlaps().unwrap();
    assert!(engine.counts().plate > 1000 && engine.counts().pair > 100_000);
}

#[test]
fn same_seed_same_trajectory_bit_for_bit() {
    let mut a = typical(15.0, 4.5);
    let mut b = typical(15.0, 4.5);
    a.run_until(0.2).unwrap();
    b.run_until(0.2).unwrap();
    assert_eq!(a.counts(), b.counts());
    let (va, vb) = (a.view().positions_m.to_vec(), b.view().positions_m.to_vec());
    assert!(va.iter().zip(&vb).all(|(p, q)| p.to_array().map(f64::to_bits) == q.to_array().map(f64::to_bits)));
}
