//! Hostile configs for `granseg run`: every sample of `data/samples/`, shortened, with one or two
//! values replaced by bad ones (zero, negative, tiny, huge, NaN, infinite, wrong types), keys
//! removed or added, bytes flipped, the text cut, or random bytes. Each case runs the binary
//! with a short time limit and must end with exit code 0 (a completed run with its file) or 2
//! with one message naming a config key; a panic, an abort, another exit code or a config that
//! is invalid yet still running at the limit fails the test. A valid config still running at the
//! limit is a long run, counted and reported, not a failure.
//!
//! `fuzz_configs` runs 120 seeded cases; `GRANSEG_FUZZ_CASES=2000 cargo test --release -p
//! granseg --test fuzz -- --ignored fuzz_configs_long` runs as many as asked (default 1000).
//! The inputs that once failed are kept in `tests/fuzz_corpus/` and run by `fuzz_corpus`.
//! `fuzz_imaging_options` gives `render` and `count` bad numeric options and bad sphere lists.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::Rng;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A sample made short: every stage one cycle or 0.01 s, a stop stage at most 0.05 s.
fn shortened(text: &str) -> toml::Table {
    let mut t: toml::Table = text.parse().expect("samples parse");
    if let Some(toml::Value::Array(stages)) = t.get_mut("stage") {
        for s in stages.iter_mut().filter_map(|s| s.as_table_mut()) {
            let stop = s.get("kind").and_then(|k| k.as_str()) == Some("stop");
            s.remove("cycles");
            s.remove("duration_s");
            if stop {
                s.insert("duration_s".into(), 0.05.into());
            } else if s.contains_key("frequency_hz") {
                s.insert("cycles".into(), 1.into());
            } else {
                s.insert("duration_s".into(), 0.01.into());
            }
        }
    }
    t
}

fn samples() -> Vec<(String, toml::Table)> {
    let mut v: Vec<(String, toml::Table)> = std::fs::read_dir(repo().join("data/samples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            (p.file_name().unwrap().to_string_lossy().into_owned(), shortened(&std::fs::read_to_string(&p).unwrap()))
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    assert!(v.len() >= 10, "data/samples/ holds the samples");
    v
}

/// Every leaf of a table as (path of keys, key name).
fn leaves(t: &toml::Table) -> Vec<Vec<String>> {
    fn walk(v: &toml::Value, at: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    at.push(k.clone());
                    walk(v, at, out);
                    at.pop();
                }
            }
            toml::Value::Array(a) if a.iter().all(|x| x.is_table()) && !a.is_empty() => {
                for (i, v) in a.iter().enumerate() {
                    at.push(i.to_string());
                    walk(v, at, out);
                    at.pop();
                }
            }
            _ => out.push(at.clone()),
        }
    }
    let mut out = Vec::new();
    walk(&toml::Value::Table(t.clone()), &mut Vec::new(), &mut out);
    out
}

/// The value at `path` (keys and array indices) as a mutable reference.
fn at<'a>(t: &'a mut toml::Table, path: &[String]) -> Option<&'a mut toml::Value> {
    let (first, rest) = path.split_first()?;
    let mut v = t.get_mut(first.as_str())?;
    for k in rest {
        v = match v {
            toml::Value::Table(t) => t.get_mut(k.as_str())?,
            toml::Value::Array(a) => a.get_mut(k.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(v)
}

const BAD: &[&str] = &[
    "0",
    "-1",
    "-0.0",
    "1e-300",
    "1e300",
    "nan",
    "inf",
    "-inf",
    "1e-12",
    "0.001",
    "1e6",
    "1e9",
    "18446744073709551615",
    "-9223372036854775808",
    "4294967296",
    "2.5",
    "\"text\"",
    "\"\"",
    "\"a\\u0000b\"",
    "true",
    "[]",
    "[1, 2]",
    "{}",
    "1979-05-27",
];

fn bad_value(text: &str) -> toml::Value {
    match format!("x = {text}").parse::<toml::Table>() {
        Ok(t) => t["x"].clone(),
        Err(_) => toml::Value::String(text.to_string()),
    }
}

/// Known config keys: a message that names the mutated key, or any of these, names a key.
const KEYS: &[&str] = &[
    "seed",
    "sample",
    "d_large_mm",
    "d_small_mm",
    "density_g_cm3",
    "n_large",
    "n_small",
    "layers_large",
    "layers_small",
    "initial_speed_m_s",
    "container",
    "width_mm",
    "height_mm",
    "lateral",
    "gravity_m_s2",
    "collisions",
    "e_normal",
    "mu",
    "beta_particle",
    "e_normal_wall",
    "mu_wall",
    "beta_wall",
    "mu_plate",
    "beta_plate",
    "velocity_dependent",
    "tc_s",
    "engine",
    "rest_speed_m_s",
    "paranoid",
    "output",
    "series_interval_s",
    "checkpoint_interval_s",
    "stage",
    "name",
    "kind",
    "frequency_hz",
    "gamma",
    "amplitude_mm",
    "amplitude_dl",
    "cycles",
    "duration_s",
    "rest_energy",
    "observer",
    "interval_s",
    "samples_per_cycle",
    "phase_deg",
    "every_cycles",
];

/// One generated case: the config text and the keys it changed.
fn case(rng: &mut Rng, samples: &[(String, toml::Table)]) -> (String, Vec<String>) {
    let (name, base) = &samples[rng.below(samples.len())];
    let mut t = base.clone();
    let mut touched = Vec::new();
    let kind = rng.below(20);
    if kind == 0 {
        let n = rng.below(300);
        let bytes: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
        return (String::from_utf8_lossy(&bytes).into_owned(), vec![format!("random bytes ({name})")]);
    }
    if kind == 2 {
        // The shortened sample as it is: a run that must complete (or still run at the limit).
        return (toml::to_string(&t).unwrap(), vec![format!("unchanged ({name})")]);
    }
    if kind == 1 {
        t.entry("observer").or_insert_with(|| toml::Value::Array(Vec::new()));
        if let Some(toml::Value::Array(a)) = t.get_mut("observer") {
            let kinds = ["profiles", "segregation", "msd", "sidewall_convection", "phase_profiles", "nope"];
            let mut o = toml::Table::new();
            o.insert("kind".into(), kinds[rng.below(kinds.len())].into());
            let fields = ["interval_s", "samples_per_cycle", "phase_deg", "every_cycles", "bin_width_d_large"];
            o.insert(fields[rng.below(fields.len())].into(), bad_value(BAD[rng.below(BAD.len())]));
            a.push(toml::Value::Table(o));
        }
        touched.push("observer".into());
    }
    let mutations = 1 + rng.below(2);
    for _ in 0..mutations {
        let all = leaves(&t);
        if all.is_empty() {
            break;
        }
        let path = all[rng.below(all.len())].clone();
        touched.push(path.last().cloned().unwrap_or_default());
        match rng.below(8) {
            0 => {
                let (last, parent) = path.split_last().unwrap();
                let table =
                    if parent.is_empty() { Some(&mut t) } else { at(&mut t, parent).and_then(|v| v.as_table_mut()) };
                if let Some(table) = table {
                    table.remove(last.as_str());
                }
            }
            1 => {
                if let Some(toml::Value::Table(parent)) = at(&mut t, &path[..path.len().saturating_sub(1)]) {
                    parent.insert("surplus_key".into(), 1.into());
                    touched.push("surplus_key".into());
                }
            }
            _ => {
                let text = BAD[rng.below(BAD.len())];
                // A value TOML cannot hold (an integer beyond i64) goes in as its text.
                let v = bad_value(text);
                if let Some(slot) = at(&mut t, &path) {
                    *slot = v;
                }
            }
        }
    }
    let mut text = toml::to_string(&t).unwrap_or_default();
    match rng.below(10) {
        0 if !text.is_empty() => text.truncate(rng.below(text.len())),
        1 if !text.is_empty() => {
            let mut bytes = text.into_bytes();
            for _ in 0..1 + rng.below(3) {
                let k = rng.below(bytes.len());
                bytes[k] = rng.next() as u8;
            }
            text = String::from_utf8_lossy(&bytes).into_owned();
        }
        _ => {}
    }
    (text, touched)
}

/// How one case ended.
#[derive(Debug, PartialEq)]
enum Outcome {
    Completed,
    InputError,
    /// A valid config still running at the limit.
    Long,
    Failure(String),
}

fn run_case(dir: &Path, k: usize, text: &str, touched: &[String], limit: Duration) -> Outcome {
    let cfg = dir.join(format!("case{k}.toml"));
    let out = dir.join(format!("case{k}.h5"));
    std::fs::write(&cfg, text).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_granseg"))
        .args(["run", cfg.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut stderr);
    }
    let outcome = match status.map(|s| s.code()) {
        None => {
            let valid = granseg_physics::RunConfig::parse(text)
                .is_ok_and(|(c, v)| granseg_observables::spec::build_all(&c.observers, &v).is_ok());
            if valid { Outcome::Long } else { Outcome::Failure("invalid config still running at the limit".into()) }
        }
        Some(Some(0)) => {
            if out.is_file() {
                Outcome::Completed
            } else {
                Outcome::Failure("exit 0 without a run file".into())
            }
        }
        Some(Some(2)) => {
            let lines = stderr.lines().filter(|l| !l.trim().is_empty()).count();
            let names_key = touched.iter().any(|k| !k.is_empty() && stderr.contains(k.as_str()))
                || KEYS.iter().any(|k| stderr.contains(k))
                || stderr.contains("TOML parse error")
                || stderr.contains("stream did not contain valid UTF-8");
            if lines != 1 {
                Outcome::Failure(format!("{lines} lines of error"))
            } else if !names_key {
                Outcome::Failure("the error names no key".into())
            } else if out.exists() {
                Outcome::Failure("exit 2 but a run file was written".into())
            } else {
                Outcome::InputError
            }
        }
        Some(code) => Outcome::Failure(format!("exit {code:?}")),
    };
    let _ = std::fs::remove_file(&out);
    if let Outcome::Failure(why) = &outcome {
        eprintln!("case {k} ({touched:?}): {why}\n--- stderr:\n{stderr}--- config:\n{text}\n");
    } else if outcome == Outcome::Long {
        eprintln!("case {k} ({touched:?}): valid, still running at {limit:?}");
        let _ = std::fs::remove_file(&cfg);
    } else {
        let _ = std::fs::remove_file(&cfg);
    }
    outcome
}

fn fuzz(cases: usize, seed: u64, limit: Duration) {
    let dir = std::env::temp_dir().join(format!("granseg-fuzz-{}-{seed}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let samples = samples();
    let mut rng = Rng(seed);
    let (mut completed, mut input, mut long, mut failures) = (0, 0, 0, 0);
    for k in 0..cases {
        let (text, touched) = case(&mut rng, &samples);
        match run_case(&dir, k, &text, &touched, limit) {
            Outcome::Completed => completed += 1,
            Outcome::InputError => input += 1,
            Outcome::Long => long += 1,
            Outcome::Failure(_) => failures += 1,
        }
    }
    eprintln!(
        "fuzz: {cases} cases (seed {seed}): {completed} completed, {input} input errors (exit 2), {long} valid and still running at {limit:?}, {failures} failures"
    );
    assert_eq!(failures, 0, "failed cases are kept in {}", dir.display());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fuzz_configs() {
    fuzz(120, 1, Duration::from_secs(3));
}

#[test]
#[ignore = "long: GRANSEG_FUZZ_CASES cases (default 1000)"]
fn fuzz_configs_long() {
    let cases = std::env::var("GRANSEG_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(1000);
    let seed = std::env::var("GRANSEG_FUZZ_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(2);
    fuzz(cases, seed, Duration::from_secs(20));
}

/// Every input that once failed (panic, abort, endless run, an error after the run): each must
/// now fail at once with exit code 2, naming the key given in its first line (`# key: …`).
#[test]
fn fuzz_corpus() {
    let dir = std::env::temp_dir().join(format!("granseg-fuzz-corpus-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_corpus");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&corpus).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert!(files.len() >= 8, "the corpus holds the cases that once failed");
    for (k, path) in files.iter().enumerate() {
        let text = std::fs::read_to_string(path).unwrap();
        let key = text.lines().next().and_then(|l| l.strip_prefix("# key: ")).expect("first line: # key: …").trim();
        let out = Command::new(env!("CARGO_BIN_EXE_granseg"))
            .args(["run", path.to_str().unwrap(), "-o", dir.join(format!("x{k}.h5")).to_str().unwrap(), "--quiet"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {stderr}", path.display());
        assert_eq!(stderr.lines().count(), 1, "{}: {stderr}", path.display());
        assert!(stderr.contains(key), "{} should name {key}: {stderr}", path.display());
        assert!(!dir.join(format!("x{k}.h5")).exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `render` and `count` with one or two numeric options, or one sphere of the list, set to bad
/// values: each ends with exit code 0, or 2 with one line naming the option (or the input file),
/// within the time limit.
#[test]
fn fuzz_imaging_options() {
    let dir = std::env::temp_dir().join(format!("granseg-fuzz-imaging-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("s.csv");
    let good = "x_m,y_m,z_m,radius_m,id\n0.01,0.01,0.001,0.0006,0\n0.005,0.005,0.001,0.0012,1\n";
    std::fs::write(&csv, good).unwrap();
    let (point, diffuse) = (dir.join("p.png"), dir.join("d.png"));
    let bin = env!("CARGO_BIN_EXE_granseg");
    for (out, light) in [(&point, "point"), (&diffuse, "diffuse")] {
        let o = Command::new(bin)
            .args(["render", csv.to_str().unwrap(), "-o", out.to_str().unwrap(), "--light", light])
            .output()
            .unwrap();
        assert!(o.status.success());
    }
    let flags = [
        "--blur",
        "--noise",
        "--uneven",
        "--px-per-dl",
        "--d-large-mm",
        "--d-small-mm",
        "--width-mm",
        "--z-max-mm",
        "--aperture",
    ];
    let values = ["0", "-1", "1e-300", "1e300", "1e6", "NaN", "inf", "-inf", "0.5", "3", "1e-3", "x"];
    let mut rng = Rng(7);
    let (mut ok, mut refused) = (0, 0);
    for k in 0..60 {
        let count = rng.below(2) == 0;
        let mut args: Vec<String> = if count {
            vec!["count".into(), point.to_str().unwrap().into(), diffuse.to_str().unwrap().into()]
        } else {
            vec!["render".into(), csv.to_str().unwrap().into(), "-o".into(), dir.join("o.png").to_str().unwrap().into()]
        };
        let mut named = Vec::new();
        if !count && rng.below(4) == 0 {
            let field = ["0.01", "0.0012", "1.19", "-1", "nan", "1e300", "1e-300"][rng.below(7)];
            let bad = good.replace("0.0012", field);
            let path = dir.join(format!("bad{k}.csv"));
            std::fs::write(&path, bad).unwrap();
            args[1] = path.to_str().unwrap().into();
            named.push(format!("bad{k}.csv"));
        }
        for _ in 0..1 + rng.below(2) {
            let flag = flags[rng.below(flags.len())];
            if count && matches!(flag, "--z-max-mm") {
                continue;
            }
            args.push(format!("{flag}={}", values[rng.below(values.len())]));
            named.push(flag.to_string());
        }
        let mut child = Command::new(bin).args(&args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
        let started = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if started.elapsed() > Duration::from_secs(20) {
                let _ = child.kill();
                panic!("{args:?} still running after 20 s");
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        let mut stderr = String::new();
        use std::io::Read;
        child.stderr.take().unwrap().read_to_string(&mut stderr).unwrap();
        match status.code() {
            Some(0) => ok += 1,
            Some(2) => {
                // One line of ours, or clap's refusal of a value that is no number (its usage
                // hint follows on lines of their own).
                let clap = stderr.contains("For more information, try '--help'");
                assert!(clap || stderr.trim_end().lines().count() == 1, "{args:?}: {stderr}");
                // clap names the flag as `--flag <VALUE>` for values it cannot parse.
                assert!(named.iter().any(|n| stderr.contains(n.as_str())), "{args:?}: {stderr}");
                refused += 1;
            }
            other => panic!("{args:?}: exit {other:?}: {stderr}"),
        }
    }
    eprintln!("fuzz_imaging_options: 60 cases: {ok} ran, {refused} refused with exit code 2");
    let _ = std::fs::remove_dir_all(&dir);
}
