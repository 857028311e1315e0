//! `granseg render` and `granseg count`: glue between the command line and granseg-imaging.
//!
//! `render INPUT` reads spheres from a run file's final state (`*.h5`, through
//! `granseg_h5::H5Reader`; sizes from its radii, the tube width from its config) or from a sphere
//! CSV (header `x_m,y_m,z_m,radius_m,id`, SI units) and writes one image (`--light point` or
//! `diffuse`) of one view, optionally the id buffer, the visible ground truth and the sphere list
//! as CSV. `count POINT.png DIFFUSE.png` finds and classifies the particles of an image pair;
//! `count --validate RUN.h5` renders the final state's top and bottom views, counts them and prints
//! the validation against the id buffers and the height rule.

use std::path::{Path, PathBuf};

use anyhow::Context;
use granseg_h5::H5Reader;
use granseg_imaging::{
    Camera, Container, Counter, HeightRule, Imperfections, RenderOptions, SizeClass, Sizes, Sphere, annotate,
    class_counts, io, render as render_view, validate_detections, validate_state, visible_truth,
};

use crate::UsageError;

/// Which view to render.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ViewArg {
    /// Down onto the top surface.
    Top,
    /// Up through the plate.
    Bottom,
    /// Onto the side wall y = 0.
    Side,
}

/// Which of the two images to write.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum LightArg {
    /// The point light source near the camera axis: a spot on every visible sphere.
    Point,
    /// Diffuse light: shaded disks.
    Diffuse,
}

/// Geometry and imperfection flags shared by `render` and `count`.
#[derive(Debug, Clone, clap::Args)]
pub struct ImagingFlags {
    /// Diameter of the large spheres, mm [default: from a run file's radii, else 2.38].
    #[arg(long)]
    pub d_large_mm: Option<f64>,
    /// Diameter of the small spheres, mm [default: from a run file's radii, else 1.19].
    #[arg(long)]
    pub d_small_mm: Option<f64>,
    /// Scale in pixels per d_L [default: 40 for top/bottom, 24 for side].
    #[arg(long)]
    pub px_per_dl: Option<f64>,
    /// σ of the Gaussian blur, pixels (the counter renders its templates with it too).
    #[arg(long, default_value_t = Imperfections::default().blur_sigma_px)]
    pub blur: f64,
}

/// Noise flags of a rendering.
#[derive(Debug, Clone, clap::Args)]
pub struct NoiseFlags {
    /// Camera noise σ, fraction of full scale.
    #[arg(long, default_value_t = Imperfections::default().noise_sigma)]
    pub noise: f64,
    /// Depth of the uneven illumination field (0 = even).
    #[arg(long, default_value_t = Imperfections::default().uneven)]
    pub uneven: f64,
    /// Seed of noise and illumination field (equal seeds give a matching point/diffuse pair).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// No noise, no blur, even illumination.
    #[arg(long)]
    pub clean: bool,
}

/// `granseg render`: one synthetic image of a run file's final state or a sphere list.
#[derive(Debug, Clone, clap::Args)]
pub struct RenderArgs {
    /// Run file (`.h5`, its final state) or sphere CSV (header `x_m,y_m,z_m,radius_m,id`).
    pub input: PathBuf,
    /// View direction.
    #[arg(long, value_enum, default_value = "top")]
    pub view: ViewArg,
    /// Illumination of the image written to `--output`.
    #[arg(long, value_enum, default_value = "point")]
    pub light: LightArg,
    /// The image to write (PNG).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write the id buffer (24-bit RGB PNG, value = id + 1, 0 = background).
    #[arg(long)]
    pub ids: Option<PathBuf>,
    /// Also write the visible spheres (ground truth) as CSV.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Also write the sphere list read from the input as a sphere CSV (to 0.1 µm).
    #[arg(long)]
    pub spheres_csv: Option<PathBuf>,
    /// Tube width, mm [default: from a run file's config, else 25].
    #[arg(long)]
    pub width_mm: Option<f64>,
    /// Side view: lowest height shown, mm.
    #[arg(long, default_value_t = 0.0)]
    pub z_min_mm: f64,
    /// Side view: highest height shown, mm [default: top of the highest sphere].
    #[arg(long)]
    pub z_max_mm: Option<f64>,
    /// Noise, illumination field, seed.
    #[command(flatten)]
    pub noise: NoiseFlags,
    /// Sizes, scale, blur.
    #[command(flatten)]
    pub imaging: ImagingFlags,
}

/// `granseg count`: find and classify particles in a point-light and a diffuse image, or
/// validate the counter on a run file's final state.
#[derive(Debug, Clone, clap::Args)]
pub struct CountArgs {
    /// The point-light PNG and the diffuse PNG of one view.
    #[arg(num_args = 0..=2, conflicts_with = "validate")]
    pub images: Vec<PathBuf>,
    /// Render the final state of this run file (top and bottom views), count, and print false
    /// positives, misses, misclassifications, the error rate over all particles and over large
    /// ones (docs/imaging.md), large-count error and n_t, n_b against the height rule.
    #[arg(long, value_name = "RUN.h5")]
    pub validate: Option<PathBuf>,
    /// Detections CSV to write (x_px,y_px,class,score_small,score_large).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Annotated PNG to write (circles on the large particles found).
    #[arg(long)]
    pub annotated: Option<PathBuf>,
    /// Ground-truth id buffer written by `render --ids` (validation of an image pair).
    #[arg(long, requires = "truth")]
    pub ids: Option<PathBuf>,
    /// Ground-truth visible spheres written by `render --truth` (validation of an image pair).
    #[arg(long, requires = "ids")]
    pub truth: Option<PathBuf>,
    /// `--validate`: tube width, mm [default: from the run file's config, else 25].
    #[arg(long)]
    pub width_mm: Option<f64>,
    /// `--validate`: noise, illumination field, seed of the renderings.
    #[command(flatten)]
    pub noise: NoiseFlags,
    /// Sizes, scale, blur.
    #[command(flatten)]
    pub imaging: ImagingFlags,
}

/// Spheres and what the input says about sizes and the tube.
struct Input {
    spheres: Vec<Sphere>,
    /// Diameters (large, small) from the run file's radii, metres.
    diameters: [Option<f64>; 2],
    /// Tube width from the run file's config, metres.
    width: Option<f64>,
}

fn is_run_file(path: &Path) -> bool {
    matches!(path.extension().and_then(|e| e.to_str()), Some("h5" | "hdf5"))
}

/// Reads the final state of a run file (docs/hdf5-layout.md, "Run files").
fn read_run_file(path: &Path) -> anyhow::Result<Input> {
    let r = H5Reader::open(path).map_err(|e| UsageError(format!("cannot open run file {}: {e}", path.display())))?;
    let shape = r.shape("final_state/position")?;
    if shape.len() != 2 || shape[1] != 3 {
        return Err(
            UsageError(format!("{}: final_state/position has shape {shape:?}, expected N×3", path.display())).into()
        );
    }
    let position = r.read_vec::<f64>("final_state/position")?;
    let radius = r.read_vec::<f64>("final_state/radius")?;
    let species = r.read_vec::<u8>("final_state/species")?;
    if radius.len() != shape[0] || species.len() != shape[0] {
        return Err(UsageError(format!("{}: final_state datasets disagree on N", path.display())).into());
    }
    let spheres: Vec<Sphere> = position
        .chunks(3)
        .zip(&radius)
        .enumerate()
        .map(|(k, (p, &radius))| Sphere { center: [p[0], p[1], p[2]], radius, id: k as u32 })
        .collect();
    let mean_d = |sp: u8| {
        let d: Vec<f64> = radius.iter().zip(&species).filter(|(_, s)| **s == sp).map(|(r, _)| 2.0 * r).collect();
        (!d.is_empty()).then(|| d.iter().sum::<f64>() / d.len() as f64)
    };
    let width = r
        .attr_str("/", "config_toml")
        .ok()
        .and_then(|t| granseg_physics::RunConfig::from_toml(&t).ok())
        .map(|c| c.container.width_mm * 1e-3);
    Ok(Input { spheres, diameters: [mean_d(0), mean_d(1)], width })
}

fn read_input(path: &Path) -> anyhow::Result<Input> {
    if is_run_file(path) {
        read_run_file(path)
    } else {
        let spheres = io::read_spheres_csv(path).map_err(|e| UsageError(e.to_string()))?;
        Ok(Input { spheres, diameters: [None, None], width: None })
    }
}

impl ImagingFlags {
    fn sizes(&self, input: [Option<f64>; 2]) -> anyhow::Result<Sizes> {
        let s = Sizes {
            d_large: self.d_large_mm.map(|d| d * 1e-3).or(input[0]).unwrap_or(Sizes::PAPER.d_large),
            d_small: self.d_small_mm.map(|d| d * 1e-3).or(input[1]).unwrap_or(Sizes::PAPER.d_small),
        };
        s.check().map_err(|e| UsageError(e.to_string()))?;
        Ok(s)
    }
}

impl NoiseFlags {
    fn options(&self, blur: f64) -> RenderOptions {
        let mut options = RenderOptions::clean();
        if !self.clean {
            options.imperfections =
                Imperfections { noise_sigma: self.noise, blur_sigma_px: blur, uneven: self.uneven, seed: self.seed };
        }
        options
    }
}

fn container(flag: Option<f64>, input: &Input) -> Container {
    let w = flag.map(|w| w * 1e-3).or(input.width).unwrap_or(Container::PAPER.lx);
    Container { lx: w, ly: w }
}

fn create(path: &Path) -> anyhow::Result<std::io::BufWriter<std::fs::File>> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    Ok(std::io::BufWriter::new(f))
}

/// Runs `granseg render`.
pub fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let input = read_input(&args.input)?;
    let sizes = args.imaging.sizes(input.diameters)?;
    let container = container(args.width_mm, &input);
    let spheres = &input.spheres;
    let default_scale = if matches!(args.view, ViewArg::Side) { 24.0 } else { 40.0 };
    let s = sizes.px_per_metre(args.imaging.px_per_dl.unwrap_or(default_scale));
    let camera = match args.view {
        ViewArg::Top => Camera::top(container, s)?,
        ViewArg::Bottom => Camera::bottom(container, s)?,
        ViewArg::Side => {
            let top = spheres.iter().map(|p| p.center[2] + p.radius).fold(0.0, f64::max);
            let z_max = args.z_max_mm.map_or(top, |z| z * 1e-3);
            Camera::side(container, [args.z_min_mm * 1e-3, z_max], s)?
        }
    };
    let options = args.noise.options(args.imaging.blur);
    let t = std::time::Instant::now();
    let r = render_view(spheres, &camera, &options)?;
    let dt = t.elapsed();
    match args.light {
        LightArg::Point => io::save_png_gray(&args.output, &r.point)?,
        LightArg::Diffuse => io::save_png_gray(&args.output, &r.diffuse)?,
    }
    if let Some(p) = &args.ids {
        io::save_ids_png(p, &r.ids)?;
    }
    let truth = visible_truth(spheres, &camera, &r.ids, &sizes, &options.illumination.point);
    if let Some(p) = &args.truth {
        io::write_truth_csv(create(p)?, &truth)?;
    }
    if let Some(p) = &args.spheres_csv {
        io::write_spheres_csv_compact(create(p)?, spheres)?;
    }
    let large = truth.iter().filter(|t| t.class == SizeClass::Large).count();
    println!(
        "rendered {} spheres, {}x{} px in {dt:.2?}; visible: {} small, {large} large",
        spheres.len(),
        camera.width,
        camera.height,
        truth.len() - large
    );
    Ok(())
}

/// Runs `granseg count`.
pub fn count(args: &CountArgs) -> anyhow::Result<()> {
    if let Some(run) = &args.validate {
        return validate(args, run);
    }
    let [point, diffuse] = args.images.as_slice() else {
        return Err(UsageError("count needs POINT.png DIFFUSE.png, or --validate RUN.h5".into()).into());
    };
    let sizes = args.imaging.sizes([None, None])?;
    let point = io::load_gray(point).map_err(|e| UsageError(e.to_string()))?;
    let diffuse = io::load_gray(diffuse).map_err(|e| UsageError(e.to_string()))?;
    let s = sizes.px_per_metre(args.imaging.px_per_dl.unwrap_or(40.0));
    let mut options = RenderOptions::clean();
    options.imperfections.blur_sigma_px = args.imaging.blur;
    let counter = Counter::for_rendering(sizes, s, &options)?;
    let det = counter.count(&point, &diffuse)?;
    let (small, large) = class_counts(&det);
    println!("found {} particles: {small} small, {large} large", det.len());
    if let Some(p) = &args.csv {
        io::write_detections_csv(create(p)?, &det)?;
    }
    if let Some(p) = &args.annotated {
        io::save_png_rgb(p, &annotate(&diffuse, &det, 0.5 * sizes.d_large * s))?;
    }
    if let (Some(ids), Some(truth)) = (&args.ids, &args.truth) {
        let ids = io::load_ids_png(ids)?;
        let truth = io::read_truth_csv(truth)?;
        println!("validation: {}", validate_detections(&det, &truth, &ids));
    }
    Ok(())
}

/// `count --validate RUN.h5`.
fn validate(args: &CountArgs, run: &Path) -> anyhow::Result<()> {
    if !is_run_file(run) {
        return Err(UsageError(format!("--validate expects a run file (.h5), got {}", run.display())).into());
    }
    let input = read_run_file(run)?;
    let sizes = args.imaging.sizes(input.diameters)?;
    let container = container(args.width_mm, &input);
    let options = args.noise.options(args.imaging.blur);
    let px_per_dl = args.imaging.px_per_dl.unwrap_or(40.0);
    // base z = 0: the plate at rest (docs/hdf5-layout.md)
    let v = validate_state(&input.spheres, container, sizes, 0.0, px_per_dl, &options, &HeightRule::default())?;
    println!(
        "{}: final state, {} spheres, tube {:.2} mm, {px_per_dl} px per d_L",
        run.display(),
        input.spheres.len(),
        container.lx * 1e3
    );
    for (name, iv) in [("top", &v.top), ("bottom", &v.bottom)] {
        println!(
            "{name:<6}  visible {} small + {} large; false positives {}, misses {}, misclassified {} \
             (large→small {}, small→large {}); error rate {:.2}%; large error rate {:.2}% \
             ({} large missed, {} false large); large count {} vs {} visible, error {:.2}%",
            iv.visible_small,
            iv.visible_large,
            iv.false_positives,
            iv.misses(),
            iv.misclassified(),
            iv.large_as_small,
            iv.small_as_large,
            100.0 * iv.error_rate(),
            100.0 * iv.large_error_rate(),
            iv.misses_large,
            iv.false_positives_large,
            iv.found_large,
            iv.visible_large,
            100.0 * iv.large_count_error(),
        );
    }
    let p = |tb: &granseg_imaging::TopBottom| tb.p().map_or("n/a".to_string(), |p| format!("{p:.3}"));
    println!("images       n_t = {}, n_b = {}, p = {}", v.images.n_t, v.images.n_b, p(&v.images));
    println!(
        "height rule  n_t = {}, n_b = {}, p = {} (bottom: centre < 0.7 d_L above z = 0; top: > 0.3 d_L above the small mean)",
        v.heights.n_t,
        v.heights.n_b,
        p(&v.heights)
    );
    Ok(())
}
