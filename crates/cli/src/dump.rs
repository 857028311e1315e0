//! `granseg run --dump traj.xyz`: an observer that writes extended XYZ frames (species, radius,
//! velocity, angular velocity) that OVITO and ASE read.

use std::fs::File;
use std::io::{BufWriter, Write};

use granseg_physics::{Observer, Sampling, Species, StateView};

/// Writes one extended XYZ frame per sample. Lengths in metres, velocities in m/s.
pub struct XyzDump {
    out: BufWriter<File>,
    sampling: Sampling,
    /// First write error, reported after the run (observers cannot fail the engine).
    pub error: Option<std::io::Error>,
    /// Frames written.
    pub frames: u64,
}

impl XyzDump {
    /// Create (truncate) the file.
    pub fn create(path: &std::path::Path, sampling: Sampling) -> std::io::Result<Self> {
        Ok(XyzDump { out: BufWriter::new(File::create(path)?), sampling, error: None, frames: 0 })
    }

    fn frame(&mut self, v: &StateView<'_>) -> std::io::Result<()> {
        let c = &v.container;
        let pbc = if c.periodic_z {
            "T T T"
        } else if c.periodic_lateral {
            "T T F"
        } else {
            "F F F"
        };
        writeln!(self.out, "{}", v.len())?;
        writeln!(
            self.out,
            "Lattice=\"{} 0 0 0 {} 0 0 0 {}\" Origin=\"0 0 0\" pbc=\"{pbc}\" \
             Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3:omega:R:3 Time={} plate_z={} units=SI",
            c.lx_m, c.ly_m, c.lz_m, v.time_s, v.plate.z_m
        )?;
        for i in 0..v.len() {
            let (p, u, w) = (v.positions_m[i], v.velocities_m_s[i], v.angular_velocities_rad_s[i]);
            let s = if v.species[i] == Species::Large { "L" } else { "S" };
            writeln!(
                self.out,
                "{s} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
                p.x, p.y, p.z, v.radii_m[i], u.x, u.y, u.z, w.x, w.y, w.z
            )?;
        }
        self.frames += 1;
        Ok(())
    }

    /// Flush the file; returns the first error of the run, if any.
    pub fn finish(mut self) -> std::io::Result<u64> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.out.flush()?;
        Ok(self.frames)
    }
}

impl Observer for XyzDump {
    fn sampling(&self) -> Sampling {
        self.sampling
    }

    fn observe(&mut self, view: &StateView<'_>) {
        if self.error.is_none()
            && let Err(e) = self.frame(view)
        {
            self.error = Some(e);
        }
    }
}
