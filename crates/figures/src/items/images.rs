//! Image figures: the counter's annotated bottom view (Fig. 1 right) and side views at maximum
//! expansion (Fig. 2, frames of the high-speed camera's renderer, `granseg_imaging::movie`),
//! rendered from stored run states with the imaging crate.

use granseg_imaging::movie::{Focus, MovieOptions, render_frame};
use granseg_imaging::{
    Camera, Container, Counter, DISK_VISIBLE_FRACTION, RenderOptions, SizeClass, Sizes, Sphere, annotate, render,
    validate_detections, visible_truth_by_disk,
};
use granseg_physics::config::Lateral;
use image::{DynamicImage, RgbImage};

use super::{first, point_gamma};
use granseg_observables::Dataset;

use crate::error::Result;
use crate::figure::{Context, Figure};
use crate::output::{FigureOutput, rgb_image};
use crate::plot::Plot;
use crate::quality::Quality;
use crate::result::RunResult;
use crate::runner::IMAGE_PX_PER_D_LARGE;
use crate::samples::SampleId;
use crate::spec::RunSpec;

fn spheres(positions: &[[f64; 3]], radii: &[f64]) -> Vec<Sphere> {
    positions.iter().zip(radii).enumerate().map(|(i, (p, r))| Sphere { center: *p, radius: *r, id: i as u32 }).collect()
}

fn sizes_of(radii: &[f64], species: &[u8]) -> Sizes {
    let d = |s: u8| radii.iter().zip(species).find(|(_, k)| **k == s).map_or(f64::NAN, |(r, _)| 2.0 * r);
    Sizes { d_large: d(0), d_small: d(1) }
}

// ---- Fig. 1 -------------------------------------------------------------------------------

fn fig01_runs(q: Quality) -> Vec<RunSpec> {
    point_gamma(q, SampleId::Typical, Lateral::Walls, 15.0, 2.5).into_iter().take(1).collect()
}

fn fig01(ctx: &Context<'_>) -> Result<FigureOutput> {
    let r: &RunResult = first(ctx, &fig01_runs(ctx.quality))?;
    let sizes = sizes_of(&r.radii_m, &r.species);
    let s = sizes.px_per_metre(IMAGE_PX_PER_D_LARGE);
    let options = RenderOptions::noisy(1);
    let camera = Camera::bottom(Container::PAPER, s)?;
    let rendered = render(&spheres(&r.positions_m, &r.radii_m), &camera, &options)?;
    // the figures' counter: the disk rule on, as for every figure's image counts
    let counter = Counter::for_rendering_by_disk(sizes, s, &options, DISK_VISIBLE_FRACTION)?;
    let detections = counter.count(&rendered.point, &rendered.diffuse)?;
    let truth = visible_truth_by_disk(
        &spheres(&r.positions_m, &r.radii_m),
        &camera,
        &rendered.ids,
        &sizes,
        &options.illumination.point,
        DISK_VISIBLE_FRACTION,
    );
    let v = validate_detections(&detections, &truth, &rendered.ids);
    let annotated = annotate(&rendered.diffuse, &detections, 0.5 * sizes.d_large * s);
    let large: Vec<_> = detections.iter().filter(|d| d.class == SizeClass::Large).collect();
    let point_rgb = DynamicImage::ImageLuma8(rendered.point.clone()).to_rgb8();
    let mut out = FigureOutput::new(Plot::Images {
        title: format!(
            "Fig. 1 (right): bottom view, {} large particles found (visible: {})",
            v.found_large, v.visible_large
        ),
        images: vec![
            ("point light".into(), point_rgb.clone()),
            ("diffuse light, large particles found circled".into(), annotated.clone()),
        ],
    });
    out.arrays = vec![
        rgb_image("annotated", "diffuse-light bottom view with circles on the large particles found (RGB)", &annotated),
        rgb_image("point_light", "point-light bottom view (grey as RGB)", &point_rgb),
        Dataset::vector("large_x", "px", "column of each large particle found", large.iter().map(|d| d.x).collect()),
        Dataset::vector("large_y", "px", "row of each large particle found", large.iter().map(|d| d.y).collect()),
        Dataset::scalar("found_large", "1", "large particles found by the counter", v.found_large as f64),
        Dataset::scalar(
            "visible_large",
            "1",
            "large particles visible (id buffer; half the spot and half the disk shown)",
            v.visible_large as f64,
        ),
        Dataset::scalar(
            "large_count_error",
            "1",
            "|found − visible| / visible, large particles",
            v.large_count_error(),
        )
        .missing("NaN if no large particle is visible"),
        Dataset::scalar("error_rate", "1", "counter errors per visible particle", v.error_rate())
            .missing("NaN if no particle is visible"),
    ];
    out.attr_f64("px_per_d_large", IMAGE_PX_PER_D_LARGE);
    out.attr_str("run_key", &r.key);
    out.attr_str("state", "final state (at rest) of the typical sample after 15 Hz, Γ 2.5");
    Ok(out)
}

pub(crate) const FIG01: Figure = Figure {
    id: "fig01_setup",
    paper: "Fig. 1 (right)",
    label: "setup",
    content: "bottom-view image with the large particles found marked by circles",
    runs: fig01_runs,
    assemble: fig01,
};

// ---- Fig. 2 -------------------------------------------------------------------------------

/// The four drives of Fig. 2: (f, Γ); the paper's labels give f and A.
const FIG02_DRIVES: [(f64, f64); 4] = [(80.0, 20.0), (15.0, 1.7), (15.0, 2.5), (15.0, 7.0)];

/// Side-view scale of the high-speed camera (§IV A): 24 px per d_L.
const SIDE_PX_PER_D_LARGE: f64 = 24.0;

fn fig02_runs(q: Quality) -> Vec<RunSpec> {
    FIG02_DRIVES
        .iter()
        .flat_map(|&(f, g)| point_gamma(q, SampleId::Typical, Lateral::Walls, f, g).into_iter().take(1))
        .collect()
}

fn fig02(ctx: &Context<'_>) -> Result<FigureOutput> {
    let q = ctx.quality;
    let mut images = Vec::new();
    let mut arrays = Vec::new();
    for (f, g) in FIG02_DRIVES {
        let spec = &point_gamma(q, SampleId::Typical, Lateral::Walls, f, g)[0];
        let r = ctx.result(spec)?;
        let pos = r.values("expansion/position")?;
        let radii = r.values("expansion/radius")?.to_vec();
        let species: Vec<u8> = r.values("expansion/species")?.iter().map(|s| *s as u8).collect();
        let positions: Vec<[f64; 3]> = pos.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let plate = r.scalar("expansion/plate_z")?;
        let sizes = sizes_of(&radii, &species);
        let s = sizes.px_per_metre(SIDE_PX_PER_D_LARGE);
        // One-eighth of the tube's length (45 mm), from just below the plate's lowest position.
        let z0 = plate.min(0.0) - 0.002;
        let camera = Camera::side(Container::PAPER, [z0, z0 + 0.045], s)?;
        // the high-speed camera's frame: bar light, focus on the wall, its depth of field
        let frame =
            render_frame(&spheres(&positions, &radii), &camera, &MovieOptions::default(), Focus::Depth(0.0), 0)?;
        let rgb: RgbImage = DynamicImage::ImageLuma8(frame.image).to_rgb8();
        let a = spec.amplitude_d_large();
        let name = format!("f{f}_gamma{g}");
        arrays.push(rgb_image(
            &format!("{name}/side_view"),
            "high-speed camera frame of the wall y = 0 (granseg_imaging::movie, default options) in the most expanded sampled state (RGB)",
            &rgb,
        ));
        arrays.push(Dataset::scalar(&format!("{name}/amplitude"), "d_L", "plate amplitude A", a));
        arrays.push(Dataset::scalar(&format!("{name}/time"), "s", "time of the state", r.scalar("expansion/time")?));
        arrays.push(Dataset::scalar(
            &format!("{name}/mean_height"),
            "m",
            "mean centre height of all particles in that state",
            r.scalar("expansion/mean_height")?,
        ));
        images.push((format!("{f} Hz, A = {a:.2} d_L (Γ {g})"), rgb));
    }
    let mut out = FigureOutput::new(Plot::Images {
        title: "Fig. 2: side views at maximum expansion (128 L + 1024 S, d_L/d_S = 2)".into(),
        images,
    });
    out.arrays = arrays;
    out.attr_f64("px_per_d_large", SIDE_PX_PER_D_LARGE);
    Ok(out)
}

pub(crate) const FIG02: Figure = Figure {
    id: "fig02_high_speed",
    paper: "Fig. 2",
    label: "fig:high_speed",
    content: "side views at maximum expansion: (80 Hz, Γ 20), (15 Hz, Γ 1.7), (15 Hz, Γ 2.5), (15 Hz, Γ 7); typical sample",
    runs: fig02_runs,
    assemble: fig02,
};
