//! The paper's results: Table II (T_L/T_S of 1 layer each at 15 Hz, A = 3.25 d_L, periodic, from
//! horizontal temperatures by Eq. 6) and the qualitative segregation results of §V (BNE at 80 Hz;
//! p falling with A at 15 Hz; periodic boundaries lowering p at 15 Hz).

use granseg_observables::theory::{BinaryMixture, barrat_trizac_temperature_ratio};
use granseg_observables::{Component, HeightRule, OwnedState, PhaseProfiles, PhaseRatio, segregation_state};
use granseg_physics::{Observer, RunConfig, Sampling, StateView};
use rayon::prelude::*;

use super::stats::{Estimate, mean_and_error};
use super::{Check, Criterion, Error, Quality};

/// An observer that samples only during one stage.
struct StageOnly {
    stage: String,
    inner: PhaseProfiles,
}

impl Observer for StageOnly {
    fn sampling(&self) -> Sampling {
        self.inner.sampling()
    }
    fn observe(&mut self, view: &StateView<'_>) {
        self.inner.observe(view);
    }
    fn observes_stage(&self, stage: &str) -> bool {
        stage == self.stage
    }
}

fn sample_config(ratio: f64, lateral: &str, seed: u64, tc_s: f64) -> String {
    format!(
        r#"seed = {seed}
[sample]
d_small_mm = {}
layers_large = 1.0
layers_small = 1.0
[container]
lateral = "{lateral}"
[collisions]
tc_s = {tc_s}
"#,
        2.38 / ratio
    )
}

fn shake(name: &str, f: f64, amplitude_dl: f64, cycles: f64) -> String {
    format!("[[stage]]\nname = \"{name}\"\nfrequency_hz = {f}\namplitude_dl = {amplitude_dl}\ncycles = {cycles}\n")
}

fn parse(check: &str, text: &str) -> Result<granseg_physics::Validated, Error> {
    RunConfig::parse(text).map(|(_, v)| v).map_err(|source| Error::Config { check: check.into(), source })
}

/// Table II: the weighted horizontal T_L/T_S against the paper's simulation values.
pub fn table_ii(quality: Quality, events: &mut u64) -> Result<Vec<Check>, Error> {
    // (d_L/d_S, the paper's MD value and its ±, TC duration used here).
    let cases: &[(f64, f64, f64, f64)] = &[(1.5, 1.3, 0.1, 0.0), (2.0, 2.9, 0.6, 0.0), (3.0, 8.9, 3.8, 1e-5)];
    let (warm, blocks, per_block) = match quality {
        Quality::Quick => (30.0, 5, 8.0),
        Quality::Full => (30.0, 10, 20.0),
    };
    let (f, a_dl) = (15.0, 3.25);
    let mut checks = Vec::new();
    for &(ratio, paper, spread, tc) in cases {
        let check = format!("table_ii d_L/d_S={ratio}");
        let mut text = sample_config(ratio, "periodic", 1, tc);
        text += &shake("warm", f, a_dl, warm);
        for b in 0..blocks {
            text += &shake(&format!("block{b}"), f, a_dl, per_block);
        }
        let validated = parse(&check, &text)?;
        // "Averaged over the whole cycle" (§V D): Eq. 6 in each of 20 phase bins, averaged over
        // the bins (PhaseProfiles); height bins of d_L (the paper's interval for "at least one
        // particle"); one value per block of cycles.
        let observable = |source| Error::Observable { check: check.clone(), source };
        let mut observers = Vec::with_capacity(blocks);
        for b in 0..blocks {
            let inner = PhaseProfiles::new(20, f, validated.sample.d_large_m, 0.36).map_err(observable)?;
            observers.push(StageOnly { stage: format!("block{b}"), inner });
        }
        let mut refs: Vec<&mut dyn Observer> = observers.iter_mut().map(|o| o as &mut dyn Observer).collect();
        let out = granseg_physics::run(&validated, &mut refs, &mut |_| {})
            .map_err(|source| Error::Run { check: check.clone(), source })?;
        *events += out.counts.total();
        let ratios: Vec<PhaseRatio> = observers.iter().map(|o| o.inner.ratio(Component::Horizontal)).collect();
        let measured = mean_and_error(&ratios.iter().map(|r| r.mean).collect::<Vec<_>>());
        let phase_spread = ratios.iter().map(|r| r.spread).sum::<f64>() / blocks as f64;
        let pooled = mean_and_error(&ratios.iter().map(|r| r.pooled).collect::<Vec<_>>());
        let s = &validated.sample;
        let bt = barrat_trizac_temperature_ratio(&BinaryMixture::same_material(
            ratio,
            0.78,
            s.n_large as f64,
            s.n_small as f64,
        ))
        .map_err(observable)?;
        checks.push(Check {
            group: "table_ii",
            quantity: format!("weighted horizontal T_L/T_S (Eq. 6), d_L/d_S = {ratio}"),
            expected: paper,
            source: format!("Schröter et al. Table II, MD {paper} ± {spread}; Barrat–Trizac {bt:.2}"),
            measured,
            error_from: format!("{blocks} blocks of {per_block} cycles after {warm}"),
            criterion: Criterion::Agrees { sigmas: 2.0, other: spread },
            note: format!(
                "{} L + {} S, periodic, 15 Hz, A = 3.25 d_L{}; mean over 20 phase bins of Eq. 6 (spread over the cycle ± {phase_spread:.2}, the paper's ± {spread}); Eq. 6 of the cycle-pooled profiles gives {:.2} ± {:.2}",
                s.n_large,
                s.n_small,
                if tc > 0.0 { format!(", TC {tc} s") } else { String::new() },
                pooled.mean,
                pooled.sigma
            ),
        });
    }
    Ok(checks)
}

/// p = n_t/(n_t + n_b) after `cycles` at (f, A) and a stop, for each seed (NaN runs dropped).
fn segregation_runs(
    check: &str,
    lateral: &str,
    f: f64,
    a_dl: f64,
    cycles: f64,
    seeds: u64,
    events: &mut u64,
) -> Result<Vec<f64>, Error> {
    // Independent runs, in parallel; collected in seed order (the result does not depend on
    // the thread count).
    let runs: Vec<Result<(f64, u64), Error>> = (1..=seeds)
        .into_par_iter()
        .map(|seed| {
            let text = sample_config(2.0, lateral, seed, 0.0)
                + &shake("shake", f, a_dl, cycles)
                + "[[stage]]\nname = \"stop\"\nkind = \"stop\"\n";
            let validated = parse(check, &text)?;
            let out = granseg_physics::run(&validated, &mut [], &mut |_| {})
                .map_err(|source| Error::Run { check: check.into(), source })?;
            let state = OwnedState::from_snapshot(&out.final_state, &validated);
            Ok((segregation_state(&state.view(), &HeightRule::default()).p, out.counts.total()))
        })
        .collect();
    let mut ps = Vec::new();
    for run in runs {
        let (p, n) = run?;
        *events += n;
        if p.is_finite() {
            ps.push(p);
        }
    }
    Ok(ps)
}

fn difference(a: &Estimate, b: &Estimate) -> Estimate {
    Estimate { mean: a.mean - b.mean, sigma: a.sigma.hypot(b.sigma) }
}

/// The qualitative results of §V (full quality only: each point needs many long runs).
pub fn segregation(quality: Quality, events: &mut u64) -> Result<Vec<Check>, Error> {
    if quality == Quality::Quick {
        return Ok(Vec::new());
    }
    let (seeds, cycles_15, cycles_80) = (6, 1000.0, 1200.0);
    let bne = mean_and_error(&segregation_runs("segregation 80 Hz", "walls", 80.0, 0.33, cycles_80, seeds, events)?);
    let small_a =
        mean_and_error(&segregation_runs("segregation 15 Hz small A", "walls", 15.0, 1.16, cycles_15, seeds, events)?);
    let large_a =
        mean_and_error(&segregation_runs("segregation 15 Hz large A", "walls", 15.0, 3.25, cycles_15, seeds, events)?);
    let periodic = mean_and_error(&segregation_runs(
        "segregation 15 Hz periodic",
        "periodic",
        15.0,
        1.16,
        cycles_15,
        seeds,
        events,
    )?);
    let from = |c: f64| format!("{seeds} seeds, {c} cycles then a stop");
    Ok(vec![
        Check {
            group: "segregation",
            quantity: "p at 80 Hz, A = 0.33 d_L, walls".into(),
            expected: 0.5,
            source: "§V: BNE at 80 Hz for all A (Fig. 5, 6)".into(),
            measured: bne,
            error_from: from(cycles_80),
            criterion: Criterion::Above { sigmas: 2.0 },
            note: "typical sample, 1 layer each, d_L/d_S = 2".into(),
        },
        Check {
            group: "segregation",
            quantity: "p(A = 1.16 d_L) − p(A = 3.25 d_L) at 15 Hz, walls".into(),
            expected: 0.0,
            source: "§V: at 15 Hz BNE at small A, weak RBNE at large A (Fig. 6)".into(),
            measured: difference(&small_a, &large_a),
            error_from: from(cycles_15),
            criterion: Criterion::Above { sigmas: 2.0 },
            note: format!(
                "p = {:.2} ± {:.2} and {:.2} ± {:.2}",
                small_a.mean, small_a.sigma, large_a.mean, large_a.sigma
            ),
        },
        Check {
            group: "segregation",
            quantity: "p(walls) − p(periodic) at 15 Hz, A = 1.16 d_L".into(),
            expected: 0.0,
            source: "§V C: periodic boundaries remove the 15 Hz BNE (Fig. 7)".into(),
            measured: difference(&small_a, &periodic),
            error_from: from(cycles_15),
            criterion: Criterion::Above { sigmas: 2.0 },
            note: format!("p(periodic) = {:.2} ± {:.2}", periodic.mean, periodic.sigma),
        },
    ])
}
