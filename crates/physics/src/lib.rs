//! granseg-physics: an event-driven engine of rough inelastic spheres under gravity, shaken by a
//! sinusoidal plate, in a tube with frictional side walls or periodic lateral boundaries.
#![deny(missing_docs)]

pub mod observer;
pub mod species;

pub use observer::{ContainerView, Observer, PlateView, Sampling, StateView};
pub use species::Species;
