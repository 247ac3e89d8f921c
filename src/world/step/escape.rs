//! Stage 8, escape: particles that left the world's domain ([`crate::SolverParams::domain`])
//! are removed and counted, so that a splash out of an open tank does not fall forever (its
//! speed would shrink every later time step and its position grow the grid's box).

use super::super::FluidWorld;
use crate::error::SphResult;
use crate::fluid::ParticleState;
use crate::world::ParticleId;
use rayon::prelude::*;

impl FluidWorld {
    /// Removes the Awake members outside the domain (only Awake particles move); returns how
    /// many. Without a domain it does nothing.
    pub(super) fn escape_stage(&mut self) -> SphResult<usize> {
        let Some(domain) = self.solver.domain else {
            return Ok(0);
        };
        let p = &self.particles;
        let awake = ParticleState::Awake as u8;
        let outside = |&i: &u32| {
            let i = i as usize;
            p.state[i] == awake && !domain.contains(p.rows[i].pos())
        };
        let slots = &self.active.slots;
        if !slots.par_iter().any(outside) {
            return Ok(0);
        }
        let ids: Vec<ParticleId> = slots
            .iter()
            .filter(|i| outside(i))
            .map(|&i| ParticleId::from_raw(p.id[i as usize]))
            .collect();
        self.remove_particles(&ids)?;
        self.escaped += ids.len() as u64;
        Ok(ids.len())
    }
}
