//! Integration tests of granseg-h5: round trips, units, atomic writes, determinism, h5py check.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use granseg_h5::{Error, H5Reader, H5Writer, ObjectKind};
use ndarray::{Array2, Array3, arr2};

/// A fresh, empty directory for one test under cargo's scratch directory for integration tests.
fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("granseg-h5").join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn dir_entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

/// The sample file most tests use: every dataset and attribute type, nested groups.
fn write_sample(path: &Path) {
    let w = H5Writer::create(path).unwrap();
    let root = w.root();
    root.attr_str("title", "Schröter et al. 2006 — µ = 0.3").unwrap();
    root.attr_f64("gamma", 4.5).unwrap();
    root.attr_i64("offset", -7).unwrap();
    root.attr_u64("seed", u64::MAX).unwrap();
    root.attr_f64s("range", &[0.5, 1.5, f64::INFINITY]).unwrap();
    root.attr_f64s("no_values", &[]).unwrap();
    root.attr_f64("undefined", f64::NAN).unwrap();
    root.dataset("time", &[0.0, 0.25, 0.5][..], "s").unwrap();

    let g = w.group("state/large").unwrap();
    g.attr_str("species", "L").unwrap();
    g.dataset("positions", &arr2(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]), "m")
        .unwrap()
        .describe("particle centres")
        .unwrap()
        .attr_f64("d_large_mm", 2.38)
        .unwrap();
    g.dataset_shaped("cube", &(0..24).map(f64::from).collect::<Vec<_>>(), &[2, 3, 4], "1").unwrap();
    g.dataset("ids", &[1u32, 2, 3][..], "1").unwrap();
    g.dataset("image", &Array2::<u8>::from_shape_fn((2, 2), |(i, j)| (10 * i + j) as u8), "1").unwrap();
    g.dataset("signed", &[-1i32, 0, i32::MAX][..], "1").unwrap();
    g.dataset("signed64", &[i64::MIN, 0][..], "1").unwrap();
    g.dataset("events", &[0u64, u64::MAX][..], "1").unwrap();
    g.dataset("empty", &[0.0f64; 0][..], "m").unwrap();
    // A transposed (non-standard-layout) view is written in its logical row-major order.
    let base = arr2(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    g.dataset("transposed", base.t(), "m").unwrap();
    drop(g);
    w.finish().unwrap();
}

#[test]
fn round_trip_every_dataset_and_attribute_type() {
    let dir = scratch("round_trip");
    let path = dir.join("sample.h5");
    write_sample(&path);
    let r = H5Reader::open(&path).unwrap();

    assert_eq!(r.attr_str("/", "title").unwrap(), "Schröter et al. 2006 — µ = 0.3");
    assert_eq!(r.attr_f64("", "gamma").unwrap(), 4.5);
    assert_eq!(r.attr_i64("/", "offset").unwrap(), -7);
    assert_eq!(r.attr_u64("/", "seed").unwrap(), u64::MAX);
    assert_eq!(r.attr_f64s("/", "range").unwrap(), vec![0.5, 1.5, f64::INFINITY]);
    assert_eq!(r.attr_f64s("/", "no_values").unwrap(), Vec::<f64>::new());
    assert!(r.attr_f64("/", "undefined").unwrap().is_nan());
    assert_eq!(r.attr_str("state/large", "species").unwrap(), "L");

    assert_eq!(r.read_vec::<f64>("time").unwrap(), vec![0.0, 0.25, 0.5]);
    let pos = r.read_array::<f64>("/state/large/positions").unwrap();
    assert_eq!(pos.shape(), &[2, 3]);
    assert_eq!(pos.into_dimensionality::<ndarray::Ix2>().unwrap(), arr2(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]));
    assert_eq!(r.description("state/large/positions").unwrap().as_deref(), Some("particle centres"));
    assert_eq!(r.attr_f64("state/large/positions", "d_large_mm").unwrap(), 2.38);
    assert_eq!(r.description("time").unwrap(), None);

    let cube = r.read_array::<f64>("state/large/cube").unwrap();
    assert_eq!(cube.shape(), &[2, 3, 4]);
    let expected = Array3::from_shape_fn((2, 3, 4), |(i, j, k)| (12 * i + 4 * j + k) as f64);
    assert_eq!(cube.into_dimensionality::<ndarray::Ix3>().unwrap(), expected);

    assert_eq!(r.read_vec::<u32>("state/large/ids").unwrap(), vec![1, 2, 3]);
    assert_eq!(r.shape("state/large/image").unwrap(), vec![2, 2]);
    assert_eq!(r.read_vec::<u8>("state/large/image").unwrap(), vec![0, 1, 10, 11]);
    assert_eq!(r.read_vec::<i32>("state/large/signed").unwrap(), vec![-1, 0, i32::MAX]);
    assert_eq!(r.read_vec::<i64>("state/large/signed64").unwrap(), vec![i64::MIN, 0]);
    assert_eq!(r.read_vec::<u64>("state/large/events").unwrap(), vec![0, u64::MAX]);
    assert_eq!(r.shape("state/large/empty").unwrap(), vec![0]);
    assert!(r.read_vec::<f64>("state/large/empty").unwrap().is_empty());
    assert_eq!(r.shape("state/large/transposed").unwrap(), vec![3, 2]);
    assert_eq!(r.read_vec::<f64>("state/large/transposed").unwrap(), vec![1.0, 4.0, 2.0, 5.0, 3.0, 6.0]);

    assert_eq!(r.members("/").unwrap(), vec!["state", "time"]);
    assert_eq!(r.members("state").unwrap(), vec!["large"]);
    assert_eq!(r.kind("state").unwrap(), Some(ObjectKind::Group));
    assert_eq!(r.kind("state/large/ids").unwrap(), Some(ObjectKind::Dataset));
    assert_eq!(r.kind("state/small").unwrap(), None);
    assert_eq!(r.kind("time/below_a_dataset").unwrap(), None);
    assert_eq!(r.attr_names("state/large/positions").unwrap(), vec!["d_large_mm", "description", "units"]);
}

/// Every dataset, found by walking the file, carries a non-empty `units` string.
#[test]
fn every_dataset_has_units() {
    let dir = scratch("units");
    let path = dir.join("sample.h5");
    write_sample(&path);
    let r = H5Reader::open(&path).unwrap();
    let mut stack = vec!["/".to_owned()];
    let mut n = 0;
    while let Some(group) = stack.pop() {
        for m in r.members(&group).unwrap() {
            let child = if group == "/" { format!("/{m}") } else { format!("{group}/{m}") };
            match r.kind(&child).unwrap() {
                Some(ObjectKind::Group) => stack.push(child),
                Some(ObjectKind::Dataset) => {
                    let units = r.units(&child).unwrap();
                    assert!(!units.is_empty(), "{child} has empty units");
                    n += 1;
                }
                None => panic!("{child} listed but not found"),
            }
        }
    }
    assert_eq!(n, 10);
    assert_eq!(r.units("state/large/positions").unwrap(), "m");
}

#[test]
fn empty_units_are_refused() {
    let dir = scratch("empty_units");
    let w = H5Writer::create(dir.join("f.h5")).unwrap();
    let err = w.root().dataset("x", &[1.0][..], "").unwrap_err();
    assert!(matches!(err, Error::EmptyUnits { ref object, .. } if object == "/x"), "{err}");
    assert!(err.to_string().contains("use \"1\" for a dimensionless quantity"), "{err}");
}

#[test]
fn dropped_writer_leaves_no_file_and_no_temp_file() {
    let dir = scratch("atomic_drop");
    let path = dir.join("run.h5");
    {
        let w = H5Writer::create(&path).unwrap();
        w.group("state").unwrap().dataset("x", &[1.0, 2.0][..], "m").unwrap();
        assert!(!path.exists(), "the target must not exist before finish");
        assert_eq!(dir_entries(&dir).len(), 1, "only the temporary file while writing");
    }
    assert!(!path.exists());
    assert_eq!(dir_entries(&dir), Vec::<String>::new());
}

#[test]
fn panic_while_writing_leaves_no_file() {
    let dir = scratch("atomic_panic");
    let path = dir.join("run.h5");
    let result = std::panic::catch_unwind(|| {
        let w = H5Writer::create(&path).unwrap();
        w.root().dataset("x", &[1.0][..], "m").unwrap();
        panic!("interrupted run");
    });
    assert!(result.is_err());
    assert_eq!(dir_entries(&dir), Vec::<String>::new());
}

#[test]
fn unfinished_writer_keeps_the_old_file_and_finish_replaces_it() {
    let dir = scratch("atomic_replace");
    let path = dir.join("fig.h5");
    let w = H5Writer::create(&path).unwrap();
    w.root().attr_i64("version", 1).unwrap();
    w.finish().unwrap();

    let w = H5Writer::create(&path).unwrap();
    w.root().attr_i64("version", 2).unwrap();
    drop(w);
    assert_eq!(H5Reader::open(&path).unwrap().attr_i64("/", "version").unwrap(), 1);

    let w = H5Writer::create(&path).unwrap();
    w.root().attr_i64("version", 3).unwrap();
    w.finish().unwrap();
    assert_eq!(H5Reader::open(&path).unwrap().attr_i64("/", "version").unwrap(), 3);
    assert_eq!(dir_entries(&dir), vec!["fig.h5"]);
}

/// Same calls, same bytes, even a few seconds apart: HDF5's object time stamps are off.
#[test]
fn same_calls_give_identical_bytes() {
    let dir = scratch("determinism");
    let a = dir.join("a.h5");
    let b = dir.join("b.h5");
    write_sample(&a);
    // HDF5 stamps objects in whole seconds; wait past a second boundary.
    std::thread::sleep(std::time::Duration::from_millis(1100));
    write_sample(&b);
    let (a, b) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(!a.is_empty());
    assert!(
        a == b,
        "files differ: {} vs {} bytes, first difference at byte {:?}",
        a.len(),
        b.len(),
        a.iter().zip(&b).position(|(x, y)| x != y)
    );
}

#[test]
fn errors_name_the_file_and_the_object() {
    let dir = scratch("errors");
    let path = dir.join("err.h5");
    let w = H5Writer::create(&path).unwrap();
    let g = w.group("a/b").unwrap();
    assert_eq!(g.path(), "/a/b");
    g.dataset("x", &[1.0, 2.0][..], "m").unwrap().attr_str("note", "n").unwrap();

    let e = g.dataset("x", &[1.0][..], "m").unwrap_err();
    assert!(matches!(e, Error::AlreadyExists { ref object, .. } if object == "/a/b/x"), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("err.h5") && msg.contains("/a/b/x"), "{msg}");

    let e = g.attr_f64("gamma", 1.0).and_then(|g| g.attr_f64("gamma", 2.0)).unwrap_err();
    assert!(matches!(e, Error::AlreadyExists { ref object, .. } if object == "/a/b@gamma"), "{e}");

    let e = g.dataset_shaped("y", &[1.0, 2.0, 3.0], &[2, 2], "m").unwrap_err();
    assert!(matches!(e, Error::ShapeMismatch { len: 3, .. }), "{e}");
    assert!(e.to_string().contains("/a/b/y"), "{e}");

    let e = g.group("x").unwrap_err();
    assert!(matches!(e, Error::WrongKind { expected: "group", found: "dataset", .. }), "{e}");
    let e = g.dataset("p/q", &[1.0][..], "m").unwrap_err();
    assert!(matches!(e, Error::InvalidName { .. }), "{e}");
    let e = g.attr_str("s", "nul\0inside").unwrap_err();
    assert!(matches!(e, Error::NulInString { position: 3, .. }), "{e}");
    // Reopening an existing group works and sees its members.
    w.group("/a").unwrap().group("b").unwrap().dataset("z", &[0u8][..], "1").unwrap();
    drop(g);
    w.finish().unwrap();

    let r = H5Reader::open(&path).unwrap();
    assert_eq!(r.members("a/b").unwrap(), vec!["x", "z"]);
    let e = r.read_vec::<i32>("a/b/x").unwrap_err();
    assert!(matches!(e, Error::TypeMismatch { ref object, .. } if object == "/a/b/x"), "{e}");
    assert!(e.to_string().contains("read as int32"), "{e}");
    let e = r.attr_f64("a/b/x", "note").unwrap_err();
    assert!(matches!(e, Error::TypeMismatch { ref object, .. } if object == "/a/b/x@note"), "{e}");
    let e = r.attr_str("a/b/x", "missing").unwrap_err();
    assert!(matches!(e, Error::NotFound { ref object, .. } if object == "/a/b/x@missing"), "{e}");
    let e = r.read_vec::<f64>("a/nothing").unwrap_err();
    assert!(matches!(e, Error::NotFound { .. }), "{e}");
    let e = r.members("a/b/x").unwrap_err();
    assert!(matches!(e, Error::WrongKind { expected: "group", .. }), "{e}");

    let e = H5Writer::create(dir.join("no_such_dir").join("f.h5")).unwrap_err();
    assert!(e.to_string().contains("create temporary file"), "{e}");
    let e = H5Reader::open(dir.join("missing.h5")).unwrap_err();
    assert!(e.to_string().contains("missing.h5"), "{e}");
}

// ---- the h5py check ------------------------------------------------------------------------

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Whether `python3 -c "import h5py"` works; otherwise fails the test with the fix, unless
/// GRANSEG_SKIP_PY=1 asks to skip.
fn h5py_available(test: &str) -> bool {
    let ok = Command::new("python3").args(["-c", "import h5py"]).output().map(|o| o.status.success()).unwrap_or(false);
    if ok {
        return true;
    }
    if std::env::var("GRANSEG_SKIP_PY").as_deref() == Ok("1") {
        eprintln!("{test}: skipped: python3 with h5py is not importable and GRANSEG_SKIP_PY=1");
        return false;
    }
    panic!(
        "{test}: python3 with h5py is needed to check files as a user reads them: \
         run `pip install h5py` (or set GRANSEG_SKIP_PY=1 to skip this test)"
    );
}

fn run_check(h5: &Path, expect: &Path) -> std::process::Output {
    Command::new("python3")
        .arg(repo_root().join("tests/python/check_h5.py"))
        .arg(h5)
        .arg(expect)
        .output()
        .expect("run python3")
}

/// JSON number, shortest round-trip form; NaN and Infinity as Python's json reads them.
fn json_f64(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x.is_infinite() {
        if x > 0.0 { "Infinity".into() } else { "-Infinity".into() }
    } else if x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{x:.1}")
    } else {
        format!("{x:?}")
    }
}

fn json_f64s(xs: &[f64]) -> String {
    let items: Vec<String> = xs.iter().copied().map(json_f64).collect();
    format!("[{}]", items.join(", "))
}

#[test]
fn h5py_reads_what_we_write() {
    if !h5py_available("h5py_reads_what_we_write") {
        return;
    }
    let dir = scratch("h5py");
    let path = dir.join("sample.h5");
    write_sample(&path);

    let cube: Vec<String> = (0..2)
        .map(|i| {
            let rows: Vec<String> =
                (0..3).map(|k| json_f64s(&(0..4).map(|l| f64::from(12 * i + 4 * k + l)).collect::<Vec<_>>())).collect();
            format!("[{}]", rows.join(", "))
        })
        .collect();
    let entries = [
        ("/time", "float64", "[3]", "s", json_f64s(&[0.0, 0.25, 0.5])),
        ("/state/large/positions", "float64", "[2, 3]", "m", "[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]".into()),
        ("/state/large/cube", "float64", "[2, 3, 4]", "1", format!("[{}]", cube.join(", "))),
        ("/state/large/ids", "uint32", "[3]", "1", "[1, 2, 3]".into()),
        ("/state/large/image", "uint8", "[2, 2]", "1", "[[0, 1], [10, 11]]".into()),
        ("/state/large/signed", "int32", "[3]", "1", format!("[-1, 0, {}]", i32::MAX)),
        ("/state/large/signed64", "int64", "[2]", "1", format!("[{}, 0]", i64::MIN)),
        ("/state/large/events", "uint64", "[2]", "1", format!("[0, {}]", u64::MAX)),
        ("/state/large/empty", "float64", "[0]", "m", "[]".into()),
        ("/state/large/transposed", "float64", "[3, 2]", "m", "[[1, 4], [2, 5], [3, 6]]".into()),
    ];
    let datasets: Vec<String> = entries
        .iter()
        .map(|(name, dtype, shape, units, values)| {
            format!("    \"{name}\": {{\"dtype\": \"{dtype}\", \"shape\": {shape}, \"units\": \"{units}\", \"values\": {values}}}")
        })
        .collect();
    let mut j = String::new();
    j.push_str("{\n  \"exact_datasets\": true,\n  \"datasets\": {\n");
    j.push_str(&datasets.join(",\n"));
    j.push_str("\n  },\n");
    j.push_str("  \"attributes\": {\n");
    j.push_str("    \"/\": {\"title\": \"Schröter et al. 2006 — µ = 0.3\", \"gamma\": 4.5, \"offset\": -7, ");
    writeln!(j, "\"seed\": {}, \"range\": [0.5, 1.5, Infinity], \"no_values\": [], \"undefined\": NaN}},", u64::MAX)
        .unwrap();
    j.push_str("    \"/state/large\": {\"species\": \"L\"},\n");
    j.push_str("    \"/state/large/positions\": {\"description\": \"particle centres\", \"d_large_mm\": 2.38}\n");
    j.push_str("  }\n}\n");
    let expect = dir.join("expect.json");
    std::fs::write(&expect, &j).unwrap();

    let out = run_check(&path, &expect);
    assert!(
        out.status.success(),
        "check_h5.py failed:\n{}\n{}\nexpectations:\n{j}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );

    // The checker catches a wrong expectation, and says what differs.
    let wrong = dir.join("wrong.json");
    std::fs::write(
        &wrong,
        "{\"datasets\": {\"/time\": {\"units\": \"ms\", \"values\": [0.0, 0.25, 0.75]}}, \
          \"attributes\": {\"/\": {\"gamma\": 4.0, \"seed\": \"x\"}}}",
    )
    .unwrap();
    let out = run_check(&path, &wrong);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    for needle in ["/time@units", "first at flat index 2", "/@gamma", "/@seed"] {
        assert!(stderr.contains(needle), "missing {needle:?} in:\n{stderr}");
    }
}

/// The h5py example of docs/hdf5-layout.md is tests/python/read_example.py, verbatim, and runs.
#[test]
fn docs_h5py_example_is_the_tested_script() {
    let root = repo_root();
    let script = std::fs::read_to_string(root.join("tests/python/read_example.py")).unwrap();
    let doc = std::fs::read_to_string(root.join("docs/hdf5-layout.md")).unwrap();
    let begin = "<!-- begin tests/python/read_example.py -->\n```python\n";
    let end = "```\n<!-- end tests/python/read_example.py -->";
    let start = doc.find(begin).expect("docs/hdf5-layout.md lacks the example's begin marker") + begin.len();
    let stop = doc[start..].find(end).expect("docs/hdf5-layout.md lacks the example's end marker") + start;
    assert_eq!(&doc[start..stop], script, "docs/hdf5-layout.md: the h5py example differs from the script");

    if !h5py_available("docs_h5py_example_is_the_tested_script") {
        return;
    }
    let dir = scratch("docs_example");
    let path = dir.join("sample.h5");
    write_sample(&path);
    let out = Command::new("python3").arg(root.join("tests/python/read_example.py")).arg(&path).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    for line in [
        "@title = 'Schröter et al. 2006 — µ = 0.3'",
        "/state/large/positions: float64 (2, 3) [m]",
        "/state/large/image: uint8 (2, 2) [1]",
        "/time: float64 (3,) [s]",
    ] {
        assert!(stdout.lines().any(|l| l == line), "missing {line:?} in:\n{stdout}");
    }
}

/// A small run output by hand: three particles, a shake and a stop stage, three samples.
fn run_output() -> granseg_physics::RunOutput {
    use glam::DVec3;
    use granseg_physics::config::StageKind;
    use granseg_physics::run::{Series, Snapshot, StageRecord};
    use granseg_physics::{EventCounts, Species};
    let counts = |k: u64| EventCounts {
        pair: 10 * k,
        wall: k,
        plate: 3 * k,
        plate_resting: k / 2,
        lid: 0,
        cell: 20 * k,
        stale: 5 * k,
    };
    let stage = |name: &str, kind, start_s, end_s, came_to_rest, k| StageRecord {
        name: name.into(),
        kind,
        frequency_hz: if kind == StageKind::Shake { 15.0 } else { 0.0 },
        amplitude_m: if kind == StageKind::Shake { 5e-3 } else { 0.0 },
        start_s,
        end_s,
        events: counts(k),
        came_to_rest,
        final_energy_per_particle_j: 1e-6 / k as f64,
    };
    let v = |x: f64| DVec3::new(x, -x, 2.0 * x);
    granseg_physics::RunOutput {
        stages: vec![
            stage("shake", StageKind::Shake, 0.0, 0.5, None, 4),
            stage("stop", StageKind::Stop, 0.5, 0.75, Some(true), 1),
        ],
        series: Series {
            time_s: vec![0.0, 0.25, 0.5],
            energy_translational_j: vec![1.0, 2.0, 3.0],
            energy_rotational_j: vec![0.1, 0.2, 0.3],
            events: vec![[0; 7], [1, 2, 3, 4, 5, 6, 7], [10, 20, 30, 40, 50, 60, 70]],
        },
        final_state: Snapshot {
            time_s: 0.75,
            positions_m: vec![v(1e-3), v(2e-3), v(3e-3)],
            velocities_m_s: vec![v(0.1); 3],
            angular_velocities_rad_s: vec![v(1.0); 3],
            species: vec![Species::Large, Species::Small, Species::Small],
            radii_m: vec![1.19e-3, 0.595e-3, 0.595e-3],
        },
        counts: counts(5),
    }
}

fn write_run(path: &Path, out: &granseg_physics::RunOutput) {
    let provenance = granseg_h5::Provenance { config_toml: "seed = 1", seed: 1, version: "0", git_revision: "none" };
    let segregation = granseg_observables::segregation::SegregationState {
        time_s: 0.75,
        n_top: 1,
        n_bottom: 0,
        n_large: 1,
        p: 1.0,
        centre_of_mass_large_m: 2e-3,
        centre_of_mass_small_m: 5e-3,
    };
    granseg_h5::write_run_file(path, &provenance, out, &segregation, &[]).unwrap();
}

#[test]
fn run_file_tables_are_parallel_columns_and_species_an_enum() {
    let dir = scratch("run_file_tables");
    let file = dir.join("run.h5");
    let out = run_output();
    write_run(&file, &out);
    let r = H5Reader::open(&file).unwrap();
    assert_eq!(r.attr_str("/", "format").unwrap(), granseg_h5::RUN_FORMAT);
    // Every member of /stages and /series is a 1-D dataset of the table's length.
    for (group, rows) in [("stages", 2), ("series", 3)] {
        for m in r.members(group).unwrap() {
            let at = format!("{group}/{m}");
            assert_eq!(r.kind(&at).unwrap(), Some(ObjectKind::Dataset), "{at}");
            assert_eq!(r.shape(&at).unwrap(), vec![rows], "{at}");
        }
    }
    assert_eq!(r.read_vec::<u64>("series/events_wall").unwrap(), vec![0, 2, 20]);
    assert_eq!(r.read_vec::<u64>("series/events_stale").unwrap(), vec![0, 7, 70]);
    assert_eq!(r.read_vec::<u64>("stages/events_pair").unwrap(), vec![40, 10]);
    assert_eq!(r.read_vec::<i64>("stages/came_to_rest").unwrap(), vec![-1, 1]);
    assert_eq!(r.read_vec::<u8>("stages/kind").unwrap(), vec![0, 1]);
    assert_eq!(r.enum_members("stages/kind").unwrap(), Some(vec![("shake".into(), 0), ("stop".into(), 1)]));
    assert_eq!(r.read_vec::<u8>("final_state/species").unwrap(), vec![0, 1, 1]);
    assert_eq!(r.enum_members("final_state/species").unwrap(), Some(vec![("large".into(), 0), ("small".into(), 1)]));
    assert_eq!(r.enum_members("final_state/radius").unwrap(), None);
    // The stage log reads back exactly.
    assert_eq!(granseg_h5::read_stage_log(&r).unwrap(), out.stages);
}

#[test]
fn the_stage_log_of_the_first_layout_still_reads_and_an_unknown_layout_is_named() {
    let dir = scratch("run_file_v1");
    let out = run_output();
    // The first layout, as it was written: one group of attributes per stage.
    let old = dir.join("v1.h5");
    let w = H5Writer::create(&old).unwrap();
    w.root().attr_str("format", granseg_h5::RUN_FORMAT_V1).unwrap();
    let log = w.group("stages").unwrap();
    log.attr_u64("count", 2).unwrap();
    for (k, st) in out.stages.iter().enumerate() {
        let g = log.group(&format!("{k:02}")).unwrap();
        let kind = if st.kind == granseg_physics::config::StageKind::Shake { "shake" } else { "stop" };
        g.attr_str("name", &st.name).unwrap().attr_str("kind", kind).unwrap();
        g.attr_f64("frequency_hz", st.frequency_hz).unwrap().attr_f64("amplitude_m", st.amplitude_m).unwrap();
        g.attr_f64("start_s", st.start_s).unwrap().attr_f64("end_s", st.end_s).unwrap();
        g.attr_f64("final_energy_per_particle_j", st.final_energy_per_particle_j).unwrap();
        if let Some(rest) = st.came_to_rest {
            g.attr_i64("came_to_rest", rest as i64).unwrap();
        }
        for (name, value) in st.events.named() {
            g.attr_u64(&format!("events_{name}"), value).unwrap();
        }
    }
    drop(log);
    w.finish().unwrap();
    assert_eq!(granseg_h5::read_stage_log(&H5Reader::open(&old).unwrap()).unwrap(), out.stages);

    let future = dir.join("v9.h5");
    let w = H5Writer::create(&future).unwrap();
    w.root().attr_str("format", "granseg-run/9").unwrap();
    w.finish().unwrap();
    let e = granseg_h5::read_stage_log(&H5Reader::open(&future).unwrap()).unwrap_err();
    assert!(matches!(&e, Error::UnsupportedFormat { found, .. } if found == "granseg-run/9"), "{e}");
    let message = e.to_string();
    assert!(message.contains("granseg-run/9") && message.contains(granseg_h5::RUN_FORMAT), "{message}");
}

#[test]
fn a_compressed_stack_reads_back_exactly_and_is_smaller() {
    let dir = scratch("compressed");
    let path = dir.join("stack.h5");
    // 20 frames of 50 × 40 ids, mostly one value (as id buffers are)
    let (n, h, w) = (20usize, 50usize, 40usize);
    let data: Vec<u32> = (0..n * h * w).map(|k| if k % 97 == 0 { k as u32 } else { u32::MAX }).collect();
    let f = H5Writer::create(&path).unwrap();
    f.root().dataset_compressed("ids", &data, &[n, h, w], "1").unwrap();
    f.finish().unwrap();
    let r = H5Reader::open(&path).unwrap();
    assert_eq!(r.shape("ids").unwrap(), vec![n, h, w]);
    assert_eq!(r.read_vec::<u32>("ids").unwrap(), data);
    assert_eq!(r.units("ids").unwrap(), "1");
    let size = std::fs::metadata(&path).unwrap().len();
    assert!(size < (n * h * w * 4 / 4) as u64, "{size} bytes");
    // a shape that does not fit the data is refused, naming the object
    let f = H5Writer::create(dir.join("bad.h5")).unwrap();
    let e = f.root().dataset_compressed("ids", &data, &[n, h, w + 1], "1").unwrap_err().to_string();
    assert!(e.contains("ids"), "{e}");
}
