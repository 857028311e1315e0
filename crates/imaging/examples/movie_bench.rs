//! Renders side-view movie frames of the typical sample (128 large + 1024 small spheres
//! deposited in the paper's tube) with the default movie options, one `FrameRenderer` for all
//! frames and no id buffers (as the figures' runner films), and detects their features: a
//! fixed load for measuring the movie renderer's and the detector's work (`valgrind
//! --tool=callgrind` counts its instructions; docs/imaging.md, "Movies and tracking", "Cost").
//!
//! `cargo run -p granseg-imaging --release --example movie_bench -- [FRAMES] [--no-detect]
//! [--dump FILE]` (default 20 frames; the packing rises by 0.1 mm per frame, so every frame
//! differs; `--dump` writes the frames' grey levels one after the other, to compare renderers).

use std::time::Instant;

use granseg_imaging::movie::{Focus, FrameRenderer, MovieOptions};
use granseg_imaging::track::Detector;
use granseg_imaging::{Camera, Container, Sizes, packing};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut frames = 20usize;
    let mut detect = true;
    let mut dump: Option<std::fs::File> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--no-detect" {
            detect = false;
        } else if a == "--dump" {
            dump = Some(std::fs::File::create(args.next().ok_or("--dump needs a file")?)?);
        } else {
            frames = a.parse().map_err(|_| format!("FRAMES = {a}: must be a whole number"))?;
        }
    }
    let sizes = Sizes::PAPER;
    let container = Container::PAPER;
    let spheres = packing::deposit(container, &[sizes.d_large, sizes.d_small], &[128, 1024], 50, 7)?;
    let s = sizes.px_per_metre(24.0);
    let camera = Camera::side(container, [-0.5 * sizes.d_large, 0.045 - 0.5 * sizes.d_large], s)?;
    let options = MovieOptions::default();
    let detector = Detector::calibrate(sizes, s, &options, 0.5 * sizes.d_large)?;
    let mut renderer = FrameRenderer::new(&camera, &options)?;
    let (mut render_s, mut detect_s, mut features) = (0.0, 0.0, 0usize);
    for k in 0..frames {
        let lift = 1e-4 * k as f64;
        let moved: Vec<_> = spheres
            .iter()
            .map(|sp| {
                let mut sp = *sp;
                sp.center[2] += lift;
                sp
            })
            .collect();
        let t = Instant::now();
        let image = renderer.render_image(&moved, Focus::Depth(0.0), k as u64)?;
        render_s += t.elapsed().as_secs_f64();
        if let Some(d) = dump.as_mut() {
            std::io::Write::write_all(d, image.as_raw())?;
        }
        if detect {
            let t = Instant::now();
            features += detector.detect(&image).len();
            detect_s += t.elapsed().as_secs_f64();
        }
    }
    println!(
        "{frames} frames of {} x {} px: render {:.1} ms per frame, detect {:.1} ms per frame ({features} features)",
        camera.width,
        camera.height,
        1e3 * render_s / frames as f64,
        1e3 * detect_s / frames as f64
    );
    Ok(())
}
