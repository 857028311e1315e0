//! `granseg render` and `granseg count`: glue between the command line and granseg-imaging.
//!
//! `render` reads spheres from a CSV file (header `x_m,y_m,z_m,radius_m,id`, SI units; the run
//! file input comes with the h5 crate) and writes `PREFIX_point.png`, `PREFIX_diffuse.png`,
//! `PREFIX_ids.png` (24-bit id + 1) and `PREFIX_truth.csv` (visible spheres). `count` reads the
//! two PNGs, writes the detections as CSV and the annotated PNG, and with `--ids` and `--truth`
//! prints the validation against the ground truth.

use std::path::PathBuf;

use anyhow::Context;
use granseg_imaging::{
    Camera, Container, Counter, Imperfections, RenderOptions, Sizes, annotate, class_counts, io,
    render as render_view, validate_detections, visible_truth,
};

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

/// Geometry and imperfection flags shared by `render` and `count`.
#[derive(Debug, Clone, clap::Args)]
pub struct ImagingFlags {
    /// Diameter of the large spheres, mm.
    #[arg(long, default_value_t = 2.38)]
    pub d_large_mm: f64,
    /// Diameter of the small spheres, mm.
    #[arg(long, default_value_t = 1.19)]
    pub d_small_mm: f64,
    /// Scale in pixels per d_L [default: 40 for top/bottom, 24 for side].
    #[arg(long)]
    pub px_per_dl: Option<f64>,
    /// σ of the Gaussian blur, pixels (the counter renders its templates with it too).
    #[arg(long, default_value_t = Imperfections::default().blur_sigma_px)]
    pub blur: f64,
}

impl ImagingFlags {
    fn sizes(&self) -> anyhow::Result<Sizes> {
        let s = Sizes { d_large: self.d_large_mm * 1e-3, d_small: self.d_small_mm * 1e-3 };
        s.check()?;
        Ok(s)
    }
}

/// `granseg render`: synthetic point-light and diffuse images of a sphere list.
#[derive(Debug, Clone, clap::Args)]
pub struct RenderArgs {
    /// Sphere CSV with header `x_m,y_m,z_m,radius_m,id`.
    #[arg(long)]
    pub spheres: PathBuf,
    /// View direction.
    #[arg(long, value_enum, default_value = "top")]
    pub view: ViewArg,
    /// Output prefix; writes PREFIX_point.png, PREFIX_diffuse.png, PREFIX_ids.png, PREFIX_truth.csv.
    #[arg(long)]
    pub out: PathBuf,
    /// Container width along x, mm.
    #[arg(long, default_value_t = 25.0)]
    pub lx_mm: f64,
    /// Container width along y, mm.
    #[arg(long, default_value_t = 25.0)]
    pub ly_mm: f64,
    /// Side view: lowest height shown, mm.
    #[arg(long, default_value_t = 0.0)]
    pub z_min_mm: f64,
    /// Side view: highest height shown, mm [default: top of the highest sphere].
    #[arg(long)]
    pub z_max_mm: Option<f64>,
    /// Camera noise σ, fraction of full scale.
    #[arg(long, default_value_t = Imperfections::default().noise_sigma)]
    pub noise: f64,
    /// Depth of the uneven illumination field (0 = even).
    #[arg(long, default_value_t = Imperfections::default().uneven)]
    pub uneven: f64,
    /// Seed of noise and illumination field.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// No noise, no blur, even illumination.
    #[arg(long)]
    pub clean: bool,
    /// Sizes, scale, blur.
    #[command(flatten)]
    pub imaging: ImagingFlags,
}

/// `granseg count`: find and classify particles in a point-light and a diffuse image.
#[derive(Debug, Clone, clap::Args)]
pub struct CountArgs {
    /// Point-light PNG.
    #[arg(long)]
    pub point: PathBuf,
    /// Diffuse-light PNG.
    #[arg(long)]
    pub diffuse: PathBuf,
    /// Detections CSV to write (x_px,y_px,class,score_small,score_large).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Annotated PNG to write (circles on the large particles found).
    #[arg(long)]
    pub annotated: Option<PathBuf>,
    /// Ground-truth id buffer written by `render` (validation).
    #[arg(long, requires = "truth")]
    pub ids: Option<PathBuf>,
    /// Ground-truth visible spheres written by `render` (validation).
    #[arg(long, requires = "ids")]
    pub truth: Option<PathBuf>,
    /// Sizes, scale, blur.
    #[command(flatten)]
    pub imaging: ImagingFlags,
}

/// Runs `granseg render`.
pub fn render(args: &RenderArgs) -> anyhow::Result<()> {
    let sizes = args.imaging.sizes()?;
    let spheres = io::read_spheres_csv(&args.spheres)?;
    let container = Container { lx: args.lx_mm * 1e-3, ly: args.ly_mm * 1e-3 };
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
    let mut options = RenderOptions::clean();
    if !args.clean {
        options.imperfections = Imperfections {
            noise_sigma: args.noise,
            blur_sigma_px: args.imaging.blur,
            uneven: args.uneven,
            seed: args.seed,
        };
    }
    let t = std::time::Instant::now();
    let r = render_view(&spheres, &camera, &options)?;
    let dt = t.elapsed();
    let path = |suffix: &str| {
        let mut p = args.out.clone().into_os_string();
        p.push(suffix);
        PathBuf::from(p)
    };
    io::save_png_gray(&path("_point.png"), &r.point)?;
    io::save_png_gray(&path("_diffuse.png"), &r.diffuse)?;
    io::save_ids_png(&path("_ids.png"), &r.ids)?;
    let truth = visible_truth(&spheres, &camera, &r.ids, &sizes);
    let truth_path = path("_truth.csv");
    let f = std::fs::File::create(&truth_path).with_context(|| format!("creating {}", truth_path.display()))?;
    io::write_truth_csv(std::io::BufWriter::new(f), &truth)?;
    let large = truth.iter().filter(|t| t.class == granseg_imaging::SizeClass::Large).count();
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
    let sizes = args.imaging.sizes()?;
    let point = io::load_gray(&args.point)?;
    let diffuse = io::load_gray(&args.diffuse)?;
    let s = sizes.px_per_metre(args.imaging.px_per_dl.unwrap_or(40.0));
    let mut options = RenderOptions::clean();
    options.imperfections.blur_sigma_px = args.imaging.blur;
    let counter = Counter::for_rendering(sizes, s, &options)?;
    let det = counter.count(&point, &diffuse)?;
    let (small, large) = class_counts(&det);
    println!("found {} particles: {small} small, {large} large", det.len());
    if let Some(p) = &args.csv {
        let f = std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?;
        io::write_detections_csv(std::io::BufWriter::new(f), &det)?;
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
