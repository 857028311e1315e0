//! Frames of the experiment's high-speed camera (paper §III: a Phantom camera at 1077 frames per
//! second and 24 px per d_L looking at a side wall, "a small depth of field helped to distinguish
//! particles near the sidewalls from particles in the bulk"; Fig. 2): one grey image per frame
//! and its id buffer.
//!
//! **One lighting per frame.** A high-speed camera records one image per frame, so the two
//! illuminations of the still views become one: a horizontal bar light through the lens axis
//! (its directions span ±`bar_half_width_rad` in the image's horizontal plane) gives every sphere
//! a highlight stretched horizontally about its centre (the paper's "elongated appearance of the
//! particles in the horizontal direction is a consequence of the illumination", Fig. 2) on a
//! Lambertian disk lit from the axis, dark at its rim, so neighbours are separated by dark seams.
//! Intensity = `ambient + lambert_gain·n_z + spot_gain·mean_k max(n·h_k, 0)^shininess` over the
//! half vectors `h_k` of the bar's directions.
//!
//! **Depth of field and the sensor's blur.** The lens is focused on a fixed plane ([`Focus`]):
//! the wall y = 0 in the side view (a camera does not refocus between frames), the plate in the
//! bottom view, the nearest surface in the top view. A surface at distance `h` behind that plane
//! is spread over a circle of confusion of radius `aperture_na · h` (thin lens), capped at
//! [`MAX_COC_PX`], and the sensor blurs by σ_s (`blur_sigma_px`). A uniform disk of radius r
//! has the second moment r²/2 per axis, so a pixel's light is spread with σ_s² + r²/2. The
//! spread is computed in layers: Gaussians at the radii 0, 2, 4, 8 and 16 px (from 2 px a
//! factor 2 apart, as a photographer's stops of defocus), each pixel's light shared
//! between the two about its r, linearly in r², so that its own spread keeps its second moment;
//! every pixel is blurred once, sensor blur included. The background (no sphere) lies in focus.
//! Light is conserved (a real lens adds the haze of what lies behind to the sharp image of the
//! focus plane), unlike [`crate::render`]'s per-pixel spreading, which normalises by the weights
//! received; the cost is a few Gaussian blurs per frame over the rows the spheres light instead
//! of a disk per pixel.
//!
//! **Exposure.** Camera noise of σ `noise_sigma` (full scale 1), Gaussian by the normal
//! distribution's 2^12 quantiles, one drawn per pixel by 12 bits of a xoshiro256++ stream seeded
//! per frame (`seed + frame index`), then 8 bits (the illumination is even; `uneven` of
//! [`Imperfections`] is ignored).

use std::sync::OnceLock;

use image::GrayImage;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::error::{Error, Result, non_negative, positive};
use crate::geometry::{Camera, Container, Sizes, Sphere, View};
use crate::render::{
    IdBuffer, Imperfections, NO_ID, Raster, check_spheres, focus_depth, gaussian_blur, gaussian_blur_band_add,
    rasterise_into,
};

/// Largest circle of confusion drawn, pixels: light from farther behind the focus plane is
/// spread over this radius (a haze without structure either way).
pub const MAX_COC_PX: f64 = 16.0;

/// A bar direction's share of the highlight below which the movie renderer does not compute it:
/// 1e-9 of full scale, far below a grey level (1/255) and the camera noise.
const SPOT_NEGLIGIBLE: f64 = 1e-9;

/// The default frame rate of the high-speed camera, frames per second (paper §III).
pub const DEFAULT_FPS: f64 = 1077.0;

/// The default scale of the high-speed camera, pixels per d_L (paper §III).
pub const DEFAULT_PX_PER_D_LARGE: f64 = 24.0;

/// Where the lens is focused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Focus {
    /// A fixed plane at this view depth (metres; [`Camera::to_view`]'s depth, larger is nearer
    /// the camera): the side wall y = 0 is depth 0 in the side view.
    Depth(f64),
    /// The nearest surface of each frame ([`crate::FOCUS_NEAREST_FRACTION`]), as the still views
    /// do.
    Nearest,
}

/// The light of a movie frame: a horizontal bar light through the lens axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BarLight {
    /// Half the angular width of the bar, radians, in the image's horizontal plane.
    pub bar_half_width_rad: f64,
    /// Blinn–Phong exponent of the highlight.
    pub shininess: f64,
    /// Peak brightness of the highlight (0…1 of full scale).
    pub spot_gain: f64,
    /// Uniform level on every sphere.
    pub ambient: f64,
    /// Lambertian part, light from the axis (`n_z`).
    pub lambert_gain: f64,
    /// Level of pixels that show no sphere.
    pub background: f64,
}

impl Default for BarLight {
    /// A bar of ±30°: highlights stretched to ±0.26 R horizontally; highlight 0.6, disk 0.05 +
    /// 0.3 n_z, background 0.02.
    fn default() -> Self {
        BarLight {
            bar_half_width_rad: 30f64.to_radians(),
            shininess: 25.0,
            spot_gain: 0.6,
            ambient: 0.05,
            lambert_gain: 0.3,
            background: 0.02,
        }
    }
}

impl BarLight {
    /// The half vectors of the bar's 5 directions (view coordinates).
    fn half_vectors(&self) -> Vec<[f64; 3]> {
        (0..5)
            .map(|k| {
                let t = self.bar_half_width_rad * (k as f64 - 2.0) / 2.0;
                // light direction (sin t, 0, cos t); half vector with the view direction (0, 0, 1)
                let h = [t.sin(), 0.0, t.cos() + 1.0];
                let n = (h[0] * h[0] + h[2] * h[2]).sqrt();
                [h[0] / n, 0.0, h[2] / n]
            })
            .collect()
    }

    /// Intensity (0…1) of a surface of normal `n` (view coordinates, unit) before the lens.
    pub fn shade(&self, n: [f64; 3]) -> f64 {
        let spot: f64 = self
            .half_vectors()
            .iter()
            .map(|h| (n[0] * h[0] + n[1] * h[1] + n[2] * h[2]).max(0.0).powf(self.shininess))
            .sum::<f64>()
            / 5.0;
        self.ambient + self.lambert_gain * n[2].max(0.0) + self.spot_gain * spot
    }
}

/// Everything a movie frame needs besides the spheres and the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MovieOptions {
    /// The light.
    pub light: BarLight,
    /// Numerical aperture of the lens (depth of field: circle of confusion `aperture_na · h`).
    pub aperture_na: f64,
    /// The sensor's blur and noise (`uneven` is ignored: the movie's illumination is even);
    /// frame `k` uses the seed `seed + k`.
    pub imperfections: Imperfections,
}

/// The default numerical aperture of the high-speed camera's lens: a sphere whose surface is
/// half a d_L behind the wall (the edge of the wall layer of crates/observables/src/convection.rs)
/// is spread over a circle of 0.15 d_L. Of the apertures tried (0.1, 0.18, 0.3) it gives the
/// sharpest edge of the detected layer at that gap (docs/imaging.md, "Movies and tracking").
pub const DEFAULT_APERTURE_NA: f64 = 0.3;

impl Default for MovieOptions {
    /// The default bar light, NA [`DEFAULT_APERTURE_NA`], blur σ 0.7 px, noise σ 0.02, seed 1.
    fn default() -> Self {
        MovieOptions {
            light: BarLight::default(),
            aperture_na: DEFAULT_APERTURE_NA,
            imperfections: Imperfections { noise_sigma: 0.02, blur_sigma_px: 0.7, uneven: 0.0, seed: 1 },
        }
    }
}

impl MovieOptions {
    /// Checks every value against its range; the error names the field.
    pub fn check(&self) -> Result<()> {
        let l = &self.light;
        non_negative("bar_half_width_rad", l.bar_half_width_rad)?;
        positive("shininess", l.shininess)?;
        for (field, value) in [
            ("spot_gain", l.spot_gain),
            ("ambient", l.ambient),
            ("lambert_gain", l.lambert_gain),
            ("background", l.background),
        ] {
            non_negative(field, value)?;
        }
        non_negative("aperture_na", self.aperture_na)?;
        if self.aperture_na >= 1.0 {
            return Err(Error::InvalidParameter {
                field: "aperture_na",
                value: self.aperture_na,
                reason: "must be below 1",
            });
        }
        let im = &self.imperfections;
        non_negative("noise_sigma", im.noise_sigma)?;
        non_negative("blur_sigma_px", im.blur_sigma_px)?;
        if im.blur_sigma_px > crate::MAX_BLUR_SIGMA_PX {
            return Err(Error::InvalidParameter {
                field: "blur_sigma_px",
                value: im.blur_sigma_px,
                reason: "must be at most 20 px (MAX_BLUR_SIGMA_PX)",
            });
        }
        Ok(())
    }
}

/// The camera of a movie: the view's window, fixed for all frames (the camera stands in the lab).
///
/// Side view: x ∈ [0, l_x] and z ∈ `z_window`; top and bottom views: the whole cross-section.
pub fn movie_camera(view: View, container: Container, z_window: [f64; 2], px_per_metre: f64) -> Result<Camera> {
    match view {
        View::Side => Camera::side(container, z_window, px_per_metre),
        View::Top => Camera::top(container, px_per_metre),
        View::Bottom => Camera::bottom(container, px_per_metre),
    }
}

/// Height of the side view at most, metres: one-eighth of the experiment's tube, as in the
/// paper's Fig. 2 ("large enough so that the spheres do not collide with the top").
pub const MAX_SIDE_WINDOW_M: f64 = 0.045;

/// The height window of a side-view movie: from half a d_L below the plate's lowest position to
/// half a d_L above the highest sphere top of any frame, at most [`MAX_SIDE_WINDOW_M`], in
/// metres.
pub fn side_window(frames: &[&[Sphere]], plate_min_z_m: f64, sizes: Sizes) -> [f64; 2] {
    let top = frames.iter().flat_map(|f| f.iter().map(|s| s.center[2] + s.radius)).fold(f64::NEG_INFINITY, f64::max);
    let lo = plate_min_z_m - 0.5 * sizes.d_large;
    let hi = if top.is_finite() { top + 0.5 * sizes.d_large } else { lo + 4.0 * sizes.d_large };
    [lo, hi.max(lo + sizes.d_large).min(lo + MAX_SIDE_WINDOW_M)]
}

/// One rendered frame.
#[derive(Debug, Clone)]
pub struct MovieFrame {
    /// The grey image.
    pub image: GrayImage,
    /// Which sphere each pixel shows.
    pub ids: IdBuffer,
}

/// Renders frame number `index` of a movie: `spheres` seen by `camera` under `options`, focused
/// as `focus` says.
pub fn render_frame(
    spheres: &[Sphere],
    camera: &Camera,
    options: &MovieOptions,
    focus: Focus,
    index: u64,
) -> Result<MovieFrame> {
    FrameRenderer::new(camera, options)?.render(spheres, focus, index)
}

/// Renders the frames of one camera under one set of options, keeping its buffers from frame to
/// frame: the frames of [`render_frame`], byte for byte, without allocating the frame's work
/// space again for every frame.
pub struct FrameRenderer {
    camera: Camera,
    options: MovieOptions,
    shader: Shader,
    raster: Raster,
    defocus: LayeredDefocus,
    /// Per row: the normal's horizontal and depth components, 1 where a sphere shows, the
    /// circle of confusion's radius, the light.
    rows: [Vec<f32>; 5],
    /// The image after the lens and the sensor's blur.
    values: Vec<f32>,
    /// Per sphere: its disk's centre (column, row) and inverse radius, pixels.
    disks: Vec<(f32, f32, f32)>,
}

impl std::fmt::Debug for FrameRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameRenderer")
            .field("camera", &self.camera)
            .field("options", &self.options)
            .finish_non_exhaustive()
    }
}

impl FrameRenderer {
    /// A renderer of `camera`'s frames under `options` (checked here).
    pub fn new(camera: &Camera, options: &MovieOptions) -> Result<FrameRenderer> {
        options.check()?;
        let (w, h) = (camera.width as usize, camera.height as usize);
        let defocus =
            LayeredDefocus::new(w, h, options.imperfections.blur_sigma_px as f32, options.light.background as f32);
        Ok(FrameRenderer {
            camera: *camera,
            options: *options,
            shader: Shader::new(&options.light),
            raster: Raster::default(),
            defocus,
            rows: std::array::from_fn(|_| vec![0.0f32; w]),
            values: Vec::new(),
            disks: Vec::new(),
        })
    }

    /// Frame number `index`: `spheres` focused as `focus` says, and which sphere each pixel
    /// shows.
    pub fn render(&mut self, spheres: &[Sphere], focus: Focus, index: u64) -> Result<MovieFrame> {
        let (w, h) = (self.camera.width, self.camera.height);
        let mut ids = vec![NO_ID; w as usize * h as usize];
        let image = self.draw(spheres, focus, index, Some(&mut ids))?;
        let ids = IdBuffer::from_vec(w, h, ids).expect("one id per pixel");
        Ok(MovieFrame { image, ids })
    }

    /// The image of [`FrameRenderer::render`] alone (no id buffer).
    pub fn render_image(&mut self, spheres: &[Sphere], focus: Focus, index: u64) -> Result<GrayImage> {
        self.draw(spheres, focus, index, None)
    }

    fn draw(
        &mut self,
        spheres: &[Sphere],
        focus: Focus,
        index: u64,
        mut ids: Option<&mut Vec<u32>>,
    ) -> Result<GrayImage> {
        let (camera, options) = (&self.camera, &self.options);
        check_spheres(spheres)?;
        let limit = crate::MAX_RADIUS_IMAGE_SIZES * f64::from(camera.width.max(camera.height));
        if let Some(s) = spheres.iter().find(|s| s.radius * camera.px_per_metre > limit || s.radius.is_nan()) {
            return Err(Error::InvalidParameter {
                field: "sphere radius in pixels",
                value: s.radius * camera.px_per_metre,
                reason: "must be at most 4 times the image's larger side (MAX_RADIUS_IMAGE_SIZES)",
            });
        }
        rasterise_into(spheres, camera, &mut self.raster);
        let raster = &self.raster;
        let w = camera.width as usize;
        let s = camera.px_per_metre;
        let z_ref = match focus {
            Focus::Depth(d) => d,
            Focus::Nearest => focus_depth(&raster.depth),
        };
        let [nu_row, nd_row, on_row, coc_row, light_row] = &mut self.rows;
        // per sphere: the disk's centre (pixels) and inverse radius, in f32
        self.disks.clear();
        self.disks.extend(raster.disks.iter().map(|d| (d.col as f32, d.row as f32, (1.0 / d.radius_px) as f32)));
        let disks = &self.disks;
        for (j, &(start, stop)) in raster.spans.iter().enumerate() {
            // the first and one past the last pixel of the row that show a sphere (none
            // outside the row's span)
            let (mut first, mut end) = (usize::MAX, 0);
            for i in start as usize..stop as usize {
                let px = j * w + i;
                let k = raster.index[px];
                if k == NO_ID {
                    (nu_row[i], nd_row[i], on_row[i], coc_row[i]) = (0.0, 0.0, 0.0, 0.0);
                    continue;
                }
                first = first.min(i);
                end = i + 1;
                if let Some(ids) = ids.as_deref_mut() {
                    ids[px] = spheres[k as usize].id;
                }
                // the normal (the bar's half vectors lie in the horizontal plane: n_v enters
                // only n_d)
                let (col, row, inv_r) = disks[k as usize];
                let nu = (i as f32 + 0.5 - col) * inv_r;
                let nv = (j as f32 + 0.5 - row) * inv_r;
                (nu_row[i], nd_row[i], on_row[i]) = (nu, (1.0 - nu * nu - nv * nv).max(0.0).sqrt(), 1.0);
                let behind = (z_ref - raster.depth[px]).max(0.0);
                coc_row[i] = (options.aperture_na * behind * s).min(MAX_COC_PX) as f32;
            }
            // a row of background adds nothing above the background, nor do the row's pixels
            // of background before its first sphere and after its last (each pixel is shaded
            // and deposited on its own)
            if first < end {
                let span = first..end;
                let light = &mut light_row[span.clone()];
                self.shader.shade_row(&nu_row[span.clone()], &nd_row[span.clone()], &on_row[span.clone()], light);
                self.defocus.add_row(j, first, light, &on_row[span.clone()], &coc_row[span]);
            }
        }
        self.defocus.finish(&mut self.values);
        let seed = options.imperfections.seed.wrapping_add(index);
        Ok(expose(&self.values, camera, options.imperfections.noise_sigma, seed))
    }
}

/// The bar light's shading law in f32, a row of pixels at a time (so that it vectorises).
struct Shader {
    /// The half vectors' horizontal and depth components.
    halves: Vec<(f32, f32)>,
    /// `n·h` at or below which a direction adds nothing ([`SPOT_NEGLIGIBLE`]).
    floor: f32,
    /// The shininess when it is a whole number up to 64 (raised by squaring).
    whole: Option<u32>,
    shininess: f32,
    ambient: f32,
    lambert_gain: f32,
    spot_gain: f32,
    background: f32,
}

impl Shader {
    fn new(light: &BarLight) -> Shader {
        Shader {
            halves: light.half_vectors().iter().map(|h| (h[0] as f32, h[2] as f32)).collect(),
            floor: SPOT_NEGLIGIBLE.powf(1.0 / light.shininess) as f32,
            whole: (light.shininess.fract() == 0.0 && light.shininess <= 64.0).then_some(light.shininess as u32),
            shininess: light.shininess as f32,
            ambient: light.ambient as f32,
            lambert_gain: light.lambert_gain as f32,
            spot_gain: light.spot_gain as f32,
            background: light.background as f32,
        }
    }

    /// `out[i]`: the intensity above the background's of a surface of normal components
    /// `(nu[i], ·, nd[i])` where `on[i]` is 1, 0 where it is 0 (the background).
    fn shade_row(&self, nu: &[f32], nd: &[f32], on: &[f32], out: &mut [f32]) {
        match self.whole {
            // the default exponent as a constant: the squarings unrolled, the row vectorised
            Some(25) => self.shade_row_with(nu, nd, on, out, pow_25),
            Some(n) => self.shade_row_with(nu, nd, on, out, |c| pow_whole(c, n)),
            None => self.shade_row_with(nu, nd, on, out, |c| c.powf(self.shininess)),
        }
    }

    #[inline(always)]
    fn shade_row_with(&self, nu: &[f32], nd: &[f32], on: &[f32], out: &mut [f32], pow: impl Fn(f32) -> f32) {
        out.fill(0.0);
        for &(hx, hz) in &self.halves {
            for ((o, &u), &d) in out.iter_mut().zip(nu).zip(nd) {
                let c = u * hx + d * hz;
                *o += pow(if c > self.floor { c } else { 0.0 });
            }
        }
        let per_direction = self.spot_gain / self.halves.len() as f32;
        for ((o, &d), &m) in out.iter_mut().zip(nd).zip(on) {
            let v = self.ambient + self.lambert_gain * d + per_direction * *o;
            *o = m * (v - self.background);
        }
    }
}

/// The camera's exposure of the light after the lens and the sensor's blur: additive Gaussian
/// noise of σ `noise_sigma` (full scale 1), each pixel's drawn from a table of the normal
/// distribution's 2^12 quantiles at (i + ½)/2^12 by 12 bits of a xoshiro256++ stream seeded
/// with `seed` (five pixels per 64-bit draw, a table of 16 kB that stays in the L1 cache; the
/// tails beyond 3.67 σ are cut), then quantised to
/// the nearest of 256 grey levels.
fn expose(values: &[f32], camera: &Camera, noise_sigma: f64, seed: u64) -> GrayImage {
    // to the nearest grey level, half up: 0.5 … 255.5 truncated (through i32, which
    // vectorises; the same integer as a clamp and the direct conversion, NaN to 0)
    #[allow(clippy::manual_clamp)] // max, then min: NaN to 0 before the conversion
    let grey = |v: f32| (((v * 255.0).max(0.0).min(255.0) + 0.5) as i32) as u8;
    let out: Vec<u8> = if noise_sigma > 0.0 {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let quantiles = normal_quantiles();
        let g = noise_sigma as f32;
        // the noise's table look-ups first, then the grey levels in a loop that vectorises
        let mut noisy = vec![0f32; values.len()];
        for (o, v) in noisy.chunks_mut(5).zip(values.chunks(5)) {
            let mut bits = rng.next_u64();
            for (o, &v) in o.iter_mut().zip(v) {
                *o = v + g * quantiles[(bits & 0xfff) as usize];
                bits >>= 12;
            }
        }
        noisy.iter().map(|&v| grey(v)).collect()
    } else {
        values.iter().map(|&v| grey(v)).collect()
    };
    GrayImage::from_raw(camera.width, camera.height, out).expect("buffer has w*h values")
}

/// The standard normal distribution's quantiles at the probabilities (i + ½)/2^12,
/// i = 0 … 2^12 − 1 (computed once).
fn normal_quantiles() -> &'static [f32] {
    static TABLE: OnceLock<Vec<f32>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let n = 1usize << 12;
        (0..n).map(|i| normal_quantile((i as f64 + 0.5) / n as f64) as f32).collect()
    })
}

/// The standard normal distribution's quantile at probability `p` (0 < p < 1), by Acklam's
/// rational approximation (relative error below 1.2e-9).
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e+01,
        2.209460984245205e+02,
        -2.759285104469687e+02,
        1.38357751867269e+02,
        -3.066479806614716e+01,
        2.506628277459239e+00,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e+01,
        1.615858368580409e+02,
        -1.556989798598866e+02,
        6.680131188771972e+01,
        -1.328068155288572e+01,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-03,
        -3.223964580411365e-01,
        -2.400758277161838e+00,
        -2.549732539343734e+00,
        4.374664141464968e+00,
        2.938163982698783e+00,
    ];
    const D: [f64; 4] = [7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00, 3.754408661907416e+00];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    const P_LOW: f64 = 0.02425;
    if p < P_LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - P_LOW {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// A whole movie: the camera (fixed for all frames) and the frames.
#[derive(Debug, Clone)]
pub struct Movie {
    /// The camera of every frame.
    pub camera: Camera,
    /// The frames, in time order.
    pub frames: Vec<MovieFrame>,
}

/// The focus of a view: the side wall y = 0 in the side view, the plate (height `plate_z_m`)
/// seen from below, the nearest surface from above.
pub fn view_focus(view: View, plate_z_m: f64) -> Focus {
    match view {
        View::Side => Focus::Depth(0.0),
        View::Bottom => Focus::Depth(-plate_z_m),
        View::Top => Focus::Nearest,
    }
}

/// The camera of a movie of `view` ([`render_movie`]), after checking the inputs.
fn movie_camera_of(
    frames: &[Vec<Sphere>],
    plate_z_m: &[f64],
    view: View,
    container: Container,
    sizes: Sizes,
    px_per_d_large: f64,
) -> Result<Camera> {
    if frames.len() != plate_z_m.len() {
        return Err(Error::InvalidParameter {
            field: "plate heights per frame",
            value: plate_z_m.len() as f64,
            reason: "must be one per frame",
        });
    }
    sizes.check()?;
    positive("px_per_d_large", px_per_d_large)?;
    let s = sizes.px_per_metre(px_per_d_large);
    let lists: Vec<&[Sphere]> = frames.iter().map(|f| f.as_slice()).collect();
    let plate_min = plate_z_m.iter().copied().fold(f64::INFINITY, f64::min);
    let window = side_window(&lists, if plate_min.is_finite() { plate_min } else { 0.0 }, sizes);
    movie_camera(view, container, window, s)
}

/// Renders every frame of a movie of `view`: `frames[k]` the spheres of frame k and
/// `plate_z_m[k]` the plate's height then; the side view's window from [`side_window`].
pub fn render_movie(
    frames: &[Vec<Sphere>],
    plate_z_m: &[f64],
    view: View,
    container: Container,
    sizes: Sizes,
    px_per_d_large: f64,
    options: &MovieOptions,
) -> Result<Movie> {
    let (camera, frames) =
        render_each(frames, plate_z_m, view, container, sizes, px_per_d_large, options, FrameRenderer::render)?;
    Ok(Movie { camera, frames })
}

/// The images of [`render_movie`] alone (no id buffers), with their camera.
pub fn render_movie_images(
    frames: &[Vec<Sphere>],
    plate_z_m: &[f64],
    view: View,
    container: Container,
    sizes: Sizes,
    px_per_d_large: f64,
    options: &MovieOptions,
) -> Result<(Camera, Vec<GrayImage>)> {
    render_each(frames, plate_z_m, view, container, sizes, px_per_d_large, options, FrameRenderer::render_image)
}

/// The movie's camera, and `draw` applied to every frame by one [`FrameRenderer`] (frame k with
/// the focus of `plate_z_m[k]` and noise index k).
#[allow(clippy::too_many_arguments)]
fn render_each<T>(
    frames: &[Vec<Sphere>],
    plate_z_m: &[f64],
    view: View,
    container: Container,
    sizes: Sizes,
    px_per_d_large: f64,
    options: &MovieOptions,
    mut draw: impl FnMut(&mut FrameRenderer, &[Sphere], Focus, u64) -> Result<T>,
) -> Result<(Camera, Vec<T>)> {
    let camera = movie_camera_of(frames, plate_z_m, view, container, sizes, px_per_d_large)?;
    let mut renderer = FrameRenderer::new(&camera, options)?;
    let drawn = frames
        .iter()
        .zip(plate_z_m)
        .enumerate()
        .map(|(k, (f, &z))| draw(&mut renderer, f, view_focus(view, z), k as u64))
        .collect::<Result<Vec<_>>>()?;
    Ok((camera, drawn))
}

/// The circle-of-confusion radii of the defocus levels, pixels: the sharp level, then from 2 px
/// a factor 2 apart up to [`MAX_COC_PX`].
const COC_LEVELS_PX: [f32; 5] = [0.0, 2.0, 4.0, 8.0, 16.0];

/// The defocus levels about a circle of confusion of radius `r` px: `(l, t)`, the light shared
/// `1 − t` to level `l` and `t` to level `l + 1` ([`COC_LEVELS_PX`]), so that
/// `(1 − t) r_l² + t r_{l+1}² = r²`; radii beyond the last level are that level's.
fn level_split(r: f32) -> (usize, f32) {
    let top = COC_LEVELS_PX.len() - 1;
    let r = r.min(COC_LEVELS_PX[top]);
    // the level at or below r: 0 below 2 px, else ⌊log2 r⌋ (the levels are powers of two)
    let l = if r < 2.0 { 0 } else { ((r.to_bits() >> 23) as usize - 127).min(top) };
    if l == top || r == COC_LEVELS_PX[l] {
        return (l, 0.0);
    }
    let (a, b) = (COC_LEVELS_PX[l], COC_LEVELS_PX[l + 1]);
    (l, (r * r - a * a) / (b * b - a * a))
}

/// Depth of field and the sensor's blur in one pass of layers. A pixel whose circle of confusion
/// has radius r (a uniform disk: second moment r²/2 per axis) behind a sensor blur of σ_s is
/// spread with the second moment σ_s² + r²/2. The levels [`COC_LEVELS_PX`] are blurred with
/// Gaussians of σ_l² = σ_s² + r_l²/2, and each pixel's light is shared between the two levels
/// about its r, linearly in r², so that its spread keeps its own second moment (light is
/// conserved: the haze of the spheres behind adds to the sharp image of the wall layer). Every
/// pixel is blurred once. Levels of σ ≥ 1.5 px (r ≥ 2 px: surfaces at least 0.28 d_L behind the
/// focus at the default aperture and 24 px per d_L) are blurred on a grid coarser by a power of
/// two, at least 2 ([`blur_on_coarse_grid`]), the levels of one grid summed there and interpolated back
/// once; the others at full resolution over the rows they light.
struct LayeredDefocus {
    w: usize,
    h: usize,
    /// Per level: σ of its blur, pixels.
    sigmas: [f32; COC_LEVELS_PX.len()],
    /// Per level: the grid factor's log2 (0 for the levels blurred at full resolution).
    shift: [u32; COC_LEVELS_PX.len()],
    /// Per level: the light of a full-resolution level (the whole image), or the block sums of
    /// a coarse one.
    light: Vec<Vec<f32>>,
    /// Per level: the width of its grid.
    grid_w: [usize; COC_LEVELS_PX.len()],
    /// The background's level.
    background: f32,
    /// Per level: the first and last row it lights (first > last: none).
    rows: [(usize, usize); COC_LEVELS_PX.len()],
}

impl LayeredDefocus {
    fn new(w: usize, h: usize, sensor_sigma: f32, background: f32) -> LayeredDefocus {
        let sigmas = COC_LEVELS_PX.map(|r| (sensor_sigma * sensor_sigma + 0.5 * r * r).sqrt());
        let shift = sigmas.map(|sg| if sg < 1.5 { 0 } else { coarse_factor(sg).trailing_zeros() });
        let light = shift
            .iter()
            .map(|&sh| {
                let f = 1usize << sh;
                vec![0.0f32; w.div_ceil(f) * h.div_ceil(f)]
            })
            .collect();
        let grid_w = shift.map(|sh| w.div_ceil(1 << sh));
        LayeredDefocus { w, h, sigmas, shift, light, grid_w, background, rows: [(usize::MAX, 0); COC_LEVELS_PX.len()] }
    }

    /// Adds the pixels `i0 ..` of row `j`: the light above the background, `on` (1 where a sphere shows, 0 on the
    /// background) and the circles of confusion (radii, pixels). The image is the background
    /// level plus every level's blur of its light, so a sphere's pixel brings its whole light
    /// to its levels and takes the background's level from the sharp level (which spreads the
    /// background): a row of background adds nothing.
    fn add_row(&mut self, j: usize, i0: usize, light: &[f32], on: &[f32], coc: &[f32]) {
        let mut lit = [false; COC_LEVELS_PX.len()];
        for (i, ((&v, &r), &m)) in light.iter().zip(coc).zip(on).enumerate() {
            let i = i0 + i;
            if m == 0.0 {
                // the background
                continue;
            }
            lit[0] = true;
            if r == 0.0 {
                // in focus: the sharp level spreads it like the background
                self.deposit(0, i, j, v);
                continue;
            }
            self.deposit(0, i, j, -self.background);
            let v = v + self.background;
            let (l, t) = level_split(r);
            self.deposit(l, i, j, (1.0 - t) * v);
            lit[l] = true;
            if t > 0.0 {
                self.deposit(l + 1, i, j, t * v);
                lit[l + 1] = true;
            }
        }
        for (r, &on) in self.rows.iter_mut().zip(&lit) {
            if on {
                *r = (r.0.min(j), j);
            }
        }
    }

    #[inline(always)]
    fn deposit(&mut self, l: usize, i: usize, j: usize, v: f32) {
        let sh = self.shift[l];
        self.light[l][(j >> sh) * self.grid_w[l] + (i >> sh)] += v;
    }

    /// The image after the lens and the sensor's blur into `sum`: the background's level (a
    /// uniform level stays itself when blurred) plus every level's blur over the rows it
    /// lights. The levels are left empty for the next frame.
    fn finish(&mut self, sum: &mut Vec<f32>) {
        let (w, h) = (self.w, self.h);
        sum.clear();
        sum.resize(w * h, self.background);
        // full-resolution levels blurred and added straight into the sum, each over the rows
        // it lights (a level of σ 0, the sharp one without a sensor blur, added as it is); the
        // coarse ones of the same grid blurred there and summed before they are interpolated
        // back once
        let mut coarse: Vec<(usize, Vec<f32>)> = Vec::new();
        for (l, light) in self.light.iter_mut().enumerate() {
            let (lo, hi) = std::mem::replace(&mut self.rows[l], (usize::MAX, 0));
            if lo > hi {
                continue;
            }
            if self.shift[l] == 0 {
                let band = &mut light[lo * w..(hi + 1) * w];
                if self.sigmas[l] == 0.0 {
                    sum[lo * w..(hi + 1) * w].iter_mut().zip(band.iter()).for_each(|(s, v)| *s += v);
                } else {
                    gaussian_blur_band_add(band, lo, w, h, self.sigmas[l], sum);
                }
                band.fill(0.0);
                continue;
            }
            let f = 1usize << self.shift[l];
            let blurred = blur_on_coarse_grid(light, w, h, f, self.sigmas[l]);
            light.fill(0.0);
            match coarse.iter_mut().find(|(g, _)| *g == f) {
                Some((_, acc)) => acc.iter_mut().zip(&blurred).for_each(|(a, b)| *a += b),
                None => coarse.push((f, blurred)),
            }
        }
        for (f, grid) in coarse {
            add_interpolated(&grid, w, h, f, sum);
        }
    }
}

/// The grid factor of a blur of σ px (σ ≥ 1.5): f = 2^⌊log2 σ⌋, at least 2 and at most 8.
fn coarse_factor(sigma: f32) -> usize {
    (1usize << (sigma.log2().floor() as u32)).clamp(2, 8)
}

/// `x^25` by the multiplications of [`pow_whole`] (the same bits), written out.
#[inline(always)]
fn pow_25(x: f32) -> f32 {
    let x2 = x * x;
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let x16 = x8 * x8;
    x * x8 * x16
}

/// `x^n` for n ≥ 0 by squaring, inlined (`powi` calls a runtime routine per pixel; a constant
/// `n` unrolls).
#[inline(always)]
fn pow_whole(mut x: f32, mut n: u32) -> f32 {
    let mut acc = 1.0;
    while n > 0 {
        if n & 1 == 1 {
            acc *= x;
        }
        n >>= 1;
        if n > 0 {
            x *= x;
        }
    }
    acc
}

/// A Gaussian blur of σ px (σ ≥ 1.5) on a grid coarser by `f`: `sums` holds the light of each
/// block of f × f pixels of the `w` × `h` image; their means are blurred by σ_c with
/// f² σ_c² + (f² − 1)/12 + f²/12 = σ² (the blocks' and the bilinear interpolation's own spread
/// counted); [`add_interpolated`] takes them back to the pixels. Light is conserved up to the
/// edges; the blur's cost falls by about f³.
fn blur_on_coarse_grid(sums: &mut [f32], w: usize, h: usize, f: usize, sigma: f32) -> Vec<f32> {
    let (cw, ch) = (w.div_ceil(f), h.div_ceil(f));
    // pixels per block (fewer at the right and bottom edges); a whole block's mean by the
    // exact reciprocal of f² (a power of two: the quotient's bits)
    let whole = 1.0 / (f * f) as f32;
    for (cj, row) in sums.chunks_exact_mut(cw).enumerate() {
        let rows = f.min(h - cj * f);
        if rows == f {
            let inside = (w / f).min(cw);
            row[..inside].iter_mut().for_each(|v| *v *= whole);
            for (ci, v) in row.iter_mut().enumerate().skip(inside) {
                *v /= (f.min(w - ci * f) * rows) as f32;
            }
        } else {
            for (ci, v) in row.iter_mut().enumerate() {
                *v /= (f.min(w - ci * f) * rows) as f32;
            }
        }
    }
    let ff = (f * f) as f32;
    let sc = ((sigma * sigma - (ff - 1.0) / 12.0 - ff / 12.0) / ff).max(0.25).sqrt();
    gaussian_blur(sums, cw, ch, sc)
}

/// Adds the coarse grid `coarse` (factor `f`, of a `w` × `h` image) to `out`, interpolated
/// bilinearly between the blocks' centres (clamped at the edges).
fn add_interpolated(coarse: &[f32], w: usize, h: usize, f: usize, out: &mut [f32]) {
    let (cw, ch) = (w.div_ceil(f), h.div_ceil(f));
    // the neighbouring block centres and the weight of the second, clamped at the edges
    let neighbours = |p: usize, n: usize| {
        let x = (p as f32 + 0.5) / f as f32 - 0.5;
        let x0 = x.floor();
        let c = |q: f32| (q as isize).clamp(0, n as isize - 1) as usize;
        (c(x0), c(x0 + 1.0), x - x0)
    };
    let cols: Vec<(usize, usize, f32)> = (0..w).map(|i| neighbours(i, cw)).collect();
    let lit: Vec<bool> = coarse.chunks_exact(cw).map(|r| r.iter().any(|&v| v != 0.0)).collect();
    let mut between = vec![0.0f32; cw];
    for j in 0..h {
        let (y0, y1, ty) = neighbours(j, ch);
        if !lit[y0] && !lit[y1] {
            continue;
        }
        // between the two block rows first, then along the row
        let (r0, r1) = (&coarse[y0 * cw..(y0 + 1) * cw], &coarse[y1 * cw..(y1 + 1) * cw]);
        for ((b, &a0), &a1) in between.iter_mut().zip(r0).zip(r1) {
            *b = a0 * (1.0 - ty) + a1 * ty;
        }
        let row = &mut out[j * w..(j + 1) * w];
        // between block centres c and c + 1 (pixels c f + f/2 … c f + f/2 + f − 1) the weights
        // repeat: x = c + (m + ½)/f exactly (dyadic), so the same sums as the edges' rule
        let interior = match f {
            2 => add_between_centres::<2>(&between, row),
            4 => add_between_centres::<4>(&between, row),
            8 => add_between_centres::<8>(&between, row),
            _ => 0..0,
        };
        for i in (0..interior.start).chain(interior.end..w) {
            let (x0, x1, tx) = cols[i];
            row[i] += between[x0] * (1.0 - tx) + between[x1] * tx;
        }
    }
}

/// `row[i] += between[c] (1 − t) + between[c + 1] t` for the pixels i = c F + F/2 + m
/// (m < F) lying between two block centres, t = (m + ½)/F: [`add_interpolated`]'s rule with
/// its weights known, unrolled. The range of pixels done.
#[inline(always)]
fn add_between_centres<const F: usize>(between: &[f32], row: &mut [f32]) -> std::ops::Range<usize> {
    let t: [f32; F] = std::array::from_fn(|m| {
        let i = F / 2 + m;
        let x = (i as f32 + 0.5) / F as f32 - 0.5;
        x - x.floor()
    });
    let u: [f32; F] = t.map(|t| 1.0 - t);
    let start = F / 2;
    let blocks = (row.len().saturating_sub(start) / F).min(between.len().saturating_sub(1));
    for ((pair, px), _) in between.windows(2).zip(row[start..start + blocks * F].chunks_exact_mut(F)).zip(0..blocks) {
        let (a0, a1) = (pair[0], pair[1]);
        for m in 0..F {
            px[m] += a0 * u[m] + a1 * t[m];
        }
    }
    start..start + blocks * F
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(z: [f64; 2]) -> Camera {
        Camera::side(Container { lx: 0.01, ly: 0.01 }, z, 10_000.0).unwrap()
    }

    #[test]
    fn highlight_is_centred_and_stretched_horizontally() {
        // one sphere of radius 1 mm (10 px) at the wall, centre (5 mm, 1 mm, 5 mm)
        let cam = camera([0.0, 0.01]);
        let s = Sphere { center: [0.005, 0.001, 0.005], radius: 0.001, id: 3 };
        let opts = MovieOptions { imperfections: Imperfections::NONE, ..MovieOptions::default() };
        let f = render_frame(&[s], &cam, &opts, Focus::Depth(0.0), 0).unwrap();
        // the brightest pixels sit at the centre pixel (50, 50); the bar stretches them along rows
        let at = |i: u32, j: u32| f.image.get_pixel(i, j)[0] as i32;
        let peak = at(49, 49).max(at(50, 49)).max(at(49, 50)).max(at(50, 50));
        assert!(f.image.pixels().all(|p| p[0] as i32 <= peak));
        // 2 px to the side keeps more light than 2 px up (horizontal stretch)
        assert!(at(52, 49) > at(49, 47) + 10, "{} vs {}", at(52, 49), at(49, 47));
        assert_eq!(f.ids.get(50, 50), Some(3));
        assert_eq!(f.ids.get(50, 65), None);
    }

    #[test]
    fn a_renderer_kept_from_frame_to_frame_draws_each_frame_as_a_new_one_would() {
        // a wide frame, then one in which the spheres have moved and fewer show: what the
        // first drew must not remain in the second (only the first's spans are cleared)
        let cam = camera([0.0, 0.01]);
        let opts = MovieOptions::default();
        let wide: Vec<Sphere> = (0..12)
            .map(|k| Sphere {
                center: [0.0008 + 0.0008 * k as f64, 0.0004 + 0.0003 * (k % 4) as f64, 0.001 + 0.0007 * k as f64],
                radius: 0.0004 + 0.0002 * (k % 2) as f64,
                id: k,
            })
            .collect();
        let moved: Vec<Sphere> = wide
            .iter()
            .take(5)
            .map(|s| Sphere { center: [s.center[0] + 0.0011, s.center[1], s.center[2] + 0.0023], ..*s })
            .collect();
        let frames = [wide.clone(), moved, Vec::new(), wide];
        let mut kept = FrameRenderer::new(&cam, &opts).unwrap();
        for (k, spheres) in frames.iter().enumerate() {
            let again = kept.render(spheres, Focus::Depth(0.0), k as u64).unwrap();
            let new = render_frame(spheres, &cam, &opts, Focus::Depth(0.0), k as u64).unwrap();
            assert_eq!(again.image.as_raw(), new.image.as_raw(), "frame {k}");
            assert_eq!(again.ids, new.ids, "frame {k}");
        }
    }

    #[test]
    fn depth_of_field_dims_a_sphere_behind_the_focus_plane() {
        let cam = camera([0.0, 0.01]);
        let opts = MovieOptions { imperfections: Imperfections::NONE, ..MovieOptions::default() };
        let peak = |gap: f64| {
            let s = Sphere { center: [0.005, 0.001 + gap, 0.005], radius: 0.001, id: 0 };
            let f = render_frame(&[s], &cam, &opts, Focus::Depth(0.0), 0).unwrap();
            f.image.pixels().map(|p| p[0]).max().unwrap()
        };
        let (p0, p1, p2) = (peak(0.0), peak(0.0005), peak(0.001));
        assert!(p0 > p1 && p1 > p2, "{p0} {p1} {p2}");
        // NA 0.3 at 0.5 mm: a circle of confusion of 1.5 px radius against a highlight of about
        // 2.4 px: dimmed, not erased
        assert!(f64::from(p1) > 0.4 * f64::from(p0), "{p0} {p1}");
        // a pinhole does not dim it
        let pin = MovieOptions { aperture_na: 0.0, ..opts };
        let s = Sphere { center: [0.005, 0.002, 0.005], radius: 0.001, id: 0 };
        let f = render_frame(&[s], &cam, &pin, Focus::Depth(0.0), 0).unwrap();
        // (within a grey level: the highlight of the sphere at the wall lies up to 0.1 px of
        // circle of confusion behind the focus)
        assert!((i32::from(f.image.pixels().map(|p| p[0]).max().unwrap()) - i32::from(p0)).abs() <= 1);
    }

    #[test]
    fn light_is_shared_between_the_two_levels_about_its_circle_of_confusion() {
        // levels 0, 2, 4, 8, 16 px; the share keeps the second moment r²
        assert_eq!(level_split(0.0), (0, 0.0));
        assert_eq!(level_split(0.5), (0, 0.0625));
        assert_eq!(level_split(1.0), (0, 0.25));
        assert_eq!(level_split(1.5), (0, 0.5625));
        assert_eq!(level_split(2.0), (1, 0.0));
        assert_eq!(level_split(3.0), (1, 5.0 / 12.0));
        let (l, t) = level_split(6.0);
        assert_eq!(l, 2);
        assert!((t - 20.0 / 48.0).abs() < 1e-6, "{t}");
        assert_eq!(level_split(16.0), (4, 0.0));
        assert_eq!(level_split(40.0), (4, 0.0));
        for r in [0.3f32, 0.9, 1.7, 2.5, 5.0, 9.0, 15.9] {
            let (l, t) = level_split(r);
            let (a, b) = (COC_LEVELS_PX[l], COC_LEVELS_PX[l + 1]);
            assert!(((1.0 - t) * a * a + t * b * b - r * r).abs() < 1e-4 * r * r, "r {r}");
            assert!((0.0..1.0).contains(&t), "r {r}: t {t}");
        }
    }

    #[test]
    fn defocus_conserves_light_and_leaves_the_background_level_alone() {
        // a 60 × 50 px frame of background 0.02 with one row of sphere pixels: in focus, 1.5 px
        // and 6 px out of focus (a full-resolution and a coarse level)
        let (w, h) = (60usize, 50usize);
        let mut d = LayeredDefocus::new(w, h, 0.7, 0.02);
        let mut light = vec![0.0f32; w];
        let mut on = vec![0.0f32; w];
        let mut coc = vec![0.0f32; w];
        for (i, r) in [(20usize, 0.0f32), (30, 1.5), (40, 6.0)] {
            (light[i], on[i], coc[i]) = (0.3, 1.0, r);
        }
        d.add_row(25, 0, &light, &on, &coc);
        let mut out = Vec::new();
        d.finish(&mut out);
        // rows far from the light hold the background exactly
        assert!(out[..8 * w].iter().chain(&out[44 * w..]).all(|&v| v == 0.02));
        // the light above the background: three pixels of 0.3
        let above: f64 = out.iter().map(|&v| f64::from(v) - 0.02).sum();
        assert!((above - 0.9).abs() < 1e-4, "{above}");
        // each spread about its own pixel, wider the farther out of focus (the defocused
        // sphere's own pixel hides the background behind it and keeps little of its own light)
        let peak = |i: usize| out[25 * w + i] - 0.02;
        assert!(peak(20) > peak(30) && peak(30) > peak(40), "{} {} {}", peak(20), peak(30), peak(40));
        // in focus, the sensor's blur alone: imageproc's kernel for σ 0.7 at its centre
        let k = crate::render::gaussian_blur(&[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], 9, 1, 0.7)[4];
        let k2 = crate::render::gaussian_blur(&[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], 1, 9, 0.7)[4];
        assert!((peak(20) - 0.3 * k * k2).abs() < 1e-6, "{} vs {}", peak(20), 0.3 * k * k2);
    }

    #[test]
    fn the_written_out_power_is_the_squarings_and_the_row_shading_is_the_bar_lights_law() {
        for k in 0..=1000 {
            let x = k as f32 / 1000.0;
            assert_eq!(pow_25(x).to_bits(), pow_whole(x, 25).to_bits(), "x {x}");
        }
        let light = BarLight::default();
        let shader = Shader::new(&light);
        let nu: Vec<f32> = (0..41).map(|k| -1.0 + k as f32 / 20.0).collect();
        let nv = 0.3f32;
        let nd: Vec<f32> = nu.iter().map(|u| (1.0 - u * u - nv * nv).max(0.0).sqrt()).collect();
        let mut on = vec![1.0f32; 41];
        on[0] = 0.0;
        let mut out = vec![0.0f32; 41];
        shader.shade_row(&nu, &nd, &on, &mut out);
        assert_eq!(out[0], 0.0);
        for i in 1..41 {
            let n = [f64::from(nu[i]), f64::from(nv), f64::from(nd[i])];
            let law = light.shade(n) - light.background;
            assert!((f64::from(out[i]) - law).abs() < 1e-5, "nu {}: {} vs {law}", nu[i], out[i]);
        }
    }

    #[test]
    fn noise_is_the_normal_distribution_by_its_quantiles() {
        assert!(normal_quantile(0.5).abs() < 1e-12);
        assert!((normal_quantile(0.975) - 1.959_963_985).abs() < 1e-8);
        assert!((normal_quantile(0.025) + 1.959_963_985).abs() < 1e-8);
        assert!((normal_quantile(0.841_344_746) - 1.0).abs() < 1e-8);
        assert!((normal_quantile(1e-5) + 4.264_890_794).abs() < 1e-7);
        let q = normal_quantiles();
        assert_eq!(q.len(), 1 << 12);
        assert!(q.windows(2).all(|p| p[0] < p[1]));
        assert!(q.iter().zip(q.iter().rev()).all(|(a, b)| (a + b).abs() < 1e-6));
        let var: f64 = q.iter().map(|&z| f64::from(z).powi(2)).sum::<f64>() / q.len() as f64;
        // the tails beyond the extreme quantiles (3.67 σ) are cut
        assert!((0.9995..1.0).contains(&var), "{var}");
        assert!((f64::from(q[q.len() - 1]) - 3.668).abs() < 0.01, "{}", q[q.len() - 1]);
        // a flat field of 0.5 with σ 0.02: grey 127.5 ± 5.1 (and the quantisation's 1/12),
        // the same bytes for the same seed
        let cam = Camera::side(Container { lx: 0.02, ly: 0.01 }, [0.0, 0.02], 10_000.0).unwrap();
        let flat = vec![0.5f32; (cam.width * cam.height) as usize];
        assert_eq!(flat.len(), 40_000);
        let a = expose(&flat, &cam, 0.02, 7);
        assert_eq!(a.as_raw(), expose(&flat, &cam, 0.02, 7).as_raw());
        assert_ne!(a.as_raw(), expose(&flat, &cam, 0.02, 8).as_raw());
        let g: Vec<f64> = a.as_raw().iter().map(|&v| f64::from(v)).collect();
        let mean = g.iter().sum::<f64>() / g.len() as f64;
        let sd = (g.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / g.len() as f64).sqrt();
        let expected = (5.1f64.powi(2) + 1.0 / 12.0).sqrt();
        assert!((mean - 127.5).abs() < 0.1 && (sd - expected).abs() < 0.05 * expected, "{mean} {sd}");
    }

    #[test]
    fn bad_options_name_the_field() {
        let cam = camera([0.0, 0.01]);
        let opts = MovieOptions { aperture_na: 1.5, ..MovieOptions::default() };
        let e = render_frame(&[], &cam, &opts, Focus::Nearest, 0).unwrap_err().to_string();
        assert!(e.contains("aperture_na"), "{e}");
    }
}
