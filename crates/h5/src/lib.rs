//! The only crate of granseg that links HDF5.
#![deny(missing_docs)]
