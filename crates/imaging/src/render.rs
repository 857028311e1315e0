//! The z-buffer rasteriser of sphere disks, the two illuminations, and the seeded imperfections
//! (blur, uneven illumination, camera noise).
//!
//! Rasterisation loops over the spheres and, for each, over the pixels of its bounding box, so the
//! cost is the total disk area (times the overdraw), never pixels × spheres. A pixel whose centre
//! lies inside a sphere's projected disk sees the sphere's surface at depth `d_c + √(R² − ρ²)`;
//! the nearest surface wins. Shading is a second pass that reads the winning sphere's normal and,
//! with [`Optics`], traces the lights' directions through the depth buffer (shadows of the
//! neighbours), applies the inverse-square fall-off and, last, the depth of field (each pixel's
//! light spread over its circle of confusion).

use image::GrayImage;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::error::{Error, Result, non_negative, positive};
use crate::geometry::{Camera, Sphere};

/// Id-buffer value of pixels that show no sphere.
pub const NO_ID: u32 = u32::MAX;

/// Which sphere every pixel shows (the ground truth of an image), row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct IdBuffer {
    width: u32,
    height: u32,
    ids: Vec<u32>,
    /// Per pixel, the fraction of the point light's full light that reaches the surface shown
    /// ([`Optics`]: shadowing by the neighbours and the fall-off with distance from the glass);
    /// 1 for buffers built from ids alone.
    light: Vec<f32>,
}

impl IdBuffer {
    /// An id buffer of the given size showing only background.
    pub fn new(width: u32, height: u32) -> IdBuffer {
        let n = width as usize * height as usize;
        IdBuffer { width, height, ids: vec![NO_ID; n], light: vec![1.0; n] }
    }

    /// Builds an id buffer from row-major ids (every pixel fully lit); `None` if the length does
    /// not match.
    pub fn from_vec(width: u32, height: u32, ids: Vec<u32>) -> Option<IdBuffer> {
        let n = ids.len();
        (n == width as usize * height as usize).then(|| IdBuffer { width, height, ids, light: vec![1.0; n] })
    }

    /// Fraction of the point light's full light that reaches the surface shown at pixel
    /// `(col, row)`: 1 for a surface in full light at the glass, less in a neighbour's shadow or
    /// farther from the glass ([`Optics`]); 1 outside the image.
    pub fn point_light(&self, col: u32, row: u32) -> f64 {
        if col >= self.width || row >= self.height {
            return 1.0;
        }
        f64::from(self.light[row as usize * self.width as usize + col as usize])
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The id shown at pixel `(col, row)`; `None` for background or outside the image.
    pub fn get(&self, col: u32, row: u32) -> Option<u32> {
        if col >= self.width || row >= self.height {
            return None;
        }
        let id = self.ids[row as usize * self.width as usize + col as usize];
        (id != NO_ID).then_some(id)
    }

    /// The id shown at continuous pixel position `(x, y)` (pixel `(⌊x⌋, ⌊y⌋)`).
    pub fn at(&self, x: f64, y: f64) -> Option<u32> {
        if x < 0.0 || y < 0.0 {
            return None;
        }
        self.get(x as u32, y as u32)
    }

    /// Row-major raw ids, [`NO_ID`] for background.
    pub fn as_slice(&self) -> &[u32] {
        &self.ids
    }

    /// Number of pixels that show `id`.
    pub fn pixel_count(&self, id: u32) -> usize {
        self.ids.iter().filter(|&&i| i == id).count()
    }
}

/// A single point light source near the camera axis (the paper's first image): a bright
/// specular spot near the centre of every visible sphere, the rest dim.
///
/// Intensity = `ambient + diffuse_gain·max(n·l, 0) + spot_gain·max(n·h, 0)^shininess`
/// (Blinn–Phong; `l` the light direction, `h` the half vector of light and view direction).
/// The spot sits where `n = h`, at `R·sin(tilt/2)` from the disk's centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointLight {
    /// Angle between the light direction and the camera axis, radians.
    pub tilt_rad: f64,
    /// Azimuth of the tilt in the image plane, radians from the image's right.
    pub azimuth_rad: f64,
    /// Blinn–Phong exponent; larger gives a smaller spot (half-maximum at `√(ln 4 / shininess)`
    /// radians of normal tilt, i.e. `0.24 R` for the default 25).
    pub shininess: f64,
    /// Peak brightness of the spot (0…1 of full scale).
    pub spot_gain: f64,
    /// Uniform dim level on every sphere.
    pub ambient: f64,
    /// Dim Lambertian part.
    pub diffuse_gain: f64,
    /// Level of pixels that show no sphere.
    pub background: f64,
}

impl PointLight {
    /// Direction of the light in view coordinates (u right, v up, depth towards the camera).
    pub fn direction(&self) -> [f64; 3] {
        [
            self.tilt_rad.sin() * self.azimuth_rad.cos(),
            self.tilt_rad.sin() * self.azimuth_rad.sin(),
            self.tilt_rad.cos(),
        ]
    }

    /// The half vector of light and view direction: where the normal points at the spot's peak.
    pub fn half_vector(&self) -> [f64; 3] {
        let l = self.direction();
        normalise([l[0], l[1], l[2] + 1.0])
    }
}

impl Default for PointLight {
    fn default() -> Self {
        PointLight {
            tilt_rad: 4f64.to_radians(),
            azimuth_rad: 30f64.to_radians(),
            shininess: 25.0,
            spot_gain: 0.8,
            ambient: 0.04,
            diffuse_gain: 0.12,
            background: 0.02,
        }
    }
}

/// Diffuse illumination (the paper's second image): shaded disks, bright in the middle and dark
/// at the rim, so their size can be told. Intensity = `ambient + gain·n_z^exponent`, with `n_z`
/// the normal's component towards the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiffuseLight {
    /// Level at the rim of a sphere.
    pub ambient: f64,
    /// Added at the disk's centre.
    pub gain: f64,
    /// Exponent of `n_z`; larger darkens the rim more.
    pub exponent: f64,
    /// Level of pixels that show no sphere.
    pub background: f64,
}

impl Default for DiffuseLight {
    fn default() -> Self {
        DiffuseLight { ambient: 0.1, gain: 0.75, exponent: 1.0, background: 0.04 }
    }
}

/// Both illuminations.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Illumination {
    /// The point light source.
    pub point: PointLight,
    /// The diffuse light.
    pub diffuse: DiffuseLight,
}

/// The camera's lens and the geometry of the lights: what makes a sphere behind the first layer
/// look different from one lying on the glass (docs/imaging.md gives the reason for each
/// default).
///
/// Both lights and the camera are on the far side of the glass: below the sapphire plate for
/// the bottom view (via the mirror), above the acrylic lid for the top view. The lens is focused
/// on the nearest surface the view shows ([`FOCUS_NEAREST_FRACTION`]): in the bottom view the
/// glass, on which the lowest spheres rest; in the top view the caps of the top layer. A surface
/// point at distance `h` behind that plane (along the view axis)
///
/// - is blurred by a **depth of field**: its light is spread uniformly over a disk (circle of
///   confusion) of radius `aperture_na · h`, the lens's numerical aperture being the sine of
///   the half-angle of the cone of rays it accepts from a point (thin lens, small angles);
/// - receives light only along the directions that its neighbours leave open: the **diffuse
///   light** comes from a cone of half-angle `diffuse_cone_rad` about the view axis (a diffuser
///   in front of the glass), the **point light** from a lamp of angular radius
///   `lamp_radius_rad` in its direction; each direction (17 for the cone, 5 for the lamp) is
///   traced through the depth buffer from the surface point to the focus plane and is blocked by
///   any other sphere's surface in front of it (a sphere's own shading, `n·l`, stays in the
///   shading law), each weighted by `max(n·d, 0)`;
/// - gets less light by the **inverse-square law** of lights `light_distance_m` from the glass:
///   a factor `(L / (L + h))²`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Optics {
    /// Numerical aperture of the lens (sine of the half-angle of its cone of accepted rays);
    /// 0 is a pinhole, everything in focus.
    pub aperture_na: f64,
    /// Half-angle of the cone about the view axis from which the diffuse light comes, radians;
    /// 0 turns the diffuse light's shadowing off.
    pub diffuse_cone_rad: f64,
    /// Angular radius of the point light's lamp seen from the sample, radians (its directions
    /// are traced when `lamp_shadows` is set).
    pub lamp_radius_rad: f64,
    /// Distance of both lights from the glass, metres (inverse-square fall-off); infinity turns
    /// it off.
    pub light_distance_m: f64,
    /// Trace the neighbours' shadows under the diffuse light.
    pub diffuse_shadows: bool,
    /// Trace the neighbours' shadows of the point light's lamp.
    pub lamp_shadows: bool,
}

impl Optics {
    /// The idealised camera: everything in focus, no shadows, no fall-off (every visible surface
    /// lit as if it lay on the glass).
    pub const IDEAL: Optics = Optics {
        aperture_na: 0.0,
        diffuse_cone_rad: 0.0,
        lamp_radius_rad: 0.0,
        light_distance_m: f64::INFINITY,
        diffuse_shadows: false,
        lamp_shadows: false,
    };
}

impl Default for Optics {
    /// The experiment-like camera (docs/imaging.md gives the reasons): numerical aperture
    /// 0.005, diffuse light from a cone of 20° half-angle with the neighbours' shadows traced,
    /// the lamp 1.5° in angular radius and its shadows not traced, both lights 0.25 m from the
    /// glass.
    fn default() -> Self {
        Optics {
            aperture_na: 0.005,
            diffuse_cone_rad: 20f64.to_radians(),
            lamp_radius_rad: 1.5f64.to_radians(),
            light_distance_m: 0.25,
            diffuse_shadows: true,
            lamp_shadows: false,
        }
    }
}

/// Imperfections applied after shading, in this order: Gaussian blur, uneven illumination
/// (a multiplicative field), camera noise (additive Gaussian), quantisation to 8 bits.
/// All random parts come from one seeded xoshiro256++ stream, so equal seeds give equal bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imperfections {
    /// Standard deviation of the additive Gaussian noise, in units of full scale (1 = 255).
    pub noise_sigma: f64,
    /// Standard deviation of the Gaussian blur, pixels; 0 disables it.
    pub blur_sigma_px: f64,
    /// Depth of the illumination field: brightness varies between `1 − uneven` and 1 across the
    /// image (a linear gradient plus a vignette about a random centre).
    pub uneven: f64,
    /// Seed of the random stream.
    pub seed: u64,
}

impl Imperfections {
    /// No noise, no blur, even illumination.
    pub const NONE: Imperfections = Imperfections { noise_sigma: 0.0, blur_sigma_px: 0.0, uneven: 0.0, seed: 0 };
}

impl Default for Imperfections {
    /// The default, noisy rendering: noise σ = 0.03 of full scale (≈ 8 grey levels), blur
    /// σ = 1 px, illumination varying by 30 % across the image.
    fn default() -> Self {
        Imperfections { noise_sigma: 0.03, blur_sigma_px: 1.0, uneven: 0.3, seed: 1 }
    }
}

/// Everything the renderer needs besides the spheres and the camera.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RenderOptions {
    /// Light sources.
    pub illumination: Illumination,
    /// Lens and light geometry: depth of field, shadows, fall-off.
    pub optics: Optics,
    /// Blur, uneven illumination, noise and their seed.
    pub imperfections: Imperfections,
}

impl RenderOptions {
    /// Default lights and optics, no imperfections.
    pub fn clean() -> RenderOptions {
        RenderOptions { imperfections: Imperfections::NONE, ..RenderOptions::default() }
    }

    /// Default (noisy) options with the given seed.
    pub fn noisy(seed: u64) -> RenderOptions {
        RenderOptions { imperfections: Imperfections { seed, ..Imperfections::default() }, ..RenderOptions::default() }
    }

    /// The same options with the idealised camera ([`Optics::IDEAL`]).
    pub fn with_ideal_optics(self) -> RenderOptions {
        RenderOptions { optics: Optics::IDEAL, ..self }
    }

    fn check(&self) -> Result<()> {
        let p = &self.illumination.point;
        non_negative("tilt_rad", p.tilt_rad)?;
        positive("shininess", p.shininess)?;
        non_negative("spot_gain", p.spot_gain)?;
        let d = &self.illumination.diffuse;
        positive("diffuse exponent", d.exponent)?;
        let im = &self.imperfections;
        non_negative("noise_sigma", im.noise_sigma)?;
        non_negative("blur_sigma_px", im.blur_sigma_px)?;
        if im.blur_sigma_px > MAX_BLUR_SIGMA_PX {
            return Err(Error::InvalidParameter {
                field: "blur_sigma_px",
                value: im.blur_sigma_px,
                reason: "must be at most 20 px (MAX_BLUR_SIGMA_PX)",
            });
        }
        non_negative("uneven", im.uneven)?;
        let o = &self.optics;
        non_negative("aperture_na", o.aperture_na)?;
        non_negative("diffuse_cone_rad", o.diffuse_cone_rad)?;
        non_negative("lamp_radius_rad", o.lamp_radius_rad)?;
        if o.light_distance_m.is_nan() || o.light_distance_m <= 0.0 {
            return Err(Error::InvalidParameter {
                field: "light_distance_m",
                value: o.light_distance_m,
                reason: "must be > 0 (infinity turns the fall-off off)",
            });
        }
        for (field, value) in [("aperture_na", o.aperture_na), ("diffuse_cone_rad", o.diffuse_cone_rad)] {
            if value >= 1.0 {
                return Err(Error::InvalidParameter { field, value, reason: "must be below 1" });
            }
        }
        if im.uneven > 1.0 {
            return Err(Error::InvalidParameter { field: "uneven", value: im.uneven, reason: "must be at most 1" });
        }
        Ok(())
    }
}

/// The two images of one view and their ground truth.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The camera used.
    pub camera: Camera,
    /// Image under the point light source.
    pub point: GrayImage,
    /// Image under diffuse light.
    pub diffuse: GrayImage,
    /// Which sphere each pixel shows (identical for both images).
    pub ids: IdBuffer,
}

/// A sphere's disk in pixel coordinates.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Disk {
    pub(crate) col: f64,
    pub(crate) row: f64,
    pub(crate) radius_px: f64,
}

impl Disk {
    /// The sphere's unit surface normal (u right, v up, towards the camera) seen at the centre
    /// of pixel (`i`, `j`); 0 towards the camera outside the disk's rim.
    pub(crate) fn normal_at(&self, i: usize, j: usize) -> [f64; 3] {
        let nu = (i as f64 + 0.5 - self.col) / self.radius_px;
        let nv = -(j as f64 + 0.5 - self.row) / self.radius_px;
        [nu, nv, (1.0 - nu * nu - nv * nv).max(0.0).sqrt()]
    }
}

/// Result of the geometric pass: for every pixel the index of the visible sphere and the depth
/// of its surface (metres, towards the camera; −∞ for background).
#[derive(Default)]
pub(crate) struct Raster {
    pub(crate) index: Vec<u32>,
    pub(crate) depth: Vec<f64>,
    pub(crate) disks: Vec<Disk>,
    /// Per row: the columns `start..end` that some sphere's disk may cover (every pixel outside
    /// shows the background; `start ≥ end` for a row of background).
    pub(crate) spans: Vec<(u32, u32)>,
}

/// Checks spheres: finite, positive radii, unique ids, no reserved id.
pub(crate) fn check_spheres(spheres: &[Sphere]) -> Result<()> {
    let mut ids: Vec<u32> = Vec::with_capacity(spheres.len());
    for s in spheres {
        s.check()?;
        if s.id == NO_ID {
            return Err(Error::ReservedId { id: s.id });
        }
        ids.push(s.id);
    }
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(Error::DuplicateId { id: w[0] });
    }
    Ok(())
}

/// Side of the square tiles over which the rasteriser skips hidden spheres, pixels.
const TILE: usize = 8;

/// z-buffer pass: per sphere, loop over its bounding box, nearest sphere first, skipping the
/// tiles of [`TILE`] × [`TILE`] pixels in which the sphere cannot show: every pixel of the tile
/// already shows a surface, and the least depth ever written there lies in front of the sphere's
/// nearest point. The result is that of drawing every sphere in the given order (a tie in depth
/// goes to the sphere listed first): which tiles are skipped changes the work, not the pixels.
pub(crate) fn rasterise(spheres: &[Sphere], camera: &Camera) -> Raster {
    let mut raster = Raster::default();
    rasterise_into(spheres, camera, &mut raster);
    raster
}

/// [`rasterise`] into the buffers of `raster` (reused from frame to frame: of a frame of the
/// same size only the previous frame's spans are cleared).
pub(crate) fn rasterise_into(spheres: &[Sphere], camera: &Camera, raster: &mut Raster) {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let Raster { index, depth, disks, spans } = raster;
    if index.len() == w * h && spans.len() == h {
        for (j, &(a, b)) in spans.iter().enumerate().filter(|(_, (a, b))| a < b) {
            let row = j * w + a as usize..j * w + b as usize;
            index[row.clone()].fill(NO_ID);
            depth[row].fill(f64::NEG_INFINITY);
        }
    } else {
        index.clear();
        index.resize(w * h, NO_ID);
        depth.clear();
        depth.resize(w * h, f64::NEG_INFINITY);
    }
    spans.clear();
    spans.resize(h, (u32::MAX, 0));
    disks.clear();
    let s = camera.px_per_metre;
    let mut order: Vec<(f64, u32)> = Vec::with_capacity(spheres.len());
    let mut centre_depth = Vec::with_capacity(spheres.len());
    for (k, sphere) in spheres.iter().enumerate() {
        let [col, row, d_c] = camera.project(sphere.center);
        disks.push(Disk { col, row, radius_px: sphere.radius * s });
        centre_depth.push(d_c);
        order.push((d_c + sphere.radius, k as u32));
    }
    // nearest point first (ties by index): the tiles fill with near surfaces early
    order.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let (tw, th) = (w.div_ceil(TILE), h.div_ceil(TILE));
    // per tile: pixels still showing background, and the least depth written into it
    let mut empty: Vec<u32> =
        (0..tw * th).map(|t| (TILE.min(w - (t % tw) * TILE) * TILE.min(h - (t / tw) * TILE)) as u32).collect();
    let mut least = vec![f64::INFINITY; tw * th];
    let inv_s2 = 1.0 / (s * s);
    for &(front, k) in &order {
        let sphere = &spheres[k as usize];
        let Disk { col, row, radius_px: r } = disks[k as usize];
        let d_c = centre_depth[k as usize];
        // pixels whose centre (i + ½) lies in [col − r, col + r]
        let i0 = (col - r - 0.5).ceil().max(0.0);
        let i1 = (col + r - 0.5).floor().min(w as f64 - 1.0);
        let j0 = (row - r - 0.5).ceil().max(0.0);
        let j1 = (row + r - 0.5).floor().min(h as f64 - 1.0);
        if i0 > i1 || j0 > j1 {
            continue;
        }
        let (i0, i1, j0, j1) = (i0 as usize, i1 as usize, j0 as usize, j1 as usize);
        for span in &mut spans[j0..=j1] {
            *span = (span.0.min(i0 as u32), span.1.max(i1 as u32 + 1));
        }
        let r2 = r * r;
        let r_m2 = sphere.radius * sphere.radius;
        for tj in j0 / TILE..=j1 / TILE {
            for ti in i0 / TILE..=i1 / TILE {
                let t = tj * tw + ti;
                if empty[t] == 0 && front < least[t] {
                    continue;
                }
                let (ia, ib) = (i0.max(ti * TILE), i1.min(ti * TILE + TILE - 1));
                let (mut filled, mut nearest_written) = (0u32, least[t]);
                for j in j0.max(tj * TILE)..=j1.min(tj * TILE + TILE - 1) {
                    let dy = j as f64 + 0.5 - row;
                    let dy2 = dy * dy;
                    let base = j * w;
                    // without branches (the disk's rim and the surfaces in front cut each row
                    // unpredictably): every pixel's test computed, the winner selected
                    for ((d, q), i) in
                        depth[base + ia..=base + ib].iter_mut().zip(&mut index[base + ia..=base + ib]).zip(ia..)
                    {
                        let dx = i as f64 + 0.5 - col;
                        let rho2 = dx * dx + dy2;
                        let z = d_c + (r_m2 - rho2 * inv_s2).max(0.0).sqrt();
                        // inside the disk, not behind a surface in front of the sphere's
                        // nearest point, and in front of what the pixel shows (ties to the
                        // sphere listed first)
                        let wins = rho2 <= r2 && *d <= front && (z > *d || (z == *d && k < *q));
                        filled += u32::from(wins && *q == NO_ID);
                        nearest_written = nearest_written.min(if wins { z } else { f64::INFINITY });
                        *d = if wins { z } else { *d };
                        *q = if wins { k } else { *q };
                    }
                }
                empty[t] -= filled;
                least[t] = nearest_written;
            }
        }
    }
}

/// The focus plane's depth: the depth that [`FOCUS_NEAREST_FRACTION`] of the pixels showing a
/// sphere reach or exceed (−∞ for an empty image).
pub(crate) fn focus_depth(depth: &[f64]) -> f64 {
    let mut d: Vec<f64> = depth.iter().copied().filter(|z| z.is_finite()).collect();
    if d.is_empty() {
        return f64::NEG_INFINITY;
    }
    let k = ((1.0 - FOCUS_NEAREST_FRACTION) * (d.len() - 1) as f64).round() as usize;
    let (_, z, _) = d.select_nth_unstable_by(k, f64::total_cmp);
    *z
}

/// Largest blur σ the renderer accepts, pixels: a blur wider than a sphere's disk (20 px at the
/// default scale) shows nothing that could be counted, and its kernel's cost grows with σ.
pub const MAX_BLUR_SIGMA_PX: f64 = 20.0;

/// Largest sphere radius the renderer accepts, in multiples of the image's larger side: a
/// sphere that covers the view many times over is a unit mistake (millimetres given as metres),
/// and the loops over its disk would run over an area without bound.
pub const MAX_RADIUS_IMAGE_SIZES: f64 = 4.0;

/// The lens is focused on the depth that this fraction of the surface shown reaches: the
/// nearest 5 % of the pixels that show a sphere. In the bottom view that is the glass (the caps
/// of the spheres resting on it); in the top view the caps of the top layer, whatever a few
/// spheres still in the air show; for an isolated sphere its cap (within 0.025 R of the apex).
pub const FOCUS_NEAREST_FRACTION: f64 = 0.05;

/// Directions (view coordinates, unit, depth component > 0) and weights sampling a cone of
/// half-angle `half_angle` about `axis`: the axis itself and rings at equal-area angles.
fn cone_directions(axis: [f64; 3], half_angle: f64, rings: usize, per_ring: usize) -> Vec<[f64; 3]> {
    let a = normalise(axis);
    // an orthonormal pair perpendicular to the axis
    let helper = if a[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let e1 = normalise(cross(a, helper));
    let e2 = cross(a, e1);
    let mut out = vec![a];
    if half_angle <= 0.0 {
        return out;
    }
    for k in 0..rings {
        let theta = half_angle * ((k as f64 + 0.5) / rings as f64).sqrt();
        let (st, ct) = theta.sin_cos();
        for m in 0..per_ring {
            // rings staggered by half a step so that no azimuth repeats
            let phi = std::f64::consts::TAU * (m as f64 + 0.5 * (k % 2) as f64) / per_ring as f64;
            let (sp, cp) = phi.sin_cos();
            out.push(normalise([
                ct * a[0] + st * (cp * e1[0] + sp * e2[0]),
                ct * a[1] + st * (cp * e1[1] + sp * e2[1]),
                ct * a[2] + st * (cp * e1[2] + sp * e2[2]),
            ]));
        }
    }
    out
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Whether the ray from the surface of pixel `(i, j)` (depth `z`, sphere `own`) in direction `d`
/// (view coordinates) reaches the focus plane `z_ref` without passing behind another sphere's
/// surface in the depth buffer. Marched in steps of one pixel sideways; a ray that leaves the
/// image is free.
#[allow(clippy::too_many_arguments)]
fn ray_is_free(
    raster: &Raster,
    w: usize,
    h: usize,
    s: f64,
    (i, j): (usize, usize),
    z: f64,
    z_ref: f64,
    d: [f64; 3],
) -> bool {
    let lateral = d[0].hypot(d[1]);
    if lateral < 1e-12 || d[2] <= 0.0 {
        return true;
    }
    // per pixel of sideways travel: depth gained (metres) and the step in columns and rows
    let dz = d[2] / (lateral * s);
    let (di, dj) = (d[0] / lateral, -d[1] / lateral);
    let own = raster.index[j * w + i];
    let (x0, y0) = (i as f64 + 0.5, j as f64 + 0.5);
    let mut k = 1.0;
    loop {
        let zr = z + k * dz;
        if zr >= z_ref {
            return true;
        }
        let (x, y) = (x0 + k * di, y0 + k * dj);
        if x < 0.0 || y < 0.0 || x >= w as f64 || y >= h as f64 {
            return true;
        }
        let q = y as usize * w + x as usize;
        if raster.index[q] != own && raster.depth[q] > zr {
            return false;
        }
        k += 1.0;
    }
}

/// Fraction of the weights `max(n·d, 0)` of `dirs` whose rays are free (1 if no direction
/// faces the surface).
fn lit_fraction(
    raster: &Raster,
    (w, h, s): (usize, usize, f64),
    px: (usize, usize),
    (z, z_ref): (f64, f64),
    n: [f64; 3],
    dirs: &[[f64; 3]],
) -> f64 {
    let (mut total, mut free) = (0.0, 0.0);
    for d in dirs {
        let wgt = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]).max(0.0) + 1e-6;
        total += wgt;
        if ray_is_free(raster, w, h, s, px, z, z_ref, *d) {
            free += wgt;
        }
    }
    if total > 0.0 { free / total } else { 1.0 }
}

/// Circles of confusion up to this radius (pixels) are spread pixel by pixel; wider ones (a
/// sphere far in front of the rest: the focus on it, the rest far behind) row by row, at a cost
/// that grows with the radius instead of its square.
const DEFOCUS_DIRECT_MAX_RADIUS_PX: f32 = 16.0;

/// Depth of field: every pixel's value spread uniformly over its circle of confusion (radius
/// `radius_px[k]`, at least the pixel itself, at most the image's width plus its height, which
/// covers the image from anywhere), normalised by the weights received.
fn defocus(values: &[f32], radius_px: &[f32], w: usize, h: usize) -> Vec<f32> {
    let mut sum = vec![0.0f32; w * h];
    let mut weight = vec![0.0f32; w * h];
    // the wide circles' row spans, as differences along each row (w + 1 per row)
    let mut span_sum: Vec<f32> = Vec::new();
    let mut span_weight: Vec<f32> = Vec::new();
    let widest = (w + h) as f32;
    for j in 0..h {
        for i in 0..w {
            let k = j * w + i;
            let r = radius_px[k].min(widest);
            if r < 0.5 {
                sum[k] += values[k];
                weight[k] += 1.0;
                continue;
            }
            let ri = r.ceil() as i64;
            let r2 = r * r;
            let a = 1.0 / (std::f32::consts::PI * r2).max(1.0);
            let v = values[k] * a;
            if r > DEFOCUS_DIRECT_MAX_RADIUS_PX {
                if span_sum.is_empty() {
                    span_sum = vec![0.0; (w + 1) * h];
                    span_weight = vec![0.0; (w + 1) * h];
                }
                for dj in -ri..=ri {
                    let y = j as i64 + dj;
                    if y < 0 || y >= h as i64 {
                        continue;
                    }
                    // the half width of the row: the largest di with di² + dj² <= r² (as below)
                    let inside = |di: i64| ((di * di + dj * dj) as f32) <= r2;
                    if !inside(0) {
                        continue;
                    }
                    let mut hw = (r2 - (dj * dj) as f32).max(0.0).sqrt() as i64;
                    while inside(hw + 1) {
                        hw += 1;
                    }
                    while !inside(hw) {
                        hw -= 1;
                    }
                    let x0 = (i as i64 - hw).max(0) as usize;
                    let x1 = (i as i64 + hw).min(w as i64 - 1) as usize;
                    let row = y as usize * (w + 1);
                    span_sum[row + x0] += v;
                    span_sum[row + x1 + 1] -= v;
                    span_weight[row + x0] += a;
                    span_weight[row + x1 + 1] -= a;
                }
                continue;
            }
            for dj in -ri..=ri {
                let y = j as i64 + dj;
                if y < 0 || y >= h as i64 {
                    continue;
                }
                for di in -ri..=ri {
                    let x = i as i64 + di;
                    if x >= 0 && x < w as i64 && (di * di + dj * dj) as f32 <= r2 {
                        let q = y as usize * w + x as usize;
                        sum[q] += v;
                        weight[q] += a;
                    }
                }
            }
        }
    }
    if !span_sum.is_empty() {
        for j in 0..h {
            let (mut s_run, mut w_run) = (0.0f32, 0.0f32);
            for i in 0..w {
                s_run += span_sum[j * (w + 1) + i];
                w_run += span_weight[j * (w + 1) + i];
                sum[j * w + i] += s_run;
                weight[j * w + i] += w_run;
            }
        }
    }
    sum.iter().zip(&weight).map(|(s, w)| if *w > 0.0 { s / w } else { 0.0 }).collect()
}

/// Renders the point-light image, the diffuse image and the id buffer of `spheres` seen by
/// `camera`.
pub fn render(spheres: &[Sphere], camera: &Camera, options: &RenderOptions) -> Result<Rendered> {
    check_spheres(spheres)?;
    let limit = MAX_RADIUS_IMAGE_SIZES * f64::from(camera.width.max(camera.height));
    if let Some(s) = spheres.iter().find(|s| {
        let r = s.radius * camera.px_per_metre;
        r > limit || r.is_nan()
    }) {
        return Err(Error::InvalidParameter {
            field: "sphere radius in pixels",
            value: s.radius * camera.px_per_metre,
            reason: "must be at most 4 times the image's larger side (MAX_RADIUS_IMAGE_SIZES)",
        });
    }
    options.check()?;
    let raster = rasterise(spheres, camera);
    let (w, h) = (camera.width as usize, camera.height as usize);
    let p = &options.illumination.point;
    let dl = &options.illumination.diffuse;
    // light direction in view coordinates (u right, v up, depth towards the camera)
    let l = p.direction();
    let hv = p.half_vector();
    let o = &options.optics;
    let s = camera.px_per_metre;
    let z_ref = focus_depth(&raster.depth);
    let diffuse_dirs = cone_directions([0.0, 0.0, 1.0], o.diffuse_cone_rad, 2, 8);
    let lamp_dirs = cone_directions(l, o.lamp_radius_rad, 1, 4);
    let mut point = vec![p.background as f32; w * h];
    let mut diffuse = vec![dl.background as f32; w * h];
    let mut ids = vec![NO_ID; w * h];
    let mut light = vec![1.0f32; w * h];
    let mut coc = vec![0.0f32; w * h];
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
            let n_l = (nu * l[0] + nv * l[1] + nd * l[2]).max(0.0);
            let n_h = (nu * hv[0] + nv * hv[1] + nd * hv[2]).max(0.0);
            let z = raster.depth[px];
            let behind = (z_ref - z).max(0.0);
            let falloff = if o.light_distance_m.is_finite() {
                (o.light_distance_m / (o.light_distance_m + behind)).powi(2)
            } else {
                1.0
            };
            let n = [nu, nv, nd];
            let geo = (w, h, s);
            let traced = |on: bool, dirs: &[[f64; 3]]| {
                if on && behind > 0.0 { lit_fraction(&raster, geo, (i, j), (z, z_ref), n, dirs) } else { 1.0 }
            };
            let lit_point = traced(o.lamp_shadows, &lamp_dirs);
            let lit_diffuse = traced(o.diffuse_shadows, &diffuse_dirs);
            let gp = falloff * lit_point;
            light[px] = gp as f32;
            point[px] = (gp * (p.ambient + p.diffuse_gain * n_l + p.spot_gain * n_h.powf(p.shininess))) as f32;
            diffuse[px] = (falloff * lit_diffuse * (dl.ambient + dl.gain * nd.powf(dl.exponent))) as f32;
            coc[px] = (o.aperture_na * behind * s) as f32;
        }
    }
    if o.aperture_na > 0.0 {
        point = defocus(&point, &coc, w, h);
        diffuse = defocus(&diffuse, &coc, w, h);
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(options.imperfections.seed);
    let mut rng_diffuse = rng.clone();
    rng_diffuse.jump();
    let point = finish(point, camera, &options.imperfections, &mut rng);
    let diffuse = finish(diffuse, camera, &options.imperfections, &mut rng_diffuse);
    Ok(Rendered {
        camera: *camera,
        point,
        diffuse,
        ids: IdBuffer { width: camera.width, height: camera.height, ids, light },
    })
}

fn normalise(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

/// Blur, uneven illumination, noise, quantisation.
pub(crate) fn finish(values: Vec<f32>, camera: &Camera, im: &Imperfections, rng: &mut Xoshiro256PlusPlus) -> GrayImage {
    let (w, h) = (camera.width, camera.height);
    let values = if im.blur_sigma_px > 0.0 {
        gaussian_blur(&values, w as usize, h as usize, im.blur_sigma_px as f32)
    } else {
        values
    };
    // illumination field parameters are drawn even when unused, so that the noise stream does not
    // depend on whether `uneven` is zero
    let angle: f64 = rng.random::<f64>() * std::f64::consts::TAU;
    let c = [rng.random::<f64>() * w as f64, rng.random::<f64>() * h as f64];
    let mix: f64 = rng.random::<f64>();
    let (gu, gv) = (angle.cos(), angle.sin());
    let diag = ((w as f64).powi(2) + (h as f64).powi(2)).sqrt().max(1.0);
    let mut out = Vec::with_capacity(values.len());
    for (k, &px) in values.iter().enumerate() {
        let mut v = px as f64;
        if im.uneven > 0.0 {
            let x = (k % w as usize) as f64 + 0.5;
            let y = (k / w as usize) as f64 + 0.5;
            // linear part in [0, 1] along a random direction, vignette part in [0, 1]
            let lin = 0.5 + ((x - 0.5 * w as f64) * gu + (y - 0.5 * h as f64) * gv) / diag;
            let rad = ((x - c[0]).powi(2) + (y - c[1]).powi(2)) / (diag * diag);
            let g = (mix * lin + (1.0 - mix) * rad).clamp(0.0, 1.0);
            v *= 1.0 - im.uneven * g;
        }
        if im.noise_sigma > 0.0 {
            let z: f64 = StandardNormal.sample(&mut *rng);
            v += im.noise_sigma * z;
        }
        // to the nearest grey level (half up; non-negative after the clamp)
        out.push(((v * 255.0).clamp(0.0, 255.0) + 0.5) as u8);
    }
    GrayImage::from_raw(w, h, out).expect("buffer has w*h values")
}

/// imageproc's Gaussian kernel for σ (`imageproc::filter::gaussian_blur_f32`): radius ⌈2σ⌉,
/// normalised to unit sum, computed the same way.
fn gaussian_kernel(sigma: f32) -> Vec<f32> {
    let radius = (2.0 * sigma).ceil() as usize;
    let pdf =
        |x: f32| (sigma * (2.0 * std::f32::consts::PI).sqrt()).recip() * (-x.powi(2) / (2.0 * sigma.powi(2))).exp();
    let mut k = vec![0.0f32; 2 * radius + 1];
    for i in 0..=radius {
        let v = pdf(i as f32);
        k[radius + i] = v;
        k[radius - i] = v;
    }
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|x| *x /= sum);
    k
}

/// A Gaussian blur of σ px of a `w` × `h` image whose light lies in rows `row0 ..` (`band`,
/// row-major, whole rows; every other row dark), added into `out` (the whole image): the values
/// of `imageproc::filter::gaussian_blur_f32` (its kernel, its edge rule, pixels beyond the edge
/// taken as the edge pixel, its sums in its order: the same bits), but dark rows are skipped
/// (adding their zeros changes no sum) and the vertical pass runs along rows so that it
/// vectorises. The movie's layers of defocus light only part of the frame each.
pub(crate) fn gaussian_blur_band_add(band: &[f32], row0: usize, w: usize, h: usize, sigma: f32, out: &mut [f32]) {
    let n = band.len() / w;
    debug_assert!(band.len() == n * w && row0 + n <= h && out.len() == w * h && sigma > 0.0);
    if n == 0 {
        return;
    }
    let kernel = gaussian_kernel(sigma);
    let half = kernel.len() / 2;
    let lit: Vec<bool> = band.chunks_exact(w).map(|row| row.iter().any(|&v| v != 0.0)).collect();
    // horizontal pass, lit rows only (a dark row stays dark)
    let mut tmp = vec![0.0f32; n * w];
    let mut row_taps: Vec<&[f32]> = vec![&[]; kernel.len()];
    for (j, row) in band.chunks_exact(w).enumerate() {
        if !lit[j] {
            continue;
        }
        let dst = &mut tmp[j * w..(j + 1) * w];
        // the interior along the row (each pixel's sum in the kernel's order)
        if w > 2 * half {
            let m = w - 2 * half;
            for (k, tap) in row_taps.iter_mut().enumerate() {
                *tap = &row[k..k + m];
            }
            convolve(&row_taps, &kernel, &mut dst[half..w - half]);
        }
        for i in (0..w).filter(|&i| i < half || i + half >= w) {
            let mut acc = 0.0f32;
            for (k, &kv) in kernel.iter().enumerate() {
                let x = (i + k).saturating_sub(half).min(w - 1);
                acc += row[x] * kv;
            }
            dst[i] = acc;
        }
    }
    // vertical pass: output row j from rows j - half ..= j + half (clamped to the image)
    let lit_row = |y: usize| y >= row0 && y < row0 + n && lit[y - row0];
    let mut acc = vec![0.0f32; w];
    let dark = vec![0.0f32; w];
    let mut column_taps: Vec<&[f32]> = vec![&[]; kernel.len()];
    for j in row0.saturating_sub(half)..(row0 + n + half).min(h) {
        let (lo, hi) = (j.saturating_sub(half), (j + half).min(h - 1));
        if !(lo..=hi).any(lit_row) {
            continue;
        }
        // a dark row adds zeros, which change no sum
        for (k, tap) in column_taps.iter_mut().enumerate() {
            let y = (j + k).saturating_sub(half).min(h - 1);
            *tap = if lit_row(y) { &tmp[(y - row0) * w..(y - row0 + 1) * w] } else { &dark };
        }
        convolve(&column_taps, &kernel, &mut acc);
        for (o, a) in out[j * w..(j + 1) * w].iter_mut().zip(&acc) {
            *o += a;
        }
    }
}

/// `out[x] = Σ_k kernel[k] · taps[k][x]`, summed from zero in the kernel's order (`taps`: one
/// slice per tap, each at least as long as `out`). Kernels of 3 to 9 taps (σ up to 4 px) are
/// unrolled, so that the loop over `out` vectorises with each sum kept in a register; longer
/// ones are added tap by tap: the same sums in the same order, the same bits.
fn convolve(taps: &[&[f32]], kernel: &[f32], out: &mut [f32]) {
    match kernel.len() {
        3 => convolve_n::<3>(taps, kernel, out),
        5 => convolve_n::<5>(taps, kernel, out),
        7 => convolve_n::<7>(taps, kernel, out),
        9 => convolve_n::<9>(taps, kernel, out),
        _ => {
            out.iter_mut().for_each(|o| *o = 0.0);
            for (tap, &kv) in taps.iter().zip(kernel) {
                for (o, &v) in out.iter_mut().zip(tap.iter()) {
                    *o += v * kv;
                }
            }
        }
    }
}

/// [`convolve`] for a kernel of `N` taps, unrolled so that the loop over `out` vectorises.
#[inline(always)]
fn convolve_n<const N: usize>(taps: &[&[f32]], kernel: &[f32], out: &mut [f32]) {
    let n = out.len();
    let k: [f32; N] = kernel.try_into().expect("a kernel of N taps");
    let taps: [&[f32]; N] = std::array::from_fn(|t| &taps[t][..n]);
    for (x, o) in out.iter_mut().enumerate() {
        let mut a = 0.0f32;
        for t in 0..N {
            a += taps[t][x] * k[t];
        }
        *o = a;
    }
}

/// [`gaussian_blur_band_add`] of a whole image into a new image.
pub(crate) fn gaussian_blur(values: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let mut out = vec![0.0f32; w * h];
    gaussian_blur_band_add(values, 0, w, h, sigma, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{ImageBuffer, Luma};

    /// The depth of field pixel by pixel, for every radius: what [`defocus`] computes.
    fn defocus_by_pixel(values: &[f32], radius_px: &[f32], w: usize, h: usize) -> Vec<f32> {
        let mut sum = vec![0.0f32; w * h];
        let mut weight = vec![0.0f32; w * h];
        for j in 0..h {
            for i in 0..w {
                let k = j * w + i;
                let r = radius_px[k];
                if r < 0.5 {
                    sum[k] += values[k];
                    weight[k] += 1.0;
                    continue;
                }
                let (ri, r2) = (r.ceil() as i64, r * r);
                let a = 1.0 / (std::f32::consts::PI * r2).max(1.0);
                for dj in -ri..=ri {
                    for di in -ri..=ri {
                        let (x, y) = (i as i64 + di, j as i64 + dj);
                        if x >= 0 && y >= 0 && x < w as i64 && y < h as i64 && (di * di + dj * dj) as f32 <= r2 {
                            sum[y as usize * w + x as usize] += values[k] * a;
                            weight[y as usize * w + x as usize] += a;
                        }
                    }
                }
            }
        }
        sum.iter().zip(&weight).map(|(s, w)| if *w > 0.0 { s / w } else { 0.0 }).collect()
    }

    #[test]
    fn wide_circles_of_confusion_spread_as_pixel_by_pixel_and_the_widest_cover_the_image() {
        let (w, h) = (40, 30);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let values: Vec<f32> = (0..w * h).map(|_| rng.random::<f32>()).collect();
        // radii on both sides of the row-by-row threshold, and fractional ones
        let radius: Vec<f32> = (0..w * h).map(|_| 45.0 * rng.random::<f32>()).collect();
        let (fast, slow) = (defocus(&values, &radius, w, h), defocus_by_pixel(&values, &radius, w, h));
        let worst = fast.iter().zip(&slow).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "largest difference {worst}");
        // a circle of confusion of 1e30 px (a sphere 1000 m above the bed, in focus) covers the
        // image from every pixel: every pixel shows the mean, at once
        let mean = values.iter().sum::<f32>() / values.len() as f32;
        let out = defocus(&values, &vec![1e30; w * h], w, h);
        assert!(out.iter().all(|v| (v - mean).abs() < 1e-4), "{:?} against {mean}", &out[..4]);
    }

    #[test]
    fn rasterise_covers_the_pixels_whose_centre_lies_in_a_disk() {
        // spheres partly beyond every edge of a 30 × 20 px view and inside it; every pixel
        // against the brute-force test over all spheres (centre within r, nearest surface)
        let camera = Camera::side(crate::geometry::Container { lx: 0.003, ly: 0.003 }, [0.0, 0.002], 10_000.0).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let spheres: Vec<Sphere> = (0..40)
            .map(|id| {
                let r = 2e-5 + 4e-4 * rng.random::<f64>();
                let c = [
                    -5e-4 + 4e-3 * rng.random::<f64>(),
                    r + 1e-3 * rng.random::<f64>(),
                    -5e-4 + 3e-3 * rng.random::<f64>(),
                ];
                Sphere { center: c, radius: r, id }
            })
            .collect();
        let raster = rasterise(&spheres, &camera);
        let (w, h) = (camera.width as usize, camera.height as usize);
        for j in 0..h {
            for i in 0..w {
                let mut best = (f64::NEG_INFINITY, NO_ID);
                for (k, sp) in spheres.iter().enumerate() {
                    let [col, row, d_c] = camera.project(sp.center);
                    let r = sp.radius * camera.px_per_metre;
                    let rho2 = (i as f64 + 0.5 - col).powi(2) + (j as f64 + 0.5 - row).powi(2);
                    if rho2 <= r * r {
                        let z = d_c + (sp.radius * sp.radius - rho2 / camera.px_per_metre.powi(2)).max(0.0).sqrt();
                        if z > best.0 {
                            best = (z, k as u32);
                        }
                    }
                }
                assert_eq!(raster.index[j * w + i], best.1, "pixel ({i}, {j})");
            }
        }
        assert!(raster.index.iter().any(|&k| k != NO_ID) && raster.index.contains(&NO_ID));
    }

    #[test]
    fn hidden_spheres_do_not_show_and_ties_go_to_the_sphere_listed_first() {
        // a 20 × 20 px view nearly filled by two overlapping rows of large spheres at the wall, small
        // spheres behind them (culled tile by tile), one in a gap between them; two equal
        // spheres listed in either order
        let camera = Camera::side(crate::geometry::Container { lx: 0.002, ly: 0.002 }, [0.0, 0.002], 10_000.0).unwrap();
        let mut spheres = Vec::new();
        for (n, (x, z)) in [(0.0005, 0.0005), (0.0015, 0.0005), (0.0005, 0.0015), (0.0015, 0.0015)].iter().enumerate() {
            spheres.push(Sphere { center: [*x, 0.0006, *z], radius: 0.0006, id: n as u32 });
        }
        for (n, (x, z)) in [(0.0005, 0.0005), (0.0015, 0.0012), (0.001, 0.001)].iter().enumerate() {
            spheres.push(Sphere { center: [*x, 0.003, *z], radius: 0.0002, id: 10 + n as u32 });
        }
        let raster = rasterise(&spheres, &camera);
        let shown = |k: u32| raster.index.contains(&k);
        assert!(shown(0) && shown(1) && shown(2) && shown(3));
        assert!(!shown(4) && !shown(5), "behind the large ones");
        assert!(shown(6), "in the gap between the four large ones");
        let twin = Sphere { center: [0.001, 0.0005, 0.001], radius: 0.0003, id: 20 };
        for (a, b) in [(20, 21), (21, 20)] {
            let pair = [Sphere { id: a, ..twin }, Sphere { id: b, ..twin }];
            let r = rasterise(&pair, &camera);
            assert_eq!(r.index[10 * 20 + 10], 0, "the first listed");
            assert!(!r.index.contains(&1));
        }
    }

    #[test]
    fn band_blur_gives_imageprocs_bits() {
        // random light in a band of rows and a few isolated pixels, dark rows elsewhere; image
        // sides both above and below the kernel's length
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        for &(w, h) in &[(40usize, 30usize), (5, 7), (1, 9)] {
            let mut v = vec![0.0f32; w * h];
            for j in h / 3..h / 2 + 1 {
                for i in 0..w {
                    v[j * w + i] = rng.random::<f32>();
                }
            }
            v[w * h - 1] = 0.7;
            for &sigma in &[0.35f32, 0.7, 1.0, 1.41, 3.0] {
                let img: ImageBuffer<Luma<f32>, Vec<f32>> =
                    ImageBuffer::from_raw(w as u32, h as u32, v.clone()).unwrap();
                let reference = imageproc::filter::gaussian_blur_f32(&img, sigma).into_raw();
                let ours = gaussian_blur(&v, w, h, sigma);
                assert!(reference.iter().zip(&ours).all(|(a, b)| a.to_bits() == b.to_bits()), "{w}x{h} σ {sigma}");
                // the band alone, added to an image that holds light already
                let (lo, hi) = (h / 3, h / 2 + 1);
                let mut band_only = vec![0.0f32; w * h];
                band_only[lo * w..hi * w].copy_from_slice(&v[lo * w..hi * w]);
                let full = gaussian_blur(&band_only, w, h, sigma);
                let mut out = vec![1.0f32; w * h];
                gaussian_blur_band_add(&v[lo * w..hi * w], lo, w, h, sigma, &mut out);
                assert!(full.iter().zip(&out).all(|(a, b)| (1.0 + a).to_bits() == b.to_bits()), "{w}x{h} σ {sigma}");
            }
        }
    }
}
