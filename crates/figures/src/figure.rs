//! A figure of the paper as the crate defines it: what it needs ([`Figure`]), what its assembly
//! sees ([`Context`]), and [`assemble`], which turns the results of its runs into its output.
//! The definitions themselves are in `items`; `registry` lists them.

use std::collections::BTreeMap;

use crate::error::{Error, Result};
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
