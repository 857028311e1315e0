//! `Plan`: the de-duplicated set of runs a selection of figures needs, each with its key and
//! config text, in a stable order (sorted by key). Written as a plan file for a cluster
//! (TOML: `[[run]]` tables of `key` and `config`).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::quality::Quality;
use crate::registry::Figure;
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

/// The runs of a selection of figures.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Plan {
    /// Quality preset the plan was made for.
    pub quality: String,
    /// Runs, sorted by key, each once.
    #[serde(rename = "run")]
    pub runs: Vec<PlanEntry>,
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
        Ok(Plan { quality: quality.name().to_owned(), runs: runs.into_values().collect() })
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
        Ok(plan)
    }
}

/// The plan entry of one spec.
pub fn entry(spec: &RunSpec) -> Result<PlanEntry> {
    let config = spec.config_toml()?;
    Ok(PlanEntry { key: key_of(&config), label: spec.label(), config })
}
