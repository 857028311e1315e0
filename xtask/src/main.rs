//! Project tasks of granseg (`cargo xtask …`): benchmarks and validation now; figures later.

mod bench;
mod figures;
mod validate;

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "cargo xtask", about = "Project tasks of granseg")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Collisions per second of the engine on the reference cases, beside the reference code's
    /// on case (a) when it is available, and the scaling cases (writes target/bench/engine.json
    /// and target/bench/speed.md).
    Bench {
        /// Events timed per case and repetition.
        #[arg(long, default_value_t = 2_000_000)]
        events: u64,
        /// Timed repetitions per case (the median is reported); the reference runs as often,
        /// alternating with case (a) and with the scaling cases of hard spheres.
        #[arg(long, default_value_t = 5)]
        repeats: usize,
        /// Run only the cases whose name contains one of these comma-separated texts.
        #[arg(long)]
        only: Option<String>,
        /// Script that runs the reference code on case (a) and prints
        /// `reference_collisions_per_second <value> …` (default: ../shared/anchors/edmd-single/run.sh
        /// relative to the repository root, if it exists).
        #[arg(long)]
        reference: Option<std::path::PathBuf>,
        /// Do not run the reference, even if found at the default location.
        #[arg(long, conflicts_with = "reference")]
        no_reference: bool,
    },
    /// Physics checks against kinetic theory and the paper (writes docs/validation.md).
    Validate {
        /// Statistics of the checks.
        #[arg(long, value_enum, default_value_t = validate::QualityArg::Quick)]
        quality: validate::QualityArg,
        /// Run only the groups whose name contains this text.
        #[arg(long)]
        only: Option<String>,
        /// Do not write docs/validation.md.
        #[arg(long)]
        no_write: bool,
    },
    /// Every figure and table of the paper: runs (cached), then DIR/ID.h5 and DIR/ID.png.
    Figures(figures::FiguresArgs),
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Bench { events, repeats, only, reference, no_reference } => {
            bench::run(&bench::Options { events, repeats, only: only.as_deref(), reference, no_reference })
        }
        Command::Validate { quality, only, no_write } => validate::run(quality.into(), only.as_deref(), !no_write),
        Command::Figures(args) => figures::run(&args),
    }
}
