//! `granseg render` and `granseg count`: glue between the command line and granseg-imaging.
//!
//! `render INPUT` reads spheres from a run file's final state (`*.h5`, through
//! `granseg_h5::H5Reader`; sizes from its radii, the tube width from its config) or from a sphere
//! CSV (header `x_m,y_m,z_m,radius_m,id`, SI units) and writes one image (`--light point` or
//! `diffuse`) of one view, optionally the id buffer, the visible ground truth and the sphere list
//! as CSV. `count POINT.png DIFFUSE.png` finds and classifies the particles of an image pair;
//! `count --validate RUN.h5` renders the final state's top and bottom views, counts them and prints
//! the validation against the id buffers and the height rule; `count --calibrate RUN.h5 …` does
//! that for many run files and calibrates the height rule's cutoffs against the image counts
//! (`granseg_imaging::calibrate`), optionally writing the result as HDF5 (`-o`).

use std::path::{Path, PathBuf};

use anyhow::Context;
use granseg_h5::H5Reader;
use granseg_h5::H5Writer;
use granseg_imaging::{
    Calibration, CalibrationState, Camera, Container, Counter, CutoffGrid, HeightRule, Imperfections,
    MAX_LARGE_MONOLAYERS, Objective, RenderOptions, SizeClass, Sizes, Sphere, TopRule, annotate,
    calibrate as calibrate_cutoffs, class_counts, io, large_monolayers, render as render_view, validate_detections,
    validate_state_by_disk, visible_truth,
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
    #[arg(num_args = 0..=2, conflicts_with_all = ["validate", "calibrate"])]
    pub images: Vec<PathBuf>,
    /// Calibrate the height rule's cutoffs against the image counts (the paper's §III C) over
    /// the final states of these run files (at least two, one diameter ratio): render each
    /// state's top and bottom views (noise seeded by the run's seed, as the figures do), count
    /// them, and find the bottom and top cutoffs (d_L) whose height counts match the image
    /// counts best (docs/imaging.md).
    #[arg(long, value_name = "RUN.h5", num_args = 1.., conflicts_with = "validate")]
    pub calibrate: Vec<PathBuf>,
    /// `--calibrate`: write the mismatch over the cutoff grid, the optimum and its bootstrap,
    /// and the counts to this HDF5 file.
    #[arg(short = 'o', long, value_name = "CAL.h5")]
    pub output: Option<PathBuf>,
    /// `--calibrate`: bootstrap resamples of the runs for the optimum's uncertainty.
    #[arg(long, default_value_t = 1000)]
    pub bootstrap: usize,
    /// `--calibrate`: what the cutoffs minimise: `counts`, the rms over runs of the count
    /// differences of each view (the same particles counted, as Fig. 3 compares n_t and n_b), or
    /// `p`, the rms over drives of the difference of the two methods' p (docs/imaging.md).
    #[arg(long, value_enum, default_value_t = CalibrationObjective::Counts)]
    pub objective: CalibrationObjective,
    /// `--calibrate`: how the calibrated rule counts at the top: `cover`, the default and the
    /// figures' (the spheres above rise at most the top cutoff above the apex over the central
    /// disk; docs/imaging.md), or `small-mean`, the paper's (centre more than the top cutoff
    /// above the small spheres' mean height).
    #[arg(long, value_enum, default_value_t = CalibrationTopRule::Cover)]
    pub top_rule: CalibrationTopRule,
    /// `--calibrate`: keep runs whose large spheres fill more than one layer of the view
    /// (`granseg_imaging::MAX_LARGE_MONOLAYERS`); by default they are left out, because the
    /// height rule counts the large spheres hidden under the layer a view shows.
    #[arg(long)]
    pub all_depths: bool,
    /// Render with the idealised camera: everything in focus, no shadows, no fall-off.
    #[arg(long)]
    pub ideal_camera: bool,
    /// Numerical aperture of the lens (depth of field; 0 = all in focus) [default: the
    /// camera's, docs/imaging.md].
    #[arg(long, value_name = "NA")]
    pub aperture: Option<f64>,
    /// `--validate`, `--calibrate`: count a sphere as visible only when at least this fraction
    /// of its disk shows, in the ground truth and in the counter alike (0 = by the spot alone;
    /// the default, 0.5, is the disk rule of docs/imaging.md, which the figures count by).
    #[arg(long, value_name = "FRACTION", default_value_t = granseg_imaging::DISK_VISIBLE_FRACTION, value_parser = fraction)]
    pub min_disk: f64,
    /// `--calibrate`: calibrate against the id buffers' counts of visible large spheres (the
    /// ground truth of the visibility rule) instead of the counter's: the calibration as it
    /// would come out with a counter without errors.
    #[arg(long)]
    pub truth_counts: bool,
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
    let r = H5Reader::open(path).map_err(|e| UsageError(format!("cannot open run file {e}")))?;
    for name in ["final_state/position", "final_state/radius", "final_state/species"] {
        if r.kind(name).ok().flatten().is_none() {
            return Err(UsageError(format!("{}: no final state ({name} is missing)", path.display())).into());
        }
    }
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
    let config = r.attr_str("/", "config_toml").ok().and_then(|t| granseg_physics::RunConfig::from_toml(&t).ok());
    let width = config.as_ref().map(|c| c.container.width_mm * 1e-3);
    // the final state lies in the run's tube: within its walls (periodic sides have none),
    // below its top and as far below the plate
    if let Some(c) = &config {
        let (w, height) = (c.container.width_mm * 1e-3, c.container.height_mm * 1e-3);
        let walls = (c.container.lateral == granseg_physics::Lateral::Walls).then_some([w, w]);
        check_in_tube(path, &spheres, walls, Some([-height, height]))?;
    }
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

/// Largest Gaussian blur σ of `--blur`, in pixels (the renderer's own limit).
pub const MAX_BLUR_PX: f64 = granseg_imaging::MAX_BLUR_SIGMA_PX;
/// Largest scale of `--px-per-dl`, in pixels per d_L.
pub const MAX_PX_PER_DL: f64 = 500.0;
/// Most pixels of one rendered image (a 25 mm tube at 40 px per d_L has 176 400).
pub const MAX_PIXELS: f64 = 5e7;

/// `flag` = `value` must be finite and in `[lo, hi]`.
fn check_range(flag: &str, value: f64, lo: f64, hi: f64) -> anyhow::Result<()> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(UsageError(format!("{flag} = {value}: must be in [{lo}, {hi}]")).into())
    }
}

impl ImagingFlags {
    /// The flags' documented ranges: sizes in (0, 100] mm, scale in (0, 500] px per d_L, blur σ
    /// in [0, 20] px.
    fn check(&self) -> anyhow::Result<()> {
        for (flag, v) in [("--d-large-mm", self.d_large_mm), ("--d-small-mm", self.d_small_mm)] {
            if let Some(d) = v
                && !(d.is_finite() && d > 0.0 && d <= 100.0)
            {
                return Err(UsageError(format!("{flag} = {d}: must be in (0, 100]")).into());
            }
        }
        if let Some(s) = self.px_per_dl
            && !(s.is_finite() && s > 0.0 && s <= MAX_PX_PER_DL)
        {
            return Err(UsageError(format!("--px-per-dl = {s}: must be in (0, {MAX_PX_PER_DL}]")).into());
        }
        check_range("--blur", self.blur, 0.0, MAX_BLUR_PX)
    }
}

impl NoiseFlags {
    /// Noise σ and illumination depth in [0, 1].
    fn check(&self) -> anyhow::Result<()> {
        check_range("--noise", self.noise, 0.0, 1.0)?;
        check_range("--uneven", self.uneven, 0.0, 1.0)
    }
}

/// The tube width of `--width-mm` in (0, 1000] mm.
fn check_width(width_mm: Option<f64>) -> anyhow::Result<()> {
    match width_mm {
        Some(w) if !(w.is_finite() && w > 0.0 && w <= 1000.0) => {
            Err(UsageError(format!("--width-mm = {w}: must be in (0, 1000]")).into())
        }
        _ => Ok(()),
    }
}

/// Every sphere valid and no larger than the tube (a radius in mm written as metres would
/// otherwise make a sphere wider than the image), and an image of at most [`MAX_PIXELS`].
/// Every sphere of `spheres` is finite and lies in the tube, its centre at most its radius
/// beyond the walls `walls` (the sides along x and y, from 0) and the heights `heights` (z)
/// where they are given: a centre beyond them is no sphere of this tube.
fn check_in_tube(
    input: &Path,
    spheres: &[Sphere],
    walls: Option<[f64; 2]>,
    heights: Option<[f64; 2]>,
) -> anyhow::Result<()> {
    for p in spheres {
        p.check().map_err(|e| UsageError(format!("{}: {e}", input.display())))?;
        let lateral = walls.map(|[lx, ly]| [("x", p.center[0], 0.0, lx), ("y", p.center[1], 0.0, ly)]);
        let vertical = heights.map(|[lo, hi]| ("z", p.center[2], lo, hi));
        for (axis, x, lo, hi) in lateral.into_iter().flatten().chain(vertical) {
            if !(lo - p.radius..=hi + p.radius).contains(&x) {
                return Err(UsageError(format!(
                    "{}: sphere {} has {axis} = {x} m: outside the tube ({axis} in [{lo}, {hi}] m)",
                    input.display(),
                    p.id
                ))
                .into());
            }
        }
    }
    Ok(())
}

/// The spheres of `render`'s input: in the tube of `container`, none wider than half of it.
fn check_spheres(input: &Path, spheres: &[Sphere], container: Container) -> anyhow::Result<()> {
    check_in_tube(input, spheres, Some([container.lx, container.ly]), None)?;
    for p in spheres {
        if p.radius > 0.5 * container.lx.max(container.ly) {
            return Err(UsageError(format!(
                "{}: sphere {} has radius_m = {}: must be at most half the tube width ({} m)",
                input.display(),
                p.id,
                p.radius,
                0.5 * container.lx.max(container.ly)
            ))
            .into());
        }
    }
    Ok(())
}

/// The image of `camera` is small enough to render.
fn check_image(camera: &Camera) -> anyhow::Result<()> {
    let pixels = camera.width as f64 * camera.height as f64;
    if pixels > MAX_PIXELS {
        return Err(UsageError(format!(
            "the image would have {}×{} pixels; at most {MAX_PIXELS:e} are allowed (lower --px-per-dl, or --z-max-mm for a side view)",
            camera.width, camera.height
        ))
        .into());
    }
    Ok(())
}

/// Runs `granseg render`.
pub fn render(args: &RenderArgs) -> anyhow::Result<()> {
    args.imaging.check()?;
    args.noise.check()?;
    check_width(args.width_mm)?;
    for (flag, v) in [("--z-min-mm", Some(args.z_min_mm)), ("--z-max-mm", args.z_max_mm)] {
        if let Some(z) = v
            && !(z.is_finite() && z.abs() <= 1e4)
        {
            return Err(UsageError(format!("{flag} = {z}: must be in [-1e4, 1e4]")).into());
        }
    }
    let input = read_input(&args.input)?;
    let sizes = args.imaging.sizes(input.diameters)?;
    let container = container(args.width_mm, &input);
    let spheres = &input.spheres;
    let default_scale = if matches!(args.view, ViewArg::Side) { 24.0 } else { 40.0 };
    let s = sizes.px_per_metre(args.imaging.px_per_dl.unwrap_or(default_scale));
    check_spheres(&args.input, spheres, container)?;
    let camera = match args.view {
        ViewArg::Top => Camera::top(container, s),
        ViewArg::Bottom => Camera::bottom(container, s),
        ViewArg::Side => {
            let top = spheres.iter().map(|p| p.center[2] + p.radius).fold(0.0, f64::max);
            let z_max = args.z_max_mm.map_or(top, |z| z * 1e-3);
            Camera::side(container, [args.z_min_mm * 1e-3, z_max], s)
        }
    }
    .map_err(|e| {
        UsageError(format!("{}: {e} (lower --px-per-dl, or --z-max-mm for a side view)", args.input.display()))
    })?;
    check_image(&camera)?;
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
    args.imaging.check()?;
    args.noise.check()?;
    check_width(args.width_mm)?;
    if let Some(na) = args.aperture {
        check_range("--aperture", na, 0.0, 1.0)?;
    }
    if let Some(run) = &args.validate {
        return validate(args, run);
    }
    if !args.calibrate.is_empty() {
        return calibrate(args);
    }
    if args.output.is_some() {
        return Err(UsageError("-o/--output is for --calibrate".into()).into());
    }
    let [point, diffuse] = args.images.as_slice() else {
        return Err(UsageError("count needs POINT.png DIFFUSE.png, or --validate RUN.h5".into()).into());
    };
    let sizes = args.imaging.sizes([None, None])?;
    let point = io::load_gray(point).map_err(|e| UsageError(e.to_string()))?;
    let diffuse = io::load_gray(diffuse).map_err(|e| UsageError(e.to_string()))?;
    if point.width() as f64 * point.height() as f64 > MAX_PIXELS {
        return Err(UsageError(format!(
            "{}: {}×{} pixels; at most {MAX_PIXELS:e} are allowed",
            args.images[0].display(),
            point.width(),
            point.height()
        ))
        .into());
    }
    if point.dimensions() != diffuse.dimensions() {
        return Err(UsageError(format!(
            "{}: {}×{} pixels, but the point-light image {} has {}×{}",
            args.images[1].display(),
            diffuse.width(),
            diffuse.height(),
            args.images[0].display(),
            point.width(),
            point.height()
        ))
        .into());
    }
    let ids = match &args.ids {
        Some(path) => {
            let ids = io::load_ids_png(path).map_err(|e| UsageError(e.to_string()))?;
            if (ids.width(), ids.height()) != point.dimensions() {
                return Err(UsageError(format!(
                    "--ids = {}: {}×{} pixels, but the images have {}×{}",
                    path.display(),
                    ids.width(),
                    ids.height(),
                    point.width(),
                    point.height()
                ))
                .into());
            }
            Some(ids)
        }
        None => None,
    };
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
    if let (Some(ids), Some(truth)) = (ids, &args.truth) {
        let truth = io::read_truth_csv(truth).map_err(|e| UsageError(e.to_string()))?;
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
    let mut options = args.noise.options(args.imaging.blur);
    if args.ideal_camera {
        options = options.with_ideal_optics();
    }
    if let Some(na) = args.aperture {
        options.optics.aperture_na = na;
    }
    let px_per_dl = args.imaging.px_per_dl.unwrap_or(40.0);
    // base z = 0: the plate at rest (docs/hdf5-layout.md)
    let v = validate_state_by_disk(
        &input.spheres,
        container,
        sizes,
        0.0,
        px_per_dl,
        &options,
        &HeightRule::default(),
        args.min_disk,
    )
    .map_err(|e| UsageError(format!("{}: {e}", run.display())))?;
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

/// One run file read for `--calibrate`: its spheres (periodic positions wrapped into the
/// window, as the figures do), sizes, tube, seed and drive.
struct CalibrationRun {
    path: PathBuf,
    spheres: Vec<Sphere>,
    sizes: Sizes,
    container: Container,
    seed: u64,
    drive: String,
    /// Lateral sides of a periodic box, metres; `None` for walls.
    period: Option<[f64; 2]>,
}

fn read_calibration_run(path: &Path, args: &CountArgs) -> anyhow::Result<CalibrationRun> {
    if !is_run_file(path) {
        return Err(UsageError(format!("--calibrate expects run files (.h5), got {}", path.display())).into());
    }
    let mut input = read_run_file(path)?;
    let text = H5Reader::open(path)
        .and_then(|r| r.attr_str("/", "config_toml"))
        .map_err(|e| UsageError(format!("{}: no run config (root attribute config_toml): {e}", path.display())))?;
    let (config, validated) = granseg_physics::RunConfig::parse(&text)
        .map_err(|e| UsageError(format!("{}: its config_toml does not parse: {e}", path.display())))?;
    let sizes = args.imaging.sizes(input.diameters)?;
    let container = container(args.width_mm, &input);
    let periodic = validated.setup.boundary != granseg_physics::Lateral::Walls;
    if periodic {
        for s in &mut input.spheres {
            s.center[0] = s.center[0].rem_euclid(container.lx);
            s.center[1] = s.center[1].rem_euclid(container.ly);
        }
    }
    let g = config.container.gravity_m_s2;
    let drive = validated
        .stages
        .iter()
        .filter(|s| s.frequency_hz > 0.0)
        .find(|s| s.name == "measure")
        .or_else(|| validated.stages.iter().rfind(|s| s.frequency_hz > 0.0))
        .map_or("no drive".to_string(), |s| {
            let gamma = (std::f64::consts::TAU * s.frequency_hz).powi(2) * s.amplitude_m / g;
            format!("{:.0} Hz, Γ {gamma:.1}", s.frequency_hz)
        });
    let period = periodic.then_some([container.lx, container.ly]);
    Ok(CalibrationRun {
        path: path.to_path_buf(),
        spheres: input.spheres,
        sizes,
        container,
        seed: config.seed,
        drive,
        period,
    })
}

/// The calibration's objective on the command line ([`Objective`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CalibrationObjective {
    /// Each view's count agrees, run by run.
    Counts,
    /// The two methods' p agree, drive by drive.
    P,
}

impl From<CalibrationObjective> for Objective {
    fn from(o: CalibrationObjective) -> Objective {
        match o {
            CalibrationObjective::P => Objective::P,
            CalibrationObjective::Counts => Objective::Counts,
        }
    }
}

/// The calibration's top rule on the command line ([`TopRule`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CalibrationTopRule {
    /// The paper's: centre above the small spheres' mean height plus the cutoff.
    SmallMean,
    /// Covered by at most the cutoff over the central disk.
    Cover,
}

impl From<CalibrationTopRule> for TopRule {
    fn from(o: CalibrationTopRule) -> TopRule {
        match o {
            CalibrationTopRule::SmallMean => TopRule::SmallMean,
            CalibrationTopRule::Cover => TopRule::Cover,
        }
    }
}

/// `count --calibrate RUN.h5 …`.
fn calibrate(args: &CountArgs) -> anyhow::Result<()> {
    if args.calibrate.len() < 2 {
        return Err(UsageError(format!(
            "--calibrate needs at least two run files (the uncertainty is a bootstrap over runs), got {}",
            args.calibrate.first().map_or("none".into(), |p| p.display().to_string())
        ))
        .into());
    }
    let px_per_dl = args.imaging.px_per_dl.unwrap_or(40.0);
    let mut states = Vec::new();
    let mut skipped = 0usize;
    let mut ratio: Option<(f64, PathBuf)> = None;
    for path in &args.calibrate {
        let run = read_calibration_run(path, args)?;
        let layers = large_monolayers(&run.spheres, &run.sizes, run.container.lx * run.container.ly);
        if layers > MAX_LARGE_MONOLAYERS && !args.all_depths {
            println!(
                "{}: left out: its large spheres fill {layers:.2} layers, more than a view shows (--all-depths keeps it)",
                path.display()
            );
            skipped += 1;
            continue;
        }
        let r = run.sizes.d_large / run.sizes.d_small;
        match &ratio {
            Some((r0, p0)) if (r / r0 - 1.0).abs() > 0.01 => {
                return Err(UsageError(format!(
                    "{}: diameter ratio {r:.3}, but {} has {r0:.3}; calibrate one diameter ratio at a time",
                    path.display(),
                    p0.display()
                ))
                .into());
            }
            None => ratio = Some((r, path.clone())),
            _ => {}
        }
        let mut options = if args.noise.clean {
            RenderOptions { imperfections: Imperfections::NONE, ..RenderOptions::default() }
        } else {
            RenderOptions {
                imperfections: Imperfections {
                    noise_sigma: args.noise.noise,
                    blur_sigma_px: args.imaging.blur,
                    uneven: args.noise.uneven,
                    seed: run.seed,
                },
                ..RenderOptions::default()
            }
        };
        if args.ideal_camera {
            options = options.with_ideal_optics();
        }
        if let Some(na) = args.aperture {
            options.optics.aperture_na = na;
        }
        let v = validate_state_by_disk(
            &run.spheres,
            run.container,
            run.sizes,
            0.0,
            px_per_dl,
            &options,
            &HeightRule::default(),
            args.min_disk,
        )
        .map_err(|e| UsageError(format!("{}: {e}", path.display())))?;
        for (view, iv) in [("top", &v.top), ("bottom", &v.bottom)] {
            if iv.found_small + iv.found_large == 0 {
                return Err(UsageError(format!(
                    "{}: nothing visible in the {view} view (the counter found no particle)",
                    path.display()
                ))
                .into());
            }
        }
        println!(
            "{}: {}; images n_t = {}, n_b = {}; id buffer: {} + {} large visible, large count error {:.1}% / {:.1}%",
            run.path.display(),
            run.drive,
            v.images.n_t,
            v.images.n_b,
            v.top.visible_large,
            v.bottom.visible_large,
            100.0 * v.top.large_count_error(),
            100.0 * v.bottom.large_count_error()
        );
        states.push(CalibrationState::from_spheres(
            &path.display().to_string(),
            &run.drive,
            &run.spheres,
            &run.sizes,
            0.0,
            run.period,
            if args.truth_counts {
                granseg_imaging::TopBottom { n_t: v.top.visible_large, n_b: v.bottom.visible_large }
            } else {
                v.images
            },
        ));
    }
    if states.len() < 2 {
        return Err(UsageError(format!(
            "--calibrate needs at least two run files whose large spheres fill at most one layer; \
             {skipped} of the {} fill more (--all-depths keeps them)",
            args.calibrate.len()
        ))
        .into());
    }
    if states.iter().all(|s| s.images.n_t + s.images.n_b == 0) {
        return Err(UsageError(format!(
            "no large particle visible in any view of the {} run files (first: {})",
            states.len(),
            args.calibrate[0].display()
        ))
        .into());
    }
    let cal = calibrate_cutoffs(
        &states,
        &CutoffGrid::default(),
        args.objective.into(),
        args.top_rule.into(),
        args.bootstrap,
        1,
    )
    .map_err(|e| UsageError(e.to_string()))?;
    let f = |p: f64| if p.is_finite() { format!("{p:.3}") } else { "n/a".into() };
    println!("drive            runs  p_images  p_paper  p_calibrated  |Δp| paper  |Δp| calibrated  |Δp| held out");
    for g in &cal.groups {
        println!(
            "{:<16} {:>4}  {:>8}  {:>7}  {:>12}  {:>10}  {:>15}  {:>13}",
            g.group,
            g.states,
            f(g.p_images),
            f(g.p_paper),
            f(g.p_calibrated),
            f((g.p_images - g.p_paper).abs()),
            f((g.p_images - g.p_calibrated).abs()),
            f(g.dp_held_out)
        );
    }
    let (held_mean, held_max) = cal.held_out_dp();
    println!(
        "objective {}, top rule {}; mismatch (rms count difference per run, both views): {:.2} calibrated, {:.2} paper cutoffs; \
         bootstrap ({} resamples) σ: bottom {:.3} d_L, top {:.3} d_L; max |Δp| {} calibrated, {} paper; \
         each drive held out of the calibration: mean |Δp| {}, max {}",
        cal.objective.as_str(),
        cal.top_rule.as_str(),
        cal.mismatch_optimum,
        cal.mismatch_paper,
        cal.bootstrap.len(),
        cal.optimum_std[0],
        cal.optimum_std[1],
        f(cal.max_abs_dp(false)),
        f(cal.max_abs_dp(true)),
        f(held_mean),
        f(held_max)
    );
    if let Some(out) = &args.output {
        write_calibration(out, &cal, &states, px_per_dl, args.ideal_camera)
            .with_context(|| format!("writing {}", out.display()))?;
        println!("wrote {}", out.display());
    }
    println!(
        "calibrated cutoffs: bottom {:.2} d_L, top {:.2} d_L; mean |p_images - p_heights| {} (paper cutoffs: {})",
        cal.optimum.bottom_within_d_large,
        cal.optimum.top_above_small_d_large,
        f(cal.mean_abs_dp(false)),
        f(cal.mean_abs_dp(true))
    );
    Ok(())
}

/// Writes a calibration (layout in docs/imaging.md, "The cutoff calibration").
fn write_calibration(
    path: &Path,
    cal: &Calibration,
    states: &[CalibrationState],
    px_per_dl: f64,
    ideal_camera: bool,
) -> anyhow::Result<()> {
    let w = H5Writer::create(path)?;
    let root = w.root();
    root.attr_str("description", "calibration of the height rule's cutoffs against image counts (paper §III C)")?;
    root.attr_f64("px_per_d_large", px_per_dl)?;
    root.attr_str("camera", if ideal_camera { "ideal" } else { "default" })?;
    root.attr_f64s("paper_cutoffs_d_large", &[0.7, 0.3])?;
    let (nb, nt) = (cal.grid.bottom.len(), cal.grid.top.len());
    root.dataset("cutoff_bottom", &cal.grid.bottom[..], "d_L")?
        .describe("bottom cutoffs tried: a large particle is at the bottom if its centre is below this height")?;
    root.dataset("cutoff_top", &cal.grid.top[..], "d_L")?
        .describe(match cal.top_rule {
            TopRule::SmallMean => "top cutoffs tried: at the top if its centre is this far above the small particles' mean height",
            TopRule::Cover => "top cutoffs tried: at the top if the spheres above rise at most this far above its apex over its central disk",
        })?;
    root.dataset_shaped("mismatch", &cal.mismatch, &[nb, nt], "1")?.describe(
        "rms over runs of the count differences, sqrt(mean[(n_b - n_b_img)^2 + (n_t - n_t_img)^2]), \
         rows: cutoff_bottom, columns: cutoff_top (particles)",
    )?;
    root.attr_str("objective", cal.objective.as_str())?;
    root.attr_str("top_rule", cal.top_rule.as_str())?;
    root.dataset_shaped("p_mismatch", &cal.p_mismatch, &[nb, nt], "1")?.describe(
        "rms over drives of p by the height rule minus p by the images (p of each drive's mean counts), \
         rows: cutoff_bottom, columns: cutoff_top",
    )?;
    root.dataset("optimum", &[cal.optimum.bottom_within_d_large, cal.optimum.top_above_small_d_large][..], "d_L")?
        .describe(
            "calibrated cutoffs (bottom, top): least p_mismatch (ties: least mismatch) with objective p; \
         midpoints of the grid intervals of least mismatch with objective counts",
        )?;
    root.dataset("optimum_std", &cal.optimum_std[..], "d_L")?
        .describe("standard deviation of the optimum (bottom, top) over bootstrap resamples of the runs")?;
    let boot: Vec<f64> = cal.bootstrap.iter().flatten().copied().collect();
    root.dataset_shaped("bootstrap_optima", &boot, &[cal.bootstrap.len(), 2], "d_L")?
        .describe("optimum (bottom, top) of every bootstrap resample")?;
    root.dataset("mismatch_optimum", &[cal.mismatch_optimum][..], "1")?.describe("mismatch at the optimum")?;
    root.dataset("mismatch_paper", &[cal.mismatch_paper][..], "1")?
        .describe("mismatch at the paper's cutoffs (0.7, 0.3)")?;
    let counts = root.group("counts")?;
    for (k, name, what) in [
        (0, "images", "found by the counter in the top (n_t) and bottom (n_b) views"),
        (1, "paper", "by the height rule with the paper's cutoffs (0.7, 0.3)"),
        (2, "calibrated", "by the height rule with the calibrated cutoffs"),
    ] {
        let v: Vec<f64> = cal.counts.iter().flat_map(|c| [c[k].n_t as f64, c[k].n_b as f64]).collect();
        counts.dataset_shaped(name, &v, &[cal.counts.len(), 2], "1")?.describe(&format!("n_t, n_b per run, {what}"))?;
    }
    let names: Vec<String> = states.iter().map(|s| s.name.clone()).collect();
    counts.attr_str("runs", &names.join("\n"))?;
    let groups = root.group("drives")?;
    let col = |f: &dyn Fn(&granseg_imaging::GroupComparison) -> f64| cal.groups.iter().map(f).collect::<Vec<f64>>();
    groups.dataset("p_images", &col(&|g| g.p_images)[..], "1")?.describe("p of the mean image counts per drive")?;
    groups
        .dataset("p_paper", &col(&|g| g.p_paper)[..], "1")?
        .describe("p of the mean height counts per drive, paper's cutoffs")?;
    groups
        .dataset("p_calibrated", &col(&|g| g.p_calibrated)[..], "1")?
        .describe("p of the mean height counts per drive, calibrated cutoffs")?;
    groups.dataset("runs", &col(&|g| g.states as f64)[..], "1")?.describe("runs per drive")?;
    groups
        .dataset("dp_held_out", &col(&|g| g.dp_held_out)[..], "1")?
        .describe("|p_images - p_heights| with the cutoffs calibrated on the other drives (NaN: undefined)")?;
    let labels: Vec<&str> = cal.groups.iter().map(|g| g.group.as_str()).collect();
    groups.attr_str("drives", &labels.join("\n"))?;
    w.finish()?;
    Ok(())
}

/// A fraction in [0, 1] (clap value parser).
fn fraction(text: &str) -> Result<f64, String> {
    let v: f64 = text.parse().map_err(|e| format!("{text:?} is not a number: {e}"))?;
    if (0.0..=1.0).contains(&v) { Ok(v) } else { Err(format!("{v} is not a fraction in [0, 1]")) }
}
