//! Snapshots of a [`FluidWorld`]'s fluid state, for checkpoints and resuming.
//!
//! A snapshot holds the particles (in their storage order), the clock and the solver's carried
//! state; floats are stored as their bit patterns, so a round trip through any serde format is
//! exact (NaN included). It does not hold the boundaries, walls or parameters' owners: a resumed
//! run rebuilds its world the way the original was built (from the same scene), then
//! [`FluidWorld::restore`]s the snapshot into it.
//!
//! Taking a snapshot makes the world's next step re-sort every particle and rebuild every list
//! and boundary row, which is exactly what a restored world's first step does: the run that took
//! the snapshot and a run resumed from it then take bit-identical steps.

use super::FluidWorld;
use crate::error::{SphError, SphResult};
use crate::fluid::{FluidParticles, Row};
use crate::math::Vector;
use crate::params::{FluidParams, SleepMode, SolverParams};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicU8;

/// The fluid state of a [`FluidWorld`] (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FluidSnapshot {
    /// Format version.
    pub version: u32,
    /// Parameters of the world that took it; a world restoring it must have the same.
    pub fluid: FluidParams,
    /// Solver parameters (must match).
    pub solver: SolverParams,
    /// Sleeping strategy (must match).
    pub sleep: SleepMode,
    /// Simulated time, s.
    pub time: f64,
    /// Substeps taken.
    pub steps: u64,
    /// Resolved speed of sound, bits.
    c_s: Option<u32>,
    v_max: u32,
    last_dt: u32,
    n_static: usize,
    n_dead: usize,
    rows: Vec<[u32; 8]>,
    acc: Vec<[u32; 3]>,
    density: Vec<u32>,
    pressure: Vec<u32>,
    mean_dist: Vec<u32>,
    id: Vec<u32>,
    state: Vec<u8>,
    sleep_timer: Vec<u32>,
    sleep_p_ref: Vec<u32>,
    sleep_d_ref: Vec<u32>,
    sleep_d: Vec<u32>,
    /// Fluid neighbours counted by the last density pass (empty in snapshots written before
    /// the count was kept: then uncounted).
    #[serde(default)]
    sleep_neighbours: Vec<u8>,
    /// Slots of the ids `id_base..`, [`crate::fluid::NO_INDEX`] for removed particles.
    index_of_id: Vec<u32>,
    /// The lowest id `index_of_id` starts at (0 in snapshots written before ids were windowed).
    #[serde(default)]
    id_base: u32,
    active: Vec<u32>,
    pending: Vec<u32>,
    /// Each boundary object's motion (pose, velocities, centre of mass, as bits) and whether
    /// it moves; `None` for removed ones.
    boundaries: Vec<Option<([u32; 16], bool)>>,
    /// The forces of the sleeping fluid on measured objects: `(particle id, object, wrench
    /// bits)` (absent in older snapshots: none).
    #[serde(default)]
    resting: Vec<(u32, u32, [u64; 6])>,
    /// Each open boundary's state: the inflow's layer phase (bits) and the particles it added
    /// or removed; `None` for removed ones (absent in older snapshots: none).
    #[serde(default)]
    open: Vec<Option<(u64, u64, u64)>>,
}

const VERSION: u32 = 1;

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn floats(v: &[u32]) -> Vec<f32> {
    v.iter().map(|&x| f32::from_bits(x)).collect()
}

impl FluidWorld {
    /// Captures the fluid state (see [`FluidSnapshot`]). The world's next step re-sorts and
    /// rebuilds everything, as a restored world's first step does.
    pub fn snapshot(&mut self) -> FluidSnapshot {
        self.active.needs_compaction = true;
        self.active.lists_valid = false;
        self.boundary.dirty = true;
        // woken particles join at the rebuild, as a restored world's do
        let woken = std::mem::take(&mut self.active.woken);
        self.active.pending.extend(woken);
        let p = &self.particles;
        FluidSnapshot {
            version: VERSION,
            fluid: self.fluid,
            solver: self.solver,
            sleep: self.sleep,
            time: self.time,
            steps: self.steps,
            c_s: self.c_s.map(f32::to_bits),
            v_max: self.v_max.to_bits(),
            last_dt: self.last_dt.to_bits(),
            n_static: self.active.n_resting,
            n_dead: self.active.n_dead,
            rows: p.rows.iter().map(|r| r.0.map(f32::to_bits)).collect(),
            acc: p
                .acc
                .iter()
                .map(|a| [a.x.to_bits(), a.y.to_bits(), a.z.to_bits()])
                .collect(),
            density: bits(&p.density),
            pressure: bits(&p.pressure),
            mean_dist: bits(&p.mean_dist),
            id: p.id.clone(),
            state: p.state.clone(),
            sleep_timer: bits(&p.sleep.timer),
            sleep_p_ref: bits(&p.sleep.p_ref),
            sleep_d_ref: bits(&p.sleep.d_ref),
            sleep_d: bits(&p.sleep.d),
            sleep_neighbours: p.sleep.neighbours.clone(),
            index_of_id: p.index_of_id.parts().1.to_vec(),
            id_base: p.index_of_id.parts().0,
            active: self.active.slots.clone(),
            pending: self.active.pending.clone(),
            resting: self.resting_entries(),
            open: self
                .open
                .iter()
                .map(|o| {
                    o.as_ref()
                        .map(|o| (o.phase.to_bits(), o.counts.added, o.counts.removed))
                })
                .collect(),
            boundaries: self
                .boundary
                .objects
                .iter()
                .map(|b| {
                    b.as_ref().map(|b| {
                        let m = b.motion;
                        let (t, r) = (m.pose.translation, m.pose.rotation);
                        let v = [
                            t.x,
                            t.y,
                            t.z,
                            r.x,
                            r.y,
                            r.z,
                            r.w,
                            m.linvel.x,
                            m.linvel.y,
                            m.linvel.z,
                            m.angvel.x,
                            m.angvel.y,
                            m.angvel.z,
                            m.center_of_mass.x,
                            m.center_of_mass.y,
                            m.center_of_mass.z,
                        ];
                        (v.map(f32::to_bits), b.moving)
                    })
                })
                .collect(),
        }
    }

    /// Replaces this world's particles and clock with a snapshot's. The world must have been
    /// built with the same parameters (checked) and the same boundaries and walls (e.g. from
    /// the same scene; not checked), and its moving boundaries placed where they were when the
    /// snapshot was taken.
    pub fn restore(&mut self, s: &FluidSnapshot) -> SphResult<()> {
        if s.version != VERSION {
            return Err(SphError::invalid(
                "snapshot.version",
                format!("is {}, this build reads {VERSION}", s.version),
            ));
        }
        for (field, same) in [
            ("snapshot.fluid", s.fluid == self.fluid),
            ("snapshot.solver", s.solver == self.solver),
            ("snapshot.sleep", s.sleep == self.sleep),
        ] {
            if !same {
                return Err(SphError::invalid(
                    field,
                    "differs from the parameters of the world it is restored into",
                ));
            }
        }
        if s.boundaries.len() != self.boundary.objects.len()
            || s.boundaries
                .iter()
                .zip(&self.boundary.objects)
                .any(|(a, b)| a.is_some() != b.is_some())
        {
            return Err(SphError::invalid(
                "snapshot.boundaries",
                format!(
                    "has {} boundary objects, the world {}: restore into a world built the same way",
                    s.boundaries.len(),
                    self.boundary.objects.len()
                ),
            ));
        }
        if s.open.len() != self.open.len()
            || s.open
                .iter()
                .zip(&self.open)
                .any(|(a, b)| a.is_some() != b.is_some())
        {
            return Err(SphError::invalid(
                "snapshot.open",
                format!(
                    "has {} open boundaries, the world {}: restore into a world built the same way",
                    s.open.len(),
                    self.open.len()
                ),
            ));
        }
        let n = s.rows.len();
        let lens = [
            ("acc", s.acc.len()),
            ("density", s.density.len()),
            ("pressure", s.pressure.len()),
            ("id", s.id.len()),
            ("state", s.state.len()),
        ];
        for (name, len) in lens {
            if len != n {
                return Err(SphError::invalid(
                    format!("snapshot.{name}"),
                    format!("has {len} entries for {n} particles"),
                ));
            }
        }
        let ids = crate::id_map::IdMap::from_parts(s.id_base, s.index_of_id.clone());
        let bad_index = (s.id_base as u64 + s.index_of_id.len() as u64) > u32::MAX as u64
            || s.id
                .iter()
                .zip(&s.state)
                .any(|(&id, &st)| st != crate::fluid::DEAD && !ids.in_window(id))
            || s.active.iter().any(|&i| i as usize >= n)
            || !ids.slots_below(n)
            || s.n_static > n;
        if bad_index {
            return Err(SphError::invalid(
                "snapshot",
                "indices out of range (a damaged snapshot)",
            ));
        }
        let mut p = FluidParticles {
            rows: s.rows.iter().map(|r| Row(r.map(f32::from_bits))).collect(),
            acc: s
                .acc
                .iter()
                .map(|a| {
                    Vector::new(
                        f32::from_bits(a[0]),
                        f32::from_bits(a[1]),
                        f32::from_bits(a[2]),
                    )
                })
                .collect(),
            density: floats(&s.density),
            pressure: floats(&s.pressure),
            mean_dist: floats(&s.mean_dist),
            id: s.id.clone(),
            state: s.state.clone(),
            flags: (0..n).map(|_| AtomicU8::new(0)).collect(),
            index_of_id: ids,
            ..Default::default()
        };
        p.sleep.timer = floats(&s.sleep_timer);
        p.sleep.p_ref = floats(&s.sleep_p_ref);
        p.sleep.d_ref = floats(&s.sleep_d_ref);
        p.sleep.d = floats(&s.sleep_d);
        p.sleep.neighbours = if s.sleep_neighbours.len() == p.sleep.d.len() {
            s.sleep_neighbours.clone()
        } else {
            vec![crate::fluid::UNCOUNTED; p.sleep.d.len()]
        };
        self.particles = p;
        self.time = s.time;
        self.steps = s.steps;
        self.c_s = s.c_s.map(f32::from_bits);
        self.v_max = f32::from_bits(s.v_max);
        self.last_dt = f32::from_bits(s.last_dt);
        self.active.n_resting = s.n_static;
        self.active.n_dead = s.n_dead;
        self.active.slots = s.active.clone();
        self.active.pending = s.pending.clone();
        self.set_resting_entries(&s.resting);
        self.active.newcomers.clear();
        self.active.needs_compaction = true;
        self.active.lists_valid = false;
        self.boundary.dirty = true;
        self.active.drift = 0.0;
        for (b, saved) in self.boundary.objects.iter_mut().zip(&s.boundaries) {
            let (Some(b), Some((v, moving))) = (b.as_mut(), saved) else {
                continue;
            };
            let f = v.map(f32::from_bits);
            b.motion = crate::world::BoundaryMotion {
                pose: crate::math::Pose::from_parts(
                    Vector::new(f[0], f[1], f[2]),
                    crate::math::Rotation::from_xyzw(f[3], f[4], f[5], f[6]),
                ),
                linvel: Vector::new(f[7], f[8], f[9]),
                angvel: Vector::new(f[10], f[11], f[12]),
                center_of_mass: Vector::new(f[13], f[14], f[15]),
            };
            b.moving = *moving;
        }
        for (o, saved) in self.open.iter_mut().zip(&s.open) {
            if let (Some(o), Some((phase, added, removed))) = (o.as_mut(), saved) {
                o.phase = f64::from_bits(*phase);
                o.counts.added = *added;
                o.counts.removed = *removed;
            }
        }
        self.boundary.n_moving = self
            .boundary
            .objects
            .iter()
            .flatten()
            .filter(|b| b.moving)
            .count();
        Ok(())
    }
}
