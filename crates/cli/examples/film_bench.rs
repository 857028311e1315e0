//! Renders the frames of a movie of `granseg movie` again from its stored truth (positions and
//! radii) with the default movie options and one `FrameRenderer`, as the figures' runner films:
//! a fixed load of a filmed bed in flight for measuring the renderer (docs/imaging.md, "Cost").
//!
//! `cargo run -p granseg --release --example film_bench -- MOVIE.h5 [--frames N] [--dump FILE]` (the first N frames; `--dump`
//! writes the frames' grey levels one after the other, to compare renderers).

use std::time::Instant;

use granseg_h5::H5Reader;
use granseg_imaging::movie::{Focus, FrameRenderer, MovieOptions};
use granseg_imaging::{Camera, Sphere, View};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: film_bench MOVIE.h5 [--frames N] [--dump FILE]")?;
    let (mut dump, mut limit) = (None, usize::MAX);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--dump" => dump = Some(std::fs::File::create(args.next().ok_or("--dump needs a file")?)?),
            "--frames" => limit = args.next().ok_or("--frames needs a number")?.parse()?,
            _ => return Err(format!("unknown argument {a}").into()),
        }
    }
    let r = H5Reader::open(&path)?;
    let shape = r.shape("frames")?;
    let (n, h, w) = (shape[0].min(limit), shape[1], shape[2]);
    let f = |name: &str| r.attr_f64("/", name);
    let camera = Camera {
        view: View::Side,
        px_per_metre: f("px_per_metre")?,
        u_min: f("u_min_m")?,
        v_max: f("v_max_m")?,
        width: w as u32,
        height: h as u32,
    };
    let pos = r.read_vec::<f64>("truth/position")?;
    let radii = r.read_vec::<f64>("truth/radius")?;
    let np = radii.len();
    let mut renderer = FrameRenderer::new(&camera, &MovieOptions::default())?;
    let t = Instant::now();
    for k in 0..n {
        let spheres: Vec<Sphere> = (0..np)
            .map(|i| {
                let p = &pos[(k * np + i) * 3..(k * np + i) * 3 + 3];
                Sphere { center: [p[0], p[1], p[2]], radius: radii[i], id: i as u32 }
            })
            .collect();
        let image = renderer.render_image(&spheres, Focus::Depth(0.0), k as u64)?;
        if let Some(d) = dump.as_mut() {
            std::io::Write::write_all(d, image.as_raw())?;
        }
    }
    println!("{n} frames of {w} x {h} px: render {:.2} ms per frame", 1e3 * t.elapsed().as_secs_f64() / n as f64);
    Ok(())
}
