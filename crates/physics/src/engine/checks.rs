//! The paranoid checks: no sphere overlaps another or a boundary beyond
//! [`OVERLAP_TOLERANCE`], after every event (paranoid mode) and at construction.

use glam::DVec3;

use super::Engine;
use super::scan::Visitor;
use crate::boundary::Lateral;
use crate::error::EngineError;
use crate::event::EventKind;

/// Overlap allowed before paranoid mode reports one, relative to the contact distance.
pub const OVERLAP_TOLERANCE: f64 = 1e-9;

/// The worst overlap of a sphere at `r` of radius `radius` with its neighbours.
pub(super) struct OverlapSearch {
    /// The particle itself, which the scan shows too.
    me: usize,
    r: DVec3,
    radius: f64,
    worst: (f64, Option<usize>),
}

impl Visitor for OverlapSearch {
    fn see(&mut self, e: &Engine, j: usize, _shift: DVec3) {
        if j == self.me {
            return;
        }
        let sigma = self.radius + e.kin[j].radius;
        let d = e.minimum_image(self.r - e.position_now(j)).length();
        let overlap = (sigma - d) / sigma;
        if overlap > self.worst.0 {
            self.worst = (overlap, Some(j));
        }
    }
}

impl Engine {
    /// Position of particle `i` at the current time without changing its stored state.
    #[inline]
    pub(super) fn position_now(&self, i: usize) -> DVec3 {
        let k = &self.kin[i];
        let dt = self.time - k.t;
        let mut r = k.r + k.v * dt;
        r.z -= 0.5 * self.gravity * dt * dt;
        r
    }

    /// Largest relative overlap of particle `i` with any neighbour or boundary, and with whom
    /// (`None` for a boundary).
    pub(super) fn worst_overlap(&self, i: usize) -> (f64, Option<usize>) {
        let ri = self.position_now(i);
        let rad = self.kin[i].radius;
        let mut worst = (0.0, None);
        let mut search = OverlapSearch { me: i, r: ri, radius: rad, worst };
        match self.lists() {
            Some(nb) => self.visit_list(i, nb, &mut search),
            None => self.visit(i, None, &mut search),
        }
        worst = search.worst;
        let mut boundary = |gap: f64| {
            let overlap = -gap / (2.0 * rad);
            if overlap > worst.0 {
                worst = (overlap, None);
            }
        };
        if self.setup.boundary == Lateral::Walls {
            let w = self.setup.width_m;
            boundary(ri.x - rad);
            boundary(w - rad - ri.x);
            boundary(ri.y - rad);
            boundary(w - rad - ri.y);
        }
        if self.setup.boundary != Lateral::PeriodicBox {
            let zp = self.drive.z(self.time);
            boundary(ri.z - rad - zp);
            boundary(self.setup.height_m + zp - rad - ri.z);
        }
        worst
    }

    pub(super) fn overlap_error(&self, i: usize, worst: (f64, Option<usize>), kind: EventKind) -> EngineError {
        EngineError::Overlap {
            time: self.time,
            particle: self.label[i] as usize,
            partner: worst.1.map(|j| self.label[j] as usize),
            relative_overlap: worst.0,
            last_event: kind,
        }
    }

    pub(super) fn paranoid_check(&mut self, i: usize, j: Option<usize>, kind: EventKind) -> Result<(), EngineError> {
        if !self.setup.paranoid {
            return Ok(());
        }
        for p in std::iter::once(i).chain(j) {
            let worst = self.worst_overlap(p);
            if worst.0 > OVERLAP_TOLERANCE {
                return Err(self.overlap_error(p, worst, kind));
            }
        }
        if self.paranoid_countdown == 0 {
            self.paranoid_countdown = 1000;
            self.check_all_overlaps()?;
        }
        self.paranoid_countdown -= 1;
        Ok(())
    }

    /// Check every particle for overlaps beyond [`OVERLAP_TOLERANCE`].
    pub fn check_all_overlaps(&self) -> Result<(), EngineError> {
        for &i in &self.slot {
            let i = i as usize;
            let worst = self.worst_overlap(i);
            if worst.0 > OVERLAP_TOLERANCE {
                return Err(self.overlap_error(i, worst, EventKind::None));
            }
        }
        Ok(())
    }
}
