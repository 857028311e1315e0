//! The atomic writer: `H5Writer` (file), `GroupWriter` and `DatasetWriter`, and their attributes.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, Ordering};

use hdf5::types::VarLenUnicode;
use hdf5::{H5Type, Location};
use ndarray::{ArrayView, ArrayViewD, Dimension, IxDyn};

use crate::element::Element;
use crate::error::{Error, Result};
use crate::names;

/// Distinguishes the temporary files of several writers in one process.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes one HDF5 file atomically.
///
/// [`H5Writer::create`] opens a temporary file `NAME.<pid>-<n>.tmp` beside the target; everything
/// is written there. [`H5Writer::finish`] flushes and closes it (every object in it, whatever
/// handles are still alive), then syncs it to disk and renames it onto the target (replacing an older file of that name). Dropping the writer without `finish`
/// (an error, a panic, an interrupted run) closes and deletes the temporary file, so the target
/// path only ever holds a complete file. A process killed outright (SIGKILL, power loss) can leave
/// a `*.tmp` file behind, never a partial file under the target name.
///
/// Every object is created with HDF5's time tracking switched off, so the same sequence of calls
/// gives the same bytes.
///
/// HDF5's file locking (`flock`, HDF5 ≥ 1.10) is switched off: the library opens files without
/// `O_CLOEXEC`, so a child process spawned by any thread while a file is open inherits the
/// descriptor and keeps the lock, and the next open of that file fails with `EAGAIN`. Locking
/// protects nothing here anyway: the temporary name is private to one writer and readers only
/// open finished files.
pub struct H5Writer {
    /// `None` only while `finish` or `drop` runs.
    file: Option<hdf5::File>,
    /// The root group, opened once; dropped before the file is closed.
    root: Option<hdf5::Group>,
    target: PathBuf,
    tmp: PathBuf,
}

impl fmt::Debug for H5Writer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("H5Writer").field("target", &self.target).field("tmp", &self.tmp).finish()
    }
}

impl H5Writer {
    /// Starts writing the file that [`finish`](Self::finish) will place at `path`.
    ///
    /// Nothing appears at `path` before `finish`; an existing file there is left untouched until
    /// then. The directory of `path` must exist.
    pub fn create(path: impl AsRef<Path>) -> Result<Self> {
        let target = path.as_ref().to_path_buf();
        let file_name = match target.file_name().and_then(|n| n.to_str()) {
            Some(n) => n.to_owned(),
            None => {
                return Err(Error::InvalidName {
                    file: target.clone(),
                    parent: "the file system".to_owned(),
                    name: target.display().to_string(),
                    reason: "the target needs a UTF-8 file name",
                });
            }
        };
        let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = target.with_file_name(format!("{file_name}.{}-{n}.tmp", std::process::id()));
        let file = hdf5::File::with_options()
            .with_fcpl(|p| p.obj_track_times(false))
            .with_fapl(|p| p.fclose_degree(hdf5::file::FileCloseDegree::Strong).file_locking(false))
            .create_excl(&tmp)
            .map_err(|source| Error::Hdf5 {
                file: target.clone(),
                object: "/".to_owned(),
                action: "create temporary file",
                source,
            })?;
        // The root opened as a group of its own: a clone of the file's handle (`as_group`) would
        // hold the file's id, and a `GroupWriter` of the root still alive when `finish` runs
        // would keep the file open past the close.
        let root = file.group("/").map_err(|source| Error::Hdf5 {
            file: target.clone(),
            object: "/".to_owned(),
            action: "open root group",
            source,
        })?;
        Ok(Self { file: Some(file), root: Some(root), target, tmp })
    }

    /// The path the file will have after [`finish`](Self::finish).
    pub fn path(&self) -> &Path {
        &self.target
    }

    /// The root group, for attributes of the file itself and top-level datasets.
    pub fn root(&self) -> GroupWriter<'_> {
        let root = self.root.as_ref().expect("file is open until finish").clone();
        GroupWriter { writer: self, group: root, path: "/".to_owned() }
    }

    /// The group at `path` (`"a/b"` or `"/a/b"`), created with its parents if missing.
    pub fn group(&self, path: &str) -> Result<GroupWriter<'_>> {
        self.root().group(path)
    }

    /// Flushes, closes, syncs and renames the temporary file onto the target path.
    ///
    /// On error the temporary file is removed and the target is left as it was.
    pub fn finish(mut self) -> Result<()> {
        drop(self.root.take());
        let file = self.file.take().expect("file is open until finish");
        file.flush().map_err(|source| self.hdf5_err("/", "flush", source))?;
        // Only this handle may refer to the file's id, or the close below would merely drop a
        // reference and the file would stay open (and marked open for writing) past the rename.
        if file.refcount() != 1 {
            return Err(Error::Io {
                file: self.target.clone(),
                action: "close temporary file",
                source: std::io::Error::other(format!("{} handles refer to the file", file.refcount())),
            });
        }
        // With the strong close degree this closes every object still open in the file.
        file.close().map_err(|source| self.hdf5_err("/", "close", source))?;
        let io = |action, source| Error::Io { file: self.target.clone(), action, source };
        std::fs::File::open(&self.tmp).and_then(|f| f.sync_all()).map_err(|e| io("sync temporary file", e))?;
        std::fs::rename(&self.tmp, &self.target).map_err(|e| io("rename temporary file onto target", e))?;
        // Make the rename itself durable; not every file system can sync a directory, and the
        // file is complete either way, so a failure here is not an error.
        if let Some(dir) = self.target.parent() {
            let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
            let _ = std::fs::File::open(dir).and_then(|d| d.sync_all());
        }
        // Nothing left for `drop` to remove.
        self.tmp = PathBuf::new();
        Ok(())
    }

    pub(crate) fn hdf5_err(&self, object: &str, action: &'static str, source: hdf5::Error) -> Error {
        Error::Hdf5 { file: self.target.clone(), object: object.to_owned(), action, source }
    }
}

impl Drop for H5Writer {
    fn drop(&mut self) {
        drop(self.root.take());
        if let Some(file) = self.file.take() {
            let _ = file.close();
        }
        if !self.tmp.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// A group being written; creates subgroups, datasets and attributes.
pub struct GroupWriter<'w> {
    writer: &'w H5Writer,
    group: hdf5::Group,
    path: String,
}

impl fmt::Debug for GroupWriter<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("GroupWriter").field("file", &self.writer.target).field("path", &self.path).finish()
    }
}

impl<'w> GroupWriter<'w> {
    /// Absolute path of this group inside the file (`/` for the root).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The subgroup at relative `path` (`"a/b"`), created with its parents if missing.
    pub fn group(&self, path: &str) -> Result<GroupWriter<'w>> {
        let parts = names::components(path).map_err(|(name, reason)| self.invalid(&name, reason))?;
        let mut group = self.group.clone();
        let mut at = self.path.clone();
        for part in parts {
            let child = names::join(&at, part);
            group = if group.link_exists(part) {
                match group.group(part) {
                    Ok(g) => g,
                    Err(_) => return Err(self.wrong_kind(&child, "group", "dataset")),
                }
            } else {
                group
                    .create_group_builder()
                    .obj_track_times(false)
                    .create(part)
                    .map_err(|e| self.writer.hdf5_err(&child, "create group", e))?
            };
            at = child;
        }
        Ok(GroupWriter { writer: self.writer, group, path: at })
    }

    /// Writes a dataset of any dimension from an `ndarray` array or view, or a slice (1-D), with
    /// its mandatory `units` attribute (use `"1"` for a dimensionless quantity).
    pub fn dataset<'a, T, D>(
        &self,
        name: &str,
        data: impl Into<ArrayView<'a, T, D>>,
        units: &str,
    ) -> Result<DatasetWriter<'w>>
    where
        T: Element,
        D: Dimension,
    {
        self.dataset_h5(name, data.into(), units)
    }

    /// Writes a 1-D dataset of variable-length UTF-8 strings (a column of names), with units
    /// (`"1"`). h5py reads its elements as `bytes`; `dataset.asstr()[()]` gives `str`.
    pub fn dataset_strings(&self, name: &str, values: &[&str], units: &str) -> Result<DatasetWriter<'w>> {
        let object = names::join(&self.path, name);
        let mut strings = Vec::with_capacity(values.len());
        for v in values {
            strings.push(VarLenUnicode::from_str(v).map_err(|_| Error::NulInString {
                file: self.writer.target.clone(),
                position: v.find('\0').unwrap_or(0),
                object: object.clone(),
            })?);
        }
        self.dataset_h5(name, ArrayView::from(&strings[..]), units)
    }

    /// Writes a dataset of any HDF5 type this crate maps (its numeric elements, strings, and the
    /// enumerations of the run-file layout), with units.
    pub(crate) fn dataset_h5<T: H5Type + Clone, D: Dimension>(
        &self,
        name: &str,
        view: ArrayView<'_, T, D>,
        units: &str,
    ) -> Result<DatasetWriter<'w>> {
        let object = self.new_member(name)?;
        if units.is_empty() {
            return Err(Error::EmptyUnits { file: self.writer.target.clone(), object });
        }
        let standard = view.as_standard_layout();
        let ds = self
            .group
            .new_dataset_builder()
            .with_dcpl(|p| p.obj_track_times(false))
            .with_data(&standard)
            .create(name)
            .map_err(|e| self.writer.hdf5_err(&object, "create dataset", e))?;
        let out = DatasetWriter { writer: self.writer, dataset: ds, path: object };
        out.attr_str("units", units)?;
        Ok(out)
    }

    /// Writes a dataset from flat row-major `data` and its `shape` (e.g. `[n, 3]`), with units.
    pub fn dataset_shaped<T: Element>(
        &self,
        name: &str,
        data: &[T],
        shape: &[usize],
        units: &str,
    ) -> Result<DatasetWriter<'w>> {
        let view: ArrayViewD<'_, T> = ArrayView::from_shape(IxDyn(shape), data).map_err(|_| Error::ShapeMismatch {
            file: self.writer.target.clone(),
            object: names::join(&self.path, name),
            len: data.len(),
            shape: shape.to_vec(),
        })?;
        self.dataset(name, view, units)
    }

    /// Writes a dataset from flat row-major `data` and its `shape` like [`Self::dataset_shaped`],
    /// stored in chunks of one slice along the first axis (a movie's frame) and compressed with
    /// deflate (level 1, after the byte shuffle): id buffers and dark frames shrink many times
    /// over, and every HDF5 reader (h5py included) reads them without options.
    pub fn dataset_compressed<T: Element>(
        &self,
        name: &str,
        data: &[T],
        shape: &[usize],
        units: &str,
    ) -> Result<DatasetWriter<'w>> {
        let object = self.new_member(name)?;
        if units.is_empty() {
            return Err(Error::EmptyUnits { file: self.writer.target.clone(), object });
        }
        let view: ArrayViewD<'_, T> = ArrayView::from_shape(IxDyn(shape), data).map_err(|_| Error::ShapeMismatch {
            file: self.writer.target.clone(),
            object: object.clone(),
            len: data.len(),
            shape: shape.to_vec(),
        })?;
        let mut chunk: Vec<usize> = shape.iter().map(|&n| n.max(1)).collect();
        if let Some(first) = chunk.first_mut() {
            *first = 1;
        }
        let ds = self
            .group
            .new_dataset_builder()
            .with_dcpl(|p| p.obj_track_times(false))
            .chunk(chunk)
            .shuffle()
            .deflate(1)
            .with_data(&view)
            .create(name)
            .map_err(|e| self.writer.hdf5_err(&object, "create dataset", e))?;
        let out = DatasetWriter { writer: self.writer, dataset: ds, path: object };
        out.attr_str("units", units)?;
        Ok(out)
    }

    /// Checks that `name` is a valid, unused link name here; returns its absolute path.
    fn new_member(&self, name: &str) -> Result<String> {
        if let Some(reason) = names::name_problem(name) {
            return Err(self.invalid(name, reason));
        }
        let object = names::join(&self.path, name);
        if self.group.link_exists(name) {
            return Err(Error::AlreadyExists { file: self.writer.target.clone(), object });
        }
        Ok(object)
    }

    fn invalid(&self, name: &str, reason: &'static str) -> Error {
        Error::InvalidName {
            file: self.writer.target.clone(),
            parent: self.path.clone(),
            name: name.to_owned(),
            reason,
        }
    }

    fn wrong_kind(&self, object: &str, expected: &'static str, found: &'static str) -> Error {
        Error::WrongKind { file: self.writer.target.clone(), object: object.to_owned(), expected, found }
    }

    fn location(&self) -> (&H5Writer, &Location, &str) {
        (self.writer, &self.group, &self.path)
    }
}

/// A dataset just written; adds its description and further attributes.
pub struct DatasetWriter<'w> {
    writer: &'w H5Writer,
    dataset: hdf5::Dataset,
    path: String,
}

impl fmt::Debug for DatasetWriter<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("DatasetWriter").field("file", &self.writer.target).field("path", &self.path).finish()
    }
}

impl DatasetWriter<'_> {
    /// Absolute path of this dataset inside the file.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Adds the optional `description` attribute: one sentence saying what the values are.
    pub fn describe(&self, text: &str) -> Result<&Self> {
        self.attr_str("description", text)
    }

    fn location(&self) -> (&H5Writer, &Location, &str) {
        (self.writer, &self.dataset, &self.path)
    }
}

/// The attribute methods, identical on groups (and so the file) and datasets.
macro_rules! attribute_methods {
    ($ty:ident) => {
        impl $ty<'_> {
            /// Writes a string attribute, stored as variable-length UTF-8 (h5py reads a `str`).
            pub fn attr_str(&self, name: &str, value: &str) -> Result<&Self> {
                let (w, loc, path) = self.location();
                let object = new_attr(w, loc, path, name)?;
                let v = VarLenUnicode::from_str(value).map_err(|_| Error::NulInString {
                    file: w.target.clone(),
                    position: value.find('\0').unwrap_or(0),
                    object: object.clone(),
                })?;
                write_scalar(w, loc, &object, name, &v)?;
                Ok(self)
            }

            /// Writes a scalar `float64` attribute.
            pub fn attr_f64(&self, name: &str, value: f64) -> Result<&Self> {
                self.scalar(name, value)
            }

            /// Writes a scalar `int64` attribute.
            pub fn attr_i64(&self, name: &str, value: i64) -> Result<&Self> {
                self.scalar(name, value)
            }

            /// Writes a scalar `uint64` attribute.
            pub fn attr_u64(&self, name: &str, value: u64) -> Result<&Self> {
                self.scalar(name, value)
            }

            /// Writes a 1-D `float64` array attribute (a short parameter list, e.g. a range).
            pub fn attr_f64s(&self, name: &str, values: &[f64]) -> Result<&Self> {
                let (w, loc, path) = self.location();
                let object = new_attr(w, loc, path, name)?;
                loc.new_attr_builder()
                    .with_data(values)
                    .create(name)
                    .map_err(|e| w.hdf5_err(&object, "create attribute", e))?;
                Ok(self)
            }

            fn scalar<T: hdf5::H5Type>(&self, name: &str, value: T) -> Result<&Self> {
                let (w, loc, path) = self.location();
                let object = new_attr(w, loc, path, name)?;
                write_scalar(w, loc, &object, name, &value)?;
                Ok(self)
            }
        }
    };
}

attribute_methods!(GroupWriter);
attribute_methods!(DatasetWriter);

/// Checks that attribute `name` is valid and not yet on `loc`; returns `path@name`.
fn new_attr(w: &H5Writer, loc: &Location, path: &str, name: &str) -> Result<String> {
    if let Some(reason) = names::name_problem(name) {
        return Err(Error::InvalidName {
            file: w.target.clone(),
            parent: path.to_owned(),
            name: name.to_owned(),
            reason,
        });
    }
    let object = names::attr_path(path, name);
    let existing = loc.attr_names().map_err(|e| w.hdf5_err(path, "list attributes", e))?;
    if existing.iter().any(|n| n == name) {
        return Err(Error::AlreadyExists { file: w.target.clone(), object });
    }
    Ok(object)
}

fn write_scalar<T: hdf5::H5Type>(w: &H5Writer, loc: &Location, object: &str, name: &str, value: &T) -> Result<()> {
    let attr = loc.new_attr::<T>().shape(()).create(name).map_err(|e| w.hdf5_err(object, "create attribute", e))?;
    attr.as_writer().write_scalar(value).map_err(|e| w.hdf5_err(object, "write attribute", e))
}
