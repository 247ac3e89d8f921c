//! Stage 4, forces: the acceleration of every Awake member (pressure, viscosity, gravity, the
//! boundary samples' and walls' terms), the fluid's force and torque on every measured
//! boundary object (the same pair terms, negated), and the check that every value is finite.

use super::super::FluidWorld;
use crate::error::SphError;
use crate::fluid::ParticleState;
use crate::math::Vector;
use crate::solver::eqs::{BoundaryView, Eqs, FluidView};
use crate::solver::lists::ActiveView;
use crate::solver::neighbors::CHUNK;
use crate::solver::reaction::{self, Objects};
use crate::solver::wcsph;
use crate::world::ParticleId;

impl FluidWorld {
    /// Accelerations and reactions; returns the largest acceleration, or the error for the
    /// lowest-id particle whose state or acceleration is not finite (nothing has moved yet).
    pub(super) fn force_stage(&mut self, eqs: &Eqs) -> Result<f32, SphError> {
        let p = &mut self.particles;
        let a = &self.active;
        let b = &mut self.boundary;
        let fluid = FluidView {
            rows: &p.rows,
            density: &p.density,
            pressure: &p.pressure,
            mean_dist: &p.mean_dist,
        };
        let active = ActiveView {
            slots: &a.slots,
            lists: &a.lists,
            state: &p.state,
        };
        wcsph::force_pass(
            eqs,
            fluid,
            b.view(),
            active,
            &b.walls,
            &mut p.acc,
            &mut self.chunk_forces,
        );
        if b.n_measured > 0 {
            b.centers.clear();
            b.centers.extend(
                b.objects
                    .iter()
                    .map(|o| o.as_ref().map_or(Vector::ZERO, |o| o.motion.center_of_mass)),
            );
            reaction::reaction_pass(
                eqs,
                fluid,
                BoundaryView {
                    rows: &b.rows,
                    normals: &b.normals,
                    depths: &b.depths,
                },
                &Objects {
                    owner: &b.owner,
                    measure: &b.measure,
                    centers: &b.centers,
                },
                active,
                &mut b.reaction_scratch,
                &mut b.reactions,
            );
            self.add_resting_reactions();
        } else if !b.resting.entries.is_empty() {
            b.resting.entries.clear();
            b.resting.dirty = true;
        }
        self.detach_ghosts();
        if let Some(bad) = self.first_bad() {
            return Err(bad);
        }
        Ok(self
            .chunk_forces
            .iter()
            .map(|c| c.a_max)
            .fold(0.0f32, f32::max))
    }

    /// The error for the lowest-id particle the force pass flagged, if any.
    fn first_bad(&self) -> Option<SphError> {
        let p = &self.particles;
        // a chunk flags only its first bad particle; scan the flagged chunks fully. A particle
        // whose own position or velocity is non-finite is the cause; its neighbours' non-finite
        // accelerations are the effect, blamed only when no particle's own state is bad.
        let mut own: Option<(u32, usize)> = None;
        let mut effect: Option<(u32, usize)> = None;
        for (c, cf) in self.chunk_forces.iter().enumerate() {
            if cf.bad.is_none() {
                continue;
            }
            let begin = c * CHUNK;
            let end = (begin + CHUNK).min(self.active.slots.len());
            for &i in &self.active.slots[begin..end] {
                let i = i as usize;
                if p.state[i] != ParticleState::Awake as u8 {
                    continue;
                }
                let id = p.id[i];
                if !(p.rows[i].pos().is_finite() && p.rows[i].vel().is_finite()) {
                    if own.is_none_or(|(b, _)| id < b) {
                        own = Some((id, i));
                    }
                } else if !(p.acc[i].is_finite() && p.density[i].is_finite())
                    && effect.is_none_or(|(b, _)| id < b)
                {
                    effect = Some((id, i));
                }
            }
        }
        let (id, i) = own.or(effect)?;
        let r = &p.rows[i];
        let what = if !r.pos().is_finite() {
            format!("has position {:?}", r.pos())
        } else if !r.vel().is_finite() {
            format!("has velocity {:?}", r.vel())
        } else {
            format!(
                "got acceleration {:?} (density {}, pressure {}), from a non-finite neighbour or parameter",
                p.acc[i], p.density[i], p.pressure[i]
            )
        };
        Some(SphError::NonFinite {
            id: ParticleId::from_raw(id),
            what,
            step: self.steps,
            time: self.time,
        })
    }
}
