//! Stage 7, solids: the safety net behind sampled boundaries. A particle that ended the
//! integration inside a boundary object's solid (a fast splash that passed the samples) is put
//! back out, and the momentum removed from it is handed to the object (see
//! `solver::solids`).

use super::super::FluidWorld;
use crate::error::{SphError, SphResult};
use crate::solver::lists::ActiveView;
use crate::solver::solids::{self, Solid, SolidLimits, SolidObjects, SolidOutcome};
use crate::world::ParticleId;

impl FluidWorld {
    /// Runs the solid pass at the end-of-step poses; on a non-finite result, undoes the
    /// integration and returns the error.
    pub(super) fn solid_stage(&mut self, dt: f32) -> SphResult<SolidOutcome> {
        if self.boundary.n_solids == 0 {
            return Ok(SolidOutcome::default());
        }
        let b = &mut self.boundary;
        let objects = &b.objects;
        let solid_of = |k: u32| {
            objects[k as usize].as_ref().and_then(|o| {
                // the particles' positions are those at the end of the step: so is the solid's
                // (a moving solid would otherwise swallow what it sweeps over)
                o.solid.as_ref().map(|shape| {
                    let motion = if o.moving {
                        o.motion.advanced(dt)
                    } else {
                        o.motion
                    };
                    Solid {
                        shape: shape.as_ref(),
                        pose: motion.pose,
                        motion,
                    }
                })
            })
        };
        let p = &mut self.particles;
        let outcome = solids::solid_pass(
            &mut p.rows,
            &SolidObjects {
                rows: &b.rows,
                owner: &b.owner,
                measure: &b.measure,
                centers: &b.centers,
            },
            &solid_of,
            ActiveView {
                slots: &self.active.slots,
                lists: &self.active.lists,
                state: &p.state,
            },
            SolidLimits {
                mass: self.fluid.particle_mass(),
                standoff: 0.25 * self.fluid.spacing,
                near: (crate::boundary::SAMPLE_INSET + 0.4) * self.fluid.spacing,
            },
            &mut b.reaction_scratch,
            &mut b.solid_impulses,
        );
        if outcome.moved == 0 {
            return Ok(outcome);
        }
        if b.n_measured > 0 {
            // the momentum the pass removed reaches the objects as a force over this step
            let inv_dt = 1.0 / dt as f64;
            for (r, j) in b.reactions.iter_mut().zip(&b.solid_impulses) {
                for (a, m) in r.iter_mut().zip(j) {
                    *a += m * inv_dt;
                }
            }
        }
        self.check_after_solids()?;
        Ok(outcome)
    }

    /// Returns the error for the first member the solid pass left with a non-finite position
    /// or velocity, after undoing the integration (positions and velocities as at the start of
    /// the substep).
    fn check_after_solids(&mut self) -> SphResult<()> {
        let p = &self.particles;
        let bad = self
            .active
            .slots
            .iter()
            .map(|&i| i as usize)
            .find(|&i| !(p.rows[i].pos().is_finite() && p.rows[i].vel().is_finite()));
        let Some(i) = bad else { return Ok(()) };
        let id = p.id[i];
        self.undo_integration();
        Err(SphError::NonFinite {
            id: ParticleId::from_raw(id),
            what: "got a non-finite position or velocity from the solid pass".into(),
            step: self.steps,
            time: self.time,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::error::SphError;
    use crate::math::Vector;
    use crate::{BoundaryOptions, FluidWorld};

    fn bits(w: &FluidWorld) -> Vec<[u32; 8]> {
        w.particles
            .rows
            .iter()
            .map(|r| r.0.map(f32::to_bits))
            .collect()
    }

    /// A non-finite value found after the solid pass undoes the step's integration: every
    /// row (position, velocity and the packed density and pressure) is back to its value at
    /// the start of the substep (the error contract, docs/architecture.md). The solid pass
    /// cannot be made to produce one through the public API, so the test runs the stages up to
    /// integration and corrupts a row as a failing pass would.
    #[test]
    fn solid_failure_undoes_integration() {
        let mut w = FluidWorld::builder().spacing(0.05).build().unwrap();
        w.add_box_tank(
            Vector::ZERO,
            Vector::new(0.5, 0.5, 0.5),
            BoundaryOptions::default(),
        )
        .unwrap();
        w.add_block(Vector::ZERO, Vector::new(0.2, 0.2, 0.2))
            .unwrap();
        for _ in 0..5 {
            w.substep(1e-3).unwrap();
        }
        let c_s = w.prepare();
        let eqs = w.eqs(c_s);
        w.classify_stage(&eqs);
        w.neighbour_stage();
        w.density_stage(&eqs);
        let a_max = w.force_stage(&eqs).unwrap();
        let (dt, _) = w.time_step_stage(c_s, a_max, 1e-3);
        let before = bits(&w);
        w.integrate_stage(dt, a_max).unwrap();
        assert!(w.boundary.n_solids > 0, "the tank is a solid");
        let moved = bits(&w).iter().zip(&before).filter(|(a, b)| a != b).count();
        assert!(moved > 0, "integration moved particles");
        let victim = w.active.slots[3] as usize;
        w.particles.rows[victim].set_vel(Vector::new(f32::NAN, 0.0, 0.0));
        match w.check_after_solids() {
            Err(SphError::NonFinite { id, .. }) => assert_eq!(id.index(), w.particles.id[victim]),
            other => panic!("expected NonFinite, got {other:?}"),
        }
        assert!(bits(&w) == before, "every row restored");
    }
}
