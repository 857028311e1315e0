//! The coarse-grained flow field: the mean velocity of each species in square cells of two
//! vertical planes, v(x, z) (averaged over y) and v(y, z) (averaged over x), with the number of
//! particle-samples per cell.
//!
//! It shows the convection rolls of the paper's §V C ("downwards at the sidewalls and upwards in
//! the center", Fig. 8) and whether periodic lateral boundaries form rolls of their own. A
//! particle-sample enters the cell that holds its centre; the mean is Σ v / N over the samples of
//! the cell (what a tracking camera averaging over particles records), NaN where N = 0. Heights
//! are measured from `ContainerView::floor_m`, the lowest plate position, in rows of the cell
//! side; across, the container's width at the first sample is divided evenly into as many
//! columns as cells of that side fill it (rounded up). Particles above the range (or below the
//! floor) are counted as outside and left out.
//!
//! Beside the two planes it keeps the vertical flux by location: zones of the distance of a
//! centre to the nearest side of the container, min(x, l_x − x, y, l_y − y), in steps of the cell
//! side (zone 0 touches the side walls, the last one holds the centre). Per species and zone it
//! sums v_z over the particle-samples in the height range; Σ v_z / samples is the zone's net
//! vertical transport (m/s: the rate at which the summed heights of its particles grow), which
//! sampled over all phases is the convection roll's up- and downflow without the bed's
//! collective motion (a particle that ends a cycle where it began adds nothing). With periodic
//! lateral boundaries the "sides" are the box edges, where nothing is special: a flat profile
//! is the expectation.

use granseg_physics::{Observer, Sampling, StateView};

use crate::dataset::{Dataset, Datasets, join};
use crate::error::{Error, positive};
use crate::profiles::SPECIES_NAMES;

/// Largest number of cells of one plane (each cell holds 3 sums per species).
pub const MAX_CELLS: usize = 1 << 20;

/// Sums of one plane: per species and cell, Σ v_horizontal, Σ v_z and the count.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Plane {
    columns: usize,
    sum_u: [Vec<f64>; 2],
    sum_w: [Vec<f64>; 2],
    count: [Vec<u64>; 2],
}

impl Plane {
    fn new(columns: usize, rows: usize) -> Plane {
        let n = columns * rows;
        Plane {
            columns,
            sum_u: [vec![0.0; n], vec![0.0; n]],
            sum_w: [vec![0.0; n], vec![0.0; n]],
            count: [vec![0; n], vec![0; n]],
        }
    }

    fn add(&mut self, species: usize, column: usize, row: usize, u: f64, w: f64) {
        let k = row * self.columns + column;
        self.sum_u[species][k] += u;
        self.sum_w[species][k] += w;
        self.count[species][k] += 1;
    }

    fn means(&self, species: usize) -> (Vec<f64>, Vec<f64>) {
        let c = &self.count[species];
        let mean = |s: &[f64]| s.iter().zip(c).map(|(v, &n)| if n > 0 { v / n as f64 } else { f64::NAN }).collect();
        (mean(&self.sum_u[species]), mean(&self.sum_w[species]))
    }
}

/// Sums of the vertical flux by distance to the nearest side: per species and zone Σ v_z and
/// the count.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Zones {
    sum_w: [Vec<f64>; 2],
    count: [Vec<u64>; 2],
}

impl Zones {
    fn new(n: usize) -> Zones {
        Zones { sum_w: [vec![0.0; n], vec![0.0; n]], count: [vec![0; n], vec![0; n]] }
    }

    fn len(&self) -> usize {
        self.count[0].len()
    }
}

/// Number of zones of width `cell` from the sides of an `lx` × `ly` rectangle to its centre.
fn zone_count(cell: f64, lx: f64, ly: f64) -> usize {
    ((0.5 * lx.min(ly) / cell).ceil() as usize).clamp(1, MAX_CELLS)
}

/// Horizontal area of zone `k` (distance to the nearest side in [k·cell, (k+1)·cell), the last
/// zone up to the centre) of an `lx` × `ly` rectangle, in m².
fn zone_area(k: usize, n: usize, cell: f64, lx: f64, ly: f64) -> f64 {
    let inner = |a: f64| {
        let a = a.min(0.5 * lx.min(ly));
        (lx - 2.0 * a) * (ly - 2.0 * a)
    };
    let outer = inner(k as f64 * cell);
    if k + 1 == n { outer } else { outer - inner((k + 1) as f64 * cell) }
}

/// Streaming mean velocity field in the x–z and y–z planes, per species.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FlowField {
    sampling: Sampling,
    cell_m: f64,
    height_m: f64,
    /// Lateral extents (x, y) of the cells, from the first sample's container.
    extent_m: Option<[f64; 2]>,
    rows: usize,
    xz: Option<Plane>,
    yz: Option<Plane>,
    zones: Option<Zones>,
    samples: u64,
    outside: u64,
}

impl FlowField {
    /// Square cells of side `cell_m` up to `height_m` above the floor, sampled as `sampling` says.
    /// The lateral cell counts follow from the container at the first sample (the cells span it).
    pub fn new(cell_m: f64, height_m: f64, sampling: Sampling) -> Result<Self, Error> {
        positive("flow_field", "cell_m", cell_m)?;
        positive("flow_field", "height_m", height_m)?;
        let rows = (height_m / cell_m).ceil();
        if !(rows >= 1.0 && rows <= MAX_CELLS as f64) {
            return Err(Error::invalid("flow_field", "height_m", height_m, "at most 2^20 cells of height"));
        }
        Ok(FlowField {
            sampling,
            cell_m,
            height_m,
            extent_m: None,
            rows: rows as usize,
            xz: None,
            yz: None,
            zones: None,
            samples: 0,
            outside: 0,
        })
    }

    /// Cell side, in metres.
    pub fn cell_m(&self) -> f64 {
        self.cell_m
    }

    /// Samples taken, and particle-samples that fell outside the cells.
    pub fn samples(&self) -> (u64, u64) {
        (self.samples, self.outside)
    }

    /// Columns of the x–z and y–z planes (0 before the first sample).
    pub fn columns(&self) -> [usize; 2] {
        [self.xz.as_ref().map_or(0, |p| p.columns), self.yz.as_ref().map_or(0, |p| p.columns)]
    }

    /// Rows (height cells) of both planes.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Mean (v_x, v_z) in the x–z plane for `species` (index `Species::index()`), row-major
    /// (row = height cell, column = x cell), in m/s; NaN in empty cells.
    pub fn mean_xz(&self, species: usize) -> Option<(Vec<f64>, Vec<f64>)> {
        self.xz.as_ref().map(|p| p.means(species))
    }

    /// Mean (v_y, v_z) in the y–z plane, as [`FlowField::mean_xz`].
    pub fn mean_yz(&self, species: usize) -> Option<(Vec<f64>, Vec<f64>)> {
        self.yz.as_ref().map(|p| p.means(species))
    }

    /// Number of wall-distance zones (0 before the first sample).
    pub fn zones(&self) -> usize {
        self.zones.as_ref().map_or(0, Zones::len)
    }

    /// Net vertical transport per zone for `species`: Σ v_z over the zone's particle-samples
    /// divided by the number of samples, in m/s (zone 0 at the side walls).
    pub fn zone_transport(&self, species: usize) -> Option<Vec<f64>> {
        let n = self.samples.max(1) as f64;
        self.zones.as_ref().map(|z| z.sum_w[species].iter().map(|s| s / n).collect())
    }

    /// Mean v_z per particle-sample in each zone for `species`, in m/s; NaN where empty.
    pub fn zone_mean_vz(&self, species: usize) -> Option<Vec<f64>> {
        self.zones.as_ref().map(|z| {
            z.sum_w[species]
                .iter()
                .zip(&z.count[species])
                .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
                .collect()
        })
    }

    /// Particle-samples per zone for `species`.
    pub fn zone_counts(&self, species: usize) -> Option<&[u64]> {
        self.zones.as_ref().map(|z| z.count[species].as_slice())
    }

    /// Particle-samples per cell of the x–z plane for `species`.
    pub fn counts_xz(&self, species: usize) -> Option<&[u64]> {
        self.xz.as_ref().map(|p| p.count[species].as_slice())
    }

    fn lay_out(&mut self, lx: f64, ly: f64) {
        let columns = |l: f64| ((l / self.cell_m).ceil() as usize).clamp(1, MAX_CELLS / self.rows.max(1));
        self.extent_m = Some([lx, ly]);
        self.xz = Some(Plane::new(columns(lx), self.rows));
        self.yz = Some(Plane::new(columns(ly), self.rows));
        self.zones = Some(Zones::new(zone_count(self.cell_m, lx, ly)));
    }
}

impl Observer for FlowField {
    fn sampling(&self) -> Sampling {
        self.sampling
    }

    fn observe(&mut self, view: &StateView<'_>) {
        let c = &view.container;
        if self.extent_m.is_none() {
            self.lay_out(c.lx_m, c.ly_m);
        }
        let [lx, ly] = self.extent_m.unwrap_or([c.lx_m, c.ly_m]);
        self.samples += 1;
        let (Some(xz), Some(yz), Some(zones)) = (self.xz.as_mut(), self.yz.as_mut(), self.zones.as_mut()) else {
            return;
        };
        let last_zone = zones.len() - 1;
        let cell = |v: f64, extent: f64, n: usize| -> Option<usize> {
            (v >= 0.0 && v < extent).then(|| ((v / extent * n as f64) as usize).min(n - 1))
        };
        for i in 0..view.len() {
            let r = view.positions_m[i];
            let v = view.velocities_m_s[i];
            let h = r.z - c.floor_m;
            let row = if h >= 0.0 && h < self.height_m {
                Some(((h / self.cell_m) as usize).min(self.rows - 1))
            } else {
                None
            };
            match (row, cell(r.x, lx, xz.columns), cell(r.y, ly, yz.columns)) {
                (Some(row), Some(cx), Some(cy)) => {
                    let s = view.species[i].index();
                    xz.add(s, cx, row, v.x, v.z);
                    yz.add(s, cy, row, v.y, v.z);
                    let to_side = r.x.min(lx - r.x).min(r.y).min(ly - r.y);
                    let zone = ((to_side / self.cell_m) as usize).min(last_zone);
                    zones.sum_w[s][zone] += v.z;
                    zones.count[s][zone] += 1;
                }
                _ => self.outside += 1,
            }
        }
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        crate::state::save(self)
    }

    fn restore_state(&mut self, state: &[u8]) -> Result<(), String> {
        crate::state::restore(self, state)
    }
}

impl Datasets for FlowField {
    fn datasets(&self, prefix: &str) -> Vec<Dataset> {
        let mut out = vec![
            Dataset::scalar(&join(prefix, "cell"), "m", "side of the square cells", self.cell_m),
            Dataset::scalar(&join(prefix, "samples"), "1", "samples taken", self.samples as f64),
            Dataset::scalar(&join(prefix, "outside"), "1", "particle-samples outside the cells", self.outside as f64),
            Dataset::vector(
                &join(prefix, "height"),
                "m",
                "cell centre heights above the lowest plate position",
                (0..self.rows).map(|k| (k as f64 + 0.5) * self.cell_m).collect(),
            ),
        ];
        let Some([lx, ly]) = self.extent_m else { return out };
        if let Some(z) = &self.zones {
            let n = z.len();
            out.push(Dataset::vector(
                &join(prefix, "zones/wall_distance"),
                "m",
                "lower edge of each zone: distance of a centre to the nearest side of the container",
                (0..n).map(|k| k as f64 * self.cell_m).collect(),
            ));
            out.push(Dataset::vector(
                &join(prefix, "zones/area"),
                "m^2",
                "horizontal area of each zone",
                (0..n).map(|k| zone_area(k, n, self.cell_m, lx, ly)).collect(),
            ));
            for (s, name) in SPECIES_NAMES.iter().enumerate() {
                out.push(Dataset::vector(
                    &join(prefix, &format!("zones/transport_{name}")),
                    "m/s",
                    "net vertical transport per zone: sum of v_z over its particle-samples / samples",
                    self.zone_transport(s).unwrap_or_default(),
                ));
                out.push(Dataset::vector(
                    &join(prefix, &format!("zones/vz_{name}")),
                    "m/s",
                    "mean v_z per particle-sample in each zone; NaN where empty",
                    self.zone_mean_vz(s).unwrap_or_default(),
                ));
                out.push(Dataset::vector(
                    &join(prefix, &format!("zones/count_{name}")),
                    "1",
                    "particle-samples per zone",
                    z.count[s].iter().map(|&c| c as f64).collect(),
                ));
            }
        }
        for (plane, axis, extent, p) in [("xz", "x", lx, &self.xz), ("yz", "y", ly, &self.yz)] {
            let Some(p) = p else { continue };
            let n = p.columns;
            out.push(Dataset::vector(
                &join(prefix, axis),
                "m",
                &format!("cell centres in {axis} (the plane {plane})"),
                (0..n).map(|k| (k as f64 + 0.5) * extent / n as f64).collect(),
            ));
            for (s, name) in SPECIES_NAMES.iter().enumerate() {
                let (u, w) = p.means(s);
                let shape = vec![self.rows, n];
                let with = |field: &str, units: &str, description: String, values: Vec<f64>| {
                    let at = join(prefix, &format!("{plane}/{field}_{name}"));
                    Dataset::shaped(&at, units, &description, shape.clone(), values)
                };
                out.push(with(
                    &format!("v{axis}"),
                    "m/s",
                    format!("mean v_{axis} per cell (height × {axis}); NaN where empty"),
                    u,
                ));
                out.push(with("vz", "m/s", format!("mean v_z per cell (height × {axis}); NaN where empty"), w));
                out.push(with(
                    "count",
                    "1",
                    format!("particle-samples per cell (height × {axis})"),
                    p.count[s].iter().map(|&c| c as f64).collect(),
                ));
            }
        }
        out
    }
}
