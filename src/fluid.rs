//! Particle storage: structure of arrays, kept in cell order.

use crate::math::Vector;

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

/// Marks an id whose particle was removed.
pub(crate) const NO_INDEX: u32 = u32::MAX;

/// The fluid particles, structure of arrays, sorted by grid cell. Index `i` is a particle's
/// current place (it changes when the grid is rebuilt); `id[i]` its stable id.
#[derive(Debug, Clone, Default)]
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
    /// `index_of_id[id]` is the particle's current index, or [`NO_INDEX`].
    pub index_of_id: Vec<u32>,
}

impl FluidParticles {
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Reserves room for `n` more particles, exactly (no doubling slack).
    pub fn reserve_exact(&mut self, n: usize) {
        self.rows.reserve_exact(n);
        self.acc.reserve_exact(n);
        self.density.reserve_exact(n);
        self.pressure.reserve_exact(n);
        self.id.reserve_exact(n);
        self.index_of_id.reserve_exact(n);
    }

    /// Appends a particle with a new id; returns the id.
    pub fn push(&mut self, pos: Vector, vel: Vector, rest_density: f32) -> u32 {
        let id = self.index_of_id.len() as u32;
        let mut row = Row::default();
        row.set_pos(pos);
        row.set_vel(vel);
        row.0[7] = 1.0 / rest_density;
        self.index_of_id.push(self.rows.len() as u32);
        self.rows.push(row);
        self.acc.push(Vector::ZERO);
        self.density.push(rest_density);
        self.pressure.push(0.0);
        if !self.mean_dist.is_empty() {
            self.mean_dist.push(0.0);
        }
        self.id.push(id);
        id
    }

    /// Reorders every per-particle array so that the particle at `order[k]` moves to `k`, in
    /// place (cycle walking, one bit of scratch per particle), and updates `index_of_id`.
    pub fn permute(&mut self, order: &[u32], visited: &mut Vec<u64>) {
        let n = self.len();
        debug_assert_eq!(order.len(), n);
        visited.clear();
        visited.resize(n.div_ceil(64), 0);
        let keep_md = !self.mean_dist.is_empty();
        for start in 0..n {
            if visited[start / 64] >> (start % 64) & 1 == 1 {
                continue;
            }
            if order[start] as usize == start {
                visited[start / 64] |= 1 << (start % 64);
                continue;
            }
            let tmp = (
                self.rows[start],
                self.acc[start],
                self.density[start],
                self.pressure[start],
                self.id[start],
                if keep_md { self.mean_dist[start] } else { 0.0 },
            );
            let mut k = start;
            loop {
                visited[k / 64] |= 1 << (k % 64);
                let src = order[k] as usize;
                if src == start {
                    self.rows[k] = tmp.0;
                    self.acc[k] = tmp.1;
                    self.density[k] = tmp.2;
                    self.pressure[k] = tmp.3;
                    self.id[k] = tmp.4;
                    if keep_md {
                        self.mean_dist[k] = tmp.5;
                    }
                    break;
                }
                self.rows[k] = self.rows[src];
                self.acc[k] = self.acc[src];
                self.density[k] = self.density[src];
                self.pressure[k] = self.pressure[src];
                self.id[k] = self.id[src];
                if keep_md {
                    self.mean_dist[k] = self.mean_dist[src];
                }
                k = src;
            }
        }
        for (i, &id) in self.id.iter().enumerate() {
            self.index_of_id[id as usize] = i as u32;
        }
    }

    /// Bytes held by the arrays.
    pub fn heap_bytes(&self) -> usize {
        self.rows.capacity() * 32
            + self.acc.capacity() * 12
            + (self.density.capacity()
                + self.pressure.capacity()
                + self.mean_dist.capacity()
                + self.id.capacity()
                + self.index_of_id.capacity())
                * 4
    }
}
