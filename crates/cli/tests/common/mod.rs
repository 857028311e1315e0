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

/// A short real run to film: the typical sample at half a layer of each size, mixed 0.3 s and
/// shaken 3 cycles at 15 Hz, Γ 4.5 (`granseg movie … --cycles 3`: 215 frames).
pub const SHORT_MOVIE_CONFIG: &str = r#"
seed = 3
[sample]
d_large_mm = 2.38
d_small_mm = 1.19
layers_large = 0.5
layers_small = 0.5
[container]
lateral = "walls"
[[stage]]
name = "mix"
frequency_hz = 15.0
gamma = 4.5
duration_s = 0.3
[[stage]]
name = "shake"
frequency_hz = 15.0
gamma = 4.5
cycles = 3
"#;

/// splitmix64: a seeded stream of a fuzz test's random choices.
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number in 0 … n − 1.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}
