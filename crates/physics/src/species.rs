//! The two particle species of a binary mixture.

use serde::{Deserialize, Serialize};

/// Species of a particle: large (L) or small (S).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum Species {
    /// A large sphere (diameter d_L).
    Large = 0,
    /// A small sphere (diameter d_S).
    Small = 1,
}

impl Species {
    /// Index 0 for large, 1 for small (for per-species arrays).
    pub fn index(self) -> usize {
        self as usize
    }
}
