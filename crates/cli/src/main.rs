//! The `granseg` command line: glue only.
fn main() {}
