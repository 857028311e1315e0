//! Writes a side-by-side picture of one bottom view rendered with the idealised camera and with
//! the default (experiment-like) camera, both without noise: point-light image above, diffuse image below, a crop of
//! `SIZE × SIZE` px of each (docs/imaging.md shows it).
//!
//! `cargo run -p granseg-imaging --release --example camera_compare -- SPHERES.csv OUT.png`
//! (a sphere CSV of the typical sample, e.g. `crates/imaging/tests/data/engine_seed13.csv`).

use granseg_imaging::{Camera, Container, RenderOptions, Sizes, io, render};
use image::{GrayImage, imageops};

/// Side of each crop, pixels.
const SIZE: u32 = 200;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let input = std::path::PathBuf::from(args.next().ok_or("usage: camera_compare SPHERES.csv OUT.png")?);
    let out = std::path::PathBuf::from(args.next().ok_or("usage: camera_compare SPHERES.csv OUT.png")?);
    let spheres = io::read_spheres_csv(&input)?;
    let camera = Camera::bottom(Container::PAPER, Sizes::PAPER.px_per_metre(40.0))?;
    let after = RenderOptions::clean();
    let before = after.with_ideal_optics();
    let gap = 6;
    let mut canvas = GrayImage::from_pixel(2 * SIZE + gap, 2 * SIZE + gap, image::Luma([255]));
    for (col, options) in [before, after].iter().enumerate() {
        let r = render(&spheres, &camera, options)?;
        for (row, img) in [&r.point, &r.diffuse].into_iter().enumerate() {
            let crop = imageops::crop_imm(img, 60, 60, SIZE, SIZE).to_image();
            imageops::replace(
                &mut canvas,
                &crop,
                i64::from(col as u32 * (SIZE + gap)),
                i64::from(row as u32 * (SIZE + gap)),
            );
        }
    }
    io::save_png_gray(&out, &canvas)?;
    Ok(())
}
