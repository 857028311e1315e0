//! The element types a dataset may hold: a sealed trait over f64, u8, i32, i64, u32 and u64.

/// A numeric type that can be stored in a dataset of a granseg file.
///
/// Sealed: implemented for `f64`, `u8`, `i32`, `i64`, `u32` and `u64` only, so every file holds
/// types that plain h5py/numpy read natively (`float64`, `uint8`, `int32`, …).
pub trait Element: sealed::Sealed + Copy + 'static {
    /// The numpy name of the type, as used in messages and in `docs/hdf5-layout.md`.
    const NAME: &'static str;
}

pub(crate) mod sealed {
    /// Keeps [`super::Element`] closed and carries the HDF5 type mapping without exposing it.
    pub trait Sealed: hdf5::H5Type {}
}

macro_rules! element {
    ($($t:ty => $name:literal),* $(,)?) => {$(
        impl sealed::Sealed for $t {}
        impl Element for $t {
            const NAME: &'static str = $name;
        }
    )*};
}

element!(f64 => "float64", u8 => "uint8", i32 => "int32", i64 => "int64", u32 => "uint32", u64 => "uint64");
