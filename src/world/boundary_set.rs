//! The boundary set: the boundary objects, their samples as the passes read them (rows,
//! normals, depths, owners, in the order of their grid), the forces measured on them, and the
//! wall-weight walls. See docs/architecture.md.

use super::boundaries::BoundaryObject;
use crate::fluid::Row;
use crate::grid::UniformGrid;
use crate::math::Vector;
use crate::solver::eqs::{BoundaryNormal, BoundaryView};
use crate::solver::reaction::Wrench;

/// The boundary objects and their samples.
#[derive(Debug)]
pub(super) struct BoundarySet {
    /// Objects by handle index (`None` once removed).
    pub objects: Vec<Option<BoundaryObject>>,
    /// One row per sample (position, `psi`, velocity, friction `nu_b`), in `grid` order.
    pub rows: Vec<Row>,
    /// Normal of each sample, world frame (parallel to `rows`).
    pub normals: Vec<BoundaryNormal>,
    /// Depth of each sample behind the wetted surface, m (parallel to `rows`; 0 where unknown
    /// or where the sample has no normal).
    pub depths: Vec<f32>,
    /// Object of each sample.
    pub owner: Vec<u32>,
    /// Whether each object (by index) measures the fluid's force on it.
    pub measure: Vec<bool>,
    /// Objects that measure.
    pub n_measured: usize,
    /// Objects that have been moved (their rows are updated in place).
    pub n_moving: usize,
    /// Upper bound of the distance any sample moved since the lists were built.
    pub drift: f32,
    /// Largest sample speed since the last substep.
    pub v_max: f32,
    /// The fluid's force and torque on each object in the last substep.
    pub reactions: Vec<Wrench>,
    /// Per-chunk scratch of the reaction sums.
    pub reaction_scratch: Vec<Vec<(u32, Wrench)>>,
    /// Momentum the solid pass handed to each object in the last substep.
    pub solid_impulses: Vec<Wrench>,
    /// Reference point (centre of mass) of each object for torques, world frame.
    pub centers: Vec<Vector>,
    /// The wall-weight walls as the passes read them.
    pub walls: crate::boundary::WallWeights,
    /// Objects with a solid (see `set_boundary_solid`).
    pub n_solids: usize,
    /// Wall-weight walls by the index `add_wall` returned (`None` once removed).
    pub wall_list: Vec<Option<crate::boundary::Wall>>,
    /// Grid of the samples.
    pub grid: UniformGrid,
    /// The rows must be rebuilt from the objects before the next substep.
    pub dirty: bool,
    /// Forces of the sleeping fluid on the measured objects.
    pub resting: super::resting::RestingReactions,
}

impl Default for BoundarySet {
    fn default() -> Self {
        Self {
            objects: Vec::new(),
            rows: Vec::new(),
            normals: Vec::new(),
            depths: Vec::new(),
            owner: Vec::new(),
            measure: Vec::new(),
            n_measured: 0,
            n_moving: 0,
            drift: 0.0,
            v_max: 0.0,
            reactions: Vec::new(),
            reaction_scratch: Vec::new(),
            solid_impulses: Vec::new(),
            centers: Vec::new(),
            walls: Default::default(),
            n_solids: 0,
            wall_list: Vec::new(),
            grid: UniformGrid::default(),
            dirty: true,
            resting: Default::default(),
        }
    }
}

impl BoundarySet {
    /// The samples as the force terms read them.
    pub fn view(&self) -> BoundaryView<'_> {
        BoundaryView {
            rows: &self.rows,
            normals: &self.normals,
            depths: &self.depths,
        }
    }
}
