//! Bad input that is known before the first event fails before it: unwritable output and
//! checkpoint paths, hand-edited checkpoints, out-of-range `render` and `count` options; and
//! HDF5 files are written atomically even when the process is killed at any write step.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::granseg;

const SHORT: &str = r#"
seed = 7
[sample]
d_small_mm = 1.19
n_large = 4
n_small = 20
[output]
checkpoint_interval_s = 0.1
[[stage]]
name = "shake"
frequency_hz = 15.0
gamma = 4.5
cycles = 3
[[stage]]
name = "stop"
kind = "stop"
duration_s = 0.05
"#;

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("hardening", name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn assert_usage_error(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "{err} should mention {needle}");
}

#[test]
fn unwritable_output_and_checkpoint_paths_fail_before_the_run() {
    let dir = scratch("paths");
    let cfg = dir.join("c.toml");
    // A run long enough that an error only at its end would be noticed as a wait.
    std::fs::write(&cfg, SHORT.replace("cycles = 3", "cycles = 300")).unwrap();
    let missing = dir.join("missing/out.h5");
    let o = granseg(&["run", s(&cfg), "-o", s(&missing), "-q"]);
    assert_usage_error(&o, "-o/--output");
    assert_usage_error(&o, "does not exist");
    assert_usage_error(&granseg(&["run", s(&cfg), "-o", s(&dir), "-q"]), "is a directory");
    let o = granseg(&["run", s(&cfg), "-o", s(&dir.join("out.h5")), "--checkpoint", s(&missing), "-q"]);
    assert_usage_error(&o, "--checkpoint");
    let o = granseg(&["run", s(&cfg), "-o", s(&dir.join("out.h5")), "--checkpoint", s(&dir), "-q"]);
    assert_usage_error(&o, "--checkpoint");
    // A directory that takes no new file (unless this runs as root, who may write anyway).
    let ro = dir.join("ro");
    std::fs::create_dir(&ro).unwrap();
    let mut perm = std::fs::metadata(&ro).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o555);
    std::fs::set_permissions(&ro, perm).unwrap();
    if std::fs::write(ro.join("probe"), b"").is_err() {
        assert_usage_error(&granseg(&["run", s(&cfg), "-o", s(&ro.join("out.h5")), "-q"]), "cannot create a file");
    }
    assert!(!dir.join("out.h5").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn edited_checkpoints_are_refused_with_exit_code_2() {
    let dir = scratch("checkpoints");
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, SHORT).unwrap();
    let ckpt = dir.join("ckpt.h5");
    let o = granseg(&["run", s(&cfg), "-o", s(&dir.join("full.h5")), "--checkpoint", s(&ckpt), "-q"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (config_toml, good) = granseg_h5::read_checkpoint(&ckpt).unwrap();
    let resume = |edited: &granseg_physics::RunCheckpoint, toml: &str| {
        granseg_h5::write_checkpoint(&ckpt, toml, edited).unwrap();
        let out = dir.join("resumed.h5");
        let o = granseg(&["run", s(&cfg), "-o", s(&out), "--checkpoint", s(&ckpt), "--resume", "-q"]);
        assert!(!out.exists(), "no run file from a refused checkpoint");
        o
    };
    // A stage index out of range (once resumed with exit code 0 and a run file of 1 of 2 stages).
    let bad_stage = granseg_physics::RunCheckpoint { stage: 7, ..good.clone() };
    assert_usage_error(&resume(&bad_stage, &config_toml), "stage index 7");
    let mut fewer = good.clone();
    fewer.engine.positions_m.pop();
    assert_usage_error(&resume(&fewer, &config_toml), "particles");
    let other_seed = config_toml.replace("seed = 7", "seed = 8");
    assert_ne!(other_seed, config_toml);
    assert_usage_error(&resume(&good, &other_seed), "another config (or seed)");
    // Another format version.
    let w = granseg_h5::H5Writer::create(&ckpt).unwrap();
    w.root().attr_str("format", "granseg-checkpoint-0").unwrap();
    w.finish().unwrap();
    let o = granseg(&["run", s(&cfg), "-o", s(&dir.join("r.h5")), "--checkpoint", s(&ckpt), "--resume", "-q"]);
    assert_usage_error(&o, "format");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn render_and_count_refuse_options_and_inputs_out_of_range() {
    let dir = scratch("imaging");
    let csv = dir.join("s.csv");
    std::fs::write(&csv, "x_m,y_m,z_m,radius_m,id\n0.01,0.01,0.001,0.0006,0\n0.005,0.005,0.001,0.0012,1\n").unwrap();
    let (point, diffuse, ids, truth) = (dir.join("p.png"), dir.join("d.png"), dir.join("ids.png"), dir.join("t.csv"));
    let o = granseg(&["render", s(&csv), "-o", s(&point), "--ids", s(&ids), "--truth", s(&truth)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(granseg(&["render", s(&csv), "-o", s(&diffuse), "--light", "diffuse"]).status.success());
    // A radius in mm written as metres (once a hang in the ground-truth loop).
    let big = dir.join("big.csv");
    std::fs::write(&big, "x_m,y_m,z_m,radius_m,id\n0.01,0.01,0.01,1.19,0\n").unwrap();
    assert_usage_error(&granseg(&["render", s(&big), "-o", s(&dir.join("b.png"))]), "radius_m = 1.19");
    // A sphere outside the tube, and one 1000 m above the bed in focus (once a hang: the bed
    // behind it spread over circles of confusion of 84 000 px, pixel by pixel).
    let outside = dir.join("outside.csv");
    std::fs::write(&outside, "x_m,y_m,z_m,radius_m,id\n0.01,0.01,0.001,0.0006,0\n0.5,0.005,0.001,0.0012,1\n").unwrap();
    assert_usage_error(&granseg(&["render", s(&outside), "-o", s(&dir.join("b.png"))]), "sphere 1 has x = 0.5 m");
    let high = dir.join("high.csv");
    let mut text = String::from("x_m,y_m,z_m,radius_m,id\n0.0125,0.0125,1000,0.0012,0\n");
    for k in 0..60 {
        text +=
            &format!("{},{},0.001,0.0006,{}\n", 0.002 + 0.003 * (k % 8) as f64, 0.002 + 0.003 * (k / 8) as f64, k + 1);
    }
    std::fs::write(&high, text).unwrap();
    let o = granseg(&["render", s(&high), "-o", s(&dir.join("h.png"))]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = granseg(&["render", s(&high), "--view", "side", "-o", s(&dir.join("h.png"))]);
    assert_usage_error(&o, "image size (px)");
    // A blur of 1e6 px (once a hang in render and count).
    assert_usage_error(&granseg(&["render", s(&csv), "-o", s(&dir.join("b.png")), "--blur=1e6"]), "--blur = 1000000");
    assert_usage_error(&granseg(&["count", s(&point), s(&diffuse), "--blur=1e6"]), "--blur = 1000000");
    for (flag, value) in [("--noise", "-1"), ("--uneven", "2"), ("--px-per-dl", "0"), ("--d-large-mm", "nan")] {
        let arg = format!("{flag}={value}");
        assert_usage_error(&granseg(&["count", s(&point), s(&diffuse), &arg]), flag);
        assert_usage_error(&granseg(&["render", s(&csv), "-o", s(&dir.join("b.png")), &arg]), flag);
    }
    // An id buffer of another size (once a 200.7 % error rate with exit code 0) ...
    let small_ids = dir.join("ids_small.png");
    assert!(
        granseg(&["render", s(&csv), "-o", s(&dir.join("q.png")), "--px-per-dl", "20", "--ids", s(&small_ids)])
            .status
            .success()
    );
    let o = granseg(&["count", s(&point), s(&diffuse), "--ids", s(&small_ids), "--truth", s(&truth)]);
    assert_usage_error(&o, "--ids");
    // ... or format (a grey image).
    let o = granseg(&["count", s(&point), s(&diffuse), "--ids", s(&point), "--truth", s(&truth)]);
    assert_usage_error(&o, "8-bit RGB");
    let o = granseg(&["count", s(&point), s(&diffuse), "--ids", s(&ids), "--truth", s(&truth)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("error rate 0.00%"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run file whose final state has a particle outside its tube (1000 m above the plate, or
/// beyond a wall) is refused by `render` and `count --validate`, naming the particle; before,
/// the top view hung and `count --validate` reported the height rule's counts as success.
#[test]
fn a_final_state_outside_the_tube_is_refused() {
    let dir = scratch("outside");
    for (name, bad) in [("high", [0.0125, 0.0125, 1000.0]), ("beyond", [0.03, 0.0125, 0.001])] {
        let run = dir.join(format!("{name}.h5"));
        let w = granseg_h5::H5Writer::create(&run).unwrap();
        let root = w.root();
        root.attr_str("config_toml", SHORT).unwrap();
        let fs = w.group("final_state").unwrap();
        let position = [bad[0], bad[1], bad[2], 0.010, 0.010, 0.0006];
        fs.dataset_shaped("position", &position[..], &[2, 3], "m").unwrap();
        fs.dataset("radius", &[1.19e-3, 0.595e-3][..], "m").unwrap();
        fs.dataset("species", &[0u8, 1][..], "1").unwrap();
        drop(fs);
        drop(root);
        w.finish().unwrap();
        let axis = if name == "high" { "z = 1000 m" } else { "x = 0.03 m" };
        assert_usage_error(&granseg(&["render", s(&run), "-o", s(&dir.join("x.png"))]), axis);
        assert_usage_error(&granseg(&["count", "--validate", s(&run)]), axis);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `strace -e inject=SYSCALL:signal=SIGKILL:when=N` kills the run at the N-th call of each
/// write step (every `pwrite64` of HDF5, `fsync`, `close`, `rename`); afterwards the run file and
/// the checkpoint are each either absent or byte for byte those of the uninterrupted run.
#[test]
fn a_kill_at_any_write_step_leaves_no_file_or_the_complete_one() {
    if Command::new("strace").arg("-V").output().is_err() {
        eprintln!("skipped: strace is not installed (apt-get install strace)");
        return;
    }
    let dir = scratch("atomic");
    let cfg = dir.join("c.toml");
    // One checkpoint time (at the first upward zero crossing after 0.1 s).
    std::fs::write(&cfg, SHORT).unwrap();
    let (reference, reference_ckpt) = (dir.join("ref.h5"), dir.join("ref_ckpt.h5"));
    let o = granseg(&["run", s(&cfg), "-o", s(&reference), "--checkpoint", s(&reference_ckpt), "-q"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (reference, reference_ckpt) = (std::fs::read(&reference).unwrap(), std::fs::read(&reference_ckpt).unwrap());
    let mut kills = 0;
    for syscall in ["pwrite64", "fsync", "rename", "close"] {
        for when in 1.. {
            let (out, ckpt) = (dir.join("out.h5"), dir.join("ckpt.h5"));
            let _ = std::fs::remove_file(&out);
            let _ = std::fs::remove_file(&ckpt);
            let inject = format!("inject={syscall}:signal=SIGKILL:when={when}");
            let o = Command::new("strace")
                .args(["-f", "-o", "/dev/null", "-e", &format!("trace={syscall}"), "-e", &inject])
                .arg(env!("CARGO_BIN_EXE_granseg"))
                .args(["run", s(&cfg), "-o", s(&out), "--checkpoint", s(&ckpt), "-q"])
                .output()
                .unwrap();
            for (path, expected) in [(&out, &reference), (&ckpt, &reference_ckpt)] {
                if let Ok(bytes) = std::fs::read(path) {
                    assert!(
                        &bytes == expected,
                        "killed at {syscall} #{when}: {} differs from the uninterrupted run's",
                        path.display()
                    );
                }
            }
            if o.status.success() {
                break;
            }
            kills += 1;
            assert!(when < 500, "{syscall}: still killed after {when} calls");
        }
    }
    assert!(kills > 10, "the injections killed the run {kills} times");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A bed at Γ 0.5 without the TC model collapses (about 9e4 pair collisions per particle per
/// simulated second from 0.1 s on): the run stops at 0.4 s with exit code 2, naming the stage and
/// its `tc_s` key, instead of running its 2 s (an hour of wall time). Long (about a minute):
/// `cargo test --release -p granseg --test hardening -- --ignored`.
#[test]
#[ignore = "about a minute of simulation"]
fn a_collapsing_stage_without_the_tc_model_stops_with_exit_code_2() {
    let dir = scratch("collapse");
    let cfg = dir.join("c.toml");
    std::fs::write(
        &cfg,
        "seed = 1\n[sample]\nd_small_mm = 1.19\nlayers_large = 1.0\nlayers_small = 1.0\n[output]\nseries_interval_s = 0.005\n\
         [[stage]]\nname = \"settle\"\nfrequency_hz = 15.0\ngamma = 0.5\nduration_s = 2.0\n",
    )
    .unwrap();
    let o = granseg(&["run", s(&cfg), "-o", s(&dir.join("out.h5")), "-q"]);
    assert_usage_error(&o, "stage \"settle\" (stage[0]): inelastic collapse at t = 0.4000 s");
    assert_usage_error(&o, "stage[0].tc_s");
    assert!(!dir.join("out.h5").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
