//! Table I: the mechanisms of Sec. III, with the model numbers of Hong et al. (ε_vf, ε_cond) for
//! every sample of the paper. No runs.

use granseg_observables::theory::{SegregationPrediction, epsilon_cond, epsilon_vf, hong_prediction};

use granseg_observables::Dataset;

use crate::error::{Error, Result};
use crate::figure::{Context, Figure};
use crate::output::FigureOutput;
use crate::plot::Plot;
use crate::quality::Quality;
use crate::samples::SampleId;
use crate::spec::RunSpec;

/// The paper's Table I: mechanism, effect, and the trend with increasing d_L/d_S, V_L/V_S, h_total.
pub const MECHANISMS: [[&str; 5]; 9] = [
    ["void filling", "BNE", "+", "-", "0"],
    ["static compressive force", "RBNE", "+", "?", "?"],
    ["convection", "BNE", "+", "-", "-"],
    ["convection", "mixing", "-", "+", "-"],
    ["condensation", "BNE", "-", "-", "0"],
    ["condensation", "RBNE", "+", "+", "0"],
    ["thermal diffusion", "?", "?", "?", "?"],
    ["non-equipartition (Brey et al.)", "RBNE", "+", "?", "0"],
    ["non-equipartition (Trujillo et al.)", "BNE", "+", "-", "0"],
];

fn tab1_runs(_: Quality) -> Vec<RunSpec> {
    Vec::new()
}

fn tab1(_: &Context<'_>) -> Result<FigureOutput> {
    let theory = |e: granseg_observables::Error| Error::Observer(e.to_string());
    let (mut ratio, mut volume, mut vf, mut cond, mut pred) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut rows = Vec::new();
    for s in SampleId::ALL {
        let c = s.composition()?;
        // Same brass for both species: ρ_L/ρ_S = 1; h_L/h_S = V_L/V_S at constant width.
        let e_cond = epsilon_cond(c.diameter_ratio, 1.0, c.volume_ratio).map_err(theory)?;
        let e_vf = epsilon_vf(c.diameter_ratio).map_err(theory)?;
        let (code, word) = match hong_prediction(e_cond, e_vf) {
            SegregationPrediction::BrazilNut => (1.0, "BNE"),
            SegregationPrediction::ReverseBrazilNut => (-1.0, "RBNE"),
            SegregationPrediction::Boundary => (0.0, "boundary"),
        };
        ratio.push(c.diameter_ratio);
        volume.push(c.volume_ratio);
        vf.push(e_vf);
        cond.push(e_cond);
        pred.push(code);
        rows.push(vec![
            s.file().trim_end_matches(".toml").to_owned(),
            format!("{:.2}", c.diameter_ratio),
            format!("{:.3}", c.volume_ratio),
            format!("{e_vf:.2}"),
            format!("{e_cond:.2}"),
            word.to_owned(),
        ]);
    }
    rows.push(vec![String::new(); 6]);
    rows.push(
        ["mechanism", "effect", "incr. d_L/d_S", "incr. V_L/V_S", "incr. h_total", ""]
            .iter()
            .map(|s| (*s).to_owned())
            .collect(),
    );
    for m in MECHANISMS {
        let mut r: Vec<String> = m.iter().map(|s| (*s).to_owned()).collect();
        r.push(String::new());
        rows.push(r);
    }
    let header = ["sample", "d_L/d_S", "V_L/V_S", "ε_vf (Eq. 4)", "ε_cond (Eq. 2)", "Hong et al."]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    let mut out = FigureOutput::new(Plot::Table {
        title: "Table I: mechanisms, and the model of Hong et al. for each sample".into(),
        header,
        rows,
    });
    out.arrays = vec![
        Dataset::vector("diameter_ratio", "1", "d_L/d_S of each sample (order: attribute `samples`)", ratio),
        Dataset::vector("volume_ratio", "1", "V_L/V_S of each sample", volume),
        Dataset::vector("epsilon_vf", "1", "ε_vf = (d_L/d_S)³, Eq. 4", vf),
        Dataset::vector("epsilon_cond", "1", "ε_cond = (d_L/d_S)³ (ρ_L/ρ_S)(h_L/h_S), Eq. 2, same material", cond),
        Dataset::vector(
            "hong_prediction",
            "1",
            "1 = BNE (void filling wins), -1 = RBNE (condensation wins), 0 = on the boundary",
            pred,
        ),
    ];
    out.attr_str("samples", &SampleId::ALL.iter().map(|s| s.file()).collect::<Vec<_>>().join(","));
    out.attr_str("mechanisms", &MECHANISMS.iter().map(|m| m.join(" | ")).collect::<Vec<_>>().join("\n"));
    out.attr_str("mechanism_columns", "mechanism | effect | incr. d_L/d_S | incr. V_L/V_S | incr. h_total");
    Ok(out)
}

pub(crate) const TAB1: Figure = Figure {
    id: "tab1_mechanisms",
    paper: "Table I",
    label: "tab:mechanism",
    content: "the mechanism table with the model numbers of Sec. III (ε_vf, ε_cond) for each sample",
    runs: tab1_runs,
    assemble: tab1,
};
