//! The forces of sleeping fluid on measured boundary objects.
//!
//! An Asleep particle has no neighbour list and is skipped by the reaction pass, yet it still
//! presses on the objects next to it: a floating body in a sleeping pool is held up by it, and
//! a fixed, measured floor carries its weight. When a member of the active set falls asleep
//! (`flag::FELL_ASLEEP`, set by the classification), its force on each measured object is
//! computed once with the same pair term as the reaction pass, from its stored pressure and
//! density, and kept as an entry `(particle id, object, wrench)`. Nothing it depends on changes
//! while it sleeps: it does not move and its pressure is frozen, and an object whose samples
//! move wakes the fluid it reaches ([`FluidWorld::wake_near_boundary`]), which drops its
//! entries. Entries of particles that are no longer Asleep (or gone), and of objects that no
//! longer measure, are dropped at every step; the totals are re-summed, in entry order and in
//! `f64`, only when entries changed: the result depends neither on the thread count nor on the
//! order of wakes. See docs/coupling.md, "Two sleeping systems".

use super::FluidWorld;
use crate::fluid::{NO_INDEX, ParticleState, flag};
use crate::math::Vector;
use crate::solver::eqs::{BoundaryPairInput, Eqs};
use crate::solver::reaction::{Wrench, pair_wrench};
use std::sync::atomic::Ordering;

/// One sleeping particle's force on one object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct RestingEntry {
    /// The particle's id.
    pub id: u32,
    /// The object's index.
    pub obj: u32,
    /// Force (0..3) and torque about the object's centre of mass (3..6).
    pub wrench: Wrench,
}

/// The entries and their per-object totals.
#[derive(Debug, Default)]
pub(super) struct RestingReactions {
    /// In recording order.
    pub entries: Vec<RestingEntry>,
    /// Sum per object (indexed like the objects).
    pub totals: Vec<Wrench>,
    /// Entries per object (as `totals`).
    pub counts: Vec<u32>,
    /// `totals` must be re-summed.
    pub dirty: bool,
}

impl RestingReactions {
    /// Re-sums the totals if entries changed, for `objects` objects.
    fn resum(&mut self, objects: usize) {
        if !self.dirty && self.totals.len() == objects {
            return;
        }
        self.totals.clear();
        self.totals.resize(objects, [0.0; 6]);
        self.counts.clear();
        self.counts.resize(objects, 0);
        for e in &self.entries {
            if let Some(t) = self.totals.get_mut(e.obj as usize) {
                self.counts[e.obj as usize] += 1;
                for (s, v) in t.iter_mut().zip(&e.wrench) {
                    *s += v;
                }
            }
        }
        self.dirty = false;
    }
}

impl FluidWorld {
    /// Records the force of every member that fell asleep in this step's classification on
    /// each measured object its boundary list reaches (lists valid, before the members that
    /// fell asleep are dropped from the set). Sequential, in member order.
    pub(super) fn record_resting_reactions(&mut self, eqs: &Eqs) {
        if self.boundary.n_measured == 0 {
            return;
        }
        let p = &self.particles;
        let a = &self.active;
        let b = &mut self.boundary;
        let bview = crate::solver::eqs::BoundaryView {
            rows: &b.rows,
            normals: &b.normals,
            depths: &b.depths,
        };
        let want_md = eqs.repulsive() && eqs.rep_mean;
        let before = b.resting.entries.len();
        for (pos, &i) in a.slots.iter().enumerate() {
            let i = i as usize;
            if p.state[i] != ParticleState::Asleep as u8
                || p.flags[i].load(Ordering::Relaxed) & flag::FELL_ASLEEP == 0
            {
                continue;
            }
            let (_, bl) = a.lists.of(pos);
            if !bl.iter().any(|&s| b.measure[b.owner[s as usize] as usize]) {
                continue;
            }
            let r = &p.rows[i];
            let md = if want_md { p.mean_dist[i] } else { 0.0 };
            let input =
                BoundaryPairInput::new(eqs, r.pos(), r.vel(), p.pressure[i], p.density[i], md);
            let first = b.resting.entries.len();
            for &s in bl {
                let obj = b.owner[s as usize];
                if !b.measure[obj as usize] {
                    continue;
                }
                let center = b.objects[obj as usize]
                    .as_ref()
                    .map_or(Vector::ZERO, |o| o.motion.center_of_mass);
                let Some((f, t)) = pair_wrench(eqs, &input, bview, s as usize, center) else {
                    continue;
                };
                let w = [f.x, f.y, f.z, t.x, t.y, t.z].map(|v| v as f64);
                let entries = &mut b.resting.entries;
                match entries[first..].iter_mut().find(|e| e.obj == obj) {
                    Some(e) => {
                        for (s, v) in e.wrench.iter_mut().zip(w) {
                            *s += v;
                        }
                    }
                    None => entries.push(RestingEntry {
                        id: p.id[i],
                        obj,
                        wrench: w,
                    }),
                }
            }
        }
        if b.resting.entries.len() != before {
            b.resting.dirty = true;
        }
    }

    /// Drops the entries of particles that are no longer Asleep and of objects that no longer
    /// measure, and adds the totals of the rest to this step's reactions (`reactions` holds one
    /// wrench per object).
    pub(super) fn add_resting_reactions(&mut self) {
        let b = &mut self.boundary;
        if b.resting.entries.is_empty() && b.resting.totals.is_empty() {
            return;
        }
        let p = &self.particles;
        let measure = &b.measure;
        let n = b.resting.entries.len();
        b.resting.entries.retain(|e| {
            let i = p.index_of_id.get(e.id).unwrap_or(NO_INDEX);
            i != NO_INDEX
                && p.state[i as usize] == ParticleState::Asleep as u8
                && measure.get(e.obj as usize).copied().unwrap_or(false)
        });
        if b.resting.entries.len() != n {
            b.resting.dirty = true;
        }
        b.resting.resum(b.measure.len());
        if b.resting.entries.is_empty() {
            b.resting.totals.clear();
            b.resting.counts.clear();
            return;
        }
        if b.reactions.len() < b.measure.len() {
            b.reactions.resize(b.measure.len(), [0.0; 6]);
        }
        for (r, t) in b.reactions.iter_mut().zip(&b.resting.totals) {
            for (s, v) in r.iter_mut().zip(t) {
                *s += v;
            }
        }
    }

    /// Wakes the sleeping particles that press on object `obj` (its samples moved or it is
    /// being removed); their entries are dropped at the next step.
    pub(super) fn wake_resting_on(&mut self, obj: u32) {
        let r = &self.boundary.resting;
        if r.counts.get(obj as usize).is_none_or(|&c| c == 0) && !r.dirty {
            return;
        }
        let ids: Vec<u32> = self
            .boundary
            .resting
            .entries
            .iter()
            .filter(|e| e.obj == obj)
            .map(|e| e.id)
            .collect();
        for id in ids {
            if let Some(i) = self.particles.index_of_id.get(id) {
                self.wake(i as usize);
            }
        }
    }

    /// The entries, for snapshots: `(id, object, wrench bits)`.
    pub(super) fn resting_entries(&self) -> Vec<(u32, u32, [u64; 6])> {
        self.boundary
            .resting
            .entries
            .iter()
            .map(|e| (e.id, e.obj, e.wrench.map(f64::to_bits)))
            .collect()
    }

    /// Replaces the entries (restoring a snapshot).
    pub(super) fn set_resting_entries(&mut self, entries: &[(u32, u32, [u64; 6])]) {
        let r = &mut self.boundary.resting;
        r.entries = entries
            .iter()
            .map(|&(id, obj, w)| RestingEntry {
                id,
                obj,
                wrench: w.map(f64::from_bits),
            })
            .collect();
        r.dirty = true;
    }
}
