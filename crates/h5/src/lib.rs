//! The only crate of granseg that links HDF5: an atomic writer, a checked reader, typed errors.
//!
//! # Design
//!
//! **Only this crate links libhdf5.** HDF5 is a C library with global state, its own error
//! stack and a build that depends on the system (pkg-config, version 1.10 on Debian). Keeping it
//! behind one crate means the physics, observables and imaging crates build and test without it,
//! the file layout is decided in one place (`docs/hdf5-layout.md` describes it), and a change of
//! binding or library version touches nothing else. The public API speaks plain Rust: slices,
//! `ndarray` arrays, `&str`, numbers; no HDF5 type appears in it except as the `source` of an
//! [`Error`].
//!
//! **Writes are atomic.** Runs are long and the figure runner resumes from files on disk: a file
//! that exists under its final name must be complete. [`H5Writer`] writes into a temporary file in
//! the same directory and renames it onto the target in [`H5Writer::finish`]; dropping the writer
//! without finishing removes the temporary file. So an interrupted run leaves no file that looks
//! finished, and "the file exists" can serve as "the run is done".
//!
//! **Files are self-describing and plain.** Every dataset carries a `units` attribute (the
//! writer refuses a dataset without one) and may carry a `description`; strings are
//! variable-length UTF-8 so h5py returns `str`; numbers are `float64`, `int64`, `uint64` and the
//! integer types of [`Element`], which numpy reads natively.
//!
//! **Output is deterministic.** HDF5 time stamps are switched off for the file, every group and
//! every dataset, so the same calls produce the same bytes (the tests check it bitwise).
//!
//! ```no_run
//! # fn main() -> Result<(), granseg_h5::Error> {
//! use granseg_h5::{H5Reader, H5Writer};
//! let w = H5Writer::create("fig.h5")?;
//! w.root().attr_str("figure", "fig06_amplitude")?;
//! let g = w.group("curves/f15")?;
//! g.dataset("amplitude", &[0.5, 1.0, 2.0][..], "d_L")?.describe("plate amplitude A / d_L")?;
//! g.dataset("p", &[0.1, 0.4, 0.9][..], "1")?;
//! drop(g);
//! w.finish()?;
//!
//! let r = H5Reader::open("fig.h5")?;
//! assert_eq!(r.read_vec::<f64>("curves/f15/p")?, vec![0.1, 0.4, 0.9]);
//! assert_eq!(r.units("curves/f15/amplitude")?, "d_L");
//! # Ok(()) }
//! ```
#![deny(missing_docs)]

mod checkpoint;
mod element;
mod error;
mod names;
mod reader;
mod run_file;
mod writer;

pub use checkpoint::{CHECKPOINT_FORMAT, read_checkpoint, write_checkpoint};
pub use element::Element;
pub use error::{Error, Result};
pub use reader::{H5Reader, ObjectKind};
pub use run_file::{Provenance, RUN_FORMAT, RUN_FORMAT_V1, read_stage_log, write_dataset, write_run_file};
pub use writer::{DatasetWriter, GroupWriter, H5Writer};
