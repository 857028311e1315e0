//! Counts the top and bottom views of many sphere lists and prints each image's validation, the
//! pooled figures per (diameter ratio, boundary), and optionally every detection's features.
//!
//! `cargo run -p granseg-imaging --release --example counter_survey -- INDEX [FEATURES.tsv]`
//!
//! INDEX lists one state per line: `NAME D_LARGE_MM D_SMALL_MM WIDTH_MM LATERAL`, the sphere CSV
//! `NAME.csv` beside it (header `x_m,y_m,z_m,radius_m,id`). Noise seeds 1000 + 2k (top) and
//! 1001 + 2k (bottom) for the k-th line. `MIN_DISK=F` sets [`CounterConfig::min_disk_fraction`]
//! and judges against the disk rule's truth (`visible_truth_by_disk` with the same F);
//! `DISK_EROSION`, `DISK_TOLERANCE`, `MIN_SPOT_LIGHT`, `NO_CURV_VETO`, `NO_SCORE_VETO`, `NO_BRIGHT_VETO` change the counter's
//! other thresholds.

use std::collections::BTreeMap;
use std::io::Write;
use std::time::{Duration, Instant};

use granseg_imaging::{
    Camera, Container, Counter, CounterConfig, ImageValidation, RenderOptions, SizeClass, Sizes, Templates,
    disk_visible_fraction, io, render, spot_visible_fraction, validate_detections, visible_truth_by_disk,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let index = std::path::PathBuf::from(args.next().ok_or("usage: counter_survey INDEX [FEATURES.tsv]")?);
    let mut features = args.next().map(std::fs::File::create).transpose()?.map(std::io::BufWriter::new);
    if let Some(f) = features.as_mut() {
        writeln!(
            f,
            "name\tview\tratio\ttruth\tclass\tarea_rel\tfraction\tcurv_rel\tscore_small\tscore_large\ttrue_class\ttrue_fraction\tdist_rel\tx\ty\tdisk_fraction\ttrue_disk_fraction"
        )?;
    }
    let dir = index.parent().unwrap_or(std::path::Path::new("."));
    let mut pooled: BTreeMap<String, (ImageValidation, usize)> = BTreeMap::new();
    let (mut t_render, mut t_count, mut images) = (Duration::ZERO, Duration::ZERO, 0u32);
    for (k, line) in std::fs::read_to_string(&index)?.lines().enumerate() {
        let f: Vec<&str> = line.split_whitespace().collect();
        let [name, dl, ds, w, lateral] = f[..] else { continue };
        let sizes = Sizes { d_large: dl.parse::<f64>()? * 1e-3, d_small: ds.parse::<f64>()? * 1e-3 };
        let width = w.parse::<f64>()? * 1e-3;
        let container = Container { lx: width, ly: width };
        let spheres = io::read_spheres_csv(&dir.join(format!("{name}.csv")))?;
        let s = sizes.px_per_metre(40.0);
        let ratio = sizes.d_large / sizes.d_small;
        let key = format!("ratio {ratio:.1} {lateral}");
        for (v, camera) in [Camera::top(container, s)?, Camera::bottom(container, s)?].into_iter().enumerate() {
            let opts = RenderOptions::noisy(1000 + 2 * k as u64 + v as u64);
            let mut config = CounterConfig::new(sizes, s);
            if let Ok(v) = std::env::var("MIN_SPOT_LIGHT") {
                config.min_spot_light = v.parse()?;
            }
            if std::env::var("NO_CURV_VETO").is_ok() {
                config.curvature_veto = false;
            }
            if std::env::var("NO_SCORE_VETO").is_ok() {
                config.large_veto_margin = f32::INFINITY;
            }
            if std::env::var("NO_BRIGHT_VETO").is_ok() {
                config.small_spot_light_max = f64::INFINITY;
            }
            if let Ok(v) = std::env::var("MIN_DISK") {
                config.min_disk_fraction = v.parse()?;
            }
            if let Ok(v) = std::env::var("DISK_EROSION") {
                config.disk_erosion_px = v.parse()?;
            }
            if let Ok(v) = std::env::var("DISK_TOLERANCE") {
                config.disk_tolerance = v.parse()?;
            }
            let reference = Counter::for_rendering(sizes, s, &opts)?;
            config.spot_threshold = reference.config().spot_threshold;
            let counter = Counter::new(config, Templates::render(&config, &opts)?)?;
            let t0 = Instant::now();
            let r = render(&spheres, &camera, &opts)?;
            t_render += t0.elapsed();
            let t1 = Instant::now();
            let det = counter.count(&r.point, &r.diffuse)?;
            t_count += t1.elapsed();
            images += 1;
            let truth = visible_truth_by_disk(
                &spheres,
                &camera,
                &r.ids,
                &sizes,
                &opts.illumination.point,
                config.min_disk_fraction,
            );
            let iv = validate_detections(&det, &truth, &r.ids);
            let view = ["top", "bottom"][v];
            if features.is_some() {
                for t in truth.iter().filter(|t| t.class == SizeClass::Large) {
                    let found = det
                        .iter()
                        .any(|d| r.ids.at(d.x, d.y) == Some(t.id) && (d.x - t.x).hypot(d.y - t.y) < 0.5 * t.radius_px);
                    if !found {
                        let sp = spheres.iter().find(|s| s.id == t.id).expect("truth from spheres");
                        let f = spot_visible_fraction(sp, &camera, &r.ids, &opts.illumination.point);
                        let disk = disk_visible_fraction(sp, &camera, &r.ids);
                        println!("MISS {name} {view} x {:.1} y {:.1} true fraction {f:.3} disk {disk:.3}", t.x, t.y);
                    }
                }
            }
            println!("{name} {key} {view}: {iv}");
            if !pooled.contains_key(&key) {
                let t = counter.templates();
                println!(
                    "templates {key}: spot area small {:.1} large {:.1} px (ratio {:.3}), peaks {:.0} {:.0}, curvature {:?}, half {:?}, cut {:?}",
                    t.spot_small.0,
                    t.spot_large.0,
                    t.spot_small.0 / t.spot_large.0,
                    t.spot_small.1,
                    t.spot_large.1,
                    t.curvature,
                    t.half_hidden_fraction,
                    t.half_cut_fraction
                );
            }
            let e = pooled.entry(key.clone()).or_default();
            e.0.add(&iv);
            e.1 += 1;
            if let Some(f) = features.as_mut() {
                let t = counter.templates();
                let flat = (t.curvature[0] * t.curvature[1]).sqrt();
                for d in &det {
                    let tc = r
                        .ids
                        .at(d.x, d.y)
                        .and_then(|id| truth.iter().find(|t| t.id == id))
                        .filter(|t| (d.x - t.x).hypot(d.y - t.y) < 0.5 * t.radius_px)
                        .map_or("fp", |t| t.class.as_str());
                    // the sphere under the detection, visible or not
                    let under = r.ids.at(d.x, d.y).and_then(|id| spheres.iter().find(|s| s.id == id));
                    let (uc, uf, ud, udisk) = under.map_or(("none", f64::NAN, f64::NAN, f64::NAN), |s| {
                        let [x, y, _] = camera.project(s.center);
                        (
                            sizes.classify_diameter(2.0 * s.radius).as_str(),
                            spot_visible_fraction(s, &camera, &r.ids, &opts.illumination.point),
                            (d.x - x).hypot(d.y - y) / (s.radius * camera.px_per_metre),
                            disk_visible_fraction(s, &camera, &r.ids),
                        )
                    });
                    writeln!(
                        f,
                        "{name}\t{view}\t{ratio:.2}\t{tc}\t{}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{uc}\t{uf:.3}\t{ud:.3}\t{:.1}\t{:.1}\t{:.3}\t{udisk:.3}",
                        d.class.as_str(),
                        d.spot_area_px / t.spot_large.0,
                        d.spot_fraction,
                        d.curvature / flat,
                        d.score_small,
                        d.score_large,
                        d.x,
                        d.y,
                        d.disk_fraction
                    )?;
                }
            }
        }
    }
    let mut all = ImageValidation::default();
    for (key, (v, n)) in &pooled {
        println!(
            "POOLED {key}: {n} images; large error {:.2}% ({} visible large); count error {:.2}%; {v}",
            100.0 * v.large_error_rate(),
            v.visible_large,
            100.0 * v.large_count_error()
        );
        all.add(v);
    }
    println!("POOLED all: large error {:.2}%; {all}", 100.0 * all.large_error_rate());
    println!(
        "timing: {images} images, render {:.1} ms/image, count {:.1} ms/image",
        t_render.as_secs_f64() * 1e3 / f64::from(images.max(1)),
        t_count.as_secs_f64() * 1e3 / f64::from(images.max(1))
    );
    Ok(())
}
