//! Helpers shared by the CLI's integration tests: a fresh scratch directory and the binary.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// A fresh, empty directory `granseg-{suite}-{pid}-{name}` under the system's temp dir.
pub fn scratch_in(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("granseg-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs the `granseg` binary of this build with `args` and waits for it.
pub fn granseg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granseg")).args(args).output().unwrap()
}
