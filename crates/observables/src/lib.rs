//! Observables of a shaken binary granular mixture and the kinetic-theory predictions they are
//! compared with (filled by issue 3).
#![deny(missing_docs)]
