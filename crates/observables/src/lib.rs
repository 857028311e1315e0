//! Observables of a shaken binary granular mixture and the kinetic-theory predictions they are
//! compared with (Schröter et al., PRE 74, 011307 (2006), §IV–VI).
//!
//! # Design
//! Every observable is a streaming [`granseg_physics::Observer`]: it folds each synchronised
//! [`granseg_physics::StateView`] into running sums and keeps no trajectory, so memory does not
//! grow with run length (the MSD keeps a fixed, logarithmic set of past snapshots). Its
//! [`Sampling`](granseg_physics::Sampling) — a fixed plate phase or a fixed interval — is the
//! only difference between phase-resolved and phase-averaged results. Results come out as plain
//! [`Dataset`]s (name, units, shape, values; missing values NaN) so the HDF5 crate can write them
//! without knowing any observer. Observers can be attached from a run config through
//! [`ObserverSpec`]. The functions on single states ([`segregation_state`],
//! [`centres_of_mass_m`]) work on a final state as well as inside an observer.
//!
//! Heights are measured from `ContainerView::floor_m` (lowest plate position), temperatures
//! are per degree of freedom (see [`profiles`]) and reported in units of m_L g d_L.
#![deny(missing_docs)]

pub mod convection;
pub mod dataset;
pub mod error;
pub mod expansion;
pub mod flow;
pub mod frames;
pub mod msd;
pub mod owned;
pub mod phase;
pub mod profiles;
pub mod segregation;
pub mod spec;
mod state;
pub mod theory;

pub use convection::SidewallConvection;
pub use dataset::{Dataset, Datasets, Values};
pub use error::Error;
pub use flow::FlowField;
pub use frames::{FrameRecorder, RecordedFrame};
pub use msd::{Msd, MsdResult};
pub use owned::OwnedState;
pub use phase::{PhaseProfiles, PhaseRatio};
pub use profiles::{Component, ProfileResult, Profiles, WeightedRatio, weighted_temperature_ratio};
pub use segregation::{HeightRule, SegregationSeries, SegregationState, centres_of_mass_m, segregation_state};
pub use spec::{BuildContext, BuiltObserver, ObserverSpec};
