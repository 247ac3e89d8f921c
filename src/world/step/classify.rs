//! Stage 1, classify: the sleeping strategy's states from the last step's values (see
//! docs/sleeping.md), before any re-sorting, and the active set's upkeep that follows: members
//! that fell asleep are dropped once they are the majority, newcomers get their lists.

use super::super::FluidWorld;
use crate::fluid::{DEAD, ParticleState, flag};
use crate::params::SleepMode;
use crate::solver::eqs::Eqs;
use crate::solver::sleep;
use std::sync::atomic::Ordering;

/// Members that fell asleep are dropped from the active set (and the lists of the rest
/// rebuilt) once they exceed half of it plus this many: below that, skipping them in the
/// passes costs less than rebuilding.
const DEPARTED_SLACK: usize = 64;

impl FluidWorld {
    /// Classifies the members (sleeping on, valid lists, after the first step) and keeps the
    /// active set's lists in step with the result.
    pub(super) fn classify_stage(&mut self, eqs: &Eqs) {
        let sleeping = self.sleep != SleepMode::Off;
        self.active.stopped = sleep::Stopped::default();
        if !(sleeping && self.active.lists_valid && self.steps > 0) {
            // the rebuild takes the woken particles in
            let woken = std::mem::take(&mut self.active.woken);
            self.active.pending.extend(woken);
            return;
        }
        self.join_woken();
        let scales = sleep::Scales {
            g: self.gravity.length().max(1e-3),
            spacing: self.fluid.spacing,
            rho0: self.fluid.rest_density,
            support2: self.kernel.support() * self.kernel.support(),
        };
        let a = &mut self.active;
        (a.counts, a.stopped) = sleep::classify(
            &mut self.particles,
            &a.lists,
            &a.slots,
            &a.outside,
            &self.sleep,
            scales,
            self.last_dt,
            &mut a.newcomers,
            &mut a.found,
            &mut a.chunk_counts,
        );
        // before the members that fell asleep may be dropped below: their forces on measured
        // objects are kept (world/resting.rs)
        self.record_resting_reactions(eqs);
        let a = &mut self.active;
        // entries that fell asleep still sit in the active set (their lists are indexed by
        // position); once they are the majority, drop them and rebuild the lists of the rest,
        // so that the passes never iterate a mostly sleeping set
        let listed = a.counts.awake + a.counts.intermediate;
        let live = listed - a.newcomers.len().min(listed);
        let departed = a.slots.len().saturating_sub(live);
        let margin = a.drift.max(self.boundary.drift);
        if departed > a.slots.len() / 2 + DEPARTED_SLACK {
            let p = &self.particles;
            a.slots.retain(|&i| {
                let keep = p.state[i as usize] <= ParticleState::Intermediate as u8;
                if !keep {
                    p.flags[i as usize].fetch_and(!flag::LISTED, Ordering::Relaxed);
                }
                keep
            });
            self.build_lists(0, margin);
        }
        let a = &mut self.active;
        if !a.newcomers.is_empty() {
            let from = a.slots.len();
            for &i in &a.newcomers {
                self.particles.flags[i as usize].fetch_or(flag::LISTED, Ordering::Relaxed);
            }
            a.slots.extend_from_slice(&a.newcomers);
            self.build_lists(from, margin);
            self.mark_ring_of_flooded(from, margin);
        }
    }

    /// Particles the flood fill woke in this classification joined the active set without a
    /// list (members `from..`), so the classification could not mark their own sleeping
    /// neighbours; now that they have lists, those neighbours (within the support, not yet in
    /// the set) become Intermediate and join the set with their lists, in this same step. One
    /// ring: Intermediate particles mark nothing. Sequential, in the members' order.
    fn mark_ring_of_flooded(&mut self, from: usize, margin: f32) {
        let support2 = self.kernel.support() * self.kernel.support();
        let a = &mut self.active;
        let p = &mut self.particles;
        let ring_from = a.slots.len();
        for pos in from..ring_from {
            let i = a.slots[pos] as usize;
            if p.state[i] != ParticleState::Awake as u8 {
                continue;
            }
            let x = p.rows[i].pos();
            for &j in a.lists.of(pos).0 {
                let j = j as usize;
                if p.state[j] == ParticleState::Asleep as u8
                    && p.flags[j].load(Ordering::Relaxed) & flag::LISTED == 0
                    && (p.rows[j].pos() - x).length_squared() < support2
                {
                    p.state[j] = ParticleState::Intermediate as u8;
                    p.flags[j].fetch_or(flag::LISTED, Ordering::Relaxed);
                    a.slots.push(j as u32);
                }
            }
        }
        let ring = a.slots.len() - ring_from;
        if ring > 0 {
            a.counts.intermediate += ring;
            self.build_lists(ring_from, margin);
        }
    }

    /// The particles woken since the last step join the active set: each gets the `WOKEN`
    /// mark (Awake in this classification whatever its criteria), and those without lists are
    /// appended to the set with their lists built, so that the classification marks their
    /// sleeping neighbours Intermediate in this same step. No rebuild.
    fn join_woken(&mut self) {
        if self.active.woken.is_empty() {
            return;
        }
        let a = &mut self.active;
        let p = &self.particles;
        let from = a.slots.len();
        for &id in &a.woken {
            let Some(i) = p.index_of_id.get(id) else {
                continue;
            };
            if p.state[i as usize] == DEAD {
                continue;
            }
            let f = p.flags[i as usize].fetch_or(flag::WOKEN | flag::LISTED, Ordering::Relaxed);
            if f & flag::LISTED == 0 {
                a.slots.push(i);
            }
        }
        a.woken.clear();
        if a.slots.len() > from {
            let margin = a.drift.max(self.boundary.drift);
            self.build_lists(from, margin);
        }
    }
}
