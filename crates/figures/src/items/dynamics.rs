//! Figures of the dynamics during shaking: side-wall convection (Figs. 8, 12), profiles of
//! density and granular temperature (Fig. 9), the temperature ratio (Table II) and the
//! mean-square displacement (Fig. 14).

use granseg_observables::theory::barrat_trizac::{BinaryMixture, barrat_trizac_temperature_ratio};
use granseg_physics::config::Lateral;

use super::{gammas, point, point_gamma, scalar_stats, vector_stats};
use granseg_observables::Dataset;

use crate::error::Result;
use crate::figure::{Context, Figure};
use crate::output::FigureOutput;
use crate::plot::{Marker, Panel, Plot, Series};
use crate::quality::Quality;
use crate::samples::SampleId;
use crate::spec::{Amplitude, RunSpec};

const V_MISSING: &str = "NaN where no particle of the species was in the wall layer; std: NaN with fewer than two runs";

// ---- Figs. 8, 12 --------------------------------------------------------------------------

fn convection_runs(q: Quality, samples: &[SampleId]) -> Vec<RunSpec> {
    let mut v = Vec::new();
    for &s in samples {
        for f in [15.0, 80.0] {
            for &g in gammas(q, f) {
                v.extend(point_gamma(q, s, Lateral::Walls, f, g));
            }
        }
    }
    v
}

const TRACKED_MISSING: &str = "NaN where no track (or stay) spanned two cycles; std: NaN with fewer than two runs";

fn convection(ctx: &Context<'_>, samples: &[(SampleId, &str)], title: &str) -> Result<FigureOutput> {
    let q = ctx.quality;
    let mut s = Vec::new();
    let mut measured = Vec::new();
    let mut arrays = Vec::new();
    for (k, &(sample, name)) in samples.iter().enumerate() {
        for (fi, f) in [15.0, 80.0].into_iter().enumerate() {
            let g = gammas(q, f);
            let a: Vec<f64> = g
                .iter()
                .map(|&gamma| {
                    RunSpec::new(&q.preset(), sample, Lateral::Walls, f, Amplitude::Gamma(gamma), 0).amplitude_d_large()
                })
                .collect();
            let prefix = format!("{name}/f{f}");
            arrays.push(Dataset::vector(&format!("{prefix}/amplitude"), "d_L", "plate amplitude A", a.clone()));
            arrays.push(Dataset::vector(&format!("{prefix}/gamma"), "1", "Γ", g.to_vec()));
            for (species, marker_size_large) in [("small", false), ("large", true)] {
                // (dataset of each run, array name, description, missing)
                let quantities = [
                    (
                        format!("sidewall_convection/mean_vertical_velocity_{species}"),
                        format!("v_{species}"),
                        format!(
                            "mean vertical velocity of {species} particles in the layer at the side walls, over all phases of the measuring cycles (ground truth, per-sample mean)"
                        ),
                        V_MISSING,
                    ),
                    (
                        format!("movie/tracked_net_vertical_velocity_{species}"),
                        format!("v_{species}_tracked"),
                        format!(
                            "net vertical velocity of the {species} particles tracked in the sidewall movie (mean Δz over every window of two cycles / (2 / f))"
                        ),
                        TRACKED_MISSING,
                    ),
                    (
                        format!("movie/truth_net_vertical_velocity_filmed_wall_{species}"),
                        format!("v_{species}_tracked_truth"),
                        format!(
                            "the same estimator's ground truth over the movie's frames: every stay of a {species} particle in the layer of the filmed wall (what the tracked value measures)"
                        ),
                        TRACKED_MISSING,
                    ),
                    (
                        format!("movie/truth_net_vertical_velocity_{species}"),
                        format!("v_{species}_tracked_truth_four_walls"),
                        format!(
                            "the same estimator's ground truth over the movie's frames: every stay of a {species} particle in the layer of the four walls"
                        ),
                        TRACKED_MISSING,
                    ),
                ];
                let mut columns = Vec::new();
                for (dataset, array, description, missing) in &quantities {
                    let mut m = Vec::new();
                    let mut e = Vec::new();
                    for &gamma in g {
                        let r = ctx.results(&point_gamma(q, sample, Lateral::Walls, f, gamma))?;
                        let (mean, std) = scalar_stats(&r, dataset)?;
                        m.push(mean * 1e3);
                        e.push(std * 1e3);
                    }
                    arrays.push(
                        Dataset::vector(&format!("{prefix}/{array}"), "mm/s", description, m.clone()).missing(missing),
                    );
                    arrays.push(
                        Dataset::vector(&format!("{prefix}/{array}_std"), "mm/s", "spread over runs", e.clone())
                            .missing(missing),
                    );
                    columns.push((m, e));
                }
                let marker = if marker_size_large { Marker::Triangle } else { Marker::Circle };
                let color = k * 2 + fi;
                let label = format!("{name} {f} Hz {species}");
                let [(truth, truth_e), (tracked, tracked_e), (net, net_e), _four_walls] =
                    <[(Vec<f64>, Vec<f64>); 4]>::try_from(columns).expect("four quantities");
                s.push(Series::new(&label, a.clone(), truth, color, marker, marker_size_large).with_err(truth_e));
                measured.push(
                    Series::new(&format!("{label} tracked"), a.clone(), tracked, color, marker, false)
                        .with_err(tracked_e),
                );
                measured.push(
                    Series::new(&format!("{label} truth"), a.clone(), net, color, marker, true)
                        .with_err(net_e)
                        .points_only(),
                );
            }
        }
    }
    let panel = Panel {
        title: "layer adjacent to the side walls (ground truth)".into(),
        x_label: "A / d_L".into(),
        y_label: "mean vertical velocity (mm/s)".into(),
        h_lines: vec![0.0],
        series: s,
        ..Panel::default()
    };
    let tracked = Panel {
        title: "as measured: sidewall movie, net velocity over two cycles".into(),
        x_label: "A / d_L".into(),
        y_label: "net vertical velocity (mm/s)".into(),
        h_lines: vec![0.0],
        series: measured,
        note: "open: tracked in the movie; filled: the same estimator's truth over the filmed wall's layer".into(),
        ..Panel::default()
    };
    let mut out = FigureOutput::new(Plot::Panels { title: title.into(), columns: 2, panels: vec![panel, tracked] });
    out.arrays = arrays;
    out.attr_f64("layer_width_d_large", 0.5);
    Ok(out)
}

fn fig08_runs(q: Quality) -> Vec<RunSpec> {
    convection_runs(q, &[SampleId::Typical])
}

fn fig08(ctx: &Context<'_>) -> Result<FigureOutput> {
    convection(ctx, &[(SampleId::Typical, "ratio2")], "Fig. 8: side-wall convection vs amplitude (typical sample)")
}

pub(crate) const FIG08: Figure = Figure {
    id: "fig08_conv_walls",
    paper: "Fig. 8",
    label: "fig:conv_1",
    content: "mean vertical velocity of small and large particles at the side walls vs A, 15 and 80 Hz",
    runs: fig08_runs,
    assemble: fig08,
};

fn fig12_samples(q: Quality) -> Vec<(SampleId, &'static str)> {
    let mut v = vec![(SampleId::TypicalRatio15, "ratio1.5")];
    if q != Quality::Quick {
        v.push((SampleId::TypicalRatio3, "ratio3"));
    }
    v
}

fn fig12_runs(q: Quality) -> Vec<RunSpec> {
    let samples: Vec<SampleId> = fig12_samples(q).iter().map(|s| s.0).collect();
    if q == Quality::Paper {
        return convection_runs(q, &samples);
    }
    // Smoke and quick: the ratio-3 sample (3500 small spheres, TC model) only at the drive that
    // Figs. 10 and 11 run anyway.
    let mut v = convection_runs(q, &samples[..1]);
    for s in &samples[1..] {
        v.extend(point_gamma(q, *s, Lateral::Walls, 15.0, super::segregation::GAMMA_LARGE_A));
    }
    v
}

fn fig12(ctx: &Context<'_>) -> Result<FigureOutput> {
    let q = ctx.quality;
    let samples = fig12_samples(q);
    let mut out = convection(
        ctx,
        &samples[..if q == Quality::Paper { samples.len() } else { 1 }],
        "Fig. 12: side-wall convection for d_L/d_S = 1.5 and 3",
    )?;
    if q != Quality::Paper {
        if let Plot::Panels { panels, .. } = &mut out.plot {
            for p in panels.iter_mut() {
                let preset = if samples.len() > 1 {
                    format!("{q} preset: plotted d_L/d_S = 1.5; ratio 3 at 15 Hz, Γ 7 only (ratio3/f15 in the .h5)")
                } else {
                    format!("{q} preset: d_L/d_S = 1.5 only (ratio 3 at the paper preset)")
                };
                p.note = if p.note.is_empty() { preset } else { format!("{}; {preset}", p.note) };
            }
        }
        for &(sample, name) in &samples[1..] {
            let r = ctx.results(&point_gamma(q, sample, Lateral::Walls, 15.0, super::segregation::GAMMA_LARGE_A))?;
            for species in ["small", "large"] {
                for (dataset, suffix, what, missing) in [
                    (
                        "sidewall_convection/mean_vertical_velocity",
                        "",
                        "mean vertical velocity at the side walls (ground truth, per-sample mean)",
                        V_MISSING,
                    ),
                    (
                        "movie/tracked_net_vertical_velocity",
                        "_tracked",
                        "net vertical velocity tracked in the sidewall movie (two-cycle windows)",
                        TRACKED_MISSING,
                    ),
                    (
                        "movie/truth_net_vertical_velocity_filmed_wall",
                        "_tracked_truth",
                        "the same estimator's ground truth over the movie (the filmed wall's layer)",
                        TRACKED_MISSING,
                    ),
                    (
                        "movie/truth_net_vertical_velocity",
                        "_tracked_truth_four_walls",
                        "the same estimator's ground truth over the movie (four walls)",
                        TRACKED_MISSING,
                    ),
                ] {
                    let (m, sd) = scalar_stats(&r, &format!("{dataset}_{species}"))?;
                    out.arrays.push(
                        Dataset::scalar(
                            &format!("{name}/f15/v_{species}{suffix}_gamma7"),
                            "mm/s",
                            &format!("{what} at 15 Hz, Γ 7 (the one drive of this ratio at this preset)"),
                            m * 1e3,
                        )
                        .missing(missing),
                    );
                    out.arrays.push(
                        Dataset::scalar(
                            &format!("{name}/f15/v_{species}{suffix}_gamma7_std"),
                            "mm/s",
                            "spread over runs",
                            sd * 1e3,
                        )
                        .missing(missing),
                    );
                }
            }
        }
    }
    Ok(out)
}

pub(crate) const FIG12: Figure = Figure {
    id: "fig12_dr_conv",
    paper: "Fig. 12",
    label: "fig:dr_conv",
    content: "side-wall velocities vs A for ratios 1.5 and 3 (ratio 3 at one drive below the paper preset)",
    runs: fig12_runs,
    assemble: fig12,
};

// ---- Fig. 9 -------------------------------------------------------------------------------

fn fig09_cases() -> [(f64, f64, &'static str, &'static str); 2] {
    // (f, Γ, profiles observer, caption): 80 Hz A 0.33 d_L all phases; 15 Hz A 3.25 d_L at the
    // upper turning point (phase 90°), the paper's "free flight" phase.
    [
        (80.0, 20.0, "profiles_all", "80 Hz, A = 0.33 d_L (all phases)"),
        (15.0, 7.0, "profiles_phase", "15 Hz, A = 3.25 d_L (phase 90°)"),
    ]
}

fn fig09_runs(q: Quality) -> Vec<RunSpec> {
    fig09_cases().iter().flat_map(|&(f, g, _, _)| point_gamma(q, SampleId::Typical, Lateral::Periodic, f, g)).collect()
}

fn fig09(ctx: &Context<'_>) -> Result<FigureOutput> {
    let q = ctx.quality;
    let mut panels = Vec::new();
    let mut arrays = Vec::new();
    for (f, g, obs, caption) in fig09_cases() {
        let r = ctx.results(&point_gamma(q, SampleId::Typical, Lateral::Periodic, f, g))?;
        let (height, _) = vector_stats(&r, &format!("{obs}/height"))?;
        let prefix = format!("f{f}");
        let (nl, _) = vector_stats(&r, &format!("{obs}/density_large"))?;
        let (ns, _) = vector_stats(&r, &format!("{obs}/density_small"))?;
        // Crop to the heights where either species is present.
        let top = height
            .iter()
            .zip(nl.iter().zip(&ns))
            .rposition(|(_, (a, b))| a + b > 1e-3)
            .map_or(height.len(), |i| (i + 5).min(height.len()));
        let h = height[..top].to_vec();
        let com = |n: &[f64]| {
            let t: f64 = n.iter().sum();
            n.iter().zip(&height).map(|(n, z)| n * z).sum::<f64>() / t
        };
        let (com_l, com_s) = (com(&nl), com(&ns));
        arrays.push(Dataset::vector(
            &format!("{prefix}/height"),
            "d_L",
            "bin centre heights above the lowest plate position",
            h.clone(),
        ));
        arrays.push(
            Dataset::scalar(
                &format!("{prefix}/centre_of_mass_large"),
                "d_L",
                "mean height of the large particles from n(z)",
                com_l,
            )
            .missing("NaN if the profile holds no sample"),
        );
        arrays.push(
            Dataset::scalar(
                &format!("{prefix}/centre_of_mass_small"),
                "d_L",
                "mean height of the small particles from n(z)",
                com_s,
            )
            .missing("NaN if the profile holds no sample"),
        );
        let mut quantity_panels: Vec<Panel> = ["number density (1/d_L)", "T_h (m_L g d_L)", "T_v (m_L g d_L)"]
            .iter()
            .map(|x| Panel {
                title: caption.into(),
                x_label: (*x).into(),
                y_label: "height (d_L)".into(),
                h_lines: vec![com_l, com_s],
                ..Panel::default()
            })
            .collect();
        for (k, species) in ["large", "small"].into_iter().enumerate() {
            let (n, _) = vector_stats(&r, &format!("{obs}/density_{species}"))?;
            let (th, _) = vector_stats(&r, &format!("{obs}/temperature_horizontal_{species}"))?;
            let (tv, _) = vector_stats(&r, &format!("{obs}/temperature_vertical_{species}"))?;
            let marker = if k == 0 { Marker::Triangle } else { Marker::Circle };
            for (p, (vals, name, units, desc)) in quantity_panels.iter_mut().zip([
                (&n, "density", "1/d_L", "mean number per d_L of height"),
                (&th, "temperature_horizontal", "m_L g d_L", "horizontal granular temperature"),
                (&tv, "temperature_vertical", "m_L g d_L", "vertical granular temperature"),
            ]) {
                let v = vals[..top].to_vec();
                p.series.push(Series::new(species, v.clone(), h.clone(), k + 1, marker, k == 0).points_only());
                let a = Dataset::vector(
                    &format!("{prefix}/{name}_{species}"),
                    units,
                    &format!("{desc} of the {species} particles, mean over runs"),
                    v,
                );
                arrays.push(if name == "density" {
                    a
                } else {
                    a.missing("NaN where the species has on average fewer than 1 particle per d_L of height")
                });
            }
        }
        panels.extend(quantity_panels);
    }
    let mut out = FigureOutput::new(Plot::Panels {
        title: "Fig. 9: density and granular temperature, periodic boundaries (dotted: centres of mass)".into(),
        columns: 3,
        panels,
    });
    out.arrays = arrays;
    Ok(out)
}

pub(crate) const FIG09: Figure = Figure {
    id: "fig09_gran_temp",
    paper: "Fig. 9",
    label: "fig:gran_temp",
    content: "n(z), T_h(z), T_v(z) per species, periodic: 80 Hz A 0.33 d_L; 15 Hz A 3.25 d_L (upper turning point); centres of mass",
    runs: fig09_runs,
    assemble: fig09,
};

// ---- Table II -----------------------------------------------------------------------------

/// The paper's Table II: d_L/d_S, Barrat–Trizac, MD and its error.
pub const TABLE2_PAPER: [(f64, f64, f64, f64); 3] =
    [(1.5, 1.51, 1.3, 0.1), (2.0, 2.62, 2.9, 0.6), (3.0, 9.11, 8.9, 3.8)];

fn tab2_samples() -> [(f64, SampleId); 3] {
    [(1.5, SampleId::TypicalRatio15), (2.0, SampleId::Typical), (3.0, SampleId::TypicalRatio3)]
}

fn tab2_runs(q: Quality) -> Vec<RunSpec> {
    tab2_samples()
        .iter()
        .flat_map(|&(_, s)| point_gamma(q, s, Lateral::Periodic, 15.0, super::segregation::GAMMA_LARGE_A))
        .collect()
}

fn tab2(ctx: &Context<'_>) -> Result<FigureOutput> {
    let q = ctx.quality;
    let mut x = Vec::new();
    let mut bt = Vec::new();
    let (mut h, mut h_sd, mut v, mut v_sd) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut h_cycle, mut h_pooled, mut v_pooled, mut hp) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (ratio, sample) in tab2_samples() {
        let c = sample.composition()?;
        let e = sample.config()?.collisions.e_normal;
        let mixture = BinaryMixture::same_material(c.diameter_ratio, e, c.n_large as f64, c.n_small as f64);
        bt.push(barrat_trizac_temperature_ratio(&mixture).map_err(|e| crate::Error::Observer(e.to_string()))?);
        x.push(ratio);
        let r = ctx.results(&point_gamma(q, sample, Lateral::Periodic, 15.0, super::segregation::GAMMA_LARGE_A))?;
        let (m, s) = scalar_stats(&r, "phase_profiles/temperature_ratio_horizontal_mean")?;
        h.push(m);
        h_sd.push(s);
        h_cycle.push(scalar_stats(&r, "phase_profiles/temperature_ratio_horizontal_spread")?.0);
        let (m, s) = scalar_stats(&r, "phase_profiles/temperature_ratio_vertical_mean")?;
        v.push(m);
        v_sd.push(s);
        h_pooled.push(scalar_stats(&r, "phase_profiles/temperature_ratio_horizontal_pooled")?.0);
        v_pooled.push(scalar_stats(&r, "phase_profiles/temperature_ratio_vertical_pooled")?.0);
        hp.push(scalar_stats(&r, "profiles_phase/temperature_ratio_horizontal")?.0);
    }
    let paper_bt: Vec<f64> = TABLE2_PAPER.iter().map(|r| r.1).collect();
    let paper_md: Vec<f64> = TABLE2_PAPER.iter().map(|r| r.2).collect();
    let paper_err: Vec<f64> = TABLE2_PAPER.iter().map(|r| r.3).collect();
    let ratio_missing = "NaN where no height bin holds both species (no sample); std: NaN with fewer than two runs";
    let panel = Panel {
        title: "15 Hz, A = 3.25 d_L, periodic, 1 layer each".into(),
        x_label: "d_L / d_S".into(),
        y_label: "T_L / T_S (Eq. 6)".into(),
        y_log: true,
        series: vec![
            Series::new("Barrat–Trizac (our counts)", x.clone(), bt.clone(), 0, Marker::Square, false),
            Series::new("MD, horizontal (ours)", x.clone(), h.clone(), 1, Marker::Circle, true)
                .with_err(h_sd.clone())
                .points_only(),
            Series::new("MD, paper", x.clone(), paper_md.clone(), 2, Marker::Triangle, false)
                .with_err(paper_err.clone())
                .points_only(),
        ],
        ..Panel::default()
    };
    let mut out = FigureOutput::new(Plot::Panels {
        title: "Table II: temperature ratio, simulation vs Barrat–Trizac".into(),
        columns: 1,
        panels: vec![panel],
    });
    out.arrays = vec![
        Dataset::vector("diameter_ratio", "1", "d_L/d_S", x),
        Dataset::vector("barrat_trizac", "1", "Barrat & Trizac 2002 for our samples' counts, e = 0.78, dilute", bt),
        Dataset::vector("barrat_trizac_paper", "1", "Barrat & Trizac as printed in Table II", paper_bt),
        Dataset::vector("md_horizontal", "1", "our T_L/T_S: Eq. 6 with horizontal temperatures in each of 20 phase bins, averaged over the cycle (§V D); mean over runs", h).missing(ratio_missing),
        Dataset::vector("md_horizontal_std", "1", "spread over runs", h_sd).missing(ratio_missing),
        Dataset::vector("md_horizontal_cycle_spread", "1", "standard deviation of the horizontal Eq. 6 over the phase bins (the paper's ± is of this kind); mean over runs", h_cycle).missing(ratio_missing),
        Dataset::vector("md_horizontal_pooled", "1", "Eq. 6 of the horizontal profiles pooled over all phases; mean over runs", h_pooled).missing(ratio_missing),
        Dataset::vector("md_vertical", "1", "our T_L/T_S from the vertical temperatures, phase bins averaged over the cycle", v).missing(ratio_missing),
        Dataset::vector("md_vertical_std", "1", "spread over runs", v_sd).missing(ratio_missing),
        Dataset::vector("md_vertical_pooled", "1", "Eq. 6 of the vertical profiles pooled over all phases", v_pooled).missing(ratio_missing),
        Dataset::vector("md_horizontal_phase90", "1", "our T_L/T_S, horizontal, at plate phase 90° only", hp).missing(ratio_missing),
        Dataset::vector("md_paper", "1", "the paper's MD values of Table II", paper_md),
        Dataset::vector("md_paper_err", "1", "the paper's errors of those values", paper_err),
    ];
    out.attr_f64("frequency_hz", 15.0);
    out.attr_f64("gamma", super::segregation::GAMMA_LARGE_A);
    Ok(out)
}

pub(crate) const TAB2: Figure = Figure {
    id: "tab2_temp_ratio",
    paper: "Table II",
    label: "tab:temp_ratio",
    content: "T_L/T_S (1 layer each, 15 Hz, A 3.25 d_L, periodic, horizontal T, Eq. 6) vs Barrat–Trizac, ratios 1.5, 2, 3",
    runs: tab2_runs,
    assemble: tab2,
};

// ---- Fig. 14 ------------------------------------------------------------------------------

fn fig14_amplitudes(q: Quality) -> &'static [f64] {
    match q {
        Quality::Smoke => &[0.07, 0.33],
        Quality::Quick => &[0.07, 0.15, 0.33],
        Quality::Paper => &[0.07, 0.1, 0.15, 0.22, 0.33],
    }
}

fn fig14_point(q: Quality, a: f64) -> Vec<RunSpec> {
    point(q, SampleId::VolumeRatio15, Lateral::Periodic, 80.0, Amplitude::DLarge(a))
        .into_iter()
        .map(RunSpec::with_msd)
        .collect()
}

fn fig14_runs(q: Quality) -> Vec<RunSpec> {
    fig14_amplitudes(q).iter().flat_map(|&a| fig14_point(q, a)).collect()
}

fn fig14(ctx: &Context<'_>) -> Result<FigureOutput> {
    let q = ctx.quality;
    let mut s = Vec::new();
    let mut arrays = Vec::new();
    let missing = "NaN at lags without samples";
    for (k, &a) in fig14_amplitudes(q).iter().enumerate() {
        let r = ctx.results(&fig14_point(q, a))?;
        let (lag, _) = vector_stats(&r, "msd/lag_time")?;
        let prefix = format!("a{a}");
        arrays.push(Dataset::vector(&format!("{prefix}/lag_time"), "s", "lag time", lag.clone()).missing(missing));
        for (species, filled, marker) in [("large", true, Marker::Triangle), ("small", false, Marker::Circle)] {
            let (m, _) = vector_stats(&r, &format!("msd/msd_total_{species}"))?;
            let (mh, _) = vector_stats(&r, &format!("msd/msd_horizontal_{species}"))?;
            s.push(Series::new(&format!("A {a} d_L {species}"), lag.clone(), m.clone(), k, marker, filled));
            arrays.push(
                Dataset::vector(
                    &format!("{prefix}/msd_total_{species}"),
                    "d_L^2",
                    &format!("<|Δr|²> of the {species} particles, unwrapped, mean over runs"),
                    m,
                )
                .missing(missing),
            );
            arrays.push(
                Dataset::vector(
                    &format!("{prefix}/msd_horizontal_{species}"),
                    "d_L^2",
                    &format!("<Δx² + Δy²> of the {species} particles"),
                    mh,
                )
                .missing(missing),
            );
        }
    }
    let panel = Panel {
        title: "80 Hz, periodic, d_L/d_S = 2, 2 layers, V_L/V_S = 1.5".into(),
        x_label: "lag time (s)".into(),
        y_label: "MSD (d_L²)".into(),
        x_log: true,
        y_log: true,
        series: s,
        ..Panel::default()
    };
    let mut out = FigureOutput::new(Plot::Panels {
        title: "Fig. 14: mean-square displacement".into(),
        columns: 1,
        panels: vec![panel],
    });
    out.arrays = arrays;
    out.attr_f64("frequency_hz", 80.0);
    Ok(out)
}

pub(crate) const FIG14: Figure = Figure {
    id: "fig14_msd",
    paper: "Fig. 14",
    label: "fig:msd",
    content: "MSD of large and small vs lag time, periodic, ratio 2, 2 layers, V_L/V_S 1.5, 80 Hz, A down to 0.07 d_L",
    runs: fig14_runs,
    assemble: fig14,
};
