//! Cross-crate integration and literature checks; the tests live in `tests/tests/`.
