//! The paper's calibration of the height rule's cutoffs against the image counts (§IV C: the
//! cutoffs were "determined by making images of the simulation results … which were then analyzed
//! in the same fashion as in the experiment. The cutoff values used minimized the difference
//! between the two methods").
//!
//! Input: for each state (the final state of one run), the heights of its large spheres, the mean
//! height of its small ones, the counts the counter found in its top and bottom views, and the
//! group (drive) it belongs to ([`CalibrationState`]). Over a grid of bottom cutoffs `b` and top
//! cutoffs `t` (units of d_L, as [`HeightRule`]) two differences between the methods are computed:
//!
//! - the **count mismatch**, the root mean square over states of the count differences,
//!   `M(b, t) = √( (1/N) Σ_states [ (n_b(b) − n_b^img)² + (n_t(t) − n_t^img)² ] )`, in particles,
//!   with `n_b(b)`, `n_t(t)` the height rule's counts;
//! - the **p mismatch**, the root mean square over groups of the difference of the two methods'
//!   p = n_t/(n_t + n_b), each p of the group's mean counts (as the paper's figures average runs),
//!   `D(b, t) = √( (1/G) Σ_groups [ p_heights(b, t) − p_images ]² )`; a group whose height counts
//!   are both zero at (b, t) counts as a difference of 1.
//!
//! The [`Objective`] says which is minimised. [`Objective::Counts`] matches each view's count,
//! as the paper's Fig. 3 compares n_t and n_b of the two methods (the same particles counted):
//! `n_b` depends only on `b` and `n_t` only on `t`, so each cutoff is fitted to its own view, and
//! the optimum is the midpoint of the grid interval where `M` is least (counts are step functions
//! of the cutoffs). [`Objective::P`] matches only the ratio p, drive by drive; it has no separate
//! axes, so the optimum is the grid point of least `D`, ties broken by the least `M`. Agreement
//! in p alone can come from errors that cancel between the views (docs/imaging.md measures it).
//!
//! The top count has two forms ([`TopRule`]): the paper's, a large sphere whose centre is more
//! than `t` above the small spheres' mean height, and the **cover rule**, a large sphere over
//! whose central disk ([`COVER_DISK_RADII`] of its radius about its axis, about the size of the
//! point light's highlight, by which the counter finds a sphere) the spheres above it rise at most
//! `t` above its apex ([`CalibrationState::cover_depths`]). The paper's bottom rule (a centre within `b` of
//! the base) is the same in both.
//!
//! Its uncertainty is the spread of the optimum over bootstrap resamples of the states (runs drawn
//! with replacement). Whether it carries over to drives it was not fitted on is measured by
//! leaving each group out in turn: the cutoffs calibrated on the other groups give the held-out
//! group's |Δp| ([`GroupComparison::dp_held_out`]).

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::error::{Error, Result};
use crate::geometry::{SizeClass, Sizes, Sphere};
use crate::validate::{HeightRule, TopBottom};

/// What the calibration needs of one state: heights in units of d_L and the image counts.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationState {
    /// Name of the state (the run file or run key), for messages.
    pub name: String,
    /// Group the state belongs to for the per-group comparison (e.g. the drive `15 Hz, Γ 2.5`).
    pub group: String,
    /// Centre heights of the large spheres above the base, units of d_L.
    pub large_heights: Vec<f64>,
    /// Mean centre height of the small spheres above the base, units of d_L (`None` without
    /// small spheres: then none is "top", [`HeightRule::counts`]).
    pub small_mean: Option<f64>,
    /// n_t, n_b found by the counter in the top and bottom views.
    pub images: TopBottom,
    /// Per large sphere (in the order of `large_heights`), how far the spheres above it rise
    /// above its apex over its central disk, units of d_L ([`cover_depth`]; −∞ where nothing
    /// lies above that disk).
    pub cover_depths: Vec<f64>,
}

/// Which large spheres the height rule counts at the top (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TopRule {
    /// The paper's: centre more than `t` above the small spheres' mean height.
    #[default]
    SmallMean,
    /// The cover rule: the spheres above rise at most `t` above the apex over the central disk
    /// ([`CalibrationState::cover_depths`]).
    Cover,
}

impl TopRule {
    /// The name used on the command line and in files: `small-mean` or `cover`.
    pub fn as_str(self) -> &'static str {
        match self {
            TopRule::SmallMean => "small-mean",
            TopRule::Cover => "cover",
        }
    }
}

/// Radius of the central disk over which [`cover_depth`] measures the cover, in radii of the
/// sphere. The counter finds a sphere by the point light's highlight near its apex and keeps it
/// when half the highlight shows, so what matters is what lies over the middle of the sphere, not
/// over its rim. Measured on the quick preset's final states (docs/imaging.md): the cover rule's
/// count mismatch against the images is least about a quarter of the radius (5.4 particles per
/// run at R/2, 3.0 at R/4 at d_L/d_S = 2; 4.5 and 2.4 at 1.5, a ratio the choice was not made on);
/// a point (no disk) misses the spheres that cover the highlight beside the apex.
pub const COVER_DISK_RADII: f64 = 0.25;

/// How far the spheres of `spheres` that lie higher than `sphere` rise above its apex over its
/// central disk (radius [`COVER_DISK_RADII`] · R about its vertical axis), metres: the largest over those spheres of
/// their upper surface's height at the point of that disk nearest their own axis, less the apex
/// z + R. −∞ when no higher sphere reaches over the disk. `period` (the box's lateral sides,
/// metres) takes the nearest periodic image of each neighbour; `None` for walls. The sphere itself
/// (same id) is skipped.
///
/// What it measures: a large sphere of the top layer with a small one resting on its apex is
/// covered by one small diameter (d_S); buried under a layer of small ones, by more; the top view
/// shows most of the disk of a sphere covered by less than about d_S.
pub fn cover_depth(sphere: &Sphere, spheres: &[Sphere], period: Option<[f64; 2]>) -> f64 {
    let half = COVER_DISK_RADII * sphere.radius;
    let apex = sphere.center[2] + sphere.radius;
    let mut depth = f64::NEG_INFINITY;
    for o in spheres {
        if o.id == sphere.id || o.center[2] <= sphere.center[2] {
            continue;
        }
        let mut d = [o.center[0] - sphere.center[0], o.center[1] - sphere.center[1]];
        if let Some(p) = period {
            for k in 0..2 {
                d[k] -= p[k] * (d[k] / p[k]).round();
            }
        }
        let u = (d[0].hypot(d[1]) - half).max(0.0);
        if u < o.radius {
            depth = depth.max(o.center[2] + (o.radius * o.radius - u * u).sqrt() - apex);
        }
    }
    depth
}

impl CalibrationState {
    /// The state of `spheres` (classes from the diameters), heights above `base_z` (metres);
    /// `period` the lateral sides of a periodic box (metres), `None` for walls ([`cover_depth`]).
    pub fn from_spheres(
        name: &str,
        group: &str,
        spheres: &[Sphere],
        sizes: &Sizes,
        base_z: f64,
        period: Option<[f64; 2]>,
        images: TopBottom,
    ) -> CalibrationState {
        let h = |s: &Sphere| (s.center[2] - base_z) / sizes.d_large;
        let class = |s: &Sphere| sizes.classify_diameter(2.0 * s.radius);
        let small: Vec<f64> = spheres.iter().filter(|s| class(s) == SizeClass::Small).map(h).collect();
        let small_mean = (!small.is_empty()).then(|| small.iter().sum::<f64>() / small.len() as f64);
        CalibrationState {
            name: name.to_owned(),
            group: group.to_owned(),
            large_heights: spheres.iter().filter(|s| class(s) == SizeClass::Large).map(h).collect(),
            small_mean,
            images,
            cover_depths: spheres
                .iter()
                .filter(|s| class(s) == SizeClass::Large)
                .map(|s| cover_depth(s, spheres, period) / sizes.d_large)
                .collect(),
        }
    }

    /// n_t, n_b with the bottom cutoff of `rule` and its top cutoff read by `top` (with
    /// [`TopRule::Cover`]: the large spheres whose cover depth is at most the top cutoff).
    pub fn heights_by(&self, rule: &HeightRule, top: TopRule) -> TopBottom {
        let tb = self.heights(rule);
        match top {
            TopRule::SmallMean => tb,
            TopRule::Cover => TopBottom {
                n_t: self.cover_depths.iter().filter(|&&c| c <= rule.top_above_small_d_large).count(),
                n_b: tb.n_b,
            },
        }
    }

    /// n_t, n_b by the height rule with the given cutoffs (the two are counted independently, as
    /// [`crate::height_rule_counts`] does).
    pub fn heights(&self, rule: &HeightRule) -> TopBottom {
        let (n_t, n_b) = rule.counts(self.large_heights.iter().copied(), self.small_mean);
        TopBottom { n_t, n_b }
    }
}

/// Largest number of monolayers of large spheres ([`large_monolayers`]) for which a state takes
/// part in a calibration. A view shows at most one layer of large spheres; where they fill more,
/// the height rule also counts those hidden under the layer in view, which no cutoff can match
/// (docs/imaging.md measures it on the two-layer samples). The margin of 10 % above one layer
/// keeps a sample of exactly one layer, whose count is rounded.
pub const MAX_LARGE_MONOLAYERS: f64 = 1.1;

/// How many hexagonally close-packed monolayers the large spheres of `spheres` would fill over
/// a window of `window_area_m2`: N_L · (√3/2) d_L² / area. The paper's typical sample (128
/// spheres of 2.38 mm in 25 mm × 25 mm) fills 1.005.
pub fn large_monolayers(spheres: &[Sphere], sizes: &Sizes, window_area_m2: f64) -> f64 {
    let n = spheres.iter().filter(|s| sizes.classify_diameter(2.0 * s.radius) == SizeClass::Large).count();
    n as f64 * 3f64.sqrt() / 2.0 * sizes.d_large * sizes.d_large / window_area_m2
}

/// The cutoffs tried, units of d_L.
#[derive(Debug, Clone, PartialEq)]
pub struct CutoffGrid {
    /// Bottom cutoffs (above the base), increasing.
    pub bottom: Vec<f64>,
    /// Top cutoffs (above the small spheres' mean height), increasing.
    pub top: Vec<f64>,
}

impl CutoffGrid {
    /// `lo, lo + step, …` up to `hi` (within rounding), increasing; values rounded to 1e-9 so
    /// that a grid of 0.01 holds 0.7 and 0.3 exactly as written.
    pub fn range(lo: f64, hi: f64, step: f64) -> Vec<f64> {
        let n = ((hi - lo) / step + 1e-9).floor().max(0.0) as usize;
        (0..=n).map(|k| ((lo + k as f64 * step) * 1e9).round() / 1e9).collect()
    }
}

impl Default for CutoffGrid {
    /// Bottom 0.30…1.50 d_L and top −0.50…1.50 d_L in steps of 0.01 d_L: from a large sphere
    /// sunk half into the plate (impossible, a safe lower end) to one resting on two layers of
    /// small ones, and from below the small spheres' mean to well above the surface; 0.01 d_L is
    /// finer than the spread of heights of spheres resting on the plate.
    fn default() -> Self {
        CutoffGrid { bottom: CutoffGrid::range(0.3, 1.5, 0.01), top: CutoffGrid::range(-0.5, 1.5, 0.01) }
    }
}

/// What the calibration minimises (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// The count mismatch `M(b, t)` over states: each view's count agrees, run by run.
    Counts,
    /// The p mismatch `D(b, t)` over groups: the two methods' p agree, drive by drive.
    P,
}

impl Objective {
    /// The name used on the command line and in files: `p` or `counts`.
    pub fn as_str(self) -> &'static str {
        match self {
            Objective::P => "p",
            Objective::Counts => "counts",
        }
    }
}

/// Image counts against height counts, per group of states.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupComparison {
    /// The group's name ([`CalibrationState::group`]).
    pub group: String,
    /// States in the group.
    pub states: usize,
    /// p of the mean image counts over the group's states.
    pub p_images: f64,
    /// p of the mean height counts with the paper's cutoffs.
    pub p_paper: f64,
    /// p of the mean height counts with the calibrated cutoffs.
    pub p_calibrated: f64,
    /// |p_images − p_heights| with the cutoffs calibrated on the other groups only (NaN when
    /// there is no other group, or p_images is undefined).
    pub dp_held_out: f64,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// What was minimised.
    pub objective: Objective,
    /// How the calibrated rule counts at the top.
    pub top_rule: TopRule,
    /// The grid searched.
    pub grid: CutoffGrid,
    /// The count mismatch `M(b, t)` (module doc), particles, row-major: `mismatch[i · top.len()
    /// + j]` for `grid.bottom[i]`, `grid.top[j]`.
    pub mismatch: Vec<f64>,
    /// The p mismatch `D(b, t)` (module doc), laid out as `mismatch`.
    pub p_mismatch: Vec<f64>,
    /// The calibrated cutoffs (with [`TopRule::Cover`] the top field holds the cover-depth
    /// cutoff, d_L).
    pub optimum: HeightRule,
    /// `M` at the optimum.
    pub mismatch_optimum: f64,
    /// `M` at the paper's cutoffs (0.7, 0.3), computed exactly (not on the grid).
    pub mismatch_paper: f64,
    /// Standard deviation of the optimum's bottom and top cutoffs over the bootstrap resamples.
    pub optimum_std: [f64; 2],
    /// The optimum of every bootstrap resample (bottom, top).
    pub bootstrap: Vec<[f64; 2]>,
    /// n_t, n_b per state: from the images, by the paper's cutoffs, by the calibrated ones.
    pub counts: Vec<[TopBottom; 3]>,
    /// Per group: p by the images, the paper's cutoffs and the calibrated ones.
    pub groups: Vec<GroupComparison>,
}

impl Calibration {
    /// Mean over groups of |p_images − p_heights| with the paper's cutoffs (`paper`) or the
    /// calibrated ones; groups where either p is undefined are skipped (NaN if all are).
    pub fn mean_abs_dp(&self, paper: bool) -> f64 {
        mean_finite(self.groups.iter().map(|g| (g.p_images - if paper { g.p_paper } else { g.p_calibrated }).abs()))
    }

    /// Largest |p_images − p_heights| over groups (as [`Self::mean_abs_dp`]).
    pub fn max_abs_dp(&self, paper: bool) -> f64 {
        self.groups
            .iter()
            .map(|g| (g.p_images - if paper { g.p_paper } else { g.p_calibrated }).abs())
            .filter(|d| d.is_finite())
            .fold(f64::NAN, f64::max)
    }

    /// Mean and largest held-out |Δp| over groups ([`GroupComparison::dp_held_out`]; NaN if no
    /// group has one).
    pub fn held_out_dp(&self) -> (f64, f64) {
        let d = || self.groups.iter().map(|g| g.dp_held_out).filter(|d| d.is_finite());
        (mean_finite(d()), d().fold(f64::NAN, f64::max))
    }
}

fn mean_finite(values: impl Iterator<Item = f64>) -> f64 {
    let d: Vec<f64> = values.filter(|d| d.is_finite()).collect();
    if d.is_empty() { f64::NAN } else { d.iter().sum::<f64>() / d.len() as f64 }
}

/// The height rule's count of each state along one axis of the grid: `n[k][i]` for state `k` and
/// cutoff `i` (n_b for `bottom`, n_t otherwise).
fn height_counts(states: &[CalibrationState], cutoffs: &[f64], bottom: bool, top: TopRule) -> Vec<Vec<f64>> {
    states
        .iter()
        .map(|s| {
            cutoffs
                .iter()
                .map(|&c| {
                    let rule = if bottom {
                        HeightRule { bottom_within_d_large: c, top_above_small_d_large: 0.0 }
                    } else {
                        HeightRule { bottom_within_d_large: 0.0, top_above_small_d_large: c }
                    };
                    let tb = s.heights_by(&rule, top);
                    (if bottom { tb.n_b } else { tb.n_t }) as f64
                })
                .collect()
        })
        .collect()
}

/// Index of the optimum of `total` (sums over states): the midpoint of the run of minimal values
/// that starts at the first minimum (ties within 1e-9).
fn argmin_midpoint(total: &[f64]) -> usize {
    let min = total.iter().cloned().fold(f64::INFINITY, f64::min);
    let first = total.iter().position(|&v| v <= min + 1e-9).unwrap_or(0);
    let len = total[first..].iter().take_while(|&&v| v <= min + 1e-9).count();
    first + (len.max(1) - 1) / 2
}

fn p_of_means(counts: &[TopBottom]) -> f64 {
    let n = counts.len().max(1) as f64;
    let t = counts.iter().map(|c| c.n_t as f64).sum::<f64>() / n;
    let b = counts.iter().map(|c| c.n_b as f64).sum::<f64>() / n;
    if t + b > 0.0 { t / (t + b) } else { f64::NAN }
}

/// The states' height counts over the grid and their image counts, from which both mismatches
/// are computed for any weighting of the states (a bootstrap resample, a group left out).
struct Tables<'a> {
    states: &'a [CalibrationState],
    /// n_b per state and bottom cutoff.
    n_b: Vec<Vec<f64>>,
    /// n_t per state and top cutoff.
    n_t: Vec<Vec<f64>>,
    /// Indices of the states of each group, groups in order of first appearance.
    groups: Vec<Vec<usize>>,
}

impl Tables<'_> {
    /// Weighted sums over states of the squared count differences along each axis.
    fn count_totals(&self, weight: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let axis = |n: &[Vec<f64>], target: &dyn Fn(&CalibrationState) -> usize| {
            let mut t = vec![0.0; n[0].len()];
            for (k, s) in self.states.iter().enumerate() {
                if weight[k] > 0.0 {
                    let img = target(s) as f64;
                    for (ti, v) in t.iter_mut().zip(&n[k]) {
                        *ti += weight[k] * (v - img).powi(2);
                    }
                }
            }
            t
        };
        (axis(&self.n_b, &|s| s.images.n_b), axis(&self.n_t, &|s| s.images.n_t))
    }

    /// `D(b, t)` (row-major) over the groups with positive weight whose image p is defined.
    fn p_mismatch(&self, weight: &[f64]) -> Vec<f64> {
        let (nb, nt) = (self.n_b[0].len(), self.n_t[0].len());
        let mut sum = vec![0.0; nb * nt];
        let mut used = 0usize;
        for members in &self.groups {
            let w: f64 = members.iter().map(|&k| weight[k]).sum();
            if w <= 0.0 {
                continue;
            }
            let mean = |f: &dyn Fn(usize) -> f64| members.iter().map(|&k| weight[k] * f(k)).sum::<f64>() / w;
            let (img_t, img_b) =
                (mean(&|k| self.states[k].images.n_t as f64), mean(&|k| self.states[k].images.n_b as f64));
            if img_t + img_b <= 0.0 {
                continue;
            }
            let p_img = img_t / (img_t + img_b);
            let col = |n: &[Vec<f64>], i: usize| members.iter().map(|&k| weight[k] * n[k][i]).sum::<f64>() / w;
            let mean_b: Vec<f64> = (0..nb).map(|i| col(&self.n_b, i)).collect();
            let mean_t: Vec<f64> = (0..nt).map(|j| col(&self.n_t, j)).collect();
            for (i, b) in mean_b.iter().enumerate() {
                for (j, t) in mean_t.iter().enumerate() {
                    let d = if t + b > 0.0 { t / (t + b) - p_img } else { 1.0 };
                    sum[i * nt + j] += d * d;
                }
            }
            used += 1;
        }
        let used = used.max(1) as f64;
        sum.into_iter().map(|v| (v / used).sqrt()).collect()
    }

    /// Indices (bottom, top) of the optimum under `objective` for the weighting `weight`.
    fn optimum(&self, objective: Objective, weight: &[f64]) -> (usize, usize) {
        let (tot_b, tot_t) = self.count_totals(weight);
        match objective {
            Objective::Counts => (argmin_midpoint(&tot_b), argmin_midpoint(&tot_t)),
            Objective::P => {
                let nt = tot_t.len();
                let d = self.p_mismatch(weight);
                let min = d.iter().cloned().fold(f64::INFINITY, f64::min);
                let best = (0..d.len())
                    .filter(|&ij| d[ij] <= min + 1e-12)
                    .min_by(|&x, &y| {
                        let m = |ij: usize| tot_b[ij / nt] + tot_t[ij % nt];
                        m(x).total_cmp(&m(y))
                    })
                    .unwrap_or(0);
                (best / nt, best % nt)
            }
        }
    }
}

/// Calibrates the cutoffs on `states` over `grid` by minimising `objective` with the top count
/// of `top` (module doc; the paper's cutoffs are always judged with the paper's rule), with
/// `resamples` bootstrap resamples of the states drawn from a xoshiro256++ stream seeded with
/// `seed`.
///
/// Errors: fewer than two states (no spread over runs), an empty grid.
pub fn calibrate(
    states: &[CalibrationState],
    grid: &CutoffGrid,
    objective: Objective,
    top: TopRule,
    resamples: usize,
    seed: u64,
) -> Result<Calibration> {
    if states.len() < 2 {
        return Err(Error::InvalidParameter {
            field: "states",
            value: states.len() as f64,
            reason: "the calibration needs at least two states (its uncertainty is a bootstrap over runs)",
        });
    }
    if grid.bottom.is_empty() || grid.top.is_empty() {
        return Err(Error::InvalidParameter {
            field: "cutoff grid",
            value: grid.bottom.len().min(grid.top.len()) as f64,
            reason: "needs at least one bottom and one top cutoff",
        });
    }
    let mut names: Vec<&str> = Vec::new();
    for s in states {
        if !names.contains(&s.group.as_str()) {
            names.push(&s.group);
        }
    }
    let tables = Tables {
        states,
        n_b: height_counts(states, &grid.bottom, true, top),
        n_t: height_counts(states, &grid.top, false, top),
        groups: names.iter().map(|g| (0..states.len()).filter(|&k| states[k].group == *g).collect()).collect(),
    };
    let all = vec![1.0; states.len()];
    let n = states.len() as f64;
    let (tot_b, tot_t) = tables.count_totals(&all);
    let mismatch: Vec<f64> = tot_b.iter().flat_map(|b| tot_t.iter().map(move |t| ((b + t) / n).sqrt())).collect();
    let p_mismatch = tables.p_mismatch(&all);
    let rule_at = |(i, j): (usize, usize)| HeightRule {
        bottom_within_d_large: grid.bottom[i],
        top_above_small_d_large: grid.top[j],
    };
    let optimum = rule_at(tables.optimum(objective, &all));
    let mismatch_at = |rule: &HeightRule, top: TopRule| {
        let s: f64 = states
            .iter()
            .map(|s| {
                let h = s.heights_by(rule, top);
                (h.n_b as f64 - s.images.n_b as f64).powi(2) + (h.n_t as f64 - s.images.n_t as f64).powi(2)
            })
            .sum();
        (s / n).sqrt()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut weight = vec![0.0; states.len()];
    let bootstrap: Vec<[f64; 2]> = (0..resamples)
        .map(|_| {
            weight.iter_mut().for_each(|w| *w = 0.0);
            for _ in 0..states.len() {
                weight[rng.random_range(0..states.len())] += 1.0;
            }
            let r = rule_at(tables.optimum(objective, &weight));
            [r.bottom_within_d_large, r.top_above_small_d_large]
        })
        .collect();
    let spread = |k: usize| {
        if bootstrap.len() < 2 {
            return f64::NAN;
        }
        let m = bootstrap.iter().map(|b| b[k]).sum::<f64>() / bootstrap.len() as f64;
        (bootstrap.iter().map(|b| (b[k] - m).powi(2)).sum::<f64>() / (bootstrap.len() - 1) as f64).sqrt()
    };
    let paper = HeightRule::default();
    let counts: Vec<[TopBottom; 3]> =
        states.iter().map(|s| [s.images, s.heights(&paper), s.heights_by(&optimum, top)]).collect();
    let groups = names
        .iter()
        .zip(&tables.groups)
        .map(|(g, members)| {
            let col = |k: usize| members.iter().map(|&m| counts[m][k]).collect::<Vec<_>>();
            let p_images = p_of_means(&col(0));
            let dp_held_out = if tables.groups.len() > 1 {
                let mut others = all.clone();
                members.iter().for_each(|&m| others[m] = 0.0);
                let rule = rule_at(tables.optimum(objective, &others));
                let held: Vec<TopBottom> = members.iter().map(|&m| states[m].heights_by(&rule, top)).collect();
                (p_of_means(&held) - p_images).abs()
            } else {
                f64::NAN
            };
            GroupComparison {
                group: (*g).to_owned(),
                states: members.len(),
                p_images,
                p_paper: p_of_means(&col(1)),
                p_calibrated: p_of_means(&col(2)),
                dp_held_out,
            }
        })
        .collect();
    Ok(Calibration {
        objective,
        top_rule: top,
        grid: grid.clone(),
        mismatch,
        p_mismatch,
        mismatch_optimum: mismatch_at(&optimum, top),
        mismatch_paper: mismatch_at(&paper, TopRule::SmallMean),
        optimum,
        optimum_std: [spread(0), spread(1)],
        bootstrap,
        counts,
        groups,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(name: &str, large: &[f64], small_mean: f64, n_t: usize, n_b: usize) -> CalibrationState {
        in_group(name, "g", large, small_mean, n_t, n_b)
    }

    fn in_group(name: &str, group: &str, large: &[f64], small_mean: f64, n_t: usize, n_b: usize) -> CalibrationState {
        CalibrationState {
            name: name.into(),
            group: group.into(),
            large_heights: large.to_vec(),
            small_mean: Some(small_mean),
            images: TopBottom { n_t, n_b },
            cover_depths: vec![f64::NEG_INFINITY; large.len()],
        }
    }

    #[test]
    fn cover_depth_by_hand() {
        // a large sphere (R = 1) on the base, apex at z = 2
        let big = Sphere { center: [0.0, 0.0, 1.0], radius: 1.0, id: 0 };
        // nothing above: −∞; a sphere beside it and lower does not cover it
        let low = Sphere { center: [3.0, 0.0, 0.5], radius: 0.5, id: 1 };
        assert_eq!(cover_depth(&big, &[big, low], None), f64::NEG_INFINITY);
        // a small sphere (r = 0.5) resting on the apex: its top at 3, one small diameter above
        let on_apex = Sphere { center: [0.0, 0.0, 2.5], radius: 0.5, id: 2 };
        assert!((cover_depth(&big, &[big, on_apex], None) - 1.0).abs() < 1e-12);
        // a sphere of r = 0.5 centred at z = 2.2, 0.55 off the axis: the nearest point of the
        // central disk (radius 0.25) is 0.3 from its axis, where its surface is at
        // 2.2 + sqrt(0.25 − 0.09) = 2.6, 0.6 above the apex
        assert_eq!(COVER_DISK_RADII, 0.25);
        let aside = Sphere { center: [0.55, 0.0, 2.2], radius: 0.5, id: 3 };
        assert!((cover_depth(&big, &[big, aside], None) - 0.6).abs() < 1e-12);
        // 0.75 off the axis it only touches the central disk's rim, 0.8 off it misses it
        let touching = Sphere { center: [0.75, 0.0, 2.2], radius: 0.5, id: 4 };
        let far = Sphere { center: [0.8, 0.0, 2.2], radius: 0.5, id: 5 };
        assert_eq!(cover_depth(&big, &[big, touching, far], None), f64::NEG_INFINITY);
        // periodic box of side 10: a sphere at x = 9.45 is 0.55 away through the boundary
        let wrapped = Sphere { center: [9.45, 0.0, 2.2], radius: 0.5, id: 6 };
        assert_eq!(cover_depth(&big, &[big, wrapped], None), f64::NEG_INFINITY);
        assert!((cover_depth(&big, &[big, wrapped], Some([10.0, 10.0])) - 0.6).abs() < 1e-12);
    }

    #[test]
    fn cover_rule_counts_the_top_by_cover_depth() {
        let mut s = state("a", &[0.5, 1.5, 2.5], 1.0, 0, 0);
        s.cover_depths = vec![2.0, 0.6, f64::NEG_INFINITY];
        let rule = HeightRule { bottom_within_d_large: 0.7, top_above_small_d_large: 0.5 };
        // paper's top: centre above 1.5 → one (2.5); cover ≤ 0.5 → one (−∞); bottom the same
        assert_eq!(s.heights_by(&rule, TopRule::SmallMean), TopBottom { n_t: 1, n_b: 1 });
        assert_eq!(s.heights_by(&rule, TopRule::Cover), TopBottom { n_t: 1, n_b: 1 });
        let loose = HeightRule { top_above_small_d_large: 0.6, ..rule };
        assert_eq!(s.heights_by(&loose, TopRule::Cover).n_t, 2);
    }

    #[test]
    fn heights_count_by_hand() {
        // small mean 2.0: top if above 2.3 with the paper's top cutoff; bottom if below 0.7
        let s = state("a", &[0.5, 0.69, 0.71, 0.9, 2.29, 2.31, 3.0], 2.0, 0, 0);
        assert_eq!(s.heights(&HeightRule::default()), TopBottom { n_t: 2, n_b: 2 });
        let wide = HeightRule { bottom_within_d_large: 0.95, top_above_small_d_large: 0.2 };
        assert_eq!(s.heights(&wide), TopBottom { n_t: 3, n_b: 4 });
    }

    #[test]
    fn from_spheres_uses_d_large_units_and_the_base() {
        let sizes = Sizes { d_large: 2.0e-3, d_small: 1.0e-3 };
        let sp = |z: f64, r: f64, id| Sphere { center: [0.0, 0.0, z], radius: r, id };
        let spheres = [sp(1.1e-3, 1e-3, 0), sp(0.6e-3, 0.5e-3, 1), sp(1.6e-3, 0.5e-3, 2), sp(5.1e-3, 1e-3, 3)];
        let s = CalibrationState::from_spheres("x", "g", &spheres, &sizes, 0.1e-3, None, TopBottom { n_t: 1, n_b: 1 });
        assert_eq!(s.large_heights.len(), 2);
        assert!((s.large_heights[0] - 0.5).abs() < 1e-12 && (s.large_heights[1] - 2.5).abs() < 1e-12);
        // small centres 0.5 and 1.5 mm above the base: mean 1.0 mm = 0.5 d_L
        assert!((s.small_mean.unwrap() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn monolayers_of_the_typical_sample_by_hand() {
        // 128 spheres of 2.38 mm over 25 mm × 25 mm: 128 · 0.8660 · 5.6644e-6 / 6.25e-4 = 1.0046
        let sizes = Sizes { d_large: 2.38e-3, d_small: 1.19e-3 };
        let mut spheres: Vec<Sphere> =
            (0..128).map(|i| Sphere { center: [0.0, 0.0, 0.0], radius: 1.19e-3, id: i }).collect();
        spheres.extend((0..50).map(|i| Sphere { center: [0.0, 0.0, 0.0], radius: 0.595e-3, id: 200 + i }));
        let m = large_monolayers(&spheres, &sizes, 0.025 * 0.025);
        assert!((m - 1.00459).abs() < 1e-4, "{m}");
        assert!(m <= MAX_LARGE_MONOLAYERS);
        // twice as many: two layers, beyond what a view shows
        spheres.extend((0..128).map(|i| Sphere { center: [0.0, 0.0, 0.0], radius: 1.19e-3, id: 300 + i }));
        assert!(large_monolayers(&spheres, &sizes, 0.025 * 0.025) > MAX_LARGE_MONOLAYERS);
    }

    #[test]
    fn optimum_is_the_midpoint_of_the_matching_interval() {
        // bottom: large at 0.5, 0.6 (on the plate) and 0.9, 1.0 (on a layer); the images see 3 at
        // the bottom in both states: n_b(b) = 3 for b in (0.9, 1.0] → grid 0.91 … 1.00, midpoint
        // 0.955 → index of 0.95 (lower middle)
        // top: small mean 2.0, large at 2.5 and 3.0; the images see 1 → t in [0.5, 1.0)
        let large = [0.5, 0.6, 0.9, 1.0, 2.5, 3.0];
        let states = [state("a", &large, 2.0, 1, 3), state("b", &large, 2.0, 1, 3)];
        let cal = calibrate(&states, &CutoffGrid::default(), Objective::Counts, TopRule::SmallMean, 50, 7).unwrap();
        assert!((cal.optimum.bottom_within_d_large - 0.95).abs() < 1e-9, "{:?}", cal.optimum);
        // n_t(t) = 1 for t in [0.50, 0.99]: midpoint index of 50 values → 0.74
        assert!((cal.optimum.top_above_small_d_large - 0.74).abs() < 1e-9, "{:?}", cal.optimum);
        assert_eq!(cal.mismatch_optimum, 0.0);
        // paper cutoffs: n_b = 2 (one short), n_t = 2 (one over) in both states → M = √2
        assert!((cal.mismatch_paper - 2f64.sqrt()).abs() < 1e-12);
        // identical states: every resample gives the same optimum
        assert!(cal.optimum_std[0] < 1e-12 && cal.optimum_std[1] < 1e-12, "{:?}", cal.optimum_std);
        assert_eq!(cal.groups.len(), 1);
        assert!((cal.groups[0].p_images - 0.25).abs() < 1e-12);
        assert!((cal.groups[0].p_paper - 0.5).abs() < 1e-12);
        assert!((cal.groups[0].p_calibrated - 0.25).abs() < 1e-12);
        assert!((cal.mean_abs_dp(true) - 0.25).abs() < 1e-12 && cal.mean_abs_dp(false) == 0.0);
        // the grid holds M: at (0.7, 0.3) it is the paper's value
        let (i, j) = (40, 80);
        assert!((cal.grid.bottom[i] - 0.7).abs() < 1e-9 && (cal.grid.top[j] - 0.3).abs() < 1e-9);
        assert!((cal.mismatch[i * cal.grid.top.len() + j] - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn bootstrap_spreads_when_states_disagree() {
        let a = state("a", &[0.5, 0.9], 2.0, 0, 1);
        let b = state("b", &[0.5, 0.9], 2.0, 0, 2);
        let cal = calibrate(&[a.clone(), b, a], &CutoffGrid::default(), Objective::Counts, TopRule::SmallMean, 200, 3)
            .unwrap();
        assert!(cal.optimum_std[0] > 0.0, "{:?}", cal.optimum_std);
    }

    #[test]
    fn one_state_is_refused() {
        let a = state("a", &[0.5], 2.0, 0, 1);
        assert!(matches!(
            calibrate(&[a], &CutoffGrid::default(), Objective::P, TopRule::SmallMean, 10, 1),
            Err(Error::InvalidParameter { .. })
        ));
    }

    #[test]
    fn p_objective_matches_p_where_counts_cannot_be_matched() {
        // small mean 2.0; large at 0.5 (on the plate) and 2.5, 2.6, 2.7; the images see n_t = 2,
        // n_b = 2 (p = 0.5). n_b ≤ 1 for every bottom cutoff of the grid (≤ 1.5), so the counts
        // objective takes n_b = 1 (b > 0.5) and n_t = 2 (t in [0.5, 0.6)): p = 2/3. The p
        // objective takes n_t = 1 (t in [0.6, 0.7)) with n_b = 1: p = 0.5 exactly.
        let large = [0.5, 2.5, 2.6, 2.7];
        let states = [state("a", &large, 2.0, 2, 2), state("b", &large, 2.0, 2, 2)];
        let counts = calibrate(&states, &CutoffGrid::default(), Objective::Counts, TopRule::SmallMean, 20, 1).unwrap();
        assert!((counts.groups[0].p_calibrated - 2.0 / 3.0).abs() < 1e-12, "{:?}", counts.groups);
        assert!(counts.optimum.top_above_small_d_large >= 0.5 - 1e-9 && counts.optimum.top_above_small_d_large < 0.6);
        let p = calibrate(&states, &CutoffGrid::default(), Objective::P, TopRule::SmallMean, 20, 1).unwrap();
        assert_eq!(p.objective, Objective::P);
        assert!((p.groups[0].p_calibrated - 0.5).abs() < 1e-12, "{:?}", p.groups);
        let t = p.optimum.top_above_small_d_large;
        assert!((0.6 - 1e-9..0.7).contains(&t), "{:?}", p.optimum);
        assert!(p.optimum.bottom_within_d_large > 0.5, "{:?}", p.optimum);
        assert_eq!(p.mean_abs_dp(false), 0.0);
        // D at the optimum is 0; M there: n_b one short and n_t one short in both states → √2
        let (nt, i, j) = (p.grid.top.len(), 40, 115); // (0.70, 0.65)
        assert!((p.grid.bottom[i] - 0.7).abs() < 1e-9 && (p.grid.top[j] - 0.65).abs() < 1e-9);
        assert_eq!(p.p_mismatch[i * nt + j], 0.0);
        assert!((p.mismatch_optimum - 2f64.sqrt()).abs() < 1e-12);
        // one group: nothing to hold out
        assert!(p.groups[0].dp_held_out.is_nan());
    }

    #[test]
    fn held_out_groups_are_judged_by_cutoffs_fitted_on_the_others() {
        // group A: large at 0.5, 0.9, 2.5 (small mean 2.0), the images see n_t = 1, n_b = 1, so
        // A alone wants b in (0.5, 0.9]; group B: large at 0.5, 0.95, 2.5, images n_t = 1,
        // n_b = 2, so B alone wants b > 0.95. Both want t < 0.5. Fitted on B, A gets n_b = 2:
        // p = 1/3 against 1/2; fitted on A, B gets n_b = 1: p = 1/2 against 1/3.
        let a = in_group("a", "A", &[0.5, 0.9, 2.5], 2.0, 1, 1);
        let b = in_group("b", "B", &[0.5, 0.95, 2.5], 2.0, 1, 2);
        let cal =
            calibrate(&[a.clone(), a, b.clone(), b], &CutoffGrid::default(), Objective::P, TopRule::SmallMean, 20, 1)
                .unwrap();
        assert_eq!(cal.groups.len(), 2);
        for g in &cal.groups {
            assert!((g.dp_held_out - 1.0 / 6.0).abs() < 1e-12, "{g:?}");
        }
        let (mean, max) = cal.held_out_dp();
        assert!((mean - 1.0 / 6.0).abs() < 1e-12 && (max - 1.0 / 6.0).abs() < 1e-12);
        // all in: one group matched, the other off by 1/6: D = √((1/6)² / 2)
        let d_min = cal.p_mismatch.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!((d_min - (1.0f64 / 72.0).sqrt()).abs() < 1e-12, "{d_min}");
        assert!((cal.max_abs_dp(false) - 1.0 / 6.0).abs() < 1e-12);
    }
}
