//! The reader: datasets as `ndarray`/`Vec` with their shape, attributes, group members.

use std::fmt;
use std::path::{Path, PathBuf};

use hdf5::types::{TypeDescriptor, VarLenUnicode};
use hdf5::{H5Type, Location, LocationType};
use ndarray::ArrayD;

use crate::element::Element;
use crate::error::{Error, Result};
use crate::names;

/// What an object path names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectKind {
    /// A group (the root included).
    Group,
    /// A dataset.
    Dataset,
}

/// An opened group or dataset, seen as something that carries attributes.
enum Object {
    Group(hdf5::Group),
    Dataset(hdf5::Dataset),
}

impl Object {
    fn location(&self) -> &Location {
        match self {
            Object::Group(g) => g,
            Object::Dataset(d) => d,
        }
    }
}

/// Reads a granseg HDF5 file (any HDF5 file, in fact), read-only.
///
/// Object paths are absolute or relative to the root (`"state/positions"` = `"/state/positions"`);
/// `""` and `"/"` name the root group. Reads check the stored type: asking an `int32` dataset for
/// `f64` values is a [`Error::TypeMismatch`], not a silent conversion.
pub struct H5Reader {
    file: hdf5::File,
    root: hdf5::Group,
    path: PathBuf,
}

impl fmt::Debug for H5Reader {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("H5Reader").field("path", &self.path).finish()
    }
}

impl H5Reader {
    /// Opens `path` read-only.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        // No file locking, for the reason given on `H5Writer`.
        let file = hdf5::File::with_options().with_fapl(|p| p.file_locking(false)).open(&path).map_err(|source| {
            Error::Hdf5 { file: path.clone(), object: "/".to_owned(), action: "open file", source }
        })?;
        let root = file.as_group().map_err(|source| Error::Hdf5 {
            file: path.clone(),
            object: "/".to_owned(),
            action: "open root group",
            source,
        })?;
        Ok(Self { file, root, path })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether `object` exists and what it is; `None` if nothing is there.
    pub fn kind(&self, object: &str) -> Result<Option<ObjectKind>> {
        let parts = self.parts(object)?;
        let mut group = self.root.clone();
        for (i, part) in parts.iter().enumerate() {
            if !group.link_exists(part) {
                return Ok(None);
            }
            let at = names::absolute(&parts[..=i]);
            let kind = group.loc_type_by_name(part).map_err(|e| self.err(&at, "inspect object", e))?;
            let last = i + 1 == parts.len();
            match (kind, last) {
                (LocationType::Group, true) => return Ok(Some(ObjectKind::Group)),
                (LocationType::Dataset, true) => return Ok(Some(ObjectKind::Dataset)),
                (LocationType::Group, false) => {
                    group = group.group(part).map_err(|e| self.err(&at, "open group", e))?;
                }
                (_, false) => return Ok(None),
                (_, true) => return Ok(None),
            }
        }
        Ok(Some(ObjectKind::Group))
    }

    /// Names of the members (groups and datasets) of `group`, sorted.
    pub fn members(&self, group: &str) -> Result<Vec<String>> {
        let (g, at) = self.group(group)?;
        let mut names = g.member_names().map_err(|e| self.err(&at, "list members", e))?;
        names.sort();
        Ok(names)
    }

    /// Shape of `dataset` (`[]` for a scalar).
    pub fn shape(&self, dataset: &str) -> Result<Vec<usize>> {
        Ok(self.dataset(dataset)?.0.shape())
    }

    /// All values of `dataset` with their shape. The stored type must be `T`.
    pub fn read_array<T: Element>(&self, dataset: &str) -> Result<ArrayD<T>> {
        let (ds, at) = self.dataset(dataset)?;
        let found = ds.dtype().and_then(|t| t.to_descriptor()).map_err(|e| self.err(&at, "read type", e))?;
        // An enumeration is stored as its integers: read as its base type, they come back as
        // they were written (the names are in `enum_members`).
        let found = match found {
            TypeDescriptor::Enum(e) if e.signed => TypeDescriptor::Integer(e.size),
            TypeDescriptor::Enum(e) => TypeDescriptor::Unsigned(e.size),
            other => other,
        };
        self.check_type::<T>(&at, &found, T::NAME)?;
        ds.read_dyn::<T>().map_err(|e| self.err(&at, "read dataset", e))
    }

    /// The members (name, value) of an enumeration dataset, in the order they are declared, or
    /// `None` when `dataset` holds no enumeration.
    pub fn enum_members(&self, dataset: &str) -> Result<Option<Vec<(String, u64)>>> {
        let (ds, at) = self.dataset(dataset)?;
        let found = ds.dtype().and_then(|t| t.to_descriptor()).map_err(|e| self.err(&at, "read type", e))?;
        Ok(match found {
            TypeDescriptor::Enum(e) => Some(e.members.into_iter().map(|m| (m.name, m.value)).collect()),
            _ => None,
        })
    }

    /// A 1-D dataset of variable-length UTF-8 strings (as [`crate::GroupWriter::dataset_strings`]
    /// writes them).
    pub fn read_strings(&self, dataset: &str) -> Result<Vec<String>> {
        let (ds, at) = self.dataset(dataset)?;
        let found = ds.dtype().and_then(|t| t.to_descriptor()).map_err(|e| self.err(&at, "read type", e))?;
        self.check_type::<VarLenUnicode>(&at, &found, "str")?;
        let values = ds.read_raw::<VarLenUnicode>().map_err(|e| self.err(&at, "read dataset", e))?;
        Ok(values.iter().map(|v| v.as_str().to_owned()).collect())
    }

    /// All values of `dataset`, flattened in row-major order; see [`shape`](Self::shape).
    pub fn read_vec<T: Element>(&self, dataset: &str) -> Result<Vec<T>> {
        let array = self.read_array::<T>(dataset)?;
        let (values, _) = array.into_raw_vec_and_offset();
        Ok(values)
    }

    /// The `units` attribute of `dataset`.
    pub fn units(&self, dataset: &str) -> Result<String> {
        self.dataset(dataset)?;
        self.attr_str(dataset, "units")
    }

    /// The `description` attribute of `dataset`, if it has one.
    pub fn description(&self, dataset: &str) -> Result<Option<String>> {
        self.dataset(dataset)?;
        if self.attr_names(dataset)?.iter().any(|n| n == "description") {
            self.attr_str(dataset, "description").map(Some)
        } else {
            Ok(None)
        }
    }

    /// Names of the attributes of `object` (a group or dataset), sorted.
    pub fn attr_names(&self, object: &str) -> Result<Vec<String>> {
        let (obj, at) = self.object(object)?;
        let mut names = obj.location().attr_names().map_err(|e| self.err(&at, "list attributes", e))?;
        names.sort();
        Ok(names)
    }

    /// A string attribute (variable-length UTF-8, as this crate and h5py write them).
    pub fn attr_str(&self, object: &str, name: &str) -> Result<String> {
        let v: VarLenUnicode = self.attr_scalar(object, name, "str")?;
        Ok(v.as_str().to_owned())
    }

    /// A scalar `float64` attribute.
    pub fn attr_f64(&self, object: &str, name: &str) -> Result<f64> {
        self.attr_scalar(object, name, f64::NAME)
    }

    /// A scalar `int64` attribute.
    pub fn attr_i64(&self, object: &str, name: &str) -> Result<i64> {
        self.attr_scalar(object, name, i64::NAME)
    }

    /// A scalar `uint64` attribute.
    pub fn attr_u64(&self, object: &str, name: &str) -> Result<u64> {
        self.attr_scalar(object, name, u64::NAME)
    }

    /// A 1-D `float64` array attribute.
    pub fn attr_f64s(&self, object: &str, name: &str) -> Result<Vec<f64>> {
        let (attr, at) = self.attr(object, name)?;
        let found = attr.dtype().and_then(|t| t.to_descriptor()).map_err(|e| self.err(&at, "read type", e))?;
        self.check_type::<f64>(&at, &found, "float64 array")?;
        let values = attr.read_1d::<f64>().map_err(|e| self.err(&at, "read attribute", e))?;
        Ok(values.to_vec())
    }

    fn attr_scalar<T: H5Type>(&self, object: &str, name: &str, expected: &str) -> Result<T> {
        let (attr, at) = self.attr(object, name)?;
        let found = attr.dtype().and_then(|t| t.to_descriptor()).map_err(|e| self.err(&at, "read type", e))?;
        self.check_type::<T>(&at, &found, expected)?;
        if !attr.is_scalar() {
            return Err(self.mismatch(&at, expected, format!("{found} array of shape {:?}", attr.shape())));
        }
        attr.read_scalar::<T>().map_err(|e| self.err(&at, "read attribute", e))
    }

    fn attr(&self, object: &str, name: &str) -> Result<(hdf5::Attribute, String)> {
        let (obj, path) = self.object(object)?;
        let at = names::attr_path(&path, name);
        let loc = obj.location();
        let exists = loc.attr_names().map_err(|e| self.err(&path, "list attributes", e))?;
        if !exists.iter().any(|n| n == name) {
            return Err(Error::NotFound { file: self.path.clone(), object: at });
        }
        let attr = loc.attr(name).map_err(|e| self.err(&at, "open attribute", e))?;
        Ok((attr, at))
    }

    fn check_type<T: H5Type>(&self, at: &str, found: &TypeDescriptor, expected: &str) -> Result<()> {
        if *found == T::type_descriptor() { Ok(()) } else { Err(self.mismatch(at, expected, found.to_string())) }
    }

    fn mismatch(&self, at: &str, expected: &str, found: String) -> Error {
        Error::TypeMismatch { file: self.path.clone(), object: at.to_owned(), expected: expected.to_owned(), found }
    }

    fn object(&self, object: &str) -> Result<(Object, String)> {
        let at = names::absolute(&self.parts(object)?);
        match self.kind(object)? {
            Some(ObjectKind::Group) => self.group(object).map(|(g, at)| (Object::Group(g), at)),
            Some(ObjectKind::Dataset) => self.dataset(object).map(|(d, at)| (Object::Dataset(d), at)),
            None => Err(Error::NotFound { file: self.path.clone(), object: at }),
        }
    }

    fn group(&self, group: &str) -> Result<(hdf5::Group, String)> {
        let at = names::absolute(&self.parts(group)?);
        match self.kind(group)? {
            Some(ObjectKind::Group) if at == "/" => Ok((self.root.clone(), at)),
            Some(ObjectKind::Group) => {
                let g = self.file.group(&at).map_err(|e| self.err(&at, "open group", e))?;
                Ok((g, at))
            }
            Some(ObjectKind::Dataset) => Err(self.wrong_kind(&at, "group", "dataset")),
            None => Err(Error::NotFound { file: self.path.clone(), object: at }),
        }
    }

    fn dataset(&self, dataset: &str) -> Result<(hdf5::Dataset, String)> {
        let at = names::absolute(&self.parts(dataset)?);
        match self.kind(dataset)? {
            Some(ObjectKind::Dataset) => {
                let d = self.file.dataset(&at).map_err(|e| self.err(&at, "open dataset", e))?;
                Ok((d, at))
            }
            Some(ObjectKind::Group) => Err(self.wrong_kind(&at, "dataset", "group")),
            None => Err(Error::NotFound { file: self.path.clone(), object: at }),
        }
    }

    fn parts<'p>(&self, object: &'p str) -> Result<Vec<&'p str>> {
        names::components(object).map_err(|(name, reason)| Error::InvalidName {
            file: self.path.clone(),
            parent: object.to_owned(),
            name,
            reason,
        })
    }

    fn wrong_kind(&self, at: &str, expected: &'static str, found: &'static str) -> Error {
        Error::WrongKind { file: self.path.clone(), object: at.to_owned(), expected, found }
    }

    fn err(&self, object: &str, action: &'static str, source: hdf5::Error) -> Error {
        Error::Hdf5 { file: self.path.clone(), object: object.to_owned(), action, source }
    }
}
