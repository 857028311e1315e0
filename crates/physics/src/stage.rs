//! What a stage of the protocol does ([`StageKind`]): a plain enum below the config, which
//! defines stages, and the observers, which are told when one ends.

use serde::{Deserialize, Serialize};

/// What a stage does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StageKind {
    /// Shake at (f, Γ or A) for a number of cycles or seconds.
    #[default]
    Shake,
    /// Stop the plate and let the bed come to rest (the TC model is switched on, see
    /// docs/physics.md); ends when the kinetic energy falls below the threshold.
    Stop,
}
