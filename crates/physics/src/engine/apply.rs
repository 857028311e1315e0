//! Applying an event: free flight to its time, the collision rules (pair, side wall, plate,
//! lid) and the move of a centre into the next cell.

use super::Engine;
use super::face::{Crossing, Face, Level};
use crate::collision::{self, Body};
use crate::event::EventKind;
use glam::DVec3;

impl Engine {
    /// Free flight of particle `i` from its own time to the current time.
    #[inline]
    pub(super) fn advance(&mut self, i: usize) {
        let k = &mut self.kin[i];
        let dt = self.time - k.t;
        if dt != 0.0 {
            k.r += k.v * dt;
            k.r.z -= 0.5 * self.gravity * dt * dt;
            k.v.z -= self.gravity * dt;
            k.t = self.time;
        }
    }

    /// Bring every particle to the current time.
    pub(super) fn synchronise(&mut self) {
        for i in 0..self.kin.len() {
            self.advance(i);
        }
    }

    pub(super) fn body(&self, i: usize) -> Body {
        Body { v: self.kin[i].v, w: self.omega[i], m: self.mass[i], r: self.kin[i].radius }
    }

    pub(super) fn set_body(&mut self, i: usize, b: &Body) {
        self.kin[i].v = b.v;
        self.omega[i] = b.w;
    }

    /// Normal restitution for a contact with normal approach speed `v_n` and length scale `d`.
    pub(super) fn restitution(&self, e: f64, v_n: f64, d: f64, tc_active: bool) -> f64 {
        if tc_active {
            return 1.0;
        }
        if self.setup.velocity_dependent { collision::restitution(e, v_n, (self.gravity * d).sqrt()) } else { e }
    }

    pub(super) fn tc_active(&self, i: usize) -> bool {
        self.setup.tc_s > 0.0 && self.time - self.last_collision[i] < self.setup.tc_s
    }

    pub(super) fn collide_pair(&mut self, i: usize, j: usize) {
        let r_ij = self.minimum_image(self.kin[i].r - self.kin[j].r);
        let n = r_ij.normalize();
        let (mut a, mut b) = (self.body(i), self.body(j));
        let g = collision::pair_contact_velocity(n, &a, &b);
        let v_n = -g.dot(n);
        if v_n > 0.0 {
            let tc = self.tc_active(i) || self.tc_active(j);
            let e = self.restitution(self.setup.particle.e_normal, v_n, a.r + b.r, tc);
            let m = collision::reduced_mass(a.m, b.m);
            let (jv, _) = collision::walton_impulse(n, g, m, m * (1.0 + e) * v_n, &self.setup.particle);
            collision::apply_pair(n, jv, &mut a, &mut b);
            self.set_body(i, &a);
            self.set_body(j, &b);
            self.virial += r_ij.dot(jv);
        }
        self.count[i] = self.count[i].wrapping_add(1);
        self.count[j] = self.count[j].wrapping_add(1);
        self.last_collision[i] = self.time;
        self.last_collision[j] = self.time;
    }

    pub(super) fn collide_wall(&mut self, i: usize, kind: EventKind, face: Face) {
        let (n, v_wall) = match kind {
            EventKind::Plate => (DVec3::Z, DVec3::new(0.0, 0.0, self.drive.velocity(self.time))),
            EventKind::Lid => (DVec3::NEG_Z, DVec3::new(0.0, 0.0, self.drive.velocity(self.time))),
            _ => {
                // Side walls move with the container.
                let n = face.inward_normal();
                (n, DVec3::new(0.0, 0.0, self.drive.velocity(self.time)))
            }
        };
        let mut a = self.body(i);
        let g = collision::wall_contact_velocity(n, &a, v_wall);
        let v_n = -g.dot(n);
        match kind {
            EventKind::Plate => self.counts.plate += 1,
            EventKind::Lid => self.counts.lid += 1,
            _ => self.counts.wall += 1,
        }
        if v_n > 0.0 || kind == EventKind::Plate {
            let tc = self.tc_active(i);
            let surface = if kind == EventKind::Plate { self.setup.plate } else { self.setup.wall };
            let e = self.restitution(surface.e_normal, v_n, 2.0 * a.r, tc);
            let mut v_out = e * v_n;
            if kind == EventKind::Plate && v_out < self.setup.rest_speed_m_s {
                // Resting-contact rule: a sphere never leaves the plate slower than the rest speed.
                self.counts.plate_resting += 1;
                v_out = self.setup.rest_speed_m_s;
            }
            let (jv, _) = collision::walton_impulse(n, g, a.m, a.m * (v_n + v_out), &surface);
            collision::apply_wall(n, jv, &mut a);
            self.set_body(i, &a);
        }
        self.count[i] = self.count[i].wrapping_add(1);
        self.last_collision[i] = self.time;
    }

    /// Move particle `i` into the next cell of the grid of `crossing`. Returns true when the whole
    /// region must be scanned again: after a coarse crossing (small spheres test a large one by its coarse cell, so those that came into range while
    /// it was in the old coarse cell have not tested it in the new one), and when both grids
    /// changed (a large particle wrapping around a periodic axis).
    pub(super) fn cross_cell(&mut self, i: usize, crossing: Crossing) -> bool {
        let Crossing { face, level } = crossing;
        let coarse = level == Level::Coarse;
        let (axis, up) = (face.axis(), face.up());
        let wrap = if coarse { self.coarse.step(i, axis, up) } else { self.fine.step(i, axis, up) };
        if wrap != 0 {
            self.kin[i].r[axis] -= wrap as f64 * self.box_len[axis];
            self.images[i][axis] += wrap;
            if self.big[i] {
                // The other grid's edge is the same box edge: move there too.
                let other = if coarse { &mut self.fine } else { &mut self.coarse };
                let to = if wrap > 0 { 0 } else { other.n[axis] as u32 - 1 };
                other.set_coord(i, axis, to);
                return true;
            }
        }
        coarse
    }
}
