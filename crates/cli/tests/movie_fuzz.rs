//! Hostile movie files for `granseg track`: a real short movie rewritten with one or two of its
//! attributes or datasets replaced by bad ones (zero, negative, tiny, huge, NaN, infinite, a
//! string for a number, removed; times not finite, not increasing, too few, off the frame rate;
//! frames of the wrong shape or type). Each case must end with exit code 0 (tracks written,
//! finite velocities or `n/a`) or 2 with one message naming what was touched or the measurement
//! that failed for it; a panic, another exit code or a run past the time limit fails the test.
//!
//! `damaged_ground_truth_is_refused_by_validate` damages the truth `--validate` reads (a state
//! not finite, a radius not its species', a species not 0 or 1, an id on a pixel its particle's
//! disk does not cover): each must exit 2 naming the dataset.
//!
//! `hostile_movie_files` runs 150 seeded cases; `GRANSEG_FUZZ_CASES=1000 cargo test --release -p
//! granseg --test movie_fuzz -- --ignored hostile_movie_files_long` runs as many as asked
//! (default 1000).

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use granseg_h5::{H5Reader, H5Writer};

use common::{Rng, SHORT_MOVIE_CONFIG as CONFIG};

/// The numeric attributes `granseg track` reads.
const NUMBERS: [&str; 20] = [
    "fps",
    "px_per_metre",
    "u_min_m",
    "v_max_m",
    "d_large_m",
    "d_small_m",
    "container_lx_m",
    "container_ly_m",
    "layer_width_m",
    "frequency_hz",
    "amplitude_m",
    "aperture_na",
    "noise_sigma",
    "blur_sigma_px",
    "bar_half_width_rad",
    "shininess",
    "spot_gain",
    "ambient",
    "lambert_gain",
    "background",
];

/// What a failed measurement (not a bad value) says: valid inputs under which the tracker finds
/// nothing to measure.
const MEASUREMENT_FAILURES: [&str; 4] = ["no track spans", "empty wall layer", "too low to link", "too coarse"];

/// A numeric attribute's value in a case: a number, a string, or absent.
#[derive(Clone, Debug)]
enum Attr {
    Number(f64),
    Text(String),
    Absent,
}

/// The parts of a movie file `granseg track` reads.
#[derive(Clone)]
struct Movie {
    layout: Attr,
    view: Attr,
    numbers: Vec<(&'static str, Attr)>,
    time: Vec<f64>,
    /// Frames as bytes or as floats, with their shape.
    frames: Frames,
}

#[derive(Clone)]
enum Frames {
    Bytes(Vec<u8>, Vec<usize>),
    Floats(Vec<f64>, Vec<usize>),
}

fn read(path: &Path) -> Movie {
    let r = H5Reader::open(path).unwrap();
    let shape = r.shape("frames").unwrap();
    Movie {
        layout: Attr::Text(r.attr_str("/", "layout").unwrap()),
        view: Attr::Text(r.attr_str("/", "view").unwrap()),
        numbers: NUMBERS.iter().map(|&n| (n, Attr::Number(r.attr_f64("/", n).unwrap()))).collect(),
        time: r.read_vec::<f64>("time").unwrap(),
        frames: Frames::Bytes(r.read_vec::<u8>("frames").unwrap(), shape),
    }
}

fn write(m: &Movie, path: &Path) {
    write_file(m, None, path);
}

/// `m`, with the ground truth `t` when given (what `--validate` reads).
fn write_file(m: &Movie, t: Option<&Truth>, path: &Path) {
    let f = H5Writer::create(path).unwrap();
    let root = f.root();
    match &m.frames {
        Frames::Bytes(v, shape) => root.dataset_shaped("frames", v, shape, "1").unwrap(),
        Frames::Floats(v, shape) => root.dataset_shaped("frames", v, shape, "1").unwrap(),
    };
    root.dataset("time", m.time.as_slice(), "s").unwrap();
    let named = [("layout", &m.layout), ("view", &m.view)].into_iter().chain(m.numbers.iter().map(|(n, a)| (*n, a)));
    for (name, a) in named {
        match a {
            Attr::Number(v) => {
                root.attr_f64(name, *v).unwrap();
            }
            Attr::Text(s) => {
                root.attr_str(name, s).unwrap();
            }
            Attr::Absent => {}
        }
    }
    if let Some(t) = t {
        let g = f.group("truth").unwrap();
        g.dataset_shaped("ids", &t.ids.0, &t.ids.1, "1").unwrap();
        g.dataset_shaped("position", &t.position.0, &t.position.1, "m").unwrap();
        g.dataset_shaped("velocity_z", &t.velocity_z.0, &t.velocity_z.1, "m/s").unwrap();
        g.dataset("radius", t.radius.as_slice(), "m").unwrap();
        g.dataset("species", t.species.as_slice(), "1").unwrap();
        let c = g.group("sidewall_convection").unwrap();
        for (name, v, units) in &t.convection {
            c.dataset(name, &[*v][..], units).unwrap();
        }
        c.dataset("particle_samples_large", &[t.samples[0]][..], "1").unwrap();
        c.dataset("particle_samples_small", &[t.samples[1]][..], "1").unwrap();
    }
    f.finish().unwrap();
}

fn bad_number(rng: &mut Rng, good: f64) -> Attr {
    match rng.below(12) {
        0 => Attr::Number(0.0),
        1 => Attr::Number(-1.0),
        2 => Attr::Number(-good),
        3 => Attr::Number(f64::NAN),
        4 => Attr::Number(f64::INFINITY),
        5 => Attr::Number(f64::NEG_INFINITY),
        6 => Attr::Number(1e-300),
        7 => Attr::Number(1e300),
        8 => Attr::Number(good * 1e6),
        9 => Attr::Number(good * 1.001),
        10 => Attr::Text("1.0".into()),
        _ => Attr::Absent,
    }
}

/// One change to `m`; returns the names an error about it may give.
fn mutate(rng: &mut Rng, m: &mut Movie) -> Vec<&'static str> {
    match rng.below(10) {
        0..=5 => {
            let k = rng.below(m.numbers.len());
            let good = match m.numbers[k].1 {
                Attr::Number(v) => v,
                _ => 1.0,
            };
            m.numbers[k].1 = bad_number(rng, good);
            vec![m.numbers[k].0]
        }
        6 => {
            let (name, slot) = if rng.below(2) == 0 { ("layout", &mut m.layout) } else { ("view", &mut m.view) };
            *slot = match rng.below(4) {
                0 => Attr::Text(String::new()),
                1 => Attr::Text("granseg movie 2".into()),
                2 => Attr::Text("top".into()),
                _ => Attr::Absent,
            };
            vec![name]
        }
        7 => {
            let n = m.time.len();
            match rng.below(5) {
                _ if n < 2 => m.time.clear(),
                0 => m.time[rng.below(n)] = f64::NAN,
                1 => m.time.reverse(),
                2 => m.time.truncate(n - 1 - rng.below(n - 1)),
                3 => m.time.iter_mut().for_each(|t| *t *= 2.0),
                _ => m.time.iter_mut().for_each(|t| *t = 0.0),
            }
            vec!["time", "fps"]
        }
        _ => {
            let Frames::Bytes(v, shape) = m.frames.clone() else { return vec!["frames", "time"] };
            if shape.len() != 3 {
                return vec!["frames", "time"];
            }
            let (n, h, w) = (shape[0], shape[1], shape[2]);
            m.frames = match rng.below(5) {
                0 => Frames::Floats(v.iter().map(|&b| f64::from(b)).collect(), shape),
                1 => Frames::Bytes(v[..h * w].to_vec(), vec![h, w]),
                2 => Frames::Bytes(v[..h * w].to_vec(), vec![1, h, w]),
                3 => Frames::Bytes(v.clone(), vec![n, h, w, 1]),
                _ => Frames::Bytes(v[..n * h].to_vec(), vec![n, h, 1]),
            };
            vec!["frames", "time"]
        }
    }
}

/// A movie's ground truth, as `granseg track --validate` reads it.
#[derive(Clone)]
struct Truth {
    ids: (Vec<u32>, Vec<usize>),
    position: (Vec<f64>, Vec<usize>),
    velocity_z: (Vec<f64>, Vec<usize>),
    radius: Vec<f64>,
    species: Vec<u8>,
    /// The sidewall-convection observer's scalars: name, value, units.
    convection: Vec<(&'static str, f64, &'static str)>,
    samples: [u64; 2],
}

fn read_truth(path: &Path) -> Truth {
    let r = H5Reader::open(path).unwrap();
    let both = |name: &str| (r.read_vec::<f64>(name).unwrap(), r.shape(name).unwrap());
    let scalar = |name: &str| r.read_vec::<f64>(&format!("truth/sidewall_convection/{name}")).unwrap()[0];
    let count = |name: &str| r.read_vec::<u64>(&format!("truth/sidewall_convection/{name}")).unwrap()[0];
    Truth {
        ids: (r.read_vec::<u32>("truth/ids").unwrap(), r.shape("truth/ids").unwrap()),
        position: both("truth/position"),
        velocity_z: both("truth/velocity_z"),
        radius: r.read_vec::<f64>("truth/radius").unwrap(),
        species: r.read_vec::<u8>("truth/species").unwrap(),
        convection: vec![
            ("layer_width", scalar("layer_width"), "m"),
            ("mean_vertical_velocity_large", scalar("mean_vertical_velocity_large"), "m/s"),
            ("mean_vertical_velocity_small", scalar("mean_vertical_velocity_small"), "m/s"),
        ],
        samples: [count("particle_samples_large"), count("particle_samples_small")],
    }
}

#[derive(Debug, PartialEq)]
enum Outcome {
    Tracked,
    Refused,
    Failure(String),
}

fn run_case(dir: &Path, k: usize, m: &Movie, touched: &[&str], limit: Duration) -> Outcome {
    let movie = dir.join(format!("case{k}.h5"));
    let tracks = dir.join(format!("case{k}-tracks.h5"));
    write(m, &movie);
    let child = Command::new(env!("CARGO_BIN_EXE_granseg"))
        .args(["track", movie.to_str().unwrap(), "-o", tracks.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let pid = child.id();
    let waiter = std::thread::spawn(move || child.wait_with_output().unwrap());
    while !waiter.is_finished() && started.elapsed() < limit {
        std::thread::sleep(Duration::from_millis(10));
    }
    if !waiter.is_finished() {
        let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
        let _ = waiter.join();
        return Outcome::Failure(format!("still running after {limit:?}"));
    }
    let out = waiter.join().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let outcome = match out.status.code() {
        Some(0) => {
            let last = stdout.lines().last().unwrap_or("");
            let lower = last.to_lowercase();
            if !tracks.is_file() {
                Outcome::Failure("exit 0 without a tracks file".into())
            } else if !last.starts_with("wall layer: v_small ") || lower.contains("nan") || lower.contains("inf") {
                Outcome::Failure(format!("exit 0 with the result {last:?}"))
            } else {
                Outcome::Tracked
            }
        }
        Some(2) => {
            let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
            let named = touched.iter().any(|t| stderr.contains(t))
                || MEASUREMENT_FAILURES.iter().any(|f| stderr.contains(f))
                || stderr.contains("not a movie of `granseg movie` (no `layout` attribute")
                || stderr.contains("view = ");
            if errors.len() != 1 {
                Outcome::Failure(format!("{} error lines", errors.len()))
            } else if !named {
                Outcome::Failure("the error names nothing that was changed".into())
            } else {
                Outcome::Refused
            }
        }
        code => Outcome::Failure(format!("exit {code:?}")),
    };
    if let Outcome::Failure(why) = &outcome {
        eprintln!("case {k} ({touched:?}): {why}\n--- stdout:\n{stdout}--- stderr:\n{stderr}");
    } else {
        let _ = std::fs::remove_file(&movie);
    }
    let _ = std::fs::remove_file(&tracks);
    outcome
}

/// The short run filmed for 3 cycles into `dir/real.h5`.
fn film(dir: &Path) -> std::path::PathBuf {
    let config = dir.join("c.toml");
    std::fs::write(&config, CONFIG).unwrap();
    let real = dir.join("real.h5");
    let out =
        common::granseg(&["movie", config.to_str().unwrap(), "-o", real.to_str().unwrap(), "--cycles", "3", "-q"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    real
}

fn fuzz(cases: usize, seed: u64) {
    let dir = common::scratch_in("movie-fuzz", &format!("seed{seed}"));
    let base = read(&film(&dir));
    // the file as rewritten by this test tracks: the rewriting itself is faithful
    assert_eq!(run_case(&dir, usize::MAX, &base, &[], Duration::from_secs(60)), Outcome::Tracked);
    let mut rng = Rng(seed);
    let (mut tracked, mut refused, mut failures) = (0, 0, 0);
    for k in 0..cases {
        let mut m = base.clone();
        let mut touched = mutate(&mut rng, &mut m);
        if rng.below(4) == 0 {
            touched.extend(mutate(&mut rng, &mut m));
        }
        match run_case(&dir, k, &m, &touched, Duration::from_secs(60)) {
            Outcome::Tracked => tracked += 1,
            Outcome::Refused => refused += 1,
            Outcome::Failure(_) => failures += 1,
        }
    }
    eprintln!("{cases} hostile movie files: {tracked} tracked, {refused} refused with exit 2, {failures} failures");
    assert_eq!(failures, 0, "{failures} of {cases} cases failed (printed above)");
    assert!(refused > cases / 2, "only {refused} of {cases} cases were refused: the mutations are too mild");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn damaged_ground_truth_is_refused_by_validate() {
    let dir = common::scratch_in("movie-fuzz", "truth");
    let real = film(&dir);
    let (movie, truth) = (read(&real), read_truth(&real));
    let validate = |t: &Truth, name: &str| {
        let file = dir.join(format!("{name}.h5"));
        write_file(&movie, Some(t), &file);
        common::granseg(&["track", file.to_str().unwrap(), "--validate"])
    };
    // the rewritten file validates as the original does
    let o = validate(&truth, "faithful");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("track purity"));
    // a particle shown where it is not: the pixel of the first id moved to another particle
    let np = truth.radius.len() as u32;
    let first = truth.ids.0.iter().position(|&i| i != u32::MAX).unwrap();
    let shown = truth.ids.0[first];
    type Damage = (&'static str, fn(&mut Truth, usize, u32, u32), &'static str);
    let cases: [Damage; 5] = [
        ("position", |t, _, _, _| t.position.0[7] = f64::NAN, "truth/position[7] = NaN"),
        ("radius", |t, _, _, _| t.radius[0] *= 2.0, "truth/radius[0]"),
        ("species", |t, _, _, _| t.species[0] = 7, "truth/species[0] = 7"),
        ("velocity", |t, _, _, _| t.velocity_z.0[3] = 1e300, "truth/velocity_z[3]"),
        ("ids", |t, px, shown, np| t.ids.0[px] = (shown + np / 2) % np, "whose disk does not cover it"),
    ];
    for (name, damage, needle) in cases {
        let mut t = truth.clone();
        damage(&mut t, first, shown, np);
        let o = validate(&t, name);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains("damaged ground truth") && err.contains(needle), "{name}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn hostile_movie_files() {
    fuzz(150, 1);
}

#[test]
#[ignore = "long: GRANSEG_FUZZ_CASES (default 1000) hostile movie files"]
fn hostile_movie_files_long() {
    let cases = std::env::var("GRANSEG_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(1000);
    let seed = std::env::var("GRANSEG_FUZZ_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(2);
    fuzz(cases, seed);
}
