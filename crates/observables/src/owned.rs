//! `OwnedState`: owns the arrays a `StateView` borrows, to build views by hand (tests, or a final
//! state read back from a file).

use glam::DVec3;
use granseg_physics::{ContainerView, PlateView, Species, StateView};

/// Every particle array of a state, owned; [`OwnedState::view`] lends them out as a [`StateView`].
#[derive(Debug, Clone, PartialEq)]
pub struct OwnedState {
    /// Simulation time, in seconds.
    pub time_s: f64,
    /// Gravitational acceleration g, in m/s².
    pub gravity_m_s2: f64,
    /// Diameter d_L of the large species, in metres.
    pub d_large_m: f64,
    /// Mass m_L of a large particle, in kg.
    pub m_large_kg: f64,
    /// The plate.
    pub plate: PlateView,
    /// The container.
    pub container: ContainerView,
    /// Centres, in metres.
    pub positions_m: Vec<DVec3>,
    /// Velocities, in m/s.
    pub velocities_m_s: Vec<DVec3>,
    /// Angular velocities, in rad/s.
    pub angular_velocities_rad_s: Vec<DVec3>,
    /// Periodic images crossed.
    pub images: Vec<[i32; 3]>,
    /// Species.
    pub species: Vec<Species>,
    /// Radii, in metres.
    pub radii_m: Vec<f64>,
    /// Masses, in kg.
    pub masses_kg: Vec<f64>,
}

impl OwnedState {
    /// An empty state: plate at rest at z = 0 (also the floor), a box of `lx × ly × lz` metres,
    /// gravity `gravity_m_s2`, large species of diameter `d_large_m` and mass `m_large_kg`.
    pub fn empty(
        lx_m: f64,
        ly_m: f64,
        lz_m: f64,
        periodic_lateral: bool,
        gravity_m_s2: f64,
        d_large_m: f64,
        m_large_kg: f64,
    ) -> Self {
        OwnedState {
            time_s: 0.0,
            gravity_m_s2,
            d_large_m,
            m_large_kg,
            plate: PlateView { z_m: 0.0, velocity_m_s: 0.0, phase_rad: 0.0, amplitude_m: 0.0, frequency_hz: 0.0 },
            container: ContainerView { lx_m, ly_m, lz_m, periodic_lateral, periodic_z: false, floor_m: 0.0 },
            positions_m: Vec::new(),
            velocities_m_s: Vec::new(),
            angular_velocities_rad_s: Vec::new(),
            images: Vec::new(),
            species: Vec::new(),
            radii_m: Vec::new(),
            masses_kg: Vec::new(),
        }
    }

    /// The final state of a run (`RunOutput::final_state`) in the container of `validated`, with
    /// the masses of its sample.
    pub fn from_snapshot(snapshot: &granseg_physics::run::Snapshot, validated: &granseg_physics::Validated) -> Self {
        let (setup, sample) = (&validated.setup, &validated.sample);
        let mut s = OwnedState::empty(
            setup.width_m,
            setup.width_m,
            setup.height_m,
            setup.boundary != granseg_physics::Lateral::Walls,
            setup.gravity_m_s2,
            sample.d_large_m,
            sample.mass(sample.d_large_m),
        );
        s.time_s = snapshot.time_s;
        for i in 0..snapshot.positions_m.len() {
            let r = snapshot.radii_m[i];
            s.push(snapshot.species[i], r, sample.mass(2.0 * r), snapshot.positions_m[i], snapshot.velocities_m_s[i]);
        }
        s
    }

    /// Append one particle (no rotation, no images crossed).
    pub fn push(&mut self, species: Species, radius_m: f64, mass_kg: f64, position_m: DVec3, velocity_m_s: DVec3) {
        self.positions_m.push(position_m);
        self.velocities_m_s.push(velocity_m_s);
        self.angular_velocities_rad_s.push(DVec3::ZERO);
        self.images.push([0; 3]);
        self.species.push(species);
        self.radii_m.push(radius_m);
        self.masses_kg.push(mass_kg);
    }

    /// Borrow everything as a view.
    pub fn view(&self) -> StateView<'_> {
        StateView {
            time_s: self.time_s,
            gravity_m_s2: self.gravity_m_s2,
            d_large_m: self.d_large_m,
            m_large_kg: self.m_large_kg,
            plate: self.plate,
            container: self.container,
            positions_m: &self.positions_m,
            velocities_m_s: &self.velocities_m_s,
            angular_velocities_rad_s: &self.angular_velocities_rad_s,
            images: &self.images,
            species: &self.species,
            radii_m: &self.radii_m,
            masses_kg: &self.masses_kg,
        }
    }
}
