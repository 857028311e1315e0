//! The run file: what `granseg run` writes (layout in docs/hdf5-layout.md, "Run files").

use std::path::Path;

use granseg_observables::segregation::SegregationState;
use granseg_observables::{Dataset, Values};
use granseg_physics::config::StageKind;
use granseg_physics::run::StageRecord;
use granseg_physics::{EventCounts, RunOutput};
use ndarray::ArrayView1;

use crate::{Error, GroupWriter, H5Reader, H5Writer, Result};

/// Identifies the layout version of a run file (root attribute `format`): version 2 keeps the
/// stage log and the event counts of the time series as parallel 1-D datasets (one per column,
/// a table pandas loads in one line) and stores species and stage kinds as HDF5 enumerations.
pub const RUN_FORMAT: &str = "granseg-run/2";

/// The first layout: one group of scalar attributes per stage (`/stages/NN`), the event counts
/// of the series as one T×7 array (`/series/events`, column names in its attribute `columns`),
/// species as plain `uint8`. [`read_stage_log`] still reads it.
pub const RUN_FORMAT_V1: &str = "granseg-run/1";

/// The species of `/final_state/species`, an HDF5 enumeration over `uint8` (h5py reads the
/// integers; `h5py.check_enum_dtype` gives the names).
#[derive(hdf5::H5Type, Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
#[allow(non_camel_case_types)] // the member names as h5py shows them
enum SpeciesCode {
    large = 0,
    small = 1,
}

/// The kind of a stage in `/stages/kind`, an HDF5 enumeration over `uint8`.
#[derive(hdf5::H5Type, Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
#[allow(non_camel_case_types)] // the member names as h5py shows them
enum StageCode {
    shake = 0,
    stop = 1,
}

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

/// The stage log of a run file, of either layout ([`RUN_FORMAT`], [`RUN_FORMAT_V1`]); another
/// `format` (or none) is an [`Error::UnsupportedFormat`] that names it.
pub fn read_stage_log(r: &H5Reader) -> Result<Vec<StageRecord>> {
    let format =
        if r.attr_names("/")?.iter().any(|n| n == "format") { r.attr_str("/", "format")? } else { String::new() };
    let kind_of = |code: u64, at: &str| match code {
        0 => Ok(StageKind::Shake),
        1 => Ok(StageKind::Stop),
        _ => Err(Error::TypeMismatch {
            file: r.path().to_path_buf(),
            object: at.to_owned(),
            expected: "stage kind 0 (shake) or 1 (stop)".into(),
            found: code.to_string(),
        }),
    };
    let kinds = EventCounts::default().named().map(|(name, _)| name);
    let counts = |v: [u64; 7]| EventCounts {
        pair: v[0],
        wall: v[1],
        plate: v[2],
        plate_resting: v[3],
        lid: v[4],
        cell: v[5],
        stale: v[6],
    };
    match format.as_str() {
        RUN_FORMAT => {
            let f = |name: &str| r.read_vec::<f64>(&format!("stages/{name}"));
            let names = r.read_strings("stages/name")?;
            let kind = r.read_vec::<u8>("stages/kind")?;
            let (freq, amp, start, end, energy) =
                (f("frequency_hz")?, f("amplitude_m")?, f("start_s")?, f("end_s")?, f("final_energy_per_particle_j")?);
            let rest = r.read_vec::<i64>("stages/came_to_rest")?;
            let mut events = Vec::new();
            for name in kinds {
                events.push(r.read_vec::<u64>(&format!("stages/events_{name}"))?);
            }
            let n = names.len();
            let lengths = [kind.len(), freq.len(), amp.len(), start.len(), end.len(), energy.len(), rest.len()];
            if lengths.iter().chain(events.iter().map(Vec::len).collect::<Vec<_>>().iter()).any(|&l| l != n) {
                return Err(Error::ShapeMismatch {
                    file: r.path().to_path_buf(),
                    object: "/stages".into(),
                    len: n,
                    shape: lengths.to_vec(),
                });
            }
            (0..n)
                .map(|k| {
                    Ok(StageRecord {
                        name: names[k].clone(),
                        kind: kind_of(u64::from(kind[k]), "/stages/kind")?,
                        frequency_hz: freq[k],
                        amplitude_m: amp[k],
                        start_s: start[k],
                        end_s: end[k],
                        events: counts(std::array::from_fn(|c| events[c][k])),
                        came_to_rest: (rest[k] >= 0).then_some(rest[k] == 1),
                        final_energy_per_particle_j: energy[k],
                    })
                })
                .collect()
        }
        RUN_FORMAT_V1 => r
            .members("stages")?
            .iter()
            .map(|k| {
                let g = format!("stages/{k}");
                let attrs = r.attr_names(&g)?;
                let kind = match r.attr_str(&g, "kind")?.as_str() {
                    "shake" => 0,
                    "stop" => 1,
                    _ => u64::MAX,
                };
                let mut events = [0; 7];
                for (c, name) in kinds.iter().enumerate() {
                    events[c] = r.attr_u64(&g, &format!("events_{name}"))?;
                }
                let came_to_rest = if attrs.iter().any(|a| a == "came_to_rest") {
                    Some(r.attr_i64(&g, "came_to_rest")? == 1)
                } else {
                    None
                };
                Ok(StageRecord {
                    name: r.attr_str(&g, "name")?,
                    kind: kind_of(kind, &format!("/{g}@kind"))?,
                    frequency_hz: r.attr_f64(&g, "frequency_hz")?,
                    amplitude_m: r.attr_f64(&g, "amplitude_m")?,
                    start_s: r.attr_f64(&g, "start_s")?,
                    end_s: r.attr_f64(&g, "end_s")?,
                    events: counts(events),
                    came_to_rest,
                    final_energy_per_particle_j: r.attr_f64(&g, "final_energy_per_particle_j")?,
                })
            })
            .collect(),
        _ => Err(Error::UnsupportedFormat {
            file: r.path().to_path_buf(),
            found: format,
            supported: format!("{RUN_FORMAT}, {RUN_FORMAT_V1}"),
        }),
    }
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
    let species: Vec<SpeciesCode> = s
        .species
        .iter()
        .map(|&sp| match sp {
            granseg_physics::Species::Large => SpeciesCode::large,
            granseg_physics::Species::Small => SpeciesCode::small,
        })
        .collect();
    fs.dataset_h5("species", ArrayView1::from(&species[..]), "1")?
        .describe("species of each particle, an enumeration: 0 = large, 1 = small")?;
    fs.dataset("radius", &s.radii_m[..], "m")?.describe("particle radii")?;
    drop(fs);

    // The time series: parallel 1-D datasets of length T, one per column.
    let series = &out.series;
    let g = w.group("series")?;
    g.dataset("time", &series.time_s[..], "s")?.describe("sample times")?;
    g.dataset("energy_translational", &series.energy_translational_j[..], "J")?
        .describe("translational kinetic energy of all particles")?;
    g.dataset("energy_rotational", &series.energy_rotational_j[..], "J")?
        .describe("rotational kinetic energy of all particles")?;
    for (k, (name, _)) in out.counts.named().iter().enumerate() {
        let column: Vec<u64> = series.events.iter().map(|row| row[k]).collect();
        g.dataset(&format!("events_{name}"), &column[..], "1")?
            .describe(&format!("cumulative {} events at the sample time", name.replace('_', " ")))?;
    }
    drop(g);

    let totals = w.group("events")?;
    for (name, value) in out.counts.named() {
        totals.attr_u64(name, value)?;
    }
    drop(totals);

    // The stage log: parallel 1-D datasets of length S, one row per stage in order.
    let log = w.group("stages")?;
    let st = &out.stages;
    let names: Vec<&str> = st.iter().map(|s| s.name.as_str()).collect();
    log.dataset_strings("name", &names, "1")?.describe("stage name")?;
    let kinds: Vec<StageCode> = st
        .iter()
        .map(|s| match s.kind {
            StageKind::Shake => StageCode::shake,
            StageKind::Stop => StageCode::stop,
        })
        .collect();
    log.dataset_h5("kind", ArrayView1::from(&kinds[..]), "1")?
        .describe("stage kind, an enumeration: 0 = shake, 1 = stop")?;
    let column = |f: fn(&StageRecord) -> f64| -> Vec<f64> { st.iter().map(f).collect() };
    log.dataset("frequency_hz", &column(|s| s.frequency_hz)[..], "Hz")?.describe("drive frequency")?;
    log.dataset("amplitude_m", &column(|s| s.amplitude_m)[..], "m")?.describe("drive amplitude")?;
    log.dataset("start_s", &column(|s| s.start_s)[..], "s")?.describe("start time of the stage")?;
    log.dataset("end_s", &column(|s| s.end_s)[..], "s")?.describe("end time of the stage")?;
    log.dataset("final_energy_per_particle_j", &column(|s| s.final_energy_per_particle_j)[..], "J")?
        .describe("kinetic energy (translational + rotational) per particle at the end of the stage")?;
    let rest: Vec<i64> = st.iter().map(|s| s.came_to_rest.map_or(-1, i64::from)).collect();
    log.dataset("came_to_rest", &rest[..], "1")?
        .describe("stop stages: 1 if the rest criterion was met, 0 if not; -1 for a shake stage")?;
    for (k, (name, _)) in out.counts.named().iter().enumerate() {
        let events: Vec<u64> = st.iter().map(|s| s.events.named()[k].1).collect();
        log.dataset(&format!("events_{name}"), &events[..], "1")?
            .describe(&format!("{} events during the stage", name.replace('_', " ")))?;
    }
    drop(log);

    for d in observers {
        let (group, name) = match d.name.rsplit_once('/') {
            Some((g, n)) => (format!("observers/{g}"), n),
            None => ("observers".to_string(), d.name.as_str()),
        };
        write_dataset(&w.group(&group)?, name, d)?;
    }
    w.finish()
}

/// Write `d` as the dataset `name` of `g`: its values in their shape, its units and
/// description, and the attribute `missing` where it says what a NaN means.
pub fn write_dataset(g: &GroupWriter<'_>, name: &str, d: &Dataset) -> Result<()> {
    let out = match &d.values {
        Values::F64(a) => g.dataset(name, a.view(), &d.units)?,
        Values::U8(a) => g.dataset(name, a.view(), &d.units)?,
    };
    out.describe(&d.description)?;
    if let Some(m) = &d.missing {
        out.attr_str("missing", m)?;
    }
    Ok(())
}
