//! Submission to Slurm: price the runs of a plan, pack them into batch tasks, split the tasks
//! into job arrays a stock Slurm accepts, and submit the arrays and the assembly after them.
//!
//! - **Packing.** A run estimated at `max_task_s` or more is a task of its own; the others are
//!   packed first-fit by decreasing cost into tasks of at most `max_task_s`, so cheap runs share
//!   a task and the number of tasks stays small. Runs already cached are in no task.
//! - **Arrays.** Tasks are ordered by cost and cut into arrays whose tasks differ by at most a
//!   factor of two in cost and which have fewer tasks than the cluster's `MaxArraySize`; each
//!   array's `--time` is its longest task's estimate times `margin` (at least `min_time_s`), so a
//!   cheap task does not wait in the queue for a long run's limit.
//! - **Surviving the batch system.** Every array has `--requeue` (preemption, node failure),
//!   `--open-mode=append` (one log across restarts) and `--signal=B:USR1@300`: the job script
//!   passes the signal to `granseg figures task`, which writes a checkpoint at its next rebuild
//!   point and exits with [`EXIT_INTERRUPTED`]; the script then requeues its own task, which
//!   continues from the checkpoint. On a requeue, preemption or cancel Slurm sends TERM to every
//!   process of the job: granseg checkpoints the same way, and Slurm decides what runs again. A `granseg` killed outright (exit 137: out of memory, `kill
//!   -9`) is requeued the same way, up to `max_restarts` times; it loses the work since its last
//!   checkpoint. A task whose runs are all cached exits at once.
//! - **Assembly.** One job with `--dependency=afterok:ARRAY…` and `--kill-on-invalid-dep=yes`:
//!   it runs once every task succeeded, and is removed if one failed for good.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use granseg_figures::{Plan, PlanTask};

use crate::cache::{self, Cached};
use crate::estimate::Pricing;
use crate::input_error;

/// Exit code of `granseg figures task` when it stopped after a checkpoint (asked to by a
/// signal): run it again to continue (`EX_TEMPFAIL` of sysexits.h).
pub const EXIT_INTERRUPTED: u8 = 75;

/// Slurm's default `MaxArraySize` (array indices 0 … 1000).
pub const DEFAULT_MAX_ARRAY_SIZE: usize = 1001;

/// Seconds before the time limit at which Slurm signals a task to checkpoint and stop.
pub const SIGNAL_BEFORE_END_S: u32 = 300;

/// How to pack and submit.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Longest task, in s of estimated wall time (longer runs are tasks of their own).
    pub max_task_s: f64,
    /// Events per second of one core of the nodes (to turn estimated events into seconds).
    pub rate: f64,
    /// Each array's `--time` is its longest task's estimate times this.
    pub margin: f64,
    /// Shortest `--time`, in s.
    pub min_time_s: f64,
    /// The cluster's `MaxArraySize` (arrays have fewer tasks than this).
    pub max_array_size: usize,
    /// Times a task whose `granseg` was killed outright is requeued by its script.
    pub max_restarts: u32,
    /// Wall-clock seconds between checkpoints (`granseg figures task --checkpoint-every-s`).
    pub checkpoint_every_s: f64,
    /// `--mem` of every task (e.g. `1G`).
    pub mem: String,
    /// Further `#SBATCH` options for every job (e.g. `--partition=short`, `--account=…`).
    pub sbatch_args: Vec<String>,
}

/// One job array: tasks `first .. first + count` of the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct ArraySpec {
    /// Plan task of array index 0.
    pub first: usize,
    /// Number of tasks.
    pub count: usize,
    /// `--time`, in s.
    pub time_s: f64,
}

/// Pack the uncached runs of `plan` into tasks of at most `max_task_s` (estimates in s), ordered
/// by decreasing cost.
pub fn pack(seconds: &[f64], uncached: &[usize], max_task_s: f64) -> Vec<PlanTask> {
    let mut order: Vec<usize> = uncached.to_vec();
    // Decreasing cost, ties by plan index: deterministic.
    order.sort_by(|&a, &b| seconds[b].total_cmp(&seconds[a]).then(a.cmp(&b)));
    let mut tasks: Vec<PlanTask> = Vec::new();
    for i in order {
        let s = seconds[i];
        let fits = tasks.iter_mut().find(|t| s < max_task_s && t.estimated_s + s <= max_task_s);
        match fits {
            Some(t) => {
                t.runs.push(i);
                t.estimated_s += s;
            }
            None => tasks.push(PlanTask { runs: vec![i], estimated_s: s }),
        }
    }
    tasks.sort_by(|a, b| b.estimated_s.total_cmp(&a.estimated_s).then(a.runs[0].cmp(&b.runs[0])));
    tasks
}

/// Cut tasks (ordered by decreasing cost) into arrays of similar cost and at most
/// `max_array_size - 1` tasks each.
pub fn arrays(tasks: &[PlanTask], options: &Options) -> Vec<ArraySpec> {
    let most = options.max_array_size.saturating_sub(1).max(1);
    let mut out: Vec<ArraySpec> = Vec::new();
    for (k, t) in tasks.iter().enumerate() {
        let time = |est: f64| (est * options.margin).max(options.min_time_s);
        match out.last_mut() {
            Some(a) if a.count < most && time(t.estimated_s) * 2.0 >= a.time_s => a.count += 1,
            _ => out.push(ArraySpec { first: k, count: 1, time_s: time(t.estimated_s) }),
        }
    }
    for a in &mut out {
        a.time_s = (a.time_s / 60.0).ceil() * 60.0;
    }
    out
}

/// Slurm's `--time` format, `D-HH:MM:SS`.
pub fn slurm_time(seconds: f64) -> String {
    let s = seconds.ceil().max(60.0) as u64;
    format!("{}-{:02}:{:02}:{:02}", s / 86_400, s % 86_400 / 3600, s % 3600 / 60, s % 60)
}

fn quote(p: &Path) -> String {
    let s = p.display().to_string();
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The job script of one array.
pub fn array_script(
    index: usize,
    a: &ArraySpec,
    granseg: &Path,
    plan_file: &Path,
    logs: &Path,
    options: &Options,
) -> String {
    let mut s = String::from("#!/bin/bash\n");
    let _ = writeln!(
        s,
        "# granseg figure tasks {} … {} of {} (written by `granseg figures submit`)",
        a.first,
        a.first + a.count - 1,
        plan_file.display()
    );
    let _ = writeln!(s, "#SBATCH --job-name=granseg-figures-{index}");
    let _ = writeln!(s, "#SBATCH --array=0-{}", a.count - 1);
    let _ = writeln!(s, "#SBATCH --time={}", slurm_time(a.time_s));
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --cpus-per-task=1");
    let _ = writeln!(s, "#SBATCH --mem={}", options.mem);
    let _ = writeln!(s, "#SBATCH --requeue");
    let _ = writeln!(s, "#SBATCH --open-mode=append");
    let _ = writeln!(s, "#SBATCH --signal=B:USR1@{SIGNAL_BEFORE_END_S}");
    let _ = writeln!(s, "#SBATCH --output={}/array{index}_%A_%a.out", logs.display());
    for arg in &options.sbatch_args {
        let _ = writeln!(s, "#SBATCH {arg}");
    }
    let _ = write!(
        s,
        r#"
task=$(( {first} + SLURM_ARRAY_TASK_ID ))
restarts=${{SLURM_RESTART_COUNT:-0}}
echo "task $task: job $SLURM_JOB_ID, start $restarts, $(hostname), $(date -u +%FT%TZ)"
{granseg} figures task --plan {plan} --task "$task" --checkpoint-every-s {every} &
child=$!
# Slurm signals only this shell (B:USR1) before the time limit: pass it on; granseg writes a
# checkpoint at its next rebuild point and exits with {interrupted}. On a requeue, preemption,
# cancel or the limit itself, Slurm sends TERM to every process of the job, granseg included
# (it checkpoints the same way), and decides itself whether the task runs again.
time_is_up=0
trap 'time_is_up=1; kill -USR1 "$child" 2>/dev/null' USR1
trap 'kill -TERM "$child" 2>/dev/null' TERM
while :; do
  wait "$child"; status=$?
  [ "$status" -le 128 ] && break
  kill -0 "$child" 2>/dev/null && continue   # a trapped signal ended the wait, not the child
  wait "$child" 2>/dev/null; again=$?        # the child ended meanwhile: its own status
  [ "$again" -ne 127 ] && status=$again
  break
done
echo "task $task: granseg exited with $status, $(date -u +%FT%TZ)"
if {{ [ "$status" -eq {interrupted} ] && [ "$time_is_up" -eq 1 ]; }} || {{ [ "$status" -eq 137 ] && [ "$restarts" -lt {max_restarts} ]; }}; then
  # Stopped after a checkpoint before the time limit, or killed outright (out of memory,
  # kill -9): run this task again; it continues from its checkpoint. Name the task as
  # ARRAY_TASK: for one task of each array $SLURM_JOB_ID is the array's own id, and requeueing
  # that would requeue every task of the array.
  scontrol requeue "${{SLURM_ARRAY_JOB_ID}}_${{SLURM_ARRAY_TASK_ID}}" || true
fi
exit "$status"
"#,
        first = a.first,
        granseg = quote(granseg),
        plan = quote(plan_file),
        every = options.checkpoint_every_s,
        interrupted = EXIT_INTERRUPTED,
        max_restarts = options.max_restarts,
    );
    s
}

/// The job script of the assembly.
pub fn assemble_script(granseg: &Path, plan_file: &Path, out: &Path, logs: &Path, options: &Options) -> String {
    let mut s = String::from("#!/bin/bash\n# granseg figure assembly (written by `granseg figures submit`)\n");
    let _ = writeln!(s, "#SBATCH --job-name=granseg-assemble");
    let _ = writeln!(s, "#SBATCH --time={}", slurm_time(options.min_time_s.max(1800.0)));
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --cpus-per-task=1");
    let _ = writeln!(s, "#SBATCH --mem={}", options.mem);
    let _ = writeln!(s, "#SBATCH --output={}/assemble_%j.out", logs.display());
    for arg in &options.sbatch_args {
        let _ = writeln!(s, "#SBATCH {arg}");
    }
    let _ = writeln!(s, "exec {} figures assemble --plan {} --out {}", quote(granseg), quote(plan_file), quote(out));
    s
}

/// `MaxArraySize` of the cluster, from `scontrol show config` (None if it cannot be read).
pub fn cluster_max_array_size() -> Option<usize> {
    let out = Command::new("scontrol").args(["show", "config"]).output().ok()?;
    if !out.status.success() {
        return None;
    }
    String::from_utf8_lossy(&out.stdout).lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        if k.trim() == "MaxArraySize" { v.trim().parse().ok() } else { None }
    })
}

/// What a submission wrote and submitted.
#[derive(Debug, Clone, PartialEq)]
pub struct Submission {
    /// The plan file (with its tasks).
    pub plan_file: PathBuf,
    /// The arrays, with their job ids (`None` in a dry run).
    pub arrays: Vec<(ArraySpec, Option<String>)>,
    /// The assembly's job id (`None` in a dry run).
    pub assemble: Option<String>,
    /// The job scripts, in submission order (arrays, then the assembly).
    pub scripts: Vec<PathBuf>,
    /// Runs already cached (in no task).
    pub cached: usize,
}

fn sbatch(args: &[String], script: &Path) -> Result<String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .context("running sbatch (is Slurm's client installed and SLURM_CONF set?)")?;
    if !out.status.success() {
        bail!("sbatch {} refused: {}", script.display(), String::from_utf8_lossy(&out.stderr).trim());
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_owned();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch {}: unexpected answer {:?}", script.display(), text.trim());
    }
    Ok(id)
}

impl Options {
    /// Checks every option against its range; the error names the flag and its value.
    pub fn check(&self) -> Result<()> {
        crate::estimate::check_rate(self.rate)?;
        if self.max_task_s.is_nan() || self.max_task_s <= 0.0 || self.margin.is_nan() || self.margin < 1.0 {
            return Err(input_error(format!(
                "--max-task-minutes = {} and --margin = {}: need a positive task length and a margin of at least 1",
                self.max_task_s / 60.0,
                self.margin
            )));
        }
        // a time limit is a Slurm time of at most a year (longer ones are a typing error, and the
        // largest overflow Slurm's days field)
        const YEAR_S: f64 = 365.0 * 86400.0;
        let minutes = "a number of minutes ≥ 0 and at most a year (525 600)";
        for (flag, value, ok, allowed) in [
            ("--max-task-minutes", self.max_task_s / 60.0, self.max_task_s <= YEAR_S, minutes),
            ("--min-time-minutes", self.min_time_s / 60.0, (0.0..=YEAR_S).contains(&self.min_time_s), minutes),
            ("--margin", self.margin, self.margin <= 100.0, "at most 100"),
        ] {
            if !ok {
                return Err(input_error(format!("{flag} = {value}: must be {allowed}")));
            }
        }
        if self.max_array_size < 2 {
            return Err(input_error(format!(
                "--max-array-size = {}: must be at least 2 (an array holds up to MaxArraySize − 1 tasks)",
                self.max_array_size
            )));
        }
        check_checkpoint_every_s(self.checkpoint_every_s)
    }
}

/// `--checkpoint-every-s` (of `figures task`, and of the tasks `figures submit` writes): a finite
/// number of seconds ≥ 0.
pub fn check_checkpoint_every_s(seconds: f64) -> Result<()> {
    if !(seconds >= 0.0 && seconds.is_finite()) {
        return Err(input_error(format!("--checkpoint-every-s = {seconds}: must be a number of seconds ≥ 0")));
    }
    Ok(())
}

/// Pack `plan` (priced by `pricing`), write the plan with its tasks and the job scripts into
/// `out` (`plan.toml`, `slurm/`, `logs/`), and unless `dry_run`, submit them.
pub fn submit(
    mut plan: Plan,
    pricing: &Pricing,
    out: &Path,
    granseg: &Path,
    options: &Options,
    dry_run: bool,
) -> Result<Submission> {
    options.check()?;
    let out = std::path::absolute(out).with_context(|| format!("resolving {}", out.display()))?;
    let layout = crate::Layout::in_dir(&out);
    layout.prepare()?;
    let (slurm_dir, logs) = (out.join("slurm"), out.join("logs"));
    for d in [&slurm_dir, &logs] {
        std::fs::create_dir_all(d).map_err(|e| input_error(format!("cannot create {}: {e}", d.display())))?;
    }
    let seconds: Vec<f64> = pricing.runs.iter().map(|r| r.events / options.rate).collect();
    let uncached: Vec<usize> =
        (0..plan.runs.len()).filter(|&i| cache::check(&layout.cache, &plan.runs[i]) != Cached::Done).collect();
    plan.tasks = pack(&seconds, &uncached, options.max_task_s);
    let plan_file = out.join("plan.toml");
    crate::write_plan(&plan_file, &plan)?;
    let specs = arrays(&plan.tasks, options);
    let mut scripts = Vec::new();
    let mut submitted = Vec::new();
    for (k, a) in specs.iter().enumerate() {
        let path = slurm_dir.join(format!("array{k}.sbatch"));
        std::fs::write(&path, array_script(k, a, granseg, &plan_file, &logs, options))
            .with_context(|| format!("writing {}", path.display()))?;
        let id = if dry_run { None } else { Some(sbatch(&[], &path)?) };
        scripts.push(path);
        submitted.push((a.clone(), id));
    }
    let path = slurm_dir.join("assemble.sbatch");
    std::fs::write(&path, assemble_script(granseg, &plan_file, &out, &logs, options))
        .with_context(|| format!("writing {}", path.display()))?;
    let assemble = if dry_run {
        None
    } else {
        let ids: Vec<&str> = submitted.iter().filter_map(|(_, id)| id.as_deref()).collect();
        let mut args = Vec::new();
        if !ids.is_empty() {
            args.push(format!("--dependency=afterok:{}", ids.join(":")));
            args.push("--kill-on-invalid-dep=yes".to_owned());
        }
        Some(sbatch(&args, &path)?)
    };
    scripts.push(path);
    Ok(Submission { plan_file, arrays: submitted, assemble, scripts, cached: plan.runs.len() - uncached.len() })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> Options {
        Options {
            max_task_s: 100.0,
            rate: 1.0,
            margin: 1.5,
            min_time_s: 600.0,
            max_array_size: 1001,
            max_restarts: 3,
            checkpoint_every_s: 300.0,
            mem: "1G".into(),
            sbatch_args: vec![],
        }
    }

    #[test]
    fn options_out_of_range_name_their_flag() {
        assert!(options().check().is_ok());
        type Spoil = fn(&mut Options);
        let cases: [(&str, Spoil); 9] = [
            ("--rate = NaN", |o| o.rate = f64::NAN),
            ("--max-task-minutes = 0", |o| o.max_task_s = 0.0),
            ("--margin = 0.5", |o| o.margin = 0.5),
            ("--margin = 1000", |o| o.margin = 1000.0),
            ("--max-task-minutes = 1000000", |o| o.max_task_s = 6e7),
            ("--min-time-minutes = NaN", |o| o.min_time_s = f64::NAN),
            ("--min-time-minutes = -1", |o| o.min_time_s = -60.0),
            ("--max-array-size = 1", |o| o.max_array_size = 1),
            ("--checkpoint-every-s = inf", |o| o.checkpoint_every_s = f64::INFINITY),
        ];
        for (needle, spoil) in cases {
            let mut o = options();
            spoil(&mut o);
            let err = o.check().unwrap_err().to_string();
            assert!(err.contains(needle), "{err} should name {needle}");
        }
    }

    #[test]
    fn cheap_runs_share_tasks_and_long_runs_are_alone() {
        // Runs of 250, 120, 60, 50, 30, 30, 10 s; run 7 is cached (not in the list).
        let seconds = [250.0, 120.0, 60.0, 50.0, 30.0, 30.0, 10.0, 5.0];
        let tasks = pack(&seconds, &[0, 1, 2, 3, 4, 5, 6], 100.0);
        let runs: Vec<Vec<usize>> = tasks.iter().map(|t| t.runs.clone()).collect();
        // First fit by decreasing cost: 250 | 120 | 60+30+10 | 50+30.
        assert_eq!(runs, vec![vec![0], vec![1], vec![2, 4, 6], vec![3, 5]]);
        assert_eq!(tasks.iter().map(|t| t.estimated_s).collect::<Vec<_>>(), [250.0, 120.0, 100.0, 80.0]);
        let all: usize = tasks.iter().map(|t| t.runs.len()).sum();
        assert_eq!(all, 7);
    }

    #[test]
    fn arrays_group_similar_costs_and_respect_max_array_size() {
        let t = |s: f64| PlanTask { runs: vec![0], estimated_s: s };
        // 10 h, 6 h, 4 h, 1 h, 0.9 h, then tiny ones at the 10-minute floor.
        let tasks = [t(36_000.0), t(21_600.0), t(14_400.0), t(3600.0), t(3240.0), t(60.0), t(50.0), t(40.0)];
        let a = arrays(&tasks, &options());
        let shape: Vec<(usize, usize)> = a.iter().map(|a| (a.first, a.count)).collect();
        assert_eq!(shape, vec![(0, 2), (2, 1), (3, 2), (5, 3)]);
        assert_eq!(a[0].time_s, 54_000.0); // 10 h × 1.5
        assert_eq!(a[3].time_s, 600.0); // the floor
        let small = arrays(&tasks[5..], &Options { max_array_size: 3, ..options() });
        assert_eq!(small.iter().map(|a| a.count).collect::<Vec<_>>(), [2, 1]);
    }

    #[test]
    fn slurm_times() {
        assert_eq!(slurm_time(54_000.0), "0-15:00:00");
        assert_eq!(slurm_time(90_061.0), "1-01:01:01");
        assert_eq!(slurm_time(5.0), "0-00:01:00");
    }

    #[test]
    fn array_script_passes_signals_and_requeues() {
        let a = ArraySpec { first: 7, count: 3, time_s: 3600.0 };
        let s = array_script(
            1,
            &a,
            Path::new("/opt/granseg"),
            Path::new("/scratch/it's/plan.toml"),
            Path::new("/l"),
            &options(),
        );
        for line in [
            "#SBATCH --array=0-2",
            "#SBATCH --time=0-01:00:00",
            "#SBATCH --requeue",
            "#SBATCH --open-mode=append",
            "#SBATCH --signal=B:USR1@300",
            "task=$(( 7 + SLURM_ARRAY_TASK_ID ))",
            "'/opt/granseg' figures task --plan '/scratch/it'\\''s/plan.toml' --task \"$task\" --checkpoint-every-s 300 &",
            "trap 'time_is_up=1; kill -USR1 \"$child\" 2>/dev/null' USR1",
            "scontrol requeue \"${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\" || true",
        ] {
            assert!(s.lines().any(|l| l.trim() == line), "missing {line:?} in\n{s}");
        }
        assert!(s.contains(&format!("[ \"$status\" -eq {EXIT_INTERRUPTED} ] && [ \"$time_is_up\" -eq 1 ]")));
    }
}
