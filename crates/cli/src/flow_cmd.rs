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
    /// Leave out cells with fewer particle-samples than this fraction of the panel's fullest
    /// cell: the dilute fringe above the bed, which the bed visits only in flight, has few
    /// samples and large means that would set the arrow scale.
    #[arg(long, default_value_t = 0.01)]
    min_fraction: f64,
    /// Subtract from each cell the mean of its row (weighted by the particle-samples): what is
    /// left is the flow relative to the bed's collective motion, the convection rolls.
    #[arg(long)]
    relative: bool,
}

/// The arrows of one panel, in mm/s, from the mean velocities `values` (m/s, row-major with
/// `columns` per row) and the particle-samples `count` per cell: NaN (no arrow) where a cell has
/// fewer than `min_count` samples or fewer than `min_fraction` of the fullest cell's; with
/// `relative`, each row's mean over its kept cells (weighted by their samples) subtracted.
fn shown_mm_s(
    values: &[f64],
    count: &[f64],
    columns: usize,
    min_count: u64,
    min_fraction: f64,
    relative: bool,
) -> Vec<f64> {
    let fullest = count.iter().copied().fold(0.0, f64::max);
    let threshold = (min_count as f64).max(min_fraction * fullest);
    let mut out: Vec<f64> =
        values.iter().zip(count).map(|(v, &c)| if c >= threshold && c > 0.0 { v * 1e3 } else { f64::NAN }).collect();
    if relative {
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
}

/// Draw the flow field of a run file.
pub fn flow(args: &FlowArgs) -> Result<()> {
    if !(0.0..=1.0).contains(&args.min_fraction) {
        return Err(UsageError(format!("--min-fraction = {}: must be in [0, 1]", args.min_fraction)).into());
    }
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
    let bad = |name: &str, what: String| -> anyhow::Error {
        UsageError(format!("{}: {group}/{name}: {what}; not a flow field of `granseg run`", args.run.display())).into()
    };
    let read = |name: &str| -> Result<Vec<f64>> {
        file.read_vec::<f64>(&format!("{group}/{name}")).map_err(|e| bad(name, e.to_string()))
    };
    // the grid: one cell side, and the cells' centres along z and across, finite and increasing
    let cell = match read("cell")?.as_slice() {
        [c] if c.is_finite() && *c > 0.0 => *c,
        other => return Err(bad("cell", format!("{other:?}: must be one finite length > 0"))),
    };
    let axis = |name: &str| -> Result<Vec<f64>> {
        let v = read(name)?;
        if v.is_empty() || v.iter().any(|x| !x.is_finite()) || v.windows(2).any(|p| p[1] <= p[0]) {
            return Err(bad(name, format!("{} values: must be at least one, finite and increasing", v.len())));
        }
        Ok(v.iter().map(|x| x / cell).collect())
    };
    let height = axis("height")?;
    let mut fields = Vec::new();
    for (plane, axis_name) in [("xz", "x"), ("yz", "y")] {
        let across = axis(axis_name)?;
        let (rows, columns) = (height.len(), across.len());
        // a panel's datasets: one value per cell; counts finite and >= 0, means finite where a
        // cell has samples (NaN where it has none)
        let per_cell = |name: &str| -> Result<Vec<f64>> {
            let v = read(name)?;
            if v.len() != rows * columns {
                return Err(bad(
                    name,
                    format!("{} values for {rows} × {columns} cells (`height` × `{axis_name}`)", v.len()),
                ));
            }
            Ok(v)
        };
        for species in ["large", "small"] {
            let count_name = format!("{plane}/count_{species}");
            let count = per_cell(&count_name)?;
            if let Some(c) = count.iter().find(|c| !(c.is_finite() && **c >= 0.0)) {
                return Err(bad(&count_name, format!("a count of {c}: counts must be finite and >= 0")));
            }
            let mean = |name: String| -> Result<Vec<f64>> {
                let v = per_cell(&name)?;
                if let Some((x, c)) = v.iter().zip(&count).find(|(x, c)| **c > 0.0 && !x.is_finite()) {
                    return Err(bad(&name, format!("{x} in a cell of {c} samples: a mean must be finite")));
                }
                Ok(v)
            };
            let keep = |values: Vec<f64>| -> Vec<f64> {
                shown_mm_s(&values, &count, columns, args.min_count, args.min_fraction, args.relative)
            };
            fields.push(VectorField {
                title: format!("{species}, {axis_name}–z"),
                x_label: format!("{axis_name} / cell"),
                y_label: "height / cell".into(),
                x: across.clone(),
                y: height.clone(),
                u: keep(mean(format!("{plane}/v{axis_name}_{species}"))?),
                v: keep(mean(format!("{plane}/vz_{species}"))?),
                units: "mm/s".into(),
            });
        }
    }
    // rows above the highest cell with an arrow are left out
    let Some(top) = fields
        .iter()
        .flat_map(|f| (0..f.y.len()).filter(|&r| (0..f.x.len()).any(|c| f.u[r * f.x.len() + c].is_finite())))
        .max()
        .map(|r| r + 1)
    else {
        return Err(UsageError(format!(
            "{}: no cell of {group} has enough particle-samples for an arrow (--min-count = {}, --min-fraction = {})",
            args.run.display(),
            args.min_count,
            args.min_fraction
        ))
        .into());
    };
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
    let radius = file.read_vec::<f64>("final_state/radius").map_err(|e| {
        UsageError(format!("{}: final_state/radius: {e}; not a run file of `granseg run`", args.run.display()))
    })?;
    let d_large = 2.0 * radius.iter().copied().fold(0.0, f64::max);
    Ok(if d_large > 0.0 { format!("{:.2}", cell_m / d_large) } else { "?".into() })
}

#[cfg(test)]
mod tests {
    use super::shown_mm_s;

    #[test]
    fn sparse_cells_are_left_out_and_rows_made_relative() {
        // two rows of three cells; the fullest holds 1000 samples, so 1 % is 10
        let v = [0.001, 0.002, 0.003, 0.010, -0.004, 0.5];
        let n = [1000.0, 100.0, 9.0, 300.0, 100.0, 5.0];
        let got = shown_mm_s(&v, &n, 3, 1, 0.01, false);
        assert_eq!(&got[..2], &[1.0, 2.0]);
        assert!(got[2].is_nan() && got[5].is_nan(), "below 1 % of the fullest cell: {got:?}");
        assert_eq!(&got[3..5], &[10.0, -4.0]);
        // relative: row 0 mean (1·1000 + 2·100)/1100 = 12/11; row 1 (10·300 − 4·100)/400 = 6.5
        let rel = shown_mm_s(&v, &n, 3, 1, 0.01, true);
        assert!((rel[0] - (1.0 - 12.0 / 11.0)).abs() < 1e-12 && (rel[1] - (2.0 - 12.0 / 11.0)).abs() < 1e-12);
        assert!((rel[3] - 3.5).abs() < 1e-12 && (rel[4] + 10.5).abs() < 1e-12);
        // the absolute threshold still applies on its own
        let strict = shown_mm_s(&v, &n, 3, 200, 0.0, false);
        assert!(strict[1].is_nan() && strict[4].is_nan() && strict[0] == 1.0 && strict[3] == 10.0);
    }
}
