//! Checkpoint files: the full state of a run at a checkpoint time, so `granseg run --resume`
//! continues it exactly (layout in docs/hdf5-layout.md, "Checkpoint files").

use std::path::Path;

use glam::DVec3;
use granseg_physics::config::StageKind;
use granseg_physics::engine::EngineState;
use granseg_physics::run::{ObserverCheckpoint, RunCheckpoint, Series, StageRecord};
use granseg_physics::{Drive, EventCounts};

use crate::{Error, H5Reader, H5Writer, Result};

/// Identifies the layout version of a checkpoint file (root attribute `format`).
pub const CHECKPOINT_FORMAT: &str = "granseg-checkpoint/2";

fn xyz(v: &[DVec3]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

fn from_xyz(v: Vec<f64>) -> Vec<DVec3> {
    v.chunks(3).map(|c| DVec3::new(c[0], c[1], c[2])).collect()
}

fn counts_vec(c: &EventCounts) -> Vec<u64> {
    c.named().iter().map(|(_, v)| *v).collect()
}

fn counts_from(v: &[u64]) -> EventCounts {
    EventCounts { pair: v[0], wall: v[1], plate: v[2], plate_resting: v[3], lid: v[4], cell: v[5], stale: v[6] }
}

/// Write a checkpoint atomically, with the config it belongs to.
pub fn write_checkpoint(path: impl AsRef<Path>, config_toml: &str, cp: &RunCheckpoint) -> Result<()> {
    let w = H5Writer::create(path)?;
    let root = w.root();
    root.attr_str("format", CHECKPOINT_FORMAT)?
        .attr_str("config_toml", config_toml)?
        .attr_u64("stage", cp.stage as u64)?
        .attr_f64("stage_start_s", cp.stage_start_s)?
        .attr_f64("next_series_s", cp.next_series_s)?
        .attr_f64("next_stop_check_s", cp.next_stop_check_s)?;
    root.dataset("stage_counts_before", &counts_vec(&cp.stage_counts_before)[..], "1")?;

    let e = &cp.engine;
    let n = e.positions_m.len();
    let g = w.group("engine")?;
    g.attr_f64("time_s", e.time_s)?
        .attr_f64("amplitude_m", e.drive.amplitude_m)?
        .attr_f64("frequency_hz", e.drive.frequency_hz)?
        .attr_f64("origin_s", e.drive.origin_s)?
        .attr_f64("tc_s", e.tc_s)?;
    g.dataset_shaped("position", &xyz(&e.positions_m), &[n, 3], "m")?;
    g.dataset_shaped("velocity", &xyz(&e.velocities_m_s), &[n, 3], "m/s")?;
    g.dataset_shaped("angular_velocity", &xyz(&e.angular_velocities_rad_s), &[n, 3], "rad/s")?;
    let images: Vec<i32> = e.images.iter().flatten().copied().collect();
    g.dataset_shaped("images", &images, &[n, 3], "1")?;
    g.dataset("collision_counts", &e.collision_counts[..], "1")?;
    g.dataset("last_collision", &e.last_collision_s[..], "s")?;
    let fine: Vec<u32> = e.fine_cells.iter().flatten().copied().collect();
    let coarse: Vec<u32> = e.coarse_cells.iter().flatten().copied().collect();
    g.dataset_shaped("fine_cells", &fine, &[n, 3], "1")?;
    g.dataset_shaped("coarse_cells", &coarse, &[n, 3], "1")?;
    g.dataset("counts", &counts_vec(&e.counts)[..], "1")?;
    drop(g);

    let s = &cp.series;
    let g = w.group("series")?;
    g.dataset("time", &s.time_s[..], "s")?;
    g.dataset("energy_translational", &s.energy_translational_j[..], "J")?;
    g.dataset("energy_rotational", &s.energy_rotational_j[..], "J")?;
    let events: Vec<u64> = s.events.iter().flatten().copied().collect();
    g.dataset_shaped("events", &events, &[s.events.len(), 7], "1")?;
    drop(g);

    let g = w.group("records")?;
    g.attr_u64("count", cp.records.len() as u64)?;
    for (k, r) in cp.records.iter().enumerate() {
        let s = g.group(&format!("{k:02}"))?;
        s.attr_str("name", &r.name)?
            .attr_i64("stop", (r.kind == StageKind::Stop) as i64)?
            .attr_f64("frequency_hz", r.frequency_hz)?
            .attr_f64("amplitude_m", r.amplitude_m)?
            .attr_f64("start_s", r.start_s)?
            .attr_f64("end_s", r.end_s)?
            .attr_i64("came_to_rest", r.came_to_rest.map_or(-1, |b| b as i64))?
            .attr_f64("final_energy_per_particle_j", r.final_energy_per_particle_j)?;
        s.dataset("events", &counts_vec(&r.events)[..], "1")?;
    }
    drop(g);

    let g = w.group("observers")?;
    g.attr_u64("count", cp.observers.len() as u64)?;
    for (k, o) in cp.observers.iter().enumerate() {
        let s = g.group(&format!("{k:02}"))?;
        s.attr_f64("last_sample_s", o.last_sample_s)?
            .attr_f64("next_sample_s", o.next_sample_s)?
            .attr_i64("has_state", o.state.is_some() as i64)?;
        if let Some(state) = o.state.as_ref().filter(|s| !s.is_empty()) {
            s.dataset("state", &state[..], "1")?.describe("the observer's own state (opaque bytes)")?;
        }
    }
    drop(g);
    w.finish()
}

/// Read a checkpoint and the config TOML it was written with.
pub fn read_checkpoint(path: impl AsRef<Path>) -> Result<(String, RunCheckpoint)> {
    let r = H5Reader::open(path)?;
    let format = r.attr_str("/", "format")?;
    if format != CHECKPOINT_FORMAT {
        return Err(Error::TypeMismatch {
            file: r.path().to_path_buf(),
            object: "/@format".into(),
            expected: CHECKPOINT_FORMAT.into(),
            found: format,
        });
    }
    let grid = |name: &str| -> Result<Vec<[u32; 3]>> {
        Ok(r.read_vec::<u32>(name)?.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
    };
    let engine = EngineState {
        time_s: r.attr_f64("engine", "time_s")?,
        drive: Drive {
            amplitude_m: r.attr_f64("engine", "amplitude_m")?,
            frequency_hz: r.attr_f64("engine", "frequency_hz")?,
            origin_s: r.attr_f64("engine", "origin_s")?,
        },
        tc_s: r.attr_f64("engine", "tc_s")?,
        positions_m: from_xyz(r.read_vec("engine/position")?),
        velocities_m_s: from_xyz(r.read_vec("engine/velocity")?),
        angular_velocities_rad_s: from_xyz(r.read_vec("engine/angular_velocity")?),
        images: r.read_vec::<i32>("engine/images")?.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
        collision_counts: r.read_vec("engine/collision_counts")?,
        last_collision_s: r.read_vec("engine/last_collision")?,
        fine_cells: grid("engine/fine_cells")?,
        coarse_cells: grid("engine/coarse_cells")?,
        counts: counts_from(&r.read_vec::<u64>("engine/counts")?),
    };
    let events: Vec<u64> = r.read_vec("series/events")?;
    let series = Series {
        time_s: r.read_vec("series/time")?,
        energy_translational_j: r.read_vec("series/energy_translational")?,
        energy_rotational_j: r.read_vec("series/energy_rotational")?,
        events: events.chunks(7).map(|c| std::array::from_fn(|k| c[k])).collect(),
    };
    let mut records = Vec::new();
    for k in 0..r.attr_u64("records", "count")? as usize {
        let g = format!("records/{k:02}");
        let rest = r.attr_i64(&g, "came_to_rest")?;
        records.push(StageRecord {
            name: r.attr_str(&g, "name")?,
            kind: if r.attr_i64(&g, "stop")? == 1 { StageKind::Stop } else { StageKind::Shake },
            frequency_hz: r.attr_f64(&g, "frequency_hz")?,
            amplitude_m: r.attr_f64(&g, "amplitude_m")?,
            start_s: r.attr_f64(&g, "start_s")?,
            end_s: r.attr_f64(&g, "end_s")?,
            events: counts_from(&r.read_vec::<u64>(&format!("{g}/events"))?),
            came_to_rest: if rest < 0 { None } else { Some(rest == 1) },
            final_energy_per_particle_j: r.attr_f64(&g, "final_energy_per_particle_j")?,
        });
    }
    let mut observers = Vec::new();
    for k in 0..r.attr_u64("observers", "count")? as usize {
        let g = format!("observers/{k:02}");
        let state = if r.attr_i64(&g, "has_state")? == 1 {
            Some(if r.kind(&format!("{g}/state"))?.is_some() {
                r.read_vec::<u8>(&format!("{g}/state"))?
            } else {
                Vec::new()
            })
        } else {
            None
        };
        observers.push(ObserverCheckpoint {
            state,
            last_sample_s: r.attr_f64(&g, "last_sample_s")?,
            next_sample_s: r.attr_f64(&g, "next_sample_s")?,
        });
    }
    let cp = RunCheckpoint {
        stage: r.attr_u64("/", "stage")? as usize,
        stage_start_s: r.attr_f64("/", "stage_start_s")?,
        stage_counts_before: counts_from(&r.read_vec::<u64>("stage_counts_before")?),
        next_series_s: r.attr_f64("/", "next_series_s")?,
        next_stop_check_s: r.attr_f64("/", "next_stop_check_s")?,
        records,
        series,
        engine,
        observers,
    };
    Ok((r.attr_str("/", "config_toml")?, cp))
}
