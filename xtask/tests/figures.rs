//! `cargo xtask figures --quality smoke` end to end for every item: the HDF5 files pass the
//! h5py check (datasets present, units, finite or documented as missing), every PNG decodes
//! and is not blank, a second call reuses the cache, and `--plan` lists the runs.

use std::path::Path;
use std::process::Command;

fn xtask() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
}

#[test]
fn smoke_preset_writes_every_item_readable_by_h5py() {
    let dir = std::env::temp_dir().join(format!("granseg-figures-smoke-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let started = std::time::Instant::now();
    let status = xtask().args(["figures", "--quality", "smoke", "--quiet", "--out"]).arg(&dir).status().unwrap();
    assert!(status.success(), "xtask figures failed");
    eprintln!("smoke preset: {:.0} s", started.elapsed().as_secs_f64());

    let ids: Vec<&str> = granseg_figures::all().iter().map(|f| f.id).collect();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../crates/figures/tests/check_figures.py");
    let out = Command::new("python3").arg(&script).arg(&dir).args(&ids).output().unwrap();
    assert!(
        out.status.success(),
        "h5py check failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );

    for id in &ids {
        let png = dir.join(format!("{id}.png"));
        let img = image::open(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display())).to_rgb8();
        assert!(img.width() > 100 && img.height() > 100, "{id}: {}x{}", img.width(), img.height());
        let first = *img.get_pixel(0, 0);
        let differing = img.pixels().filter(|p| **p != first).count();
        assert!(differing > 500, "{id}: PNG is blank ({differing} pixels differ from the corner)");
    }

    // A second call finds every run in the cache and recomputes nothing (--assemble fails on a
    // missing run; the summary line counts the runs made).
    let out = xtask()
        .args(["figures", "--quality", "smoke", "--quiet", "--only", "fig06_amplitude,tab1_mechanisms", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("(0 run now"), "{stderr}");

    // Same runs with one thread: the same cache bytes (seeds come from the runs, not from
    // scheduling).
    let single = dir.join("single");
    let status = xtask()
        .args(["figures", "--quality", "smoke", "--quiet", "--jobs", "1", "--only", "fig04_relax", "--out"])
        .arg(&single)
        .status()
        .unwrap();
    assert!(status.success());
    for entry in std::fs::read_dir(single.join("cache")).unwrap() {
        let path = entry.unwrap().path();
        let other = dir.join("cache").join(path.file_name().unwrap());
        assert_eq!(
            std::fs::read(&path).unwrap(),
            std::fs::read(&other).unwrap(),
            "{} differs with --jobs 1",
            path.display()
        );
    }

    // The plan lists each run once, with its key and config.
    let plan_file = dir.join("plan.toml");
    let status = xtask()
        .args(["figures", "--quality", "smoke", "--quiet", "--plan"])
        .arg(&plan_file)
        .arg("--out")
        .arg(&dir)
        .status()
        .unwrap();
    assert!(status.success());
    let plan = granseg_figures::Plan::from_toml(&std::fs::read_to_string(&plan_file).unwrap()).unwrap();
    let cached = std::fs::read_dir(dir.join("cache"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "h5"))
        .count();
    assert_eq!(plan.runs.len(), cached);

    // The cost estimate from the cache prices every run by its own drive and comes close to
    // the events the runs took (replicates and Fig. 4's interrupted run share a drive).
    let table = dir.join("estimate.tsv");
    let out = xtask()
        .args(["figures", "--quality", "smoke", "--estimate-from"])
        .arg(dir.join("cache"))
        .arg("--estimate-table")
        .arg(&table)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let line = text.lines().find(|l| l.contains("events estimated from")).unwrap_or_else(|| panic!("{text}"));
    assert!(line.contains(&format!("({} by same drive)", plan.runs.len())), "{line}");
    let estimated: f64 = line.split(": ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    // The per-run table lists the plan's runs in order, and its events add up to the total.
    let rows: Vec<Vec<String>> = std::fs::read_to_string(&table)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split('\t').map(str::to_owned).collect())
        .collect();
    assert_eq!(rows.len(), plan.runs.len());
    for (k, (row, run)) in rows.iter().zip(&plan.runs).enumerate() {
        assert_eq!(
            (row[0].as_str(), row[1].as_str(), row[2].as_str()),
            (k.to_string().as_str(), run.key.as_str(), run.label.as_str())
        );
    }
    let sum: f64 = rows.iter().map(|r| r[3].parse::<f64>().unwrap()).sum();
    assert!((sum / estimated - 1.0).abs() < 1e-3, "table sums to {sum:e}, total {estimated:e}");
    let mut actual = 0.0;
    for e in std::fs::read_dir(dir.join("cache")).unwrap() {
        let r = granseg_h5::H5Reader::open(e.unwrap().path()).unwrap();
        for n in r.attr_names("events").unwrap() {
            if n != "stale" {
                actual += r.attr_u64("events", &n).unwrap() as f64;
            }
        }
    }
    assert!((estimated / actual - 1.0).abs() < 0.25, "estimated {estimated:e} events, the runs took {actual:e}");
    let _ = std::fs::remove_dir_all(&dir);
}
