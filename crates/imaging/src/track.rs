//! Particle tracking on movie frames, as an experimentalist with trackpy would do it: features
//! per frame (bright highlights, refined by their centroid), the wall layer picked out by the
//! depth of field (a highlight too dim for its class lies behind the layer), Crocker–Grier
//! linking with prediction and memory, small/large per track from the medians of its disk
//! radius and highlight area, and the mean vertical velocity per species from the tracks.
//!
//! **Detection** (per frame, no knowledge of the spheres): the frame is smoothed (Gaussian,
//! σ = 1 px); candidates are local maxima at least `separation` apart (trackpy's `separation`);
//! each is refined to the centroid of the light above half its peak within half the radius of its
//! class (re-centred while it moves by more than half a pixel).
//! The disk's radius is the median over 8 directions of the distance from the highlight's peak
//! to where the light falls below the disk's edge level (the Lambertian disk at n_z = ½), or to
//! the darkest point of the seam to a touching neighbour (the light rising again by
//! [`SEAM_RISE`]); a feature is large when that radius exceeds `radius_cut_px` and its highlight
//! (the pixels above halfway from the edge level to the peak) covers more than
//! `spot_area_cut_px` (the geometric mean of the two classes' highlights). A feature is kept when the contrast of its highlight (peak less the light on a ring at 0.6 of
//! its class's radius) reaches `peak_min` of its class.
//! [`Detector::calibrate`] sets all three from renders of an isolated sphere of each class with
//! the movie's own options: the edge level and the radius cut from spheres at the wall, the peak
//! thresholds from spheres whose surface is the layer width behind the wall (the layer's edge).
//!
//! **Linking** (trackpy's Crocker–Grier linker with a predictor, `link(…, search_range,
//! memory, predictor=NearestVelocityPredict())`): every track is predicted to its last position
//! plus its last velocity times the frames since it was seen; a track with one point takes the
//! velocity of the nearest track that moved into the previous frame (trackpy's
//! `NearestVelocityPredict`). Candidate links lie within `search_range_px` of the prediction.
//! Tracks and features joined by candidates form subnets; each subnet of up to
//! [`MAX_SUBNET`] tracks is solved exactly (least total squared distance, a track left unlinked
//! costing `search_range²`, as trackpy's null links do), larger ones greedily by distance. A
//! track not seen for more than `memory` frames ends. Unlike trackpy, the tracks seen in the
//! previous frame are linked first and the tracks in memory share the features left over: a
//! sphere that slides in front of one that has just left the layer stays on its own track
//! instead of continuing the hidden one's. [`split_swaps`] then ends a track where a link both
//! misses its prediction beyond its neighbourhood's motion and changes the highlight's size.
//!
//! **Classification of tracks** ([`classify_tracks`]): per frame a feature's class is only
//! provisional (it picks the contrast threshold and the centroid window); a track is large when
//! the medians over its points of the disk radius and of the highlight area both exceed cuts
//! placed where the movie's own tracks split in two (Otsu's threshold).
//!
//! **Velocities**: [`net_velocities`] over windows of whole drive cycles (the figures' and
//! `granseg track`'s value); [`wall_velocities`]: each link (consecutive points of a track,
//! possibly across a gap) gives v_z = −Δrow / (s · Δframes · Δt), the mean over all links of
//! the tracks of a class is that class's link mean.

use std::collections::HashMap;

use image::GrayImage;

use crate::error::{Error, Result, positive};
use crate::geometry::{Camera, Container, SizeClass, Sizes, Sphere};
use crate::movie::{Focus, MovieOptions, render_frame};
use crate::render::IdBuffer;

/// The detection thresholds are those of isolated spheres this many layer widths behind the
/// wall (`granseg track --calibration-gap-dl` overrides it): with the default aperture the
/// recall of a bed's spheres falls to a half between 0.4 and 0.5 d_L behind the wall, at the
/// edge of the 0.5 d_L layer (docs/imaging.md, "Movies and tracking").
pub const CALIBRATION_GAP_FACTOR: f64 = 1.0;

/// Grey levels by which the light must rise again beyond its running minimum for the radius
/// walk to take that minimum as the dark seam to a touching neighbour.
pub const SEAM_RISE: f64 = 6.0;

/// Largest subnet (tracks) solved exactly; larger ones are linked greedily.
pub const MAX_SUBNET: usize = 8;

/// (cos, sin) of the radius walk's 8 directions, k · 45°, computed once.
fn directions() -> &'static [(f64, f64); 8] {
    static D: std::sync::LazyLock<[(f64, f64); 8]> = std::sync::LazyLock::new(|| {
        std::array::from_fn(|k| {
            let a = std::f64::consts::FRAC_PI_4 * k as f64;
            (a.cos(), a.sin())
        })
    });
    &D
}

/// (cos, sin) of the contrast ring's 16 points, k · 22.5°, computed once.
fn ring() -> &'static [(f64, f64); 16] {
    static R: std::sync::LazyLock<[(f64, f64); 16]> = std::sync::LazyLock::new(|| {
        std::array::from_fn(|k| {
            let a = std::f64::consts::TAU * k as f64 / 16.0;
            (a.cos(), a.sin())
        })
    });
    &R
}

/// The pixels `(ci + di, cj + dj)` with `di² + dj² ≤ r²` that lie in a `w` × `h` image, as
/// rows `(j, first column, last column)` in the order of `dj`, each row's columns ascending.
fn disk_rows(w: usize, h: usize, ci: i64, cj: i64, r: f64) -> impl Iterator<Item = (usize, usize, usize)> {
    let ri = r.ceil() as i64;
    (-ri..=ri).filter_map(move |dj| {
        let j = cj + dj;
        if j < 0 || j >= h as i64 {
            return None;
        }
        // the widest |di| in the disk on this row
        let mut m = ri;
        while m >= 0 && ((m * m + dj * dj) as f64) > r * r {
            m -= 1;
        }
        let (lo, hi) = ((ci - m).max(0), (ci + m).min(w as i64 - 1));
        (m >= 0 && lo <= hi).then_some((j as usize, lo as usize, hi as usize))
    })
}

/// One feature found in a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feature {
    /// Column of the centre, continuous pixels.
    pub x: f64,
    /// Row of the centre, continuous pixels.
    pub y: f64,
    /// Small or large.
    pub class: SizeClass,
    /// Peak of the smoothed highlight, grey levels.
    pub peak: f64,
    /// Measured disk radius, pixels.
    pub radius_px: f64,
    /// Measured area of the highlight (the pixels above halfway from the disk's edge level to
    /// the peak), pixels.
    pub spot_area_px: f64,
}

/// The detector's thresholds, calibrated on renders of isolated spheres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detector {
    /// Smallest highlight contrast kept, per class (index 0 small, 1 large), grey levels.
    pub peak_min: [f64; 2],
    /// Radius of a sphere of each class, pixels.
    pub class_radius_px: [f64; 2],
    /// Grey level of the disk's edge (the Lambertian disk at n_z = ½).
    pub edge_level: f64,
    /// Disks larger than this are large, pixels.
    pub radius_cut_px: f64,
    /// Highlights larger than this are large (with the disk), pixels.
    pub spot_area_cut_px: f64,
    /// Least distance between two features, pixels.
    pub separation_px: f64,
    /// Radius of the centroid window per class (half the sphere's radius), pixels.
    pub centroid_radius_px: [f64; 2],
    /// Longest walk of the radius measure, pixels.
    pub max_radius_px: f64,
    /// Disk radius measured on an isolated sphere of each class at the wall, pixels.
    pub isolated_radius_px: [f64; 2],
    /// Highlight area measured on an isolated sphere of each class at the wall, pixels.
    pub isolated_spot_area_px: [f64; 2],
}

fn class_index(c: SizeClass) -> usize {
    match c {
        SizeClass::Small => 0,
        SizeClass::Large => 1,
    }
}

fn smooth(image: &GrayImage) -> Vec<f32> {
    let f: Vec<f32> = image.as_raw().iter().map(|&v| f32::from(v)).collect();
    crate::render::gaussian_blur(&f, image.width() as usize, image.height() as usize, 1.0)
}

impl Detector {
    /// Thresholds for frames rendered with `options` at `px_per_metre` (the side view, focused
    /// on the wall): the layer is the spheres whose surface is at most `layer_width_m` behind the
    /// wall.
    pub fn calibrate(sizes: Sizes, px_per_metre: f64, options: &MovieOptions, layer_width_m: f64) -> Result<Detector> {
        sizes.check()?;
        positive("px_per_metre", px_per_metre)?;
        crate::error::non_negative("layer_width_m", layer_width_m)?;
        let r_small = 0.5 * sizes.d_small * px_per_metre;
        let r_large = 0.5 * sizes.d_large * px_per_metre;
        let l = &options.light;
        let mut d = Detector {
            peak_min: [0.0; 2],
            class_radius_px: [r_small, r_large],
            edge_level: 255.0 * (l.ambient + 0.5 * l.lambert_gain),
            radius_cut_px: 0.0,
            spot_area_cut_px: 0.0,
            separation_px: 0.8 * r_small,
            centroid_radius_px: [(0.5 * r_small).max(1.0), (0.5 * r_large).max(1.0)],
            max_radius_px: 1.5 * r_large,
            isolated_radius_px: [0.0; 2],
            isolated_spot_area_px: [0.0; 2],
        };
        let probe = d;
        let side = 4.0 * sizes.d_large;
        let camera = Camera::side(Container { lx: side, ly: side }, [0.0, side], px_per_metre)?;
        let clean = MovieOptions {
            imperfections: crate::Imperfections { noise_sigma: 0.0, ..options.imperfections },
            ..*options
        };
        let measure = |d_sphere: f64, gap: f64| -> Result<(f64, f64, f64)> {
            let r = 0.5 * d_sphere;
            let s = Sphere { center: [0.5 * side, r + gap, 0.5 * side], radius: r, id: 0 };
            let f = render_frame(&[s], &camera, &clean, Focus::Depth(0.0), 0)?;
            let sm = smooth(&f.image);
            let (w, h) = (camera.width as usize, camera.height as usize);
            let (k, peak) = sm.iter().enumerate().fold((0, f32::MIN), |a, (k, &v)| if v > a.1 { (k, v) } else { a });
            let (x, y) = ((k % w) as f64 + 0.5, (k / w) as f64 + 0.5);
            let class =
                if d_sphere > 0.5 * (sizes.d_small + sizes.d_large) { SizeClass::Large } else { SizeClass::Small };
            Ok((
                probe.contrast(&sm, w, h, x, y, f64::from(peak), class),
                probe.radius(&sm, w, h, x, y),
                probe.spot_area(&sm, w, h, x, y, f64::from(peak)),
            ))
        };
        let (_, rs, a_s) = measure(sizes.d_small, 0.0)?;
        let (_, rl, a_l) = measure(sizes.d_large, 0.0)?;
        d.spot_area_cut_px = (a_s * a_l).sqrt();
        d.isolated_radius_px = [rs, rl];
        d.isolated_spot_area_px = [a_s, a_l];
        let peak_min = [measure(sizes.d_small, layer_width_m)?.0, measure(sizes.d_large, layer_width_m)?.0];
        d.radius_cut_px = 0.5 * (rs + rl);
        d.peak_min = peak_min;
        if rl <= rs || rl.is_nan() {
            return Err(Error::InvalidParameter {
                field: "px_per_metre",
                value: px_per_metre,
                reason: "too coarse: the disks of small and large spheres measure alike",
            });
        }
        Ok(d)
    }

    /// Median over 8 directions of the distance from `(x, y)` to where the light falls below
    /// the edge level.
    fn radius(&self, sm: &[f32], w: usize, h: usize, x: f64, y: f64) -> f64 {
        // a walk that cannot leave the image needs no test of its position
        let m = self.max_radius_px;
        let inside = x - m >= 0.0 && y - m >= 0.0 && x + m < w as f64 && y + m < h as f64;
        let mut r: [f64; 8] = std::array::from_fn(|k| {
            let (dx, dy) = directions()[k];
            let (mut t, mut min, mut at_min) = (0.0, f64::INFINITY, 0.0);
            while t < self.max_radius_px {
                let (px, py) = (x + t * dx, y + t * dy);
                if !inside && (px < 0.0 || py < 0.0 || px >= w as f64 || py >= h as f64) {
                    at_min = t;
                    break;
                }
                let v = f64::from(sm[py as usize * w + px as usize]);
                if v < self.edge_level {
                    at_min = t;
                    break;
                }
                if v < min {
                    (min, at_min) = (v, t);
                } else if v > min + SEAM_RISE {
                    // past the dark seam to a neighbour
                    break;
                }
                t += 0.5;
                at_min = at_min.max(0.0);
            }
            if t >= self.max_radius_px {
                at_min = self.max_radius_px;
            }
            at_min
        });
        r.sort_by(f64::total_cmp);
        0.5 * (r[3] + r[4])
    }

    /// The features of one frame.
    pub fn detect(&self, image: &GrayImage) -> Vec<Feature> {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let sm = smooth(image);
        let floor = self.peak_min[0].min(self.peak_min[1]) as f32;
        let m = 1i64;
        let mut maxima: Vec<(f32, usize)> = Vec::new();
        // a local maximum: the 3 × 3 neighbours earlier in row-major order darker, the later
        // ones not brighter (ties go to the first pixel in row-major order)
        let is_max_at = |i: usize, j: usize, v: f32| {
            for dj in -m..=m {
                for di in -m..=m {
                    let (x, y) = (i as i64 + di, j as i64 + dj);
                    if (di, dj) == (0, 0) || x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                        continue;
                    }
                    let u = sm[y as usize * w + x as usize];
                    if u > v || (u == v && (y as usize * w + x as usize) < j * w + i) {
                        return false;
                    }
                }
            }
            true
        };
        for j in 0..h {
            if j == 0 || j + 1 == h || w < 3 {
                for i in 0..w {
                    let v = sm[j * w + i];
                    if v >= floor && is_max_at(i, j, v) {
                        maxima.push((v, j * w + i));
                    }
                }
                continue;
            }
            let (up, row, down) = (&sm[(j - 1) * w..j * w], &sm[j * w..(j + 1) * w], &sm[(j + 1) * w..(j + 2) * w]);
            for i in [0, w - 1] {
                if row[i] >= floor && is_max_at(i, j, row[i]) {
                    maxima.push((row[i], j * w + i));
                }
            }
            // inside the frame: the same rule, neighbour by neighbour
            for i in 1..w - 1 {
                let v = row[i];
                if v < floor || row[i - 1] >= v || row[i + 1] > v {
                    continue;
                }
                if up[i - 1] < v && up[i] < v && up[i + 1] < v && down[i - 1] <= v && down[i] <= v && down[i + 1] <= v {
                    maxima.push((v, j * w + i));
                }
            }
        }
        maxima.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut kept: Vec<Feature> = Vec::new();
        let sep2 = self.separation_px * self.separation_px;
        for (peak, k) in maxima {
            let (x0, y0) = ((k % w) as f64 + 0.5, (k / w) as f64 + 0.5);
            if kept.iter().any(|f| (f.x - x0).powi(2) + (f.y - y0).powi(2) < sep2) {
                continue;
            }
            // a highlight too flat for either class lies behind the layer: rejected before the
            // costlier measures
            let passes_class = [SizeClass::Small, SizeClass::Large]
                .map(|c| self.contrast(&sm, w, h, x0, y0, f64::from(peak), c) >= self.peak_min[class_index(c)]);
            if !passes_class[0] && !passes_class[1] {
                continue;
            }
            let radius_px = self.radius(&sm, w, h, x0, y0);
            let area = self.spot_area(&sm, w, h, x0, y0, f64::from(peak));
            let class = if radius_px > self.radius_cut_px && area > self.spot_area_cut_px {
                SizeClass::Large
            } else {
                SizeClass::Small
            };
            let window = self.centroid_radius_px[class_index(class)];
            // the centroid, re-centred while it moves by more than half a pixel (trackpy's
            // iterated refinement)
            let (mut x, mut y) = (x0, y0);
            for _ in 0..5 {
                let (nx, ny) = self.centroid(&sm, w, h, x, y, f64::from(peak), window);
                let moved = (nx - x).hypot(ny - y);
                (x, y) = (nx, ny);
                if moved < 0.5 {
                    break;
                }
            }
            let passes = |c: SizeClass| passes_class[class_index(c)];
            let other = if class == SizeClass::Large { SizeClass::Small } else { SizeClass::Large };
            // a highlight too flat for the class its disk suggests may be the other class's
            // (a large sphere whose rim small ones hide has the disk of a small one)
            let class = if passes(class) {
                class
            } else if passes(other) {
                other
            } else {
                continue;
            };
            kept.push(Feature { x, y, class, peak: f64::from(peak), radius_px, spot_area_px: area });
        }
        kept.sort_by(|a, b| a.y.total_cmp(&b.y).then(a.x.total_cmp(&b.x)));
        kept
    }

    /// The highlight's contrast: its peak less the mean light on a ring at 0.6 of the class's
    /// radius around it (the sphere's own Lambertian body, where the highlight has faded).
    /// The haze of the spheres behind adds to both alike and cancels; the sphere's own blur
    /// lowers the peak and lifts the ring, so the contrast falls faster with the distance
    /// behind the focus plane than the peak does.
    #[allow(clippy::too_many_arguments)]
    fn contrast(&self, sm: &[f32], w: usize, h: usize, x0: f64, y0: f64, peak: f64, class: SizeClass) -> f64 {
        let r = 0.6 * self.class_radius_px[class_index(class)];
        // a ring that cannot leave the image needs no test of its points
        let inside = x0 - r >= 0.0 && y0 - r >= 0.0 && x0 + r < w as f64 && y0 + r < h as f64;
        let mut sum = 0.0;
        let mut n = 0.0;
        for k in 0..16 {
            let (c, s) = ring()[k];
            let (x, y) = (x0 + r * c, y0 + r * s);
            if !inside && (x < 0.0 || y < 0.0 || x >= w as f64 || y >= h as f64) {
                continue;
            }
            sum += f64::from(sm[y as usize * w + x as usize]);
            n += 1.0;
        }
        if n > 0.0 { peak - sum / n } else { 0.0 }
    }

    /// Pixels within half a large radius of `(x0, y0)` whose light is above halfway from the
    /// edge level to the peak: the highlight's area.
    fn spot_area(&self, sm: &[f32], w: usize, h: usize, x0: f64, y0: f64, peak: f64) -> f64 {
        let level = self.edge_level + 0.5 * (peak - self.edge_level);
        let r = self.centroid_radius_px[1];
        let mut n = 0.0;
        for (j, lo, hi) in disk_rows(w, h, x0.floor() as i64, y0.floor() as i64, r) {
            n += sm[j * w + lo..=j * w + hi].iter().filter(|&&v| f64::from(v) >= level).count() as f64;
        }
        n
    }

    #[allow(clippy::too_many_arguments)]
    fn centroid(&self, sm: &[f32], w: usize, h: usize, x0: f64, y0: f64, peak: f64, r: f64) -> (f64, f64) {
        let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for (j, lo, hi) in disk_rows(w, h, x0.floor() as i64, y0.floor() as i64, r) {
            for (i, &v) in (lo..=hi).zip(&sm[j * w + lo..=j * w + hi]) {
                let v = f64::from(v) - 0.5 * peak;
                if v > 0.0 {
                    sw += v;
                    sx += v * (i as f64 + 0.5);
                    sy += v * (j as f64 + 0.5);
                }
            }
        }
        if sw > 0.0 { (sx / sw, sy / sw) } else { (x0, y0) }
    }
}

/// Parameters of the linker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkParams {
    /// Largest distance between a prediction and a feature linked to it, pixels.
    pub search_range_px: f64,
    /// Frames a track may miss and still be continued (trackpy's `memory`).
    pub memory: u32,
}

/// One point of a track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Track number (0, 1, … in order of first appearance).
    pub track: u32,
    /// Frame index.
    pub frame: u32,
    /// Column, continuous pixels.
    pub x: f64,
    /// Row, continuous pixels.
    pub y: f64,
    /// Class of the track: as [`link`] returns it, that of the feature ([`Self::feature_class`]);
    /// [`classify_tracks`] sets it to the class of the whole track.
    pub class: SizeClass,
    /// Class of the feature in its frame alone ([`Feature::class`]).
    pub feature_class: SizeClass,
    /// The feature's disk radius, pixels ([`Feature::radius_px`]).
    pub radius_px: f64,
    /// The feature's highlight area, pixels ([`Feature::spot_area_px`]).
    pub spot_area_px: f64,
}

struct Active {
    id: u32,
    last_frame: u32,
    pos: (f64, f64),
    vel: Option<(f64, f64)>,
}

/// Links the features of consecutive frames into tracks (Crocker–Grier with prediction and
/// memory; the module doc gives the rules). Points come out sorted by track, then frame.
pub fn link(frames: &[Vec<Feature>], params: &LinkParams) -> Result<Vec<TrackPoint>> {
    positive("search_range_px", params.search_range_px)?;
    let sr = params.search_range_px;
    let mut active: Vec<Active> = Vec::new();
    let mut points: Vec<TrackPoint> = Vec::new();
    let mut next_id = 0u32;
    for (k, feats) in frames.iter().enumerate() {
        let k = k as u32;
        active.retain(|t| k - t.last_frame <= params.memory + 1);
        // velocities of the tracks that moved into the previous frame (NearestVelocityPredict)
        let field: Vec<((f64, f64), (f64, f64))> =
            active.iter().filter(|t| t.last_frame + 1 == k).filter_map(|t| t.vel.map(|v| (t.pos, v))).collect();
        let predicted: Vec<(f64, f64)> = active
            .iter()
            .map(|t| {
                let v = t.vel.unwrap_or_else(|| {
                    field
                        .iter()
                        .min_by(|a, b| dist2(a.0, t.pos).total_cmp(&dist2(b.0, t.pos)))
                        .map_or((0.0, 0.0), |f| f.1)
                });
                let dk = f64::from(k - t.last_frame);
                (t.pos.0 + v.0 * dk, t.pos.1 + v.1 * dk)
            })
            .collect();
        // candidate links through a grid of the features
        let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for (f, p) in feats.iter().enumerate() {
            grid.entry(((p.x / sr).floor() as i64, (p.y / sr).floor() as i64)).or_default().push(f);
        }
        let mut cands: Vec<Vec<(usize, f64)>> = vec![Vec::new(); active.len()];
        for (t, p) in predicted.iter().enumerate() {
            let (ci, cj) = ((p.0 / sr).floor() as i64, (p.1 / sr).floor() as i64);
            for dj in -1..=1 {
                for di in -1..=1 {
                    if let Some(list) = grid.get(&(ci + di, cj + dj)) {
                        for &f in list {
                            let d2 = dist2(*p, (feats[f].x, feats[f].y));
                            if d2 <= sr * sr {
                                cands[t].push((f, d2));
                            }
                        }
                    }
                }
            }
            cands[t].sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        }
        // the tracks seen in the previous frame are linked first; the tracks in memory share
        // the features left over (a sphere that passes in front of one that has left the layer
        // stays with its own track)
        let recent: Vec<bool> = active.iter().map(|t| t.last_frame + 1 == k).collect();
        let pass = |first: bool, used: &[bool]| -> Vec<Vec<(usize, f64)>> {
            cands
                .iter()
                .zip(&recent)
                .map(|(c, &r)| if r == first { c.iter().copied().filter(|x| !used[x.0]).collect() } else { Vec::new() })
                .collect()
        };
        let mut assignment = solve(&pass(true, &vec![false; feats.len()]), feats.len(), sr * sr);
        let mut used = vec![false; feats.len()];
        for &f in assignment.iter().flatten() {
            used[f] = true;
        }
        for (t, a) in solve(&pass(false, &used), feats.len(), sr * sr).into_iter().enumerate() {
            if !recent[t] {
                assignment[t] = a;
            }
        }
        let mut taken = vec![false; feats.len()];
        for (t, a) in assignment.iter().enumerate() {
            if let Some(f) = *a {
                taken[f] = true;
                let tr = &mut active[t];
                let p = (feats[f].x, feats[f].y);
                let dk = f64::from(k - tr.last_frame);
                tr.vel = Some(((p.0 - tr.pos.0) / dk, (p.1 - tr.pos.1) / dk));
                tr.pos = p;
                tr.last_frame = k;
                points.push(TrackPoint {
                    track: tr.id,
                    frame: k,
                    x: p.0,
                    y: p.1,
                    class: feats[f].class,
                    feature_class: feats[f].class,
                    radius_px: feats[f].radius_px,
                    spot_area_px: feats[f].spot_area_px,
                });
            }
        }
        for (f, p) in feats.iter().enumerate() {
            if !taken[f] {
                active.push(Active { id: next_id, last_frame: k, pos: (p.x, p.y), vel: None });
                points.push(TrackPoint {
                    track: next_id,
                    frame: k,
                    x: p.x,
                    y: p.y,
                    class: p.class,
                    feature_class: p.class,
                    radius_px: p.radius_px,
                    spot_area_px: p.spot_area_px,
                });
                next_id += 1;
            }
        }
    }
    points.sort_by(|a, b| a.track.cmp(&b.track).then(a.frame.cmp(&b.frame)));
    Ok(points)
}

fn dist2(a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)
}

/// Assigns each track at most one feature and each feature at most one track: per subnet
/// (connected component of the candidate graph) the least total squared distance, an unlinked
/// track costing `null_cost`; subnets above [`MAX_SUBNET`] tracks greedily.
fn solve(cands: &[Vec<(usize, f64)>], n_features: usize, null_cost: f64) -> Vec<Option<usize>> {
    let n = cands.len();
    // union-find over tracks joined through shared features
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut owner: Vec<Option<usize>> = vec![None; n_features];
    for (t, c) in cands.iter().enumerate() {
        for &(f, _) in c {
            match owner[f] {
                None => owner[f] = Some(t),
                Some(o) => {
                    let (a, b) = (find(&mut parent, o), find(&mut parent, t));
                    if a != b {
                        parent[a] = b;
                    }
                }
            }
        }
    }
    let mut groups: HashMap<usize, Vec<usize>> = HashMap::new();
    for (t, c) in cands.iter().enumerate() {
        if !c.is_empty() {
            let r = find(&mut parent, t);
            groups.entry(r).or_default().push(t);
        }
    }
    let mut roots: Vec<usize> = groups.keys().copied().collect();
    roots.sort_unstable();
    let mut out = vec![None; n];
    let mut used = vec![false; n_features];
    for r in roots {
        let tracks = &groups[&r];
        if tracks.len() <= MAX_SUBNET {
            let mut best = (f64::INFINITY, vec![None; tracks.len()]);
            let mut current = vec![None; tracks.len()];
            search(tracks, cands, 0, 0.0, null_cost, &mut used, &mut current, &mut best);
            for (i, &t) in tracks.iter().enumerate() {
                out[t] = best.1[i];
                if let Some(f) = best.1[i] {
                    used[f] = true;
                }
            }
        } else {
            let mut edges: Vec<(f64, usize, usize)> =
                tracks.iter().flat_map(|&t| cands[t].iter().map(move |&(f, d)| (d, t, f))).collect();
            edges.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
            for (_, t, f) in edges {
                if out[t].is_none() && !used[f] {
                    out[t] = Some(f);
                    used[f] = true;
                }
            }
        }
    }
    out
}

#[allow(clippy::too_many_arguments)]
fn search(
    tracks: &[usize],
    cands: &[Vec<(usize, f64)>],
    i: usize,
    cost: f64,
    null_cost: f64,
    used: &mut [bool],
    current: &mut Vec<Option<usize>>,
    best: &mut (f64, Vec<Option<usize>>),
) {
    if cost >= best.0 {
        return;
    }
    if i == tracks.len() {
        *best = (cost, current.clone());
        return;
    }
    for &(f, d) in &cands[tracks[i]] {
        if !used[f] {
            used[f] = true;
            current[i] = Some(f);
            search(tracks, cands, i + 1, cost + d, null_cost, used, current, best);
            used[f] = false;
            current[i] = None;
        }
    }
    search(tracks, cands, i + 1, cost + null_cost, null_cost, used, current, best);
}

/// Rules by which [`split_swaps`] ends a track where its images say it moved to another sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplitParams {
    /// A link is a candidate when its miss of its prediction, less the median miss of the other
    /// links into the same frame within `field_radius_px`, exceeds this, pixels.
    pub residual_px: f64,
    /// Radius of the neighbourhood whose median miss is subtracted, pixels.
    pub field_radius_px: f64,
    /// A candidate link across which the median highlight area of the points before and after
    /// differs by more than this factor (either way) is split.
    pub area_jump: f64,
    /// Points on each side whose medians are compared.
    pub jump_points: usize,
}

impl SplitParams {
    /// The defaults for spheres of `sizes` at `px_per_metre`: a miss of more than half a small
    /// radius beyond the neighbourhood's within 1.5 d_L, a highlight area changing by more than
    /// a factor 1.7 over 5 points each side (docs/imaging.md, "Movies and tracking").
    pub fn new(sizes: Sizes, px_per_metre: f64) -> SplitParams {
        SplitParams {
            residual_px: 0.25 * sizes.d_small * px_per_metre,
            field_radius_px: 1.5 * sizes.d_large * px_per_metre,
            area_jump: 1.7,
            jump_points: 5,
        }
    }
}

/// Splits tracks where the images say the linker moved to another sphere (the tracker's own
/// measures only, no ground truth): at a link that misses its prediction (the last position
/// plus the last velocity times the frames since) by more than `residual_px` beyond the motion
/// of its neighbourhood (the median miss of the other links into the same frame within
/// `field_radius_px`: at the plate's impact the whole bed turns within a frame and misses
/// together) and across which the highlight's area changes by more than `area_jump` (medians
/// over `jump_points` points on each side; a large sphere's highlight is about twice a small
/// one's). Points stay sorted by track, then frame; tracks are renumbered 0, 1, … in order of
/// first appearance. Returns the number of splits.
pub fn split_swaps(points: &mut Vec<TrackPoint>, params: &SplitParams) -> usize {
    let runs = track_runs(points);
    // miss of every link with a previous link on its track: (index, frame, x, y, ex, ey)
    let mut miss: Vec<(usize, u32, f64, f64, f64, f64)> = Vec::new();
    for &(start, len) in &runs {
        for k in start + 2..start + len {
            let (a, b, c) = (&points[k - 2], &points[k - 1], &points[k]);
            let (dk0, dk) = (f64::from(b.frame - a.frame), f64::from(c.frame - b.frame));
            let (vx, vy) = ((b.x - a.x) / dk0, (b.y - a.y) / dk0);
            miss.push((k, c.frame, c.x, c.y, c.x - b.x - vx * dk, c.y - b.y - vy * dk));
        }
    }
    let mut candidate = vec![false; points.len()];
    let r2 = params.field_radius_px * params.field_radius_px;
    miss.sort_by_key(|r| (r.1, r.0));
    for frame in miss.chunk_by(|a, b| a.1 == b.1) {
        for r in frame {
            let (ex, ey): (Vec<f64>, Vec<f64>) = frame
                .iter()
                .filter(|o| o.0 != r.0 && (o.2 - r.2).powi(2) + (o.3 - r.3).powi(2) <= r2)
                .map(|o| (o.4, o.5))
                .unzip();
            let (mx, my) = if ex.len() >= 2 { (median(ex), median(ey)) } else { (0.0, 0.0) };
            candidate[r.0] = (r.4 - mx).hypot(r.5 - my) > params.residual_px;
        }
    }
    let n = params.jump_points.max(1);
    let ln_jump = params.area_jump.ln();
    let mut split = vec![false; points.len()];
    for &(start, len) in &runs {
        if len < 2 * n {
            continue;
        }
        // the link after a jump misses too (its prediction carries the jump): one split per
        // `jump_points` points
        let mut k = start + n;
        while k <= start + len - n {
            if !candidate[k] {
                k += 1;
                continue;
            }
            let before = median(points[k - n..k].iter().map(|p| p.spot_area_px).collect());
            let after = median(points[k..k + n].iter().map(|p| p.spot_area_px).collect());
            if before > 0.0 && after > 0.0 && (after / before).ln().abs() > ln_jump {
                split[k] = true;
                k += n;
            } else {
                k += 1;
            }
        }
    }
    // a split at k starts a new track there; renumbered in order of first appearance
    let mut pieces: Vec<(u32, u32, usize, usize)> = Vec::new(); // (first frame, old id, start, len)
    for &(start, len) in &runs {
        let mut s0 = start;
        for (k, _) in split.iter().enumerate().take(start + len).skip(start + 1).filter(|x| *x.1) {
            pieces.push((points[s0].frame, points[s0].track, s0, k - s0));
            s0 = k;
        }
        pieces.push((points[s0].frame, points[s0].track, s0, start + len - s0));
    }
    pieces.sort_by_key(|p| (p.0, p.1, p.2));
    let mut out = Vec::with_capacity(points.len());
    for (id, &(_, _, start, len)) in pieces.iter().enumerate() {
        out.extend(points[start..start + len].iter().map(|p| TrackPoint { track: id as u32, ..*p }));
    }
    *points = out;
    split.iter().filter(|&&s| s).count()
}

/// (start, length) of each track's run of points (sorted by track).
fn track_runs(points: &[TrackPoint]) -> Vec<(usize, usize)> {
    points
        .chunk_by(|a, b| a.track == b.track)
        .scan(0, |start, run| {
            let s = *start;
            *start += run.len();
            Some((s, run.len()))
        })
        .collect()
}

/// The default search range of the linker, in radii of the small spheres: at the plate's
/// impact a sphere's velocity turns within a frame, and a prediction from the previous velocity
/// misses by up to about a small diameter (docs/imaging.md, "Movies and tracking": one radius
/// broke most tracks there; two keep the purity above 96 %).
pub const DEFAULT_SEARCH_RANGE_SMALL_RADII: f64 = 2.0;

/// The default memory of the linker, frames: a sphere hidden by the haze or by a neighbour's
/// glare at the impact reappears within a few frames.
pub const DEFAULT_MEMORY: u32 = 5;

/// Detects the features of every frame of a side-view movie rendered with `options` at
/// `px_per_metre`, links them, splits the tracks where they change sphere ([`split_swaps`] with
/// [`SplitParams::new`]) and classifies them ([`classify_tracks`]; the detector calibrated for a
/// wall layer of `layer_width_m`).
pub fn track_frames(
    images: &[GrayImage],
    sizes: Sizes,
    px_per_metre: f64,
    options: &MovieOptions,
    layer_width_m: f64,
    params: &LinkParams,
) -> Result<Vec<TrackPoint>> {
    let detector = Detector::calibrate(sizes, px_per_metre, options, layer_width_m)?;
    let features: Vec<Vec<Feature>> = images.iter().map(|im| detector.detect(im)).collect();
    let mut points = link(&features, params)?;
    split_swaps(&mut points, &SplitParams::new(sizes, px_per_metre));
    classify_tracks(&mut points, &detector);
    Ok(points)
}

/// Mean vertical velocity per class from the links of the tracks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallVelocities {
    /// Mean v_z per class (index 0 small, 1 large), m/s; NaN without links.
    pub mean_m_s: [f64; 2],
    /// Links that entered each mean.
    pub links: [u64; 2],
    /// Tracks with at least one link, per class.
    pub tracks: [u64; 2],
}

/// The majority class of each track's points (ties: large), by track number.
pub fn track_classes(points: &[TrackPoint]) -> HashMap<u32, SizeClass> {
    let mut votes: HashMap<u32, [u32; 2]> = HashMap::new();
    for p in points {
        votes.entry(p.track).or_default()[class_index(p.class)] += 1;
    }
    votes.into_iter().map(|(t, v)| (t, if v[1] >= v[0] { SizeClass::Large } else { SizeClass::Small })).collect()
}

/// Classifies whole tracks, as a trackpy user does after linking: a track is large when the
/// medians over its points of the disk radius and of the highlight area both exceed cuts placed
/// where the movie's own tracks split in two. Each cut is Otsu's threshold of the log of the
/// per-track medians (tracks weighted by their points: the split that maximises the variance
/// between the two groups), kept between the values of an isolated small and an isolated large
/// sphere; without two distinct medians the detector's per-frame cuts are used. Per frame, a
/// large sphere whose rim small spheres hide measures as small by its disk and a small one
/// beside a large one as large, while the bed's haze lifts every highlight's area above an
/// isolated sphere's; a track's median and a cut from the tracks themselves see through both
/// (docs/imaging.md, "Movies and tracking"). Sets every point's `class` to its track's and
/// returns the classes by track number. The cuts assume both species in the layer.
pub fn classify_tracks(points: &mut [TrackPoint], detector: &Detector) -> HashMap<u32, SizeClass> {
    let mut by: HashMap<u32, (Vec<f64>, Vec<f64>)> = HashMap::new();
    for p in points.iter() {
        let e = by.entry(p.track).or_default();
        e.0.push(p.radius_px);
        e.1.push(p.spot_area_px);
    }
    let medians: HashMap<u32, (f64, f64, f64)> = by
        .into_iter()
        .map(|(t, (r, a))| {
            let n = r.len() as f64;
            (t, (median(r), median(a), n))
        })
        .collect();
    let cut = |pick: fn(&(f64, f64, f64)) -> f64, iso: [f64; 2], fallback: f64| {
        let values: Vec<(f64, f64)> = medians.values().map(|m| (pick(m), m.2)).collect();
        otsu_log_cut(&values).map_or(fallback, |c| c.clamp(iso[0].min(iso[1]), iso[0].max(iso[1])))
    };
    let r_cut = cut(|m| m.0, detector.isolated_radius_px, detector.radius_cut_px);
    let a_cut = cut(|m| m.1, detector.isolated_spot_area_px, detector.spot_area_cut_px);
    let classes: HashMap<u32, SizeClass> = medians
        .iter()
        .map(|(&t, m)| (t, if m.0 > r_cut && m.1 > a_cut { SizeClass::Large } else { SizeClass::Small }))
        .collect();
    for p in points.iter_mut() {
        p.class = classes[&p.track];
    }
    classes
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 { f64::NAN } else { 0.5 * (v[(n - 1) / 2] + v[n / 2]) }
}

/// Otsu's threshold of the logs of `values` (value, weight; non-positive values left out): the
/// cut between two neighbouring distinct values that maximises the weighted variance between
/// the groups below and above, returned as a value (not a log); `None` without two distinct
/// values.
fn otsu_log_cut(values: &[(f64, f64)]) -> Option<f64> {
    let mut v: Vec<(f64, f64)> = values.iter().filter(|x| x.0 > 0.0 && x.1 > 0.0).map(|&(a, w)| (a.ln(), w)).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total_w: f64 = v.iter().map(|x| x.1).sum();
    let total_m: f64 = v.iter().map(|x| x.0 * x.1).sum();
    let (mut w0, mut m0) = (0.0, 0.0);
    let mut best: Option<(f64, f64)> = None;
    for k in 0..v.len().saturating_sub(1) {
        w0 += v[k].1;
        m0 += v[k].0 * v[k].1;
        if v[k + 1].0 == v[k].0 {
            continue;
        }
        let w1 = total_w - w0;
        let between = w0 * w1 * (m0 / w0 - (total_m - m0) / w1).powi(2);
        if best.is_none_or(|b| between > b.0) {
            best = Some((between, 0.5 * (v[k].0 + v[k + 1].0)));
        }
    }
    best.map(|b| b.1.exp())
}

/// The mean vertical velocity of each class from the links of `points` (sorted by track, then
/// frame, as [`link`] returns them), for frames `frame_dt_s` apart at `px_per_metre`, image
/// rows pointing down (z up).
pub fn wall_velocities(points: &[TrackPoint], frame_dt_s: f64, px_per_metre: f64) -> WallVelocities {
    let classes = track_classes(points);
    let mut sum = [0.0; 2];
    let mut links = [0u64; 2];
    let mut tracks = [0u64; 2];
    for pair in points.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        if a.track != b.track {
            continue;
        }
        let c = class_index(classes[&a.track]);
        let dt = f64::from(b.frame - a.frame) * frame_dt_s;
        sum[c] += -(b.y - a.y) / px_per_metre / dt;
        links[c] += 1;
    }
    let mut seen: HashMap<u32, bool> = HashMap::new();
    for pair in points.windows(2) {
        if pair[0].track == pair[1].track && seen.insert(pair[0].track, true).is_none() {
            tracks[class_index(classes[&pair[0].track])] += 1;
        }
    }
    WallVelocities { mean_m_s: [0, 1].map(|c| sum[c] / links[c] as f64), links, tracks }
}

/// Cycles over which [`net_velocities`] takes each displacement by default: two, the period of a
/// bed whose flights alternate (period doubling, seen at 15 Hz from Γ ≈ 4), so the oscillation
/// with the plate cancels in every window, for a period-1 bed as well.
pub const DEFAULT_NET_CYCLES: f64 = 2.0;

/// Mean vertical velocity per class from net displacements over a fixed span (a whole number
/// of drive cycles), insensitive to which phases a track covers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetVelocities {
    /// Mean of Δz / span over every window, per class (index 0 small, 1 large), m/s; NaN
    /// without a window.
    pub mean_m_s: [f64; 2],
    /// Standard error of that mean, tracks taken as independent, m/s (NaN below two tracks).
    pub std_err_m_s: [f64; 2],
    /// Windows (start frames) that entered each mean.
    pub windows: [u64; 2],
    /// Tracks with at least one window, per class.
    pub tracks: [u64; 2],
}

/// Net vertical velocities from position series: each series is (class index 0 small / 1 large,
/// points (frame, z in m) in frame order, possibly with gaps). A series is interpolated linearly
/// to every frame it spans; every frame k of it from which the time `span_s` later still lies
/// within it gives one window, (z(t_k + span) − z(t_k)) / span, z(t_k + span) interpolated
/// between frames. The mean over all windows of a class is its velocity: for a span of whole
/// cycles of a periodic motion the plate's oscillation cancels in every window, so the result
/// depends neither on the phases a series covers nor on where its gaps fall.
pub fn net_velocities<'a>(
    series: impl IntoIterator<Item = (usize, &'a [(u32, f64)])>,
    frame_dt_s: f64,
    span_s: f64,
) -> NetVelocities {
    let span_frames = span_s / frame_dt_s;
    let none = NetVelocities { mean_m_s: [f64::NAN; 2], std_err_m_s: [f64::NAN; 2], windows: [0; 2], tracks: [0; 2] };
    // a span no series of frames (u32 indices) can hold, or not a span at all: no window
    if !(span_frames > 0.0 && span_frames < f64::from(u32::MAX)) {
        return none;
    }
    let k0 = span_frames.floor() as usize;
    let a = span_frames - k0 as f64;
    let need = k0 + usize::from(a > 1e-9);
    let mut per_track: [Vec<(f64, u64)>; 2] = [Vec::new(), Vec::new()];
    for (c, pts) in series {
        let (Some(first), Some(last)) = (pts.first(), pts.last()) else { continue };
        let len = (last.0 - first.0) as usize + 1;
        if len <= need {
            continue;
        }
        let mut z = Vec::with_capacity(len);
        for w in pts.windows(2) {
            let (f0, z0) = w[0];
            let (f1, z1) = w[1];
            for j in 0..(f1 - f0) {
                z.push(z0 + (z1 - z0) * f64::from(j) / f64::from(f1 - f0));
            }
        }
        z.push(last.1);
        let mut sum = 0.0;
        let mut n = 0u64;
        for k in 0..len - need {
            let end = if a > 1e-9 { z[k + k0] * (1.0 - a) + z[k + k0 + 1] * a } else { z[k + k0] };
            sum += (end - z[k]) / span_s;
            n += 1;
        }
        per_track[c].push((sum / n as f64, n));
    }
    let mut out = none;
    for (c, t) in per_track.iter().enumerate() {
        let n: u64 = t.iter().map(|x| x.1).sum();
        out.windows[c] = n;
        out.tracks[c] = t.len() as u64;
        if n == 0 {
            continue;
        }
        let mean = t.iter().map(|x| x.0 * x.1 as f64).sum::<f64>() / n as f64;
        out.mean_m_s[c] = mean;
        if t.len() >= 2 {
            let k = t.len() as f64;
            let var: f64 = t.iter().map(|x| (x.1 as f64 * (x.0 - mean)).powi(2)).sum::<f64>() * k / (k - 1.0);
            out.std_err_m_s[c] = var.sqrt() / n as f64;
        }
    }
    out
}

/// The tracks of `points` (sorted by track, then frame) as series for [`net_velocities`]:
/// (class of the track, (frame, z in m)), z from the row at `px_per_metre` (rows point down).
pub fn track_series(points: &[TrackPoint], px_per_metre: f64) -> Vec<(usize, Vec<(u32, f64)>)> {
    let classes = track_classes(points);
    let mut out: Vec<(usize, Vec<(u32, f64)>)> = Vec::new();
    let mut current = None;
    for p in points {
        if current != Some(p.track) {
            current = Some(p.track);
            out.push((class_index(classes[&p.track]), Vec::new()));
        }
        out.last_mut().expect("pushed").1.push((p.frame, -p.y / px_per_metre));
    }
    out
}

/// Every stay of a sphere in a layer, as series for [`net_velocities`]: `positions(k, i)` the
/// centre of sphere i in frame k (of `frames`), `large[i]` its species, `in_layer(k, i)` whether
/// it lies in the layer then. One series per unbroken run of frames in the layer: what a
/// tracker that saw the whole layer and nothing else would record.
pub fn layer_stays(
    frames: usize,
    large: &[bool],
    height: &dyn Fn(usize, usize) -> f64,
    in_layer: &dyn Fn(usize, usize) -> bool,
) -> Vec<(usize, Vec<(u32, f64)>)> {
    let mut out = Vec::new();
    for (i, &l) in large.iter().enumerate() {
        let c = usize::from(l);
        let mut run: Vec<(u32, f64)> = Vec::new();
        for k in 0..frames {
            if in_layer(k, i) {
                run.push((k as u32, height(k, i)));
            } else if !run.is_empty() {
                out.push((c, std::mem::take(&mut run)));
            }
        }
        if !run.is_empty() {
            out.push((c, run));
        }
    }
    out
}

/// The ground truth of one frame for validation: where each sphere is, whether it lies in the
/// wall layer, and its class.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTruth {
    /// Which sphere each pixel shows.
    pub ids: IdBuffer,
    /// Per sphere id: projected centre (col, row) and radius, pixels.
    pub disks: HashMap<u32, (f64, f64, f64)>,
    /// Ids of the spheres in the wall layer (the observer's rule).
    pub in_layer: std::collections::HashSet<u32>,
    /// Ids of the large spheres.
    pub large: std::collections::HashSet<u32>,
}

/// Tracks against the id buffers.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackValidation {
    /// Points of tracks with at least two points.
    pub points: u64,
    /// Of those, points showing the track's majority sphere.
    pub pure_points: u64,
    /// Frames in which a sphere of the layer shows at least half of its disk (the trackable
    /// ground truth), summed over spheres.
    pub truth_frames: u64,
    /// Of those, frames covered by the one track that covers that sphere longest.
    pub covered_frames: u64,
    /// Detections matched to a sphere (its centre within half a radius).
    pub matched: u64,
    /// Of the matched detections, those whose sphere is in the layer.
    pub matched_in_layer: u64,
    /// Of the matched detections, those whose track has the right class.
    pub matched_right_class: u64,
    /// Of the matched detections, those of the right class in their frame alone.
    pub matched_right_feature_class: u64,
    /// Detections that match no sphere.
    pub unmatched: u64,
}

impl TrackValidation {
    /// Track purity: the fraction of track points that show the track's majority sphere.
    pub fn purity(&self) -> f64 {
        self.pure_points as f64 / self.points as f64
    }

    /// Completeness: the fraction of the layer's visible sphere-frames that the longest track of
    /// each sphere covers.
    pub fn completeness(&self) -> f64 {
        self.covered_frames as f64 / self.truth_frames as f64
    }

    /// Of the matched detections, the fraction in the wall layer.
    pub fn layer_precision(&self) -> f64 {
        self.matched_in_layer as f64 / self.matched as f64
    }

    /// Of the layer's visible sphere-frames, the fraction detected.
    pub fn layer_recall(&self, detected_in_layer_visible: u64) -> f64 {
        detected_in_layer_visible as f64 / self.truth_frames as f64
    }

    /// Of the matched detections, the fraction whose track is classified right.
    pub fn class_accuracy(&self) -> f64 {
        self.matched_right_class as f64 / self.matched as f64
    }

    /// Of the matched detections, the fraction classified right in their frame alone.
    pub fn feature_class_accuracy(&self) -> f64 {
        self.matched_right_feature_class as f64 / self.matched as f64
    }
}

/// The sphere a point shows: the id at its pixel, if that sphere's centre lies within half its
/// radius.
pub fn match_point(truth: &FrameTruth, x: f64, y: f64) -> Option<u32> {
    let id = truth.ids.at(x, y)?;
    let &(cx, cy, r) = truth.disks.get(&id)?;
    ((cx - x).powi(2) + (cy - y).powi(2) <= 0.25 * r * r).then_some(id)
}

/// Purity, completeness, layer selection and classification of `points` against `truth` (one
/// per frame). Returns the validation and the number of layer sphere-frames (visible) that some
/// detection matched.
pub fn validate_tracks(points: &[TrackPoint], truth: &[FrameTruth]) -> Result<(TrackValidation, u64)> {
    let mut v = TrackValidation::default();
    // trackable truth: layer spheres showing at least half their disk
    let mut trackable: HashMap<(u32, u32), bool> = HashMap::new();
    for (k, t) in truth.iter().enumerate() {
        let mut shown: HashMap<u32, u64> = HashMap::new();
        for &id in t.ids.as_slice() {
            if t.in_layer.contains(&id) {
                *shown.entry(id).or_default() += 1;
            }
        }
        for (id, n) in shown {
            let r = t.disks[&id].2;
            if n as f64 >= 0.5 * std::f64::consts::PI * r * r {
                trackable.insert((k as u32, id), true);
            }
        }
    }
    v.truth_frames = trackable.len() as u64;
    let mut by_track: HashMap<u32, Vec<Option<u32>>> = HashMap::new();
    let mut detected = std::collections::HashSet::new();
    for p in points {
        let t = truth.get(p.frame as usize).ok_or(Error::InvalidParameter {
            field: "track frame",
            value: f64::from(p.frame),
            reason: "beyond the frames of the ground truth",
        })?;
        let m = match_point(t, p.x, p.y);
        match m {
            Some(id) => {
                v.matched += 1;
                if t.in_layer.contains(&id) {
                    v.matched_in_layer += 1;
                }
                let large = t.large.contains(&id);
                if large == (p.class == SizeClass::Large) {
                    v.matched_right_class += 1;
                }
                if large == (p.feature_class == SizeClass::Large) {
                    v.matched_right_feature_class += 1;
                }
                if trackable.contains_key(&(p.frame, id)) {
                    detected.insert((p.frame, id));
                }
            }
            None => v.unmatched += 1,
        }
        by_track.entry(p.track).or_default().push(m);
    }
    let mut coverage: HashMap<u32, u64> = HashMap::new();
    for p_ids in by_track.values() {
        if p_ids.len() < 2 {
            continue;
        }
        let mut counts: HashMap<u32, u64> = HashMap::new();
        for id in p_ids.iter().flatten() {
            *counts.entry(*id).or_default() += 1;
        }
        v.points += p_ids.len() as u64;
        v.pure_points += counts.values().copied().max().unwrap_or(0);
        for (id, n) in counts {
            let c = coverage.entry(id).or_default();
            *c = (*c).max(n);
        }
    }
    // coverage counts only frames in which the sphere is trackable
    let mut covered_by_id: HashMap<u32, u64> = HashMap::new();
    for &(_, id) in trackable.keys() {
        *covered_by_id.entry(id).or_default() += 1;
    }
    v.covered_frames = covered_by_id.iter().map(|(id, &n)| coverage.get(id).copied().unwrap_or(0).min(n)).sum();
    Ok((v, detected.len() as u64))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feat(x: f64, y: f64) -> Feature {
        Feature { x, y, class: SizeClass::Small, peak: 200.0, radius_px: 5.0, spot_area_px: 10.0 }
    }

    #[test]
    fn two_crossing_particles_are_linked_by_their_velocities() {
        // A moves right at 4 px/frame, B left at 4 px/frame, on rows 1 px apart: they pass each
        // other between frames 2 and 3. Without prediction the nearest feature would swap them.
        let frames: Vec<Vec<Feature>> =
            (0..6).map(|k| vec![feat(10.0 + 4.0 * k as f64, 20.0), feat(30.0 - 4.0 * k as f64, 21.0)]).collect();
        let pts = link(&frames, &LinkParams { search_range_px: 5.0, memory: 0 }).unwrap();
        let a: Vec<f64> = pts.iter().filter(|p| p.track == 0).map(|p| p.x).collect();
        let b: Vec<f64> = pts.iter().filter(|p| p.track == 1).map(|p| p.x).collect();
        assert_eq!(a, vec![10.0, 14.0, 18.0, 22.0, 26.0, 30.0]);
        assert_eq!(b, vec![30.0, 26.0, 22.0, 18.0, 14.0, 10.0]);
    }

    #[test]
    fn a_gap_of_two_frames_is_bridged_with_memory_and_not_without() {
        // one particle falling 3 px per frame, missing in frames 3 and 4
        let frames: Vec<Vec<Feature>> =
            (0..8).map(|k| if k == 3 || k == 4 { vec![] } else { vec![feat(50.0, 10.0 + 3.0 * k as f64)] }).collect();
        let with = link(&frames, &LinkParams { search_range_px: 4.0, memory: 2 }).unwrap();
        assert!(with.iter().all(|p| p.track == 0), "{with:?}");
        assert_eq!(with.len(), 6);
        let without = link(&frames, &LinkParams { search_range_px: 4.0, memory: 1 }).unwrap();
        assert_eq!(without.iter().map(|p| p.track).max(), Some(1));
        // velocity across the gap: rows grow 3 px per frame, i.e. z falls 3 px per frame
        let v = wall_velocities(&with, 0.001, 1000.0);
        assert!((v.mean_m_s[0] - (-3.0)).abs() < 1e-12, "{v:?}");
        assert_eq!(v.links[0], 5);
        assert_eq!(v.tracks[0], 1);
    }

    #[test]
    fn tracks_are_classified_by_their_medians_against_cuts_from_the_tracks() {
        // isolated spheres: radius 6 / 12 px, highlight 20 / 80 px (per-frame cuts 9 and 40);
        // in the bed the small highlights measure 36-48 px (above the per-frame cut), a small
        // sphere's disk now and then as large (beside a large one) and a large one's as small
        // (rim hidden)
        let detector = Detector {
            peak_min: [0.0; 2],
            class_radius_px: [6.0, 12.0],
            edge_level: 30.0,
            radius_cut_px: 9.0,
            spot_area_cut_px: 40.0,
            separation_px: 4.8,
            centroid_radius_px: [3.0, 6.0],
            max_radius_px: 18.0,
            isolated_radius_px: [6.0, 12.0],
            isolated_spot_area_px: [20.0, 80.0],
        };
        let mut points = Vec::new();
        for track in 0..10u32 {
            let large = track % 3 == 0;
            for k in 0..20u32 {
                let (radius_px, spot_area_px) = if large {
                    (if k % 4 == 0 { 7.0 } else { 11.5 + 0.05 * f64::from(k) }, 85.0 + f64::from(k % 5))
                } else {
                    (if k % 5 == 0 { 10.5 } else { 6.0 + 0.1 * f64::from(k % 7) }, 36.0 + f64::from((k + track) % 13))
                };
                let class = if radius_px > 9.0 && spot_area_px > 40.0 { SizeClass::Large } else { SizeClass::Small };
                let (x, y) = (10.0 * f64::from(track), f64::from(k));
                points.push(TrackPoint { track, frame: k, x, y, class, feature_class: class, radius_px, spot_area_px });
            }
        }
        // per frame, many small spheres' points are taken as large
        assert!(points.iter().any(|p| p.track % 3 != 0 && p.feature_class == SizeClass::Large));
        let classes = classify_tracks(&mut points, &detector);
        for t in 0..10u32 {
            let want = if t % 3 == 0 { SizeClass::Large } else { SizeClass::Small };
            assert_eq!(classes[&t], want, "track {t}");
        }
        assert!(points.iter().all(|p| p.class == classes[&p.track]));
        // Otsu's cut lies between the groups; one value alone gives none
        let cut = otsu_log_cut(&[(40.0, 1.0), (42.0, 2.0), (88.0, 1.0), (90.0, 1.0)]).unwrap();
        assert!(cut > 42.0 && cut < 88.0, "{cut}");
        assert_eq!(otsu_log_cut(&[(40.0, 1.0), (40.0, 3.0)]), None);
    }

    #[test]
    fn a_track_seen_in_the_previous_frame_is_linked_before_one_in_memory() {
        // track A at rest at (50, 50), seen in frames 0-1, hidden in 2-3; track B moving right
        // at 3 px/frame on row 52, reaching (50, 52) in frame 4. A's prediction (50, 50) lies
        // 2 px from B's feature, B's own (53, 52) 3 px: least total squared distance would give
        // the feature to A (4 + null 100 < 9 + 100) and B would end; the recent track goes first.
        let mut frames: Vec<Vec<Feature>> = Vec::new();
        for k in 0..5 {
            let mut f = vec![feat(38.0 + 3.0 * k as f64, 52.0)];
            if k < 2 {
                f.push(feat(50.0, 50.0));
            }
            frames.push(f);
        }
        let pts = link(&frames, &LinkParams { search_range_px: 10.0, memory: 3 }).unwrap();
        let b: Vec<(u32, f64)> = pts.iter().filter(|p| p.y == 52.0).map(|p| (p.track, p.x)).collect();
        assert!(b.iter().all(|p| p.0 == b[0].0), "{b:?}");
        assert_eq!(b.len(), 5);
        let a: Vec<u32> = pts.iter().filter(|p| p.y == 50.0).map(|p| p.frame).collect();
        assert_eq!(a, vec![0, 1]);
    }

    fn point(track: u32, frame: u32, x: f64, y: f64, area: f64) -> TrackPoint {
        TrackPoint {
            track,
            frame,
            x,
            y,
            class: SizeClass::Small,
            feature_class: SizeClass::Small,
            radius_px: 6.0,
            spot_area_px: area,
        }
    }

    #[test]
    fn a_track_is_split_where_it_jumps_and_its_highlight_changes() {
        // track 0: a large sphere (area 90) falling 1 px per frame in frames 0-9, then in frames
        // 10-19 a small one (area 45) 5 px to the right: at frame 10 the link misses its
        // prediction by 5 px (> 3) and the area's medians halve (> 1.7): split. Track 1 beside
        // it moves alike but its area changes by 1.5 only, track 2's by 2 without a jump: kept.
        let mut pts = Vec::new();
        for k in 0..20u32 {
            let (dx, a) = if k < 10 { (0.0, 90.0) } else { (5.0, 45.0) };
            pts.push(point(0, k, 100.0 + dx, f64::from(k), a));
        }
        for k in 0..20u32 {
            let (dx, a) = if k < 10 { (0.0, 60.0) } else { (5.0, 40.0) };
            pts.push(point(1, k, 300.0 + dx, f64::from(k), a));
        }
        for k in 0..20u32 {
            pts.push(point(2, k, 500.0, f64::from(k), if k < 10 { 90.0 } else { 45.0 }));
        }
        let params = SplitParams { residual_px: 3.0, field_radius_px: 36.0, area_jump: 1.7, jump_points: 5 };
        assert_eq!(split_swaps(&mut pts, &params), 1);
        // pieces in order of first appearance: the three tracks from frame 0, then the split's
        let ids: Vec<(u32, u32, f64)> = pts.iter().map(|p| (p.track, p.frame, p.x)).collect();
        assert_eq!(ids.iter().filter(|p| p.0 == 0).map(|p| p.1).collect::<Vec<_>>(), (0..10).collect::<Vec<_>>());
        assert_eq!(ids.iter().filter(|p| p.0 == 3).map(|p| p.1).collect::<Vec<_>>(), (10..20).collect::<Vec<_>>());
        assert!(ids.iter().filter(|p| p.0 == 3).all(|p| p.2 == 105.0));
        assert_eq!(ids.iter().filter(|p| p.0 == 1).count(), 20);
        assert_eq!(ids.iter().filter(|p| p.0 == 2).count(), 20);
        // a jump shared by the whole neighbourhood (the bed turning at the impact) is no swap
        let mut pts: Vec<TrackPoint> = (0..3u32)
            .flat_map(|t| {
                (0..20u32).map(move |k| {
                    let dx = if k < 10 { 0.0 } else { 5.0 };
                    point(t, k, 100.0 + 10.0 * f64::from(t) + dx, f64::from(k), if k < 10 { 90.0 } else { 45.0 })
                })
            })
            .collect();
        assert_eq!(split_swaps(&mut pts, &params), 0);
    }

    #[test]
    fn subnet_takes_the_least_total_squared_distance() {
        // track 0 predicted at (0,0), track 1 at (3,0); features at (2,0) and (5,0), search
        // range 3 (null link 9). Greedy by distance would link 1→(2,0) (d² 1) first and leave
        // track 0 unlinked (1 + 9); the exact subnet links 0→(2,0), 1→(5,0) (4 + 4).
        let cands = vec![vec![(0usize, 4.0)], vec![(0usize, 1.0), (1usize, 4.0)]];
        let a = solve(&cands, 2, 9.0);
        assert_eq!(a, vec![Some(0), Some(1)]);
    }

    #[test]
    fn net_velocity_cancels_the_oscillation_and_bridges_gaps() {
        // z = 2 mm · sin(2π f t) + v t, f = 10 Hz, 100 frames per cycle (dt 1 ms), v = −3 mm/s:
        // every window of two cycles (200 frames) sees the sine return, so Δz / 0.2 s = v,
        // though the sine's slope reaches 2 mm · 2π · 10 Hz = 0.13 m/s
        let (f, dt, v) = (10.0, 1e-3, -3e-3);
        let z = |k: u32| 2e-3 * (std::f64::consts::TAU * f * f64::from(k) * dt).sin() + v * f64::from(k) * dt;
        let pts: Vec<(u32, f64)> = (0..250).filter(|k| k % 7 != 3).map(|k| (k, z(k))).collect();
        let net = net_velocities([(0usize, pts.as_slice())], dt, 2.0 / f);
        // every 7th frame is missing and bridged linearly: the sine's curvature over the gap,
        // at most 2 mm · (2π · 10 Hz · 2 ms)² / 8 = 4e-6 m at a window's end, 2e-5 m/s over 0.2 s
        assert!((net.mean_m_s[0] - v).abs() < 2e-5, "{net:?}");
        assert_eq!(net.windows, [50, 0]);
        assert_eq!(net.tracks, [1, 0]);
        assert!(net.mean_m_s[1].is_nan() && net.std_err_m_s[0].is_nan());
        // a span that is not a whole number of frames (21.5) is interpolated between frames
        let lin: Vec<(u32, f64)> = (0..60).map(|k| (k, 1e-3 * f64::from(k))).collect();
        let n = net_velocities([(1usize, lin.as_slice())], 1e-3, 0.0215);
        assert!((n.mean_m_s[1] - 1.0).abs() < 1e-12, "{n:?}");
        // windows 0..=37: frame k + 21.5 must lie within frame 59
        assert_eq!(n.windows[1], 38);
        // too short a track gives no window
        let short: Vec<(u32, f64)> = (0..21).map(|k| (k, 0.0)).collect();
        assert_eq!(net_velocities([(0usize, short.as_slice())], 1e-3, 0.0215).windows, [0, 0]);
        // spans no series of frames holds (2 cycles at 1e-300 Hz), or none at all: no window
        for span in [2e300, f64::INFINITY, f64::NAN, 0.0, -1.0] {
            let n = net_velocities([(0usize, lin.as_slice())], 1e-3, span);
            assert_eq!(n.windows, [0, 0], "span {span}");
        }
    }

    #[test]
    fn net_velocity_weighs_windows_and_its_error_spreads_over_tracks() {
        // two tracks at constant speeds 1 and 4 m/s (span 1 frame): 3 windows and 1 window;
        // mean (3·1 + 1·4) / 4 = 1.75; standard error √(k/(k−1) Σ (n_i (m_i − M))²) / N with
        // k = 2: √(2 · (3·0.75)² + 2 · (1·2.25)²) / 4 = √20.25 / 4 = 1.125
        let a: Vec<(u32, f64)> = (0..4).map(|k| (k, f64::from(k))).collect();
        let b: Vec<(u32, f64)> = (0..2).map(|k| (k, 4.0 * f64::from(k))).collect();
        let n = net_velocities([(0usize, a.as_slice()), (0usize, b.as_slice())], 1.0, 1.0);
        assert_eq!(n.windows[0], 4);
        assert!((n.mean_m_s[0] - 1.75).abs() < 1e-12, "{n:?}");
        assert!((n.std_err_m_s[0] - 1.125).abs() < 1e-12, "{n:?}");
    }

    #[test]
    fn layer_stays_split_at_every_exit() {
        // sphere 0 (small) in the layer in frames 0-2 and 5, sphere 1 (large) in 1-3
        let inside = |k: usize, i: usize| if i == 0 { k <= 2 || k == 5 } else { (1..=3).contains(&k) };
        let stays = layer_stays(6, &[false, true], &|k, i| (10 * i + k) as f64, &inside);
        assert_eq!(
            stays,
            vec![
                (0, vec![(0, 0.0), (1, 1.0), (2, 2.0)]),
                (0, vec![(5, 5.0)]),
                (1, vec![(1, 11.0), (2, 12.0), (3, 13.0)]),
            ]
        );
    }

    #[test]
    fn wall_velocity_signs_and_classes() {
        // a large track rising 2 px/frame and a small one at rest, at 1000 px/m and 1 ms frames
        let mut pts = Vec::new();
        for k in 0..4u32 {
            pts.push(TrackPoint {
                track: 0,
                frame: k,
                x: 5.0,
                y: 50.0 - 2.0 * f64::from(k),
                class: SizeClass::Large,
                feature_class: SizeClass::Large,
                radius_px: 12.0,
                spot_area_px: 90.0,
            });
        }
        for k in 0..3u32 {
            pts.push(TrackPoint {
                track: 1,
                frame: k,
                x: 9.0,
                y: 20.0,
                class: SizeClass::Small,
                feature_class: SizeClass::Small,
                radius_px: 6.0,
                spot_area_px: 35.0,
            });
        }
        let v = wall_velocities(&pts, 0.001, 1000.0);
        assert!((v.mean_m_s[1] - 2.0).abs() < 1e-12);
        assert_eq!(v.mean_m_s[0], 0.0);
        assert_eq!(v.links, [2, 3]);
    }
}
