//! Kinetic-theory and phenomenological predictions the simulations are compared with:
//! Barrat & Trizac (2002) for T_L/T_S of a white-noise heated mixture, Brey, Ruiz-Montero &
//! Moreno (2005) for a single intruder, Hong, Quinn & Luding (2001) for ε_cond and ε_vf, and the
//! Γ ↔ A conversions of the drive.
//!
//! All functions work in any consistent units unless a name carries one; temperatures are
//! T = (m/3)⟨(v − ⟨v⟩)²⟩ (Schröter et al. 2006, Eq. 1), so only ratios appear.

pub mod barrat_trizac;
pub mod brey;
pub mod driving;
pub mod hong;
pub mod kinetic;
mod roots;

pub use barrat_trizac::{BinaryMixture, barrat_trizac_temperature_ratio};
pub use brey::{BreyIntruder, brey_intruder};
pub use driving::{amplitude_from_gamma_m, gamma_from_amplitude};
pub use hong::{SegregationPrediction, epsilon_cond, epsilon_vf, hong_boundary_height_ratio, hong_prediction};
