//! The lateral boundary of the container, one type for the config (`container.lateral`) and the
//! engine (`Setup::boundary`).

use serde::{Deserialize, Serialize};

/// Lateral boundary of the container, as written in the config (`"walls"`, `"periodic"`,
/// `"periodic_box"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Lateral {
    /// Four frictional side walls that move vertically with the container.
    Walls,
    /// x and y periodic (no side walls); plate and lid as for walls.
    Periodic,
    /// Fully periodic cube: no gravity, no plate, no lid (validation); `width_mm` is its side.
    PeriodicBox,
}
