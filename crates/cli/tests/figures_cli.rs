//! `granseg figures task` end to end: a figure run killed with SIGKILL at random moments and run
//! again, or stopped by Slurm's end-of-time signal, writes the same cache file, byte for byte, as
//! the run that never stopped; bad plans, indices, directories and files fail with exit code 2
//! and one line, a damaged cache file is run again, a damaged checkpoint is reported and ignored.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Instant;

use granseg_figures::{Plan, Quality};

mod common;
use common::granseg;

fn scratch(name: &str) -> PathBuf {
    common::scratch_in("figures-test", name)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_input_error(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "exit code of an input error; stderr: {err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains(needle), "{needle:?} not in {err}");
}

/// The smoke plan of Fig. 1: one run of the typical sample, a few seconds of work.
fn one_run_plan(dir: &Path) -> (PathBuf, String) {
    let plan = Plan::new(&[granseg_figures::find("fig01_setup").unwrap()], Quality::Smoke).unwrap();
    assert_eq!(plan.runs.len(), 1);
    let path = dir.join("plan.toml");
    std::fs::write(&path, plan.to_toml()).unwrap();
    (path, plan.runs[0].key.clone())
}

/// The one-run plan in a scratch directory, run once without interruption: its cache file's
/// bytes and how long it took; the cache file is removed again for the run under test.
struct Reference {
    dir: PathBuf,
    plan: String,
    cache_file: PathBuf,
    checkpoint: PathBuf,
    took: std::time::Duration,
    bytes: Vec<u8>,
}

impl Reference {
    fn new(name: &str) -> Reference {
        let dir = scratch(name);
        let (plan, key) = one_run_plan(&dir);
        let plan = plan.to_str().unwrap().to_owned();
        let cache_file = dir.join("cache").join(format!("{key}.h5"));
        let checkpoint = dir.join("checkpoints").join(format!("{key}.h5"));
        let started = Instant::now();
        let o = granseg(&["figures", "task", "--plan", &plan, "--index", "0"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let took = started.elapsed();
        let bytes = std::fs::read(&cache_file).unwrap();
        std::fs::remove_file(&cache_file).unwrap();
        Reference { dir, plan, cache_file, checkpoint, took, bytes }
    }
}

/// Whether process `pid` catches signal `number` (its `SigCgt` mask in /proc).
fn catches(pid: u32, number: u32) -> bool {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("SigCgt:"))
        .and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
        .is_some_and(|mask| mask & (1 << (number - 1)) != 0)
}

/// xorshift64: the kill times, reproducible from the printed seed.
fn next(state: &mut u64) -> u64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    *state
}

#[test]
fn a_run_killed_at_random_moments_and_resumed_writes_the_same_bytes() {
    let r = Reference::new("kill");
    let (dir, plan, cache_file, checkpoint, took, reference) =
        (&r.dir, r.plan.as_str(), &r.cache_file, &r.checkpoint, r.took, &r.bytes[..]);

    let seed = std::process::id() as u64 | 1;
    let mut rng = seed;
    let (mut kills, mut resumed_from_checkpoint) = (0, 0);
    // the share of the uninterrupted run's time at which a life is killed; halved when a run
    // finishes before three kills landed (the machine ran faster than when the reference was
    // timed), the run then started over
    let mut scale = 1.0;
    for _ in 0..12 {
        resumed_from_checkpoint += usize::from(checkpoint.exists());
        let mut child = Command::new(env!("CARGO_BIN_EXE_granseg"))
            .args(["figures", "task", "--plan", plan, "--index", "0", "--checkpoint-every-s", "0"])
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Between 15 % and 45 % of an uninterrupted run: each life gets further than the last.
        let at = took.mul_f64(scale * (0.15 + 0.30 * (next(&mut rng) % 1000) as f64 / 1000.0));
        std::thread::sleep(at);
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            kills += 1;
        }
        child.wait().unwrap();
        if cache_file.exists() {
            if kills >= 3 {
                break;
            }
            std::fs::remove_file(cache_file).unwrap();
            (kills, resumed_from_checkpoint, scale) = (0, 0, scale * 0.5);
        }
    }
    assert!(kills >= 3, "only {kills} kills landed (seed {seed})");
    assert!(resumed_from_checkpoint >= 2, "only {resumed_from_checkpoint} restarts found a checkpoint (seed {seed})");
    let o = granseg(&["figures", "task", "--plan", plan, "--index", "0", "--checkpoint-every-s", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        cache_file.exists() && std::fs::read(cache_file).unwrap() == reference,
        "the resumed run's cache file differs from the uninterrupted run's (seed {seed}, {kills} kills)"
    );
    assert!(!checkpoint.exists(), "a finished run leaves no checkpoint");
    let left: Vec<_> = std::fs::read_dir(dir.join("checkpoints")).unwrap().collect();
    let _ = left; // temporaries of killed writers are removed once they are old; none are read.

    // Run again: nothing to do.
    let o = granseg(&["figures", "task", "--plan", plan, "--index", "0"]);
    assert!(o.status.success() && stderr(&o).contains("already in the cache"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_end_of_time_signal_stops_after_a_checkpoint_and_the_rerun_continues() {
    let r = Reference::new("signal");
    let (dir, plan, cache_file, checkpoint, reference) =
        (&r.dir, r.plan.as_str(), &r.cache_file, &r.checkpoint, &r.bytes[..]);

    for (signal, number) in [("-USR1", 10), ("-TERM", 15)] {
        let child = Command::new(env!("CARGO_BIN_EXE_granseg"))
            .args(["figures", "task", "--plan", plan, "--index", "0"])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Signal as soon as the handler is installed: the run then stops at its first rebuild
        // point after the start (or the resumed checkpoint), whatever the machine's load.
        let started = Instant::now();
        while !catches(child.id(), number) {
            assert!(started.elapsed().as_secs() < 60, "no {signal} handler after 60 s");
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let k = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
        assert!(k.success());
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(75), "{signal}: {}", stderr(&o));
        assert!(stderr(&o).contains("stopped after a checkpoint"), "{}", stderr(&o));
        assert!(checkpoint.exists() && !cache_file.exists());
    }
    let o = granseg(&["figures", "task", "--plan", plan, "--index", "0"]);
    assert!(o.status.success() && stderr(&o).contains("continued from t ="), "{}", stderr(&o));
    assert!(std::fs::read(cache_file).unwrap() == reference, "the continued run differs");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_plans_indices_directories_and_files() {
    let dir = scratch("bad");
    let (plan_path, key) = one_run_plan(&dir);
    let plan = plan_path.to_str().unwrap();
    let text = std::fs::read_to_string(&plan_path).unwrap();

    assert_input_error(
        &granseg(&["figures", "task", "--plan", plan, "--index", "1"]),
        "--index 1: the plan has 1 runs",
    );
    assert_input_error(&granseg(&["figures", "task", "--plan", plan, "--task", "0"]), "the plan has no tasks");
    assert_input_error(
        &granseg(&["figures", "task", "--plan", "/nonexistent/plan.toml", "--index", "0"]),
        "cannot read plan",
    );

    // A plan of another version: its config no longer hashes to its key.
    let edited = dir.join("edited.toml");
    std::fs::write(&edited, text.replacen("seed = ", "seed = 1", 1)).unwrap();
    assert_input_error(
        &granseg(&["figures", "task", "--plan", edited.to_str().unwrap(), "--index", "0"]),
        "the key does not match its config",
    );
    // A task index out of range in the plan's own task list.
    let tasks = dir.join("tasks.toml");
    std::fs::write(&tasks, format!("{text}\n[[task]]\nruns = [3]\nestimated_s = 1.0\n")).unwrap();
    assert_input_error(
        &granseg(&["figures", "task", "--plan", tasks.to_str().unwrap(), "--task", "0"]),
        "run index 3 is out of range",
    );
    // A cache directory that cannot be made: a file where it should be.
    let blocked = dir.join("blocked");
    std::fs::create_dir_all(&blocked).unwrap();
    std::fs::write(blocked.join("cache"), b"not a directory").unwrap();
    assert_input_error(
        &granseg(&["figures", "task", "--plan", plan, "--index", "0", "--dir", blocked.to_str().unwrap()]),
        "cannot create directory",
    );

    // A damaged checkpoint is reported and the run starts afresh; the result is the right one.
    let o = granseg(&["figures", "task", "--plan", plan, "--index", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cache_file = dir.join("cache").join(format!("{key}.h5"));
    let reference = std::fs::read(&cache_file).unwrap();
    std::fs::remove_file(&cache_file).unwrap();
    let checkpoint = dir.join("checkpoints").join(format!("{key}.h5"));
    std::fs::write(&checkpoint, b"\x89HDF\r\n\x1a\n truncated").unwrap();
    let o = granseg(&["figures", "task", "--plan", plan, "--index", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("is unreadable") && stderr(&o).contains("starts afresh"), "{}", stderr(&o));
    assert!(std::fs::read(&cache_file).unwrap() == reference);

    // A truncated cache file: the task runs it again; assembly refuses it with one line.
    std::fs::write(&cache_file, &reference[..reference.len() / 2]).unwrap();
    let o = granseg(&["figures", "assemble", "--plan", plan]);
    assert_input_error(&o, "damaged");
    let o = granseg(&["figures", "task", "--plan", plan, "--index", "0"]);
    assert!(o.status.success() && stderr(&o).contains("is damaged"), "{}", stderr(&o));
    assert!(std::fs::read(&cache_file).unwrap() == reference);
    let o = granseg(&["figures", "assemble", "--plan", plan, "--out", dir.join("figures").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("figures/fig01_setup.h5").exists() && dir.join("figures/fig01_setup.png").exists());

    // A file that holds the run's config and a final state but not the rest of a run file
    // (the task takes it for done): assembly refuses it with one line naming the file.
    {
        let config = Plan::from_toml(&text).unwrap().runs[0].config.clone();
        let f = granseg_h5::H5Writer::create(&cache_file).unwrap();
        f.root().attr_str("config_toml", &config).unwrap();
        f.group("final_state").unwrap().dataset("position", &[0.0f64; 3][..], "m").unwrap();
        f.finish().unwrap();
    }
    let o = granseg(&["figures", "assemble", "--plan", plan]);
    assert_input_error(&o, &format!("cache file {} (index 0", cache_file.display()));
    assert!(stderr(&o).contains("delete it and run its task again"), "{}", stderr(&o));
    std::fs::write(&cache_file, &reference).unwrap();

    // Assembling a plan that is not the one this version writes for its items (a config
    // changed, its key consistent with it).
    let mut other = Plan::from_toml(&text).unwrap();
    other.runs[0].config = other.runs[0].config.replacen("seed = ", "seed = 1", 1);
    other.runs[0].key = granseg_figures::spec::key_of(&other.runs[0].config);
    let other_path = dir.join("other.toml");
    std::fs::write(&other_path, other.to_toml()).unwrap();
    let o = granseg(&["figures", "assemble", "--plan", other_path.to_str().unwrap()]);
    assert_input_error(&o, "written by another version");
    let _ = std::fs::remove_dir_all(&dir);
}
