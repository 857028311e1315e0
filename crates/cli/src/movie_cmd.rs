//! `granseg movie` and `granseg track`: the experiment's high-speed camera and the particle
//! tracking on its frames (docs/imaging.md, "Movies and tracking"; layout of both files in
//! docs/hdf5-layout.md).
//!
//! `movie CONFIG.toml --view side|top|bottom -o movie.h5` runs the config with a
//! `FrameRecorder` on the filmed stage (the last `--cycles` cycles of `--stage`), renders each
//! frame with `granseg_imaging::movie` and writes the stack with its id buffers, the particles'
//! positions and vertical velocities at every frame and the sidewall-convection observer fed the
//! same frames. `track movie.h5 -o tracks.h5` detects, classifies and links the particles of a
//! side-view movie and reduces the tracks to the wall layer's mean vertical velocities;
//! `--validate` compares tracks and velocities with the ground truth stored in the movie.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use granseg_h5::{H5Reader, H5Writer};
use granseg_imaging::movie::{
    BarLight, DEFAULT_APERTURE_NA, DEFAULT_FPS, DEFAULT_PX_PER_D_LARGE, Movie, MovieOptions, render_movie,
};
use granseg_imaging::track::{
    DEFAULT_MEMORY, DEFAULT_NET_CYCLES, DEFAULT_SEARCH_RANGE_SMALL_RADII, FrameTruth, LinkParams, NetVelocities,
    TrackPoint, layer_stays, match_point, net_velocities, track_classes, track_frames, track_series, validate_tracks,
    wall_velocities,
};
use granseg_imaging::{Camera, Container, IdBuffer, Imperfections, SizeClass, Sizes, Sphere, View};
use granseg_observables::FrameRecorder;
use granseg_observables::frames::MAX_MOVIE_LAYER_WIDTH_D_LARGE;
use granseg_physics::run::{NoCheckpoints, build_engine, run_engine};
use granseg_physics::{Observer, RunConfig};
use image::GrayImage;

use crate::UsageError;
use crate::imaging_cmd::ViewArg;
use crate::run_cmd::check_writable;

/// The layout name a movie file carries in its `layout` attribute.
pub const MOVIE_LAYOUT: &str = "granseg movie 1";

/// Arguments of `granseg movie`.
#[derive(clap::Args)]
pub struct MovieArgs {
    /// The run configuration (TOML).
    config: PathBuf,
    /// Which view to film.
    #[arg(long, value_enum, default_value = "side")]
    view: ViewArg,
    /// The movie file to write (HDF5).
    #[arg(short, long)]
    output: PathBuf,
    /// Frames per second.
    #[arg(long, default_value_t = DEFAULT_FPS)]
    fps: f64,
    /// Scale, pixels per d_L.
    #[arg(long, default_value_t = DEFAULT_PX_PER_D_LARGE)]
    px_per_dl: f64,
    /// The stage to film [default: `measure` if the config has it, else `shake`, else the last
    /// shaking stage].
    #[arg(long)]
    stage: Option<String>,
    /// Film the last this many cycles of the stage [default: 6 below 40 Hz, 30 above, the
    /// paper's; at most the stage's cycles].
    #[arg(long)]
    cycles: Option<f64>,
    /// Numerical aperture of the lens (depth of field).
    #[arg(long, default_value_t = DEFAULT_APERTURE_NA)]
    aperture_na: f64,
    /// Camera noise σ, fraction of full scale.
    #[arg(long, default_value_t = MovieOptions::default().imperfections.noise_sigma)]
    noise: f64,
    /// σ of the Gaussian blur, pixels.
    #[arg(long, default_value_t = MovieOptions::default().imperfections.blur_sigma_px)]
    blur: f64,
    /// Width of the wall layer of the convection truth (surface-to-wall gap), in d_L.
    #[arg(long, default_value_t = 0.5)]
    layer_width_dl: f64,
    /// Override the seed of the config (the noise is seeded by it too).
    #[arg(long)]
    seed: Option<u64>,
    /// Also write the movie as an animated GIF.
    #[arg(long)]
    gif: Option<PathBuf>,
    /// Also write every frame as `DIR/frame_00000.png`, … (the directory is created).
    #[arg(long)]
    png: Option<PathBuf>,
    /// No progress output.
    #[arg(short, long)]
    quiet: bool,
}

/// Arguments of `granseg track`.
#[derive(clap::Args)]
pub struct TrackArgs {
    /// A side-view movie written by `granseg movie`.
    movie: PathBuf,
    /// The tracks file to write (HDF5); required unless --validate.
    #[arg(short, long, required_unless_present = "validate")]
    output: Option<PathBuf>,
    /// Compare tracks and velocities with the ground truth stored in the movie.
    #[arg(long)]
    validate: bool,
    /// Search range of the linker, in radii of the small spheres.
    #[arg(long, default_value_t = DEFAULT_SEARCH_RANGE_SMALL_RADII)]
    search_range: f64,
    /// Frames a track may miss and still be continued.
    #[arg(long, default_value_t = DEFAULT_MEMORY)]
    memory: u32,
    /// Width of the wall layer, in d_L [default: the movie's].
    #[arg(long)]
    layer_width_dl: Option<f64>,
    /// Gap behind the wall (d_L) of the isolated spheres whose highlight contrast sets the
    /// detection thresholds [default: the layer width times CALIBRATION_GAP_FACTOR].
    #[arg(long)]
    calibration_gap_dl: Option<f64>,
}

fn usage(msg: String) -> anyhow::Error {
    UsageError(msg).into()
}

fn view_of(v: ViewArg) -> View {
    match v {
        ViewArg::Top => View::Top,
        ViewArg::Bottom => View::Bottom,
        ViewArg::Side => View::Side,
    }
}

fn view_name(v: View) -> &'static str {
    match v {
        View::Top => "top",
        View::Bottom => "bottom",
        View::Side => "side",
    }
}

/// The frame rate is too low to link when the plate moves more than the radius of a large
/// sphere between two frames (peak speed 2πfA): the particles it carries then jump by more than
/// a particle radius.
fn check_frame_rate(fps: f64, frequency_hz: f64, amplitude_m: f64, d_large_m: f64) -> Result<()> {
    let step = 2.0 * std::f64::consts::PI * frequency_hz * amplitude_m / fps;
    if step > 0.5 * d_large_m {
        return Err(usage(format!(
            "--fps = {fps}: too low to link; the plate moves up to {:.3} mm per frame (2πfA/fps at f {frequency_hz} Hz, \
             A {:.3} mm), more than a large particle's radius {:.3} mm; use at least {:.0} fps",
            step * 1e3,
            amplitude_m * 1e3,
            0.5 * d_large_m * 1e3,
            (2.0 * std::f64::consts::PI * frequency_hz * amplitude_m / (0.5 * d_large_m)).ceil()
        )));
    }
    Ok(())
}

/// Run the `movie` command.
pub fn movie(args: &MovieArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.config)
        .map_err(|e| usage(format!("cannot read config {}: {e}", args.config.display())))?;
    let mut config = RunConfig::from_toml(&text).map_err(|e| usage(format!("{}: {e}", args.config.display())))?;
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    let validated = config.validate().map_err(|e| usage(format!("{}: {e}", args.config.display())))?;
    // the flags that set a movie file's attribute take its range (MOVIE_ATTRIBUTES)
    for (flag, attribute, value) in [
        ("--fps", "fps", args.fps),
        ("--aperture-na", "aperture_na", args.aperture_na),
        ("--noise", "noise_sigma", args.noise),
        ("--blur", "blur_sigma_px", args.blur),
    ] {
        let (_, ok, allowed) = attribute_range(attribute);
        if !ok(value) {
            return Err(usage(format!("{flag} = {value}: must be {allowed}")));
        }
    }
    if !PX_PER_D_LARGE.contains(&args.px_per_dl) {
        return Err(usage(format!("--px-per-dl = {}: must be in [4, 200]", args.px_per_dl)));
    }
    check_layer_width_dl(args.layer_width_dl)?;
    if validated.setup.boundary != granseg_physics::Lateral::Walls && view_of(args.view) == View::Side {
        return Err(usage(format!(
            "{}: container.lateral is not \"walls\": a side view needs a side wall",
            args.config.display()
        )));
    }
    let stage =
        match &args.stage {
            Some(name) => validated.stages.iter().find(|s| &s.name == name).ok_or_else(|| {
                usage(format!("--stage = {name}: no stage of that name in {}", args.config.display()))
            })?,
            None => ["measure", "shake"]
                .iter()
                .find_map(|n| validated.stages.iter().find(|s| s.name == *n && s.frequency_hz > 0.0))
                .or_else(|| validated.stages.iter().rev().find(|s| s.frequency_hz > 0.0))
                .ok_or_else(|| usage(format!("{}: no shaking stage to film", args.config.display())))?,
        };
    if stage.frequency_hz <= 0.0 {
        return Err(usage(format!("--stage = {}: the stage does not shake", stage.name)));
    }
    let stage_cycles = (stage.duration_s * stage.frequency_hz - 1e-9).ceil().max(1.0);
    let cycles = match args.cycles {
        Some(c) if !(c.is_finite() && c > 0.0 && c <= stage_cycles) => {
            return Err(usage(format!(
                "--cycles = {c}: must be in (0, {stage_cycles}] (the cycles of stage {})",
                stage.name
            )));
        }
        Some(c) => c,
        None => (if stage.frequency_hz < 40.0 { 6.0f64 } else { 30.0 }).min(stage_cycles),
    };
    let d_large = validated.sample.d_large_m;
    check_frame_rate(args.fps, stage.frequency_hz, stage.amplitude_m, d_large)?;
    let frames_planned = cycles / stage.frequency_hz * args.fps;
    if frames_planned > 20_000.0 {
        return Err(usage(format!(
            "--cycles = {cycles}: {frames_planned:.0} frames at {} fps; at most 20000 frames per movie",
            args.fps
        )));
    }
    check_writable("-o/--output", &args.output)?;
    if let Some(g) = &args.gif {
        check_writable("--gif", g)?;
    }
    let layer_width_m = args.layer_width_dl * d_large;
    let mut recorder = FrameRecorder::new(stage, args.fps, cycles, layer_width_m)
        .map_err(|e| usage(format!("{}: {e}", args.config.display())))?;

    let clock = std::time::Instant::now();
    let mut engine = build_engine(&validated).map_err(|e| usage(format!("{}: {e}", args.config.display())))?;
    let quiet = args.quiet;
    let mut last_print = std::time::Instant::now();
    {
        let mut attached: Vec<&mut dyn Observer> = vec![&mut recorder];
        run_engine(
            &mut engine,
            &validated,
            &mut attached,
            &mut |p: &granseg_physics::Progress<'_>| {
                if !quiet && last_print.elapsed().as_secs_f64() > 2.0 {
                    last_print = std::time::Instant::now();
                    eprintln!("  stage {} {:>3.0}%  t = {:.3} s", p.stage_name, p.fraction * 100.0, p.time_s);
                }
            },
            None,
            &mut NoCheckpoints,
        )
        .map_err(|e| usage(format!("{}: {e}", args.config.display())))?;
    }
    let simulated = clock.elapsed().as_secs_f64();
    let frames = recorder.frames();
    if frames.is_empty() {
        return Err(usage(format!("--stage = {}: no frame was recorded", stage.name)));
    }
    let radii = recorder.radii_m().to_vec();
    let sizes = sizes_from(&radii, recorder.species());
    let container = Container { lx: validated.setup.width_m, ly: validated.setup.width_m };
    let view = view_of(args.view);
    let spheres: Vec<Vec<Sphere>> = frames
        .iter()
        .map(|f| {
            f.positions_m
                .iter()
                .zip(&radii)
                .enumerate()
                .map(|(i, (p, r))| Sphere { center: *p, radius: *r, id: i as u32 })
                .collect()
        })
        .collect();
    let plate: Vec<f64> = frames.iter().map(|f| f.plate_z_m).collect();
    let options = MovieOptions {
        light: BarLight::default(),
        aperture_na: args.aperture_na,
        imperfections: Imperfections {
            noise_sigma: args.noise,
            blur_sigma_px: args.blur,
            uneven: 0.0,
            seed: config.seed,
        },
    };
    let clock = std::time::Instant::now();
    let movie = render_movie(&spheres, &plate, view, container, sizes, args.px_per_dl, &options)
        .map_err(|e| usage(format!("rendering the movie: {e}")))?;
    let rendered = clock.elapsed().as_secs_f64();

    let info = MovieInfo {
        view,
        fps: args.fps,
        px_per_d_large: args.px_per_dl,
        sizes,
        container,
        options,
        layer_width_m,
        frequency_hz: stage.frequency_hz,
        amplitude_m: stage.amplitude_m,
        stage: stage.name.clone(),
        cycles,
    };
    write_movie(&args.output, &info, &movie, &recorder, &config.to_toml())
        .with_context(|| format!("writing {}", args.output.display()))?;
    if let Some(dir) = &args.png {
        std::fs::create_dir_all(dir).map_err(|e| usage(format!("--png = {}: {e}", dir.display())))?;
        for (k, f) in movie.frames.iter().enumerate() {
            let path = dir.join(format!("frame_{k:05}.png"));
            f.image.save(&path).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    if let Some(path) = &args.gif {
        write_gif(path, &movie.frames.iter().map(|f| &f.image).collect::<Vec<_>>(), args.fps)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if !args.quiet {
        let v = recorder.truth().mean_vertical_velocity_m_s();
        eprintln!(
            "wrote {} ({} frames of {} × {} px, {} view; simulated in {simulated:.1} s, rendered in {rendered:.1} s); \
             sidewall convection over the frames: v_small {:.2} mm/s, v_large {:.2} mm/s",
            args.output.display(),
            movie.frames.len(),
            movie.camera.width,
            movie.camera.height,
            view_name(view),
            v[1] * 1e3,
            v[0] * 1e3
        );
    }
    Ok(())
}

fn sizes_from(radii: &[f64], species: &[u8]) -> Sizes {
    let d = |s: u8| radii.iter().zip(species).find(|(_, k)| **k == s).map_or(f64::NAN, |(r, _)| 2.0 * r);
    let (dl, ds) = (d(0), d(1));
    // a one-species bed: the other size is taken as half or twice the one present
    match (dl.is_finite(), ds.is_finite()) {
        (true, true) => Sizes { d_large: dl, d_small: ds },
        (true, false) => Sizes { d_large: dl, d_small: 0.5 * dl },
        (false, true) => Sizes { d_large: 2.0 * ds, d_small: ds },
        (false, false) => Sizes::PAPER,
    }
}

/// What a movie file says about how it was made.
struct MovieInfo {
    view: View,
    fps: f64,
    px_per_d_large: f64,
    sizes: Sizes,
    container: Container,
    options: MovieOptions,
    layer_width_m: f64,
    frequency_hz: f64,
    amplitude_m: f64,
    stage: String,
    cycles: f64,
}

fn write_movie(path: &Path, info: &MovieInfo, movie: &Movie, rec: &FrameRecorder, config_toml: &str) -> Result<()> {
    let n = movie.frames.len();
    let (w, h) = (movie.camera.width as usize, movie.camera.height as usize);
    let frames = rec.frames();
    let np = rec.radii_m().len();
    let file = H5Writer::create(path)?;
    let root = file.root();
    let mut pixels = Vec::with_capacity(n * w * h);
    for f in &movie.frames {
        pixels.extend_from_slice(f.image.as_raw());
    }
    root.dataset_compressed("frames", &pixels, &[n, h, w], "1")?
        .describe("grey level (0-255) of each pixel: frames × rows × cols; row 0 at the top")?;
    drop(pixels);
    let times: Vec<f64> = frames.iter().map(|f| f.time_s).collect();
    root.dataset("time", times.as_slice(), "s")?.describe("simulation time of each frame")?;
    let phase: Vec<f64> = frames.iter().map(|f| f.phase_rad).collect();
    root.dataset("phase", phase.as_slice(), "rad")?
        .describe("plate phase of each frame in [0, 2π); 0 = upward zero crossing")?;
    let plate: Vec<f64> = frames.iter().map(|f| f.plate_z_m).collect();
    root.dataset("plate_z", plate.as_slice(), "m")?.describe("plate height of each frame")?;
    let o = &info.options;
    let l = &o.light;
    root.attr_str("layout", MOVIE_LAYOUT)?;
    root.attr_str("view", view_name(info.view))?;
    root.attr_str("stage", &info.stage)?;
    root.attr_str("config", config_toml)?;
    for (name, value) in [
        ("fps", info.fps),
        ("px_per_d_large", info.px_per_d_large),
        ("px_per_metre", movie.camera.px_per_metre),
        ("u_min_m", movie.camera.u_min),
        ("v_max_m", movie.camera.v_max),
        ("d_large_m", info.sizes.d_large),
        ("d_small_m", info.sizes.d_small),
        ("container_lx_m", info.container.lx),
        ("container_ly_m", info.container.ly),
        ("layer_width_m", info.layer_width_m),
        ("frequency_hz", info.frequency_hz),
        ("amplitude_m", info.amplitude_m),
        ("cycles", info.cycles),
        ("aperture_na", o.aperture_na),
        ("noise_sigma", o.imperfections.noise_sigma),
        ("blur_sigma_px", o.imperfections.blur_sigma_px),
        ("bar_half_width_rad", l.bar_half_width_rad),
        ("shininess", l.shininess),
        ("spot_gain", l.spot_gain),
        ("ambient", l.ambient),
        ("lambert_gain", l.lambert_gain),
        ("background", l.background),
    ] {
        root.attr_f64(name, value)?;
    }
    root.attr_u64("seed", o.imperfections.seed)?;
    let truth = file.group("truth")?;
    let mut ids = Vec::with_capacity(n * w * h);
    for f in &movie.frames {
        ids.extend_from_slice(f.ids.as_slice());
    }
    truth
        .dataset_compressed("ids", &ids, &[n, h, w], "1")?
        .describe("id buffer: the particle each pixel shows (its index), 4294967295 = none")?;
    drop(ids);
    let mut pos: Vec<f64> = Vec::with_capacity(n * np * 3);
    let mut vz = Vec::with_capacity(n * np);
    for f in frames {
        pos.extend(f.positions_m.iter().flatten());
        vz.extend_from_slice(&f.velocities_z_m_s);
    }
    truth.dataset_compressed("position", &pos, &[n, np, 3], "m")?.describe("centre of each particle at each frame")?;
    truth
        .dataset_compressed("velocity_z", &vz, &[n, np], "m/s")?
        .describe("vertical velocity of each particle at each frame")?;
    truth.dataset("radius", rec.radii_m(), "m")?.describe("radius of each particle")?;
    truth.dataset("species", rec.species(), "1")?.describe("species of each particle: 0 large, 1 small")?;
    let conv = rec.truth();
    let v = conv.mean_vertical_velocity_m_s();
    let c = conv.counts();
    let g = file.group("truth/sidewall_convection")?;
    g.dataset("mean_vertical_velocity_small", &[v[1]][..], "m/s")?.describe(
        "sidewall-convection observer over the frames: mean v_z of small particles in the layer at the four side walls",
    )?;
    g.dataset("mean_vertical_velocity_large", &[v[0]][..], "m/s")?.describe("the same for the large particles")?;
    g.dataset("particle_samples_small", &[c[1]][..], "1")?.describe("particle-samples in the small mean")?;
    g.dataset("particle_samples_large", &[c[0]][..], "1")?.describe("particle-samples in the large mean")?;
    g.dataset("layer_width", &[info.layer_width_m][..], "m")?.describe("surface-to-wall gap of the layer")?;
    file.finish()?;
    Ok(())
}

/// An animated GIF of the frames (grey palette), about real time slowed 30-fold (a frame every
/// 30/fps s, at least 2 centiseconds, the smallest delay browsers honour).
fn write_gif(path: &Path, frames: &[&GrayImage], fps: f64) -> Result<()> {
    use image::codecs::gif::{GifEncoder, Repeat};
    use image::{Delay, Frame, RgbaImage};
    let tmp = path.with_extension("gif.tmp");
    {
        let file = std::fs::File::create(&tmp)?;
        let mut enc = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 30);
        enc.set_repeat(Repeat::Infinite)?;
        let ms = ((30_000.0 / fps).round() as u32).max(20);
        for f in frames {
            let rgba = RgbaImage::from_fn(f.width(), f.height(), |i, j| {
                let v = f.get_pixel(i, j)[0];
                image::Rgba([v, v, v, 255])
            });
            enc.encode_frame(Frame::from_parts(rgba, 0, 0, Delay::from_numer_denom_ms(ms, 1)))?;
        }
    }
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// A movie file read back.
struct MovieFile {
    view: String,
    fps: f64,
    camera: Camera,
    sizes: Sizes,
    container: Container,
    options: MovieOptions,
    layer_width_m: f64,
    frequency_hz: f64,
    amplitude_m: f64,
    images: Vec<GrayImage>,
}

/// A movie attribute's name, the test of its value and the range in words.
type AttributeRange = (&'static str, fn(f64) -> bool, &'static str);

/// The scales a movie may have, pixels per d_L (`--px-per-dl`, and a movie file's
/// `px_per_metre` · `d_large_m`).
const PX_PER_D_LARGE: std::ops::RangeInclusive<f64> = 4.0..=200.0;

/// `--layer-width-dl` (of `movie` and `track`) in its range, [0, MAX_MOVIE_LAYER_WIDTH_D_LARGE].
fn check_layer_width_dl(w: f64) -> Result<f64> {
    if (0.0..=MAX_MOVIE_LAYER_WIDTH_D_LARGE).contains(&w) {
        Ok(w)
    } else {
        Err(usage(format!("--layer-width-dl = {w}: must be in [0, {MAX_MOVIE_LAYER_WIDTH_D_LARGE}]")))
    }
}

/// The range of the movie attribute `name`.
fn attribute_range(name: &str) -> AttributeRange {
    *MOVIE_ATTRIBUTES.iter().find(|a| a.0 == name).expect("a movie attribute")
}

/// The ranges of a movie file's numeric attributes: what `granseg movie` writes, and what its
/// renderer and tracker can work with (the `movie` command's flags that set one take its range).
const MOVIE_ATTRIBUTES: [AttributeRange; 20] = [
    ("fps", |v| v > 0.0 && v <= 1e6, "in (0, 1e6]"),
    ("px_per_metre", |v| v > 0.0 && v.is_finite(), "finite and > 0"),
    ("u_min_m", f64::is_finite, "finite"),
    ("v_max_m", f64::is_finite, "finite"),
    ("d_large_m", |v| v > 0.0 && v <= 1.0, "in (0, 1] m"),
    ("d_small_m", |v| v > 0.0 && v <= 1.0, "in (0, 1] m"),
    ("container_lx_m", |v| v > 0.0 && v <= 100.0, "in (0, 100] m"),
    ("container_ly_m", |v| v > 0.0 && v <= 100.0, "in (0, 100] m"),
    ("layer_width_m", |v| (0.0..=1.0).contains(&v), "in [0, 1] m"),
    ("frequency_hz", |v| (0.1..=1e4).contains(&v), "in [0.1, 1e4] Hz"),
    ("amplitude_m", |v| (0.0..=1.0).contains(&v), "in [0, 1] m"),
    ("aperture_na", |v| (0.0..1.0).contains(&v), "in [0, 1)"),
    ("noise_sigma", |v| (0.0..=1.0).contains(&v), "in [0, 1]"),
    ("blur_sigma_px", |v| (0.0..=granseg_imaging::MAX_BLUR_SIGMA_PX).contains(&v), "in [0, 20] px"),
    ("bar_half_width_rad", |v| (0.0..=std::f64::consts::FRAC_PI_2).contains(&v), "in [0, π/2]"),
    ("shininess", |v| (1.0..=1000.0).contains(&v), "in [1, 1000]"),
    ("spot_gain", |v| (0.0..=1.0).contains(&v), "in [0, 1] (full scale 1)"),
    ("ambient", |v| (0.0..=1.0).contains(&v), "in [0, 1] (full scale 1)"),
    ("lambert_gain", |v| (0.0..=1.0).contains(&v), "in [0, 1] (full scale 1)"),
    ("background", |v| (0.0..=1.0).contains(&v), "in [0, 1] (full scale 1)"),
];

fn read_movie(path: &Path) -> Result<(H5Reader, MovieFile)> {
    let bad = |what: String| usage(format!("{}: not a movie of `granseg movie` ({what})", path.display()));
    let r = H5Reader::open(path).map_err(|e| usage(format!("cannot open {}: {e}", path.display())))?;
    let layout = r.attr_str("/", "layout").map_err(|_| bad("no `layout` attribute".into()))?;
    if layout != MOVIE_LAYOUT {
        return Err(bad(format!("layout = {layout:?}, expected {MOVIE_LAYOUT:?}")));
    }
    let shape = r.shape("frames").map_err(|_| bad("no `frames` dataset".into()))?;
    if shape.len() != 3 || shape.contains(&0) {
        return Err(bad(format!("frames has shape {shape:?}, expected frames × rows × cols")));
    }
    let (n, h, w) = (shape[0], shape[1], shape[2]);
    if u32::try_from(w).is_err() || u32::try_from(h).is_err() {
        return Err(bad(format!("frames has shape {shape:?}: more than 2^32 − 1 rows or columns")));
    }
    let time = r.read_vec::<f64>("time").map_err(|_| bad("no `time` dataset".into()))?;
    if time.len() != n {
        return Err(bad(format!("time has {} values for {n} frames", time.len())));
    }
    if let Some(k) = time.iter().position(|t| !t.is_finite()) {
        return Err(bad(format!("time[{k}] = {}: must be finite", time[k])));
    }
    if let Some(k) = time.windows(2).position(|p| p[1] <= p[0]) {
        return Err(bad(format!(
            "time[{}] = {} after time[{k}] = {}: the times must increase",
            k + 1,
            time[k + 1],
            time[k]
        )));
    }
    let mut values = HashMap::new();
    for (name, ok, allowed) in MOVIE_ATTRIBUTES {
        let v = r.attr_f64("/", name).map_err(|_| bad(format!("no `{name}` attribute, or not a number")))?;
        if !ok(v) {
            return Err(bad(format!("`{name}` = {v}: must be {allowed}")));
        }
        values.insert(name, v);
    }
    let f = |name: &str| values[name];
    let (d_large, d_small) = (f("d_large_m"), f("d_small_m"));
    if d_small > d_large {
        return Err(bad(format!("`d_small_m` = {d_small} above `d_large_m` = {d_large}")));
    }
    for side in ["container_lx_m", "container_ly_m"] {
        if f(side) < d_large {
            return Err(bad(format!("`{side}` = {} narrower than `d_large_m` = {d_large}", f(side))));
        }
    }
    let small_px = f("px_per_metre") * d_small;
    if small_px < 2.0 {
        return Err(bad(format!(
            "`d_small_m` = {d_small} spans {small_px} px at `px_per_metre` = {}: a small disk needs at least 2 px",
            f("px_per_metre")
        )));
    }
    let px_per_dl = f("px_per_metre") * d_large;
    if !PX_PER_D_LARGE.contains(&px_per_dl) {
        return Err(bad(format!(
            "`px_per_metre` = {} is {px_per_dl} px per d_L: must be in [4, 200] (as `granseg movie --px-per-dl`)",
            f("px_per_metre")
        )));
    }
    let layer_dl = f("layer_width_m") / d_large;
    if layer_dl > MAX_MOVIE_LAYER_WIDTH_D_LARGE {
        return Err(bad(format!(
            "`layer_width_m` = {} is {layer_dl} d_L: must be at most {MAX_MOVIE_LAYER_WIDTH_D_LARGE} (as `granseg movie --layer-width-dl`)",
            f("layer_width_m")
        )));
    }
    let fps = f("fps");
    // the frames' times step by 1 / fps (to the rounding of the times written)
    if let Some(k) = time.windows(2).position(|p| ((p[1] - p[0]) * fps - 1.0).abs() > 1e-6) {
        return Err(bad(format!(
            "`fps` = {fps}, but time[{}] − time[{k}] = {} s, not 1 / fps",
            k + 1,
            time[k + 1] - time[k]
        )));
    }
    let px = f("px_per_metre");
    let camera = Camera {
        view: View::Side,
        px_per_metre: px,
        u_min: f("u_min_m"),
        v_max: f("v_max_m"),
        width: w as u32,
        height: h as u32,
    };
    let options = MovieOptions {
        light: BarLight {
            bar_half_width_rad: f("bar_half_width_rad"),
            shininess: f("shininess"),
            spot_gain: f("spot_gain"),
            ambient: f("ambient"),
            lambert_gain: f("lambert_gain"),
            background: f("background"),
        },
        aperture_na: f("aperture_na"),
        imperfections: Imperfections {
            noise_sigma: f("noise_sigma"),
            blur_sigma_px: f("blur_sigma_px"),
            uneven: 0.0,
            seed: 0,
        },
    };
    options.check().map_err(|e| bad(e.to_string()))?;
    let pixels = r.read_vec::<u8>("frames").map_err(|e| bad(format!("frames: {e}")))?;
    if pixels.len() != n * h * w {
        return Err(bad(format!("frames holds {} values for its shape {shape:?}", pixels.len())));
    }
    let images = pixels
        .chunks_exact(w * h)
        .map(|c| GrayImage::from_raw(w as u32, h as u32, c.to_vec()).expect("w*h pixels"))
        .collect();
    let m = MovieFile {
        view: r.attr_str("/", "view").map_err(|_| bad("no `view` attribute".into()))?,
        fps,
        camera,
        sizes: Sizes { d_large, d_small },
        container: Container { lx: f("container_lx_m"), ly: f("container_ly_m") },
        options,
        layer_width_m: f("layer_width_m"),
        frequency_hz: f("frequency_hz"),
        amplitude_m: f("amplitude_m"),
        images,
    };
    Ok((r, m))
}

/// Run the `track` command.
pub fn track(args: &TrackArgs) -> Result<()> {
    if let Some(o) = &args.output {
        check_writable("-o/--output", o)?;
    }
    if !(args.search_range.is_finite() && args.search_range > 0.0 && args.search_range <= 4.0) {
        return Err(usage(format!("--search-range = {}: must be in (0, 4] small radii", args.search_range)));
    }
    if args.memory > 10 {
        return Err(usage(format!("--memory = {}: must be at most 10 frames", args.memory)));
    }
    let (reader, m) = read_movie(&args.movie)?;
    if m.view != "side" {
        return Err(usage(format!(
            "{}: view = {}; tracking measures the wall layer and needs a side view (--view side)",
            args.movie.display(),
            m.view
        )));
    }
    check_frame_rate(m.fps, m.frequency_hz, m.amplitude_m, m.sizes.d_large)
        .map_err(|e| usage(format!("{}: {e}", args.movie.display())))?;
    let layer_width_m = match args.layer_width_dl {
        Some(w) => check_layer_width_dl(w)? * m.sizes.d_large,
        None => m.layer_width_m,
    };
    let s = m.camera.px_per_metre;
    let params = LinkParams { search_range_px: args.search_range * 0.5 * m.sizes.d_small * s, memory: args.memory };
    let clock = std::time::Instant::now();
    let cal_gap_m = match args.calibration_gap_dl {
        Some(g) if !(0.0..=5.0).contains(&g) => {
            return Err(usage(format!("--calibration-gap-dl = {g}: must be in [0, 5]")));
        }
        Some(g) => g * m.sizes.d_large,
        None => granseg_imaging::track::CALIBRATION_GAP_FACTOR * layer_width_m,
    };
    let points = track_frames(&m.images, m.sizes, s, &m.options, cal_gap_m, &params)
        .map_err(|e| usage(format!("{}: {e}", args.movie.display())))?;
    let tracked_in = clock.elapsed().as_secs_f64();
    let dt = 1.0 / m.fps;
    let v = wall_velocities(&points, dt, s);
    if v.links.iter().sum::<u64>() == 0 {
        return Err(usage(format!(
            "{}: empty wall layer: 0 links in {} frames (no particle was tracked from one frame to the next)",
            args.movie.display(),
            m.images.len()
        )));
    }
    let span_s = DEFAULT_NET_CYCLES / m.frequency_hz;
    let series = track_series(&points, s);
    let net = net_velocities(series.iter().map(|(c, p)| (*c, p.as_slice())), dt, span_s);
    if net.windows.iter().sum::<u64>() == 0 {
        return Err(usage(format!(
            "{}: no track spans {DEFAULT_NET_CYCLES} cycles ({:.0} frames) in {} frames: the net velocity needs \
             a movie of more than {DEFAULT_NET_CYCLES} cycles",
            args.movie.display(),
            span_s * m.fps,
            m.images.len()
        )));
    }
    for (k, species) in ["small", "large"].into_iter().enumerate() {
        if net.windows[k] == 0 {
            eprintln!(
                "no {species} track spans {DEFAULT_NET_CYCLES} cycles: the {species} particles' net velocity is n/a"
            );
        }
    }
    eprintln!(
        "{} frames tracked in {tracked_in:.1} s: {} track points, {} + {} tracks (small + large) with {} + {} links",
        m.images.len(),
        points.len(),
        v.tracks[0],
        v.tracks[1],
        v.links[0],
        v.links[1]
    );
    if let Some(out) = &args.output {
        write_tracks(out, &points, &m, &v, &net, layer_width_m)
            .with_context(|| format!("writing {}", out.display()))?;
    }
    if args.validate {
        validate(&reader, &m, &points, &v, &net, layer_width_m, &args.movie)?;
    } else {
        println!(
            "wall layer: v_small {} ± {} mm/s, v_large {} ± {} mm/s",
            mm_s(net.mean_m_s[0]),
            mm_s(net.std_err_m_s[0]),
            mm_s(net.mean_m_s[1]),
            mm_s(net.std_err_m_s[1])
        );
    }
    Ok(())
}

/// A fraction as a percentage with one decimal, or `n/a` where it is undefined (NaN: nothing to
/// count).
fn percent(x: f64) -> String {
    if x.is_finite() { format!("{:.1}", 100.0 * x) } else { "n/a".into() }
}

/// A velocity in m/s as mm/s with two decimals, or `n/a` where it is undefined (NaN: a mean
/// without a window, a standard error below two tracks).
fn mm_s(v: f64) -> String {
    if v.is_finite() { format!("{:.2}", v * 1e3) } else { "n/a".into() }
}

fn write_tracks(
    path: &Path,
    points: &[TrackPoint],
    m: &MovieFile,
    v: &granseg_imaging::track::WallVelocities,
    net: &NetVelocities,
    layer_width_m: f64,
) -> Result<()> {
    let classes = track_classes(points);
    let s = m.camera.px_per_metre;
    let file = H5Writer::create(path)?;
    let g = file.group("tracks")?;
    let id: Vec<u32> = points.iter().map(|p| p.track).collect();
    let frame: Vec<u32> = points.iter().map(|p| p.frame).collect();
    let x: Vec<f64> = points.iter().map(|p| m.camera.u_min + p.x / s).collect();
    let z: Vec<f64> = points.iter().map(|p| m.camera.v_max - p.y / s).collect();
    let sp = |c: SizeClass| u8::from(c == SizeClass::Small);
    let species: Vec<u8> = points.iter().map(|p| sp(classes[&p.track])).collect();
    let detected: Vec<u8> = points.iter().map(|p| sp(p.feature_class)).collect();
    g.dataset("id", id.as_slice(), "1")?.describe("track number of each point")?;
    g.dataset("frame", frame.as_slice(), "1")?.describe("frame index of each point")?;
    g.dataset("x", x.as_slice(), "m")?.describe("horizontal position along the wall")?;
    g.dataset("z", z.as_slice(), "m")?.describe("height")?;
    g.dataset("species", species.as_slice(), "1")?
        .describe("species of the track (classified whole, from the medians of its points' sizes): 0 large, 1 small")?;
    g.dataset("species_detected", detected.as_slice(), "1")?
        .describe("species of the point as detected in its frame: 0 large, 1 small")?;
    let w = file.group("wall_layer")?;
    w.dataset("mean_vertical_velocity_small", &[net.mean_m_s[0]][..], "m/s")?
        .describe("net vertical velocity of the small tracks: mean over every window of two cycles of Δz / (2 / f)")?;
    w.dataset("mean_vertical_velocity_large", &[net.mean_m_s[1]][..], "m/s")?
        .describe("the same for the large tracks")?;
    w.dataset("mean_vertical_velocity_small_std_err", &[net.std_err_m_s[0]][..], "m/s")?
        .describe("standard error of the small mean, tracks taken as independent")?;
    w.dataset("mean_vertical_velocity_large_std_err", &[net.std_err_m_s[1]][..], "m/s")?
        .describe("standard error of the large mean")?;
    w.dataset("link_mean_vertical_velocity_small", &[v.mean_m_s[0]][..], "m/s")?
        .describe("mean Δz / Δt over the links of small tracks (frame to frame, all phases)")?;
    w.dataset("link_mean_vertical_velocity_large", &[v.mean_m_s[1]][..], "m/s")?
        .describe("the same for the large tracks")?;
    w.dataset("links_small", &[v.links[0]][..], "1")?.describe("links in the small mean")?;
    w.dataset("links_large", &[v.links[1]][..], "1")?.describe("links in the large mean")?;
    w.dataset("layer_width", &[layer_width_m][..], "m")?.describe("wall layer the detector was calibrated for")?;
    file.root().attr_f64("fps", m.fps)?;
    file.root().attr_f64("px_per_metre", s)?;
    file.finish()?;
    Ok(())
}

fn validate(
    r: &H5Reader,
    m: &MovieFile,
    points: &[TrackPoint],
    v: &granseg_imaging::track::WallVelocities,
    net: &NetVelocities,
    layer_width_m: f64,
    path: &Path,
) -> Result<()> {
    let bad =
        |what: &str| usage(format!("{}: no ground truth ({what}); was it written by `granseg movie`?", path.display()));
    let n = m.images.len();
    let (w, h) = (m.camera.width, m.camera.height);
    let ids = r.read_vec::<u32>("truth/ids").map_err(|_| bad("truth/ids"))?;
    let pos = r.read_vec::<f64>("truth/position").map_err(|_| bad("truth/position"))?;
    let vz = r.read_vec::<f64>("truth/velocity_z").map_err(|_| bad("truth/velocity_z"))?;
    let radius = r.read_vec::<f64>("truth/radius").map_err(|_| bad("truth/radius"))?;
    let species = r.read_vec::<u8>("truth/species").map_err(|_| bad("truth/species"))?;
    let np = radius.len();
    if ids.len() != n * (w * h) as usize || pos.len() != n * np * 3 || vz.len() != n * np || species.len() != np {
        return Err(bad("sizes of truth/ids, truth/position, truth/velocity_z, truth/species"));
    }
    // the truth must be one: finite states, two species, each radius its species' (and, below,
    // every pixel's id a particle whose disk covers the pixel)
    let damaged = |what: String| usage(format!("{}: damaged ground truth: {what}", path.display()));
    if let Some(k) = pos.iter().position(|x| !x.is_finite()) {
        return Err(damaged(format!("truth/position[{k}] = {}", pos[k])));
    }
    if let Some(k) = vz.iter().position(|x| x.is_nan() || x.abs() > 1e3) {
        return Err(damaged(format!("truth/velocity_z[{k}] = {}: must be finite and at most 1000 m/s", vz[k])));
    }
    if let Some(k) = species.iter().position(|&c| c > 1) {
        return Err(damaged(format!("truth/species[{k}] = {}: must be 0 (large) or 1 (small)", species[k])));
    }
    // each particle's radius is its species' (the file's d_large_m and d_small_m)
    let radius_of = |c: u8| 0.5 * if c == 0 { m.sizes.d_large } else { m.sizes.d_small };
    if let Some(k) = (0..np).find(|&k| {
        let (r, own) = (radius[k], radius_of(species[k]));
        r.is_nan() || (r - own).abs() > 1e-9 * own
    }) {
        return Err(damaged(format!(
            "truth/radius[{k}] = {} m for a particle of species {}: its species' radius is {} m",
            radius[k],
            species[k],
            radius_of(species[k])
        )));
    }
    let large: HashSet<u32> = (0..np as u32).filter(|&i| species[i as usize] == 0).collect();
    let mut truth = Vec::with_capacity(n);
    // the filmed wall's truth: mean v_z of the spheres within the layer of the wall y = 0
    let mut wall = ([0.0f64; 2], [0u64; 2]);
    for k in 0..n {
        let frame = &ids[k * (w * h) as usize..(k + 1) * (w * h) as usize];
        let mut disks = HashMap::new();
        let mut in_layer = HashSet::new();
        for i in 0..np {
            let p = [pos[(k * np + i) * 3], pos[(k * np + i) * 3 + 1], pos[(k * np + i) * 3 + 2]];
            let [c, row, _] = m.camera.project(p);
            disks.insert(i as u32, (c, row, radius[i] * m.camera.px_per_metre));
            if p[1] - radius[i] <= layer_width_m {
                in_layer.insert(i as u32);
                let cls = usize::from(species[i] == 0);
                wall.0[cls] += vz[k * np + i];
                wall.1[cls] += 1;
            }
        }
        // every pixel's id a particle whose disk covers the pixel (to a pixel, the rasteriser's
        // rounding)
        for (px, &id) in frame.iter().enumerate().filter(|(_, id)| **id != granseg_imaging::NO_ID) {
            let (col, row) = ((px % w as usize) as f64 + 0.5, (px / w as usize) as f64 + 0.5);
            let covered = disks.get(&id).is_some_and(|&(c, r, radius_px)| (col - c).hypot(row - r) <= radius_px + 1.0);
            if !covered {
                return Err(damaged(format!(
                    "truth/ids: frame {k}, pixel ({}, {}) shows particle {id}, whose disk does not cover it",
                    px % w as usize,
                    px / w as usize
                )));
            }
        }
        let buf = IdBuffer::from_vec(w, h, frame.to_vec()).expect("w*h ids");
        truth.push(FrameTruth { ids: buf, disks, in_layer, large: large.clone() });
    }
    let (tv, detected) = validate_tracks(points, &truth).map_err(|e| usage(format!("{}: {e}", path.display())))?;
    let scalar = |name: &str| -> Result<f64> {
        Ok(r.read_vec::<f64>(name).map_err(|_| bad(name))?.first().copied().unwrap_or(f64::NAN))
    };
    // the net estimator's truths: over the spheres the tracks show (each track's majority
    // sphere, its true heights at the track's frames), over every stay of a sphere in the
    // layer of the filmed wall, and over every stay in the layer of any of the four walls
    let z_of = |k: usize, i: usize| pos[(k * np + i) * 3 + 2];
    let class_of = |i: usize| usize::from(species[i] == 0);
    let mut shown: Vec<(usize, Vec<(u32, f64)>)> = Vec::new();
    let mut current: Option<(u32, HashMap<u32, u32>, Vec<u32>)> = None;
    let flush = |c: Option<(u32, HashMap<u32, u32>, Vec<u32>)>, out: &mut Vec<(usize, Vec<(u32, f64)>)>| {
        if let Some((_, votes, frames)) = c
            && let Some((&id, _)) = votes.iter().max_by_key(|(id, n)| (**n, std::cmp::Reverse(**id)))
        {
            let i = id as usize;
            out.push((class_of(i), frames.iter().map(|&k| (k, z_of(k as usize, i))).collect()));
        }
    };
    for p in points {
        if current.as_ref().is_none_or(|c| c.0 != p.track) {
            flush(current.take(), &mut shown);
            current = Some((p.track, HashMap::new(), Vec::new()));
        }
        let c = current.as_mut().expect("set");
        if let Some(id) = match_point(&truth[p.frame as usize], p.x, p.y) {
            *c.1.entry(id).or_default() += 1;
        }
        c.2.push(p.frame);
    }
    flush(current.take(), &mut shown);
    let is_large: Vec<bool> = species.iter().map(|&s| s == 0).collect();
    let stays = |in_layer: &dyn Fn(usize, usize) -> bool| layer_stays(n, &is_large, &z_of, in_layer);
    let (lx, ly) = (m.container.lx, m.container.ly);
    let filmed_layer = |width_m: f64| stays(&|k, i| pos[(k * np + i) * 3 + 1] - radius[i] <= width_m);
    let filmed = filmed_layer(layer_width_m);
    let four = stays(&|k, i| {
        let (x, y) = (pos[(k * np + i) * 3], pos[(k * np + i) * 3 + 1]);
        x.min(lx - x).min(y).min(ly - y) - radius[i] <= layer_width_m
    });
    let dt = 1.0 / m.fps;
    let span_s = DEFAULT_NET_CYCLES / m.frequency_hz;
    let netv = |series: &[(usize, Vec<(u32, f64)>)]| {
        net_velocities(series.iter().map(|(c, p)| (*c, p.as_slice())), dt, span_s)
    };
    let (t_shown, t_filmed, t_four) = (netv(&shown), netv(&filmed), netv(&four));
    let show = |label: &str, x: &NetVelocities| {
        println!(
            "  {label}: v_small {:.2} ± {:.2} mm/s ({} windows), v_large {:.2} ± {:.2} mm/s ({} windows)",
            x.mean_m_s[0] * 1e3,
            x.std_err_m_s[0] * 1e3,
            x.windows[0],
            x.mean_m_s[1] * 1e3,
            x.std_err_m_s[1] * 1e3,
            x.windows[1]
        )
    };
    println!("net velocities over {DEFAULT_NET_CYCLES} cycles (mean Δz / (2 / f) over every window):");
    show("tracked", net);
    show("truth, the spheres the tracks show (true heights, true species)", &t_shown);
    // the tracking's own error, paired: per track with a majority sphere, its tracked net
    // velocity less that sphere's true one over the same windows, by the track's class
    let mut paired: [Vec<(f64, u64)>; 2] = [Vec::new(), Vec::new()];
    for track in points.chunk_by(|a, b| a.track == b.track) {
        let mut votes: HashMap<u32, u32> = HashMap::new();
        for p in track {
            if let Some(id) = match_point(&truth[p.frame as usize], p.x, p.y) {
                *votes.entry(id).or_default() += 1;
            }
        }
        let Some((&id, _)) = votes.iter().max_by_key(|(id, n)| (**n, std::cmp::Reverse(**id))) else { continue };
        let c = usize::from(track[0].class == SizeClass::Large);
        let tracked: Vec<(u32, f64)> = track.iter().map(|p| (p.frame, -p.y / m.camera.px_per_metre)).collect();
        let true_z: Vec<(u32, f64)> = track.iter().map(|p| (p.frame, z_of(p.frame as usize, id as usize))).collect();
        let (a, b) = (
            net_velocities([(c, tracked.as_slice())], dt, span_s),
            net_velocities([(c, true_z.as_slice())], dt, span_s),
        );
        if a.windows[c] > 0 {
            paired[c].push((a.mean_m_s[c] - b.mean_m_s[c], a.windows[c]));
        }
    }
    let paired_mean = |t: &[(f64, u64)]| {
        let n: u64 = t.iter().map(|x| x.1).sum();
        let mean = t.iter().map(|x| x.0 * x.1 as f64).sum::<f64>() / n as f64;
        let k = t.len() as f64;
        let var = t.iter().map(|x| (x.1 as f64 * (x.0 - mean)).powi(2)).sum::<f64>() * k / (k - 1.0);
        (mean, var.sqrt() / n as f64)
    };
    let (es, el) = (paired_mean(&paired[0]), paired_mean(&paired[1]));
    println!(
        "  tracking error, the same spheres and windows (tracked less true): v_small {:.2} ± {:.2} mm/s ({} tracks), v_large {:.2} ± {:.2} mm/s ({} tracks)",
        es.0 * 1e3,
        es.1 * 1e3,
        paired[0].len(),
        el.0 * 1e3,
        el.1 * 1e3,
        paired[1].len()
    );
    show("truth, every stay in the layer of the filmed wall", &t_filmed);
    // how sharply the quantity itself is defined: the same truth with the layer's edge moved
    let (narrow, wide) = (netv(&filmed_layer(0.9 * layer_width_m)), netv(&filmed_layer(1.1 * layer_width_m)));
    println!(
        "  the same with the layer 10 % narrower / wider: v_small {:.2} / {:.2} mm/s, v_large {:.2} / {:.2} mm/s",
        narrow.mean_m_s[0] * 1e3,
        wide.mean_m_s[0] * 1e3,
        narrow.mean_m_s[1] * 1e3,
        wide.mean_m_s[1] * 1e3
    );
    show("truth, every stay in the layer of the four walls", &t_four);
    println!(
        "link means (Δz / Δt frame to frame, all phases): v_small {:.2} mm/s, v_large {:.2} mm/s",
        v.mean_m_s[0] * 1e3,
        v.mean_m_s[1] * 1e3
    );
    let t_small = scalar("truth/sidewall_convection/mean_vertical_velocity_small")?;
    let t_large = scalar("truth/sidewall_convection/mean_vertical_velocity_large")?;
    let _ = m.container;
    println!("tracks: {} points; {} detections match no particle", tv.points, tv.unmatched);
    println!(
        "layer selection (depth of field NA {}): {:.1} % of matched detections lie in the layer of the filmed wall (gap <= {:.2} d_L); \
         {:.1} % of the layer's visible particle-frames detected; class right for {:.1} % (by track; {:.1} % by frame alone)",
        m.options.aperture_na,
        100.0 * tv.layer_precision(),
        layer_width_m / m.sizes.d_large,
        100.0 * tv.layer_recall(detected),
        100.0 * tv.class_accuracy(),
        100.0 * tv.feature_class_accuracy()
    );
    println!(
        "per-sample means (the sidewall-convection observer's definition), filmed wall only: v_small {:.2} mm/s, v_large {:.2} mm/s",
        wall.0[0] / wall.1[0] as f64 * 1e3,
        wall.0[1] / wall.1[1] as f64 * 1e3
    );
    println!(
        "per-sample means, four walls (the observer): v_small {:.2} mm/s, v_large {:.2} mm/s",
        t_small * 1e3,
        t_large * 1e3
    );
    println!(
        "wall layer: v_small {} mm/s (truth {}), v_large {} mm/s (truth {}); track purity {} %, completeness {} %",
        mm_s(net.mean_m_s[0]),
        mm_s(t_filmed.mean_m_s[0]),
        mm_s(net.mean_m_s[1]),
        mm_s(t_filmed.mean_m_s[1]),
        percent(tv.purity()),
        percent(tv.completeness())
    );
    Ok(())
}
