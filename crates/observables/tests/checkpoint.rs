//! Observers continue exactly from a checkpoint: a run resumed from any of its checkpoints, with
//! every observer kind restored from its saved bytes, reports bitwise the datasets of the run
//! that never stopped.

use granseg_observables::dataset::{Dataset, Datasets};
use granseg_observables::expansion::MostExpanded;
use granseg_observables::spec::{BuiltObserver, build_all};
use granseg_physics::run::{NoCheckpoints, RunCheckpoint, build_engine, restore_engine, run_engine};
use granseg_physics::{Observer, Progress, RunConfig, RunError, Validated};

const CONFIG: &str = r#"
seed = 9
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
name = "measure"
frequency_hz = 80.0
gamma = 20.0
cycles = 8
[[stage]]
name = "stop"
kind = "stop"
tc_s = 1e-3
rest_energy = 0.1

[[observer]]
kind = "segregation"
phase_deg = 0.0
[[observer]]
kind = "segregation"
name = "at_rest"
at_stop_ends = true
[[observer]]
kind = "profiles"
samples_per_cycle = 7
[[observer]]
kind = "phase_profiles"
phases = 5
stages = ["measure"]
[[observer]]
kind = "sidewall_convection"
samples_per_cycle = 9
[[observer]]
kind = "msd"
samples_per_cycle = 4
"#;

struct Observers {
    built: Vec<BuiltObserver>,
    expansion: MostExpanded,
}

impl Observers {
    fn new(config: &RunConfig, v: &Validated) -> Observers {
        Observers {
            built: build_all(&config.observers, v).unwrap(),
            expansion: MostExpanded::new("measure", 1.0 / 640.0),
        }
    }

    fn attached(&mut self) -> Vec<&mut dyn Observer> {
        let mut list: Vec<&mut dyn Observer> = self.built.iter_mut().map(|o| o as &mut dyn Observer).collect();
        list.push(&mut self.expansion);
        list
    }

    fn datasets(&self) -> Vec<Dataset> {
        let mut all: Vec<Dataset> = self.built.iter().flat_map(|o| o.results()).collect();
        all.extend(self.expansion.datasets("expansion"));
        all
    }
}

fn bits(d: &[Dataset]) -> Vec<(String, Vec<usize>, Vec<u64>)> {
    d.iter()
        .map(|d| (d.name.clone(), d.shape().to_vec(), d.f64s().unwrap().iter().map(|x| x.to_bits()).collect()))
        .collect()
}

#[test]
fn every_observer_kind_resumes_bit_for_bit() {
    let (config, v) = RunConfig::parse(CONFIG).unwrap();
    let mut full = Observers::new(&config, &v);
    let mut checkpoints: Vec<RunCheckpoint> = Vec::new();
    let mut engine = build_engine(&v).unwrap();
    let output = run_engine(
        &mut engine,
        &v,
        &mut full.attached(),
        &mut |_: &Progress<'_>| {},
        None,
        &mut |cp: &RunCheckpoint| checkpoints.push(cp.clone()),
    )
    .unwrap();
    let expected = bits(&full.datasets());
    assert!(expected.len() > 40, "{} datasets", expected.len());
    assert!(checkpoints.len() >= 6, "{} checkpoints", checkpoints.len());
    assert!(checkpoints.iter().all(|c| c.observers.len() == 7 && c.observers.iter().all(|o| o.state.is_some())));
    for cp in [&checkpoints[1], &checkpoints[checkpoints.len() / 2], checkpoints.last().unwrap()] {
        let mut resumed = Observers::new(&config, &v);
        let mut e = restore_engine(&v, cp).unwrap();
        let out =
            run_engine(&mut e, &v, &mut resumed.attached(), &mut |_: &Progress<'_>| {}, Some(cp), &mut NoCheckpoints)
                .unwrap();
        assert_eq!(out, output, "run output resumed at t = {}", cp.engine.time_s);
        assert_eq!(bits(&resumed.datasets()), expected, "datasets resumed at t = {}", cp.engine.time_s);
    }
}

#[test]
fn a_state_of_another_observer_is_refused() {
    let (config, v) = RunConfig::parse(CONFIG).unwrap();
    let mut observers = Observers::new(&config, &v);
    let mut checkpoints: Vec<RunCheckpoint> = Vec::new();
    let mut engine = build_engine(&v).unwrap();
    run_engine(
        &mut engine,
        &v,
        &mut observers.attached(),
        &mut |_: &Progress<'_>| {},
        None,
        &mut |cp: &RunCheckpoint| checkpoints.push(cp.clone()),
    )
    .unwrap();
    let mut cp = checkpoints[2].clone();
    // The profiles observer (index 2) gets the segregation series' state, then garbage.
    for state in [cp.observers[0].state.clone(), Some(vec![0xff; 3])] {
        cp.observers[2].state = state;
        let mut fresh = Observers::new(&config, &v);
        let mut e = restore_engine(&v, &cp).unwrap();
        let r =
            run_engine(&mut e, &v, &mut fresh.attached(), &mut |_: &Progress<'_>| {}, Some(&cp), &mut NoCheckpoints);
        assert!(matches!(&r, Err(RunError::Resume(why)) if why.starts_with("observer 2")), "{r:?}");
    }
}
