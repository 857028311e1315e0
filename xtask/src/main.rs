//! Project tasks of granseg (`cargo xtask …`).
fn main() {}
