//! The faces of an axis-aligned box: the side of a cell that a centre leaves through, and the
//! side wall that a sphere hits.

use glam::DVec3;

/// One of the six faces of an axis-aligned box: the lower or the upper side along an axis
/// (0 = x, 1 = y, 2 = z). One byte, as the pending event of every particle carries one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Face(u8);

impl Face {
    /// The lower x face, a placeholder where an event has no face.
    pub(super) const NONE: Face = Face(0);

    /// The face on the upper (`up`) or lower side along `axis`.
    #[inline(always)]
    pub(super) const fn new(axis: usize, up: bool) -> Face {
        Face((2 * axis + up as usize) as u8)
    }

    /// The axis the face is normal to.
    #[inline(always)]
    pub(super) const fn axis(self) -> usize {
        (self.0 / 2) as usize
    }

    /// Whether it is the upper side.
    #[inline(always)]
    pub(super) const fn up(self) -> bool {
        self.0 % 2 == 1
    }

    /// Its place in tables of the six faces (2 × axis + up).
    #[inline(always)]
    pub(super) const fn index(self) -> usize {
        self.0 as usize
    }

    /// The unit normal of a wall on this face, pointing into the box (+x for the lower x face).
    pub(super) fn inward_normal(self) -> DVec3 {
        let mut n = DVec3::ZERO;
        n[self.axis()] = if self.up() { -1.0 } else { 1.0 };
        n
    }
}

/// What a centre leaves in a crossing event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Level {
    /// A cell of the fine grid (every particle is tracked there).
    Fine,
    /// A cell of the coarse grid of the large spheres (two-grid mode).
    Coarse,
    /// Its neighbour-list box (list mode, `engine/neighbours.rs`); the face is not used.
    Box,
}

/// A move of a centre out of its cell or its neighbour-list box: through which face, of what.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Crossing {
    /// The face of the cell left.
    pub(super) face: Face,
    /// What it leaves.
    pub(super) level: Level,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_face_is_its_axis_and_side() {
        for axis in 0..3 {
            for up in [false, true] {
                let f = Face::new(axis, up);
                assert_eq!((f.axis(), f.up()), (axis, up));
                assert_eq!(f.index(), 2 * axis + up as usize);
            }
        }
        assert_eq!(Face::NONE, Face::new(0, false));
    }

    #[test]
    fn a_wall_normal_points_into_the_box() {
        assert_eq!(Face::new(0, false).inward_normal(), DVec3::X);
        assert_eq!(Face::new(0, true).inward_normal(), DVec3::NEG_X);
        assert_eq!(Face::new(1, false).inward_normal(), DVec3::Y);
        assert_eq!(Face::new(1, true).inward_normal(), DVec3::NEG_Y);
        assert_eq!(Face::new(2, true).inward_normal(), DVec3::NEG_Z);
    }
}
