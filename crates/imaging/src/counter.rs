//! The paper's particle counter (§IV A): candidate centres from the spots of the point-light
//! image, then normalized cross-correlation of each candidate's patch of the diffuse image with
//! templates of an isolated small and an isolated large sphere; the better match decides.
//!
//! Steps, in order:
//! 1. smooth the point-light image (Gaussian, `spot_smoothing_px`), keep pixels at or above
//!    `spot_threshold` that are the maximum of their `(2r+1)²` block
//!    (`imageproc::suppress::suppress_non_maximum`, r = `nms_radius_px`);
//! 2. refine each peak to the intensity-weighted centroid of its spot;
//! 3. find the candidate's own visible region in the (smoothed) diffuse image: the pixels
//!    reached from the centre by steps that never brighten by more than `region_tolerance` grey
//!    levels (a sphere's shading falls monotonically from its centre to its dark rim, so the
//!    region stops at the rim or at an occluder's rim), within `mask_radius · R_L`, dilated by
//!    `region_dilation_px` so that it includes the rim itself;
//! 4. correlate the patch with both templates inside that region (normalized cross-correlation,
//!    zero-mean by default, see [`CorrelationMethod`]); the larger score wins.
//!
//! Why the region: in a dense packing a fixed disk around a small sphere is full of its
//! neighbours, and partly hidden spheres show only a crescent. Restricted to the particle's own
//! pixels, a small sphere is a dome that ends in a dark rim at `r_S` (small template), a large
//! sphere a dome that is still bright there (large template).

use image::{GrayImage, Luma, Rgb, RgbImage};
use imageproc::template_matching::{MatchTemplateMethod, find_extremes, match_template_with_mask};

use crate::error::{Error, Result, non_negative, positive};
use crate::geometry::{Camera, SizeClass, Sizes, Sphere, View};
use crate::render::{Imperfections, RenderOptions, render};

/// Parameters of the counter. [`CounterConfig::new`] derives them from the sizes and the scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CounterConfig {
    /// The two diameters, metres.
    pub sizes: Sizes,
    /// Image scale, pixels per metre.
    pub px_per_metre: f64,
    /// Minimum grey level (0–255) of a spot in the smoothed point-light image.
    pub spot_threshold: u8,
    /// σ of the Gaussian smoothing applied before spot detection, pixels (0 disables it).
    pub spot_smoothing_px: f64,
    /// Half-width of the non-maximum-suppression block, pixels.
    pub nms_radius_px: u32,
    /// Outer bound of the compared region, in units of the large radius.
    pub mask_radius: f64,
    /// σ of the Gaussian smoothing of the diffuse image before region growing, pixels.
    pub region_smoothing_px: f64,
    /// Largest brightening (grey levels) allowed in one step of region growing.
    pub region_tolerance: f64,
    /// Dilation of the grown region, pixels.
    pub region_dilation_px: u32,
    /// How a patch is compared with a template.
    pub method: CorrelationMethod,
    /// A candidate is large only if its large score exceeds its small score by this margin
    /// (small spheres are the majority, and a particle seen only inside `r_S` is ambiguous).
    pub large_margin: f32,
}

/// How a patch of the diffuse image is compared with a template, inside the mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CorrelationMethod {
    /// Zero-mean normalized cross-correlation (Pearson correlation of patch and template).
    /// The default.
    #[default]
    ZeroMean,
    /// imageproc's `MatchTemplateMethod::CrossCorrelationNormalized` with the mask
    /// (`match_template_with_mask`). It does not subtract the means, so in a dense packing, where the patch
    /// is bright almost everywhere, both templates score near 1 and the large one nearly always
    /// wins (measured on the typical sample: 93 % errors, every small sphere called large). Kept
    /// to make that comparison reproducible.
    Imageproc,
}

impl CounterConfig {
    /// Defaults for the given sizes and scale: threshold 100/255, smoothing σ = 1 px, suppression
    /// block half-width 0.3 d_S (two spots are at least d_S apart), region within 1.1 R_L grown
    /// with a tolerance of 3 grey levels on the diffuse image smoothed with σ = 1 px, dilated by
    /// 2 px; large only if its score beats the small one by 0.06.
    pub fn new(sizes: Sizes, px_per_metre: f64) -> CounterConfig {
        let d_small_px = sizes.d_small * px_per_metre;
        CounterConfig {
            sizes,
            px_per_metre,
            spot_threshold: 100,
            spot_smoothing_px: 1.0,
            nms_radius_px: (0.3 * d_small_px).round().max(1.0) as u32,
            mask_radius: 1.1,
            region_smoothing_px: 1.0,
            region_tolerance: 3.0,
            region_dilation_px: 2,
            method: CorrelationMethod::ZeroMean,
            large_margin: 0.06,
        }
    }

    fn check(&self) -> Result<()> {
        self.sizes.check()?;
        positive("px_per_metre", self.px_per_metre)?;
        non_negative("spot_smoothing_px", self.spot_smoothing_px)?;
        positive("mask_radius", self.mask_radius)?;
        non_negative("region_smoothing_px", self.region_smoothing_px)?;
        non_negative("region_tolerance", self.region_tolerance)?;
        if self.nms_radius_px == 0 {
            return Err(Error::InvalidParameter {
                field: "nms_radius_px",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        Ok(())
    }

    /// Radius of a class in pixels.
    pub fn radius_px(&self, class: SizeClass) -> f64 {
        0.5 * self.sizes.diameter(class) * self.px_per_metre
    }

    /// Half-width `h` of the square templates, which are `2h + 1` pixels wide.
    pub fn template_half_px(&self) -> u32 {
        (self.mask_radius * self.radius_px(SizeClass::Large)).ceil() as u32
    }
}

/// Diffuse-light templates of an isolated small and large sphere, centred in `(2h+1)²` images.
#[derive(Debug, Clone)]
pub struct Templates {
    /// Template of the small sphere.
    pub small: GrayImage,
    /// Template of the large sphere.
    pub large: GrayImage,
}

impl Templates {
    /// Renders both templates with the renderer itself: an isolated sphere of each size under
    /// the diffuse light of `options`, with its blur but without noise or uneven illumination.
    pub fn render(config: &CounterConfig, options: &RenderOptions) -> Result<Templates> {
        config.check()?;
        let h = config.template_half_px();
        let s = config.px_per_metre;
        let half = (h as f64 + 0.5) / s;
        let camera = Camera::with_window(View::Top, [-half, half], [-half, half], s)?;
        debug_assert_eq!(camera.width, 2 * h + 1);
        let opts = RenderOptions {
            illumination: options.illumination,
            imperfections: Imperfections {
                blur_sigma_px: options.imperfections.blur_sigma_px,
                ..Imperfections::NONE
            },
        };
        let one = |d: f64| -> Result<GrayImage> {
            let sphere = Sphere { center: [0.0, 0.0, 0.0], radius: 0.5 * d, id: 0 };
            Ok(render(&[sphere], &camera, &opts)?.diffuse)
        };
        Ok(Templates { small: one(config.sizes.d_small)?, large: one(config.sizes.d_large)? })
    }
}

/// One particle found by the counter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Column of the spot's centroid, continuous pixel coordinates.
    pub x: f64,
    /// Row of the spot's centroid, continuous pixel coordinates.
    pub y: f64,
    /// The class whose template matched better.
    pub class: SizeClass,
    /// Normalized cross-correlation with the small template.
    pub score_small: f32,
    /// Normalized cross-correlation with the large template.
    pub score_large: f32,
}

/// The counter: configuration and templates.
#[derive(Debug, Clone)]
pub struct Counter {
    config: CounterConfig,
    templates: Templates,
}

impl Counter {
    /// A counter with the given configuration and templates.
    pub fn new(config: CounterConfig, templates: Templates) -> Result<Counter> {
        config.check()?;
        let side = 2 * config.template_half_px() + 1;
        for (field, t) in
            [
            ("small template", &templates.small),
            ("large template", &templates.large),
        ]
        {
            if t.dimensions() != (side, side) {
                return Err(Error::SizeMismatch {
                    field,
                    width: t.width(),
                    height: t.height(),
                    expected_width: side,
                    expected_height: side,
                });
            }
        }
        Ok(Counter { config, templates })
    }

    /// The counter for images rendered with `options` at `px_per_metre`: default configuration,
    /// templates rendered with the same lights and blur.
    pub fn for_rendering(sizes: Sizes, px_per_metre: f64, options: &RenderOptions) -> Result<Counter> {
        let config = CounterConfig::new(sizes, px_per_metre);
        let templates = Templates::render(&config, options)?;
        Counter::new(config, templates)
    }

    /// The configuration.
    pub fn config(&self) -> &CounterConfig {
        &self.config
    }

    /// The templates.
    pub fn templates(&self) -> &Templates {
        &self.templates
    }

    /// Candidate centres: spots of the point-light image, refined to their centroids.
    pub fn candidates(&self, point: &GrayImage) -> Vec<[f64; 2]> {
        let c = &self.config;
        let smooth = if c.spot_smoothing_px > 0.0 {
            imageproc::filter::gaussian_blur_f32(point, c.spot_smoothing_px as f32)
        } else {
            point.clone()
        };
        let peaks = imageproc::suppress::suppress_non_maximum(&smooth, c.nms_radius_px);
        let (w, h) = smooth.dimensions();
        let r = c.nms_radius_px as i64;
        let thr = c.spot_threshold;
        let mut out = Vec::new();
        for (i, j, p) in peaks.enumerate_pixels() {
            if p[0] < thr.max(1) {
                continue;
            }
            // centroid of the spot: weights (v − thr) within the suppression block
            let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
            for dj in -r..=r {
                for di in -r..=r {
                    let (x, y) = (i as i64 + di, j as i64 + dj);
                    if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 || di * di + dj * dj > r * r {
                        continue;
                    }
                    let v = smooth.get_pixel(x as u32, y as u32)[0];
                    if v >= thr {
                        let wgt = f64::from(v - thr) + 1.0;
                        sw += wgt;
                        sx += wgt * (x as f64 + 0.5);
                        sy += wgt * (y as f64 + 0.5);
                    }
                }
            }
            out.push([sx / sw, sy / sw]);
        }
        out
    }

    /// Scores `(small, large)` of the diffuse image's patch centred at `(x, y)`; `smooth` is the
    /// diffuse image smoothed by `region_smoothing_px` (see [`Counter::count`]).
    fn scores(&self, diffuse: &GrayImage, smooth: &GrayImage, x: f64, y: f64) -> (f32, f32) {
        let c = &self.config;
        let h = c.template_half_px() as i64;
        let side = (2 * h + 1) as u32;
        let (w, ht) = diffuse.dimensions();
        let (ci, cj) = (x.floor() as i64, y.floor() as i64);
        let at = |img: &GrayImage, a: i64, b: i64| -> Option<u8> {
            let (xi, yj) = (ci - h + a, cj - h + b);
            (xi >= 0 && yj >= 0 && xi < w as i64 && yj < ht as i64)
                .then(|| img.get_pixel(xi as u32, yj as u32)[0])
        };
        let patch = GrayImage::from_fn(side, side, |a, b| Luma([at(diffuse, a as i64, b as i64).unwrap_or(0)]));
        // region growing from the centre, breadth first (about radially outward)
        let rmax = c.mask_radius * c.radius_px(SizeClass::Large);
        let n = side as usize;
        let mut region = vec![false; n * n];
        let mut queue = std::collections::VecDeque::new();
        let start = (h as usize) * n + h as usize;
        if at(smooth, h, h).is_some() {
            region[start] = true;
            queue.push_back((h, h));
        }
        while let Some((a, b)) = queue.pop_front() {
            let v = f64::from(at(smooth, a, b).unwrap_or(0));
            for (da, db) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                let (qa, qb) = (a + da, b + db);
                if qa < 0 || qb < 0 || qa >= side as i64 || qb >= side as i64 {
                    continue;
                }
                let k = qb as usize * n + qa as usize;
                if region[k] || ((qa - h) as f64).hypot((qb - h) as f64) > rmax {
                    continue;
                }
                let Some(q) = at(smooth, qa, qb) else { continue };
                if f64::from(q) <= v + c.region_tolerance {
                    region[k] = true;
                    queue.push_back((qa, qb));
                }
            }
        }
        let d = c.region_dilation_px as i64;
        let mask = GrayImage::from_fn(side, side, |a, b| {
            let (a, b) = (a as i64, b as i64);
            if ((a - h) as f64).hypot((b - h) as f64) > rmax || at(diffuse, a, b).is_none() {
                return Luma([0]);
            }
            for qb in (b - d).max(0)..=(b + d).min(side as i64 - 1) {
                for qa in (a - d).max(0)..=(a + d).min(side as i64 - 1) {
                    if (qa - a) * (qa - a) + (qb - b) * (qb - b) <= d * d && region[qb as usize * n + qa as usize] {
                        return Luma([1]);
                    }
                }
            }
            Luma([0])
        });
        let score = |t: &GrayImage| match c.method {
            CorrelationMethod::ZeroMean => zero_mean_ncc(&patch, t, &mask),
            CorrelationMethod::Imageproc => {
                let m = match_template_with_mask(
                    &patch,
                    t,
                    MatchTemplateMethod::CrossCorrelationNormalized,
                    &mask,
                );
                find_extremes(&m).max_value
            }
        };
        (score(&self.templates.small), score(&self.templates.large))
    }

    /// Finds and classifies all particles: candidates from `point`, classes from `diffuse`.
    pub fn count(&self, point: &GrayImage, diffuse: &GrayImage) -> Result<Vec<Detection>> {
        if point.dimensions() != diffuse.dimensions() {
            return Err(Error::SizeMismatch {
                field: "diffuse image",
                width: diffuse.width(),
                height: diffuse.height(),
                expected_width: point.width(),
                expected_height: point.height(),
            });
        }
        let smooth = if self.config.region_smoothing_px > 0.0 {
            imageproc::filter::gaussian_blur_f32(diffuse, self.config.region_smoothing_px as f32)
        } else {
            diffuse.clone()
        };
        Ok(self
            .candidates(point)
            .into_iter()
            .map(|[x, y]| {
                let (score_small, score_large) = self.scores(diffuse, &smooth, x, y);
                let class = if score_large > score_small + self.config.large_margin { SizeClass::Large } else { SizeClass::Small };
                Detection { x, y, class, score_small, score_large }
            })
            .collect())
    }
}

/// Zero-mean normalized cross-correlation (Pearson) of `template` with `region`, restricted to
/// `mask != 0` (if `region` is larger, the best over all windows). No variance scores −1.
fn zero_mean_ncc(region: &GrayImage, template: &GrayImage, mask: &GrayImage) -> f32 {
    let (tw, th) = template.dimensions();
    let (rw, rh) = region.dimensions();
    let idx: Vec<(u32, u32, f64)> = mask
        .enumerate_pixels()
        .filter(|(_, _, m)| m[0] != 0)
        .map(|(a, b, _)| (a, b, f64::from(template.get_pixel(a, b)[0])))
        .collect();
    let n = idx.len() as f64;
    if n < 2.0 {
        return -1.0;
    }
    let t_mean = idx.iter().map(|p| p.2).sum::<f64>() / n;
    let t_var: f64 = idx.iter().map(|p| (p.2 - t_mean).powi(2)).sum();
    let mut best = -1.0f64;
    for oy in 0..=(rh - th) {
        for ox in 0..=(rw - tw) {
            let (mut si, mut sii, mut sti) = (0.0, 0.0, 0.0);
            for &(a, b, t) in &idx {
                let v = f64::from(region.get_pixel(a + ox, b + oy)[0]);
                si += v;
                sii += v * v;
                sti += (t - t_mean) * v;
            }
            let i_var = sii - si * si / n;
            if i_var > 0.0 && t_var > 0.0 {
                best = best.max(sti / (t_var * i_var).sqrt());
            }
        }
    }
    best as f32
}

/// Number of detections of each class, `(small, large)`.
pub fn class_counts(detections: &[Detection]) -> (usize, usize) {
    let large = detections.iter().filter(|d| d.class == SizeClass::Large).count();
    (detections.len() - large, large)
}

/// The paper's Fig. 1 (right): the diffuse image in grey with a red circle of radius
/// `radius_px` on every large particle found and a small green dot on every small one.
pub fn annotate(diffuse: &GrayImage, detections: &[Detection], radius_px: f64) -> RgbImage {
    let mut out = RgbImage::from_fn(diffuse.width(), diffuse.height(), |i, j| {
        let v = diffuse.get_pixel(i, j)[0];
        Rgb([v, v, v])
    });
    let r = radius_px.round() as i32;
    for d in detections {
        let c = (d.x.floor() as i32, d.y.floor() as i32);
        match d.class {
            SizeClass::Large => {
                for dr in [-1, 0, 1] {
                    imageproc::drawing::draw_hollow_circle_mut(&mut out, c, r + dr, Rgb([255, 40, 40]));
                }
            }
            SizeClass::Small => {
                imageproc::drawing::draw_filled_circle_mut(&mut out, c, 2, Rgb([40, 220, 40]));
            }
        }
    }
    out
}
