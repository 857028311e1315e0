//! The paper's particle counter (§IV A): candidate centres from the spots of the point-light
//! image, then normalized cross-correlation of each candidate's patch of the diffuse image with
//! templates of an isolated small and an isolated large sphere, and the spot itself measured
//! against the point-light images of the same two isolated spheres.
//!
//! Steps, in order:
//! 1. smooth the point-light image (Gaussian, `spot_smoothing_px`), keep pixels at or above
//!    `spot_threshold` that are the maximum of their `(2r+1)²` block
//!    (`imageproc::suppress::suppress_non_maximum`, r = `nms_radius_px`);
//! 2. refine each peak to the intensity-weighted centroid of its spot;
//! 3. find the candidate's own visible region in the (smoothed) diffuse image: rays from the spot
//!    that stop where the intensity rises by more than `region_tolerance` above its minimum so
//!    far (the seam to a neighbour or an occluder), shrunk by `rim_margin_px`, within
//!    `mask_radius · R_L`;
//! 4. correlate the patch, centred for each class on the sphere centre the spot implies, with
//!    both templates inside that region (zero-mean normalized cross-correlation by default, see
//!    [`CorrelationMethod`]): the scores of [`Detection`];
//! 5. measure the spot: its area above half its height ([`Detection::spot_area_px`]) and its
//!    light above the point light's dim level ([`Templates::dim_level`], summed downhill from the
//!    peak so that a neighbour's spot joined by the blur is not added), relative to a whole spot
//!    of its class under the local illumination ([`Detection::spot_fraction`]; the local
//!    illumination is the median peak of the candidates within `gain_radius`);
//! 6. decide: with `spot_size_class` (the default) a spot of at least `large_spot_min` of the
//!    large template's area is a large sphere, any other a small one, except in the ambiguous
//!    band up to `ambiguous_spot_max` small spots' area (non-empty only at small diameter
//!    ratios: at d_L/d_S = 1.5 a whole small spot has 0.51 of a large one's area), where the
//!    diffuse dome's curvature decides; without `spot_size_class` the larger correlation score
//!    decides (the paper's rule, `large_margin` in favour of small);
//! 7. keep the candidate if its spot fraction is at least what the counter measures on a spot that
//!    is exactly half hidden (`min_spot_light` = 0.5 is the ground truth's own definition of
//!    visible; the measured value of a half-hidden spot is calibrated per class on the counter's
//!    own renderings, [`Templates::half_hidden_fraction`] under an occluder and
//!    [`Templates::half_cut_fraction`] at the image's edge, the hidden half measured on those
//!    images, never with the validator's visibility rule), and, if the
//!    spot says small, none of: brighter than `small_spot_light_max` whole small spots; a patch
//!    whose large score beats its small one by `large_veto_margin`; a diffuse dome flatter than
//!    the geometric mean of the two templates' ([`Detection::curvature`], fitted within R_S).
//!    All three mark the uncovered edge of a large sphere's hidden spot, which looks like a small
//!    spot.
//!
//! With [`CounterConfig::min_disk_fraction`] set (off by default) a candidate is also dropped
//! when the region that rays from its spot reach ([`CounterConfig::disk_tolerance`]), eroded by
//! [`CounterConfig::disk_erosion_px`], covers less than that fraction of its disk
//! ([`Detection::disk_fraction`]), the counter's side of the ground truth's disk rule;
//! docs/imaging.md measures how well it does.
//!
//! Why the spot decides the class by default. The spot's width scales with the sphere's radius
//! (half maximum at `0.24 R`) and the spot is, by the definition of visible, at least half
//! shown; the diffuse shading of a large sphere of which only the cap shows between small
//! neighbours is, inside that cap, an affine copy of a small sphere's, which a zero-mean
//! correlation cannot tell apart. On the engine packings of the tests, before the calibration
//! and the veto of step 7, the correlation rule missed 79 of 455 visible large spheres (6.7 %
//! errors over 8 images), the spot rule none (3.2 %).
//!
//! Why the region: in a dense packing a fixed disk around a small sphere is full of its
//! neighbours, and partly hidden spheres show only a crescent. Region growing pixel by pixel
//! leaks (a path can climb a neighbour's dome in small steps sideways); rays from the spot
//! cannot.

use image::{GrayImage, Luma, Rgb, RgbImage};
use imageproc::template_matching::{MatchTemplateMethod, find_extremes, match_template_with_mask};

use crate::error::{Error, Result, non_negative, positive};
use crate::geometry::{Camera, SizeClass, Sizes, Sphere, View};
use crate::render::{Imperfections, Optics, RenderOptions, render};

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
    /// σ of the Gaussian smoothing of the diffuse image before the rays are cast, pixels.
    pub region_smoothing_px: f64,
    /// A ray stops where the smoothed diffuse image rises by more than this (grey levels) above
    /// its minimum along the ray so far.
    pub region_tolerance: f64,
    /// The compared region ends this far inside the seam where its ray stopped, pixels (the
    /// blurred seam mixes in the neighbour's light, which the isolated templates lack).
    pub rim_margin_px: f64,
    /// How a patch is compared with a template.
    pub method: CorrelationMethod,
    /// A candidate is large only if its large score exceeds its small score by this margin
    /// (small spheres are the majority, and a particle seen only inside `r_S` is ambiguous).
    pub large_margin: f32,
    /// Decide the class by the spot's area instead of the correlation scores (see the module
    /// doc): large if the spot has at least `large_spot_min` of the large template's area.
    pub spot_size_class: bool,
    /// Radius of the neighbourhood that sets the local illumination, units of R_L.
    pub gain_radius: f64,
    /// With `spot_size_class`: a spot of at least this fraction of the large template's spot area
    /// is a visible large sphere's.
    pub large_spot_min: f64,
    /// With `spot_size_class`: spots of area in `[large_spot_min · A_L, ambiguous_spot_max · A_S)`
    /// (A_L, A_S the templates' spot areas) are ambiguous and classed by the diffuse dome's
    /// curvature instead (large if flatter than the geometric mean of the templates'). The band
    /// is empty unless the diameter ratio is small: at d_L/d_S = 2 a whole small spot has about
    /// 0.3 A_L, at 1.5 about 0.52 A_L, more than half a large one's.
    pub ambiguous_spot_max: f64,
    /// A candidate is kept only if its spot's light (summed above the dim level) shows at least
    /// this fraction of a whole spot's of its class under the local illumination, the measured
    /// fraction being calibrated by [`Templates::half_hidden_fraction`] (0 keeps all). The
    /// default, 0.5, is the fraction the ground truth's definition of visible uses too.
    pub min_spot_light: f64,
    /// A candidate is kept only if the region its rays reach (step 3's rays, stopping at a rise
    /// of `disk_tolerance`, seeded again inside that region, and eroded by `disk_erosion_px`)
    /// covers at least this fraction of the disk of its class around the centre its spot
    /// implies ([`Detection::disk_fraction`]; 0, the default, keeps all). With the ground truth's disk rule
    /// ([`crate::visible_truth_by_disk`]) it is set to the same fraction, usually
    /// [`crate::DISK_VISIBLE_FRACTION`]: a sphere of which less than half the disk shows (a large
    /// sphere seen from below through the gaps of a layer of small ones, or only its cap among
    /// small ones) cannot be told by its size.
    pub min_disk_fraction: f64,
    /// With `min_disk_fraction`: the rise (grey levels of the smoothed diffuse image) above
    /// its least value so far at which a ray of the disk's region stops. Larger than
    /// `region_tolerance`: a sphere shadowed on one side by its neighbours is brighter on the
    /// other, and rays at step 3's tolerance stop on that slope of its own dome (in the top views
    /// they found less than half of many a disk that was 60 % shown, docs/imaging.md).
    pub disk_tolerance: f64,
    /// With `min_disk_fraction`: pixels closer than this to the edge of the rays' region are not
    /// counted as shown. A ray stops only once the rise at a seam exceeds `disk_tolerance`, a
    /// few pixels into the blurred seam and the dim rim of the sphere in front; the erosion takes
    /// that band off along the whole edge of the region, whose length (a large sphere seen
    /// through the gaps of a layer of small ones shows a star-shaped region) a margin along each
    /// ray would not follow. By default [`DISK_EROSION_BASE_PX`] plus
    /// [`DISK_EROSION_PER_SMALL_RADIUS`] times the small radius in pixels: the band the rays
    /// cross before the rise is wider in front of a larger sphere, whose dim rim is wider.
    pub disk_erosion_px: f64,
    /// A candidate classified small whose spot is brighter than this multiple of a whole small
    /// spot is the uncovered edge of a large sphere's spot, and is dropped.
    pub small_spot_light_max: f64,
    /// A candidate whose spot is small but whose large score beats its small score by more than
    /// this is dropped (`f32::INFINITY` disables it).
    pub large_veto_margin: f32,
    /// Radius of the curvature fit, units of R_S.
    pub curvature_radius: f64,
    /// Drop a small-spot candidate whose diffuse curvature is nearer the large template's.
    pub curvature_veto: bool,
}

/// How a patch of the diffuse image is compared with a template, inside the mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CorrelationMethod {
    /// Zero-mean normalized cross-correlation (Pearson correlation of patch and template).
    /// The default.
    #[default]
    ZeroMean,
    /// imageproc's `MatchTemplateMethod::CrossCorrelationNormalized` with the mask
    /// (`match_template_with_mask`). It does not subtract the means, so in a dense packing, where
    /// the patch is bright almost everywhere, both templates score near 1 and the large one nearly
    /// always wins: measured on the engine packings of the tests, with the ray region and the
    /// correlation deciding, 89–92 % errors, nearly every small sphere called large (the seams
    /// between touching spheres are far brighter than the isolated templates' dark surround).
    /// Kept to make that comparison reproducible.
    Imageproc,
    /// Normalized cross-correlation without mean subtraction, computed here: the cosine of the
    /// angle between patch and template inside the mask, equivalently the least-squares fit of
    /// the patch by `gain × template`. Scores as [`CorrelationMethod::Imageproc`] does, without
    /// its cost.
    Gain,
}

impl CounterConfig {
    /// Defaults for the given sizes and scale: threshold 100/255, smoothing σ = 1 px, suppression
    /// block half-width 0.3 d_S (two spots are at least d_S apart); region within 1.1 R_L, rays
    /// stopping at a rise of 10 grey levels on the diffuse image smoothed with σ = 1 px, region
    /// ending 1.5 px inside the seam; class by the spot (large from half the large template's spot
    /// area); kept if the spot shows at least half a whole spot's light and, if small, at most
    /// 1.2 times a small one's, its large score not above its small one and its diffuse curvature
    /// (fitted within R_S) not nearer the large template's; local illumination from the candidates
    /// within 4 R_L; no disk rule, and with one the disk's rays stopping at a rise of 20 grey
    /// levels and their region eroded by 3 px (both chosen on the final states of the quick
    /// preset's runs, docs/imaging.md).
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
            region_tolerance: 10.0,
            rim_margin_px: 1.5,
            method: CorrelationMethod::ZeroMean,
            large_margin: 0.06,
            spot_size_class: true,
            gain_radius: 4.0,
            large_spot_min: 0.5,
            ambiguous_spot_max: 1.15,
            min_spot_light: 0.5,
            min_disk_fraction: 0.0,
            disk_tolerance: 20.0,
            disk_erosion_px: DISK_EROSION_BASE_PX + DISK_EROSION_PER_SMALL_RADIUS * 0.5 * d_small_px,
            small_spot_light_max: 1.2,
            large_veto_margin: 0.0,
            curvature_radius: 1.0,
            curvature_veto: true,
        }
    }

    fn check(&self) -> Result<()> {
        self.sizes.check()?;
        positive("px_per_metre", self.px_per_metre)?;
        non_negative("spot_smoothing_px", self.spot_smoothing_px)?;
        positive("mask_radius", self.mask_radius)?;
        non_negative("region_smoothing_px", self.region_smoothing_px)?;
        non_negative("region_tolerance", self.region_tolerance)?;
        non_negative("rim_margin_px", self.rim_margin_px)?;
        non_negative("min_disk_fraction", self.min_disk_fraction)?;
        non_negative("disk_tolerance", self.disk_tolerance)?;
        non_negative("disk_erosion_px", self.disk_erosion_px)?;
        if self.nms_radius_px == 0 {
            return Err(Error::InvalidParameter { field: "nms_radius_px", value: 0.0, reason: "must be at least 1" });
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
    /// Point-light image of the isolated small sphere (same window).
    pub point_small: GrayImage,
    /// Point-light image of the isolated large sphere (same window).
    pub point_large: GrayImage,
    /// Offset `(col, row)` in pixels of the small sphere's spot centroid (as the counter finds
    /// it) from the sphere's centre.
    pub spot_offset_small: [f64; 2],
    /// The same for the large sphere.
    pub spot_offset_large: [f64; 2],
    /// Spot area (see [`Detection::spot_area_px`]), peak grey level and spot light (grey levels
    /// above the dim level summed over the spot's disk) of the small template.
    pub spot_small: (f64, f64, f64),
    /// The same for the large template.
    pub spot_large: (f64, f64, f64),
    /// The spot fraction the counter measures on a sphere whose spot is exactly half hidden
    /// (small, large): measured on a rendering of each template sphere under a small occluder
    /// whose rim passes through the spot's peak, scaled to a true fraction of one half.
    pub half_hidden_fraction: [f64; 2],
    /// The same for a spot cut in half by the image's edge (small, large): the threshold used for
    /// spots whose peak lies within [`EDGE_PX`] of the edge. With periodic lateral boundaries many
    /// spheres straddle the window's edge; at walls none does.
    pub half_cut_fraction: [f64; 2],
    /// Relative curvature of the diffuse templates (small, large), see [`Detection::curvature`].
    pub curvature: [f64; 2],
    /// The brightest a sphere's surface gets outside its spot under the point light, grey levels:
    /// `(ambient + diffuse_gain) · 255`. A spot's light is summed above this level (times the
    /// local illumination), whatever the spot's own peak.
    pub dim_level: f64,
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
            optics: options.optics,
            imperfections: Imperfections { blur_sigma_px: options.imperfections.blur_sigma_px, ..Imperfections::NONE },
        };
        let dim_level = (options.illumination.point.ambient + options.illumination.point.diffuse_gain) * 255.0;
        let one = |d: f64| -> Result<OneTemplate> {
            let sphere = Sphere { center: [0.0, 0.0, 0.0], radius: 0.5 * d, id: 0 };
            let r = render(&[sphere], &camera, &opts)?;
            let centre = h as f64 + 0.5;
            let offset = spot_centroids(config, &r.point)
                .into_iter()
                .map(|[x, y]| [x - centre, y - centre])
                .min_by(|p, q| p[0].hypot(p[1]).total_cmp(&q[0].hypot(q[1])))
                .unwrap_or([0.0, 0.0]);
            let smooth = smoothed(&r.point, config.spot_smoothing_px);
            let (area, peak, at) = spot_area(
                &smooth,
                centre + offset[0],
                centre + offset[1],
                config.radius_px(SizeClass::Large),
                DIM_FRACTION,
            );
            let disk = spot_disk_px(0.5 * d * config.px_per_metre);
            let light = spot_light(&smooth, at, disk, dim_level);
            // calibration: the same sphere with a small one above it whose rim passes through the
            // spot's peak, so that about half the spot is hidden; the counter's spot fraction of
            // that image, scaled to exactly half, is the threshold for this class. The scenes are
            // rendered with the idealised optics (the occluder would otherwise cast its shadow
            // and take the focus), and the true fraction is measured on the images themselves
            // ([`shown_spot_fraction`]), not with the validator's rule.
            let ideal = RenderOptions { optics: Optics::IDEAL, ..opts };
            let bare = RenderOptions { imperfections: Imperfections::NONE, ..ideal };
            let hv = options.illumination.point.half_vector();
            let r_o = 0.5 * config.sizes.d_small;
            let peak_uv = [0.5 * d * hv[0], 0.5 * d * hv[1]];
            let occluder = Sphere { center: [peak_uv[0] + r_o, peak_uv[1], 0.5 * d + r_o], radius: r_o, id: 1 };
            let alone = render(&[sphere], &camera, &bare)?.point;
            let alone_blurred = smoothed(&render(&[sphere], &camera, &ideal)?.point, config.spot_smoothing_px);
            let ideal_light = spot_light(&alone_blurred, at, disk, dim_level);
            let f_true = shown_spot_fraction(&alone, &render(&[sphere, occluder], &camera, &bare)?.point, dim_level);
            let hidden = render(&[sphere, occluder], &camera, &ideal)?;
            let hs = smoothed(&hidden.point, config.spot_smoothing_px);
            let peak_px = [centre + peak_uv[0] * s, centre - peak_uv[1] * s];
            let (_, _, hat) = spot_area(&hs, peak_px[0] - 1.0, peak_px[1], 2.0, DIM_FRACTION);
            let half_hidden =
                spot_light(&hs, hat, disk, dim_level) / ideal_light.max(1e-9) * HALF_VISIBLE / f_true.max(1e-9);
            // the same at the image's edge: a window whose left edge passes through the spot's peak
            // (no blur spills across an image edge, so a spot cut by it measures more light); the
            // true fraction is the cut image's light against the whole one's
            let edge_camera = Camera::with_window(View::Top, [peak_uv[0], half], [-half, half], s)?;
            let cut = render(&[sphere], &edge_camera, &ideal)?;
            let f_cut = spot_light_above(&render(&[sphere], &edge_camera, &bare)?.point, dim_level)
                / spot_light_above(&alone, dim_level).max(1e-9);
            let cs = smoothed(&cut.point, config.spot_smoothing_px);
            let (_, _, cat) = spot_area(&cs, 0.5, (half - peak_uv[1]) * s, 2.0, DIM_FRACTION);
            let half_cut =
                spot_light(&cs, cat, disk, dim_level) / ideal_light.max(1e-9) * HALF_VISIBLE / f_cut.max(1e-9);
            // as in a packing: rays stop at the seam just beyond the rim
            let rim = [0.5 * d * s + 1.0; RAYS];
            let curv = relative_curvature(
                &r.diffuse,
                centre,
                centre,
                config.curvature_radius * config.radius_px(SizeClass::Small),
                Some((&rim, config.rim_margin_px)),
            );
            Ok((r.diffuse, r.point, offset, (area, peak, light), [half_hidden, half_cut], curv))
        };
        let (small, point_small, spot_offset_small, spot_small, half_small, curv_small) = one(config.sizes.d_small)?;
        let (large, point_large, spot_offset_large, spot_large, half_large, curv_large) = one(config.sizes.d_large)?;
        Ok(Templates {
            small,
            large,
            point_small,
            point_large,
            spot_offset_small,
            spot_offset_large,
            spot_small,
            spot_large,
            half_hidden_fraction: [half_small[0], half_large[0]],
            half_cut_fraction: [half_small[1], half_large[1]],
            curvature: [curv_small, curv_large],
            dim_level,
        })
    }
}

/// Diffuse image, point-light image, spot offset, spot (area, peak, light), the measured fractions
/// of a half-hidden and a half-cut spot, and the curvature of one template.
type OneTemplate = (GrayImage, GrayImage, [f64; 2], (f64, f64, f64), [f64; 2], f64);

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
    /// Area of the spot, pixels: the pixels near the peak of the smoothed point-light image that
    /// are brighter than half-way between the dim level and the peak.
    pub spot_area_px: f64,
    /// The spot's light (grey levels above the dim level, summed over its disk) as a fraction of a
    /// whole spot's of the detected class under the local illumination: the counter's estimate of
    /// the visible fraction of the spot that defines the ground truth.
    pub spot_fraction: f64,
    /// Relative curvature of the diffuse image at the sphere centre the spot implies, fitted
    /// inside the visible region within `curvature_radius · R_S` (1/px²).
    pub curvature: f64,
    /// Fraction of the disk of the detected class, around the centre the spot implies, that the
    /// region its rays reach covers ([`CounterConfig::min_disk_fraction`]): the counter's estimate of the
    /// visible fraction of the disk that the ground truth's disk rule uses
    /// ([`crate::visible_truth_by_disk`]). `NaN` unless [`CounterConfig::min_disk_fraction`] is
    /// set (the measure costs nine ray casts per candidate).
    pub disk_fraction: f64,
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
        for (field, t) in [("small template", &templates.small), ("large template", &templates.large)] {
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
    ///
    /// The spot threshold is lowered to [`SMALL_SPOT_THRESHOLD_FRACTION`] of the small template's
    /// peak where that is below the default: at d_L/d_S = 3 a small sphere's spot, blurred, peaks
    /// at about 134/255, and the uneven illumination takes up to 30 % of that.
    pub fn for_rendering(sizes: Sizes, px_per_metre: f64, options: &RenderOptions) -> Result<Counter> {
        let mut config = CounterConfig::new(sizes, px_per_metre);
        let mut templates = Templates::render(&config, options)?;
        let threshold = (SMALL_SPOT_THRESHOLD_FRACTION * templates.spot_small.1).round().clamp(1.0, 255.0) as u8;
        if threshold < config.spot_threshold {
            config.spot_threshold = threshold;
            templates = Templates::render(&config, options)?;
        }
        Counter::new(config, templates)
    }

    /// [`Counter::for_rendering`] with [`CounterConfig::min_disk_fraction`] set.
    pub fn for_rendering_by_disk(
        sizes: Sizes,
        px_per_metre: f64,
        options: &RenderOptions,
        min_disk_fraction: f64,
    ) -> Result<Counter> {
        let base = Counter::for_rendering(sizes, px_per_metre, options)?;
        let config = CounterConfig { min_disk_fraction, ..base.config };
        Counter::new(config, base.templates)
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
        spot_centroids(&self.config, point)
    }

    /// Stop radius (pixels) of each ray cast from `(x, y)` in `smooth`: the first radius at which
    /// the intensity rises by more than `region_tolerance` above its minimum along the ray so far
    /// (the seam to a neighbour or an occluder), the image edge, or `mask_radius · R_L`.
    fn ray_stops(&self, smooth: &GrayImage, x: f64, y: f64) -> Vec<f64> {
        ray_stops(&self.config, smooth, x, y)
    }

    /// Scores `(small, large)` of the candidate at `(x, y)`: its patch of the diffuse image,
    /// centred for each class on the sphere centre implied by the spot (the spot's offset from the
    /// centre is measured on the point-light templates), compared with that class's template
    /// inside the candidate's own visible region (rays from the spot that stop at the first seam,
    /// shrunk by `rim_margin_px`). `smooth` is the diffuse image smoothed by `region_smoothing_px`.
    fn scores(&self, diffuse: &GrayImage, smooth: &GrayImage, x: f64, y: f64) -> (f32, f32) {
        let c = &self.config;
        let h = c.template_half_px() as i64;
        let side = (2 * h + 1) as u32;
        let stops = self.ray_stops(smooth, x, y);
        let score = |class: SizeClass| -> f32 {
            let (t, [ox, oy]) = match class {
                SizeClass::Small => (&self.templates.small, self.templates.spot_offset_small),
                SizeClass::Large => (&self.templates.large, self.templates.spot_offset_large),
            };
            // the sphere centre implied by the spot, and pixel (a, b) of the patch ↔ image point
            // (cx + a − h, cy + b − h) (template centres sit at pixel centres)
            let (cx, cy) = (x - ox, y - oy);
            let mut patch = GrayImage::new(side, side);
            let mut mask = GrayImage::new(side, side);
            for b in 0..side {
                for a in 0..side {
                    let (px, py) = (cx + (a as i64 - h) as f64, cy + (b as i64 - h) as f64);
                    let (dx, dy) = (px - x, py - y);
                    let rho = dx.hypot(dy);
                    let k = ((dy.atan2(dx) / std::f64::consts::TAU * RAYS as f64).round() as i64)
                        .rem_euclid(RAYS as i64) as usize;
                    if rho >= stops[k] - c.rim_margin_px {
                        continue;
                    }
                    if let Some(v) = bilinear(diffuse, px, py) {
                        patch.put_pixel(a, b, Luma([v.round().clamp(0.0, 255.0) as u8]));
                        mask.put_pixel(a, b, Luma([1]));
                    }
                }
            }
            match c.method {
                CorrelationMethod::ZeroMean => zero_mean_ncc(&patch, t, &mask),
                CorrelationMethod::Gain => gain_ncc(&patch, t, &mask),
                CorrelationMethod::Imageproc => {
                    let m = match_template_with_mask(&patch, t, MatchTemplateMethod::CrossCorrelationNormalized, &mask);
                    find_extremes(&m).max_value
                }
            }
        };
        (score(SizeClass::Small), score(SizeClass::Large))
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
        let c = &self.config;
        let point_smooth = smoothed(point, c.spot_smoothing_px);
        let t = &self.templates;
        // a half-visible large spot against a whole small one
        let large_min = c.large_spot_min * t.spot_large.0;
        let ambiguous_max = c.ambiguous_spot_max * t.spot_small.0;
        let flat = (t.curvature[0] * t.curvature[1]).sqrt();
        let all: Vec<(Detection, f64, [f64; 2])> = self
            .candidates(point)
            .into_iter()
            .map(|[x, y]| {
                let (score_small, score_large) = self.scores(diffuse, &smooth, x, y);
                let stops = self.ray_stops(&smooth, x, y);
                let [ox, oy] = t.spot_offset_small;
                let curvature = relative_curvature(
                    diffuse,
                    x - ox,
                    y - oy,
                    c.curvature_radius * c.radius_px(SizeClass::Small),
                    Some((&stops, c.rim_margin_px)),
                );
                let (spot_area_px, peak, [px, py]) =
                    spot_area(&point_smooth, x, y, c.radius_px(SizeClass::Large), DIM_FRACTION);
                let large = if c.spot_size_class {
                    if spot_area_px >= large_min && spot_area_px < ambiguous_max && curvature.is_finite() {
                        curvature < flat
                    } else {
                        spot_area_px >= large_min
                    }
                } else {
                    score_large > score_small + c.large_margin
                };
                let class = if large { SizeClass::Large } else { SizeClass::Small };
                let [ox, oy] = match class {
                    SizeClass::Small => t.spot_offset_small,
                    SizeClass::Large => t.spot_offset_large,
                };
                let disk_fraction = if c.min_disk_fraction > 0.0 {
                    seen_disk_fraction(c, &smooth, [x, y], [x - ox, y - oy], c.radius_px(class))
                } else {
                    f64::NAN
                };
                let reference = match class {
                    SizeClass::Small => t.spot_small.1,
                    SizeClass::Large => t.spot_large.1,
                };
                let d = Detection {
                    x,
                    y,
                    class,
                    score_small,
                    score_large,
                    spot_area_px,
                    spot_fraction: f64::NAN,
                    curvature,
                    disk_fraction,
                };
                (d, peak / reference.max(1.0), [px, py])
            })
            .collect();
        // the local illumination: median relative peak of the candidates nearby (most spots are
        // whole)
        let radius = c.gain_radius * c.radius_px(SizeClass::Large);
        let mut near = Vec::new();
        let mut out = Vec::with_capacity(all.len());
        for (d, _, at) in &all {
            near.clear();
            near.extend(all.iter().filter(|(e, _, _)| (e.x - d.x).hypot(e.y - d.y) <= radius).map(|(_, r, _)| *r));
            near.sort_by(f64::total_cmp);
            let gain = near[near.len() / 2];
            // the spot's light against a whole spot of its class under this illumination
            let (_, _, light_t) = match d.class {
                SizeClass::Small => t.spot_small,
                SizeClass::Large => t.spot_large,
            };
            let light = spot_light(&point_smooth, *at, spot_disk_px(c.radius_px(d.class)), gain * t.dim_level);
            let mut d = *d;
            d.spot_fraction = light / (gain * light_t).max(1e-9);
            // a spot too large for a small sphere's and with more light than a whole one: the
            // uncovered edge of a large sphere's spot whose peak is hidden
            let small_spot = c.spot_size_class && d.class == SizeClass::Small;
            let too_bright = small_spot && d.spot_fraction > c.small_spot_light_max;
            // a small spot on a patch that looks large: the uncovered edge of a large sphere's
            // spot again
            let looks_large = small_spot
                && (d.score_large > d.score_small + c.large_veto_margin || (c.curvature_veto && d.curvature < flat));
            let too_bright = too_bright || looks_large;
            let k = usize::from(d.class == SizeClass::Large);
            let (w, h) = (point.width() as f64, point.height() as f64);
            let at_edge = at[0].min(at[1]).min(w - at[0]).min(h - at[1]) <= EDGE_PX;
            let half = if at_edge { t.half_cut_fraction[k] } else { t.half_hidden_fraction[k] };
            let threshold = c.min_spot_light * half / HALF_VISIBLE;
            let disk_shown = c.min_disk_fraction <= 0.0 || d.disk_fraction >= c.min_disk_fraction;
            if d.spot_fraction >= threshold && !too_bright && disk_shown {
                out.push(d);
            }
        }
        Ok(out)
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

/// Normalized cross-correlation without mean subtraction of `template` with `region` inside
/// `mask != 0`: `Σ p t / √(Σ p² Σ t²)`.
fn gain_ncc(region: &GrayImage, template: &GrayImage, mask: &GrayImage) -> f32 {
    let (mut pt, mut pp, mut tt) = (0.0f64, 0.0f64, 0.0f64);
    for (a, b, m) in mask.enumerate_pixels() {
        if m[0] == 0 {
            continue;
        }
        let p = f64::from(region.get_pixel(a, b)[0]);
        let t = f64::from(template.get_pixel(a, b)[0]);
        pt += p * t;
        pp += p * p;
        tt += t * t;
    }
    if pp > 0.0 && tt > 0.0 { (pt / (pp * tt).sqrt()) as f32 } else { -1.0 }
}

/// Spots of a point-light image (smoothing, threshold, non-maximum suppression), refined to
/// their intensity-weighted centroids.
fn spot_centroids(config: &CounterConfig, point: &GrayImage) -> Vec<[f64; 2]> {
    let c = config;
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

/// Area (pixels) of the spot whose peak is nearest `(x, y)` in the smoothed point-light image:
/// the pixels within `radius` of the peak, connected to it, at or above half-way between the dim
/// level (`dim_fraction` of the peak) and the peak.
fn spot_area(smooth: &GrayImage, x: f64, y: f64, radius: f64, dim_fraction: f64) -> (f64, f64, [f64; 2]) {
    let (w, h) = smooth.dimensions();
    let (ci, cj) = ((x.floor() as i64).clamp(0, w as i64 - 1), (y.floor() as i64).clamp(0, h as i64 - 1));
    // the peak: brightest pixel within 2 px
    let (mut pi, mut pj, mut peak) = (ci, cj, 0u8);
    for j in (cj - 2).max(0)..=(cj + 2).min(h as i64 - 1) {
        for i in (ci - 2).max(0)..=(ci + 2).min(w as i64 - 1) {
            let v = smooth.get_pixel(i as u32, j as u32)[0];
            if v > peak {
                (pi, pj, peak) = (i, j, v);
            }
        }
    }
    let peak = f64::from(peak);
    let level = 0.5 * (peak + dim_fraction * peak);
    let mut seen = std::collections::HashSet::new();
    let mut stack = vec![(pi, pj)];
    seen.insert((pi, pj));
    while let Some((i, j)) = stack.pop() {
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (qi, qj) = (i + di, j + dj);
            if qi < 0 || qj < 0 || qi >= w as i64 || qj >= h as i64 || seen.contains(&(qi, qj)) {
                continue;
            }
            if ((qi - pi) as f64).hypot((qj - pj) as f64) > radius {
                continue;
            }
            if f64::from(smooth.get_pixel(qi as u32, qj as u32)[0]) >= level {
                seen.insert((qi, qj));
                stack.push((qi, qj));
            }
        }
    }
    (seen.len() as f64, peak, [pi as f64 + 0.5, pj as f64 + 0.5])
}

/// Radius of the disk over which a spot's light is summed: half the sphere's radius and 2 px
/// for the blur, pixels.
fn spot_disk_px(radius_px: f64) -> f64 {
    0.5 * radius_px + 2.0
}

/// Grey levels above `baseline` summed over the pixels of `smooth` within `radius` of `at` that
/// are connected to `at` through pixels above `baseline` (so that a neighbour's spot beyond a
/// dark rim does not count).
fn spot_light(smooth: &GrayImage, at: [f64; 2], radius: f64, baseline: f64) -> f64 {
    let (w, h) = smooth.dimensions();
    let value = |i: i64, j: i64| f64::from(smooth.get_pixel(i as u32, j as u32)[0]) - baseline;
    let (pi, pj) = ((at[0].floor() as i64).clamp(0, w as i64 - 1), (at[1].floor() as i64).clamp(0, h as i64 - 1));
    if value(pi, pj) <= 0.0 {
        return 0.0;
    }
    let mut seen = std::collections::HashSet::new();
    let mut stack = vec![(pi, pj)];
    seen.insert((pi, pj));
    let mut sum = 0.0;
    while let Some((i, j)) = stack.pop() {
        sum += value(i, j);
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (qi, qj) = (i + di, j + dj);
            if qi < 0 || qj < 0 || qi >= w as i64 || qj >= h as i64 || seen.contains(&(qi, qj)) {
                continue;
            }
            let vq = value(qi, qj);
            if (qi as f64 + 0.5 - at[0]).hypot(qj as f64 + 0.5 - at[1]) > radius
                || vq <= 0.0
                || vq > value(i, j) + SPOT_CLIMB_TOLERANCE
            {
                continue;
            }
            seen.insert((qi, qj));
            stack.push((qi, qj));
        }
    }
    sum
}

/// The fraction of a spot's light that the calibration scenes show (half), against which
/// [`Templates::half_hidden_fraction`] and [`Templates::half_cut_fraction`] are scaled.
const HALF_VISIBLE: f64 = 0.5;

/// Grey levels above `dim_level` summed over all pixels of a clean point-light image.
fn spot_light_above(img: &GrayImage, dim_level: f64) -> f64 {
    img.pixels().map(|p| (f64::from(p[0]) - dim_level).max(0.0)).sum()
}

/// Fraction of the spot light (grey levels above `dim_level`) of the clean image `alone` that
/// `occluded` still shows: a pixel is shown where the two images agree (the occluder changes
/// the pixels it covers). The counter's own measure of how much of a spot an occluder hides,
/// from its calibration images alone.
fn shown_spot_fraction(alone: &GrayImage, occluded: &GrayImage, dim_level: f64) -> f64 {
    let (mut total, mut shown) = (0.0, 0.0);
    for (a, b) in alone.pixels().zip(occluded.pixels()) {
        let v = (f64::from(a[0]) - dim_level).max(0.0);
        total += v;
        if a[0] == b[0] {
            shown += v;
        }
    }
    if total > 0.0 { shown / total } else { 0.0 }
}

/// A spot whose peak (the brightest pixel of its visible part) lies within this many pixels of
/// the image's edge is taken to be cut by the edge ([`Templates::half_cut_fraction`]).
pub const EDGE_PX: f64 = 2.0;

/// [`Counter::for_rendering`] keeps the spot threshold at or below this fraction of the small
/// template's (smoothed) spot peak.
pub const SMALL_SPOT_THRESHOLD_FRACTION: f64 = 0.6;

/// The flood that sums a spot's light goes downhill only: a step may rise by at most this many
/// grey levels (the noise of the smoothed image), so that it does not climb into a neighbour's
/// spot joined to this one by the blur.
const SPOT_CLIMB_TOLERANCE: f64 = 4.0;

/// Dim level of the point-light image relative to a spot's peak (ambient and Lambertian parts
/// against the spot, about 0.16 / 0.96 for the default light).
const DIM_FRACTION: f64 = 0.17;

/// `img` smoothed by a Gaussian of σ = `sigma` pixels (a copy if `sigma` is 0).
fn smoothed(img: &GrayImage, sigma: f64) -> GrayImage {
    if sigma > 0.0 { imageproc::filter::gaussian_blur_f32(img, sigma as f32) } else { img.clone() }
}

/// Relative curvature `−b / a` of the fit `a + b ρ²` to `img` over the pixels within
/// `radius` of `(x, y)` and inside `stops` (ray lengths from `(x, y)`, [`RAYS`] of them, shortened
/// by `margin`), ρ in pixels; `NaN` with fewer than 6 pixels. A dome of radius R under the
/// default diffuse light has about `0.44 / R²`: four times flatter for a large sphere.
fn relative_curvature(img: &GrayImage, x: f64, y: f64, radius: f64, stops: Option<(&[f64], f64)>) -> f64 {
    let (w, h) = img.dimensions();
    let (mut n, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for j in (y - radius).floor().max(0.0) as u32..=((y + radius).ceil() as u32).min(h - 1) {
        for i in (x - radius).floor().max(0.0) as u32..=((x + radius).ceil() as u32).min(w - 1) {
            let (dx, dy) = (i as f64 + 0.5 - x, j as f64 + 0.5 - y);
            let rho = dx.hypot(dy);
            if rho > radius {
                continue;
            }
            if let Some((stops, margin)) = stops {
                let k = ((dy.atan2(dx) / std::f64::consts::TAU * RAYS as f64).round() as i64).rem_euclid(RAYS as i64);
                if rho >= stops[k as usize] - margin {
                    continue;
                }
            }
            let (u, v) = (rho * rho, f64::from(img.get_pixel(i, j)[0]));
            n += 1.0;
            sx += u;
            sy += v;
            sxx += u * u;
            sxy += u * v;
        }
    }
    let det = n * sxx - sx * sx;
    if n < 6.0 || det <= 0.0 {
        return f64::NAN;
    }
    let b = (n * sxy - sx * sy) / det;
    let a = (sy - b * sx) / n;
    if a > 0.0 { -b / a } else { f64::NAN }
}

/// Stop radius (pixels) of each of the [`RAYS`] rays cast from `(x, y)` in `smooth` (see
/// [`Counter::ray_stops`]).
fn ray_stops(c: &CounterConfig, smooth: &GrayImage, x: f64, y: f64) -> Vec<f64> {
    let rmax = c.mask_radius * c.radius_px(SizeClass::Large);
    (0..RAYS)
        .map(|k| {
            let (sin, cos) = (std::f64::consts::TAU * k as f64 / RAYS as f64).sin_cos();
            let mut min = f64::INFINITY;
            let mut r = 0.0;
            while r <= rmax {
                let Some(v) = bilinear(smooth, x + r * cos, y + r * sin) else { return r };
                if v > min + c.region_tolerance {
                    return r;
                }
                min = min.min(v);
                r += RAY_STEP_PX;
            }
            rmax
        })
        .collect()
}

/// Fraction of the disk of radius `radius` about `centre` that the region seen from `spot` covers
/// in `smooth` (see [`disk_fraction`]): the rays from the spot, and rays again from
/// [`DISK_SEEDS`] points of that first region (half-way along every `RAYS / DISK_SEEDS`-th ray),
/// so that the region reaches around a sphere lying on this one (an annulus, which no single
/// star from the spot covers). The rays stop at a rise of `disk_tolerance`, and the region is
/// eroded by `disk_erosion_px` before it is measured.
fn seen_disk_fraction(c: &CounterConfig, smooth: &GrayImage, spot: [f64; 2], centre: [f64; 2], radius: f64) -> f64 {
    let rays = CounterConfig { region_tolerance: c.disk_tolerance, ..*c };
    let first = ray_stops(&rays, smooth, spot[0], spot[1]);
    let mut stars = vec![(spot, first.clone())];
    for k in (0..RAYS).step_by(RAYS / DISK_SEEDS) {
        let (sin, cos) = (std::f64::consts::TAU * k as f64 / RAYS as f64).sin_cos();
        let r = 0.5 * first[k];
        if r < 1.0 {
            continue;
        }
        let seed = [spot[0] + r * cos, spot[1] + r * sin];
        stars.push((seed, ray_stops(&rays, smooth, seed[0], seed[1])));
    }
    disk_fraction(&stars, centre, radius, smooth.dimensions(), c.disk_erosion_px)
}

/// The part of [`CounterConfig::disk_erosion_px`] that does not grow with the small radius,
/// pixels.
///
/// Measured on the quick preset's final states (docs/imaging.md, "The disk rule"): the erosion of
/// least large count error lies at 2.83–3.0 px where the small radius is 6.6 px (d_L/d_S = 3 at
/// 40 px per d_L) and at 3.0–3.16 px where it is 10–13 px (2 and 1.5); the line of these two
/// constants passes through both (2.98, 3.05, 3.12 px at the three ratios).
pub const DISK_EROSION_BASE_PX: f64 = 2.85;

/// The part of [`CounterConfig::disk_erosion_px`] in proportion to the small radius in pixels
/// ([`DISK_EROSION_BASE_PX`]).
pub const DISK_EROSION_PER_SMALL_RADIUS: f64 = 0.02;

/// Seeds of the second generation of rays in [`seen_disk_fraction`].
const DISK_SEEDS: usize = 8;

/// Fraction of the pixel centres of the disk of radius `radius` about `centre` that lie inside
/// the image (`dims`), inside the region of the rays from any of `stars` (origin, [`RAYS`]
/// stop lengths) and at least `erode` pixels from the region's complement (pixel centres, by
/// the exact Euclidean distance transform; beyond the image's edge is not the complement, so a
/// sphere cut by the edge is not eroded along it).
fn disk_fraction(stars: &[([f64; 2], Vec<f64>)], centre: [f64; 2], radius: f64, dims: (u32, u32), erode: f64) -> f64 {
    let (w, h) = (i64::from(dims.0), i64::from(dims.1));
    let pad = erode.ceil() as i64 + 1;
    let (j0, j1) = ((centre[1] - radius).floor() as i64 - pad, (centre[1] + radius).ceil() as i64 + pad);
    let (i0, i1) = ((centre[0] - radius).floor() as i64 - pad, (centre[0] + radius).ceil() as i64 + pad);
    let seen = |i: i64, j: i64| {
        let (px, py) = (i as f64 + 0.5, j as f64 + 0.5);
        stars.iter().any(|(o, stops)| {
            let (dx, dy) = (px - o[0], py - o[1]);
            let k = ((dy.atan2(dx) / std::f64::consts::TAU * RAYS as f64).round() as i64).rem_euclid(RAYS as i64);
            dx.hypot(dy) < stops[k as usize]
        })
    };
    let inside_image = |i: i64, j: i64| i >= 0 && j >= 0 && i < w && j < h;
    // the region's complement within the image, whose distance transform says how deep inside
    // the region each pixel lies
    let (bw, bh) = ((i1 - i0 + 1) as u32, (j1 - j0 + 1) as u32);
    let mut outside = GrayImage::new(bw, bh);
    for j in j0..=j1 {
        for i in i0..=i1 {
            if inside_image(i, j) && !seen(i, j) {
                outside.put_pixel((i - i0) as u32, (j - j0) as u32, Luma([255]));
            }
        }
    }
    let depth2 = imageproc::distance_transform::euclidean_squared_distance_transform(&outside);
    let (mut all, mut inside) = (0usize, 0usize);
    for j in j0 + pad..=j1 - pad {
        for i in i0 + pad..=i1 - pad {
            let (px, py) = (i as f64 + 0.5, j as f64 + 0.5);
            if (px - centre[0]).hypot(py - centre[1]) > radius {
                continue;
            }
            all += 1;
            if inside_image(i, j)
                && outside.get_pixel((i - i0) as u32, (j - j0) as u32)[0] == 0
                && depth2.get_pixel((i - i0) as u32, (j - j0) as u32)[0] >= erode * erode
            {
                inside += 1;
            }
        }
    }
    if all > 0 { inside as f64 / all as f64 } else { 0.0 }
}

/// Rays cast per candidate to find its visible region.
const RAYS: usize = 72;
/// Step along a ray, pixels.
const RAY_STEP_PX: f64 = 0.5;

/// Bilinear interpolation of `img` at continuous pixel position `(x, y)` (pixel centres at
/// `i + ½`); `None` outside the image.
fn bilinear(img: &GrayImage, x: f64, y: f64) -> Option<f64> {
    let (w, h) = img.dimensions();
    if !(x >= 0.0 && y >= 0.0 && x < w as f64 && y < h as f64) {
        return None;
    }
    let (fx, fy) = ((x - 0.5).max(0.0), (y - 0.5).max(0.0));
    let (i0, j0) = ((fx as u32).min(w - 1), (fy as u32).min(h - 1));
    let (i1, j1) = ((i0 + 1).min(w - 1), (j0 + 1).min(h - 1));
    let (tx, ty) = (fx - f64::from(i0), fy - f64::from(j0));
    let p = |i, j| f64::from(img.get_pixel(i, j)[0]);
    Some((1.0 - ty) * ((1.0 - tx) * p(i0, j0) + tx * p(i1, j0)) + ty * ((1.0 - tx) * p(i0, j1) + tx * p(i1, j1)))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A dark disk of radius 20 px (grey 100) on a bright ground (200), centred at (60, 60).
    fn dark_disk() -> GrayImage {
        GrayImage::from_fn(120, 120, |i, j| {
            let r = (f64::from(i) + 0.5 - 60.0).hypot(f64::from(j) + 0.5 - 60.0);
            Luma([if r < 20.0 { 100 } else { 200 }])
        })
    }

    /// The fraction of pixel centres of the disk of radius 20 px about `centre` in pixel columns
    /// from `first_column` on and within `inner` px of the centre, by counting.
    fn disk_share(centre: [f64; 2], inner: f64, first_column: i32) -> f64 {
        let (mut all, mut kept) = (0, 0);
        for j in 0..120 {
            for i in -40..120 {
                let r = (f64::from(i) + 0.5 - centre[0]).hypot(f64::from(j) + 0.5 - centre[1]);
                if r <= 20.0 {
                    all += 1;
                    if i >= first_column && r < inner {
                        kept += 1;
                    }
                }
            }
        }
        f64::from(kept) / f64::from(all)
    }

    #[test]
    fn the_disk_erosion_takes_a_band_of_its_width_off_the_region_but_not_at_the_image_edge() {
        // 40 px per d_L: R_L = 20 px, the disk's radius; the rays stop at the step to the
        // bright ground (a rise of 100 grey levels) within a step (0.5 px) beyond it, so without
        // erosion the region is the whole disk, and eroded by e (a pixel kept when no pixel
        // centre of the complement lies nearer than e) it holds the disk of radius 20 − e to
        // 20.5 − e: (17/20)² = 0.72 to (17.5/20)² = 0.77 for e = 3
        let sizes = Sizes { d_large: 2.38e-3, d_small: 1.19e-3 };
        let c = CounterConfig::new(sizes, 40.0 / 2.38e-3);
        assert_eq!(c.disk_tolerance, 20.0);
        // R_S = 10 px: 2.85 + 0.02 · 10
        assert!((c.disk_erosion_px - 3.05).abs() < 1e-12, "{}", c.disk_erosion_px);
        let img = dark_disk();
        let f = |e: f64, spot: [f64; 2], centre: [f64; 2], img: &GrayImage| {
            let c = CounterConfig { disk_erosion_px: e, ..c };
            seen_disk_fraction(&c, img, spot, centre, 20.0)
        };
        let (whole, eroded) = (f(0.0, [60.0; 2], [60.0; 2], &img), f(3.0, [60.0; 2], [60.0; 2], &img));
        assert!(whole > 0.97, "{whole}");
        assert!(eroded > 0.7225 - 0.01 && eroded < 0.765_625 + 0.01, "{eroded}");
        // the same disk cut by the image's left edge 5 px left of its centre: the edge is not an
        // edge of the region, so only the arc is eroded (the image's columns from 0 on within
        // 17 px of the centre), not a band along the edge too (columns from 3 on)
        let cut = GrayImage::from_fn(120, 120, |i, j| {
            let r = (f64::from(i) + 0.5 - 5.0).hypot(f64::from(j) + 0.5 - 60.0);
            Luma([if r < 20.0 { 100 } else { 200 }])
        });
        let centre = [5.0, 60.0];
        let shown = f(3.0, centre, centre, &cut);
        let (lo, hi) = (disk_share(centre, 17.0, 0), disk_share(centre, 17.5, 0));
        assert!(shown > lo - 0.01 && shown < hi + 0.01, "{shown} vs {lo}…{hi}");
        let eroded_at_edge = disk_share(centre, 17.5, 3);
        assert!(lo - eroded_at_edge > 0.05, "{lo} vs {eroded_at_edge}");
    }
}
