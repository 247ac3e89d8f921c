//! Built-in scenes used by the command line and the benchmark.

use crate::error::SphResult;
use crate::math::Vector;
use crate::world::{BoundaryOptions, FluidWorld, FluidWorldBuilder};

/// A dam break in a box tank, fluid only: a block of water `0.5 × 0.5 m` of floor
/// (x × z, z scaled to `0.4 m` width) and `0.5 m` high against the back wall of a tank
/// `1.6 m` long, `0.4 m` wide and `0.8 m` high. The spacing is chosen so that the block holds
/// about `particles` particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DamBreak {
    /// Approximate number of fluid particles.
    pub particles: usize,
}

impl DamBreak {
    /// Tank inner size (x, y, z) in m.
    pub const TANK: Vector = Vector::new(1.6, 0.8, 0.4);
    /// Water block size (x, y, z) in m.
    pub const WATER: Vector = Vector::new(0.5, 0.5, 0.4);

    /// Spacing that puts about `particles` particles in the block.
    pub fn spacing(&self) -> f32 {
        let v = Self::WATER.x * Self::WATER.y * Self::WATER.z;
        (v / self.particles.max(1) as f32).cbrt()
    }

    /// Builds the world from a builder (whose spacing is overridden).
    pub fn build(&self, builder: FluidWorldBuilder) -> SphResult<FluidWorld> {
        let s = self.spacing();
        let mut w = builder.spacing(s).build()?;
        w.add_box_tank(Vector::ZERO, Self::TANK, BoundaryOptions::default())?;
        // the block's z extent rounded to whole layers so that it spans the tank's width
        w.add_block(Vector::ZERO, Self::WATER)?;
        Ok(w)
    }
}
