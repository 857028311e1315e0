//! `execute`: run one config text and collect everything the figures read from it — the run
//! output, the observers' datasets and the most expanded state of the measuring stage.
//! `add_image_counts`: the counts of the synthetic top and bottom images of a final state (the
//! experiment's method) beside those of the height rule (the simulation's), computed when the
//! figures are assembled.
//!
//! `film`: the high-speed movie of a run's `movie` observer — the frames it recorded during
//! the filmed stage's last cycles (without synchronising the particles, so the run's trajectory
//! is that of the same run without a camera) are rendered as the sidewall camera sees them,
//! tracked, and reduced to the wall layer's net velocities beside the same estimator's truth
//! (docs/imaging.md, "Movies and tracking").
//!
//! Pure computation: no files. The caller stores the result (the run cache).

use granseg_imaging::movie::{MovieOptions, render_movie_images};
use granseg_imaging::track::{
    CALIBRATION_GAP_FACTOR, DEFAULT_NET_CYCLES, LinkParams, NetVelocities, layer_stays, net_velocities, track_frames,
    track_series, wall_velocities,
};
use granseg_imaging::{Container, DISK_VISIBLE_FRACTION, RenderOptions, Sizes, Sphere, View, validate_state_by_disk};
use granseg_observables::dataset::Datasets;
use granseg_observables::expansion::MostExpanded;
use granseg_observables::frames::Film;
use granseg_observables::spec::BuiltObserver;
use granseg_observables::{Dataset, HeightRule, SegregationState, segregation_state};
use granseg_physics::run::{CheckpointSink, NoCheckpoints, RunCheckpoint, build_engine, restore_engine, run_engine};
use granseg_physics::{Observer, Progress, RunConfig, RunOutput, Validated};

use crate::error::{Error, Result};
use crate::result::RunResult;
use crate::spec::key_of;

/// Pixels per d_L of the synthetic top and bottom views (the experiment's 40 px per d_L, paper §IV A).
pub const IMAGE_PX_PER_D_LARGE: f64 = 40.0;

/// Samples per cycle of the most-expanded-state search in the `measure` stage.
const EXPANSION_SAMPLES_PER_CYCLE: u32 = 16;

/// Everything one run produced.
#[derive(Debug)]
pub struct RunArtifacts {
    /// Key of the config text.
    pub key: String,
    /// The config as run.
    pub config: RunConfig,
    /// Stages, series, final state.
    pub output: RunOutput,
    /// Segregation of the final state by the height rule (paper §IV C).
    pub segregation: SegregationState,
    /// Observer results and the most expanded state (`expansion/…`).
    pub datasets: Vec<Dataset>,
}

fn build_observers(config: &RunConfig, validated: &Validated) -> Result<Vec<BuiltObserver>> {
    granseg_observables::spec::build_all(&config.observers, validated).map_err(|e| Error::Observer(e.to_string()))
}

impl RunArtifacts {
    /// The result of an in-process run (without image counts: add them with
    /// [`add_image_counts`]).
    pub fn result(&self) -> RunResult {
        let a = self;
        let s = &a.output.final_state;
        RunResult {
            key: a.key.clone(),
            positions_m: s.positions_m.iter().map(|p| [p.x, p.y, p.z]).collect(),
            radii_m: s.radii_m.clone(),
            species: s.species.iter().map(|sp| sp.index() as u8).collect(),
            n_top: a.segregation.n_top as u64,
            n_bottom: a.segregation.n_bottom as u64,
            came_to_rest: a.output.stages.iter().all(|st| st.came_to_rest != Some(false)),
            events: a.output.counts.total(),
            datasets: a.datasets.iter().map(|d| (d.name.clone(), d.clone())).collect(),
        }
    }
}

/// Add the image counts of a finished run's final state (`imaging/…`) to its datasets.
///
/// Computed from the final state at assembly time, not stored with the run: the cache holds
/// physics only, so a better counter needs no new runs. Deterministic (noise seeded by the run's
/// seed). With periodic lateral boundaries the positions are wrapped into the window [0, width)
/// first (the renderer draws no periodic images, so a sphere across the edge shows cut, as at a
/// wall).
pub fn add_image_counts(result: &mut RunResult, config_toml: &str) -> Result<()> {
    let (config, validated) = RunConfig::parse(config_toml)?;
    let width = config.container.width_mm * 1e-3;
    let periodic = validated.setup.boundary != granseg_physics::Lateral::Walls;
    let wrap = |x: f64| if periodic { x.rem_euclid(width) } else { x };
    let spheres: Vec<Sphere> = result
        .positions_m
        .iter()
        .zip(&result.radii_m)
        .enumerate()
        .map(|(i, (p, r))| Sphere { center: [wrap(p[0]), wrap(p[1]), p[2]], radius: *r, id: i as u32 })
        .collect();
    for d in imaging_datasets(&config, &validated, &spheres)? {
        result.datasets.insert(d.name.clone(), d);
    }
    Ok(())
}

/// Image counts of a final state: render the top and bottom views (noisy, seeded by the run's
/// seed), count with the paper's counter, a sphere counted where at least half its spot and half
/// its disk show (the disk rule, [`DISK_VISIBLE_FRACTION`]), and compare with the id buffers
/// under the same rule and with the height rule.
fn imaging_datasets(config: &RunConfig, validated: &Validated, spheres: &[Sphere]) -> Result<Vec<Dataset>> {
    let width = config.container.width_mm * 1e-3;
    let sizes = Sizes { d_large: validated.sample.d_large_m, d_small: validated.sample.d_small_m };
    let v = validate_state_by_disk(
        spheres,
        Container { lx: width, ly: width },
        sizes,
        0.0,
        IMAGE_PX_PER_D_LARGE,
        &RenderOptions::noisy(config.seed),
        &HeightRule::default(),
        DISK_VISIBLE_FRACTION,
    )?;
    let sc = |name: &str, units: &str, d: &str, x: f64| Dataset::scalar(&format!("imaging/{name}"), units, d, x);
    Ok(vec![
        sc(
            "n_top",
            "1",
            "large particles found by the counter in the top view (n_t, experiment's method)",
            v.images.n_t as f64,
        ),
        sc("n_bottom", "1", "large particles found by the counter in the bottom view (n_b)", v.images.n_b as f64),
        sc(
            "visible_large_top",
            "1",
            "large particles visible in the top view (id buffer; half the spot and half the disk shown)",
            v.top.visible_large as f64,
        ),
        sc(
            "visible_large_bottom",
            "1",
            "large particles visible in the bottom view (id buffer; half the spot and half the disk shown)",
            v.bottom.visible_large as f64,
        ),
        sc(
            "large_count_error_top",
            "1",
            "|found − visible| / visible for large particles, top view",
            v.top.large_count_error(),
        ),
        sc(
            "large_count_error_bottom",
            "1",
            "|found − visible| / visible for large particles, bottom view",
            v.bottom.large_count_error(),
        ),
        sc("error_rate_top", "1", "counter errors per visible particle, top view", v.top.error_rate()),
        sc("error_rate_bottom", "1", "counter errors per visible particle, bottom view", v.bottom.error_rate()),
        sc(
            "large_error_rate_top",
            "1",
            "(large missed + false large + misclassified) / visible large, top view",
            v.top.large_error_rate(),
        ),
        sc(
            "large_error_rate_bottom",
            "1",
            "(large missed + false large + misclassified) / visible large, bottom view",
            v.bottom.large_error_rate(),
        ),
    ])
}

/// Run one config text (a [`crate::RunSpec::config_toml`] or a plan line), reporting progress.
pub fn execute(config_toml: &str, progress: &mut dyn FnMut(&Progress<'_>)) -> Result<RunArtifacts> {
    execute_resumable(config_toml, progress, None, &mut NoCheckpoints)
}

/// [`execute`], continuing from `resume` (a checkpoint of this config text, observers included)
/// and offering `checkpoints` every rebuild point. The artifacts are bitwise those of an
/// uninterrupted [`execute`], whatever checkpoints were taken or resumed from. A sink that stops
/// the run makes this return [`Error::Run`] with [`granseg_physics::RunError::Interrupted`].
pub fn execute_resumable(
    config_toml: &str,
    progress: &mut dyn FnMut(&Progress<'_>),
    resume: Option<&RunCheckpoint>,
    checkpoints: &mut dyn CheckpointSink,
) -> Result<RunArtifacts> {
    let key = key_of(config_toml);
    let (config, validated) = RunConfig::parse(config_toml)?;
    let mut observers = build_observers(&config, &validated)?;
    let measure = validated.stages.iter().find(|s| s.name == "measure" && s.frequency_hz > 0.0);
    let mut expansion = MostExpanded::new(
        "measure",
        measure.map_or(f64::INFINITY, |s| 1.0 / (s.frequency_hz * f64::from(EXPANSION_SAMPLES_PER_CYCLE))),
    );
    let run_error = |source| Error::Run { key: key.clone(), source };
    let mut engine = match resume {
        Some(cp) => restore_engine(&validated, cp),
        None => build_engine(&validated),
    }
    .map_err(run_error)?;
    let output = {
        let mut attached: Vec<&mut dyn Observer> = observers.iter_mut().map(|o| o as &mut dyn Observer).collect();
        if measure.is_some() {
            attached.push(&mut expansion);
        }
        run_engine(&mut engine, &validated, &mut attached, progress, resume, checkpoints).map_err(run_error)?
    };
    let owned = granseg_observables::OwnedState::from_snapshot(&output.final_state, &validated);
    let segregation = segregation_state(&owned.view(), &HeightRule::default());
    let mut datasets: Vec<Dataset> = observers.iter().flat_map(|o| o.results()).collect();
    for o in &observers {
        if let Some(movie) = o.film() {
            datasets.extend(film(o.name(), movie, &validated, config.seed).map_err(|e| match e {
                Error::Run { source, .. } => Error::Run { key: key.clone(), source },
                other => other,
            })?);
        }
    }
    if !expansion.is_empty() {
        datasets.extend(expansion.datasets("expansion"));
    }
    Ok(RunArtifacts { key, config, output, segregation, datasets })
}

/// The datasets of the movie `movie` (a `movie` observer named `name` of a run of `validated`
/// with seed `seed`), under `name/…`: the tracked net velocities of the wall layer and their
/// standard errors, the same estimator's truth over every stay in the layer of the four walls
/// and of the filmed wall, and the sidewall-convection observer's per-sample means over the
/// movie's frames. Nothing if no frame was recorded (the stage never ran).
pub fn film(name: &str, movie: &Film, validated: &Validated, seed: u64) -> Result<Vec<Dataset>> {
    let recorder = movie.recorder();
    if recorder.frames().is_empty() {
        return Ok(Vec::new());
    }
    let stage = validated
        .stages
        .iter()
        .find(|s| s.name == movie.stage())
        .ok_or_else(|| Error::Observer(format!("movie: no stage named {:?}", movie.stage())))?;
    let f = stage.frequency_hz;
    let d_large = validated.sample.d_large_m;
    let step = 2.0 * std::f64::consts::PI * f * stage.amplitude_m / movie.fps();
    if step > 0.5 * d_large {
        return Err(Error::Observer(format!(
            "movie: fps = {}: the plate moves {:.3} mm per frame, more than a large radius; at least {:.0} fps",
            movie.fps(),
            step * 1e3,
            (movie.fps() * step / (0.5 * d_large)).ceil()
        )));
    }
    let frames = recorder.frames();
    let radii = recorder.radii_m();
    let large: Vec<bool> = recorder.species().iter().map(|&s| s == 0).collect();
    let sizes = Sizes { d_large, d_small: validated.sample.d_small_m };
    let width = validated.setup.width_m;
    let spheres: Vec<Vec<Sphere>> = frames
        .iter()
        .map(|fr| {
            fr.positions_m
                .iter()
                .zip(radii)
                .enumerate()
                .map(|(i, (p, r))| Sphere { center: *p, radius: *r, id: i as u32 })
                .collect()
        })
        .collect();
    let plate: Vec<f64> = frames.iter().map(|fr| fr.plate_z_m).collect();
    let mut options = MovieOptions::default();
    options.imperfections.seed = seed;
    let (camera, images) = render_movie_images(
        &spheres,
        &plate,
        View::Side,
        Container { lx: width, ly: width },
        sizes,
        movie.px_per_d_large,
        &options,
    )?;
    drop(spheres);
    let s = camera.px_per_metre;
    let params =
        LinkParams { search_range_px: movie.search_range_small_radii * 0.5 * sizes.d_small * s, memory: movie.memory };
    let w = movie.layer_width_m();
    let points = track_frames(&images, sizes, s, &options, CALIBRATION_GAP_FACTOR * w, &params)?;
    let dt = 1.0 / movie.fps();
    let span = DEFAULT_NET_CYCLES / f;
    let series = track_series(&points, s);
    let tracked = net_velocities(series.iter().map(|(c, p)| (*c, p.as_slice())), dt, span);
    let links = wall_velocities(&points, dt, s);
    let height = |k: usize, i: usize| frames[k].positions_m[i][2];
    let gap = |k: usize, i: usize, walls: bool| {
        let [x, y, _] = frames[k].positions_m[i];
        let d = if walls { x.min(width - x).min(y).min(width - y) } else { y };
        d - radii[i]
    };
    let truth_of = |walls: bool| {
        let stays = layer_stays(frames.len(), &large, &height, &|k, i| gap(k, i, walls) <= w);
        net_velocities(stays.iter().map(|(c, p)| (*c, p.as_slice())), dt, span)
    };
    let (four, filmed) = (truth_of(true), truth_of(false));
    let per_sample = recorder.truth().mean_vertical_velocity_m_s();
    let sc = |n: &str, units: &str, d: &str, x: f64| Dataset::scalar(&format!("{name}/{n}"), units, d, x);
    let mut out = vec![
        sc("frames", "1", "frames of the movie (side view of the wall y = 0)", frames.len() as f64),
        sc("net_cycles", "1", "span of each net displacement, drive cycles", DEFAULT_NET_CYCLES),
    ];
    let both = |out: &mut Vec<Dataset>, prefix: &str, what: &str, v: &NetVelocities| {
        for (c, species) in ["small", "large"].into_iter().enumerate() {
            out.push(sc(
                &format!("{prefix}_{species}"),
                "m/s",
                &format!("{what}, {species} particles: mean Δz over every window of two cycles / (2 / f)"),
                v.mean_m_s[c],
            ));
            out.push(sc(
                &format!("{prefix}_{species}_std_err"),
                "m/s",
                "standard error of that mean (tracks or stays taken as independent)",
                v.std_err_m_s[c],
            ));
            out.push(sc(&format!("{prefix}_{species}_windows"), "1", "windows in that mean", v.windows[c] as f64));
        }
    };
    both(&mut out, "tracked_net_vertical_velocity", "tracked in the movie", &tracked);
    both(&mut out, "truth_net_vertical_velocity", "truth over every stay in the layer of the four walls", &four);
    both(
        &mut out,
        "truth_net_vertical_velocity_filmed_wall",
        "truth over every stay in the layer of the filmed wall",
        &filmed,
    );
    for (c, species) in ["small", "large"].into_iter().enumerate() {
        out.push(sc(
            &format!("tracked_link_vertical_velocity_{species}"),
            "m/s",
            "mean Δz / Δt over the links of the tracks, frame to frame (all phases)",
            links.mean_m_s[c],
        ));
        out.push(sc(
            &format!("truth_mean_vertical_velocity_{species}"),
            "m/s",
            "sidewall-convection observer over the movie's frames (per-sample mean v_z, four walls)",
            per_sample[1 - c],
        ));
    }
    Ok(out)
}
