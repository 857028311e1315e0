//! Every observer on synthetic states whose answer is known by hand, and the observer specs.

use std::f64::consts::PI;

use glam::DVec3;
use granseg_observables::profiles::Component;
use granseg_observables::spec::BuildContext;
use granseg_observables::{
    Datasets, FlowField, HeightRule, Msd, ObserverSpec, OwnedState, Profiles, SegregationSeries, SidewallConvection,
    centres_of_mass_m, segregation_state, weighted_temperature_ratio,
};
use granseg_physics::{Observer, Sampling, Species};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

const D_L: f64 = 2.38e-3;
const M_L: f64 = 5.9e-5;
const G: f64 = 9.81;
const EVERY: Sampling = Sampling::Interval { interval_s: 1e-3 };

/// A 10 d_L × 10 d_L × 100 d_L tube with walls, gravity, floor at z = 0.
fn tube() -> OwnedState {
    OwnedState::empty(10.0 * D_L, 10.0 * D_L, 100.0 * D_L, false, G, D_L, M_L)
}

fn large(s: &mut OwnedState, r: DVec3, v: DVec3) {
    s.push(Species::Large, 0.5 * D_L, M_L, r, v);
}

fn small(s: &mut OwnedState, r: DVec3, v: DVec3) {
    s.push(Species::Small, 0.25 * D_L, M_L / 8.0, r, v);
}

fn close(got: f64, expected: f64, rel: f64, what: &str) {
    assert!((got - expected).abs() <= rel * expected.abs().max(1e-300), "{what}: got {got}, expected {expected}");
}

/// Seeded uniform numbers in [0, 1) and standard normal deviates, reproducible from the seed.
struct Uniform(Xoshiro256PlusPlus);
impl Uniform {
    fn new(seed: u64) -> Uniform {
        Uniform(Xoshiro256PlusPlus::seed_from_u64(seed))
    }
    fn next(&mut self) -> f64 {
        self.0.random()
    }
    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.0)
    }
}

// ---------------------------------------------------------------- profiles

#[test]
fn lattice_with_set_velocities_gives_hand_computed_temperatures() {
    // Eight large particles in the bin [1.0, 1.1) d_L with v = (±a, ±b, c ± w): bin mean
    // (0, 0, c), so T_x = m a², T_y = m b², T_z = m w² (per degree of freedom).
    let (a, b, c, w) = (0.3, 0.1, -0.5, 0.2);
    let mut s = tube();
    let mut k = 0;
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let r = DVec3::new((1.0 + k as f64) * D_L, 5.0 * D_L, 1.05 * D_L);
                large(&mut s, r, DVec3::new(sx * a, sy * b, c + sz * w));
                k += 1;
            }
        }
    }
    let mut p = Profiles::with_default_bins(D_L, 10.0 * D_L, EVERY).unwrap();
    p.observe(&s.view());
    p.observe(&s.view());
    let r = p.result();
    let unit = M_L * G * D_L;
    let bin = 10;
    close(r.heights_m[bin], 1.05 * D_L, 1e-12, "bin centre");
    let expect = [
        (Component::Total, M_L * (a * a + b * b + w * w) / 3.0),
        (Component::Horizontal, M_L * (a * a + b * b) / 2.0),
        (Component::Vertical, M_L * w * w),
    ];
    for (component, t) in expect {
        let got = r.temperature_scaled(Species::Large, component)[bin];
        close(got, t / unit, 1e-9, &format!("{component:?}"));
    }
    // n: 8 particles per sample in a bin 0.1 d_L wide = 80 per d_L; empty bins have n = 0 and
    // missing T; the small species is absent everywhere.
    close(r.density_per_d_large[0][bin], 80.0, 1e-12, "n_L");
    assert_eq!(r.density_per_d_large[0][bin + 1], 0.0);
    assert!(r.temperature_scaled(Species::Large, Component::Total)[bin + 1].is_nan());
    assert!(r.temperature_j[1][0].iter().all(|t| t.is_nan()));
    assert_eq!(r.samples, 2);
}

#[test]
fn density_integrates_to_the_particle_count_and_sparse_bins_are_missing() {
    let mut p = Profiles::with_default_bins(D_L, 20.0 * D_L, EVERY).unwrap();
    let mut u = Uniform::new(7);
    for sample in 0..20 {
        let mut s = tube();
        for _ in 0..30 {
            let r = DVec3::new(5.0 * D_L, 5.0 * D_L, (0.5 + 9.0 * u.next()) * D_L);
            large(&mut s, r, DVec3::new(u.normal(), u.normal(), u.normal()));
        }
        // One small particle at 15.05 d_L in one sample of 20: 0.05 per sample in a 0.1 d_L
        // bin is 0.5 per d_L < 1, so its T is missing although it is non-zero.
        if sample == 0 {
            small(&mut s, DVec3::new(5.0 * D_L, 5.0 * D_L, 15.05 * D_L), DVec3::new(1.0, 0.0, 0.0));
        }
        // Ten small particles per sample at 18.05 d_L: 100 per d_L, T defined.
        for k in 0..10 {
            let v = if k % 2 == 0 { 1.0 } else { -1.0 };
            small(&mut s, DVec3::new((k as f64 + 0.5) * D_L, 5.0 * D_L, 18.05 * D_L), DVec3::new(v, 0.0, 0.0));
        }
        p.observe(&s.view());
    }
    let r = p.result();
    let width_d = r.bin_width_m / D_L;
    let total_large: f64 = r.density_per_d_large[0].iter().map(|n| n * width_d).sum();
    close(total_large, 30.0, 1e-12, "Σ n_L Δz");
    let total_small: f64 = r.density_per_d_large[1].iter().map(|n| n * width_d).sum();
    close(total_small, 10.05, 1e-12, "Σ n_S Δz");
    close(r.density_per_d_large[1][150], 0.5, 1e-12, "sparse bin n");
    assert!(r.temperature_j[1][0][150].is_nan(), "sparse bin must be missing, not zero");
    // m_S v²: T_x = m_S, T_y = T_z = 0 → T_h = m_S/2, T = m_S/3.
    close(r.temperature_j[1][Component::Horizontal as usize][180], M_L / 16.0, 1e-12, "T_h small");
    close(r.temperature_j[1][Component::Total as usize][180], M_L / 24.0, 1e-12, "T small");
    assert_eq!(r.outside, 0);
}

#[test]
fn uniform_maxwellian_gas_has_its_temperature_in_every_bin() {
    // Gaussian velocities of variance T/m per component, uniform in height: every bin's T is T
    // within sampling error (≈ 3 % per bin for ≈ 4000 particle-samples per bin).
    let t_set = 2.0 * M_L * G * D_L;
    let sd = (t_set / M_L).sqrt();
    let mut p = Profiles::new(D_L, 10.0 * D_L, EVERY).unwrap();
    let mut u = Uniform::new(11);
    for _ in 0..40 {
        let mut s = tube();
        for _ in 0..1000 {
            let r = DVec3::new(5.0 * D_L, 5.0 * D_L, 10.0 * D_L * u.next());
            large(&mut s, r, sd * DVec3::new(u.normal(), u.normal(), u.normal() + 3.0));
        }
        p.observe(&s.view());
    }
    let r = p.result();
    for c in Component::ALL {
        for (b, t) in r.temperature_scaled(Species::Large, c).iter().enumerate() {
            close(*t, 2.0, 0.08, &format!("{c:?} bin {b}"));
        }
    }
}

#[test]
fn weighted_temperature_ratio_is_eq_6() {
    // Bin A (1.05 d_L): 3 large with T_L/T_S = 2; bin B (2.05 d_L): 1 large with T_L/T_S = 4.
    // Eq. 6 with n_L normalised: (3·2 + 1·4)/4 = 2.5, horizontal and vertical alike.
    let mut s = tube();
    let put = |s: &mut OwnedState, z: f64, n_large: usize, ratio: f64| {
        // Small: ±1 m/s in each direction, T_S = m_S; large: ±v with m_L v² = ratio m_S.
        let v_l = (ratio / 8.0).sqrt(); // m_L v_l² = ratio · m_S, m_S = m_L/8
        // Two small per large (signs alternating), so every bin has n_S ≥ 1/d_L.
        for k in 0..2 * n_large {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            small(s, DVec3::new((0.5 + k as f64) * D_L, 2.0 * D_L, z), DVec3::splat(sign));
        }
        for k in 0..n_large {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            large(s, DVec3::new((0.5 + k as f64) * D_L, 7.0 * D_L, z), DVec3::splat(sign * v_l));
        }
    };
    put(&mut s, 1.05 * D_L, 3, 2.0);
    put(&mut s, 2.05 * D_L, 1, 4.0);
    // Bin A has an odd number of large, so its mean velocity is not 0: make it symmetric by a
    // second sample with the velocities reversed.
    let mut reversed = s.clone();
    for v in &mut reversed.velocities_m_s {
        *v = -*v;
    }
    let mut p = Profiles::with_default_bins(D_L, 5.0 * D_L, EVERY).unwrap();
    p.observe(&s.view());
    p.observe(&reversed.view());
    let r = p.result();
    for c in [Component::Horizontal, Component::Vertical, Component::Total] {
        let w = weighted_temperature_ratio(&r, c);
        close(w.ratio, 2.5, 1e-9, &format!("{c:?}"));
        close(w.weight_used, 1.0, 1e-12, "weight used");
    }
}

// ---------------------------------------------------------------- segregation

#[test]
fn particles_placed_top_or_bottom_are_classified_by_the_height_rule() {
    // Plate at z = 0 (base), floor 0.5 d_L lower. Small particles all at 2 d_L above the base.
    let mut s = tube();
    s.plate.z_m = 0.0;
    s.container.floor_m = -0.5 * D_L;
    for k in 0..4 {
        small(&mut s, DVec3::new((1.0 + k as f64) * D_L, 2.0 * D_L, 2.0 * D_L), DVec3::ZERO);
    }
    let check = |z_large_d: &[f64], n_top: usize, n_bottom: usize, p: f64| {
        let mut st = s.clone();
        for (k, z) in z_large_d.iter().enumerate() {
            large(&mut st, DVec3::new((1.0 + k as f64) * D_L, 6.0 * D_L, z * D_L), DVec3::ZERO);
        }
        let got = segregation_state(&st.view(), &HeightRule::default());
        assert_eq!((got.n_top, got.n_bottom), (n_top, n_bottom), "{z_large_d:?}");
        assert_eq!(got.n_large, z_large_d.len());
        if p.is_nan() {
            assert!(got.p.is_nan());
        } else {
            close(got.p, p, 1e-12, "p");
        }
    };
    // bottom: < 0.7 d_L above the base; top: > 2.0 + 0.3 d_L.
    check(&[0.5, 0.69, 0.71, 2.29, 2.31], 1, 2, 1.0 / 3.0);
    check(&[2.5, 3.0, 4.0], 3, 0, 1.0);
    check(&[0.5, 0.6], 0, 2, 0.0);
    check(&[1.0, 2.0], 0, 0, f64::NAN);
}

#[test]
fn centres_of_mass_are_heights_above_the_floor() {
    let mut s = tube();
    s.container.floor_m = -D_L;
    large(&mut s, DVec3::new(D_L, D_L, 1.0 * D_L), DVec3::ZERO);
    large(&mut s, DVec3::new(2.0 * D_L, D_L, 3.0 * D_L), DVec3::ZERO);
    small(&mut s, DVec3::new(D_L, 3.0 * D_L, 0.0), DVec3::ZERO);
    let [l, sm] = centres_of_mass_m(&s.view());
    close(l, 3.0 * D_L, 1e-12, "large");
    close(sm, 1.0 * D_L, 1e-12, "small");
}

#[test]
fn segregation_series_records_one_state_per_sample() {
    let mut series = SegregationSeries::new(HeightRule::default(), EVERY).unwrap();
    let mut s = tube();
    small(&mut s, DVec3::new(D_L, D_L, 1.0 * D_L), DVec3::ZERO);
    large(&mut s, DVec3::new(3.0 * D_L, D_L, 0.5 * D_L), DVec3::ZERO);
    // Small mean 1.0 d_L: large at 0.5 (bottom), 1.0 (neither), 2.0 d_L (top, > 1.3 d_L).
    for (k, z) in [0.5, 1.0, 2.0].iter().enumerate() {
        s.time_s = k as f64 * 0.1;
        s.positions_m[1].z = z * D_L;
        series.observe(&s.view());
    }
    let p: Vec<(usize, usize)> = series.states().iter().map(|x| (x.n_top, x.n_bottom)).collect();
    assert_eq!(p, [(0, 1), (0, 0), (1, 0)]);
    let data = series.datasets("seg");
    let times = data.iter().find(|d| d.name == "seg/time").unwrap();
    assert_eq!(times.f64s().unwrap(), [0.0, 0.1, 0.2]);
}

// ---------------------------------------------------------------- convection

#[test]
fn sidewall_layer_mean_vertical_velocity() {
    // Layer width 0.5 d_L (surface-to-wall gap). Near walls: large touching x = 0 with v_z = −1,
    // large with gap 0.4 d_L at y = l_y with v_z = −3, small touching y = 0 with v_z = +2.
    // Excluded: large with gap 0.6 d_L (v_z = 100), small in the bulk (v_z = 100).
    let mut s = tube();
    let l = 10.0 * D_L;
    large(&mut s, DVec3::new(0.5 * D_L, 5.0 * D_L, D_L), DVec3::new(0.0, 0.0, -1.0));
    large(&mut s, DVec3::new(5.0 * D_L, l - 0.9 * D_L, D_L), DVec3::new(0.0, 0.0, -3.0));
    large(&mut s, DVec3::new(l - 1.1 * D_L, 5.0 * D_L, D_L), DVec3::new(0.0, 0.0, 100.0));
    small(&mut s, DVec3::new(5.0 * D_L, 0.25 * D_L, D_L), DVec3::new(0.0, 0.0, 2.0));
    small(&mut s, DVec3::new(5.0 * D_L, 5.0 * D_L, D_L), DVec3::new(0.0, 0.0, 100.0));
    let mut c = SidewallConvection::new(0.5 * D_L, EVERY).unwrap();
    c.observe(&s.view());
    c.observe(&s.view());
    let mut periodic = s.clone();
    periodic.container.periodic_lateral = true;
    c.observe(&periodic.view());
    let [v_l, v_s] = c.mean_vertical_velocity_m_s();
    close(v_l, -2.0, 1e-12, "large");
    close(v_s, 2.0, 1e-12, "small");
    assert_eq!(c.counts(), [4, 2]);
    assert_eq!(c.samples(), (2, 1), "the periodic sample is skipped");
}

#[test]
fn flow_field_means_per_cell_by_hand() {
    // cells of 2 d_L up to 6 d_L in a 10 d_L wide tube: 5 columns, 3 rows.
    // Two large in cell (x 0, z 0) with (v_x, v_z) = (1, −2) and (3, −4): mean (2, −3);
    // one small in (x 4, z 2) at y in column 1 with (v_y, v_z) = (5, 6);
    // one large above the range (z = 7 d_L): outside.
    let mut s = tube();
    large(&mut s, DVec3::new(0.5 * D_L, 1.0 * D_L, 0.5 * D_L), DVec3::new(1.0, 0.0, -2.0));
    large(&mut s, DVec3::new(1.5 * D_L, 9.0 * D_L, 1.5 * D_L), DVec3::new(3.0, 7.0, -4.0));
    small(&mut s, DVec3::new(9.0 * D_L, 3.0 * D_L, 5.0 * D_L), DVec3::new(0.0, 5.0, 6.0));
    large(&mut s, DVec3::new(5.0 * D_L, 5.0 * D_L, 7.0 * D_L), DVec3::new(0.0, 0.0, 100.0));
    let mut f = FlowField::new(2.0 * D_L, 6.0 * D_L, EVERY).unwrap();
    f.observe(&s.view());
    f.observe(&s.view());
    assert_eq!(f.columns(), [5, 5]);
    assert_eq!(f.rows(), 3);
    assert_eq!(f.samples(), (2, 2));
    let (u, w) = f.mean_xz(0).unwrap();
    close(u[0], 2.0, 1e-12, "large v_x in (x 0, z 0)");
    close(w[0], -3.0, 1e-12, "large v_z in (x 0, z 0)");
    assert_eq!(f.counts_xz(0).unwrap()[0], 4);
    assert!(u[1].is_nan() && w[14].is_nan(), "empty cells are NaN");
    let (u, w) = f.mean_xz(1).unwrap();
    // row 2, column 4: index 2·5 + 4
    close(w[14], 6.0, 1e-12, "small v_z");
    close(u[14], 0.0, 1e-12, "small v_x");
    let (v, w) = f.mean_yz(1).unwrap();
    close(v[2 * 5 + 1], 5.0, 1e-12, "small v_y in (y 1, z 2)");
    close(w[2 * 5 + 1], 6.0, 1e-12, "small v_z in the y–z plane");
    // the large pair splits over y columns 0 and 4 in the y–z plane
    let (v, _) = f.mean_yz(0).unwrap();
    close(v[0], 0.0, 1e-12, "large v_y in (y 0, z 0)");
    close(v[4], 7.0, 1e-12, "large v_y in (y 4, z 0)");
    // datasets carry the shape (rows × columns) and NaN where empty
    let data = f.datasets("flow");
    let vz = data.iter().find(|d| d.name == "flow/xz/vz_large").unwrap();
    assert_eq!(vz.shape(), [3, 5]);
    assert_eq!(vz.units, "m/s");
    // a saved state restores to the same datasets
    let mut g = FlowField::new(2.0 * D_L, 6.0 * D_L, EVERY).unwrap();
    g.restore_state(&f.save_state().unwrap()).unwrap();
    assert_eq!(format!("{:?}", g.datasets("flow")), format!("{:?}", data));
}

#[test]
fn flow_field_vertical_transport_by_distance_to_the_sides_by_hand() {
    // cells of 2 d_L in a 10 d_L × 10 d_L tube: zones of the distance to the nearest side
    // [0, 2), [2, 4), [4, 5] d_L with areas 100 − 36 = 64, 36 − 4 = 32 and 4 d_L².
    // Zone 0: large at distances 0.5 and 1.0 d_L (v_z −2, −4) and a small at 1.0 (v_z 6);
    // zone 1: a large at 3 d_L (x = 3) with v_z 0.5; zone 2: a large in the centre with v_z 1.5.
    let mut s = tube();
    large(&mut s, DVec3::new(0.5 * D_L, 5.0 * D_L, 0.5 * D_L), DVec3::new(0.0, 0.0, -2.0));
    large(&mut s, DVec3::new(5.0 * D_L, 9.0 * D_L, 1.5 * D_L), DVec3::new(0.0, 0.0, -4.0));
    small(&mut s, DVec3::new(9.0 * D_L, 3.0 * D_L, 5.0 * D_L), DVec3::new(0.0, 0.0, 6.0));
    large(&mut s, DVec3::new(3.0 * D_L, 5.0 * D_L, 1.0 * D_L), DVec3::new(0.0, 0.0, 0.5));
    large(&mut s, DVec3::new(5.0 * D_L, 5.0 * D_L, 1.0 * D_L), DVec3::new(0.0, 0.0, 1.5));
    // above the range: in no zone
    large(&mut s, DVec3::new(5.0 * D_L, 5.0 * D_L, 7.0 * D_L), DVec3::new(0.0, 0.0, 100.0));
    let mut f = FlowField::new(2.0 * D_L, 6.0 * D_L, EVERY).unwrap();
    for _ in 0..4 {
        f.observe(&s.view());
    }
    assert_eq!(f.zones(), 3);
    // transport: Σ v_z per sample (the same state four times)
    let t = f.zone_transport(0).unwrap();
    for (got, expected, what) in [(t[0], -6.0, "zone 0"), (t[1], 0.5, "zone 1"), (t[2], 1.5, "zone 2")] {
        close(got, expected, 1e-12, what);
    }
    close(f.zone_transport(1).unwrap()[0], 6.0, 1e-12, "small, zone 0");
    close(f.zone_mean_vz(0).unwrap()[0], -3.0, 1e-12, "large mean v_z, zone 0");
    assert_eq!(f.zone_counts(0).unwrap(), &[8, 4, 4]);
    assert!(f.zone_mean_vz(1).unwrap()[2].is_nan(), "no small particle in the centre");
    let data = f.datasets("flow");
    let area = data.iter().find(|d| d.name == "flow/zones/area").unwrap();
    for (got, expected) in area.f64s().unwrap().iter().zip([64.0, 32.0, 4.0]) {
        close(*got, expected * D_L * D_L, 1e-12, "zone area");
    }
    let edges = data.iter().find(|d| d.name == "flow/zones/wall_distance").unwrap();
    close(edges.f64s().unwrap()[2], 4.0 * D_L, 1e-12, "lower edge of the centre zone");
    let mut g = FlowField::new(2.0 * D_L, 6.0 * D_L, EVERY).unwrap();
    g.restore_state(&f.save_state().unwrap()).unwrap();
    assert_eq!(format!("{:?}", g.datasets("flow")), format!("{:?}", data));
}

// ---------------------------------------------------------------- MSD

#[test]
fn ballistic_particle_across_periodic_boundaries() {
    // One large particle flying at v through a periodic box (positions wrapped, images counted),
    // one small at rest: MSD_L(τ) = |v|² τ², horizontal (v_x² + v_y²) τ², MSD_S = 0.
    let dt = 1e-3;
    let v = DVec3::new(0.7, -0.4, 0.2);
    let mut s = OwnedState::empty(5.0 * D_L, 5.0 * D_L, 5.0 * D_L, true, 0.0, D_L, M_L);
    s.container.periodic_z = true;
    large(&mut s, DVec3::splat(D_L), v);
    small(&mut s, DVec3::splat(3.0 * D_L), DVec3::ZERO);
    let mut msd = Msd::new(8, 2, 6, Sampling::Interval { interval_s: dt }).unwrap();
    let box_m = DVec3::new(s.container.lx_m, s.container.ly_m, s.container.lz_m);
    let start = s.positions_m[0];
    let mut crossed = false;
    for n in 0..400 {
        let t = n as f64 * dt;
        let unwrapped = start + v * t;
        let images = (unwrapped / box_m).floor();
        crossed |= images != DVec3::ZERO;
        s.time_s = t;
        s.positions_m[0] = unwrapped - images * box_m;
        s.images[0] = [images.x as i32, images.y as i32, images.z as i32];
        msd.observe(&s.view());
    }
    assert!(crossed, "the test must cross a boundary");
    let r = msd.result();
    // Lag grid: 1..8, then 10, 12, 14, 16, then 20, 24, 28, 32, … (log-spaced).
    assert_eq!(&r.lag_samples[..12], &[1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 14, 16]);
    assert_eq!(*r.lag_samples.last().unwrap(), 8 * 32);
    for (k, lag) in r.lag_samples.iter().enumerate() {
        let tau = *lag as f64 * dt;
        close(r.lag_time_s[k], tau, 1e-9, "lag time");
        close(r.total_m2[0][k], v.length_squared() * tau * tau, 1e-9, "total");
        close(r.horizontal_m2[0][k], (v.x * v.x + v.y * v.y) * tau * tau, 1e-9, "horizontal");
        assert_eq!(r.total_m2[1][k], 0.0);
    }
}

#[test]
fn oscillating_particle_returns_at_full_periods() {
    // z = A sin(2π t/P) sampled 8 times per period: MSD at lag P is 0 and at lag P/2 is the
    // average of (2A sin φ)² over the phases φ = 2πk/8, i.e. 2A².
    let dt = 1e-3;
    let amp = 0.3 * D_L;
    let mut s = tube();
    large(&mut s, DVec3::new(5.0 * D_L, 5.0 * D_L, 5.0 * D_L), DVec3::ZERO);
    let mut msd = Msd::new(16, 2, 3, Sampling::Interval { interval_s: dt }).unwrap();
    for n in 0..200 {
        s.time_s = n as f64 * dt;
        s.positions_m[0].z = 5.0 * D_L + amp * (2.0 * PI * n as f64 / 8.0).sin();
        msd.observe(&s.view());
    }
    let r = msd.result();
    let at = |lag: u64| r.total_m2[0][r.lag_samples.iter().position(|l| *l == lag).unwrap()];
    assert!(at(8) < 1e-20 && at(16) < 1e-20);
    close(at(4), 2.0 * amp * amp, 1e-9, "half period");
}

// ---------------------------------------------------------------- specs

#[derive(serde::Deserialize)]
struct Config {
    observer: Vec<ObserverSpec>,
}

fn ctx() -> BuildContext {
    BuildContext { d_large_m: D_L, frequency_hz: Some(15.0), container_height_m: 0.36, stage_duration_s: Some(0.4) }
}

fn check_spec(toml_text: &str, expected: Result<Sampling, &[&str]>) {
    let parsed: Result<Config, _> = toml::from_str(toml_text);
    let built = parsed.map_err(|e| e.to_string()).and_then(|c| c.observer[0].build(&ctx()).map_err(|e| e.to_string()));
    match (built, expected) {
        (Ok(o), Ok(sampling)) => assert_eq!(o.sampling(), sampling, "{toml_text}"),
        (Err(e), Err(words)) => {
            for w in words {
                assert!(e.contains(w), "error {e:?} should mention {w:?}");
            }
        }
        (got, want) => panic!("{toml_text}: got {got:?}, expected {want:?}"),
    }
}

#[test]
fn observer_specs_build_or_name_the_bad_field() {
    let phase = Sampling::PlatePhase { phase_rad: PI / 2.0, every_cycles: 3 };
    check_spec("[[observer]]\nkind = \"profiles\"\nphase_deg = 90.0\nevery_cycles = 3", Ok(phase));
    check_spec(
        "[[observer]]\nkind = \"sidewall_convection\"\nsamples_per_cycle = 20",
        Ok(Sampling::Interval { interval_s: 1.0 / 300.0 }),
    );
    check_spec("[[observer]]\nkind = \"msd\"\ninterval_s = 0.5", Ok(Sampling::Interval { interval_s: 0.5 }));
    check_spec(
        "[[observer]]\nkind = \"segregation\"\ninterval_s = 1.0\nbottom_within_d_large = 0.7",
        Ok(Sampling::Interval { interval_s: 1.0 }),
    );
    check_spec(
        "[[observer]]\nkind = \"phase_profiles\"\nphases = 30",
        Ok(Sampling::Interval { interval_s: 1.0 / 450.0 }),
    );
    check_spec("[[observer]]\nkind = \"phase_profiles\"\nphases = 1", Err(&["phases", "1"]));
    check_spec("[[observer]]\nkind = \"segregation\"\nat_stop_ends = true", Ok(Sampling::StageEnds));
    check_spec(
        "[[observer]]\nkind = \"segregation\"\nat_stop_ends = true\ninterval_s = 1.0",
        Err(&["at_stop_ends", "interval_s"]),
    );
    check_spec("[[observer]]\nkind = \"phase_profiles\"\nphase_deg = 90.0", Err(&["phase_deg"]));
    check_spec("[[observer]]\nkind = \"profiles\"\nphase_deg = 400.0", Err(&["phase_deg", "400"]));
    check_spec(
        "[[observer]]\nkind = \"profiles\"\ninterval_s = 0.1\nbin_width_d_large = -1.0",
        Err(&["bin_width_d_large", "-1"]),
    );
    check_spec("[[observer]]\nkind = \"msd\"\ninterval_s = 0.1\nbase = 1", Err(&["base", "1"]));
    check_spec("[[observer]]\nkind = \"msd\"\ninterval_s = 0.1\nbin_wdth = 1", Err(&["bin_wdth"]));
    check_spec("[[observer]]\nkind = \"msd\"\ninterval_s = 0.1\nphase_deg = 3.0", Err(&["exactly one"]));
    check_spec("[[observer]]\nkind = \"pressure\"\ninterval_s = 0.1", Err(&["pressure"]));
    check_spec(
        "[[observer]]\nkind = \"segregation\"\ninterval_s = 1.0\ntop_above_small_d_large = -0.3",
        Err(&["top_above_small_d_large", "-0.3"]),
    );
    check_spec(
        "[[observer]]\nkind = \"movie\"\nstages = [\"measure\"]",
        Ok(Sampling::Interval { interval_s: 1.0 / 1077.0 }),
    );
    // the context's stage: 0.4 s at 15 Hz, 6 cycles
    check_spec("[[observer]]\nkind = \"movie\"\nstages = [\"m\"]\ncycles = 7", Err(&["cycles", "7"]));
    check_spec("[[observer]]\nkind = \"movie\"", Err(&["stages", "exactly one"]));
    check_spec("[[observer]]\nkind = \"movie\"\nstages = [\"a\", \"b\"]", Err(&["stages", "exactly one"]));
    check_spec("[[observer]]\nkind = \"movie\"\nstages = [\"m\"]\nfps = 0.0", Err(&["fps", "0"]));
    check_spec("[[observer]]\nkind = \"movie\"\nstages = [\"m\"]\nmemory = 11", Err(&["memory", "11"]));
    // 6 cycles at 15 Hz and 1e6 fps: 4e5 frames, above the 20000 of a movie
    check_spec("[[observer]]\nkind = \"movie\"\nstages = [\"m\"]\nfps = 1e6", Err(&["cycles", "6"]));
    check_spec(
        "[[observer]]\nkind = \"movie\"\nstages = [\"m\"]\nsearch_range_small_radii = 5.0",
        Err(&["search_range_small_radii", "5"]),
    );
    // a wall layer of the whole bed is not one: at most 5 d_L, as the message says
    assert_eq!(granseg_observables::frames::MAX_MOVIE_LAYER_WIDTH_D_LARGE, 5.0);
    check_spec(
        "[[observer]]\nkind = \"movie\"\nstages = [\"m\"]\nlayer_width_d_large = 5.5",
        Err(&["layer_width_d_large", "5.5", "in [0, 5]"]),
    );
    check_spec(
        "[[observer]]\nkind = \"movie\"\nstages = [\"m\"]\nlayer_width_d_large = -0.1",
        Err(&["layer_width_d_large", "-0.1"]),
    );
    check_spec(
        "[[observer]]\nkind = \"movie\"\nstages = [\"m\"]\nlayer_width_d_large = 5.0",
        Ok(Sampling::Interval { interval_s: 1.0 / 1077.0 }),
    );
}

#[test]
fn movie_observer_films_the_last_cycles_of_its_stage_and_leaves_the_run_as_it_is() {
    // two shaking stages; the movie records the last 2 of the first one's 3 cycles at 1077 fps:
    // its frames lie in that window, and the run's trajectory is bitwise that of the same run
    // without a camera (the frames do not synchronise the particles)
    let run_text = r#"
seed = 3
[sample]
d_small_mm = 1.19
layers_large = 0.25
layers_small = 0.25
[container]
lateral = "walls"
[[stage]]
name = "measure"
frequency_hz = 15.0
gamma = 3.0
cycles = 3
[[stage]]
name = "after"
frequency_hz = 15.0
gamma = 3.0
cycles = 1
"#;
    let text = format!("{run_text}[[observer]]\nkind = \"movie\"\ncycles = 2\nstages = [\"measure\"]\n");
    let (config, validated) = granseg_physics::RunConfig::parse(&text).unwrap();
    let mut built = granseg_observables::spec::build_all(&config.observers, &validated).unwrap();
    assert!(built[0].film().unwrap().recorder().frames().is_empty());
    let out = {
        let mut refs: Vec<&mut dyn granseg_physics::Observer> = built.iter_mut().map(|o| o as _).collect();
        granseg_physics::run(&validated, &mut refs, &mut |_| {}).unwrap()
    };
    let (_, bare) = granseg_physics::RunConfig::parse(run_text).unwrap();
    let unfilmed = granseg_physics::run(&bare, &mut [], &mut |_| {}).unwrap();
    assert_eq!(out.final_state.positions_m, unfilmed.final_state.positions_m);
    assert_eq!(out.final_state.velocities_m_s, unfilmed.final_state.velocities_m_s);
    assert_eq!(out.counts, unfilmed.counts);
    let film = built[0].film().unwrap();
    assert_eq!(film.stage(), "measure");
    assert_eq!((film.fps(), film.cycles(), film.memory), (1077.0, 2.0, 5));
    let frames = film.recorder().frames();
    let (start, end) = (out.stages[0].start_s, out.stages[0].end_s);
    assert!((frames.len() as f64 - 2.0 / 15.0 * 1077.0).abs() <= 1.0, "{} frames", frames.len());
    assert!(frames[0].time_s >= end - 2.0 / 15.0 - 1e-9 && frames[0].time_s > start);
    assert!(frames.last().unwrap().time_s <= end + 1e-9);
    assert!(frames.windows(2).all(|w| (w[1].time_s - w[0].time_s - 1.0 / 1077.0).abs() < 1e-9));
    assert_eq!(frames[0].positions_m.len(), out.final_state.positions_m.len());
    // the frames survive a checkpoint
    let bytes = granseg_physics::Observer::save_state(&built[0]).unwrap();
    let mut again = granseg_observables::spec::build_all(&config.observers, &validated).unwrap();
    granseg_physics::Observer::restore_state(&mut again[0], &bytes).unwrap();
    assert_eq!(again[0].film().unwrap().recorder().frames(), frames);
    // more cycles than the stage has are refused, naming the field
    let long = format!("{run_text}[[observer]]\nkind = \"movie\"\ncycles = 4\nstages = [\"measure\"]\n");
    let (config, validated) = granseg_physics::RunConfig::parse(&long).unwrap();
    let err = granseg_observables::spec::build_all(&config.observers, &validated).unwrap_err().to_string();
    assert!(err.contains("cycles"), "{err}");
}

#[test]
fn built_observers_report_consistent_datasets() {
    let text = "[[observer]]\nkind = \"profiles\"\nname = \"prof\"\ninterval_s = 0.1\n\
                [[observer]]\nkind = \"segregation\"\ninterval_s = 0.1\n\
                [[observer]]\nkind = \"sidewall_convection\"\ninterval_s = 0.1\n\
                [[observer]]\nkind = \"msd\"\ninterval_s = 0.1\n\
                [[observer]]\nkind = \"phase_profiles\"\nphases = 4\n\
                [[observer]]\nkind = \"flow_field\"\ninterval_s = 0.1\n";
    let config: Config = toml::from_str(text).unwrap();
    let mut s = tube();
    large(&mut s, DVec3::new(0.5 * D_L, 5.0 * D_L, 3.0 * D_L), DVec3::new(0.1, 0.0, -0.2));
    small(&mut s, DVec3::new(2.0 * D_L, 5.0 * D_L, 1.0 * D_L), DVec3::new(0.0, 0.3, 0.2));
    for spec in &config.observer {
        let mut o = spec.build(&ctx()).unwrap();
        for k in 0..5 {
            s.time_s = 0.1 * k as f64;
            o.observe(&s.view());
        }
        let data = o.results();
        assert!(!data.is_empty());
        for d in data {
            assert!(d.name.starts_with(&format!("{}/", o.name())), "{}", d.name);
            assert!(!d.units.is_empty() && !d.description.is_empty(), "{}", d.name);
        }
    }
}

// ---------------------------------------------------------------- real runs (engine)

/// Passes views on to `inner` only from `from_s` on (lets a gas equilibrate first).
struct After<O> {
    from_s: f64,
    inner: O,
}

impl<O: Observer> Observer for After<O> {
    fn sampling(&self) -> Sampling {
        self.inner.sampling()
    }
    fn observe(&mut self, view: &granseg_physics::StateView<'_>) {
        if view.time_s >= self.from_s {
            self.inner.observe(view);
        }
    }
}

/// Mean (m/3)|v|² per species over all samples (what T must equal in a gas at rest).
struct KineticTemperature {
    sum: [f64; 2],
    count: [u64; 2],
}

impl Observer for KineticTemperature {
    fn sampling(&self) -> Sampling {
        Sampling::Interval { interval_s: 0.01 }
    }
    fn observe(&mut self, view: &granseg_physics::StateView<'_>) {
        for i in 0..view.len() {
            let s = view.species[i].index();
            self.sum[s] += view.masses_kg[i] * view.velocities_m_s[i].length_squared() / 3.0;
            self.count[s] += 1;
        }
    }
}

#[test]
fn elastic_gas_in_a_periodic_box_profiles_match_its_kinetic_energy() {
    // Elastic smooth spheres (e = 1, μ = 0), no gravity: energy is conserved and the gas
    // equilibrates, so (i) Σ n Δz = N per species in every sample, (ii) the n-weighted mean of
    // T(z) equals (m/3)⟨v²⟩ up to the small per-bin mean velocities, (iii) T_L/T_S → 1 (Eq. 6).
    let text = r#"
seed = 5
[sample]
d_small_mm = 1.19
n_large = 40
n_small = 160
[container]
lateral = "periodic_box"
width_mm = 25.0
height_mm = 25.0
gravity_m_s2 = 0.0
[collisions]
e_normal = 1.0
mu = 0.0
e_normal_wall = 1.0
mu_wall = 0.0
velocity_dependent = false
[[stage]]
name = "gas"
duration_s = 3.0
"#;
    let (_, config) = granseg_physics::RunConfig::parse(text).unwrap();
    // The box's z extent is `height_m` (the config's height_mm), not its width.
    let height = config.setup.height_m;
    let d_large = config.sample.d_large_m;
    let every = Sampling::Interval { interval_s: 0.01 };
    let mut profiles = After { from_s: 1.0, inner: Profiles::new(d_large, height, every).unwrap() };
    let mut kinetic = After { from_s: 1.0, inner: KineticTemperature { sum: [0.0; 2], count: [0; 2] } };
    let mut observers: [&mut dyn Observer; 2] = [&mut profiles, &mut kinetic];
    granseg_physics::run(&config, &mut observers, &mut |_| {}).unwrap();

    let r = profiles.inner.result();
    assert!(r.samples >= 190, "{} samples", r.samples);
    assert_eq!(r.outside, 0);
    let width_d = r.bin_width_m / d_large;
    for (s, n) in [(0, 40.0), (1, 160.0)] {
        let total: f64 = r.density_per_d_large[s].iter().map(|x| x * width_d).sum();
        close(total, n, 1e-9, "Σ n Δz");
        let n_sum: f64 = r.density_per_d_large[s].iter().sum();
        let t_profile: f64 = r.density_per_d_large[s]
            .iter()
            .zip(&r.temperature_j[s][Component::Total as usize])
            .map(|(n, t)| n * t)
            .sum::<f64>()
            / n_sum;
        let k = &kinetic.inner;
        let t_kinetic = k.sum[s] / k.count[s] as f64;
        close(t_profile, t_kinetic, 0.05, &format!("species {s}: profile T vs (m/3)<v²>"));
    }
    for c in [Component::Horizontal, Component::Vertical] {
        let w = weighted_temperature_ratio(&r, c);
        close(w.ratio, 1.0, 0.2, &format!("elastic equipartition, {c:?}"));
        assert!(w.weight_used > 0.99);
    }
}

#[test]
fn sample_built_with_all_large_on_top_has_p_one() {
    // A layer of small spheres on the resting plate with a layer of large spheres just above:
    // after settling under gravity every large particle is "top" by the height rule.
    let text = r#"
seed = 1
[sample]
d_small_mm = 1.19
n_large = 1
n_small = 1
[[stage]]
name = "rest"
frequency_hz = 15.0
gamma = 0.0
cycles = 1.0
tc_s = 1e-3
"#;
    let (_, config) = granseg_physics::RunConfig::parse(text).unwrap();
    let (r_l, r_s) = (0.5 * config.sample.d_large_m, 0.5 * config.sample.d_small_m);
    let mass = |r: f64| config.sample.mass(2.0 * r);
    let width = config.setup.width_m;
    let mut particles = Vec::new();
    let mut layer = |species, r: f64, z: f64| {
        let per_row = (width / (2.0 * r * 1.05)).floor() as usize;
        let pitch = width / per_row as f64;
        for i in 0..per_row {
            for j in 0..per_row {
                particles.push(granseg_physics::ParticleInit {
                    position_m: DVec3::new((i as f64 + 0.5) * pitch, (j as f64 + 0.5) * pitch, z),
                    velocity_m_s: DVec3::ZERO,
                    angular_velocity_rad_s: DVec3::ZERO,
                    radius_m: r,
                    mass_kg: mass(r),
                    species,
                });
            }
        }
    };
    layer(Species::Small, r_s, r_s * 1.02);
    layer(Species::Large, r_l, 2.0 * r_s + r_l * 1.05);
    let mut engine = granseg_physics::Engine::new(config.setup.clone(), &particles).unwrap();
    engine.run_until(0.05).unwrap();
    let state = segregation_state(&engine.view(), &HeightRule::default());
    assert!(state.n_large > 50, "{state:?}");
    assert_eq!((state.n_top, state.n_bottom), (state.n_large, 0), "{state:?}");
    assert_eq!(state.p, 1.0);
    assert!(state.centre_of_mass_large_m > state.centre_of_mass_small_m);
}

#[test]
fn segregation_at_stop_ends_records_the_bed_at_the_end_of_every_stop() {
    // Shake, stop, shake, stop (the experiment's "stopped the shaker every 30 s", Fig. 4): one
    // state per stop stage, taken at its end, none during shaking or at the end of a shake.
    let text = r#"
seed = 3
[sample]
d_small_mm = 1.19
layers_large = 0.25
layers_small = 0.25
[[stage]]
name = "shake_00"
frequency_hz = 15.0
gamma = 3.0
cycles = 3
[[stage]]
name = "stop_00"
kind = "stop"
[[stage]]
name = "shake_01"
frequency_hz = 15.0
gamma = 3.0
cycles = 3
[[stage]]
name = "stop_01"
kind = "stop"
[[observer]]
kind = "segregation"
at_stop_ends = true
"#;
    let (config, validated) = granseg_physics::RunConfig::parse(text).unwrap();
    let mut built = granseg_observables::spec::build_all(&config.observers, &validated).unwrap();
    let out = {
        let mut refs: Vec<&mut dyn granseg_physics::Observer> = built.iter_mut().map(|o| o as _).collect();
        granseg_physics::run(&validated, &mut refs, &mut |_| {}).unwrap()
    };
    let data = built[0].results();
    let get =
        |name: &str| data.iter().find(|d| d.name == format!("segregation/{name}")).unwrap().f64s().unwrap().to_vec();
    let stop_ends: Vec<f64> = out.stages.iter().filter(|s| s.name.starts_with("stop")).map(|s| s.end_s).collect();
    assert_eq!(get("time"), stop_ends);
    let last = segregation_state(
        &{
            let f = &out.final_state;
            let mut s =
                OwnedState::empty(validated.setup.width_m, validated.setup.width_m, 0.36, false, 9.81, D_L, 1.0);
            for i in 0..f.positions_m.len() {
                s.push(f.species[i], f.radii_m[i], 1.0, f.positions_m[i], f.velocities_m_s[i]);
            }
            s
        }
        .view(),
        &HeightRule::default(),
    );
    assert_eq!(get("n_top")[1], last.n_top as f64);
    assert_eq!(get("n_bottom")[1], last.n_bottom as f64);
}
