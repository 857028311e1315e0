//! The registry: one [`Figure`] per figure and table of the paper, in the paper's order.

use std::collections::BTreeMap;

use crate::error::{Error, Result};
use crate::items;
use crate::output::FigureOutput;
use crate::quality::Quality;
use crate::result::RunResult;
use crate::spec::RunSpec;

/// One figure or table of the paper.
#[derive(Debug)]
pub struct Figure {
    /// Id, e.g. `fig06_amplitude` (file names `ID.h5`, `ID.png`).
    pub id: &'static str,
    /// The paper's figure, e.g. `Fig. 6`.
    pub paper: &'static str,
    /// The label in the paper's source, e.g. `fig:amplitude`.
    pub label: &'static str,
    /// What it shows.
    pub content: &'static str,
    /// The runs it needs at a preset.
    pub runs: fn(Quality) -> Vec<RunSpec>,
    /// Reduce the results of its runs to datasets and a plot.
    pub assemble: fn(&Context<'_>) -> Result<FigureOutput>,
}

/// What a figure's assembly sees: the preset and the results of the runs, by key.
#[derive(Debug)]
pub struct Context<'a> {
    /// The figure being assembled.
    pub figure: &'a Figure,
    /// The preset.
    pub quality: Quality,
    /// Results by run key.
    pub results: &'a BTreeMap<String, RunResult>,
}

impl Context<'_> {
    /// The result of the run `spec`.
    pub fn result(&self, spec: &RunSpec) -> Result<&RunResult> {
        let key = spec.key()?;
        self.results.get(&key).ok_or_else(|| Error::MissingRun { figure: self.figure.id.to_owned(), key })
    }

    /// The results of several runs.
    pub fn results(&self, specs: &[RunSpec]) -> Result<Vec<&RunResult>> {
        specs.iter().map(|s| self.result(s)).collect()
    }
}

/// Assemble `figure` from `results` (which must hold every run of `(figure.runs)(quality)`).
pub fn assemble(figure: &Figure, quality: Quality, results: &BTreeMap<String, RunResult>) -> Result<FigureOutput> {
    let ctx = Context { figure, quality, results };
    let mut out = (figure.assemble)(&ctx)?;
    out.attrs.insert(0, ("figure".into(), crate::Attr::Str(figure.id.into())));
    out.attrs.insert(
        1,
        (
            "paper".into(),
            crate::Attr::Str(format!("Schröter et al., PRE 74, 011307 (2006), {} ({})", figure.paper, figure.label)),
        ),
    );
    out.attrs.insert(2, ("quality".into(), crate::Attr::Str(quality.name().into())));
    out.attrs.insert(3, ("runs_per_point".into(), crate::Attr::I64(i64::from(quality.preset().runs_per_point))));
    Ok(out)
}

/// Every figure and table of the paper, in order.
pub fn all() -> &'static [Figure] {
    items::FIGURES
}

/// The figure with this id.
pub fn find(id: &str) -> Result<&'static Figure> {
    all().iter().find(|f| f.id == id).ok_or_else(|| Error::UnknownFigure(id.to_owned()))
}

/// The figures with these ids (surrounding spaces ignored), or every figure for none.
pub fn select(ids: &[String]) -> Result<Vec<&'static Figure>> {
    if ids.is_empty() {
        return Ok(all().iter().collect());
    }
    ids.iter().map(|id| find(id.trim())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seventeen_items_with_distinct_ids_in_the_specs_order() {
        let ids: Vec<&str> = all().iter().map(|f| f.id).collect();
        assert_eq!(
            ids,
            [
                "fig01_setup",
                "fig02_high_speed",
                "fig03_repro",
                "fig04_relax",
                "fig05_driving",
                "fig06_amplitude",
                "fig07_convection_md",
                "fig08_conv_walls",
                "fig09_gran_temp",
                "fig10_diameter_ratio",
                "fig11_dr_md",
                "tab2_temp_ratio",
                "fig12_dr_conv",
                "fig13_volume_ratio",
                "fig14_msd",
                "fig15_layer_depth",
                "tab1_mechanisms"
            ]
        );
    }

    #[test]
    fn every_run_config_is_valid_at_every_preset() {
        for q in Quality::ALL {
            for f in all() {
                for spec in (f.runs)(q) {
                    spec.config().unwrap().validate().unwrap_or_else(|e| panic!("{} {}: {e}", f.id, spec.label()));
                }
            }
        }
    }

    #[test]
    fn runs_are_shared_between_figures() {
        let figs: Vec<&Figure> = all().iter().collect();
        let plan = crate::Plan::new(&figs, Quality::Smoke).unwrap();
        let total: usize = all().iter().map(|f| (f.runs)(Quality::Smoke).len()).sum();
        assert!(plan.runs.len() < total, "{} of {total}", plan.runs.len());
    }
}
