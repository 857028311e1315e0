//! Segregation figures: n_t, n_b and p against the drive, the diameter ratio, the volume ratio
//! and the layer depth (Figs. 3–7, 10, 11, 13, 15), each by both methods: counts from synthetic
//! images (the experiment's) and by the height rule (the simulation's).

use std::collections::BTreeMap;

use granseg_physics::config::Lateral;

use granseg_imaging::{
    Calibration, CalibrationState, CutoffGrid, HeightRule, MAX_LARGE_MONOLAYERS, Objective, Sizes, Sphere, TopBottom,
    TopRule, calibrate, large_monolayers,
};

use super::{P_MISSING, SegStats, frequencies, gammas, point_gamma, ratio_drives, sweep_arrays};
use granseg_observables::Dataset;

use crate::error::Result;
use crate::figure::{Context, Figure};
use crate::output::FigureOutput;
use crate::plot::{Marker, Panel, Plot, Series};
use crate::quality::Quality;
use crate::result::RunResult;
use crate::samples::SampleId;
use crate::spec::{Amplitude, RunSpec};
use crate::stats::mean;

fn err(v: f64) -> f64 {
    v
}

fn count_series(
    label: &str,
    x: &[f64],
    points: &[SegStats],
    images: bool,
    color: usize,
    marker: Marker,
) -> [Series; 2] {
    let o = if images { 2 } else { 0 };
    let y = |k: usize| points.iter().map(|s| s.mean(k)).collect::<Vec<_>>();
    let e = |k: usize| points.iter().map(|s| err(s.std(k))).collect::<Vec<_>>();
    [
        Series::new(&format!("{label} n_t"), x.to_vec(), y(o), color, marker, true).with_err(e(o)),
        Series::new(&format!("{label} n_b"), x.to_vec(), y(o + 1), color, marker, false).with_err(e(o + 1)),
    ]
}

fn p_series(
    label: &str,
    x: &[f64],
    points: &[SegStats],
    images: bool,
    color: usize,
    marker: Marker,
    filled: bool,
) -> Series {
    Series::new(label, x.to_vec(), points.iter().map(|s| s.p(images)).collect(), color, marker, filled)
        .with_err(points.iter().map(|s| s.p_std(images)).collect())
}

const MARKERS: [Marker; 3] = [Marker::Circle, Marker::Square, Marker::Triangle];

// ---- Fig. 3 ------------------------------------------------------------------------------

/// Fig. 3's own points, then every run of the other items whose sample has its diameter ratio:
/// the cutoff calibration of its second panel is taken over all of them, so that the item gives
/// the same file whether it is made alone (`--only fig03_repro`) or with the others.
fn fig03_runs(q: Quality) -> Vec<RunSpec> {
    let mut runs: Vec<RunSpec> =
        gammas(q, 15.0).iter().flat_map(|&g| point_gamma(q, SampleId::Repro, Lateral::Walls, 15.0, g)).collect();
    let ratio = |s: SampleId| s.composition().map(|c| c.diameter_ratio).unwrap_or(f64::NAN);
    let own = ratio(SampleId::Repro);
    for figure in super::FIGURES.iter().filter(|f| f.id != FIG03_ID) {
        runs.extend((figure.runs)(q).into_iter().filter(|r| (ratio(r.sample) / own - 1.0).abs() < 0.01));
    }
    runs
}

/// Fig. 3's id.
const FIG03_ID: &str = "fig03_repro";

fn fig03(ctx: &Context<'_>) -> Result<FigureOutput> {
    let q = ctx.quality;
    let g = gammas(q, 15.0);
    let points: Vec<SegStats> = g
        .iter()
        .map(|&gamma| SegStats::of(&ctx.results(&point_gamma(q, SampleId::Repro, Lateral::Walls, 15.0, gamma))?))
        .collect::<Result<_>>()?;
    let mut s = count_series("images", g, &points, true, 2, Marker::Square).to_vec();
    s.extend(count_series("heights", g, &points, false, 1, Marker::Triangle));
    let panel = Panel {
        title: "64 L + 1536 S, d_L/d_S = 2, 15 Hz".into(),
        x_label: "Γ".into(),
        y_label: "large particles at top / bottom".into(),
        series: s,
        ..Panel::default()
    };
    // the paper's calibration of the cutoffs (§IV C) over every run of this diameter ratio
    let specs: Vec<Vec<RunSpec>> =
        g.iter().map(|&gamma| point_gamma(q, SampleId::Repro, Lateral::Walls, 15.0, gamma)).collect();
    let ratio = diameter_ratio(ctx.result(&specs[0][0])?);
    // each run's drive, the group whose p the calibration compares (p of the mean counts of the
    // drive's runs, as the figures average them), the area of its views and its period (a
    // periodic box's sides)
    let mut drives: BTreeMap<String, CalibrationDrive> = BTreeMap::new();
    for figure in super::FIGURES {
        for spec in (figure.runs)(ctx.quality) {
            let container = spec.config()?.container;
            let width_m = container.width_mm * 1e-3;
            drives.insert(
                spec.key()?,
                CalibrationDrive {
                    label: format!("{:.0} Hz, Γ {:.1}", spec.frequency_hz, spec.gamma()),
                    frequency_hz: spec.frequency_hz,
                    gamma: spec.gamma(),
                    area_m2: width_m * width_m,
                    period: (container.lateral == Lateral::PeriodicBox).then_some([width_m, width_m]),
                },
            );
        }
    }
    // runs whose large spheres fill more than the one layer a view shows are left out; the
    // states in the order of their drives (f, then Γ), so that the drives' arrays are too
    let mut kept: Vec<(&CalibrationDrive, &RunResult)> = ctx
        .results
        .values()
        .filter(|r| (diameter_ratio(r) / ratio - 1.0).abs() < 0.01)
        .filter_map(|r| drives.get(&r.key).map(|d| (d, r)))
        .collect();
    kept.sort_by(|a, b| {
        (a.0.frequency_hz, a.0.gamma)
            .partial_cmp(&(b.0.frequency_hz, b.0.gamma))
            .expect("finite drives")
            .then(a.1.key.cmp(&b.1.key))
    });
    let states: Vec<CalibrationState> = kept
        .iter()
        .filter_map(|(d, r)| {
            let (spheres, sizes) = run_spheres(r)?;
            (large_monolayers(&spheres, &sizes, d.area_m2) <= MAX_LARGE_MONOLAYERS)
                .then(|| calibration_state(r, &d.label, d.period))
                .flatten()
        })
        .collect();
    // fewer than two runs: no calibration (its uncertainty is a bootstrap over runs)
    let cal = if states.len() >= 2 {
        Some(calibrate(
            &states,
            &CutoffGrid::default(),
            Objective::Counts,
            CALIBRATION_TOP_RULE,
            CALIBRATION_BOOTSTRAP,
            CALIBRATION_SEED,
        )?)
    } else {
        None
    };
    let mut panels = vec![panel];
    let mut p3 = [Vec::new(), Vec::new(), Vec::new()];
    if let Some(cal) = &cal {
        // p per Γ: images, paper's cutoffs, calibrated cutoffs (p of the mean counts over the runs)
        for point_specs in &specs {
            let point_states: Vec<CalibrationState> =
                ctx.results(point_specs)?.iter().filter_map(|r| calibration_state(r, &r.key, None)).collect();
            let counts = |k: usize| -> Vec<TopBottom> {
                point_states
                    .iter()
                    .map(|s| match k {
                        0 => s.images,
                        1 => s.heights(&HeightRule::default()),
                        _ => s.heights_by(&cal.optimum, CALIBRATION_TOP_RULE),
                    })
                    .collect()
            };
            for (k, p) in p3.iter_mut().enumerate() {
                p.push(p_of_mean_counts(&counts(k)));
            }
        }
        let p_panel = Panel {
            title: format!(
                "p by images and by heights; calibrated cutoffs {:.2}, {:.2} d_L (cover rule; {} runs of ratio {ratio:.1})",
                cal.optimum.bottom_within_d_large,
                cal.optimum.top_above_small_d_large,
                states.len()
            ),
            x_label: "Γ".into(),
            y_label: "p = n_t / (n_t + n_b)".into(),
            series: vec![
                Series::new("images", g.to_vec(), p3[0].clone(), 2, Marker::Square, true),
                Series::new("heights, paper cutoffs 0.7, 0.3", g.to_vec(), p3[1].clone(), 1, Marker::Triangle, false),
                Series::new("heights, calibrated cutoffs", g.to_vec(), p3[2].clone(), 0, Marker::Circle, true),
            ],
            ..Panel::default()
        };
        panels.push(p_panel);
    }
    let mut out = FigureOutput::new(Plot::Panels {
        title: "Fig. 3: images (experiment's method) vs height rule (simulation's)".into(),
        columns: 1,
        panels,
    });
    out.arrays = sweep_arrays("", "gamma", "1", "dimensionless acceleration Γ", g, &points);
    if let Some(cal) = &cal {
        out.arrays.extend(calibration_arrays(cal, &p3));
        // the drive of each entry of dp_held_out
        let drive_of = |label: &str| {
            drives.values().find(|d| d.label == label).map_or([f64::NAN; 2], |d| [d.frequency_hz, d.gamma])
        };
        let of_groups = |k: usize| cal.groups.iter().map(|g| drive_of(&g.group)[k]).collect::<Vec<f64>>();
        out.arrays.push(Dataset::vector(
            "calibration/drive_frequency_hz",
            "Hz",
            "frequency of each drive of dp_held_out",
            of_groups(0),
        ));
        out.arrays.push(Dataset::vector(
            "calibration/drive_gamma",
            "1",
            "Γ of each drive of dp_held_out",
            of_groups(1),
        ));
    }
    out.attr_f64("frequency_hz", 15.0);
    out.attr_str("sample", "repro_64L_1540S.toml");
    Ok(out)
}

/// The calibration's top rule: the cover rule (docs/imaging.md, "The cutoff calibration"), which
/// with the disk counter the figures count with matches the images within 0.03 in p at every
/// drive where the paper's rule does not.
const CALIBRATION_TOP_RULE: TopRule = TopRule::Cover;

/// Bootstrap resamples of the cutoff calibration.
const CALIBRATION_BOOTSTRAP: usize = 1000;
/// Seed of the calibration's bootstrap.
const CALIBRATION_SEED: u64 = 1;

/// d_L / d_S of a run's final state (mean diameters of the species).
fn diameter_ratio(r: &RunResult) -> f64 {
    let mean_d = |sp: u8| {
        let d: Vec<f64> = r.radii_m.iter().zip(&r.species).filter(|(_, s)| **s == sp).map(|(x, _)| 2.0 * x).collect();
        if d.is_empty() { f64::NAN } else { d.iter().sum::<f64>() / d.len() as f64 }
    };
    mean_d(0) / mean_d(1)
}

/// A run's drive as the calibration groups it, and its views' area and period.
struct CalibrationDrive {
    /// The group's name, e.g. `15 Hz, Γ 2.5`.
    label: String,
    frequency_hz: f64,
    gamma: f64,
    /// Area of the top and bottom views, m².
    area_m2: f64,
    /// Lateral sides of a periodic box, metres; `None` for walls.
    period: Option<[f64; 2]>,
}

/// The calibration's view of a run: large heights, the small mean, the image counts; `None` if
/// the run has no image counts or no species of one kind. `period`: a periodic box's sides.
fn calibration_state(r: &RunResult, group: &str, period: Option<[f64; 2]>) -> Option<CalibrationState> {
    let (spheres, sizes) = run_spheres(r)?;
    let images =
        TopBottom { n_t: r.scalar("imaging/n_top").ok()? as usize, n_b: r.scalar("imaging/n_bottom").ok()? as usize };
    Some(CalibrationState::from_spheres(&r.key, group, &spheres, &sizes, 0.0, period, images))
}

/// The final state's spheres and sizes; `None` without both species.
fn run_spheres(r: &RunResult) -> Option<(Vec<Sphere>, Sizes)> {
    let ratio = diameter_ratio(r);
    if !ratio.is_finite() {
        return None;
    }
    let d_large = r.radii_m.iter().zip(&r.species).find(|(_, s)| **s == 0).map(|(x, _)| 2.0 * x)?;
    let spheres = r
        .positions_m
        .iter()
        .zip(&r.radii_m)
        .enumerate()
        .map(|(i, (p, rad))| Sphere { center: *p, radius: *rad, id: i as u32 })
        .collect();
    Some((spheres, Sizes { d_large, d_small: d_large / ratio }))
}

fn p_of_mean_counts(c: &[TopBottom]) -> f64 {
    let n = c.len().max(1) as f64;
    let t = c.iter().map(|x| x.n_t as f64).sum::<f64>() / n;
    let b = c.iter().map(|x| x.n_b as f64).sum::<f64>() / n;
    if t + b > 0.0 { t / (t + b) } else { f64::NAN }
}

/// The calibration's arrays under `calibration/`.
fn calibration_arrays(cal: &Calibration, p3: &[Vec<f64>; 3]) -> Vec<Dataset> {
    let (nb, nt) = (cal.grid.bottom.len(), cal.grid.top.len());
    vec![
        Dataset::vector(
            "calibration/cutoff_bottom",
            "d_L",
            "bottom cutoffs tried (large particle at the bottom if its centre is below)",
            cal.grid.bottom.clone(),
        ),
        Dataset::vector(
            "calibration/cutoff_top",
            "d_L",
            "top cutoffs tried (cover rule: at the top if the spheres above it rise at most this far above its apex over its central disk)",
            cal.grid.top.clone(),
        ),
        Dataset::shaped(
            "calibration/mismatch",
            "1",
            "rms over runs of the count differences between height rule and images, both views; rows \
             cutoff_bottom, columns cutoff_top (particles)",
            vec![nb, nt],
            cal.mismatch.clone(),
        ),
        Dataset::vector(
            "calibration/optimum",
            "d_L",
            "calibrated cutoffs (bottom, top) over every run of the preset with this diameter ratio",
            vec![cal.optimum.bottom_within_d_large, cal.optimum.top_above_small_d_large],
        ),
        Dataset::vector(
            "calibration/optimum_std",
            "d_L",
            "spread of the optimum (bottom, top) over bootstrap resamples of the runs",
            cal.optimum_std.to_vec(),
        ),
        Dataset::vector(
            "calibration/mismatch_optimum_paper",
            "1",
            "mismatch at the calibrated and at the paper's cutoffs (0.7, 0.3)",
            vec![cal.mismatch_optimum, cal.mismatch_paper],
        ),
        Dataset::shaped(
            "calibration/p_mismatch",
            "1",
            "rms over drives of the difference of p by the height rule and by the images; rows \
             cutoff_bottom, columns cutoff_top",
            vec![nb, nt],
            cal.p_mismatch.clone(),
        ),
        Dataset::vector(
            "calibration/dp_held_out",
            "1",
            "per drive of the calibration, |p_images - p_heights| with the cutoffs calibrated on the other drives",
            cal.groups.iter().map(|g| g.dp_held_out).collect(),
        )
        .missing(P_MISSING),
        Dataset::scalar("calibration/runs", "1", "runs calibrated on", cal.counts.len() as f64),
        Dataset::vector("calibration/p_images", "1", "p of the mean image counts per Γ", p3[0].clone())
            .missing(P_MISSING),
        Dataset::vector(
            "calibration/p_paper",
            "1",
            "p of the mean height counts per Γ, paper's cutoffs",
            p3[1].clone(),
        )
        .missing(P_MISSING),
        Dataset::vector(
            "calibration/p_calibrated",
            "1",
            "p of the mean height counts per Γ, calibrated cutoffs",
            p3[2].clone(),
        )
        .missing(P_MISSING),
    ]
}

pub(crate) const FIG03: Figure = Figure {
    id: FIG03_ID,
    paper: "Fig. 3",
    label: "fig:repro",
    content: "n_t, n_b vs Γ at 15 Hz, 64 L + 1536 S, ratio 2: counts from synthetic images vs the height rule",
    runs: fig03_runs,
    assemble: fig03,
};

// ---- Fig. 4 ------------------------------------------------------------------------------

const FIG04_GAMMA: f64 = 2.5;

/// Fig. 4's interruptions: (stops, cycles of shaking before each). The paper stopped every 30 s
/// (450 cycles at 15 Hz); its longest relaxations took up to 15 min.
fn fig04_interruptions(q: Quality) -> (u32, u32) {
    match q {
        Quality::Smoke => (2, 3),
        Quality::Quick => (8, 15),
        Quality::Paper => (20, 450),
    }
}

fn fig04_runs(q: Quality) -> Vec<RunSpec> {
    let (segments, cycles) = fig04_interruptions(q);
    point_gamma(q, SampleId::Typical, Lateral::Walls, 15.0, FIG04_GAMMA)
        .into_iter()
        .map(|r| r.interrupted(segments, cycles))
        .collect()
}

fn fig04(ctx: &Context<'_>) -> Result<FigureOutput> {
    let specs = fig04_runs(ctx.quality);
    let results = ctx.results(&specs)?;
    let (segments, cycles) = fig04_interruptions(ctx.quality);
    let (nt, nt_s) = super::vector_stats(&results, "segregation/n_top")?;
    let (nb, nb_s) = super::vector_stats(&results, "segregation/n_bottom")?;
    let t: Vec<f64> = (1..=segments).map(|k| f64::from(k * cycles) / 15.0).collect();
    let final_stats = SegStats::of(&results)?;
    let series = vec![
        Series::new("n_t (after each stop, heights)", t.clone(), nt.clone(), 0, Marker::Circle, true)
            .with_err(nt_s.clone()),
        Series::new("n_b (after each stop, heights)", t.clone(), nb.clone(), 0, Marker::Circle, false)
            .with_err(nb_s.clone()),
    ];
    let panel = Panel {
        title: format!("typical sample, 15 Hz, Γ {FIG04_GAMMA}"),
        x_label: "shaking time since the end of mixing (s)".into(),
        y_label: "large particles at top / bottom".into(),
        series,
        ..Panel::default()
    };
    let mut out = FigureOutput::new(Plot::Panels {
        title: "Fig. 4: relaxation into a steady state".into(),
        columns: 1,
        panels: vec![panel],
    });
    out.arrays = vec![
        Dataset::vector(
            "time",
            "s",
            "shaking time since the end of mixing at each stop (the shaker is stopped, the bed comes to rest, the heights are counted, shaking resumes)",
            t,
        ),
        Dataset::vector("n_top", "1", "mean n_t over runs by the height rule, bed at rest after each stop", nt),
        Dataset::vector("n_top_std", "1", "spread of n_t over runs", nt_s).missing(super::STD_MISSING),
        Dataset::vector("n_bottom", "1", "mean n_b over runs by the height rule, bed at rest after each stop", nb),
        Dataset::vector("n_bottom_std", "1", "spread of n_b over runs", nb_s).missing(super::STD_MISSING),
    ];
    out.arrays.extend(sweep_arrays("final", "gamma", "1", "Γ of the shake", &[FIG04_GAMMA], &[final_stats]));
    out.attr_f64("frequency_hz", 15.0);
    out.attr_f64("gamma", FIG04_GAMMA);
    out.attr_f64("cycles_between_stops", f64::from(cycles));
    Ok(out)
}

pub(crate) const FIG04: Figure = Figure {
    id: "fig04_relax",
    paper: "Fig. 4",
    label: "fig:relax",
    content: "n_t, n_b vs shaking time at 15 Hz, typical sample, the shaker stopped every 30 s (height rule at rest; final state by both methods)",
    runs: fig04_runs,
    assemble: fig04,
};

// ---- Figs. 5, 6, 7 ------------------------------------------------------------------------

fn driving_runs(q: Quality) -> Vec<RunSpec> {
    frequencies(q)
        .iter()
        .flat_map(|&f| gammas(q, f).iter().flat_map(move |&g| point_gamma(q, SampleId::Typical, Lateral::Walls, f, g)))
        .collect()
}

struct Curve {
    frequency_hz: f64,
    gamma: Vec<f64>,
    amplitude: Vec<f64>,
    points: Vec<SegStats>,
}

fn curves(ctx: &Context<'_>, sample: SampleId, lateral: Lateral, freqs: &[f64]) -> Result<Vec<Curve>> {
    let q = ctx.quality;
    freqs
        .iter()
        .map(|&f| {
            let g = gammas(q, f).to_vec();
            let amplitude = g
                .iter()
                .map(|&gamma| {
                    RunSpec::new(&q.preset(), sample, lateral, f, Amplitude::Gamma(gamma), 0).amplitude_d_large()
                })
                .collect();
            let points = g
                .iter()
                .map(|&gamma| SegStats::of(&ctx.results(&point_gamma(q, sample, lateral, f, gamma))?))
                .collect::<Result<_>>()?;
            Ok(Curve { frequency_hz: f, gamma: g, amplitude, points })
        })
        .collect()
}

fn curve_arrays(prefix: &str, c: &Curve) -> Vec<Dataset> {
    let mut a = sweep_arrays(prefix, "gamma", "1", "dimensionless acceleration Γ", &c.gamma, &c.points);
    a.push(Dataset::vector(&format!("{prefix}/amplitude"), "d_L", "plate amplitude A", c.amplitude.clone()));
    a
}

fn fig05(ctx: &Context<'_>) -> Result<FigureOutput> {
    let cs = curves(ctx, SampleId::Typical, Lateral::Walls, frequencies(ctx.quality))?;
    let mut panels = Vec::new();
    for (images, name) in
        [(true, "synthetic images (experiment's method)"), (false, "height rule (simulation's method)")]
    {
        let mut s = Vec::new();
        for (k, c) in cs.iter().enumerate() {
            s.extend(count_series(&format!("{} Hz", c.frequency_hz), &c.gamma, &c.points, images, k, MARKERS[k % 3]));
        }
        panels.push(Panel {
            title: name.into(),
            x_label: "Γ".into(),
            y_label: "large particles at top (closed) / bottom (open)".into(),
            series: s,
            ..Panel::default()
        });
    }
    let mut out = FigureOutput::new(Plot::Panels {
        title: "Fig. 5: segregation vs Γ for several f (typical sample)".into(),
        columns: 2,
        panels,
    });
    for c in &cs {
        out.arrays.extend(curve_arrays(&format!("f{}", c.frequency_hz), c));
    }
    out.attr_str("sample", "typical.toml");
    Ok(out)
}

pub(crate) const FIG05: Figure = Figure {
    id: "fig05_driving",
    paper: "Fig. 5",
    label: "fig:driving",
    content: "n_t, n_b vs Γ for several f (15 … 80 Hz), typical sample, both methods",
    runs: driving_runs,
    assemble: fig05,
};

/// p_mix of the paper's endnote (the value of p in a randomly mixed state), Fig. 6.
pub const P_MIX: f64 = 0.523;

fn fig06(ctx: &Context<'_>) -> Result<FigureOutput> {
    let cs = curves(ctx, SampleId::Typical, Lateral::Walls, frequencies(ctx.quality))?;
    let mut s = Vec::new();
    for (k, c) in cs.iter().enumerate() {
        s.push(p_series(
            &format!("{} Hz images", c.frequency_hz),
            &c.amplitude,
            &c.points,
            true,
            k,
            MARKERS[k % 3],
            true,
        ));
        s.push(p_series(
            &format!("{} Hz heights", c.frequency_hz),
            &c.amplitude,
            &c.points,
            false,
            k,
            MARKERS[k % 3],
            false,
        ));
    }
    let panel = Panel {
        title: "typical sample; dotted: p_mix = 0.523".into(),
        x_label: "A / d_L".into(),
        y_label: "p".into(),
        y_range: Some((0.0, 1.05)),
        h_lines: vec![P_MIX],
        series: s,
        ..Panel::default()
    };
    let mut out = FigureOutput::new(Plot::Panels {
        title: "Fig. 6: p vs shaking amplitude".into(),
        columns: 1,
        panels: vec![panel],
    });
    for c in &cs {
        out.arrays.extend(curve_arrays(&format!("f{}", c.frequency_hz), c));
    }
    out.attr_f64("p_mix", P_MIX);
    Ok(out)
}

pub(crate) const FIG06: Figure = Figure {
    id: "fig06_amplitude",
    paper: "Fig. 6",
    label: "fig:amplitude",
    content: "p vs A/d_L, the runs of fig05, both methods",
    runs: driving_runs,
    assemble: fig06,
};

fn fig07_runs(q: Quality) -> Vec<RunSpec> {
    let mut v = Vec::new();
    for lateral in [Lateral::Walls, Lateral::Periodic] {
        for f in [15.0, 80.0] {
            for &g in gammas(q, f) {
                v.extend(point_gamma(q, SampleId::Typical, lateral, f, g));
            }
        }
    }
    v
}

fn fig07(ctx: &Context<'_>) -> Result<FigureOutput> {
    let mut s = Vec::new();
    let mut out_arrays = Vec::new();
    for (k, (lateral, name, marker)) in
        [(Lateral::Walls, "walls", Marker::Circle), (Lateral::Periodic, "periodic", Marker::Square)]
            .into_iter()
            .enumerate()
    {
        for (j, c) in curves(ctx, SampleId::Typical, lateral, &[15.0, 80.0])?.into_iter().enumerate() {
            // Both frequencies of a boundary share a symbol (the dotted line parts them), so the
            // legend names the boundary once.
            s.push(p_series(if j == 0 { name } else { "" }, &c.amplitude, &c.points, false, k + 1, marker, false));
            out_arrays.extend(curve_arrays(&format!("{name}/f{}", c.frequency_hz), &c));
        }
    }
    let panel = Panel {
        title: "80 Hz left of the dotted line, 15 Hz right (height rule)".into(),
        x_label: "A / d_L".into(),
        y_label: "p".into(),
        y_range: Some((0.0, 1.05)),
        v_lines: vec![0.6],
        series: s,
        ..Panel::default()
    };
    let mut out = FigureOutput::new(Plot::Panels {
        title: "Fig. 7: frictional side walls vs periodic boundaries".into(),
        columns: 1,
        panels: vec![panel],
    });
    out.arrays = out_arrays;
    Ok(out)
}

pub(crate) const FIG07: Figure = Figure {
    id: "fig07_convection_md",
    paper: "Fig. 7",
    label: "fig:convection_md",
    content: "p vs A: frictional walls vs periodic lateral boundaries, 15 and 80 Hz",
    runs: fig07_runs,
    assemble: fig07,
};

// ---- Figs. 10, 11 -------------------------------------------------------------------------

/// Samples of Fig. 10 at a preset: (diameter ratio, intruder sample, equal-volume sample).
fn ratio_samples(q: Quality) -> Vec<(f64, Option<SampleId>, Option<SampleId>)> {
    let mut v = vec![
        (1.5, Some(SampleId::IntruderRatio15), Some(SampleId::TypicalRatio15)),
        (2.0, Some(SampleId::IntruderRatio2), Some(SampleId::Typical)),
    ];
    // The ratio-3 samples are the costliest (3500 and 7000 small spheres, TC model): the smoke
    // and quick presets run the equal-volume one only.
    v.push((3.0, (q == Quality::Paper).then_some(SampleId::IntruderRatio3), Some(SampleId::TypicalRatio3)));
    v
}

/// Below the paper preset the ratio-3 samples run at 15 Hz, Γ 7 only (the drive of Fig. 11 and
/// Table II).
fn ratio_samples_at(q: Quality, f: f64, g: f64) -> Vec<(f64, Option<SampleId>, Option<SampleId>)> {
    ratio_samples(q)
        .into_iter()
        .filter(|(r, _, _)| q == Quality::Paper || *r < 3.0 || (f == 15.0 && g == GAMMA_LARGE_A))
        .collect()
}

fn fig10_runs(q: Quality) -> Vec<RunSpec> {
    let mut v = Vec::new();
    for &(f, g) in ratio_drives(q) {
        for (_, intruder, equal) in ratio_samples_at(q, f, g) {
            for s in [intruder, equal].into_iter().flatten() {
                v.extend(point_gamma(q, s, Lateral::Walls, f, g));
            }
        }
    }
    v
}

fn ratio_curve(
    ctx: &Context<'_>,
    samples: &[(f64, SampleId)],
    lateral: Lateral,
    f: f64,
    g: f64,
) -> Result<(Vec<f64>, Vec<SegStats>)> {
    let x = samples.iter().map(|s| s.0).collect();
    let p = samples
        .iter()
        .map(|&(_, s)| SegStats::of(&ctx.results(&point_gamma(ctx.quality, s, lateral, f, g))?))
        .collect::<Result<_>>()?;
    Ok((x, p))
}

fn fig10(ctx: &Context<'_>) -> Result<FigureOutput> {
    let q = ctx.quality;
    let mut panels = Vec::new();
    let mut arrays = Vec::new();
    for (row, pick) in [("intruder", 0usize), ("equal_volumes", 1)] {
        let mut s = Vec::new();
        for (k, &(f, g)) in ratio_drives(q).iter().enumerate() {
            let samples: Vec<(f64, SampleId)> = ratio_samples_at(q, f, g)
                .into_iter()
                .filter_map(|(r, i, e)| if pick == 0 { i } else { e }.map(|s| (r, s)))
                .collect();
            let (x, pts) = ratio_curve(ctx, &samples, Lateral::Walls, f, g)?;
            let a = RunSpec::new(&q.preset(), SampleId::Typical, Lateral::Walls, f, Amplitude::Gamma(g), 0)
                .amplitude_d_large();
            s.push(p_series(&format!("{f} Hz, A {a:.2} d_L images"), &x, &pts, true, k, MARKERS[k % 3], true));
            s.push(p_series(&format!("{f} Hz, A {a:.2} d_L heights"), &x, &pts, false, k, MARKERS[k % 3], false));
            arrays.extend(sweep_arrays(&format!("{row}/f{f}_gamma{g}"), "diameter_ratio", "1", "d_L/d_S", &x, &pts));
        }
        let title =
            if pick == 0 { "single large intruder in 2 layers of small" } else { "equal volumes, 1 layer each" };
        // What the preset leaves out (ratio_samples, ratio_samples_at), said in the plot.
        let note = match (q, pick) {
            (Quality::Paper, _) => String::new(),
            (_, 0) => format!("{q} preset: no d_L/d_S = 3 intruder (paper preset only)"),
            _ => format!("{q} preset: d_L/d_S = 3 at 15 Hz, Γ {GAMMA_LARGE_A} only"),
        };
        panels.push(Panel {
            title: title.into(),
            note,
            x_label: "d_L / d_S".into(),
            y_label: "p".into(),
            y_range: Some((-0.05, 1.05)),
            series: s,
            ..Panel::default()
        });
    }
    let mut out = FigureOutput::new(Plot::Panels { title: "Fig. 10: p vs diameter ratio".into(), columns: 2, panels });
    out.arrays = arrays;
    Ok(out)
}

pub(crate) const FIG10: Figure = Figure {
    id: "fig10_diameter_ratio",
    paper: "Fig. 10",
    label: "fig:dr",
    content: "p vs d_L/d_S, single intruder and equal volumes, 15 Hz (several A) and 80 Hz, both methods",
    runs: fig10_runs,
    assemble: fig10,
};

fn equal_volume_samples() -> [(f64, SampleId); 3] {
    [(1.5, SampleId::TypicalRatio15), (2.0, SampleId::Typical), (3.0, SampleId::TypicalRatio3)]
}

/// Γ of the large-amplitude runs at 15 Hz (A = 3.25 d_L), Fig. 11 and Table II.
pub(crate) const GAMMA_LARGE_A: f64 = 7.0;

pub(crate) fn fig11_runs(q: Quality) -> Vec<RunSpec> {
    let mut v = Vec::new();
    for lateral in [Lateral::Walls, Lateral::Periodic] {
        for (_, s) in equal_volume_samples() {
            v.extend(point_gamma(q, s, lateral, 15.0, GAMMA_LARGE_A));
        }
    }
    v
}

fn fig11(ctx: &Context<'_>) -> Result<FigureOutput> {
    let mut s = Vec::new();
    let mut arrays = Vec::new();
    for (k, (lateral, name, marker)) in
        [(Lateral::Walls, "walls", Marker::Circle), (Lateral::Periodic, "periodic", Marker::Square)]
            .into_iter()
            .enumerate()
    {
        let (x, pts) = ratio_curve(ctx, &equal_volume_samples(), lateral, 15.0, GAMMA_LARGE_A)?;
        s.push(p_series(&format!("{name} (heights)"), &x, &pts, false, k + 1, marker, false));
        s.push(p_series(&format!("{name} (images)"), &x, &pts, true, k + 1, marker, true));
        arrays.extend(sweep_arrays(name, "diameter_ratio", "1", "d_L/d_S", &x, &pts));
    }
    let panel = Panel {
        title: "15 Hz, A = 3.25 d_L, equal volumes".into(),
        x_label: "d_L / d_S".into(),
        y_label: "p".into(),
        y_range: Some((-0.05, 1.05)),
        series: s,
        ..Panel::default()
    };
    let mut out = FigureOutput::new(Plot::Panels {
        title: "Fig. 11: diameter ratio with and without convection".into(),
        columns: 1,
        panels: vec![panel],
    });
    out.arrays = arrays;
    out.attr_f64("frequency_hz", 15.0);
    out.attr_f64("gamma", GAMMA_LARGE_A);
    Ok(out)
}

pub(crate) const FIG11: Figure = Figure {
    id: "fig11_dr_md",
    paper: "Fig. 11",
    label: "fig:dr_md",
    content: "p vs d_L/d_S at 15 Hz, A 3.25 d_L: frictional walls vs periodic",
    runs: fig11_runs,
    assemble: fig11,
};

// ---- Fig. 13 ------------------------------------------------------------------------------

fn volume_samples() -> [SampleId; 4] {
    [SampleId::IntruderRatio2, SampleId::VolumeRatio025, SampleId::Typical, SampleId::VolumeRatio15]
}

fn fig13_runs(q: Quality) -> Vec<RunSpec> {
    ratio_drives(q)
        .iter()
        .flat_map(|&(f, g)| volume_samples().into_iter().flat_map(move |s| point_gamma(q, s, Lateral::Walls, f, g)))
        .collect()
}

fn fig13(ctx: &Context<'_>) -> Result<FigureOutput> {
    let q = ctx.quality;
    let x: Vec<f64> =
        volume_samples().iter().map(|s| s.composition().map(|c| c.volume_ratio)).collect::<Result<_>>()?;
    let mut s = Vec::new();
    let mut arrays = Vec::new();
    for (k, &(f, g)) in ratio_drives(q).iter().enumerate() {
        let pts: Vec<SegStats> = volume_samples()
            .iter()
            .map(|&sm| SegStats::of(&ctx.results(&point_gamma(q, sm, Lateral::Walls, f, g))?))
            .collect::<Result<_>>()?;
        s.push(p_series(&format!("{f} Hz, Γ {g} images"), &x, &pts, true, k, MARKERS[k % 3], true));
        s.push(p_series(&format!("{f} Hz, Γ {g} heights"), &x, &pts, false, k, MARKERS[k % 3], false));
        arrays.extend(sweep_arrays(
            &format!("f{f}_gamma{g}"),
            "volume_ratio",
            "1",
            "V_L/V_S (the left-most point: a single intruder)",
            &x,
            &pts,
        ));
    }
    let panel = Panel {
        title: "2 layers total, d_L/d_S = 2".into(),
        x_label: "V_L / V_S".into(),
        y_label: "p".into(),
        y_range: Some((-0.05, 1.05)),
        series: s,
        ..Panel::default()
    };
    let mut out =
        FigureOutput::new(Plot::Panels { title: "Fig. 13: p vs volume ratio".into(), columns: 1, panels: vec![panel] });
    out.arrays = arrays;
    Ok(out)
}

pub(crate) const FIG13: Figure = Figure {
    id: "fig13_volume_ratio",
    paper: "Fig. 13",
    label: "fig:2ml",
    content: "p vs V_L/V_S (intruder … 1.5), 2 layers total, 15 and 80 Hz, both methods",
    runs: fig13_runs,
    assemble: fig13,
};

// ---- Fig. 15 ------------------------------------------------------------------------------

fn depth_samples(q: Quality) -> Vec<(f64, SampleId, SampleId)> {
    let mut v = vec![(1.5, SampleId::TypicalRatio15, SampleId::Layers4Ratio15)];
    if q == Quality::Paper {
        v.push((3.0, SampleId::TypicalRatio3, SampleId::Layers4Ratio3));
    }
    v
}

fn depth_gammas(q: Quality) -> &'static [f64] {
    match q {
        Quality::Smoke => &[7.0],
        _ => &[2.5, 7.0],
    }
}

fn fig15_runs(q: Quality) -> Vec<RunSpec> {
    let mut v = Vec::new();
    for (_, two, four) in depth_samples(q) {
        for &g in depth_gammas(q) {
            v.extend(point_gamma(q, two, Lateral::Walls, 15.0, g));
            v.extend(point_gamma(q, four, Lateral::Walls, 15.0, g));
        }
    }
    v
}

fn fig15(ctx: &Context<'_>) -> Result<FigureOutput> {
    let q = ctx.quality;
    let mut panels = Vec::new();
    let mut arrays = Vec::new();
    let g = depth_gammas(q);
    for (ratio, two, four) in depth_samples(q) {
        let a: Vec<f64> = g
            .iter()
            .map(|&gamma| {
                RunSpec::new(&q.preset(), two, Lateral::Walls, 15.0, Amplitude::Gamma(gamma), 0).amplitude_d_large()
            })
            .collect();
        let mut s = Vec::new();
        for (k, (layers, sample)) in [(2, two), (4, four)].into_iter().enumerate() {
            let pts: Vec<SegStats> = g
                .iter()
                .map(|&gamma| SegStats::of(&ctx.results(&point_gamma(q, sample, Lateral::Walls, 15.0, gamma))?))
                .collect::<Result<_>>()?;
            s.extend(count_series(&format!("{layers} layers"), &a, &pts, true, k + 1, MARKERS[k]));
            let mut arr = sweep_arrays(&format!("ratio{ratio}/layers{layers}"), "gamma", "1", "Γ at 15 Hz", g, &pts);
            arr.push(Dataset::vector(
                &format!("ratio{ratio}/layers{layers}/amplitude"),
                "d_L",
                "plate amplitude A",
                a.clone(),
            ));
            arrays.extend(arr);
        }
        panels.push(Panel {
            title: format!("d_L/d_S = {ratio}, 15 Hz (images)"),
            note: if q == Quality::Paper {
                String::new()
            } else {
                format!("{q} preset: d_L/d_S = 3 at the paper preset only")
            },
            x_label: "A / d_L".into(),
            y_label: "large particles at top (closed) / bottom (open)".into(),
            series: s,
            ..Panel::default()
        });
    }
    let mut out =
        FigureOutput::new(Plot::Panels { title: "Fig. 15: 2 vs 4 layers total".into(), columns: panels.len(), panels });
    out.arrays = arrays;
    let _ = mean(&[]);
    Ok(out)
}

pub(crate) const FIG15: Figure = Figure {
    id: "fig15_layer_depth",
    paper: "Fig. 15",
    label: "fig:4ml",
    content: "n_t, n_b for 2 vs 4 layers total, ratio 1.5 (and 3 in the paper preset), both methods",
    runs: fig15_runs,
    assemble: fig15,
};
