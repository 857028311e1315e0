//! Integration tests of granseg-imaging: rendering geometry, the counter on isolated, occluded and
//! edge-cut spheres, error rates on random packings of the typical sample, I/O, determinism.

use std::f64::consts::PI;

use granseg_imaging::{
    Camera, Container, Counter, DISK_VISIBLE_FRACTION, Error, HeightRule, ImageValidation, RenderOptions, SizeClass,
    Sizes, Sphere, View, disk_visible_fraction, height_rule_counts, io, packing, render, spot_visible_fraction,
    validate_detections, validate_state, visible_truth, visible_truth_by_disk,
};

const SIZES: Sizes = Sizes::PAPER;

fn scale() -> f64 {
    SIZES.px_per_metre(40.0)
}

fn sphere(x_mm: f64, y_mm: f64, z_mm: f64, class: SizeClass, id: u32) -> Sphere {
    Sphere { center: [x_mm * 1e-3, y_mm * 1e-3, z_mm * 1e-3], radius: 0.5 * SIZES.diameter(class), id }
}

/// Renders, counts and validates one view of the typical sample.
fn check_view(spheres: &[Sphere], camera: &Camera, options: &RenderOptions) -> ImageValidation {
    check_view_sized(spheres, camera, options, SIZES)
}

/// Renders, counts and validates one view of a sample with the given sizes.
fn check_view_sized(spheres: &[Sphere], camera: &Camera, options: &RenderOptions, sizes: Sizes) -> ImageValidation {
    let counter = Counter::for_rendering(sizes, camera.px_per_metre, options).unwrap();
    let r = render(spheres, camera, options).unwrap();
    let det = counter.count(&r.point, &r.diffuse).unwrap();
    let truth = visible_truth(spheres, camera, &r.ids, &sizes, &options.illumination.point);
    validate_detections(&det, &truth, &r.ids)
}

#[test]
fn single_sphere_renders_disk_of_right_radius_with_spot_at_centre() {
    let s = scale();
    let cam = Camera::with_window(View::Top, [0.0, 0.01], [0.0, 0.01], s).unwrap();
    // centre off the pixel grid on purpose
    let sp = Sphere { center: [4.93e-3, 5.07e-3, 1.0e-3], radius: 0.5 * SIZES.d_large, id: 7 };
    let r = render(&[sp], &cam, &RenderOptions::clean()).unwrap();
    let r_px = sp.radius * s; // 20 px
    let area = r.ids.pixel_count(7) as f64;
    assert!((area - PI * r_px * r_px).abs() < 0.01 * PI * r_px * r_px, "area {area}");
    // horizontal extent 2r ± 1 px
    let [cx, cy, _] = cam.project(sp.center);
    let row = cy as u32;
    let cols: Vec<u32> = (0..cam.width).filter(|&i| r.ids.get(i, row) == Some(7)).collect();
    let extent = (cols.last().unwrap() - cols[0] + 1) as f64;
    assert!((extent - 2.0 * r_px).abs() <= 1.0, "extent {extent}");
    // brightest point-light pixel within R sin(tilt/2) + 1 px of the centre
    let (mut best, mut at) = (0u8, (0u32, 0u32));
    for (i, j, p) in r.point.enumerate_pixels() {
        if p[0] > best {
            best = p[0];
            at = (i, j);
        }
    }
    let off = (at.0 as f64 + 0.5 - cx).hypot(at.1 as f64 + 0.5 - cy);
    let expected = r_px * (0.5 * RenderOptions::clean().illumination.point.tilt_rad).sin();
    assert!(off <= expected + 1.0, "spot {off} px from centre");
    assert!(best > 150, "spot brightness {best}");
    // the rest is dim: the rim of the disk is far below the spot
    let rim = r.point.get_pixel((cx + 0.9 * r_px) as u32, cy as u32)[0];
    assert!(rim < 60, "rim {rim}");
    // background outside the disk
    assert_eq!(r.ids.get(0, 0), None);
}

#[test]
fn views_project_as_documented() {
    let c = Container::PAPER;
    let s = scale();
    let p = [0.005, 0.020, 0.030];
    let top = Camera::top(c, s).unwrap().project(p);
    let bottom = Camera::bottom(c, s).unwrap().project(p);
    assert_eq!((top[0], top[1]), (bottom[0], bottom[1]), "top and bottom are registered");
    assert!(top[2] > 0.0 && bottom[2] < 0.0, "top sees high z nearest, bottom low z");
    let side = Camera::side(c, [0.0, 0.04], SIZES.px_per_metre(24.0)).unwrap();
    let q = side.project(p);
    assert!((q[1] - (0.04 - 0.03) * side.px_per_metre).abs() < 1e-9, "row from height");
    assert!(side.project([0.0, 0.001, 0.0])[2] > side.project([0.0, 0.002, 0.0])[2], "wall side nearest");
}

#[test]
fn templates_classify_isolated_spheres_of_both_sizes_perfectly() {
    // a 6 × 6 grid of isolated spheres of alternating size at sub-pixel offsets, noisy rendering
    let mut spheres = Vec::new();
    for k in 0..36u32 {
        let (i, j) = (k % 6, k / 6);
        let class = if (i + j) % 2 == 0 { SizeClass::Large } else { SizeClass::Small };
        let jitter = 0.013 * k as f64;
        spheres.push(sphere(2.5 + 4.2 * i as f64 + jitter, 2.5 + 4.2 * j as f64 - jitter, 1.0, class, k));
    }
    let cam = Camera::top(Container::PAPER, scale()).unwrap();
    for seed in [1, 2, 3] {
        let v = check_view(&spheres, &cam, &RenderOptions::noisy(seed));
        assert_eq!((v.visible_small, v.visible_large), (18, 18));
        assert_eq!((v.found_small, v.found_large, v.matched), (18, 18, 36), "{v}");
        assert_eq!(v.error_rate(), 0.0, "{v}");
    }
}

#[test]
fn occluded_spheres_are_handled() {
    // a small sphere under the rim of a large one (centre visible), a small one fully hidden under
    // a large one, and an isolated large sphere resting lower than its neighbour
    let spheres = vec![
        sphere(8.0, 8.0, 3.0, SizeClass::Large, 0),
        sphere(9.5, 8.0, 1.0, SizeClass::Small, 1), // 1.5 mm from the large centre: rim overlap
        sphere(16.0, 16.0, 3.0, SizeClass::Large, 2),
        sphere(16.0, 16.2, 1.0, SizeClass::Small, 3), // hidden
        sphere(5.0, 18.0, 1.2, SizeClass::Large, 4),
    ];
    let cam = Camera::top(Container::PAPER, scale()).unwrap();
    let r = render(&spheres, &cam, &RenderOptions::clean()).unwrap();
    let truth = visible_truth(&spheres, &cam, &r.ids, &SIZES, &RenderOptions::clean().illumination.point);
    let ids: Vec<u32> = truth.iter().map(|t| t.id).collect();
    assert_eq!(ids, vec![0, 1, 2, 4], "the hidden sphere is not in the truth");
    assert_eq!(r.ids.pixel_count(3), 0);
    assert!(r.ids.pixel_count(1) < (PI * 100.0) as usize, "sphere 1 is partly covered");
    for seed in [5, 6] {
        let v = check_view(&spheres, &cam, &RenderOptions::noisy(seed));
        assert_eq!(v.error_rate(), 0.0, "{v}");
        assert_eq!((v.found_small, v.found_large), (1, 3));
    }
}

#[test]
fn visibility_is_decided_by_the_spot_and_optionally_the_disk() {
    let cam = Camera::top(Container::PAPER, scale()).unwrap();
    let light = RenderOptions::clean().illumination.point;
    let hv = light.half_vector();
    let (rl, rs) = (0.5 * SIZES.d_large * 1e3, 0.5 * SIZES.d_small * 1e3); // mm
    // spot peaks (mm) of large spheres centred at (x, 5) and (x, 12)
    let peak = |x: f64, y: f64| (x + rl * hv[0], y + rl * hv[1]);
    let (p1x, p1y) = peak(5.0, 5.0);
    let spheres = vec![
        // 0: isolated large sphere
        sphere(5.0, 18.0, 1.2, SizeClass::Large, 0),
        // 1: large sphere, a small one above it whose rim passes through the spot's peak
        sphere(5.0, 5.0, 1.2, SizeClass::Large, 1),
        sphere(p1x + rs, p1y, 3.0, SizeClass::Small, 2),
        // 3: large sphere whose centre is covered by a small one above: most of its disk shows
        sphere(15.0, 5.0, 1.2, SizeClass::Large, 3),
        sphere(15.0, 5.0, 3.0, SizeClass::Small, 4),
        // 5: large sphere of which only the cap shows inside a ring of eight small ones above
        sphere(15.0, 15.0, 1.2, SizeClass::Large, 5),
    ];
    let mut spheres = spheres;
    for k in 0..8u32 {
        let a = f64::from(k) * PI / 4.0;
        spheres.push(sphere(15.0 + 1.05 * a.cos(), 15.0 + 1.05 * a.sin(), 3.0, SizeClass::Small, 6 + k));
    }
    // the geometric definition: the idealised camera lights every shown pixel fully
    let r = render(&spheres, &cam, &RenderOptions::clean().with_ideal_optics()).unwrap();
    let f = |id: usize| spot_visible_fraction(&spheres[id], &cam, &r.ids, &light);
    let area = |id: usize| disk_visible_fraction(&spheres[id], &cam, &r.ids);
    // the disk fraction is the pixel count over π r²
    let by_count = r.ids.pixel_count(5) as f64 / (PI * (rl * 1e-3 * cam.px_per_metre).powi(2));
    assert!((area(5) - by_count).abs() < 1e-12, "{} vs {by_count}", area(5));
    assert!((area(0) - 1.0).abs() < 0.02, "isolated disk: {}", area(0));
    assert!((f(0) - 1.0).abs() < 1e-12, "isolated: {}", f(0));
    assert!((f(1) - 0.5).abs() < 0.1, "rim through the peak: {}", f(1));
    assert!(f(3) < 0.05 && area(3) > 0.6, "centre covered: spot {}, area {}", f(3), area(3));
    assert!(f(5) > 0.9 && area(5) < 0.5, "cap only: spot {}, area {}", f(5), area(5));
    let truth: Vec<u32> = visible_truth(&spheres, &cam, &r.ids, &SIZES, &light).iter().map(|t| t.id).collect();
    assert!(truth.contains(&0) && truth.contains(&5) && !truth.contains(&3), "{truth:?}");
    // with the disk rule the cap among small spheres is not visible, the isolated sphere is
    let by_disk: Vec<u32> = visible_truth_by_disk(&spheres, &cam, &r.ids, &SIZES, &light, DISK_VISIBLE_FRACTION)
        .iter()
        .map(|t| t.id)
        .collect();
    assert!(by_disk.contains(&0) && !by_disk.contains(&5) && !by_disk.contains(&3), "{by_disk:?}");
    // and the counter with the same rule finds the isolated large sphere but not the cap
    let options = RenderOptions::clean();
    let counter = Counter::for_rendering_by_disk(SIZES, cam.px_per_metre, &options, DISK_VISIBLE_FRACTION).unwrap();
    let img = render(&spheres, &cam, &options).unwrap();
    let large_at = |id: usize| {
        let [x, y, _] = cam.project(spheres[id].center);
        let det = counter.count(&img.point, &img.diffuse).unwrap();
        det.iter().any(|d| d.class == SizeClass::Large && (d.x - x).hypot(d.y - y) < 0.5 * rl * 1e-3 * cam.px_per_metre)
    };
    assert!(large_at(0), "isolated large sphere not found with the disk rule");
    assert!(!large_at(5), "cap among small spheres counted as large with the disk rule");
}

#[test]
fn spheres_cut_by_the_image_edge_are_handled() {
    // a window that cuts spheres: centres inside near the edge count, centres outside do not
    let s = scale();
    let cam = Camera::with_window(View::Top, [0.004, 0.020], [0.004, 0.020], s).unwrap();
    let spheres = vec![
        sphere(4.6, 10.0, 1.0, SizeClass::Large, 0), // 0.6 mm inside the left edge: cut
        sphere(12.0, 19.7, 1.0, SizeClass::Small, 1), // 0.3 mm inside the top edge: cut
        sphere(3.7, 15.0, 1.0, SizeClass::Small, 2), // centre outside
        sphere(12.0, 12.0, 1.0, SizeClass::Large, 3), // whole
        sphere(19.5, 5.0, 1.0, SizeClass::Large, 4), // centre inside, cut by two edges
    ];
    let r = render(&spheres, &cam, &RenderOptions::clean()).unwrap();
    let truth = visible_truth(&spheres, &cam, &r.ids, &SIZES, &RenderOptions::clean().illumination.point);
    let ids: Vec<u32> = truth.iter().map(|t| t.id).collect();
    assert_eq!(ids, vec![0, 1, 3, 4]);
    for seed in [8, 9] {
        let v = check_view(&spheres, &cam, &RenderOptions::noisy(seed));
        assert_eq!(v.error_rate(), 0.0, "{v}");
    }
}

fn typical_packing(seed: u64) -> Vec<Sphere> {
    // one layer of each species (paper §IV A: 128 large; the paper's ~1040 small of 1.19 mm)
    packing::deposit(Container::PAPER, &[SIZES.d_large, SIZES.d_small], &[128, 1040], 200, seed).unwrap()
}

/// Settled packings of the typical sample from the engine (tests/data/README.md says how they were
/// made). Seeds 11 and 12 were used while tuning the counter; 13 and 14 were not.
const ENGINE_TUNING: [(&str, &str); 2] = [
    ("engine_seed11", include_str!("data/engine_seed11.csv")),
    ("engine_seed12", include_str!("data/engine_seed12.csv")),
];
const ENGINE_HELD_OUT: [(&str, &str); 2] = [
    ("engine_seed13", include_str!("data/engine_seed13.csv")),
    ("engine_seed14", include_str!("data/engine_seed14.csv")),
];

fn engine_packing(csv: &str, name: &str) -> Vec<Sphere> {
    io::parse_spheres_csv(csv, name).unwrap()
}

/// Top and bottom views of each packing of the typical sample, default noisy rendering (noise
/// seed from the packing's place in the list and the view); prints each image's figures, returns
/// the pooled figures and the worst per-image large-count error.
fn pooled_views(packings: &[(String, Vec<Sphere>)]) -> (ImageValidation, f64) {
    pooled_views_sized(packings, SIZES, 1000)
}

/// [`pooled_views_sized`] with the given options (noise seeds set per view).
fn pooled_views_with(
    packings: &[(String, Vec<Sphere>)],
    sizes: Sizes,
    seed_base: u64,
    options: RenderOptions,
) -> (ImageValidation, f64) {
    let c = Container::PAPER;
    let s = sizes.px_per_metre(40.0);
    let mut pooled = ImageValidation::default();
    let mut worst_count_error = 0.0f64;
    for (k, (name, spheres)) in packings.iter().enumerate() {
        for (v, cam) in [Camera::top(c, s).unwrap(), Camera::bottom(c, s).unwrap()].iter().enumerate() {
            let mut o = options;
            o.imperfections.seed = seed_base + 2 * k as u64 + v as u64;
            let iv = check_view_sized(spheres, cam, &o, sizes);
            println!("{name} {}: {iv}", ["top", "bottom"][v]);
            worst_count_error = worst_count_error.max(iv.large_count_error());
            pooled.add(&iv);
        }
    }
    println!("pooled: {pooled}");
    (pooled, worst_count_error)
}

/// The experiment-like camera (depth of field, shadows under the diffuse light, fall-off;
/// docs/imaging.md) on the four engine packings: the large count stays within 2 % pooled.
/// Measured: large error rate 0.66 %, large count error 0.66 % (3 misses in 454 visible large),
/// worst image 2.27 % (one in 44); all particles 3.89 % (122 small misses: shadowed small
/// spheres), against 0.22 %, 0.22 % and 1.73 % with the idealised camera the counter was tuned on.
#[test]
fn experiment_camera_large_counts_within_two_percent() {
    let all: Vec<_> = ENGINE_TUNING.iter().chain(&ENGINE_HELD_OUT).copied().collect();
    let (v, worst) = pooled_views_with(&engine_set(&all), SIZES, 1000, RenderOptions::noisy(0));
    assert!(v.visible_large > 400, "{v}");
    assert!(v.large_error_rate() < 0.02, "{v}");
    assert!(v.large_count_error() < 0.02, "{v}");
    assert!(v.error_rate() < 0.05, "{v}");
    assert!(worst < 0.03, "worst large count error {worst}");
}

/// [`pooled_views`] for a sample of the given sizes in the 25 mm tube, noise seeds from
/// `seed_base`: `seed_base + 2k` (top) and `seed_base + 2k + 1` (bottom) for the k-th packing.
/// Rendered with the idealised camera ([`RenderOptions::with_ideal_optics`]), on which the
/// counter was tuned and these bars were set.
fn pooled_views_sized(packings: &[(String, Vec<Sphere>)], sizes: Sizes, seed_base: u64) -> (ImageValidation, f64) {
    pooled_views_with(packings, sizes, seed_base, RenderOptions::noisy(0).with_ideal_optics())
}

fn engine_set(set: &[(&str, &str)]) -> Vec<(String, Vec<Sphere>)> {
    set.iter().map(|(name, csv)| (name.to_string(), engine_packing(csv, name))).collect()
}

#[test]
fn engine_fixtures_are_settled_packings_of_the_typical_sample() {
    for (name, csv) in ENGINE_TUNING.iter().chain(&ENGINE_HELD_OUT) {
        let spheres = engine_packing(csv, name);
        let large = spheres.iter().filter(|s| SIZES.classify_diameter(2.0 * s.radius) == SizeClass::Large).count();
        assert_eq!((spheres.len(), large), (1152, 128), "{name}");
        for (i, a) in spheres.iter().enumerate() {
            let [x, y, z] = a.center;
            // inside the 25 mm tube and above the plate (file precision 0.1 µm)
            let tol = 2e-7;
            assert!(
                x >= a.radius - tol
                    && x <= 0.025 - a.radius + tol
                    && y >= a.radius - tol
                    && y <= 0.025 - a.radius + tol,
                "{name} {i}"
            );
            assert!(z >= a.radius - tol && z < 0.012, "{name} {i}: z {z}");
            for b in &spheres[i + 1..] {
                let d = ((x - b.center[0]).powi(2) + (y - b.center[1]).powi(2) + (z - b.center[2]).powi(2)).sqrt();
                assert!(d >= a.radius + b.radius - 1e-6, "{name}: overlap {i}-{}", b.id);
            }
        }
    }
}

/// Engine packings, the seeds used while tuning: measured 0.44 % of large particles (1 false
/// positive classified large in 227 visible large; 2 × 2 images), 1.48 % of all particles (11
/// false positives, 16 misses, no misclassification in 1826 visible).
#[test]
fn engine_packings_tuning_set_error_rates() {
    let (v, worst) = pooled_views(&engine_set(&ENGINE_TUNING));
    println!("engine tuning set: {v}");
    assert!(v.visible() > 1700, "{v}");
    assert_eq!(v.misclassified(), 0, "{v}");
    assert!(v.large_error_rate() < 0.02, "{v}");
    assert!(v.error_rate() < 0.02, "{v}");
    assert!(v.large_count_error() < 0.02, "{v}");
    assert!(worst < 0.06, "worst large count error {worst}");
}

/// Engine packings not used for tuning: measured 0.44 % of large particles (1 miss in 228 visible
/// large; 2 × 2 images), 1.77 % of all particles (18 false positives, 13 misses in 1812 visible).
#[test]
fn engine_packings_held_out_error_rates() {
    let (v, worst) = pooled_views(&engine_set(&ENGINE_HELD_OUT));
    println!("engine held-out set: {v}");
    assert!(v.visible() > 1700, "{v}");
    assert!(v.misclassified() <= 2, "{v}");
    assert!(v.large_error_rate() < 0.02, "{v}");
    assert!(v.error_rate() < 0.03, "{v}");
    assert!(v.large_count_error() < 0.025, "{v}");
    assert!(worst < 0.05, "worst large count error {worst}");
}

/// The counter's bar: it errs on fewer than 2 % of the large particles
/// ([`ImageValidation::large_error_rate`]: large misses, false positives classified large and
/// misclassifications, over visible large particles) on the default noisy rendering of engine
/// packings of the typical sample, here all four pooled with other noise seeds (1000–1007) than
/// the two tests above (packings 13 and 14 were held out from tuning), and the large count is
/// within 2 % in every image. Measured: 0.22 % (1 false positive in 455 visible large; 8 images),
/// worst image 2.0 % off (one particle in 44-67), all particles 1.73 %.
#[test]
fn engine_packings_error_rates_below_two_percent() {
    let all: Vec<_> = ENGINE_TUNING.iter().chain(&ENGINE_HELD_OUT).copied().collect();
    let (v, worst) = pooled_views(&engine_set(&all));
    assert!(v.visible_large > 400, "{v}");
    assert!(v.large_error_rate() < 0.02, "{v}");
    assert!(v.error_rate() < 0.02, "{v}");
    assert!(worst < 0.02, "worst large count error {worst}");
}

/// Deposited packings (no rolling: loose, with holes through which deeper spheres show), a harder
/// secondary case. Measured 0.47 % of large particles (1 false positive in 212), 2.52 % of all
/// particles (9 false positives, 32 misses in 1625 visible; was 11 % with an earlier counter and
/// its visibility rule); fails if the counter gets worse.
#[test]
fn deposit_packing_error_rates_do_not_regress() {
    let packings: Vec<_> = (0..2).map(|seed| (format!("deposit{seed}"), typical_packing(seed))).collect();
    let (v, worst) = pooled_views(&packings);
    assert!(v.visible() > 1500, "{v}");
    assert!(v.large_error_rate() < 0.02, "{v}");
    assert!(v.error_rate() < 0.04, "{v}");
    assert!(v.large_count_error() < 0.03, "{v}");
    assert!(worst < 0.05, "worst large count error {worst}");
}

/// Engine packings of the other diameter ratios and of the periodic box (tests/data/README.md):
/// `typical_*_21`, `typical_*_22` were made after the counter was tuned (held out); `figures_*`
/// are final states of `cargo xtask figures` runs, on which the counter for d_L/d_S ≠ 2 was
/// tuned. Positions of the periodic states lie in [0, 25 mm).
const RATIO15_HELD_OUT: [(&str, &str); 2] = [
    ("typical_ratio1.5_21", include_str!("data/typical_ratio1.5_21.csv")),
    ("typical_ratio1.5_22", include_str!("data/typical_ratio1.5_22.csv")),
];
const RATIO3_HELD_OUT: [(&str, &str); 2] = [
    ("typical_ratio3_21", include_str!("data/typical_ratio3_21.csv")),
    ("typical_ratio3_22", include_str!("data/typical_ratio3_22.csv")),
];
const PERIODIC_HELD_OUT: [(&str, &str); 4] = [
    ("typical_periodic_21", include_str!("data/typical_periodic_21.csv")),
    ("typical_periodic_22", include_str!("data/typical_periodic_22.csv")),
    ("typical_periodic_23", include_str!("data/typical_periodic_23.csv")),
    ("typical_periodic_24", include_str!("data/typical_periodic_24.csv")),
];
/// (name, d_S in mm, sphere CSV) of the tuning states from the figures pipeline (d_L = 2.38 mm).
const FIGURES_TUNING: [(&str, f64, &str); 5] = [
    ("figures_3b2fe041 (ratio 1.5, walls)", 1.59, include_str!("data/figures_3b2fe041.csv")),
    ("figures_ac5f8c97 (ratio 1.5, periodic)", 1.59, include_str!("data/figures_ac5f8c97.csv")),
    ("figures_10de2e1e (ratio 2, periodic)", 1.19, include_str!("data/figures_10de2e1e.csv")),
    ("figures_a1228225 (ratio 3, walls)", 0.79, include_str!("data/figures_a1228225.csv")),
    ("figures_f04c294b (ratio 3, periodic)", 0.79, include_str!("data/figures_f04c294b.csv")),
];

fn sizes_with_small(d_small_mm: f64) -> Sizes {
    Sizes { d_large: SIZES.d_large, d_small: d_small_mm * 1e-3 }
}

/// Checks the held-out packings of one sample: the same 2 % bar on large particles as the
/// typical sample, pooled over 2 packings × 2 views, and no image's large count more than 5 % off
/// (one particle in 40-70 is already 1.5-2.5 %).
fn held_out_bar(set: &[(&str, &str)], sizes: Sizes, seed_base: u64) -> ImageValidation {
    let (v, worst) = pooled_views_sized(&engine_set(set), sizes, seed_base);
    println!("held out (seeds from {seed_base}): {v}");
    assert!(v.visible_large > 150, "{v}");
    assert!(v.large_error_rate() < 0.02, "{v}");
    assert!(v.large_count_error() < 0.02, "{v}");
    assert!(worst < 0.05, "worst large count error {worst}");
    v
}

/// d_L/d_S = 1.5, walls, held out: measured 0.39 % of large particles (one large classified small
/// in 256 visible large; 2 × 2 images), 1.28 % of all particles.
#[test]
fn ratio_one_and_a_half_held_out_error_rates() {
    let v = held_out_bar(&RATIO15_HELD_OUT, sizes_with_small(1.59), 2000);
    assert!(v.misclassified() <= 2, "{v}");
}

/// d_L/d_S = 3, walls, held out: measured 0.64 % of large particles (1 miss in 157 visible
/// large; 2 × 2 images), 2.19 % of all particles (74 small misses of 4320).
#[test]
fn ratio_three_held_out_error_rates() {
    let v = held_out_bar(&RATIO3_HELD_OUT, sizes_with_small(0.79), 3000);
    assert!(v.misclassified() <= 2, "{v}");
}

/// d_L/d_S = 2, periodic lateral boundaries, held out: measured 1.05 % of large particles (1 false
/// large, 4 missed in 476 visible large; 4 × 2 images), 3.14 % of all particles. See
/// tests/data/README.md.
#[test]
fn periodic_held_out_error_rates() {
    let v = held_out_bar(&PERIODIC_HELD_OUT, SIZES, 4000);
    assert!(v.misclassified() <= 2, "{v}");
}

/// The figures pipeline's final states the counter was tuned on for d_L/d_S = 1.5 and 3 and the
/// periodic box (not at rest: the largest speeds are 0.2–0.9 m/s). Per state (one diameter ratio
/// and boundary) the large count is within 2 % of the id buffer's (measured 0–1.72 %); the
/// errors per large sphere (misses, false large, swaps) are below 2 % pooled and below 5 % in
/// every state (measured 1.07 % pooled: 1 false large, 4 missed, 1 large classified small in 563
/// visible large; 5 × 2 images), whose 116–142 visible large spheres make a few errors a matter of the noise
/// stream (one state has 4: 3.45 %).
#[test]
fn figures_states_tuning_set_error_rates() {
    let mut pooled = ImageValidation::default();
    for (k, (name, d_small_mm, csv)) in FIGURES_TUNING.iter().enumerate() {
        let set = vec![(name.to_string(), engine_packing(csv, name))];
        let (v, _) = pooled_views_sized(&set, sizes_with_small(*d_small_mm), 5000 + 2 * k as u64);
        assert!(v.large_count_error() < 0.02, "{name}: {v}");
        assert!(v.large_error_rate() < 0.05, "{name}: {v}");
        pooled.add(&v);
    }
    println!("figures states pooled: {pooled}");
    assert!(pooled.large_error_rate() < 0.02, "{pooled}");
}

#[test]
fn ten_thousand_spheres_render_into_a_full_id_buffer() {
    // 10^4 spheres scattered in a 60 mm × 60 mm × 20 mm box, 40 px per d_L (1008 × 1008 px).
    // Speed is a benchmark, not a test: `cargo xtask bench --only render` times this view.
    let spheres = granseg_imaging::packing::scattered(
        10_000,
        [0.06, 0.06, 0.02],
        [SIZES.diameter(SizeClass::Large), SIZES.diameter(SizeClass::Small)],
        9,
        12345,
    );
    let cam = Camera::top(Container { lx: 0.06, ly: 0.06 }, scale()).unwrap();
    let r = render(&spheres, &cam, &RenderOptions::noisy(1)).unwrap();
    assert!(r.ids.as_slice().iter().filter(|&&i| i != granseg_imaging::NO_ID).count() > 900_000);
}

#[test]
fn same_seed_same_bytes_different_seed_different_noise() {
    let spheres = typical_packing(3);
    let cam = Camera::top(Container::PAPER, scale()).unwrap();
    let a = render(&spheres, &cam, &RenderOptions::noisy(11)).unwrap();
    let b = render(&spheres, &cam, &RenderOptions::noisy(11)).unwrap();
    let c = render(&spheres, &cam, &RenderOptions::noisy(12)).unwrap();
    assert_eq!(a.point.as_raw(), b.point.as_raw());
    assert_eq!(a.diffuse.as_raw(), b.diffuse.as_raw());
    assert_ne!(a.diffuse.as_raw(), c.diffuse.as_raw());
    assert_eq!(a.ids, c.ids, "the id buffer does not depend on the noise");
    assert_eq!(typical_packing(3), spheres, "packings are reproducible");
}

#[test]
fn invalid_input_is_reported_with_field_and_value() {
    let cam = Camera::top(Container::PAPER, scale()).unwrap();
    let mut s = sphere(5.0, 5.0, 1.0, SizeClass::Small, 4);
    s.radius = -1.0;
    match render(&[s], &cam, &RenderOptions::clean()) {
        Err(Error::InvalidSphere { id: 4, field: "radius", value }) => assert_eq!(value, -1.0),
        other => panic!("{other:?}"),
    }
    let a = sphere(5.0, 5.0, 1.0, SizeClass::Small, 9);
    assert!(matches!(render(&[a, a], &cam, &RenderOptions::clean()), Err(Error::DuplicateId { id: 9 })));
    let mut o = RenderOptions::noisy(1);
    o.imperfections.uneven = 1.5;
    assert!(matches!(render(&[a], &cam, &o), Err(Error::InvalidParameter { field: "uneven", .. })));
    let e = io::parse_spheres_csv("x_m,y_m,z_m,radius_m,id\n0.1,0.2,abc,0.001,3\n", "t.csv").unwrap_err();
    assert!(e.to_string().contains("line 2") && e.to_string().contains("z_m"), "{e}");
}

#[test]
fn csv_and_png_round_trip() {
    let spheres = vec![sphere(5.0, 6.0, 1.5, SizeClass::Large, 0), sphere(12.0, 6.0, 0.6, SizeClass::Small, 70_000)];
    let mut text = Vec::new();
    io::write_spheres_csv(&mut text, &spheres).unwrap();
    let back = io::parse_spheres_csv(std::str::from_utf8(&text).unwrap(), "mem").unwrap();
    assert_eq!(back, spheres);
    let cam = Camera::top(Container::PAPER, scale()).unwrap();
    let r = render(&spheres, &cam, &RenderOptions::clean()).unwrap();
    let dir = std::env::temp_dir().join(format!("granseg-imaging-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("ids.png");
    io::save_ids_png(&p, &r.ids).unwrap();
    let back_ids = io::load_ids_png(&p).unwrap();
    assert_eq!(
        (back_ids.width(), back_ids.height(), back_ids.as_slice()),
        (r.ids.width(), r.ids.height(), r.ids.as_slice())
    );
    let truth = visible_truth(&spheres, &cam, &r.ids, &SIZES, &RenderOptions::clean().illumination.point);
    let mut t = Vec::new();
    io::write_truth_csv(&mut t, &truth).unwrap();
    let tb = io::parse_truth_csv(std::str::from_utf8(&t).unwrap(), "mem").unwrap();
    assert_eq!(tb.len(), 2);
    assert_eq!((tb[1].id, tb[1].class), (70_000, SizeClass::Small));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn height_rule_counts_by_hand() {
    // small spheres at mean centre height 1.0 mm; d_L = 2.38 mm: bottom below 1.666 mm above the
    // base, top above 1.0 + 0.714 = 1.714 mm
    let spheres = vec![
        sphere(1.0, 1.0, 0.5, SizeClass::Small, 0),
        sphere(2.0, 1.0, 1.5, SizeClass::Small, 1),
        sphere(5.0, 5.0, 1.2, SizeClass::Large, 2),  // bottom
        sphere(9.0, 5.0, 1.69, SizeClass::Large, 3), // neither
        sphere(13.0, 5.0, 3.0, SizeClass::Large, 4), // top
        sphere(17.0, 5.0, 2.5, SizeClass::Large, 5), // top
    ];
    let tb = height_rule_counts(&spheres, &SIZES, 0.0, &HeightRule::default());
    assert_eq!((tb.n_t, tb.n_b), (2, 1));
    assert_eq!(tb.p(), Some(2.0 / 3.0));
}

#[test]
fn validate_state_in_one_call() {
    let spheres = typical_packing(5);
    let v =
        validate_state(&spheres, Container::PAPER, SIZES, 0.0, 40.0, &RenderOptions::noisy(3), &HeightRule::default())
            .unwrap();
    println!("{v}");
    assert_eq!(v.images.n_t, v.top.found_large);
    assert_eq!(v.images.n_b, v.bottom.found_large);
    assert!(v.top.visible() > 300 && v.bottom.visible() > 400, "{v}");
    assert!(v.heights.n_b > 0 && v.heights.n_t > 0, "{v}");
}

#[test]
fn the_renderer_refuses_unbounded_work() {
    // a radius in millimetres written as metres, and a blur wider than any sphere: errors at
    // once, not loops over an area without bound
    let cam = Camera::top(Container::PAPER, scale()).unwrap();
    let huge = Sphere { center: [0.01, 0.01, 0.0], radius: 1.19, id: 0 };
    match render(&[huge], &cam, &RenderOptions::clean()) {
        Err(Error::InvalidParameter { field, .. }) => assert!(field.contains("radius"), "{field}"),
        other => panic!("a 1.19 m sphere was accepted: {:?}", other.map(|_| ())),
    }
    let mut blurred = RenderOptions::noisy(1);
    blurred.imperfections.blur_sigma_px = 1e6;
    let ok = sphere(10.0, 10.0, 1.2, SizeClass::Large, 0);
    assert!(matches!(render(&[ok], &cam, &blurred), Err(Error::InvalidParameter { field: "blur_sigma_px", .. })));
    blurred.imperfections.blur_sigma_px = granseg_imaging::MAX_BLUR_SIGMA_PX;
    assert!(render(&[ok], &cam, &blurred).is_ok());
}

/// The figures' counter: the disk rule on ([`DISK_VISIBLE_FRACTION`], counter and truth alike),
/// the experiment's camera, on every engine packing and figures state of the fixtures (tuning and
/// held out: the disk rule's tolerance and erosion were chosen on the quick preset's final states,
/// none of which is a fixture). Per diameter ratio and boundary the large count is within 2 % of
/// the id buffer's (measured 0.70 % and 0.93 % at d_L/d_S = 1.5, walls and periodic; 1.60 % and
/// 1.03 % at 2; 1.21 % and 1.39 % at 3, where 22 of the 237 visible large spheres show within
/// 0.05 of half their disk; docs/imaging.md).
#[test]
fn disk_rule_large_counts_per_ratio_and_boundary() {
    use std::collections::BTreeMap;
    let sets: Vec<(&str, f64, &str, &str)> = ENGINE_TUNING
        .iter()
        .chain(&ENGINE_HELD_OUT)
        .map(|(n, c)| (*n, 1.19, "walls", *c))
        .chain(PERIODIC_HELD_OUT.iter().map(|(n, c)| (*n, 1.19, "periodic", *c)))
        .chain(RATIO15_HELD_OUT.iter().map(|(n, c)| (*n, 1.59, "walls", *c)))
        .chain(RATIO3_HELD_OUT.iter().map(|(n, c)| (*n, 0.79, "walls", *c)))
        .chain(
            FIGURES_TUNING
                .iter()
                .map(|(n, d, c)| (*n, *d, if n.contains("periodic") { "periodic" } else { "walls" }, *c)),
        )
        .collect();
    let mut pooled: BTreeMap<(u64, &str), ImageValidation> = BTreeMap::new();
    let mut all = ImageValidation::default();
    for (k, (name, d_small_mm, lateral, csv)) in sets.iter().enumerate() {
        let sizes = sizes_with_small(*d_small_mm);
        let spheres = engine_packing(csv, name);
        let s = sizes.px_per_metre(40.0);
        for (v, cam) in
            [Camera::top(Container::PAPER, s).unwrap(), Camera::bottom(Container::PAPER, s).unwrap()].iter().enumerate()
        {
            let options = RenderOptions::noisy(1000 + 2 * k as u64 + v as u64);
            let counter = Counter::for_rendering_by_disk(sizes, s, &options, DISK_VISIBLE_FRACTION).unwrap();
            let r = render(&spheres, cam, &options).unwrap();
            let det = counter.count(&r.point, &r.diffuse).unwrap();
            let truth = visible_truth_by_disk(
                &spheres,
                cam,
                &r.ids,
                &sizes,
                &options.illumination.point,
                DISK_VISIBLE_FRACTION,
            );
            let iv = validate_detections(&det, &truth, &r.ids);
            println!("{name} {}: {iv}", ["top", "bottom"][v]);
            pooled.entry(((100.0 * 2.38 / d_small_mm).round() as u64, lateral)).or_default().add(&iv);
            all.add(&iv);
        }
    }
    for ((ratio, lateral), v) in &pooled {
        println!("ratio {:.2} {lateral}: {v}", *ratio as f64 / 100.0);
        assert!(v.visible_large > 60, "ratio {ratio} {lateral}: {v}");
        assert!(v.large_count_error() < 0.02, "ratio {ratio} {lateral}: {v}");
    }
    println!("all: {all}");
    assert!(all.large_error_rate() < 0.025, "{all}");
    assert!(all.large_count_error() < 0.02, "{all}");
}
