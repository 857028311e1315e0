//! The crate's typed error: every variant names the file and the object (or attribute) involved.

use std::path::PathBuf;

/// Everything that can go wrong while writing or reading a granseg HDF5 file.
///
/// `file` is always the path the caller asked for (the final path of an [`crate::H5Writer`], not
/// its temporary file). `object` is the absolute path of the object inside the file (`/` for the
/// root group); an attribute is written `/path@name`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The HDF5 library refused an operation.
    #[error("{}: {object}: {action}: {source}", .file.display())]
    Hdf5 {
        /// File being written or read.
        file: PathBuf,
        /// Object (or `object@attribute`) the operation was about.
        object: String,
        /// What was being done, e.g. "create dataset".
        action: &'static str,
        /// The library's own error.
        #[source]
        source: hdf5::Error,
    },
    /// A file-system operation (sync, rename, remove) failed.
    #[error("{}: {action}: {source}", .file.display())]
    Io {
        /// File being written or read.
        file: PathBuf,
        /// What was being done, e.g. "rename temporary file onto target".
        action: &'static str,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A dataset or attribute of that name exists already (writers never overwrite).
    #[error("{}: {object} already exists", .file.display())]
    AlreadyExists {
        /// File being written.
        file: PathBuf,
        /// The existing object or `object@attribute`.
        object: String,
    },
    /// The object or attribute does not exist.
    #[error("{}: {object} not found", .file.display())]
    NotFound {
        /// File being read.
        file: PathBuf,
        /// The missing object or `object@attribute`.
        object: String,
    },
    /// The object exists but is of another kind (a group where a dataset was expected, …).
    #[error("{}: {object} is a {found}, expected a {expected}", .file.display())]
    WrongKind {
        /// File being read or written.
        file: PathBuf,
        /// The object.
        object: String,
        /// What the caller needed.
        expected: &'static str,
        /// What the file holds.
        found: &'static str,
    },
    /// A group, dataset or attribute name that this crate does not accept.
    #[error("{}: invalid name {name:?} in {parent}: {reason}", .file.display())]
    InvalidName {
        /// File being written or read.
        file: PathBuf,
        /// Group (or object, for attributes) the name was looked up in.
        parent: String,
        /// The rejected name.
        name: String,
        /// Why it was rejected.
        reason: &'static str,
    },
    /// A dataset was given an empty `units` string.
    #[error(
        "{}: {object}: units must not be empty (use \"1\" for a dimensionless quantity)",
        .file.display()
    )]
    EmptyUnits {
        /// File being written.
        file: PathBuf,
        /// The dataset.
        object: String,
    },
    /// Flat data whose length does not equal the product of the shape.
    #[error("{}: {object}: {len} values do not fill shape {shape:?}", .file.display())]
    ShapeMismatch {
        /// File being written.
        file: PathBuf,
        /// The dataset.
        object: String,
        /// Number of values given.
        len: usize,
        /// Shape asked for.
        shape: Vec<usize>,
    },
    /// A string value HDF5 cannot store (it contains a NUL byte).
    #[error("{}: {object}: string contains a NUL byte at position {position}", .file.display())]
    NulInString {
        /// File being written.
        file: PathBuf,
        /// The `object@attribute`.
        object: String,
        /// Byte offset of the first NUL.
        position: usize,
    },
    /// A dataset or attribute read with another type than the one it is stored with.
    #[error("{}: {object}: stored as {found}, read as {expected}", .file.display())]
    TypeMismatch {
        /// File being read.
        file: PathBuf,
        /// The dataset or `object@attribute`.
        object: String,
        /// The type the caller asked for.
        expected: String,
        /// The type stored in the file.
        found: String,
    },
    /// A file whose layout (root attribute `format`) this version cannot read.
    #[error("{}: layout {found:?} (root attribute `format`) is not one this granseg reads ({supported})", .file.display())]
    UnsupportedFormat {
        /// File being read.
        file: PathBuf,
        /// The `format` found (empty if the file has none).
        found: String,
        /// The layouts this version reads, comma-separated.
        supported: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
