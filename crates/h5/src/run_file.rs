//! The run file: what `granseg run` writes (layout in docs/hdf5-layout.md, "Run files").

use std::path::Path;

use granseg_observables::Dataset;
use granseg_observables::segregation::SegregationState;
use granseg_physics::RunOutput;
use granseg_physics::config::StageKind;

use crate::{H5Writer, Result};

/// Identifies the layout version of a run file (root attribute `format`).
pub const RUN_FORMAT: &str = "granseg-run/1";

/// Provenance stored with every run.
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance<'a> {
    /// The full configuration as TOML text.
    pub config_toml: &'a str,
    /// Master seed.
    pub seed: u64,
    /// granseg version.
    pub version: &'a str,
    /// Git revision of the build ("unknown" outside a checkout).
    pub git_revision: &'a str,
}

fn xyz(v: &[glam::DVec3]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

/// Write a run file atomically: final state, time series, stage log, config and seed, and the
/// segregation state of the final state by the height rule (attributes `n_top`, `n_bottom`, `p` of
/// `/final_state`), and the results of the attached observers under `/observers/` (each dataset's path-like name, e.g.
/// `profiles/number_density_large`, becomes `/observers/profiles/number_density_large`).
pub fn write_run_file(
    path: impl AsRef<Path>,
    provenance: &Provenance<'_>,
    out: &RunOutput,
    segregation: &SegregationState,
    observers: &[Dataset],
) -> Result<()> {
    let w = H5Writer::create(path)?;
    let root = w.root();
    root.attr_str("format", RUN_FORMAT)?
        .attr_str("config_toml", provenance.config_toml)?
        .attr_u64("seed", provenance.seed)?
        .attr_str("granseg_version", provenance.version)?
        .attr_str("git_revision", provenance.git_revision)?;

    let s = &out.final_state;
    let n = s.positions_m.len();
    let fs = w.group("final_state")?;
    fs.attr_f64("time_s", s.time_s)?
        .attr_u64("n_top", segregation.n_top as u64)?
        .attr_u64("n_bottom", segregation.n_bottom as u64)?
        .attr_f64("p", segregation.p)?;
    fs.dataset_shaped("position", &xyz(&s.positions_m), &[n, 3], "m")?
        .describe("particle centres (x, y, z); z = 0 is the plate at rest")?;
    fs.dataset_shaped("velocity", &xyz(&s.velocities_m_s), &[n, 3], "m/s")?.describe("particle velocities")?;
    fs.dataset_shaped("angular_velocity", &xyz(&s.angular_velocities_rad_s), &[n, 3], "rad/s")?
        .describe("particle angular velocities")?;
    let species: Vec<u8> = s.species.iter().map(|&sp| sp as u8).collect();
    fs.dataset("species", &species[..], "1")?.describe("0 = large, 1 = small")?;
    fs.dataset("radius", &s.radii_m[..], "m")?.describe("particle radii")?;
    drop(fs);

    let series = &out.series;
    let g = w.group("series")?;
    g.dataset("time", &series.time_s[..], "s")?;
    g.dataset("energy_translational", &series.energy_translational_j[..], "J")?
        .describe("translational kinetic energy of all particles")?;
    g.dataset("energy_rotational", &series.energy_rotational_j[..], "J")?
        .describe("rotational kinetic energy of all particles")?;
    let names: Vec<&str> = out.counts.named().iter().map(|(name, _)| *name).collect();
    let events: Vec<u64> = series.events.iter().flatten().copied().collect();
    g.dataset_shaped("events", &events, &[series.events.len(), names.len()], "1")?
        .describe("cumulative events by kind; columns named by the attribute `columns`")?
        .attr_str("columns", &names.join(","))?;
    drop(g);

    let totals = w.group("events")?;
    for (name, value) in out.counts.named() {
        totals.attr_u64(name, value)?;
    }
    drop(totals);

    let log = w.group("stages")?;
    log.attr_u64("count", out.stages.len() as u64)?;
    for (k, st) in out.stages.iter().enumerate() {
        let g = log.group(&format!("{k:02}"))?;
        g.attr_str("name", &st.name)?
            .attr_str(
                "kind",
                match st.kind {
                    StageKind::Shake => "shake",
                    StageKind::Stop => "stop",
                },
            )?
            .attr_f64("frequency_hz", st.frequency_hz)?
            .attr_f64("amplitude_m", st.amplitude_m)?
            .attr_f64("start_s", st.start_s)?
            .attr_f64("end_s", st.end_s)?
            .attr_f64("final_energy_per_particle_j", st.final_energy_per_particle_j)?;
        if let Some(rest) = st.came_to_rest {
            g.attr_i64("came_to_rest", rest as i64)?;
        }
        for (name, value) in st.events.named() {
            g.attr_u64(&format!("events_{name}"), value)?;
        }
    }
    drop(log);

    for d in observers {
        let (group, name) = match d.name.rsplit_once('/') {
            Some((g, n)) => (format!("observers/{g}"), n),
            None => ("observers".to_string(), d.name.as_str()),
        };
        let g = w.group(&group)?;
        g.dataset_shaped(name, &d.values, &d.shape, &d.units)?.describe(&d.description)?;
    }
    w.finish()
}
