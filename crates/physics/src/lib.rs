//! granseg-physics: an event-driven engine of rough inelastic spheres under gravity, shaken by a
//! sinusoidal plate, in a tube with frictional side walls or periodic lateral boundaries.
//!
//! The key design choice is *one pending event per particle* with lazy invalidation: every
//! particle keeps only its earliest event in a fixed-size calendar queue, a pair event records
//! its partner's collision counter, and a popped event whose partner has collided since is simply
//! re-predicted. Together with delayed states (a particle is advanced only when it takes part in
//! an event) and a cell list with cell-crossing events, the work per event is local and nothing
//! is allocated in the event loop.
//!
//! Layers, bottom up (each module uses only those before it): [`species`], [`boundary`],
//! [`stage`] and [`event`] (plain enums and counts); [`dynamics`] (root finders) and
//! [`collision`] (the Walton rule), pure primitives; [`error`]; [`permutation`]; [`queue`] (the event calendar);
//! [`observer`] (read-only views of the state); [`engine`], which schedules and applies the
//! primitives; [`config`], a TOML text checked into an engine [`Setup`] and stages; [`init`], the
//! starting state; [`run`], which drives stages and observers. The crate does no I/O.
#![deny(missing_docs)]

pub mod boundary;
pub mod collision;
pub mod config;
pub mod dynamics;
pub mod engine;
pub mod error;
pub mod event;
pub mod init;
pub mod observer;
pub mod permutation;
pub mod queue;
pub mod run;
pub mod species;
pub mod stage;

pub use boundary::Lateral;
pub use config::{RunConfig, Validated};
pub use engine::{Drive, Engine, ParticleInit, Setup};
pub use error::{ConfigError, EngineError};
pub use event::{EventCounts, EventKind};
pub use observer::{ContainerView, Observer, PlateView, Sampling, StateView};
pub use run::{CheckpointSink, NoCheckpoints, Progress, RunCheckpoint, RunError, RunOutput, run};
pub use species::Species;
