//! `Plan`: the de-duplicated set of runs a selection of figures needs, each with its key and
//! config text, in a stable order (sorted by key), and optionally how they are packed into batch
//! tasks. Written as a plan file for a cluster (TOML: `quality`, `items`, `[[run]]` tables of
//! `key`, `label` and `config`, `[[task]]` tables of `runs` and `estimated_s`): a node needs only
//! the `granseg` binary and this file.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::figure::Figure;
use crate::quality::Quality;
use crate::spec::{RunSpec, key_of};

/// One run of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanEntry {
    /// The key ([`key_of`] the config).
    pub key: String,
    /// A readable label (sample, boundary, drive, replicate).
    pub label: String,
    /// The full run config.
    pub config: String,
}

/// One batch task: runs of the plan that one process runs one after the other.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanTask {
    /// Indices into [`Plan::runs`].
    pub runs: Vec<usize>,
    /// Estimated wall time of all its runs on one core, in s.
    pub estimated_s: f64,
}

/// The runs of a selection of figures.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// Quality preset the plan was made for.
    pub quality: String,
    /// Ids of the items (figures and tables) the plan is for.
    pub items: Vec<String>,
    /// Runs, sorted by key, each once.
    #[serde(rename = "run")]
    pub runs: Vec<PlanEntry>,
    /// The runs packed into batch tasks (empty until a submission packs them).
    #[serde(rename = "task", default, skip_serializing_if = "Vec::is_empty")]
    pub tasks: Vec<PlanTask>,
}

impl Plan {
    /// The plan of `figures` at `quality`.
    pub fn new(figures: &[&Figure], quality: Quality) -> Result<Plan> {
        let mut runs = BTreeMap::new();
        for f in figures {
            for spec in (f.runs)(quality) {
                let entry = entry(&spec)?;
                runs.entry(entry.key.clone()).or_insert(entry);
            }
        }
        Ok(Plan {
            quality: quality.name().to_owned(),
            items: figures.iter().map(|f| f.id.to_owned()).collect(),
            runs: runs.into_values().collect(),
            tasks: Vec::new(),
        })
    }

    /// The plan as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a plan serialises")
    }

    /// Read a plan file's text; checks every key against its config.
    pub fn from_toml(text: &str) -> Result<Plan> {
        let plan: Plan = toml::from_str(text).map_err(|e| Error::Plan(e.to_string().trim().to_owned()))?;
        for r in &plan.runs {
            if key_of(&r.config) != r.key {
                return Err(Error::Plan(format!("run {}: the key does not match its config", r.key)));
            }
        }
        let mut seen = vec![false; plan.runs.len()];
        for (k, t) in plan.tasks.iter().enumerate() {
            for &i in &t.runs {
                if i >= plan.runs.len() {
                    return Err(Error::Plan(format!(
                        "task {k}: run index {i} is out of range (the plan has {} runs)",
                        plan.runs.len()
                    )));
                }
                if std::mem::replace(&mut seen[i], true) {
                    return Err(Error::Plan(format!("task {k}: run {i} is in more than one task")));
                }
            }
        }
        Ok(plan)
    }
}

/// The plan entry of one spec.
pub fn entry(spec: &RunSpec) -> Result<PlanEntry> {
    let config = spec.config_toml()?;
    Ok(PlanEntry { key: key_of(&config), label: spec.label(), config })
}
