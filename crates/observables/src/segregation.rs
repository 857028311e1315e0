//! Centres of mass per species and the segregation state from particle heights (Schröter et al.
//! 2006, §IV C): a large particle is "bottom" if its centre lies within 0.7 d_L of the base and
//! "top" if it lies more than 0.3 d_L above the mean height of the small particles;
//! p = n_t/(n_t + n_b).
//!
//! The base is the plate surface at the time of the view (`PlateView::z_m`): in a final state the
//! plate rests, and during shaking this is the surface the particles lie on. Heights in the
//! results are measured from the floor (lowest plate position), like every height in this crate.

use granseg_physics::config::StageKind;
use granseg_physics::{Observer, Sampling, Species, StateView};

use crate::dataset::{Dataset, Datasets, join};
use crate::error::{Error, non_negative};

/// The height rule of the segregation measure (paper §IV C), lengths in units of d_L: a large
/// particle is "bottom" if its centre is less than `bottom_within_d_large` above the base, "top"
/// if it is more than `top_above_small_d_large` above the mean centre height of the small
/// particles. The one definition of the rule: the observers count with it, and the imaging
/// crate validates the image counts against it and calibrates its cutoffs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HeightRule {
    /// A large particle is "bottom" if its centre is less than this many d_L above the base.
    pub bottom_within_d_large: f64,
    /// A large particle is "top" if its centre is more than this many d_L above the mean height
    /// of the small particles.
    pub top_above_small_d_large: f64,
}

impl Default for HeightRule {
    /// The paper's values: 0.7 d_L and 0.3 d_L.
    fn default() -> Self {
        HeightRule { bottom_within_d_large: 0.7, top_above_small_d_large: 0.3 }
    }
}

impl HeightRule {
    /// (n_t, n_b) of large particles at the heights `large_d_large` above the base, with the
    /// small particles' mean height `small_mean_d_large` above the base (`None` without small
    /// particles: then none is "top", the mean being undefined). The two are counted
    /// independently, as the two views of the experiment count them: with overlapping cutoffs (a
    /// bed with hardly any small particles) a large particle can be both.
    pub fn counts(
        &self,
        large_d_large: impl IntoIterator<Item = f64>,
        small_mean_d_large: Option<f64>,
    ) -> (usize, usize) {
        let top_level = small_mean_d_large.map_or(f64::INFINITY, |m| m + self.top_above_small_d_large);
        let (mut n_top, mut n_bottom) = (0, 0);
        for z in large_d_large {
            n_bottom += usize::from(z < self.bottom_within_d_large);
            n_top += usize::from(z > top_level);
        }
        (n_top, n_bottom)
    }

    /// Check both thresholds are finite and ≥ 0.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative("segregation", "bottom_within_d_large", self.bottom_within_d_large)?;
        non_negative("segregation", "top_above_small_d_large", self.top_above_small_d_large)?;
        Ok(())
    }
}

/// Segregation state of one configuration.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SegregationState {
    /// Time of the view, in seconds.
    pub time_s: f64,
    /// Number of large particles on top (Brazil-nut state), n_t.
    pub n_top: usize,
    /// Number of large particles at the bottom (reverse state), n_b.
    pub n_bottom: usize,
    /// Number of large particles.
    pub n_large: usize,
    /// p = n_t/(n_t + n_b); NaN when n_t + n_b = 0.
    pub p: f64,
    /// Mean height of the large particles above the floor (centre of mass, equal masses), in m.
    pub centre_of_mass_large_m: f64,
    /// Mean height of the small particles above the floor, in m.
    pub centre_of_mass_small_m: f64,
}

/// Mass-weighted mean heights above the floor of the large and small particles, in metres
/// (NaN for an absent species), indexed by `Species::index()`.
pub fn centres_of_mass_m(view: &StateView<'_>) -> [f64; 2] {
    let mut m = [0.0; 2];
    let mut mz = [0.0; 2];
    for i in 0..view.len() {
        let s = view.species[i].index();
        m[s] += view.masses_kg[i];
        mz[s] += view.masses_kg[i] * (view.positions_m[i].z - view.container.floor_m);
    }
    [mz[0] / m[0], mz[1] / m[1]]
}

/// The segregation state of `view` by the height rule. Usable on a single final state.
/// The base of the height rule is the plate's current surface.
pub fn segregation_state(view: &StateView<'_>, rule: &HeightRule) -> SegregationState {
    let d = view.d_large_m;
    let base = view.plate.z_m;
    let height = |i: usize| (view.positions_m[i].z - base) / d;
    let small: Vec<f64> = (0..view.len()).filter(|&i| view.species[i] == Species::Small).map(height).collect();
    let small_mean = (!small.is_empty()).then(|| small.iter().sum::<f64>() / small.len() as f64);
    let large: Vec<f64> = (0..view.len()).filter(|&i| view.species[i] == Species::Large).map(height).collect();
    let n_large = large.len();
    let (n_top, n_bottom) = rule.counts(large, small_mean);
    let [com_l, com_s] = centres_of_mass_m(view);
    SegregationState {
        time_s: view.time_s,
        n_top,
        n_bottom,
        n_large,
        p: if n_top + n_bottom == 0 { f64::NAN } else { n_top as f64 / (n_top + n_bottom) as f64 },
        centre_of_mass_large_m: com_l,
        centre_of_mass_small_m: com_s,
    }
}

/// Time series of [`SegregationState`]s, one per sample.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SegregationSeries {
    sampling: Sampling,
    rule: HeightRule,
    d_large_m: f64,
    states: Vec<SegregationState>,
}

impl SegregationSeries {
    /// A series sampled as `sampling` says, classified by `rule`.
    pub fn new(rule: HeightRule, sampling: Sampling) -> Result<Self, Error> {
        rule.validate()?;
        Ok(SegregationSeries { sampling, rule, d_large_m: f64::NAN, states: Vec::new() })
    }

    /// The states recorded so far.
    pub fn states(&self) -> &[SegregationState] {
        &self.states
    }
}

impl Observer for SegregationSeries {
    fn sampling(&self) -> Sampling {
        self.sampling
    }

    /// With [`Sampling::StageEnds`], one state at the end of every stop stage observed: the bed
    /// at rest, as the experiment imaged it when it "stopped the shaker every 30 s" (Fig. 4).
    fn stage_ended(&mut self, _stage: &str, kind: StageKind, view: &StateView<'_>) {
        if self.sampling == Sampling::StageEnds && kind == StageKind::Stop {
            self.observe(view);
        }
    }

    fn observe(&mut self, view: &StateView<'_>) {
        self.d_large_m = view.d_large_m;
        self.states.push(segregation_state(view, &self.rule));
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        crate::state::save(self)
    }

    fn restore_state(&mut self, state: &[u8]) -> Result<(), String> {
        crate::state::restore(self, state)
    }
}

impl Datasets for SegregationSeries {
    fn datasets(&self, prefix: &str) -> Vec<Dataset> {
        let col = |f: &dyn Fn(&SegregationState) -> f64| self.states.iter().map(f).collect();
        let d = self.d_large_m;
        vec![
            Dataset::vector(&join(prefix, "time"), "s", "sample times", col(&|s| s.time_s)),
            Dataset::vector(&join(prefix, "n_top"), "1", "large particles on top", col(&|s| s.n_top as f64)),
            Dataset::vector(
                &join(prefix, "n_bottom"),
                "1",
                "large particles at the bottom",
                col(&|s| s.n_bottom as f64),
            ),
            Dataset::vector(&join(prefix, "p"), "1", "n_t/(n_t+n_b); NaN if both are 0", col(&|s| s.p)),
            Dataset::vector(
                &join(prefix, "centre_of_mass_large"),
                "d_L",
                "mean height of the large particles above the floor",
                col(&|s| s.centre_of_mass_large_m / d),
            ),
            Dataset::vector(
                &join(prefix, "centre_of_mass_small"),
                "d_L",
                "mean height of the small particles above the floor",
                col(&|s| s.centre_of_mass_small_m / d),
            ),
        ]
    }
}
