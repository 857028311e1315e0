//! Plain inputs: spheres, the square tube, the two particle sizes, and orthographic cameras.

use crate::error::{Error, Result, positive};

/// A sphere as the renderer sees it: centre and radius in metres, and an id that the id buffer
/// reports. The crate attaches no physics meaning to it; the class (small or large) follows from
/// the radius through [`Sizes::classify_diameter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Centre `[x, y, z]` in metres; z points up, the tube's axis.
    pub center: [f64; 3],
    /// Radius in metres.
    pub radius: f64,
    /// Identifier, unique within one rendered set; [`crate::NO_ID`] is reserved.
    pub id: u32,
}

impl Sphere {
    /// Checks that all coordinates are finite and the radius is finite and positive.
    pub fn check(&self) -> Result<()> {
        for (field, value) in [("x", self.center[0]), ("y", self.center[1]), ("z", self.center[2])] {
            if !value.is_finite() {
                return Err(Error::InvalidSphere { id: self.id, field, value });
            }
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(Error::InvalidSphere { id: self.id, field: "radius", value: self.radius });
        }
        Ok(())
    }
}

/// The cross-section of the square tube: the interior is `[0, lx] × [0, ly]` in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Container {
    /// Interior width along x, metres.
    pub lx: f64,
    /// Interior width along y, metres.
    pub ly: f64,
}

impl Container {
    /// The experiment's tube: 25 mm × 25 mm.
    pub const PAPER: Container = Container { lx: 0.025, ly: 0.025 };
}

/// Which of the two particle classes a sphere or a detection belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SizeClass {
    /// The small species (diameter `d_small`).
    Small,
    /// The large species (diameter `d_large`).
    Large,
}

impl SizeClass {
    /// `"small"` or `"large"`, as written in CSV files.
    pub fn as_str(self) -> &'static str {
        match self {
            SizeClass::Small => "small",
            SizeClass::Large => "large",
        }
    }
}

/// The two diameters of a binary mixture, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sizes {
    /// Diameter of the large spheres, `d_L`.
    pub d_large: f64,
    /// Diameter of the small spheres, `d_S`.
    pub d_small: f64,
}

impl Sizes {
    /// The typical sample of the paper: d_L = 2.38 mm, d_S = 1.19 mm (ratio 2).
    pub const PAPER: Sizes = Sizes { d_large: 2.38e-3, d_small: 1.19e-3 };

    /// Checks both diameters are positive and `d_small < d_large`.
    pub fn check(&self) -> Result<()> {
        positive("d_large", self.d_large)?;
        positive("d_small", self.d_small)?;
        if self.d_small >= self.d_large {
            return Err(Error::InvalidParameter {
                field: "d_small",
                value: self.d_small,
                reason: "must be smaller than d_large",
            });
        }
        Ok(())
    }

    /// Class of a sphere of diameter `d`: large if `d` exceeds the mean of the two diameters.
    pub fn classify_diameter(&self, d: f64) -> SizeClass {
        if d > 0.5 * (self.d_large + self.d_small) { SizeClass::Large } else { SizeClass::Small }
    }

    /// Diameter of a class, metres.
    pub fn diameter(&self, class: SizeClass) -> f64 {
        match class {
            SizeClass::Small => self.d_small,
            SizeClass::Large => self.d_large,
        }
    }

    /// Scale in pixels per metre for a scale given in pixels per `d_L` (the paper's unit).
    pub fn px_per_metre(&self, px_per_d_large: f64) -> f64 {
        px_per_d_large / self.d_large
    }
}

/// Direction of an orthographic camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// Looking down (−z) onto the top surface. Image right = +x, image up = +y.
    Top,
    /// Looking up (+z) through the plate, as the experiment's mirror does. Image right = +x,
    /// image up = +y, so a point (x, y) lands on the same pixel as in the top view (the mirror
    /// image of a camera below the plate; that is what the mirror delivers).
    Bottom,
    /// Looking at the side wall y = 0 from outside (+y). Image right = +x, image up = +z.
    Side,
}

/// An orthographic camera: a view direction, a scale and a window in world units.
///
/// World points map to view coordinates `(u, v, depth)`: `u` to the image's right, `v` up, and
/// `depth` towards the camera (larger depth is nearer). Pixel coordinates are continuous,
/// `col = (u − u_min)·s`, `row = (v_max − v)·s`, so pixel `(i, j)` covers `[i, i+1) × [j, j+1)`
/// and its centre is at `(i + ½, j + ½)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// View direction.
    pub view: View,
    /// Scale, pixels per metre.
    pub px_per_metre: f64,
    /// World coordinate `u` at the image's left edge, metres.
    pub u_min: f64,
    /// World coordinate `v` at the image's top edge, metres.
    pub v_max: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl Camera {
    /// A camera whose window spans `u ∈ [u_min, u_max]`, `v ∈ [v_min, v_max]` (metres); the
    /// pixel count is rounded to the nearest integer.
    pub fn with_window(view: View, u: [f64; 2], v: [f64; 2], px_per_metre: f64) -> Result<Camera> {
        positive("px_per_metre", px_per_metre)?;
        let w = positive("window width", u[1] - u[0])? * px_per_metre;
        let h = positive("window height", v[1] - v[0])? * px_per_metre;
        if w > 32768.0 || h > 32768.0 {
            return Err(Error::InvalidParameter {
                field: "image size (px)",
                value: w.max(h),
                reason: "must be at most 32768 px",
            });
        }
        Ok(Camera {
            view,
            px_per_metre,
            u_min: u[0],
            v_max: v[1],
            width: (w.round() as u32).max(1),
            height: (h.round() as u32).max(1),
        })
    }

    /// Top view of the whole cross-section of `container`.
    pub fn top(container: Container, px_per_metre: f64) -> Result<Camera> {
        Camera::with_window(View::Top, [0.0, container.lx], [0.0, container.ly], px_per_metre)
    }

    /// Bottom view of the whole cross-section of `container`.
    pub fn bottom(container: Container, px_per_metre: f64) -> Result<Camera> {
        Camera::with_window(View::Bottom, [0.0, container.lx], [0.0, container.ly], px_per_metre)
    }

    /// Side view of the wall y = 0 between heights `z_min` and `z_max` (metres).
    pub fn side(container: Container, z: [f64; 2], px_per_metre: f64) -> Result<Camera> {
        Camera::with_window(View::Side, [0.0, container.lx], z, px_per_metre)
    }

    /// View coordinates `(u, v, depth)` of a world point, metres.
    pub fn to_view(&self, p: [f64; 3]) -> [f64; 3] {
        match self.view {
            View::Top => [p[0], p[1], p[2]],
            View::Bottom => [p[0], p[1], -p[2]],
            View::Side => [p[0], p[2], -p[1]],
        }
    }

    /// Continuous pixel coordinates `(col, row)` and the depth (metres) of a world point.
    pub fn project(&self, p: [f64; 3]) -> [f64; 3] {
        let [u, v, d] = self.to_view(p);
        [(u - self.u_min) * self.px_per_metre, (self.v_max - v) * self.px_per_metre, d]
    }

    /// True if the continuous pixel position lies inside the image.
    pub fn contains(&self, col: f64, row: f64) -> bool {
        col >= 0.0 && row >= 0.0 && col < self.width as f64 && row < self.height as f64
    }
}
