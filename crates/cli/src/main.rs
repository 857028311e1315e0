//! The `granseg` command line: glue only. Parses arguments, reads files, shows progress and
//! hands everything else to the library crates.

mod dump;
mod figures_cmd;
mod flow_cmd;
mod imaging_cmd;
mod movie_cmd;
mod run_cmd;
mod theory_cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// granseg: size segregation of a shaken binary granular mixture (Schröter et al., PRE 2006).
#[derive(Parser)]
#[command(name = "granseg", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one simulation from a TOML config and write a run file (HDF5).
    Run(run_cmd::RunArgs),
    /// Render synthetic point-light and diffuse images and an id buffer from a sphere CSV.
    Render(imaging_cmd::RenderArgs),
    /// Count and classify particles in a point-light + diffuse image pair.
    Count(imaging_cmd::CountArgs),
    /// Film a run with the high-speed camera: frames of a side (or top, bottom) view as HDF5.
    Movie(movie_cmd::MovieArgs),
    /// Track the particles of a side-view movie; wall-layer velocities, --validate against the truth.
    Track(movie_cmd::TrackArgs),
    /// Draw the flow field of a run (its `flow_field` observer) as arrows per cell (PNG).
    Flow(flow_cmd::FlowArgs),
    /// Print the kinetic-theory and model predictions (Barrat–Trizac, Brey, Hong, Γ ↔ A).
    Theory(theory_cmd::TheoryArgs),
    /// The figure pipeline: plan, run tasks, assemble, estimate, submit to Slurm (docs/cluster.md).
    #[command(subcommand)]
    Figures(figures_cmd::FiguresCommand),
}

/// A failure the user can fix (bad input): exit code 2. Anything else: exit code 1.
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run(args) => run_cmd::run(args),
        Command::Render(args) => imaging_cmd::render(args),
        Command::Count(args) => imaging_cmd::count(args),
        Command::Theory(args) => theory_cmd::theory(args),
        Command::Flow(args) => flow_cmd::flow(args),
        Command::Movie(args) => movie_cmd::movie(args),
        Command::Track(args) => movie_cmd::track(args),
        Command::Figures(command) => match figures_cmd::figures(command) {
            Ok(figures_cmd::Finished::Interrupted) => {
                return ExitCode::from(granseg_pipeline::submit::EXIT_INTERRUPTED);
            }
            other => other.map(|_| ()),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            let input = e.downcast_ref::<UsageError>().is_some()
                || e.downcast_ref::<granseg_pipeline::InputError>().is_some()
                || e.chain().any(|c| c.is::<granseg_pipeline::InputError>());
            if input { ExitCode::from(2) } else { ExitCode::from(1) }
        }
    }
}
