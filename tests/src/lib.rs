//! Cross-crate integration and literature checks; the tests live in `tests/tests/`.
//!
//! The library part is [`validation`]: the physics checks behind `cargo xtask validate`, kept
//! here so that `tests/tests/validation.rs` can run the quick set under `cargo test`. Each check
//! computes its expected value in code from the cited reference and its tolerance from the
//! measured statistical error, so the checks know nothing about how they are reported.
#![deny(missing_docs)]

pub mod validation;
