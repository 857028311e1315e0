//! Primitives of motion: the closed-form and bracketed root finders that turn free flight under
//! gravity into event times (DynamO keeps these in `dynamics/`, apart from the rules that use them).
//!
//! Every function returns the time *from now* (τ ≥ 0) of the first event, or `None` when there is
//! none. None of them knows about particles, cells or the scheduler.

mod roots;
mod sinusoid;

pub use roots::{linear_exit, pair_time, pair_time_or_inf, parabola_exit_down, parabola_exit_up};
pub use sinusoid::{Gap, PhaseCache, SinusoidGap, first_contact, first_contact_from};
