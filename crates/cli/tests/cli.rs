//! The `granseg` binary end to end: a short run writes a readable run file, the same seed gives
//! the same bytes, and bad input fails with exit code 2, one line, and no file.

use std::path::{Path, PathBuf};
use std::process::Command;

use granseg_h5::H5Reader;

mod common;
use common::granseg;

const SHORT: &str = r#"
seed = 7
[sample]
d_small_mm = 1.19
layers_large = 0.5
layers_small = 0.5
[[stage]]
name = "shake"
frequency_hz = 15.0
gamma = 4.5
cycles = 3
[[stage]]
name = "stop"
kind = "stop"
"#;

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("cli-test", name)
}

fn run(dir: &Path, config: &str, out: &str) -> std::process::Output {
    let cfg = dir.join("config.toml");
    std::fs::write(&cfg, config).unwrap();
    granseg(&["run", cfg.to_str().unwrap(), "-o", dir.join(out).to_str().unwrap(), "--quiet"])
}

#[test]
fn run_writes_a_run_file_and_same_seed_gives_same_bytes() {
    let dir = scratch("run");
    for out in ["a.h5", "b.h5"] {
        let o = run(&dir, SHORT, out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let a = std::fs::read(dir.join("a.h5")).unwrap();
    let b = std::fs::read(dir.join("b.h5")).unwrap();
    assert!(a == b, "same config and seed must give identical bytes");

    let r = H5Reader::open(dir.join("a.h5")).unwrap();
    assert_eq!(r.attr_str("/", "format").unwrap(), "granseg-run/2");
    assert_eq!(r.attr_u64("/", "seed").unwrap(), 7);
    assert!(r.attr_str("/", "config_toml").unwrap().contains("layers_large = 0.5"));
    // 0.5 layers of each: 64 large + 512 small.
    assert_eq!(r.shape("final_state/position").unwrap(), vec![576, 3]);
    assert_eq!(r.units("final_state/position").unwrap(), "m");
    let species = r.read_vec::<u8>("final_state/species").unwrap();
    assert_eq!(species.iter().filter(|&&s| s == 0).count(), 64);
    // The stop stage brought the bed to rest: every centre lies above the plate at rest.
    assert_eq!(r.read_vec::<i64>("stages/came_to_rest").unwrap(), vec![-1, 1]);
    assert_eq!(r.read_strings("stages/name").unwrap(), vec!["shake", "stop"]);
    let z: Vec<f64> = r.read_vec::<f64>("final_state/position").unwrap().chunks(3).map(|p| p[2]).collect();
    let radius = r.read_vec::<f64>("final_state/radius").unwrap();
    assert!(z.iter().zip(&radius).all(|(z, r)| *z >= r * (1.0 - 1e-9)));
    let time = r.read_vec::<f64>("series/time").unwrap();
    assert!(time.windows(2).all(|w| w[1] >= w[0]) && time.len() > 10);
    let _ = std::fs::remove_dir_all(&dir);
}

fn assert_usage_error(o: &std::process::Output, needle: &str) {
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "{err} should mention {needle}");
    assert!(!err.contains("panicked"));
}

#[test]
fn bad_input_exits_2_with_one_line_and_no_file() {
    let dir = scratch("bad");
    let out = dir.join("out.h5");
    let o = granseg(&["run", dir.join("missing.toml").to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_usage_error(&o, "missing.toml");
    assert_usage_error(&run(&dir, &SHORT.replace("gamma = 4.5", "gamma = 4.5\ngama = 1"), "out.h5"), "gama");
    assert_usage_error(&run(&dir, &SHORT.replace("gamma = 4.5", "gamma = -2"), "out.h5"), "stage[0].gamma");
    let too_many = SHORT.replace("layers_small = 0.5", "layers_small = 400.0");
    assert_usage_error(&run(&dir, &too_many, "out.h5"), "sample.layers_small = 400: ");
    assert!(!out.exists());
    assert!(std::fs::read_dir(&dir).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().ends_with(".h5")));
    let _ = std::fs::remove_dir_all(&dir);
}

const OBSERVED: &str = r#"
[[observer]]
kind = "segregation"
interval_s = 0.02
stages = ["shake"]
[[observer]]
kind = "profiles"
name = "profiles_90"
phase_deg = 90.0
stages = ["shake"]
"#;

#[test]
fn observers_attached_in_the_config_write_their_results_into_the_run_file() {
    let dir = scratch("observers");
    let o = run(&dir, &format!("{SHORT}{OBSERVED}"), "obs.h5");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = H5Reader::open(dir.join("obs.h5")).unwrap();
    // Sampled every 0.02 s during the 3 cycles (0.2 s) of the shake stage only.
    let t = r.read_vec::<f64>("observers/segregation/time").unwrap();
    assert!((9..=11).contains(&t.len()), "{} samples", t.len());
    assert!(t.iter().all(|&t| t <= 0.2 + 1e-12));
    let p = r.read_vec::<f64>("observers/segregation/p").unwrap();
    assert_eq!(p.len(), t.len());
    // One phase-resolved sample per cycle.
    let samples = r.read_vec::<f64>("observers/profiles_90/samples").unwrap();
    assert_eq!(samples, vec![3.0]);
    assert_eq!(r.units("observers/profiles_90/temperature_total_small").unwrap(), "m_L g d_L");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_flow_field_is_written_and_drawn() {
    let dir = scratch("flow");
    let flow = "[[observer]]\nkind = \"flow_field\"\ncell_d_large = 2.0\nmax_height_d_large = 8.0\n\
                samples_per_cycle = 10\nstages = [\"shake\"]\n";
    let o = run(&dir, &format!("{SHORT}{flow}"), "flow.h5");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = H5Reader::open(dir.join("flow.h5")).unwrap();
    // 25 mm / (2 × 2.38 mm) = 5.25: 6 columns; 8 d_L / 2 d_L = 4 rows; 10 samples per cycle × 3
    assert_eq!(r.shape("observers/flow_field/xz/vz_small").unwrap(), vec![4, 6]);
    assert_eq!(r.read_vec::<f64>("observers/flow_field/samples").unwrap(), vec![30.0]);
    let counts = r.read_vec::<f64>("observers/flow_field/xz/count_small").unwrap();
    let outside = r.read_vec::<f64>("observers/flow_field/outside").unwrap()[0];
    let n_small = r.read_vec::<u8>("final_state/species").unwrap().iter().filter(|&&s| s == 1).count();
    assert!(counts.iter().sum::<f64>() + outside >= 30.0 * n_small as f64, "every sample is counted");
    let png = dir.join("flow.png");
    let o = granseg(&["flow", dir.join("flow.h5").to_str().unwrap(), "-o", png.to_str().unwrap(), "--relative"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // a PNG: the signature, then the IHDR chunk's width and height (big-endian)
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let (w, h) =
        (u32::from_be_bytes(bytes[16..20].try_into().unwrap()), u32::from_be_bytes(bytes[20..24].try_into().unwrap()));
    assert!(w > 1000 && h > 500, "{w} × {h}");
    // a run file without the observer
    let o = run(&dir, SHORT, "plain.h5");
    assert!(o.status.success());
    let o = granseg(&["flow", dir.join("plain.h5").to_str().unwrap(), "-o", png.to_str().unwrap()]);
    assert_usage_error(&o, "flow_field");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A flow field's datasets by name (under `observers/flow_field/`).
type FlowSets = Vec<(String, Vec<f64>)>;

/// A damaged flow field: a name, the damage, and what the error must say.
type FlowCase<'a> = (&'a str, &'a dyn Fn(&mut FlowSets), &'a str);

/// A run file holding only what `granseg flow` reads: a flow field of 2 rows × 3 columns with
/// 10 samples a cell and 1 mm/s everywhere, then `edit` applied to its datasets.
fn write_flow_file(path: &Path, edit: impl Fn(&mut FlowSets)) {
    let mut sets: FlowSets = vec![
        ("cell".into(), vec![0.005]),
        ("height".into(), vec![0.0025, 0.0075]),
        ("x".into(), vec![0.0025, 0.0075, 0.0125]),
        ("y".into(), vec![0.0025, 0.0075, 0.0125]),
    ];
    for (plane, across) in [("xz", "x"), ("yz", "y")] {
        for species in ["large", "small"] {
            sets.push((format!("{plane}/count_{species}"), vec![10.0; 6]));
            sets.push((format!("{plane}/v{across}_{species}"), vec![1e-3; 6]));
            sets.push((format!("{plane}/vz_{species}"), vec![1e-3; 6]));
        }
    }
    edit(&mut sets);
    let f = granseg_h5::H5Writer::create(path).unwrap();
    f.group("final_state").unwrap().dataset("radius", &[1.19e-3][..], "m").unwrap();
    let g = f.group("observers/flow_field").unwrap();
    for (name, v) in &sets {
        if let Some((sub, leaf)) = name.split_once('/') {
            g.group(sub).unwrap().dataset(leaf, v.as_slice(), "1").unwrap();
        } else {
            g.dataset(name, v.as_slice(), "1").unwrap();
        }
    }
    f.finish().unwrap();
}

#[test]
fn flow_refuses_a_damaged_flow_field_naming_the_dataset() {
    let dir = scratch("flow-bad");
    let png = dir.join("f.png");
    let draw = |name: &str, edit: &dyn Fn(&mut FlowSets)| {
        let file = dir.join(format!("{name}.h5"));
        write_flow_file(&file, edit);
        granseg(&["flow", file.to_str().unwrap(), "-o", png.to_str().unwrap(), "--min-count", "1"])
    };
    let set = |sets: &mut FlowSets, name: &str, v: Vec<f64>| {
        sets.iter_mut().find(|(n, _)| n == name).unwrap().1 = v;
    };
    let o = draw("good", &|_| {});
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cases: [FlowCase<'_>; 8] = [
        ("no_cell", &|s| set(s, "cell", vec![]), "flow_field/cell: []"),
        ("nan_cell", &|s| set(s, "cell", vec![f64::NAN]), "flow_field/cell: [NaN]"),
        ("zero_cell", &|s| set(s, "cell", vec![0.0]), "must be one finite length > 0"),
        ("falling", &|s| set(s, "height", vec![0.0075, 0.0025]), "flow_field/height: 2 values"),
        ("no_x", &|s| set(s, "x", vec![]), "flow_field/x: 0 values"),
        ("short", &|s| set(s, "xz/count_small", vec![10.0; 5]), "xz/count_small: 5 values for 2 × 3 cells"),
        (
            "nan_mean",
            &|s| set(s, "yz/vz_large", vec![1e-3, f64::NAN, 1e-3, 1e-3, 1e-3, 1e-3]),
            "yz/vz_large: NaN in a cell of 10 samples",
        ),
        (
            "empty",
            &|s| s.iter_mut().filter(|(n, _)| n.contains("count_")).for_each(|(_, v)| v.fill(0.0)),
            "no cell of observers/flow_field has enough particle-samples",
        ),
    ];
    for (name, edit, needle) in cases {
        assert_usage_error(&draw(name, edit), needle);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_observer_of_an_unknown_stage_or_kind_is_a_usage_error() {
    let dir = scratch("observers-bad");
    let bad_stage = format!(
        "{SHORT}{}",
        OBSERVED.replace("stages = [\"shake\"]\n[[observer]]", "stages = [\"shaek\"]\n[[observer]]")
    );
    assert_usage_error(&run(&dir, &bad_stage, "x.h5"), "observer[0].stages");
    let bad_kind = format!("{SHORT}[[observer]]\nkind = \"temperature\"\ninterval_s = 1.0\n");
    assert_usage_error(&run(&dir, &bad_kind, "x.h5"), "observer[0]");
    assert!(!dir.join("x.h5").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn theory_prints_the_table_ii_row_and_the_driving_conversion() {
    let o = granseg(&["theory", "--frequency-hz", "80", "--amplitude-dl", "0.33"]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    // Table II of the paper: Barrat–Trizac 1.51, 2.62, 9.11 for d_L/d_S = 1.5, 2, 3.
    for (ratio, bt) in [("1.5", "1.507"), ("2", "2.618"), ("3", "9.112")] {
        assert!(out.lines().any(|l| l.split_whitespace().next() == Some(ratio) && l.contains(bt)), "{ratio}: {out}");
    }
    // 80 Hz at A = 0.33 d_L is the paper's Γ ≈ 20.
    assert!(out.contains("Γ = 20."), "{out}");
    let bad = granseg(&["theory", "--gamma", "3"]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn dump_writes_extended_xyz_frames() {
    let dir = scratch("dump");
    let cfg = dir.join("config.toml");
    std::fs::write(&cfg, SHORT).unwrap();
    let xyz = dir.join("traj.xyz");
    let o = granseg(&[
        "run",
        cfg.to_str().unwrap(),
        "-o",
        dir.join("d.h5").to_str().unwrap(),
        "--quiet",
        "--dump",
        xyz.to_str().unwrap(),
        "--dump-phase-deg",
        "90",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&xyz).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // 3 cycles of shaking, one frame per cycle at phase 90°; the stop has no plate phase.
    assert_eq!(lines.len(), 3 * (576 + 2));
    assert_eq!(lines[0], "576");
    assert!(lines[1].contains("Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3:omega:R:3"));
    assert_eq!(lines[2].split_whitespace().count(), 11);
    assert!(lines[2].starts_with("L ") && lines[578 - 1].starts_with("S "));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The Python example `tests/python/NAME` of docs/hdf5-layout.md: checks that the docs embed it
/// verbatim, then (unless `GRANSEG_SKIP_PY=1`) writes the short run `r.h5` into a scratch
/// directory `what` and runs the script on it; `None` when skipped.
fn docs_python_example(name: &str, what: &str) -> Option<(PathBuf, std::process::Output)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let script = std::fs::read_to_string(root.join("tests/python").join(name)).unwrap();
    let docs = std::fs::read_to_string(root.join("docs/hdf5-layout.md")).unwrap();
    assert!(
        docs.contains(&format!("<!-- begin tests/python/{name} -->\n```python\n{script}```")),
        "docs embed the script verbatim"
    );
    if std::env::var("GRANSEG_SKIP_PY").is_ok_and(|v| v == "1") {
        eprintln!("GRANSEG_SKIP_PY=1: skipped the {what} check");
        return None;
    }
    let dir = scratch(what);
    let o = run(&dir, SHORT, "r.h5");
    assert!(o.status.success());
    let out = Command::new("python3").arg(root.join("tests/python").join(name)).arg(dir.join("r.h5")).output().unwrap();
    Some((dir, out))
}

#[test]
fn the_h5py_run_file_example_of_the_docs_reads_what_rust_wrote() {
    let Some((dir, out)) = docs_python_example("run_example.py", "h5py") else { return };
    assert!(
        out.status.success(),
        "python3 with h5py is needed (pip install h5py): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = String::from_utf8_lossy(&out.stdout);

    let r = H5Reader::open(dir.join("r.h5")).unwrap();
    let z: Vec<f64> = r.read_vec::<f64>("final_state/position").unwrap().chunks(3).map(|p| p[2]).collect();
    let species = r.read_vec::<u8>("final_state/species").unwrap();
    let d = 2.38e-3;
    let small: Vec<f64> = z.iter().zip(&species).filter(|(_, s)| **s == 1).map(|(z, _)| *z).collect();
    let top = small.iter().sum::<f64>() / small.len() as f64 + 0.3 * d;
    let large: Vec<f64> = z.iter().zip(&species).filter(|(_, s)| **s == 0).map(|(z, _)| *z).collect();
    let n_top = large.iter().filter(|&&z| z > top).count();
    let n_bottom = large.iter().filter(|&&z| z < 0.7 * d).count();
    assert_eq!(r.attr_u64("final_state", "n_top").unwrap(), n_top as u64);
    assert_eq!(r.attr_u64("final_state", "n_bottom").unwrap(), n_bottom as u64);
    for expected in [
        "\"particles\": 576".to_string(),
        "\"large\": 64".to_string(),
        format!("\"n_top\": {n_top}"),
        format!("\"n_bottom\": {n_bottom}"),
        "\"stages\": [\"shake\", \"stop\"]".to_string(),
        "\"seed\": 7".to_string(),
    ] {
        assert!(json.contains(&expected), "{expected} in {json}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn pandas_loads_the_stage_log_and_the_series_in_one_line() {
    let Some((dir, out)) = docs_python_example("pandas_example.py", "pandas") else { return };
    if out.status.code() == Some(3) {
        eprintln!("skipped: {}", String::from_utf8_lossy(&out.stderr).trim());
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    assert!(out.status.success(), "python3 with h5py is needed: {}", String::from_utf8_lossy(&out.stderr));
    let json = String::from_utf8_lossy(&out.stdout);

    let r = H5Reader::open(dir.join("r.h5")).unwrap();
    let log = granseg_h5::read_stage_log(&r).unwrap();
    let end: Vec<String> = log.iter().map(|s| format!("{:?}", s.end_s)).collect();
    let t = r.read_vec::<f64>("series/time").unwrap().len();
    let pair = *r.read_vec::<u64>("series/events_pair").unwrap().last().unwrap();
    assert!(pair > 0);
    let events = ["cell", "lid", "pair", "plate", "plate_resting", "stale", "wall"];
    // The sorted, quoted column names: these plus one per event kind.
    let columns = |names: &[&str]| -> Vec<String> {
        names
            .iter()
            .map(|c| c.to_string())
            .chain(events.iter().map(|e| format!("events_{e}")))
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .map(|c| format!("\"{c}\""))
            .collect()
    };
    let stage_columns = columns(&[
        "amplitude_m",
        "came_to_rest",
        "end_s",
        "final_energy_per_particle_j",
        "frequency_hz",
        "kind",
        "name",
        "start_s",
    ]);
    let series_columns = columns(&["energy_rotational", "energy_translational", "time"]);
    for expected in [
        "\"stage_rows\": 2".to_string(),
        format!("\"stage_columns\": [{}]", stage_columns.join(", ")),
        "\"names\": [\"shake\", \"stop\"]".to_string(),
        "\"kinds\": [0, 1]".to_string(),
        "\"kind_names\": {\"shake\": 0, \"stop\": 1}".to_string(),
        "\"came_to_rest\": [-1, 1]".to_string(),
        format!("\"end_s\": [{}]", end.join(", ")),
        format!("\"series_rows\": {t}"),
        format!("\"series_columns\": [{}]", series_columns.join(", ")),
        format!("\"last_pair_events\": {pair}"),
        "\"species_names\": {\"large\": 0, \"small\": 1}".to_string(),
    ] {
        assert!(json.contains(&expected), "{expected} in {json}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_killed_run_resumed_from_its_checkpoint_gives_the_same_bytes() {
    let dir = scratch("resume");
    let config = SHORT
        .replace("[[stage]]\nname = \"shake\"", "[output]\ncheckpoint_interval_s = 0.05\n[[stage]]\nname = \"shake\"");
    let cfg = dir.join("config.toml");
    std::fs::write(&cfg, &config).unwrap();
    let (cfg, full, part, ckpt) =
        (cfg.to_str().unwrap(), dir.join("full.h5"), dir.join("part.h5"), dir.join("ckpt.h5"));
    let o = granseg(&["run", cfg, "-o", full.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // Start with checkpoints, kill the process as soon as the first checkpoint exists.
    let mut child = Command::new(env!("CARGO_BIN_EXE_granseg"))
        .args(["run", cfg, "-o", part.to_str().unwrap(), "--quiet", "--checkpoint", ckpt.to_str().unwrap()])
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while !ckpt.exists() && started.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(ckpt.exists(), "a checkpoint was written");
    let _ = std::fs::remove_file(&part);

    let o = granseg(&[
        "run",
        cfg,
        "-o",
        part.to_str().unwrap(),
        "--quiet",
        "--checkpoint",
        ckpt.to_str().unwrap(),
        "--resume",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read(&full).unwrap() == std::fs::read(&part).unwrap(),
        "resumed run differs from the uninterrupted one"
    );

    // A checkpoint of another config is refused.
    std::fs::write(dir.join("other.toml"), config.replace("seed = 7", "seed = 8")).unwrap();
    let o = granseg(&[
        "run",
        dir.join("other.toml").to_str().unwrap(),
        "-o",
        dir.join("other.h5").to_str().unwrap(),
        "--checkpoint",
        ckpt.to_str().unwrap(),
        "--resume",
    ]);
    assert_usage_error(&o, "another config");
    let _ = std::fs::remove_dir_all(&dir);
}
