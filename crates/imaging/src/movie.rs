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
//! **Depth of field.** The lens is focused on a fixed plane ([`Focus`]): the wall y = 0 in the
//! side view (a camera does not refocus between frames), the plate in the bottom view, the
//! nearest surface in the top view. A surface at distance `h` behind that plane is spread over a
//! circle of confusion of radius `aperture_na · h` (thin lens), capped at [`MAX_COC_PX`]. The
//! spread is computed in layers: pixels are grouped by their radius into levels a factor √2
//! apart, each level's light is blurred with a Gaussian of the same second moment as the uniform
//! disk (σ = r/√2), and the layers are added. Light is conserved (a real lens adds the haze of
//! what lies behind to the sharp image of the focus plane), unlike [`crate::render`]'s
//! per-pixel spreading, which normalises by the weights received; the cost is a few Gaussian
//! blurs per frame instead of a disk per pixel.
//!
//! Then the imperfections of [`Imperfections`] (blur, noise; the illumination is even), with the
//! noise stream seeded per frame (`seed + frame index`).

use image::GrayImage;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::error::{Error, Result, non_negative, positive};
use crate::geometry::{Camera, Container, Sizes, Sphere, View};
use crate::render::{
    IdBuffer, Imperfections, NO_ID, check_spheres, finish, focus_depth, gaussian_blur, gaussian_blur_band_add,
    rasterise,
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
    /// Blur and noise after the lens (`uneven` is ignored: the movie's illumination is even);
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
    check_spheres(spheres)?;
    options.check()?;
    let limit = crate::MAX_RADIUS_IMAGE_SIZES * f64::from(camera.width.max(camera.height));
    if let Some(s) = spheres.iter().find(|s| s.radius * camera.px_per_metre > limit || s.radius.is_nan()) {
        return Err(Error::InvalidParameter {
            field: "sphere radius in pixels",
            value: s.radius * camera.px_per_metre,
            reason: "must be at most 4 times the image's larger side (MAX_RADIUS_IMAGE_SIZES)",
        });
    }
    let raster = rasterise(spheres, camera);
    let (w, h) = (camera.width as usize, camera.height as usize);
    let s = camera.px_per_metre;
    let z_ref = match focus {
        Focus::Depth(d) => d,
        Focus::Nearest => focus_depth(&raster.depth),
    };
    let light = &options.light;
    let halves = light.half_vectors();
    // a bar direction whose n·h lies below this adds less than 1e-9 of full scale (n·h)^s to
    // the highlight: not computed
    let spot_floor = SPOT_NEGLIGIBLE.powf(1.0 / light.shininess);
    // a whole exponent by multiplications (the default 25), the same value to rounding
    let whole_shininess = (light.shininess.fract() == 0.0 && light.shininess <= 64.0).then_some(light.shininess as u32);
    let mut values = vec![light.background as f32; w * h];
    let mut coc = vec![0.0f32; w * h];
    let mut ids = vec![NO_ID; w * h];
    for j in 0..h {
        for i in 0..w {
            let px = j * w + i;
            let k = raster.index[px];
            if k == NO_ID {
                continue;
            }
            let disk = raster.disks[k as usize];
            ids[px] = spheres[k as usize].id;
            let [nu, nv, nd] = disk.normal_at(i, j);
            let spot: f64 = halves
                .iter()
                .map(|hv| {
                    let c = nu * hv[0] + nv * hv[1] + nd * hv[2];
                    if c <= spot_floor {
                        0.0
                    } else if let Some(n) = whole_shininess {
                        pow_whole(c, n)
                    } else {
                        c.powf(light.shininess)
                    }
                })
                .sum::<f64>()
                / halves.len() as f64;
            values[px] = (light.ambient + light.lambert_gain * nd + light.spot_gain * spot) as f32;
            let behind = (z_ref - raster.depth[px]).max(0.0);
            coc[px] = (options.aperture_na * behind * s).min(MAX_COC_PX) as f32;
        }
    }
    if options.aperture_na > 0.0 {
        values = layered_defocus(&values, &coc, w, h);
    }
    let im =
        Imperfections { uneven: 0.0, seed: options.imperfections.seed.wrapping_add(index), ..options.imperfections };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(im.seed);
    let image = finish(values, camera, &im, &mut rng);
    let ids = IdBuffer::from_vec(camera.width, camera.height, ids).expect("one id per pixel");
    Ok(MovieFrame { image, ids })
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
    let camera = movie_camera(view, container, window, s)?;
    let frames = frames
        .iter()
        .zip(plate_z_m)
        .enumerate()
        .map(|(k, (f, &z))| render_frame(f, &camera, options, view_focus(view, z), k as u64))
        .collect::<Result<Vec<_>>>()?;
    Ok(Movie { camera, frames })
}

/// Depth of field in layers: levels of the circle-of-confusion radius a factor √2 apart from
/// 0.5 px up to [`MAX_COC_PX`] (below 0.35 px a pixel stays sharp); each level's light blurred
/// with σ = r/√2 (the uniform disk's second moment) and the layers added (light is conserved:
/// the haze of the spheres behind adds to the sharp image of the wall layer). Levels of σ ≥ 2 px
/// (surfaces at least 0.27 d_L behind the focus at the default aperture and 24 px per d_L) are
/// blurred on a grid coarser by a power of two ([`blur_on_coarse_grid`]), the levels of one grid
/// summed there and interpolated back once.
fn layered_defocus(values: &[f32], coc: &[f32], w: usize, h: usize) -> Vec<f32> {
    let levels: Vec<f32> = {
        let mut v = Vec::new();
        let mut r = 0.5f32;
        while r <= MAX_COC_PX as f32 * 1.001 {
            v.push(r);
            r *= std::f32::consts::SQRT_2;
        }
        v
    };
    // the nearest level in log r: level l + 1 from r = 0.5 · 2^((l + ½)/2) on
    let bounds: Vec<f32> = (0..levels.len() - 1).map(|l| 0.5 * 2f32.powf((l as f32 + 0.5) / 2.0)).collect();
    let sigmas: Vec<f32> = levels.iter().map(|r| r / std::f32::consts::SQRT_2).collect();
    // per level: the grid factor's log2 (0 for the levels blurred at full resolution)
    let shift: Vec<u32> =
        sigmas.iter().map(|&sg| if sg < 2.0 { 0 } else { coarse_factor(sg).trailing_zeros() }).collect();
    let mut sum = vec![0.0f32; w * h];
    // full-resolution levels: their pixels (row-major order); coarse ones: block sums
    let mut pixels: Vec<Vec<u32>> = vec![Vec::new(); levels.len()];
    let mut blocks: Vec<Vec<f32>> = vec![Vec::new(); levels.len()];
    for j in 0..h {
        for i in 0..w {
            let k = j * w + i;
            let (v, r) = (values[k], coc[k]);
            if r < 0.35 {
                sum[k] += v;
                continue;
            }
            let l = bounds.partition_point(|&b| b <= r);
            if shift[l] == 0 {
                pixels[l].push(k as u32);
            } else {
                let f = 1usize << shift[l];
                let cw = w.div_ceil(f);
                if blocks[l].is_empty() {
                    blocks[l] = vec![0.0; cw * h.div_ceil(f)];
                }
                blocks[l][(j >> shift[l]) * cw + (i >> shift[l])] += v;
            }
        }
    }
    // levels blurred at full resolution are added straight into the sum, each over the rows it
    // lights; the coarse ones of the same grid are blurred there and summed before they are
    // interpolated back once
    for (l, px) in pixels.iter().enumerate() {
        let (Some(&first), Some(&last)) = (px.first(), px.last()) else { continue };
        let (lo, hi) = (first as usize / w, last as usize / w);
        let mut band = vec![0.0f32; (hi - lo + 1) * w];
        for &k in px {
            band[k as usize - lo * w] = values[k as usize];
        }
        gaussian_blur_band_add(&band, lo, w, h, sigmas[l], &mut sum);
    }
    let mut coarse: Vec<(usize, Vec<f32>)> = Vec::new();
    for (l, grid) in blocks.into_iter().enumerate() {
        if grid.is_empty() {
            continue;
        }
        let f = 1usize << shift[l];
        let blurred = blur_on_coarse_grid(grid, w, h, f, sigmas[l]);
        match coarse.iter_mut().find(|(g, _)| *g == f) {
            Some((_, acc)) => acc.iter_mut().zip(&blurred).for_each(|(a, b)| *a += b),
            None => coarse.push((f, blurred)),
        }
    }
    for (f, grid) in coarse {
        add_interpolated(&grid, w, h, f, &mut sum);
    }
    sum
}

/// The grid factor of a blur of σ ≥ 2 px: f = 2^⌊log2 σ⌋, at most 8.
fn coarse_factor(sigma: f32) -> usize {
    (1usize << (sigma.log2().floor() as u32)).min(8)
}

/// `x^n` for n ≥ 0 by squaring, inlined (`powi` calls a runtime routine per pixel).
#[inline]
fn pow_whole(mut x: f64, mut n: u32) -> f64 {
    let mut acc = 1.0;
    while n > 0 {
        if n & 1 == 1 {
            acc *= x;
        }
        x *= x;
        n >>= 1;
    }
    acc
}

/// A Gaussian blur of σ px (σ ≥ 2) on a grid coarser by `f`: `sums` holds the light of each
/// block of f × f pixels of the `w` × `h` image; their means are blurred by σ_c with
/// f² σ_c² + (f² − 1)/12 + f²/12 = σ² (the blocks' and the bilinear interpolation's own spread
/// counted); [`add_interpolated`] takes them back to the pixels. Light is conserved up to the
/// edges; the blur's cost falls by about f³.
fn blur_on_coarse_grid(mut sums: Vec<f32>, w: usize, h: usize, f: usize, sigma: f32) -> Vec<f32> {
    let (cw, ch) = (w.div_ceil(f), h.div_ceil(f));
    // pixels per block (fewer at the right and bottom edges)
    for (cj, row) in sums.chunks_exact_mut(cw).enumerate() {
        let rows = f.min(h - cj * f);
        for (ci, v) in row.iter_mut().enumerate() {
            *v /= (f.min(w - ci * f) * rows) as f32;
        }
    }
    let ff = (f * f) as f32;
    let sc = ((sigma * sigma - (ff - 1.0) / 12.0 - ff / 12.0) / ff).max(0.25).sqrt();
    gaussian_blur(&sums, cw, ch, sc)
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
        for (o, &(x0, x1, tx)) in out[j * w..(j + 1) * w].iter_mut().zip(&cols) {
            *o += between[x0] * (1.0 - tx) + between[x1] * tx;
        }
    }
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
        assert_eq!(f.image.pixels().map(|p| p[0]).max().unwrap(), p0);
    }

    #[test]
    fn bad_options_name_the_field() {
        let cam = camera([0.0, 0.01]);
        let opts = MovieOptions { aperture_na: 1.5, ..MovieOptions::default() };
        let e = render_frame(&[], &cam, &opts, Focus::Nearest, 0).unwrap_err().to_string();
        assert!(e.contains("aperture_na"), "{e}");
    }
}
