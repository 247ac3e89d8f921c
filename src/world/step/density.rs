//! Stage 3, density: density and pressure of the Awake and Intermediate members (Tait
//! equation), the centroid distance the sleeping strategy reads, and the packed values the
//! force pass reads; the periodic ghosts take their images' values.

use super::super::{FluidWorld, periodic};
use crate::params::SleepMode;
use crate::solver::eqs::Eqs;
use crate::solver::wcsph;

impl FluidWorld {
    /// Density, pressure and the packed force inputs of the members.
    pub(super) fn density_stage(&mut self, eqs: &Eqs) {
        let centroid = match self.sleep {
            SleepMode::Off => wcsph::Centroid::None,
            SleepMode::Paper(_) => wcsph::Centroid::WithBoundary { every_member: true },
            SleepMode::Adaptive(_) => wcsph::Centroid::WithBoundary {
                every_member: false,
            },
        };
        let p = &mut self.particles;
        let a = &self.active;
        wcsph::density_pass(
            eqs,
            &p.rows,
            &self.boundary.rows,
            &a.lists,
            &a.slots,
            &p.state,
            centroid,
            &self.boundary.walls,
            wcsph::DensityOut {
                density: &mut p.density,
                pressure: &mut p.pressure,
                mean_dist: &mut p.mean_dist,
                centroid_dist: &mut p.sleep.d,
                centroid_ref: &mut p.sleep.d_ref,
                neighbours: &mut p.sleep.neighbours,
            },
        );
        wcsph::pack_pass(&mut p.rows, &p.density, &p.pressure, &a.slots, &p.state);
        if self.ghosts.attached {
            periodic::refresh(&self.ghosts, p);
        }
    }
}
