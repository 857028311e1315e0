//! Object paths inside a file: splitting "a/b" into link names, validating names, normalising.

/// Why a single link or attribute name is not accepted, or `None` if it is fine.
pub(crate) fn name_problem(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        Some("names must not be empty")
    } else if name.contains('/') {
        Some("a dataset or attribute name is a single link name without '/'")
    } else if name == "." || name == ".." {
        Some("'.' and '..' are not names")
    } else if name.contains('\0') {
        Some("names must not contain NUL")
    } else {
        None
    }
}

/// The link names of a group path: `""`, `"/"` → `[]`, `"a/b"` and `"/a/b/"` → `["a", "b"]`.
/// Returns the offending component and the reason if one is not a valid name.
pub(crate) fn components(path: &str) -> Result<Vec<&str>, (String, &'static str)> {
    let trimmed = path.trim_start_matches('/').trim_end_matches('/');
    if trimmed.is_empty() {
        return Ok(Vec::new());
    }
    trimmed
        .split('/')
        .map(|c| match name_problem(c) {
            None => Ok(c),
            Some(reason) => Err((c.to_owned(), reason)),
        })
        .collect()
}

/// The absolute path of `name` inside the group at absolute path `parent`.
pub(crate) fn join(parent: &str, name: &str) -> String {
    if parent == "/" { format!("/{name}") } else { format!("{parent}/{name}") }
}

/// `/path@attr`, the way errors name an attribute.
pub(crate) fn attr_path(object: &str, attr: &str) -> String {
    format!("{object}@{attr}")
}

/// Absolute form of a path given by a caller: `"a/b"` → `"/a/b"`, `""` → `"/"`.
pub(crate) fn absolute(parts: &[&str]) -> String {
    if parts.is_empty() { "/".to_owned() } else { format!("/{}", parts.join("/")) }
}
