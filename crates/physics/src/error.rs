//! The typed errors of the physics crate: invalid configurations and violated engine invariants.

use crate::event::EventKind;

/// A violated invariant or an impossible setup of the engine; each carries its full context.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// The setup cannot be simulated.
    #[error("invalid engine setup: {what}")]
    Setup {
        /// What is wrong.
        what: String,
    },
    /// Two particles (or a particle and a boundary) overlap beyond the tolerance.
    #[error(
        "overlap at t = {time} s: particle {particle} with {} by {relative_overlap:e} of the contact distance (after a {} event)",
        partner.map_or("a boundary".to_string(), |j| format!("particle {j}")),
        last_event.name()
    )]
    Overlap {
        /// Simulation time, in s.
        time: f64,
        /// The particle found overlapping.
        particle: usize,
        /// The other particle, or `None` for a wall, the plate or the lid.
        partner: Option<usize>,
        /// Overlap relative to the contact distance (or diameter, for a boundary).
        relative_overlap: f64,
        /// Kind of the event just processed.
        last_event: EventKind,
    },
    /// An event time that is not finite or lies in the past.
    #[error("event of particle {particle} at t = {event_time} s is before the current time {time} s or not finite")]
    NonFiniteTime {
        /// Simulation time, in s.
        time: f64,
        /// The particle whose event it is.
        particle: usize,
        /// The offending event time, in s.
        event_time: f64,
    },
    /// The simulation processes events without advancing in time (inelastic collapse).
    #[error("no progress at t = {time} s: {events} events without time advancing; last: particle {particle}, {} event", kind.name())]
    Stalled {
        /// Simulation time, in s.
        time: f64,
        /// Events processed without progress.
        events: u64,
        /// Particle of the last event.
        particle: usize,
        /// Kind of the last event.
        kind: EventKind,
    },
}

/// An invalid value in a run configuration: names the field, the value and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The TOML could not be parsed or has an unknown or missing field.
    #[error("{0}")]
    Parse(String),
    /// A value outside its allowed range.
    #[error("{field} = {value}: {allowed}")]
    OutOfRange {
        /// Dotted path of the field, e.g. `stage[2].gamma`.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// Fields that exclude each other, or a required choice not made.
    #[error("{field}: {problem}")]
    Conflict {
        /// Dotted path of the field or table.
        field: String,
        /// What is wrong.
        problem: String,
    },
    /// The sample does not fit the container.
    #[error("sample does not fit: {what}")]
    DoesNotFit {
        /// Why.
        what: String,
    },
}
