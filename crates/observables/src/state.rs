//! Observer state for checkpoints: every observer serialises what it has accumulated with
//! `postcard` (compact, exact for floats) and is restored in place, so a resumed run's results
//! are bitwise those of the run that never stopped.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// The bytes of `value`.
pub(crate) fn save<T: Serialize>(value: &T) -> Option<Vec<u8>> {
    Some(postcard::to_stdvec(value).expect("observer state serialises"))
}

/// Replace `into` by the value `bytes` hold; every byte must be used.
pub(crate) fn restore<T: DeserializeOwned>(into: &mut T, bytes: &[u8]) -> Result<(), String> {
    let (value, rest) = postcard::take_from_bytes::<T>(bytes)
        .map_err(|e| format!("the saved state is not one of a {}: {e}", short_name::<T>()))?;
    if !rest.is_empty() {
        return Err(format!("{} bytes after the saved state of a {}", rest.len(), short_name::<T>()));
    }
    *into = value;
    Ok(())
}

fn short_name<T>() -> &'static str {
    let name = std::any::type_name::<T>();
    name.rsplit("::").next().unwrap_or(name)
}
