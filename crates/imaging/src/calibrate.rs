//! The paper's calibration of the height rule's cutoffs against the image counts (§IV C: the
//! cutoffs were "determined by making images of the simulation results … which were then analyzed
//! in the same fashion as in the experiment. The cutoff values used minimized the difference
//! between the two methods").
//!
//! Input: for each state (the final state of one run), the heights of its large spheres, the mean
//! height of its small ones and the counts the counter found in its top and bottom views
//! ([`CalibrationState`]). Over a grid of bottom cutoffs `b` and top cutoffs `t` (units of d_L, as
//! [`HeightRule`]) the **mismatch** is the root mean square over states of the count differences,
//!
//! `M(b, t) = √( (1/N) Σ_states [ (n_b(b) − n_b^img)² + (n_t(t) − n_t^img)² ] )`, in particles,
//!
//! with `n_b(b)`, `n_t(t)` the height rule's counts. The bottom count depends only on `b` and the
//! top count only on `t`, so the optimum is found axis by axis: each cutoff is fitted to its own
//! view. Counts are matched rather than p = n_t/(n_t + n_b): p fixes only their ratio, so it would
//! leave a line of optima, and a cutoff that matches the count of its view is what "the same
//! particles" means. The counts are step functions of the cutoffs, so the minimum is an interval
//! of the grid; the optimum is its midpoint. Its uncertainty is the spread of the optimum over
//! bootstrap resamples of the states (runs drawn with replacement).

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
    /// Mean centre height of the small spheres above the base, units of d_L (0 if there are
    /// none: then no large sphere is "top" above it in a meaningful sense, as in
    /// [`crate::height_rule_counts`]).
    pub small_mean: f64,
    /// n_t, n_b found by the counter in the top and bottom views.
    pub images: TopBottom,
}

impl CalibrationState {
    /// The state of `spheres` (classes from the diameters), heights above `base_z` (metres).
    pub fn from_spheres(
        name: &str,
        group: &str,
        spheres: &[Sphere],
        sizes: &Sizes,
        base_z: f64,
        images: TopBottom,
    ) -> CalibrationState {
        let h = |s: &Sphere| (s.center[2] - base_z) / sizes.d_large;
        let class = |s: &Sphere| sizes.classify_diameter(2.0 * s.radius);
        let small: Vec<f64> = spheres.iter().filter(|s| class(s) == SizeClass::Small).map(h).collect();
        let small_mean = if small.is_empty() { 0.0 } else { small.iter().sum::<f64>() / small.len() as f64 };
        CalibrationState {
            name: name.to_owned(),
            group: group.to_owned(),
            large_heights: spheres.iter().filter(|s| class(s) == SizeClass::Large).map(h).collect(),
            small_mean,
            images,
        }
    }

    /// n_t, n_b by the height rule with the given cutoffs (the two are counted independently, as
    /// [`crate::height_rule_counts`] does).
    pub fn heights(&self, rule: &HeightRule) -> TopBottom {
        TopBottom {
            n_t: self.large_heights.iter().filter(|&&z| z > self.small_mean + rule.top_above_small_mean).count(),
            n_b: self.large_heights.iter().filter(|&&z| z < rule.bottom_within).count(),
        }
    }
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
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The grid searched.
    pub grid: CutoffGrid,
    /// `M(b, t)` (module doc), particles, row-major: `mismatch[i · top.len() + j]` for
    /// `grid.bottom[i]`, `grid.top[j]`.
    pub mismatch: Vec<f64>,
    /// The calibrated cutoffs.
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
        let d: Vec<f64> = self
            .groups
            .iter()
            .map(|g| (g.p_images - if paper { g.p_paper } else { g.p_calibrated }).abs())
            .filter(|d| d.is_finite())
            .collect();
        if d.is_empty() { f64::NAN } else { d.iter().sum::<f64>() / d.len() as f64 }
    }

    /// Largest |p_images − p_heights| over groups (as [`Self::mean_abs_dp`]).
    pub fn max_abs_dp(&self, paper: bool) -> f64 {
        self.groups
            .iter()
            .map(|g| (g.p_images - if paper { g.p_paper } else { g.p_calibrated }).abs())
            .filter(|d| d.is_finite())
            .fold(f64::NAN, f64::max)
    }
}

/// Squared count differences of each state along one axis of the grid: `sq[k][i]` for state `k`
/// and cutoff `i`.
fn squared_differences(states: &[CalibrationState], cutoffs: &[f64], bottom: bool) -> Vec<Vec<f64>> {
    states
        .iter()
        .map(|s| {
            let target = if bottom { s.images.n_b } else { s.images.n_t } as f64;
            cutoffs
                .iter()
                .map(|&c| {
                    let rule = if bottom {
                        HeightRule { bottom_within: c, top_above_small_mean: 0.0 }
                    } else {
                        HeightRule { bottom_within: 0.0, top_above_small_mean: c }
                    };
                    let tb = s.heights(&rule);
                    let n = if bottom { tb.n_b } else { tb.n_t } as f64;
                    (n - target).powi(2)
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

/// Sum over the states `pick` (indices, repeats allowed) of each grid column of `sq`.
fn totals(sq: &[Vec<f64>], pick: &[usize], n: usize) -> Vec<f64> {
    let mut t = vec![0.0; n];
    for &k in pick {
        for (ti, v) in t.iter_mut().zip(&sq[k]) {
            *ti += v;
        }
    }
    t
}

fn p_of_means(counts: &[TopBottom]) -> f64 {
    let n = counts.len().max(1) as f64;
    let t = counts.iter().map(|c| c.n_t as f64).sum::<f64>() / n;
    let b = counts.iter().map(|c| c.n_b as f64).sum::<f64>() / n;
    if t + b > 0.0 { t / (t + b) } else { f64::NAN }
}

/// Calibrates the cutoffs on `states` over `grid` (module doc), with `resamples` bootstrap
/// resamples of the states drawn from a xoshiro256++ stream seeded with `seed`.
///
/// Errors: fewer than two states (no spread over runs), an empty grid.
pub fn calibrate(states: &[CalibrationState], grid: &CutoffGrid, resamples: usize, seed: u64) -> Result<Calibration> {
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
    let (nb, nt) = (grid.bottom.len(), grid.top.len());
    let sq_b = squared_differences(states, &grid.bottom, true);
    let sq_t = squared_differences(states, &grid.top, false);
    let all: Vec<usize> = (0..states.len()).collect();
    let (tot_b, tot_t) = (totals(&sq_b, &all, nb), totals(&sq_t, &all, nt));
    let n = states.len() as f64;
    let mismatch: Vec<f64> =
        tot_b.iter().flat_map(|b| tot_t.iter().map(move |t| ((b + t) / n).sqrt())).collect::<Vec<_>>();
    let (ib, it) = (argmin_midpoint(&tot_b), argmin_midpoint(&tot_t));
    let optimum = HeightRule { bottom_within: grid.bottom[ib], top_above_small_mean: grid.top[it] };
    let mismatch_at = |rule: &HeightRule| {
        let s: f64 = states
            .iter()
            .map(|s| {
                let h = s.heights(rule);
                (h.n_b as f64 - s.images.n_b as f64).powi(2) + (h.n_t as f64 - s.images.n_t as f64).powi(2)
            })
            .sum();
        (s / n).sqrt()
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut pick = vec![0usize; states.len()];
    let bootstrap: Vec<[f64; 2]> = (0..resamples)
        .map(|_| {
            for p in pick.iter_mut() {
                *p = rng.random_range(0..states.len());
            }
            [
                grid.bottom[argmin_midpoint(&totals(&sq_b, &pick, nb))],
                grid.top[argmin_midpoint(&totals(&sq_t, &pick, nt))],
            ]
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
        states.iter().map(|s| [s.images, s.heights(&paper), s.heights(&optimum)]).collect();
    let mut names: Vec<&str> = Vec::new();
    for s in states {
        if !names.contains(&s.group.as_str()) {
            names.push(&s.group);
        }
    }
    let groups = names
        .iter()
        .map(|g| {
            let c: Vec<&[TopBottom; 3]> =
                states.iter().zip(&counts).filter(|(s, _)| s.group == *g).map(|(_, c)| c).collect();
            let col = |k: usize| c.iter().map(|c| c[k]).collect::<Vec<_>>();
            GroupComparison {
                group: (*g).to_owned(),
                states: c.len(),
                p_images: p_of_means(&col(0)),
                p_paper: p_of_means(&col(1)),
                p_calibrated: p_of_means(&col(2)),
            }
        })
        .collect();
    Ok(Calibration {
        grid: grid.clone(),
        mismatch,
        mismatch_optimum: mismatch_at(&optimum),
        mismatch_paper: mismatch_at(&paper),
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
        CalibrationState {
            name: name.into(),
            group: "g".into(),
            large_heights: large.to_vec(),
            small_mean,
            images: TopBottom { n_t, n_b },
        }
    }

    #[test]
    fn heights_count_by_hand() {
        // small mean 2.0: top if above 2.3 with the paper's top cutoff; bottom if below 0.7
        let s = state("a", &[0.5, 0.69, 0.71, 0.9, 2.29, 2.31, 3.0], 2.0, 0, 0);
        assert_eq!(s.heights(&HeightRule::default()), TopBottom { n_t: 2, n_b: 2 });
        let wide = HeightRule { bottom_within: 0.95, top_above_small_mean: 0.2 };
        assert_eq!(s.heights(&wide), TopBottom { n_t: 3, n_b: 4 });
    }

    #[test]
    fn from_spheres_uses_d_large_units_and_the_base() {
        let sizes = Sizes { d_large: 2.0e-3, d_small: 1.0e-3 };
        let sp = |z: f64, r: f64, id| Sphere { center: [0.0, 0.0, z], radius: r, id };
        let spheres = [sp(1.1e-3, 1e-3, 0), sp(0.6e-3, 0.5e-3, 1), sp(1.6e-3, 0.5e-3, 2), sp(5.1e-3, 1e-3, 3)];
        let s = CalibrationState::from_spheres("x", "g", &spheres, &sizes, 0.1e-3, TopBottom { n_t: 1, n_b: 1 });
        assert_eq!(s.large_heights.len(), 2);
        assert!((s.large_heights[0] - 0.5).abs() < 1e-12 && (s.large_heights[1] - 2.5).abs() < 1e-12);
        // small centres 0.5 and 1.5 mm above the base: mean 1.0 mm = 0.5 d_L
        assert!((s.small_mean - 0.5).abs() < 1e-12);
    }

    #[test]
    fn optimum_is_the_midpoint_of_the_matching_interval() {
        // bottom: large at 0.5, 0.6 (on the plate) and 0.9, 1.0 (on a layer); the images see 3 at
        // the bottom in both states: n_b(b) = 3 for b in (0.9, 1.0] → grid 0.91 … 1.00, midpoint
        // 0.955 → index of 0.95 (lower middle)
        // top: small mean 2.0, large at 2.5 and 3.0; the images see 1 → t in [0.5, 1.0)
        let large = [0.5, 0.6, 0.9, 1.0, 2.5, 3.0];
        let states = [state("a", &large, 2.0, 1, 3), state("b", &large, 2.0, 1, 3)];
        let cal = calibrate(&states, &CutoffGrid::default(), 50, 7).unwrap();
        assert!((cal.optimum.bottom_within - 0.95).abs() < 1e-9, "{:?}", cal.optimum);
        // n_t(t) = 1 for t in [0.50, 0.99]: midpoint index of 50 values → 0.74
        assert!((cal.optimum.top_above_small_mean - 0.74).abs() < 1e-9, "{:?}", cal.optimum);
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
        let cal = calibrate(&[a.clone(), b, a], &CutoffGrid::default(), 200, 3).unwrap();
        assert!(cal.optimum_std[0] > 0.0, "{:?}", cal.optimum_std);
    }

    #[test]
    fn one_state_is_refused() {
        let a = state("a", &[0.5], 2.0, 0, 1);
        assert!(matches!(calibrate(&[a], &CutoffGrid::default(), 10, 1), Err(Error::InvalidParameter { .. })));
    }
}
