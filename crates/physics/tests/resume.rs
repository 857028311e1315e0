//! A run resumed from any of its checkpoints ends exactly as the run that never stopped.

use granseg_physics::run::{NoCheckpoints, RunCheckpoint, restore_engine, run_engine};
use granseg_physics::{Progress, RunError};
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
    let full = run_engine(&mut engine, &v, &mut [], &mut |_: &Progress<'_>| {}, None, &mut |cp: &RunCheckpoint| {
        checkpoints.push(cp.clone())
    })
    .unwrap();
    // Checkpoints in every stage, including the stop.
    assert!(checkpoints.len() >= 6, "{} checkpoints", checkpoints.len());
    for stage in 0..2 {
        assert!(checkpoints.iter().any(|c| c.stage == stage), "no checkpoint in stage {stage}");
    }
    for cp in [&checkpoints[1], &checkpoints[checkpoints.len() / 2], checkpoints.last().unwrap()] {
        let mut resumed_engine = restore_engine(&v, cp).unwrap();
        let resumed =
            run_engine(&mut resumed_engine, &v, &mut [], &mut |_: &Progress<'_>| {}, Some(cp), &mut NoCheckpoints)
                .unwrap();
        assert_eq!(resumed.counts, full.counts, "resumed at t = {}", cp.engine.time_s);
        assert_eq!(resumed, full, "resumed at t = {}", cp.engine.time_s);
    }
}

/// Every checkpoint an uninterrupted run of `v` offers, in order.
fn every_checkpoint(v: &granseg_physics::Validated) -> Vec<RunCheckpoint> {
    let mut checkpoints: Vec<RunCheckpoint> = Vec::new();
    let mut engine = build_engine(v).unwrap();
    run_engine(&mut engine, v, &mut [], &mut |_: &Progress<'_>| {}, None, &mut |cp: &RunCheckpoint| {
        checkpoints.push(cp.clone())
    })
    .unwrap();
    checkpoints
}

/// A checkpoint that does not fit its run (a stage index out of range, records missing, an
/// observer count that differs) is refused before anything runs, never continued.
#[test]
fn checkpoints_that_do_not_fit_are_refused() {
    let (_, v) = RunConfig::parse(CONFIG).unwrap();
    let checkpoints = every_checkpoint(&v);
    let good = checkpoints.last().unwrap().clone();
    let bad_stage = RunCheckpoint { stage: 7, ..good.clone() };
    let mut records = good.clone();
    records.records.clear();
    let mut observers = good.clone();
    observers.observers.push(granseg_physics::run::ObserverCheckpoint {
        state: None,
        last_sample_s: f64::NEG_INFINITY,
        next_sample_s: f64::INFINITY,
    });
    for (cp, expected) in [(bad_stage, "stage index 7"), (records, "stage records"), (observers, "observer states")] {
        let mut e = restore_engine(&v, &cp).unwrap();
        let r = run_engine(&mut e, &v, &mut [], &mut |_: &Progress<'_>| {}, Some(&cp), &mut NoCheckpoints);
        match r {
            Err(RunError::Resume(why)) => assert!(why.contains(expected), "{why}"),
            other => panic!("expected a refusal naming {expected:?}, got {other:?}"),
        }
    }
}

/// A checkpoint of another particle count, or whose particles overlap, is refused before any
/// event, and the overlap is reported at the checkpoint's time.
#[test]
fn checkpoints_of_another_sample_or_an_invalid_state_are_refused() {
    let (_, v) = RunConfig::parse(CONFIG).unwrap();
    let checkpoints = every_checkpoint(&v);
    let good = checkpoints[1].clone();
    assert!(good.engine.time_s > 0.0);
    let mut fewer = good.clone();
    fewer.engine.positions_m.pop();
    match restore_engine(&v, &fewer) {
        Err(RunError::Resume(why)) => assert!(why.contains("particles"), "{why}"),
        other => panic!("expected a refusal, got {other:?}"),
    }
    let mut overlapping = good.clone();
    overlapping.engine.positions_m[1] = overlapping.engine.positions_m[0];
    match restore_engine(&v, &overlapping) {
        Err(RunError::Resume(why)) => {
            let at = format!("t = {} s", good.engine.time_s);
            assert!(why.contains(&at) && why.contains("overlap") && !why.contains("t = 0 s"), "{why}");
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
}

/// A sink that stops the run makes it end with `Interrupted` right after the checkpoint it
/// stored, and the run resumed from that checkpoint is the uninterrupted one.
#[test]
fn a_sink_can_stop_the_run_after_a_checkpoint() {
    struct StopAtThird(Vec<RunCheckpoint>);
    impl granseg_physics::CheckpointSink for StopAtThird {
        fn due(&mut self, _t: f64) -> bool {
            true
        }
        fn store(&mut self, cp: &RunCheckpoint) -> std::ops::ControlFlow<()> {
            self.0.push(cp.clone());
            if self.0.len() == 3 { std::ops::ControlFlow::Break(()) } else { std::ops::ControlFlow::Continue(()) }
        }
    }
    let (_, v) = RunConfig::parse(CONFIG).unwrap();
    let full = granseg_physics::run(&v, &mut [], &mut |_| {}).unwrap();
    let mut sink = StopAtThird(Vec::new());
    let mut engine = build_engine(&v).unwrap();
    let r = run_engine(&mut engine, &v, &mut [], &mut |_: &Progress<'_>| {}, None, &mut sink);
    let cp = sink.0.last().unwrap();
    assert_eq!(r, Err(RunError::Interrupted { time_s: cp.engine.time_s }));
    let mut resumed_engine = restore_engine(&v, cp).unwrap();
    let resumed =
        run_engine(&mut resumed_engine, &v, &mut [], &mut |_: &Progress<'_>| {}, Some(cp), &mut NoCheckpoints).unwrap();
    assert_eq!(resumed, full);
}
