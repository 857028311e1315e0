//! `granseg flow`: the coarse-grained flow field of a run (the `flow_field` observer) as a
//! picture: one arrow per cell for each species in the x–z and y–z planes.

use std::path::PathBuf;

use anyhow::{Context, Result};
use granseg_figures::plot::{Plot, VectorField, render};
use granseg_h5::H5Reader;

use crate::UsageError;

/// Arguments of `granseg flow`.
#[derive(clap::Args)]
pub struct FlowArgs {
    /// Run file with a `flow_field` observer.
    run: PathBuf,
    /// The PNG to write.
    #[arg(short = 'o', long)]
    output: PathBuf,
    /// Name of the observer (its dataset group under `observers/`).
    #[arg(long, default_value = "flow_field")]
    name: String,
    /// Leave out cells with fewer particle-samples than this (their mean is noise).
    #[arg(long, default_value_t = 20)]
    min_count: u64,
    /// Subtract from each cell the mean of its row (weighted by the particle-samples): what is
    /// left is the flow relative to the bed's collective motion, the convection rolls.
    #[arg(long)]
    relative: bool,
}

/// Draw the flow field of a run file.
pub fn flow(args: &FlowArgs) -> Result<()> {
    let file = H5Reader::open(&args.run).map_err(|e| UsageError(format!("{}: {e}", args.run.display())))?;
    let group = format!("observers/{}", args.name);
    if file.kind(&group)?.is_none() {
        return Err(UsageError(format!(
            "{}: no observer {:?} (add a `[[observer]] kind = \"flow_field\"` to the config)",
            args.run.display(),
            args.name
        ))
        .into());
    }
    let read = |name: &str| -> Result<Vec<f64>> {
        file.read_vec::<f64>(&format!("{group}/{name}"))
            .with_context(|| format!("{}: {group}/{name}", args.run.display()))
    };
    let cell = read("cell")?[0];
    let height: Vec<f64> = read("height")?.iter().map(|h| h / cell).collect();
    let mut fields = Vec::new();
    for (plane, axis) in [("xz", "x"), ("yz", "y")] {
        let across: Vec<f64> = read(axis)?.iter().map(|v| v / cell).collect();
        for species in ["large", "small"] {
            let count = read(&format!("{plane}/count_{species}"))?;
            let columns = across.len();
            let keep = |values: Vec<f64>| -> Vec<f64> {
                let mut out: Vec<f64> = values
                    .iter()
                    .zip(&count)
                    .map(|(v, &c)| if c >= args.min_count as f64 { v * 1e3 } else { f64::NAN })
                    .collect();
                if args.relative {
                    for (row, cells) in out.chunks_mut(columns).enumerate() {
                        let n = &count[row * columns..(row + 1) * columns];
                        let (sum, weight) = cells
                            .iter()
                            .zip(n)
                            .filter(|(v, _)| v.is_finite())
                            .fold((0.0, 0.0), |(s, w), (v, c)| (s + v * c, w + c));
                        if weight > 0.0 {
                            cells.iter_mut().for_each(|v| *v -= sum / weight);
                        }
                    }
                }
                out
            };
            fields.push(VectorField {
                title: format!("{species}, {axis}–z"),
                x_label: format!("{axis} / cell"),
                y_label: "height / cell".into(),
                x: across.clone(),
                y: height.clone(),
                u: keep(read(&format!("{plane}/v{axis}_{species}"))?),
                v: keep(read(&format!("{plane}/vz_{species}"))?),
                units: "mm/s".into(),
            });
        }
    }
    // rows above the highest cell with an arrow are left out
    let top = fields
        .iter()
        .flat_map(|f| (0..f.y.len()).filter(|&r| (0..f.x.len()).any(|c| f.u[r * f.x.len() + c].is_finite())))
        .max()
        .map_or(1, |r| r + 1);
    for f in &mut fields {
        let n = f.x.len();
        f.y.truncate(top);
        f.u.truncate(top * n);
        f.v.truncate(top * n);
    }
    let what = if args.relative { "mean velocity per cell minus its row's mean" } else { "mean velocity per cell" };
    let title = format!("{what} ({} d_L cells), {}", cell_in_d_large(&file, args, cell)?, args.run.display());
    let image = render(&Plot::Quiver { title, fields }, "flow")?;
    image.save(&args.output).with_context(|| format!("writing {}", args.output.display()))?;
    println!("wrote {}", args.output.display());
    Ok(())
}

/// The cell side in d_L, from the run's large radius.
fn cell_in_d_large(file: &H5Reader, args: &FlowArgs, cell_m: f64) -> Result<String> {
    let radius = file
        .read_vec::<f64>("final_state/radius")
        .with_context(|| format!("{}: final_state/radius", args.run.display()))?;
    let d_large = 2.0 * radius.iter().copied().fold(0.0, f64::max);
    Ok(if d_large > 0.0 { format!("{:.2}", cell_m / d_large) } else { "?".into() })
}
