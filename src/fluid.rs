//! Particle storage: structure of arrays, kept in cell order.

use crate::math::Vector;
use std::sync::atomic::{AtomicU8, Ordering};

/// One particle's hot data, 32 bytes, so that a neighbour loop loads a neighbour with one
/// aligned 256-bit load.
///
/// Fluid rows hold `[x, y, z, p / rho, vx, vy, vz, 1 / rho]`; boundary rows hold
/// `[x, y, z, psi, vx, vy, vz, nu_b]` (`psi = rho0 V_b`, `nu_b` the sample's friction viscosity).
#[repr(C, align(32))]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Row(pub [f32; 8]);

impl Row {
    #[inline(always)]
    pub fn pos(&self) -> Vector {
        Vector::new(self.0[0], self.0[1], self.0[2])
    }
    #[inline(always)]
    pub fn vel(&self) -> Vector {
        Vector::new(self.0[4], self.0[5], self.0[6])
    }
    #[inline(always)]
    pub fn set_pos(&mut self, p: Vector) {
        self.0[0] = p.x;
        self.0[1] = p.y;
        self.0[2] = p.z;
    }
    #[inline(always)]
    pub fn set_vel(&mut self, v: Vector) {
        self.0[4] = v.x;
        self.0[5] = v.y;
        self.0[6] = v.z;
    }
}

/// The row of a removed particle: far from everything, zero mass terms, so a neighbour list that
/// still names it gets exactly nothing from it.
pub(crate) const DEAD_ROW: Row = Row([1.0e18, 1.0e18, 1.0e18, 0.0, 0.0, 0.0, 0.0, 0.0]);

/// Marks an id whose particle was removed (the id map's own marker).
pub(crate) use crate::id_map::NO_INDEX;

/// State of a particle in the sleeping strategy (paper §4.1, Fig. 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum ParticleState {
    /// Non-sleepy: neighbour search, density, pressure, forces and integration.
    Awake = 0,
    /// A neighbour of an Awake particle: neighbour search, density and pressure; it does not
    /// move.
    Intermediate = 1,
    /// Costs nothing: keeps its position, density and pressure, zero velocity.
    Asleep = 2,
}

/// Internal state value of a removed particle's slot.
pub(crate) const DEAD: u8 = 3;

/// `flags` bits.
pub(crate) mod flag {
    /// The particle has an entry (and a neighbour list) in the active set.
    pub const LISTED: u8 = 1;
    /// Marked Awake by this step's classification.
    pub const MARK_AWAKE: u8 = 2;
    /// Marked as a neighbour of an Awake particle by this step's classification.
    pub const MARK_NEAR: u8 = 4;
    /// Woken from outside the classification (a moving body, `set_velocity`) since the last
    /// one: Awake in the next classification whatever its criteria say (bit 8 is the
    /// classification's own).
    pub const WOKEN: u8 = 16;
    /// Fell asleep in this step's classification (set by it, read after it by the recording
    /// of the forces of sleeping fluid, `world/resting.rs`, cleared by the next one).
    pub const FELL_ASLEEP: u8 = 32;
}

/// Per-particle data of the sleeping criteria (empty when sleeping is off).
#[derive(Debug, Clone, Default)]
pub(crate) struct SleepData {
    /// Seconds an Awake particle has been slow (adaptive hysteresis); while a particle is not
    /// Awake, its density when it stopped (adaptive support-loss test, `solver::sleep`).
    pub timer: Vec<f32>,
    /// Pressure when the particle stopped (adaptive).
    pub p_ref: Vec<f32>,
    /// Distance to the neighbours' mass centre when the particle stopped (adaptive).
    pub d_ref: Vec<f32>,
    /// Distance to the neighbours' mass centre, from the last density pass.
    pub d: Vec<f32>,
    /// Fluid neighbours within the support at the last density pass, saturated at
    /// [`UNCOUNTED`] (which it also is before the first): the splash-droplet test of the
    /// adaptive criteria reads it, so the classification never walks a neighbour list for it.
    pub neighbours: Vec<u8>,
}

/// [`SleepData::neighbours`] of a particle the density pass has not counted yet (or with
/// at least this many neighbours).
pub(crate) const UNCOUNTED: u8 = u8::MAX;

impl SleepData {
    fn push(&mut self) {
        self.timer.push(0.0);
        self.p_ref.push(0.0);
        self.d_ref.push(0.0);
        self.d.push(0.0);
        self.neighbours.push(UNCOUNTED);
    }
    fn is_on(&self) -> bool {
        !self.d.is_empty() || !self.timer.is_empty()
    }
}

/// The fluid particles, structure of arrays, sorted by grid cell. Index `i` is a particle's
/// current place (it changes when the grid is rebuilt); `id[i]` its stable id.
#[derive(Debug, Default)]
pub(crate) struct FluidParticles {
    /// Position, velocity and the pressure terms neighbours read.
    pub rows: Vec<Row>,
    /// Acceleration of the last step.
    pub acc: Vec<Vector>,
    pub density: Vec<f32>,
    pub pressure: Vec<f32>,
    /// Mean distance to fluid neighbours (only kept when the repulsive force needs it).
    pub mean_dist: Vec<f32>,
    pub id: Vec<u32>,
    /// [`ParticleState`] as `u8`, or [`DEAD`].
    pub state: Vec<u8>,
    /// [`flag`] bits, set concurrently by the classification.
    pub flags: Vec<AtomicU8>,
    /// Sleeping-criteria data (allocated when sleeping is on).
    pub sleep: SleepData,
    /// Each live id's current slot.
    pub index_of_id: crate::id_map::IdMap,
}

impl FluidParticles {
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Allocates the sleeping-criteria arrays.
    pub fn enable_sleep_data(&mut self) {
        if !self.sleep.is_on() {
            let n = self.len();
            self.sleep.timer = vec![0.0; n];
            self.sleep.p_ref = vec![0.0; n];
            self.sleep.d_ref = vec![0.0; n];
            self.sleep.d = vec![0.0; n];
            self.sleep.neighbours = vec![UNCOUNTED; n];
        }
    }

    /// Reserves room for `n` more particles, exactly (no doubling slack).
    pub fn reserve_exact(&mut self, n: usize) {
        self.rows.reserve_exact(n);
        self.acc.reserve_exact(n);
        self.density.reserve_exact(n);
        self.pressure.reserve_exact(n);
        self.id.reserve_exact(n);
        self.state.reserve_exact(n);
        self.flags.reserve_exact(n);
        self.index_of_id.reserve_exact(n);
    }

    /// Appends an Awake particle with a new id; returns the id.
    pub fn push(&mut self, pos: Vector, vel: Vector, rest_density: f32) -> u32 {
        let mut row = Row::default();
        row.set_pos(pos);
        row.set_vel(vel);
        row.0[7] = 1.0 / rest_density;
        let id = self.index_of_id.push(self.rows.len() as u32);
        self.push_slot(
            row,
            Vector::ZERO,
            rest_density,
            0.0,
            id,
            ParticleState::Awake as u8,
        );
        id
    }

    /// Appends a copy of slot `i` (same id); the caller re-points `index_of_id`.
    pub fn push_copy(&mut self, i: usize) {
        let (row, acc, d, p, id, st) = (
            self.rows[i],
            self.acc[i],
            self.density[i],
            self.pressure[i],
            self.id[i],
            self.state[i],
        );
        let md = self.mean_dist.get(i).copied();
        let sl = self.sleep.is_on().then(|| {
            (
                self.sleep.timer[i],
                self.sleep.p_ref[i],
                self.sleep.d_ref[i],
                self.sleep.d[i],
                self.sleep.neighbours[i],
            )
        });
        self.push_slot(row, acc, d, p, id, st);
        if let Some(m) = md {
            *self.mean_dist.last_mut().unwrap() = m;
        }
        if let Some((t, pr, dr, dd, nb)) = sl {
            let k = self.len() - 1;
            self.sleep.timer[k] = t;
            self.sleep.p_ref[k] = pr;
            self.sleep.d_ref[k] = dr;
            self.sleep.d[k] = dd;
            self.sleep.neighbours[k] = nb;
        }
    }

    fn push_slot(&mut self, row: Row, acc: Vector, d: f32, p: f32, id: u32, st: u8) {
        self.rows.push(row);
        self.acc.push(acc);
        self.density.push(d);
        self.pressure.push(p);
        if !self.mean_dist.is_empty() {
            self.mean_dist.push(0.0);
        }
        self.id.push(id);
        self.state.push(st);
        self.flags.push(AtomicU8::new(0));
        if self.sleep.is_on() {
            self.sleep.push();
        }
    }

    /// Turns slot `i` into a tombstone: it stays in the arrays (and grids) until the next
    /// compaction, far away and massless.
    pub fn kill(&mut self, i: usize) {
        self.rows[i] = DEAD_ROW;
        self.state[i] = DEAD;
        self.flags[i].store(0, Ordering::Relaxed);
    }

    /// Reorders the slots `start..start + order.len()` so that the slot at `start + order[k]`
    /// moves to `start + k`, in place (cycle walking, one bit of scratch per slot), and updates
    /// `index_of_id` for them (dead slots keep no id mapping).
    pub fn permute_range(&mut self, start: usize, order: &[u32], visited: &mut Vec<u64>) {
        let n = order.len();
        visited.clear();
        visited.resize(n.div_ceil(64), 0);
        for s in 0..n {
            if visited[s / 64] >> (s % 64) & 1 == 1 {
                continue;
            }
            visited[s / 64] |= 1 << (s % 64);
            if order[s] as usize == s {
                continue;
            }
            // walk the cycle through s, shifting each slot's source into it
            let mut k = s;
            let mut src = order[k] as usize;
            while src != s {
                self.swap(start + k, start + src);
                visited[src / 64] |= 1 << (src % 64);
                k = src;
                src = order[k] as usize;
            }
        }
        for k in start..start + n {
            if self.state[k] != DEAD {
                self.index_of_id.set(self.id[k], k as u32);
            }
        }
    }

    #[inline(always)]
    fn swap(&mut self, a: usize, b: usize) {
        self.rows.swap(a, b);
        self.acc.swap(a, b);
        self.density.swap(a, b);
        self.pressure.swap(a, b);
        self.id.swap(a, b);
        self.state.swap(a, b);
        self.flags.swap(a, b);
        if !self.mean_dist.is_empty() {
            self.mean_dist.swap(a, b);
        }
        if self.sleep.is_on() {
            self.sleep.timer.swap(a, b);
            self.sleep.p_ref.swap(a, b);
            self.sleep.d_ref.swap(a, b);
            self.sleep.d.swap(a, b);
            self.sleep.neighbours.swap(a, b);
        }
    }

    /// Drops every slot from `len` on.
    pub fn truncate(&mut self, len: usize) {
        self.rows.truncate(len);
        self.acc.truncate(len);
        self.density.truncate(len);
        self.pressure.truncate(len);
        self.id.truncate(len);
        self.state.truncate(len);
        self.flags.truncate(len);
        if !self.mean_dist.is_empty() {
            self.mean_dist.truncate(len);
        }
        if self.sleep.is_on() {
            self.sleep.timer.truncate(len);
            self.sleep.p_ref.truncate(len);
            self.sleep.d_ref.truncate(len);
            self.sleep.d.truncate(len);
            self.sleep.neighbours.truncate(len);
        }
    }

    /// Bytes held by the arrays.
    pub fn heap_bytes(&self) -> usize {
        self.rows.capacity() * 32
            + self.acc.capacity() * 12
            + self.state.capacity()
            + self.flags.capacity()
            + self.sleep.neighbours.capacity()
            + (self.density.capacity()
                + self.pressure.capacity()
                + self.mean_dist.capacity()
                + self.id.capacity()
                + self.index_of_id.heap_bytes() / 4
                + self.sleep.timer.capacity()
                + self.sleep.p_ref.capacity()
                + self.sleep.d_ref.capacity()
                + self.sleep.d.capacity())
                * 4
    }
}
