//! The figure definitions, grouped by what they measure, and the helpers they share (drive
//! grids per preset, replicates, segregation statistics over runs).

mod dynamics;
mod images;
mod segregation;
mod tables;

use granseg_physics::config::Lateral;

use crate::error::Result;
use crate::figure::{Context, Figure};
use crate::quality::Quality;
use crate::result::RunResult;
use crate::samples::SampleId;
use crate::spec::{Amplitude, RunSpec};
use crate::stats::{mean, p_of, std};
use granseg_observables::Dataset;

/// Every figure and table of the paper, in its order.
pub(crate) static FIGURES: &[Figure] = &[
    images::FIG01,
    images::FIG02,
    segregation::FIG03,
    segregation::FIG04,
    segregation::FIG05,
    segregation::FIG06,
    segregation::FIG07,
    dynamics::FIG08,
    dynamics::FIG09,
    segregation::FIG10,
    segregation::FIG11,
    dynamics::TAB2,
    dynamics::FIG12,
    segregation::FIG13,
    dynamics::FIG14,
    segregation::FIG15,
    tables::TAB1,
];

/// The frequencies of Figs. 5–6 at a preset.
pub(crate) fn frequencies(q: Quality) -> &'static [f64] {
    match q {
        Quality::Smoke => &[15.0, 80.0],
        Quality::Quick => &[15.0, 30.0, 80.0],
        Quality::Paper => &[15.0, 30.0, 50.0, 80.0],
    }
}

/// The Γ grid at `frequency_hz` and a preset (Γ 2.5 and 7 at 15 Hz are the paper's A = 1.16 and
/// 3.25 d_L; Γ 20 at 80 Hz its 0.33 d_L).
pub(crate) fn gammas(q: Quality, frequency_hz: f64) -> &'static [f64] {
    match (q, frequency_hz as u32) {
        (Quality::Smoke, 15) => &[2.5, 7.0],
        (Quality::Smoke, _) => &[20.0],
        (Quality::Quick, 15) => &[2.5, 4.5, 7.0],
        (Quality::Quick, 30) => &[4.5],
        (Quality::Quick, _) => &[8.0, 20.0],
        (Quality::Paper, 15) => &[1.7, 2.0, 2.5, 3.0, 3.5, 4.5, 5.5, 7.0, 8.0],
        (Quality::Paper, 30) => &[3.0, 4.5, 6.0, 8.0, 10.0],
        (Quality::Paper, 50) => &[4.0, 8.0, 12.0, 16.0],
        (Quality::Paper, _) => &[8.0, 12.0, 16.0, 20.0],
    }
}

/// The drives of the diameter- and volume-ratio figures: (f, Γ).
pub(crate) fn ratio_drives(q: Quality) -> &'static [(f64, f64)] {
    match q {
        Quality::Smoke => &[(15.0, 7.0)],
        Quality::Quick => &[(15.0, 2.5), (15.0, 7.0), (80.0, 20.0)],
        Quality::Paper => &[(15.0, 2.5), (15.0, 4.5), (15.0, 7.0), (80.0, 20.0)],
    }
}

/// The costliest samples (3500 or 7000 small spheres with the TC model): one run per point
/// below the paper preset.
pub(crate) fn costly(sample: SampleId) -> bool {
    matches!(sample, SampleId::TypicalRatio3 | SampleId::IntruderRatio3 | SampleId::Layers4Ratio3)
}

/// The runs of one point: every replicate of a drive.
pub(crate) fn point(q: Quality, sample: SampleId, lateral: Lateral, f: f64, amplitude: Amplitude) -> Vec<RunSpec> {
    let preset = q.preset();
    let runs = if costly(sample) && q != Quality::Paper { 1 } else { preset.runs_per_point };
    (0..runs).map(|r| RunSpec::new(&preset, sample, lateral, f, amplitude, r)).collect()
}

/// The runs of one point at Γ.
pub(crate) fn point_gamma(q: Quality, sample: SampleId, lateral: Lateral, f: f64, gamma: f64) -> Vec<RunSpec> {
    point(q, sample, lateral, f, Amplitude::Gamma(gamma))
}

/// Segregation over the runs of one point, by both methods.
#[derive(Debug, Clone, Default)]
pub(crate) struct SegStats {
    /// Per run: n_t, n_b by heights; n_t, n_b from images.
    pub runs: Vec<[f64; 4]>,
}

impl SegStats {
    pub(crate) fn of(results: &[&RunResult]) -> Result<SegStats> {
        let mut runs = Vec::new();
        for r in results {
            runs.push([r.n_top as f64, r.n_bottom as f64, r.scalar("imaging/n_top")?, r.scalar("imaging/n_bottom")?]);
        }
        Ok(SegStats { runs })
    }

    fn column(&self, k: usize) -> Vec<f64> {
        self.runs.iter().map(|r| r[k]).collect()
    }

    /// Mean of column k (0 n_t heights, 1 n_b heights, 2 n_t images, 3 n_b images).
    pub(crate) fn mean(&self, k: usize) -> f64 {
        mean(&self.column(k))
    }

    /// Spread of column k over runs.
    pub(crate) fn std(&self, k: usize) -> f64 {
        std(&self.column(k))
    }

    /// p of the mean counts; `images` selects the method.
    pub(crate) fn p(&self, images: bool) -> f64 {
        let o = if images { 2 } else { 0 };
        p_of(self.mean(o), self.mean(o + 1))
    }

    /// Spread over runs of the per-run p.
    pub(crate) fn p_std(&self, images: bool) -> f64 {
        let o = if images { 2 } else { 0 };
        std(&self.runs.iter().map(|r| p_of(r[o], r[o + 1])).collect::<Vec<_>>())
    }
}

pub(crate) const STD_MISSING: &str = "NaN where fewer than two runs give a value (no spread)";
pub(crate) const P_MISSING: &str =
    "NaN where n_t + n_b = 0 (no large particle at the top or bottom); std: NaN with fewer than two runs";

/// The arrays of a sweep: x, and for both methods n_t, n_b, p with spreads, under `prefix`.
pub(crate) fn sweep_arrays(
    prefix: &str,
    x_name: &str,
    x_units: &str,
    x_description: &str,
    x: &[f64],
    points: &[SegStats],
) -> Vec<Dataset> {
    let name = |n: &str| if prefix.is_empty() { n.to_owned() } else { format!("{prefix}/{n}") };
    let col = |f: &dyn Fn(&SegStats) -> f64| points.iter().map(f).collect::<Vec<f64>>();
    let mut out = vec![Dataset::vector(&name(x_name), x_units, x_description, x.to_vec())];
    for (method, images, what) in [
        ("heights", false, "by the height rule (simulation's method)"),
        ("images", true, "from synthetic top/bottom images (experiment's method)"),
    ] {
        let o = if images { 2 } else { 0 };
        out.push(Dataset::vector(
            &name(&format!("n_top_{method}")),
            "1",
            &format!("mean n_t over runs, {what}"),
            col(&|s| s.mean(o)),
        ));
        out.push(
            Dataset::vector(&name(&format!("n_top_{method}_std")), "1", "spread of n_t over runs", col(&|s| s.std(o)))
                .missing(STD_MISSING),
        );
        out.push(Dataset::vector(
            &name(&format!("n_bottom_{method}")),
            "1",
            &format!("mean n_b over runs, {what}"),
            col(&|s| s.mean(o + 1)),
        ));
        out.push(
            Dataset::vector(
                &name(&format!("n_bottom_{method}_std")),
                "1",
                "spread of n_b over runs",
                col(&|s| s.std(o + 1)),
            )
            .missing(STD_MISSING),
        );
        out.push(
            Dataset::vector(
                &name(&format!("p_{method}")),
                "1",
                &format!("p = n_t/(n_t+n_b) of the mean counts, {what}"),
                col(&|s| s.p(images)),
            )
            .missing(P_MISSING),
        );
        out.push(
            Dataset::vector(
                &name(&format!("p_{method}_std")),
                "1",
                "spread over runs of the per-run p",
                col(&|s| s.p_std(images)),
            )
            .missing(P_MISSING),
        );
    }
    out.push(Dataset::vector(&name("runs"), "1", "runs averaged per point", col(&|s| s.runs.len() as f64)));
    out
}

/// Mean of a named scalar dataset over runs and its spread.
pub(crate) fn scalar_stats(results: &[&RunResult], name: &str) -> Result<(f64, f64)> {
    let v: Vec<f64> = results.iter().map(|r| r.scalar(name)).collect::<Result<_>>()?;
    Ok((mean(&v), std(&v)))
}

/// Point-wise mean and spread of a named vector dataset over runs (equal lengths).
pub(crate) fn vector_stats(results: &[&RunResult], name: &str) -> Result<(Vec<f64>, Vec<f64>)> {
    let all: Vec<&[f64]> = results.iter().map(|r| r.values(name)).collect::<Result<_>>()?;
    let n = all.iter().map(|v| v.len()).min().unwrap_or(0);
    let m = (0..n).map(|i| mean(&all.iter().map(|v| v[i]).collect::<Vec<_>>())).collect();
    let s = (0..n).map(|i| std(&all.iter().map(|v| v[i]).collect::<Vec<_>>())).collect();
    Ok((m, s))
}

/// A context-free helper for figures that need one run's result.
pub(crate) fn first<'a>(ctx: &'a Context<'_>, specs: &[RunSpec]) -> Result<&'a RunResult> {
    ctx.result(&specs[0])
}
