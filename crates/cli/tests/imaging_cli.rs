//! `granseg render` and `granseg count` end to end on a run file written by `granseg run`:
//! images of the final state, counting an image pair against its ground truth, and
//! `count --validate` against the height rule.

use std::path::{Path, PathBuf};
use std::process::Output;

use granseg_h5::H5Reader;
use granseg_imaging::{HeightRule, Sizes, Sphere, height_rule_counts, io};

mod common;
use common::granseg;

/// Half a layer of each species, a short shake, then rest: a small settled bed.
const TINY: &str = r#"
seed = 3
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
    common::scratch_in("imaging-cli", name)
}

fn ok(o: Output) -> String {
    assert!(
        o.status.success(),
        "stdout {}\nstderr {}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Writes the tiny run file and returns its path.
fn tiny_run(dir: &Path) -> PathBuf {
    let cfg = dir.join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let run = dir.join("tiny.h5");
    ok(granseg(&["run", s(&cfg), "-o", s(&run), "--quiet"]));
    run
}

/// The numbers after `key = ` in `line`.
fn value(line: &str, key: &str) -> usize {
    let at = line.find(key).unwrap_or_else(|| panic!("{key} in {line}")) + key.len();
    line[at..].chars().take_while(char::is_ascii_digit).collect::<String>().parse().unwrap()
}

#[test]
fn render_and_count_a_run_file() {
    let dir = scratch("run");
    let run = tiny_run(&dir);
    let (point, diffuse, ids, truth, csv) =
        (dir.join("p.png"), dir.join("d.png"), dir.join("ids.png"), dir.join("truth.csv"), dir.join("spheres.csv"));
    let out = ok(granseg(&[
        "render",
        s(&run),
        "--view",
        "top",
        "--light",
        "point",
        "-o",
        s(&point),
        "--ids",
        s(&ids),
        "--truth",
        s(&truth),
        "--spheres-csv",
        s(&csv),
    ]));
    assert!(out.contains("rendered 576 spheres, 420x420 px"), "{out}");
    ok(granseg(&["render", s(&run), "--view", "top", "--light", "diffuse", "-o", s(&diffuse)]));
    let p = io::load_gray(&point).unwrap();
    let d = io::load_gray(&diffuse).unwrap();
    assert_eq!(p.dimensions(), (420, 420));
    assert_ne!(p.as_raw(), d.as_raw(), "the two lights give different images");

    // the sphere list is the run file's final state (to 0.1 µm)
    let r = H5Reader::open(&run).unwrap();
    let pos = r.read_vec::<f64>("final_state/position").unwrap();
    let spheres = io::read_spheres_csv(&csv).unwrap();
    assert_eq!(spheres.len(), 576);
    assert!(spheres.iter().zip(pos.chunks(3)).all(|(s, p)| (0..3).all(|k| (s.center[k] - p[k]).abs() < 1e-7)));

    // counting the pair against its ground truth
    let out = ok(granseg(&[
        "count",
        s(&point),
        s(&diffuse),
        "--ids",
        s(&ids),
        "--truth",
        s(&truth),
        "--annotated",
        s(&dir.join("a.png")),
    ]));
    assert!(out.contains("found ") && out.contains("validation: visible"), "{out}");
    assert!(dir.join("a.png").exists());

    // the CSV input gives the same image as the run file, up to pixels flipped by the 0.1 µm
    // rounding of the CSV
    let from_csv = dir.join("p_csv.png");
    ok(granseg(&["render", s(&csv), "--view", "top", "--light", "point", "-o", s(&from_csv)]));
    let q = io::load_gray(&from_csv).unwrap();
    let differ = q.as_raw().iter().zip(p.as_raw()).filter(|(a, b)| a.abs_diff(**b) > 2).count();
    assert!(differ < p.as_raw().len() / 200, "{differ} pixels differ");

    // side and bottom views
    ok(granseg(&["render", s(&run), "--view", "side", "--light", "diffuse", "-o", s(&dir.join("side.png"))]));
    let side = io::load_gray(&dir.join("side.png")).unwrap();
    assert_eq!(side.width(), 252, "24 px per d_L across 25 mm");
    ok(granseg(&["render", s(&run), "--view", "bottom", "-o", s(&dir.join("bottom.png"))]));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn count_validate_prints_image_figures_and_height_rule() {
    let dir = scratch("validate");
    let run = tiny_run(&dir);
    let out = ok(granseg(&["count", "--validate", s(&run)]));
    println!("{out}");
    let line = |start: &str| out.lines().find(|l| l.starts_with(start)).unwrap_or_else(|| panic!("{start} in {out}"));
    for view in ["top ", "bottom "] {
        let l = line(view);
        for key in ["false positives", "misses", "misclassified", "large count", "error rate", "large error rate"] {
            assert!(l.contains(key), "{l}");
        }
    }
    // n_t, n_b of the height rule, computed here from the run file
    let r = H5Reader::open(&run).unwrap();
    let pos = r.read_vec::<f64>("final_state/position").unwrap();
    let radius = r.read_vec::<f64>("final_state/radius").unwrap();
    let spheres: Vec<Sphere> = pos
        .chunks(3)
        .zip(&radius)
        .enumerate()
        .map(|(k, (p, &radius))| Sphere { center: [p[0], p[1], p[2]], radius, id: k as u32 })
        .collect();
    let tb = height_rule_counts(&spheres, &Sizes::PAPER, 0.0, &HeightRule::default());
    let h = line("height rule");
    assert_eq!((value(h, "n_t = "), value(h, "n_b = ")), (tb.n_t, tb.n_b), "{h}");
    // n_t, n_b from the images are the large particles found in the top and bottom views
    let i = line("images");
    let found = |view: &str| value(line(view), "large count ");
    assert_eq!((value(i, "n_t = "), value(i, "n_b = ")), (found("top "), found("bottom ")), "{i}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_imaging_input_exits_2() {
    let dir = scratch("bad");
    let one = granseg(&["count", s(&dir.join("only.png"))]);
    assert_eq!(one.status.code(), Some(2), "{}", String::from_utf8_lossy(&one.stderr));
    let missing = granseg(&["render", s(&dir.join("missing.h5")), "-o", s(&dir.join("x.png"))]);
    assert_eq!(missing.status.code(), Some(2), "{}", String::from_utf8_lossy(&missing.stderr));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("missing.h5"));
    let not_run = granseg(&["count", "--validate", s(&dir.join("x.csv"))]);
    assert_eq!(not_run.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The number after `key` in `line` (a decimal, possibly negative).
fn decimal(line: &str, key: &str) -> f64 {
    let at = line.find(key).unwrap_or_else(|| panic!("{key} in {line}")) + key.len();
    line[at..].chars().take_while(|c| c.is_ascii_digit() || *c == '.' || *c == '-').collect::<String>().parse().unwrap()
}

#[test]
fn count_calibrate_end_to_end_and_its_bad_input() {
    let dir = scratch("calibrate");
    let runs: Vec<PathBuf> = [3, 4]
        .iter()
        .map(|seed| {
            let cfg = dir.join(format!("tiny{seed}.toml"));
            std::fs::write(&cfg, TINY.replace("seed = 3", &format!("seed = {seed}"))).unwrap();
            let run = dir.join(format!("tiny{seed}.h5"));
            ok(granseg(&["run", s(&cfg), "-o", s(&run), "--quiet"]));
            run
        })
        .collect();
    let cal = dir.join("cal.h5");
    let calibrate = |objective: &str, out: Option<&Path>| {
        let mut args =
            vec!["count", "--calibrate", s(&runs[0]), s(&runs[1]), "--bootstrap", "20", "--objective", objective];
        if let Some(o) = out {
            args.extend(["-o", s(o)]);
        }
        ok(granseg(&args))
    };
    let out = calibrate("counts", Some(&cal));
    println!("{out}");
    let last = out.lines().last().unwrap();
    assert!(last.starts_with("calibrated cutoffs: bottom "), "{last}");
    assert!(last.contains(" d_L, top ") && last.contains("; mean |p_images - p_heights| "), "{last}");
    assert!(last.contains("(paper cutoffs: "), "{last}");
    // the file holds what the command printed: the optimum, the objective, each run's image counts
    let r = H5Reader::open(&cal).unwrap();
    let optimum = r.read_vec::<f64>("optimum").unwrap();
    assert!((optimum[0] - decimal(last, "bottom ")).abs() < 0.006, "{optimum:?} {last}");
    assert!((optimum[1] - decimal(last, "top ")).abs() < 0.006, "{optimum:?} {last}");
    assert_eq!(r.attr_str("/", "objective").unwrap(), "counts");
    let images = r.read_vec::<f64>("counts/images").unwrap();
    for (k, run) in runs.iter().enumerate() {
        let line = out.lines().find(|l| l.starts_with(s(run))).unwrap_or_else(|| panic!("{run:?} in {out}"));
        assert_eq!(
            (images[2 * k] as usize, images[2 * k + 1] as usize),
            (value(line, "n_t = "), value(line, "n_b = "))
        );
    }
    // one drive: the p objective's |Δp| is the least over the grid, so no larger than the counts'
    let dp = |out: &str| decimal(out.lines().last().unwrap(), "mean |p_images - p_heights| ");
    let by_p = calibrate("p", None);
    assert!(dp(&by_p) <= dp(&out) + 1e-12, "{by_p}\n{out}");
    // the paper's top rule (the default is the cover rule): recorded in the file; the paper's
    // cutoffs are judged by the paper's rule whichever rule is calibrated, so their mismatch is
    // the same
    let paper_file = dir.join("small_mean.h5");
    let paper = ok(granseg(&[
        "count",
        "--calibrate",
        s(&runs[0]),
        s(&runs[1]),
        "--bootstrap",
        "20",
        "--top-rule",
        "small-mean",
        "-o",
        s(&paper_file),
    ]));
    assert!(paper.contains("top rule small-mean"), "{paper}");
    assert!(out.contains("top rule cover"), "{out}");
    let rp = H5Reader::open(&paper_file).unwrap();
    assert_eq!(rp.attr_str("/", "top_rule").unwrap(), "small-mean");
    assert_eq!(r.attr_str("/", "top_rule").unwrap(), "cover");
    assert_eq!(rp.read_vec::<f64>("mismatch_paper").unwrap(), r.read_vec::<f64>("mismatch_paper").unwrap());
    let bad_rule = granseg(&["count", "--calibrate", s(&runs[0]), s(&runs[1]), "--top-rule", "middle"]);
    assert_eq!(bad_rule.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad_rule.stderr).contains("middle"));
    // bad input: one file; a file that is not a run file (no final state); both name the file
    let one = granseg(&["count", "--calibrate", s(&runs[0])]);
    assert_eq!(one.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&one.stderr).contains("tiny3.h5"), "{}", String::from_utf8_lossy(&one.stderr));
    let not_run = granseg(&["count", "--calibrate", s(&runs[0]), s(&cal)]);
    assert_eq!(not_run.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&not_run.stderr).contains("cal.h5"),
        "{}",
        String::from_utf8_lossy(&not_run.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
