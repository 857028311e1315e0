//! Validation of the counter: against the id buffer (false positives, misses,
//! misclassifications, count error of large particles) and against the height rule of the
//! segregation measure (n_t, n_b from heights versus n_t, n_b counted in images).

use crate::counter::{Counter, Detection};
use crate::error::{Result, positive};
use crate::geometry::{Camera, Container, SizeClass, Sizes, Sphere};
use crate::render::{IdBuffer, PointLight, RenderOptions, render};
pub use granseg_observables::HeightRule;

/// A sphere that an image shows, with its projected centre: the ground truth the counter is
/// judged against.
///
/// **Visibility is defined by the spot**, the one thing of a sphere the counter's first step can
/// see: a sphere is visible when the id buffer shows it on pixels that carry at least
/// [`SPOT_VISIBLE_FRACTION`] (half) of its point-light spot's weight `max(n·h, 0)^shininess` (the
/// Blinn–Phong term of [`crate::PointLight`], evaluated on the sphere's own disk whether hidden or
/// not), each shown pixel weighted by the fraction of the point light that reaches it
/// ([`IdBuffer::point_light`]: a spot in a neighbour's shadow sends less light to the camera),
/// against the same sphere unhidden and in full light at the glass. A sphere cut by the image
/// edge counts with the part of its spot inside the image, against the spot's full weight.
///
/// **Optionally also by the disk** ([`visible_truth_by_disk`]): the id buffer must show at least
/// a given fraction of the sphere's projected disk ([`disk_visible_fraction`]; the natural choice
/// is [`DISK_VISIBLE_FRACTION`], half), as a person counting by eye, the paper's check of its
/// counter (§IV A), needs to see the size. A large sphere that rests on the first layer of small
/// ones, seen from below through that layer's gaps, or one sunk among the small ones of the top
/// layer with only its cap showing, often shows its spot but rarely half its disk (on engine
/// packings at rest such spheres show 0.1–0.45 of their disk, spheres on the glass 0.95); the
/// spot rule counts them and no height cutoff separates them from the rest (docs/imaging.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthParticle {
    /// The sphere's id.
    pub id: u32,
    /// Column of the projected centre, continuous pixel coordinates.
    pub x: f64,
    /// Row of the projected centre.
    pub y: f64,
    /// Radius in pixels.
    pub radius_px: f64,
    /// Class from the diameter ([`Sizes::classify_diameter`]).
    pub class: SizeClass,
}

/// Fraction of a sphere's spot weight that must be shown for it to count as visible.
pub const SPOT_VISIBLE_FRACTION: f64 = 0.5;

/// Fraction of a sphere's projected disk that must be shown for it to count as visible when the
/// disk is part of the rule ([`visible_truth_by_disk`]).
pub const DISK_VISIBLE_FRACTION: f64 = 0.5;

/// Fraction of the projected disk of `sphere` that the image shows: the pixels of the id buffer
/// showing it against the disk's area π r² (r in pixels).
pub fn disk_visible_fraction(sphere: &Sphere, camera: &Camera, ids: &IdBuffer) -> f64 {
    let [x, y, _] = camera.project(sphere.center);
    let r = sphere.radius * camera.px_per_metre;
    let (j0, j1) = (((y - r).floor() as i64).max(0), ((y + r).ceil() as i64).min(i64::from(ids.height()) - 1));
    let (i0, i1) = (((x - r).floor() as i64).max(0), ((x + r).ceil() as i64).min(i64::from(ids.width()) - 1));
    let mut shown = 0usize;
    for j in j0..=j1 {
        for i in i0..=i1 {
            if ids.get(i as u32, j as u32) == Some(sphere.id) {
                shown += 1;
            }
        }
    }
    shown as f64 / (std::f64::consts::PI * r * r).max(1e-12)
}

/// Fraction of the spot weight of `sphere` that the image shows (see [`TruthParticle`]).
pub fn spot_visible_fraction(sphere: &Sphere, camera: &Camera, ids: &IdBuffer, light: &PointLight) -> f64 {
    let [x, y, _] = camera.project(sphere.center);
    let r = sphere.radius * camera.px_per_metre;
    let hv = light.half_vector();
    let (mut total, mut shown) = (0.0, 0.0);
    let (j0, j1) = ((y - r).floor() as i64, (y + r).ceil() as i64);
    let (i0, i1) = ((x - r).floor() as i64, (x + r).ceil() as i64);
    for j in j0..=j1 {
        for i in i0..=i1 {
            let (px, py) = (i as f64 + 0.5, j as f64 + 0.5);
            let (nu, nv) = ((px - x) / r, -(py - y) / r);
            let q = 1.0 - nu * nu - nv * nv;
            if q < 0.0 {
                continue;
            }
            let w = (nu * hv[0] + nv * hv[1] + q.sqrt() * hv[2]).max(0.0).powf(light.shininess);
            total += w;
            if camera.contains(px, py) && ids.get(i as u32, j as u32) == Some(sphere.id) {
                shown += w * ids.point_light(i as u32, j as u32);
            }
        }
    }
    if total > 0.0 { shown / total } else { 0.0 }
}

/// The visible spheres of an image by their spot (see [`TruthParticle`]); `light` is the point
/// light the image was rendered with.
pub fn visible_truth(
    spheres: &[Sphere],
    camera: &Camera,
    ids: &IdBuffer,
    sizes: &Sizes,
    light: &PointLight,
) -> Vec<TruthParticle> {
    visible_truth_by_disk(spheres, camera, ids, sizes, light, 0.0)
}

/// The visible spheres of an image by their spot and their disk: at least `min_disk_fraction` of
/// the disk shown (see [`TruthParticle`]; 0 is [`visible_truth`]).
pub fn visible_truth_by_disk(
    spheres: &[Sphere],
    camera: &Camera,
    ids: &IdBuffer,
    sizes: &Sizes,
    light: &PointLight,
    min_disk_fraction: f64,
) -> Vec<TruthParticle> {
    spheres
        .iter()
        .filter(|s| {
            spot_visible_fraction(s, camera, ids, light) >= SPOT_VISIBLE_FRACTION
                && (min_disk_fraction <= 0.0 || disk_visible_fraction(s, camera, ids) >= min_disk_fraction)
        })
        .map(|s| {
            let [x, y, _] = camera.project(s.center);
            TruthParticle {
                id: s.id,
                x,
                y,
                radius_px: s.radius * camera.px_per_metre,
                class: sizes.classify_diameter(2.0 * s.radius),
            }
        })
        .collect()
}

/// How the counter did on one image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ImageValidation {
    /// Visible small spheres (ground truth).
    pub visible_small: usize,
    /// Visible large spheres (ground truth).
    pub visible_large: usize,
    /// Detections classified small.
    pub found_small: usize,
    /// Detections classified large.
    pub found_large: usize,
    /// Detections matched to a visible sphere.
    pub matched: usize,
    /// Detections matched to no visible sphere, or to one already matched.
    pub false_positives: usize,
    /// Of the false positives, those classified large.
    pub false_positives_large: usize,
    /// Visible small spheres without a detection.
    pub misses_small: usize,
    /// Visible large spheres without a detection.
    pub misses_large: usize,
    /// Large spheres detected but classified small.
    pub large_as_small: usize,
    /// Small spheres detected but classified large.
    pub small_as_large: usize,
}

impl ImageValidation {
    /// Visible spheres of both classes.
    pub fn visible(&self) -> usize {
        self.visible_small + self.visible_large
    }

    /// Visible spheres without a detection.
    pub fn misses(&self) -> usize {
        self.misses_small + self.misses_large
    }

    /// Detected spheres given the wrong class.
    pub fn misclassified(&self) -> usize {
        self.large_as_small + self.small_as_large
    }

    /// (false positives + misses + misclassifications) / visible spheres, both classes: small
    /// spheres dominate it (about 7 per large one in a top view of the typical sample).
    pub fn error_rate(&self) -> f64 {
        (self.false_positives + self.misses() + self.misclassified()) as f64 / self.visible().max(1) as f64
    }

    /// The error rate the counter is judged by ("errs on fewer than 2 % of large particles"): errors that touch
    /// the large count — visible large spheres missed, detections classified large that match no
    /// visible sphere, large spheres classified small and small ones classified large — over the
    /// visible large spheres. Errors of opposite sign add here (they cancel in
    /// [`Self::large_count_error`]).
    pub fn large_error_rate(&self) -> f64 {
        (self.misses_large + self.misclassified() + self.false_positives_large) as f64
            / self.visible_large.max(1) as f64
    }

    /// |large found − large visible| / large visible: the error of the number the segregation
    /// measure uses (errors of opposite sign cancel here, not in [`Self::large_error_rate`]).
    pub fn large_count_error(&self) -> f64 {
        (self.found_large as f64 - self.visible_large as f64).abs() / self.visible_large.max(1) as f64
    }

    /// Adds the counts of another image (to pool several images).
    pub fn add(&mut self, o: &ImageValidation) {
        self.visible_small += o.visible_small;
        self.visible_large += o.visible_large;
        self.found_small += o.found_small;
        self.found_large += o.found_large;
        self.matched += o.matched;
        self.false_positives += o.false_positives;
        self.false_positives_large += o.false_positives_large;
        self.misses_small += o.misses_small;
        self.misses_large += o.misses_large;
        self.large_as_small += o.large_as_small;
        self.small_as_large += o.small_as_large;
    }
}

impl std::fmt::Display for ImageValidation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "visible {} small + {} large; found {} small + {} large; false positives {} \
             ({} large); misses {} small + {} large; large→small {}, small→large {}; \
             error rate {:.2}%, large error rate {:.2}%, large count error {:.2}%",
            self.visible_small,
            self.visible_large,
            self.found_small,
            self.found_large,
            self.false_positives,
            self.false_positives_large,
            self.misses_small,
            self.misses_large,
            self.large_as_small,
            self.small_as_large,
            100.0 * self.error_rate(),
            100.0 * self.large_error_rate(),
            100.0 * self.large_count_error(),
        )
    }
}

/// Matches detections to the ground truth. A detection matches the sphere the id buffer shows
/// at its position if that sphere is visible, not yet matched, and its projected centre is less
/// than half its radius away; otherwise it is a false positive.
pub fn validate_detections(detections: &[Detection], truth: &[TruthParticle], ids: &IdBuffer) -> ImageValidation {
    let mut v = ImageValidation::default();
    let mut by_id: std::collections::HashMap<u32, (usize, bool)> =
        truth.iter().enumerate().map(|(k, t)| (t.id, (k, false))).collect();
    for t in truth {
        match t.class {
            SizeClass::Small => v.visible_small += 1,
            SizeClass::Large => v.visible_large += 1,
        }
    }
    for d in detections {
        match d.class {
            SizeClass::Small => v.found_small += 1,
            SizeClass::Large => v.found_large += 1,
        }
        let hit = ids.at(d.x, d.y).and_then(|id| by_id.get_mut(&id)).filter(|(k, used)| {
            let t = &truth[*k];
            !*used && (d.x - t.x).hypot(d.y - t.y) < 0.5 * t.radius_px
        });
        match hit {
            Some((k, used)) => {
                *used = true;
                v.matched += 1;
                match (truth[*k].class, d.class) {
                    (SizeClass::Large, SizeClass::Small) => v.large_as_small += 1,
                    (SizeClass::Small, SizeClass::Large) => v.small_as_large += 1,
                    _ => {}
                }
            }
            None => {
                v.false_positives += 1;
                if d.class == SizeClass::Large {
                    v.false_positives_large += 1;
                }
            }
        }
    }
    for (k, used) in by_id.values() {
        if !used {
            match truth[*k].class {
                SizeClass::Small => v.misses_small += 1,
                SizeClass::Large => v.misses_large += 1,
            }
        }
    }
    v
}

/// Numbers of large spheres at the top (n_t) and at the bottom (n_b).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopBottom {
    /// Large spheres at the top surface, n_t.
    pub n_t: usize,
    /// Large spheres at the bottom, n_b.
    pub n_b: usize,
}

impl TopBottom {
    /// p = n_t / (n_t + n_b); `None` when both are zero.
    pub fn p(&self) -> Option<f64> {
        let n = self.n_t + self.n_b;
        (n > 0).then(|| self.n_t as f64 / n as f64)
    }
}

/// n_t and n_b by the height rule ([`HeightRule::counts`]); classes from the diameters,
/// `base_z` the zero height (the plate's lowest position, metres).
pub fn height_rule_counts(spheres: &[Sphere], sizes: &Sizes, base_z: f64, rule: &HeightRule) -> TopBottom {
    let heights = |class: SizeClass| {
        spheres
            .iter()
            .filter(move |s| sizes.classify_diameter(2.0 * s.radius) == class)
            .map(move |s| (s.center[2] - base_z) / sizes.d_large)
    };
    let small: Vec<f64> = heights(SizeClass::Small).collect();
    let small_mean = (!small.is_empty()).then(|| small.iter().sum::<f64>() / small.len() as f64);
    let (n_t, n_b) = rule.counts(heights(SizeClass::Large), small_mean);
    TopBottom { n_t, n_b }
}

/// Validation of one state in one call: render top and bottom views, count, compare with the id
/// buffers, and compare the images' n_t, n_b with the height rule.
#[derive(Debug, Clone)]
pub struct StateValidation {
    /// Counter against the top view's id buffer.
    pub top: ImageValidation,
    /// Counter against the bottom view's id buffer.
    pub bottom: ImageValidation,
    /// n_t = large found in the top view, n_b = large found in the bottom view.
    pub images: TopBottom,
    /// n_t, n_b from the height rule.
    pub heights: TopBottom,
}

impl std::fmt::Display for StateValidation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = |tb: &TopBottom| tb.p().map_or("n/a".to_string(), |p| format!("{p:.3}"));
        writeln!(f, "top view:    {}", self.top)?;
        writeln!(f, "bottom view: {}", self.bottom)?;
        writeln!(f, "images:      n_t = {}, n_b = {}, p = {}", self.images.n_t, self.images.n_b, p(&self.images))?;
        write!(f, "height rule: n_t = {}, n_b = {}, p = {}", self.heights.n_t, self.heights.n_b, p(&self.heights))
    }
}

/// Renders the top and bottom views of `spheres` in `container` at `px_per_d_large` pixels per
/// d_L with `options`, counts both with the matching [`Counter`], and validates (see
/// [`StateValidation`]). `base_z` is the zero of height for the height rule.
pub fn validate_state(
    spheres: &[Sphere],
    container: Container,
    sizes: Sizes,
    base_z: f64,
    px_per_d_large: f64,
    options: &RenderOptions,
    rule: &HeightRule,
) -> Result<StateValidation> {
    validate_state_by_disk(spheres, container, sizes, base_z, px_per_d_large, options, rule, 0.0)
}

/// [`validate_state`] with the disk as part of the rule of visible, for the ground truth and the
/// counter alike ([`visible_truth_by_disk`], [`crate::CounterConfig::min_disk_fraction`]).
#[allow(clippy::too_many_arguments)]
pub fn validate_state_by_disk(
    spheres: &[Sphere],
    container: Container,
    sizes: Sizes,
    base_z: f64,
    px_per_d_large: f64,
    options: &RenderOptions,
    rule: &HeightRule,
    min_disk_fraction: f64,
) -> Result<StateValidation> {
    sizes.check()?;
    let s = sizes.px_per_metre(positive("px_per_d_large", px_per_d_large)?);
    let counter = Counter::for_rendering_by_disk(sizes, s, options, min_disk_fraction)?;
    let one = |camera: Camera, seed_offset: u64| -> Result<(ImageValidation, usize)> {
        let mut opts = *options;
        opts.imperfections.seed = options.imperfections.seed.wrapping_add(seed_offset);
        let r = render(spheres, &camera, &opts)?;
        let det = counter.count(&r.point, &r.diffuse)?;
        let truth =
            visible_truth_by_disk(spheres, &camera, &r.ids, &sizes, &opts.illumination.point, min_disk_fraction);
        let v = validate_detections(&det, &truth, &r.ids);
        Ok((v, v.found_large))
    };
    let (top, n_t) = one(Camera::top(container, s)?, 0)?;
    let (bottom, n_b) = one(Camera::bottom(container, s)?, 1)?;
    Ok(StateValidation {
        top,
        bottom,
        images: TopBottom { n_t, n_b },
        heights: height_rule_counts(spheres, &sizes, base_z, rule),
    })
}
