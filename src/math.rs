//! Rapier's math types, which this crate's public API uses (glam, f32), and glam's `f64`
//! vector for the world origin of a fluid far from zero (see `SolverParams::origin`).

pub use rapier3d::glamx::glam::DVec3;
pub use rapier3d::math::{Pose, Rotation, Vector};
