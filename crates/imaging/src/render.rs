//! The z-buffer rasteriser of sphere disks, the two illuminations, and the seeded imperfections
//! (blur, uneven illumination, camera noise).
//!
//! Rasterisation loops over the spheres and, for each, over the pixels of its bounding box, so the
//! cost is the total disk area (times the overdraw), never pixels × spheres. A pixel whose centre
//! lies inside a sphere's projected disk sees the sphere's surface at depth `d_c + √(R² − ρ²)`;
//! the nearest surface wins. Shading is a second pass that reads the winning sphere's normal.

use image::{GrayImage, ImageBuffer, Luma};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::error::{Error, Result, non_negative, positive};
use crate::geometry::{Camera, Sphere};

/// Id-buffer value of pixels that show no sphere.
pub const NO_ID: u32 = u32::MAX;

/// Which sphere every pixel shows (the ground truth of an image), row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IdBuffer {
    width: u32,
    height: u32,
    ids: Vec<u32>,
}

impl IdBuffer {
    /// An id buffer of the given size showing only background.
    pub fn new(width: u32, height: u32) -> IdBuffer {
        IdBuffer { width, height, ids: vec![NO_ID; width as usize * height as usize] }
    }

    /// Builds an id buffer from row-major ids; `None` if the length does not match.
    pub fn from_vec(width: u32, height: u32, ids: Vec<u32>) -> Option<IdBuffer> {
        (ids.len() == width as usize * height as usize).then_some(IdBuffer { width, height, ids })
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
    /// Blur, uneven illumination, noise and their seed.
    pub imperfections: Imperfections,
}

impl RenderOptions {
    /// Default lights, no imperfections.
    pub fn clean() -> RenderOptions {
        RenderOptions { illumination: Illumination::default(), imperfections: Imperfections::NONE }
    }

    /// Default (noisy) options with the given seed.
    pub fn noisy(seed: u64) -> RenderOptions {
        RenderOptions {
            illumination: Illumination::default(),
            imperfections: Imperfections { seed, ..Imperfections::default() },
        }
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
        non_negative("uneven", im.uneven)?;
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
struct Disk {
    col: f64,
    row: f64,
    radius_px: f64,
}

/// Result of the geometric pass: for every pixel the index of the visible sphere.
struct Raster {
    index: Vec<u32>,
    disks: Vec<Disk>,
}

/// Checks spheres: finite, positive radii, unique ids, no reserved id.
fn check_spheres(spheres: &[Sphere]) -> Result<()> {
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

/// z-buffer pass: per sphere, loop over its bounding box.
fn rasterise(spheres: &[Sphere], camera: &Camera) -> Raster {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut index = vec![NO_ID; w * h];
    let mut depth = vec![f64::NEG_INFINITY; w * h];
    let s = camera.px_per_metre;
    let mut disks = Vec::with_capacity(spheres.len());
    for (k, sphere) in spheres.iter().enumerate() {
        let [col, row, d_c] = camera.project(sphere.center);
        let r = sphere.radius * s;
        disks.push(Disk { col, row, radius_px: r });
        // pixels whose centre (i + ½) lies in [col − r, col + r]
        let i0 = (col - r - 0.5).ceil().max(0.0);
        let i1 = (col + r - 0.5).floor().min(w as f64 - 1.0);
        let j0 = (row - r - 0.5).ceil().max(0.0);
        let j1 = (row + r - 0.5).floor().min(h as f64 - 1.0);
        if i0 > i1 || j0 > j1 {
            continue;
        }
        let r2 = r * r;
        let inv_s2 = 1.0 / (s * s);
        let r_m2 = sphere.radius * sphere.radius;
        for j in j0 as usize..=j1 as usize {
            let dy = j as f64 + 0.5 - row;
            let base = j * w;
            for i in i0 as usize..=i1 as usize {
                let dx = i as f64 + 0.5 - col;
                let rho2 = dx * dx + dy * dy;
                if rho2 > r2 {
                    continue;
                }
                let z = d_c + (r_m2 - rho2 * inv_s2).max(0.0).sqrt();
                if z > depth[base + i] {
                    depth[base + i] = z;
                    index[base + i] = k as u32;
                }
            }
        }
    }
    Raster { index, disks }
}

/// Renders the point-light image, the diffuse image and the id buffer of `spheres` seen by
/// `camera`.
pub fn render(spheres: &[Sphere], camera: &Camera, options: &RenderOptions) -> Result<Rendered> {
    check_spheres(spheres)?;
    options.check()?;
    let raster = rasterise(spheres, camera);
    let (w, h) = (camera.width as usize, camera.height as usize);
    let p = &options.illumination.point;
    let dl = &options.illumination.diffuse;
    // light direction in view coordinates (u right, v up, depth towards the camera)
    let l = p.direction();
    let hv = p.half_vector();
    let mut point = vec![p.background as f32; w * h];
    let mut diffuse = vec![dl.background as f32; w * h];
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
            let nu = (i as f64 + 0.5 - disk.col) / disk.radius_px;
            let nv = -(j as f64 + 0.5 - disk.row) / disk.radius_px;
            let nd = (1.0 - nu * nu - nv * nv).max(0.0).sqrt();
            let n_l = (nu * l[0] + nv * l[1] + nd * l[2]).max(0.0);
            let n_h = (nu * hv[0] + nv * hv[1] + nd * hv[2]).max(0.0);
            point[px] = (p.ambient + p.diffuse_gain * n_l + p.spot_gain * n_h.powf(p.shininess)) as f32;
            diffuse[px] = (dl.ambient + dl.gain * nd.powf(dl.exponent)) as f32;
        }
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(options.imperfections.seed);
    let mut rng_diffuse = rng.clone();
    rng_diffuse.jump();
    let point = finish(point, camera, &options.imperfections, &mut rng);
    let diffuse = finish(diffuse, camera, &options.imperfections, &mut rng_diffuse);
    Ok(Rendered { camera: *camera, point, diffuse, ids: IdBuffer { width: camera.width, height: camera.height, ids } })
}

fn normalise(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

/// Blur, uneven illumination, noise, quantisation.
fn finish(values: Vec<f32>, camera: &Camera, im: &Imperfections, rng: &mut Xoshiro256PlusPlus) -> GrayImage {
    let (w, h) = (camera.width, camera.height);
    let mut img: ImageBuffer<Luma<f32>, Vec<f32>> = ImageBuffer::from_raw(w, h, values).expect("buffer has w*h values");
    if im.blur_sigma_px > 0.0 {
        img = imageproc::filter::gaussian_blur_f32(&img, im.blur_sigma_px as f32);
    }
    // illumination field parameters are drawn even when unused, so that the noise stream does not
    // depend on whether `uneven` is zero
    let angle: f64 = rng.random::<f64>() * std::f64::consts::TAU;
    let c = [rng.random::<f64>() * w as f64, rng.random::<f64>() * h as f64];
    let mix: f64 = rng.random::<f64>();
    let (gu, gv) = (angle.cos(), angle.sin());
    let diag = ((w as f64).powi(2) + (h as f64).powi(2)).sqrt().max(1.0);
    let mut out = GrayImage::new(w, h);
    let mut spare: Option<f64> = None;
    for (i, j, px) in img.enumerate_pixels() {
        let mut v = px[0] as f64;
        if im.uneven > 0.0 {
            let x = i as f64 + 0.5;
            let y = j as f64 + 0.5;
            // linear part in [0, 1] along a random direction, vignette part in [0, 1]
            let lin = 0.5 + ((x - 0.5 * w as f64) * gu + (y - 0.5 * h as f64) * gv) / diag;
            let rad = ((x - c[0]).powi(2) + (y - c[1]).powi(2)) / (diag * diag);
            let g = (mix * lin + (1.0 - mix) * rad).clamp(0.0, 1.0);
            v *= 1.0 - im.uneven * g;
        }
        if im.noise_sigma > 0.0 {
            v += im.noise_sigma * gaussian(rng, &mut spare);
        }
        out.put_pixel(i, j, Luma([(v * 255.0).round().clamp(0.0, 255.0) as u8]));
    }
    out
}

/// Standard normal deviate by the Box–Muller transform (pairs; the second is kept in `spare`).
fn gaussian(rng: &mut Xoshiro256PlusPlus, spare: &mut Option<f64>) -> f64 {
    if let Some(z) = spare.take() {
        return z;
    }
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    let r = (-2.0 * u1.ln()).sqrt();
    let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
    *spare = Some(r * s);
    r * c
}
