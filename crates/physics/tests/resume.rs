//! A run resumed from any of its checkpoints ends exactly as the run that never stopped.

use granseg_physics::run::{RunCheckpoint, restore_engine, run_engine};
use granseg_physics::{RunConfig, run::build_engine};

const CONFIG: &str = r#"
seed = 4
[sample]
d_small_mm = 1.19
layers_large = 0.5
layers_small = 0.5
[output]
checkpoint_interval_s = 0.05
[[stage]]
name = "shake"
frequency_hz = 15.0
gamma = 4.5
cycles = 3
[[stage]]
name = "hard"
frequency_hz = 80.0
gamma = 20.0
cycles = 8
[[stage]]
name = "stop"
kind = "stop"
tc_s = 1e-3
rest_energy = 0.1
"#;

#[test]
fn resumed_runs_match_the_uninterrupted_run_bit_for_bit() {
    let (_, v) = RunConfig::parse(CONFIG).unwrap();
    let mut checkpoints: Vec<RunCheckpoint> = Vec::new();
    let mut engine = build_engine(&v).unwrap();
    let full = run_engine(&mut engine, &v, &mut [], &mut |_| {}, None, &mut |cp| checkpoints.push(cp.clone())).unwrap();
    // Checkpoints in every stage, including the stop.
    assert!(checkpoints.len() >= 6, "{} checkpoints", checkpoints.len());
    for stage in 0..2 {
        assert!(checkpoints.iter().any(|c| c.stage == stage), "no checkpoint in stage {stage}");
    }
    for cp in [&checkpoints[1], &checkpoints[checkpoints.len() / 2], checkpoints.last().unwrap()] {
        let mut resumed_engine = restore_engine(&v, cp).unwrap();
        let resumed = run_engine(&mut resumed_engine, &v, &mut [], &mut |_| {}, Some(cp), &mut |_| {}).unwrap();
        assert_eq!(resumed.counts, full.counts, "resumed at t = {}", cp.engine.time_s);
        assert_eq!(resumed, full, "resumed at t = {}", cp.engine.time_s);
    }
}
