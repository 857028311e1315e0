//! Renders and counts random packings of the typical sample; prints error rates and timings.
//! `cargo run -p granseg-imaging --release --example imaging_demo -- [N_PACKINGS] [OUT_DIR]`

use std::time::Instant;

use granseg_imaging::{
    Camera, Container, Counter, RenderOptions, Sizes, annotate, io, packing, render, validate_detections, visible_truth,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let n: u64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(4);
    let out = args.next();
    let sizes = Sizes::PAPER;
    let container = Container::PAPER;
    let s = sizes.px_per_metre(40.0);
    let options = RenderOptions::noisy(7);
    let counter = Counter::for_rendering(sizes, s, &options)?;
    let mut pooled = granseg_imaging::ImageValidation::default();
    for seed in 0..n {
        let spheres = packing::deposit(container, &[sizes.d_large, sizes.d_small], &[128, 1040], 200, seed)?;
        for (name, camera) in [("top", Camera::top(container, s)?), ("bottom", Camera::bottom(container, s)?)] {
            let opts = RenderOptions::noisy(100 + seed);
            let t0 = Instant::now();
            let r = render(&spheres, &camera, &opts)?;
            let t_render = t0.elapsed();
            let t1 = Instant::now();
            let det = counter.count(&r.point, &r.diffuse)?;
            let t_count = t1.elapsed();
            let truth = visible_truth(&spheres, &camera, &r.ids, &sizes, &opts.illumination.point);
            let v = validate_detections(&det, &truth, &r.ids);
            println!("packing {seed} {name}: render {t_render:.2?}, count {t_count:.2?}: {v}");
            pooled.add(&v);
            if let Some(dir) = &out {
                let dir = std::path::Path::new(dir);
                io::save_png_gray(&dir.join(format!("p{seed}_{name}_point.png")), &r.point)?;
                io::save_png_gray(&dir.join(format!("p{seed}_{name}_diffuse.png")), &r.diffuse)?;
                let a = annotate(&r.diffuse, &det, 0.5 * sizes.d_large * s);
                io::save_png_rgb(&dir.join(format!("p{seed}_{name}_annotated.png")), &a)?;
            }
        }
    }
    println!("pooled: {pooled}");
    Ok(())
}
