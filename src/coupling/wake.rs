//! The fluid wakes a body that Rapier put to sleep, with hysteresis.
//!
//! Every dynamic body with a measured collider is watched: the fluid's force and torque on it
//! (Awake and Intermediate particles through the reaction pass, Asleep ones through their
//! recorded forces) are low-pass filtered with the time constant [`BodyWake::filter_time`].
//! When Rapier puts the body to sleep, the filtered wrench is kept as its reference. While it
//! sleeps, a filtered force that differs from the reference by more than
//! [`BodyWake::force_fraction`] of the body's weight, or a torque that differs by more than
//! [`BodyWake::torque_fraction`] of weight × size, for [`BodyWake::substeps`] consecutive
//! substeps, wakes it (`RigidBody::wake_up(true)`, which Rapier's next step carries to the
//! body's island). Nothing else touches a sleeping body: its user force is not reset, and the
//! force is never applied with `wake_up = true`. See docs/coupling.md, "Two sleeping systems".

use super::Raw;
use crate::math::Vector;
use rapier3d::dynamics::{RigidBodyHandle, RigidBodySet};
use rapier3d::geometry::{ColliderHandle, ColliderSet};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// When the fluid wakes a sleeping body ([`super::CouplingOptions::body_wake`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BodyWake {
    /// Wake when the filtered fluid force differs from the one the body fell asleep with by
    /// more than this fraction of its weight `m |g|`. Default 0.05.
    pub force_fraction: f32,
    /// Wake when the filtered torque differs from the one it fell asleep with by more than
    /// this fraction of `m |g| size`, with `size` the largest distance from the centre of mass
    /// to a corner of the bounding boxes of its coupled colliders. Default 0.05.
    pub torque_fraction: f32,
    /// For at least this many consecutive substeps. Default 10.
    pub substeps: u32,
    /// Time constant of the low-pass filter of the fluid's force, s. Default 0.02.
    pub filter_time: f32,
}

impl Default for BodyWake {
    fn default() -> Self {
        Self {
            force_fraction: 0.05,
            torque_fraction: 0.05,
            substeps: 10,
            filter_time: 0.02,
        }
    }
}

impl BodyWake {
    /// Checks every field (`coupling.body_wake.<field>` in errors).
    pub fn validate(&self) -> crate::error::SphResult<()> {
        let check = |name: &str, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(crate::error::SphError::invalid(
                    format!("coupling.body_wake.{name}"),
                    format!("must be positive and finite, got {v}"),
                ))
            }
        };
        check("force_fraction", self.force_fraction)?;
        check("torque_fraction", self.torque_fraction)?;
        check("filter_time", self.filter_time)?;
        if self.substeps == 0 {
            return Err(crate::error::SphError::invalid(
                "coupling.body_wake.substeps",
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

/// What the coupling knows of one watched body.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub(super) struct BodyWatch {
    /// Low-passed fluid wrench (force, torque about the centre of mass).
    filtered: [f64; 6],
    /// `filtered` holds a value.
    primed: bool,
    /// This substep's wrench, summed over the body's colliders.
    pub substep: [f64; 6],
    /// The filtered wrench when the body fell asleep (while it sleeps).
    reference: Option<[f64; 6]>,
    /// Consecutive substeps over a threshold.
    over: u32,
    /// Asleep in Rapier at the start of this substep.
    sleeping: bool,
    /// `m |g|`, N.
    weight: f64,
    /// Size for the torque threshold, m.
    size: f64,
    /// Waking was decided; done after the substep.
    pub wake: bool,
    /// The load's change since it fell asleep, as [`SleepingLoad`] reports it.
    pub load: SleepingLoad,
}

/// How far the fluid's load on a sleeping body has moved from the one it fell asleep with
/// ([`super::RapierCoupling::sleeping_load`]): the low-passed force and torque against the
/// reference, now and at most since it fell asleep.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SleepingLoad {
    /// Length of the change of force, N.
    pub force_change: f32,
    /// Length of the change of torque, N m.
    pub torque_change: f32,
    /// Largest `force_change` since it fell asleep, N.
    pub peak_force_change: f32,
    /// Largest `torque_change` since it fell asleep, N m.
    pub peak_torque_change: f32,
    /// The body's weight `m |g|`, N.
    pub weight: f32,
    /// The size the torque threshold uses, m.
    pub size: f32,
}

impl BodyWatch {
    /// Filters this substep's wrench (`substep`) and, for a sleeping body, compares it with
    /// the reference.
    pub fn observe(&mut self, dt: f64, opts: &BodyWake) {
        if !self.sleeping_known() {
            return;
        }
        let w = self.substep;
        if self.primed {
            let a = (dt / opts.filter_time as f64).min(1.0);
            for (f, v) in self.filtered.iter_mut().zip(w) {
                *f += (v - *f) * a;
            }
        } else {
            self.filtered = w;
            self.primed = true;
        }
        if !self.sleeping {
            self.reference = None;
            self.over = 0;
            self.load = SleepingLoad::default();
            return;
        }
        let Some(r) = self.reference else {
            self.reference = Some(self.filtered);
            return;
        };
        let diff = |k: usize| {
            let d = [0, 1, 2].map(|j| self.filtered[k + j] - r[k + j]);
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        };
        let weight = self.weight.max(1e-30);
        let f_rel = diff(0) / (weight * opts.force_fraction as f64);
        let t_rel = diff(3) / (weight * self.size.max(1e-6) * opts.torque_fraction as f64);
        let rel = f_rel.max(t_rel);
        let l = &mut self.load;
        l.force_change = diff(0) as f32;
        l.torque_change = diff(3) as f32;
        l.peak_force_change = l.peak_force_change.max(l.force_change);
        l.peak_torque_change = l.peak_torque_change.max(l.torque_change);
        l.weight = self.weight as f32;
        l.size = self.size as f32;
        if rel > 1.0 {
            self.over += 1;
            if self.over >= opts.substeps {
                self.wake = true;
            }
        } else {
            self.over = 0;
        }
    }
}

impl BodyWatch {
    /// Whether `refresh` has seen the body (its weight is known).
    fn sleeping_known(&self) -> bool {
        self.weight >= 0.0
    }

    /// The load report of a sleeping body (`None` while it is awake).
    pub fn sleeping_load(&self) -> Option<SleepingLoad> {
        (self.sleeping && self.reference.is_some()).then_some(self.load)
    }
}

/// Brings the watch list up to date at the start of a substep (or of a `PerFrame` frame):
/// every dynamic body in `bodies_of` is watched, with its sleep state, weight and size.
pub(super) fn refresh(
    watch: &mut BTreeMap<Raw, BodyWatch>,
    bodies_of: impl Iterator<Item = (RigidBodyHandle, ColliderHandle)>,
    bodies: &RigidBodySet,
    colliders: &ColliderSet,
    gravity: Vector,
) {
    for w in watch.values_mut() {
        w.weight = -1.0;
    }
    for (bh, ch) in bodies_of {
        let Some(rb) = bodies.get(bh) else { continue };
        if !rb.is_dynamic() {
            continue;
        }
        let w = watch.entry(bh.into_raw_parts()).or_default();
        let sleeping = rb.is_sleeping();
        if w.weight < 0.0 {
            // first collider of this body in this refresh
            w.sleeping = sleeping;
            w.weight = rb.mass() as f64 * gravity.length() as f64;
            if sleeping && w.reference.is_none() {
                w.size = 0.0;
            }
        }
        if sleeping
            && w.reference.is_none()
            && let Some(c) = colliders.get(ch)
        {
            let aabb = c.compute_aabb();
            let com = rb.center_of_mass();
            let far = (aabb.center() - com).abs() + aabb.half_extents();
            w.size = w.size.max(far.length() as f64);
        }
    }
    watch.retain(|_, w| w.weight >= 0.0);
}

/// Wakes the bodies whose watch decided so (`RigidBody::wake_up(true)`); returns how many.
pub(super) fn wake_decided(watch: &mut BTreeMap<Raw, BodyWatch>, bodies: &mut RigidBodySet) -> u32 {
    let mut n = 0;
    for (&(i, g), w) in watch.iter_mut() {
        if !std::mem::take(&mut w.wake) {
            continue;
        }
        w.reference = None;
        w.over = 0;
        w.sleeping = false;
        if let Some(rb) = bodies.get_mut(RigidBodyHandle::from_raw_parts(i, g))
            && rb.is_sleeping()
        {
            rb.wake_up(true);
            n += 1;
        }
    }
    n
}
