//! Built-in scenes used by the command line and the benchmark.

use crate::error::SphResult;
use crate::math::Vector;
use crate::world::{BoundaryOptions, FluidWorld, FluidWorldBuilder};

/// Spacing that puts about `particles` particles on a lattice filling a block of size `block`.
fn spacing_for(block: Vector, particles: usize) -> f32 {
    (block.x * block.y * block.z / particles.max(1) as f32).cbrt()
}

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
        spacing_for(Self::WATER, self.particles)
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

/// The paper's corner dam break (Fig. 5, Table 2): a box `1.0 × 1.0 m` of floor and `0.8 m`
/// high; a block of water `0.5 × 0.5 m` of floor and `0.5 m` high in one corner. The spacing is
/// chosen so that the block holds about `particles` particles. The box is closed: with free-slip
/// walls the jet that runs up the far corner reaches about 2.7 m and would leave an open tank.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CornerDamBreak {
    /// Approximate number of fluid particles.
    pub particles: usize,
    /// Jitter of the initial positions, in spacings (0 for the lattice; the chaos floor of the
    /// sleeping benchmark uses 1e-4).
    pub jitter: f32,
}

impl CornerDamBreak {
    /// Tank inner size (x, y, z) in m.
    pub const TANK: Vector = Vector::new(1.0, 0.8, 1.0);
    /// Water block size (x, y, z) in m.
    pub const WATER: Vector = Vector::new(0.5, 0.5, 0.5);

    /// Spacing that puts about `particles` particles in the block.
    pub fn spacing(&self) -> f32 {
        spacing_for(Self::WATER, self.particles)
    }

    /// Builds the world from a builder (whose spacing is overridden).
    pub fn build(&self, builder: FluidWorldBuilder) -> SphResult<FluidWorld> {
        let s = self.spacing();
        let mut w = builder.spacing(s).build()?;
        w.add_closed_box(Vector::ZERO, Self::TANK, BoundaryOptions::default())?;
        let n = |e: f32| (e / s + 1e-4).floor() as usize;
        let (nx, ny, nz) = (n(Self::WATER.x), n(Self::WATER.y), n(Self::WATER.z));
        // deterministic jitter (SplitMix64), so that runs are reproducible
        let mut state = 0x5eed_u64;
        let mut rnd = || {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let mut points = Vec::with_capacity(nx * ny * nz);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let p = Vector::new(i as f32 + 0.5, j as f32 + 0.5, k as f32 + 0.5) * s;
                    let d = Vector::new(rnd(), rnd(), rnd()) * (self.jitter * s);
                    points.push(p + d);
                }
            }
        }
        w.add_particles(&points, |_| Vector::ZERO)?;
        Ok(w)
    }
}

/// A pool at rest for the sleeping benchmark: a box tank `side × side` m of floor, water
/// `depth` deep, the spacing chosen for about `particles` particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettledPool {
    /// Approximate number of fluid particles.
    pub particles: usize,
}

impl SettledPool {
    /// Tank floor side and water depth in m.
    pub const SIDE: f32 = 1.0;
    /// Water depth in m.
    pub const DEPTH: f32 = 0.3;

    /// Spacing that puts about `particles` particles in the pool.
    pub fn spacing(&self) -> f32 {
        spacing_for(
            Vector::new(Self::SIDE, Self::DEPTH, Self::SIDE),
            self.particles,
        )
    }

    /// Builds the world from a builder (whose spacing is overridden).
    pub fn build(&self, builder: FluidWorldBuilder) -> SphResult<FluidWorld> {
        let s = self.spacing();
        let mut w = builder
            .spacing(s)
            .speed_of_sound(crate::params::SpeedOfSound::Fixed(
                10.0 * (2.0 * 9.81 * Self::DEPTH).sqrt(),
            ))
            .build()?;
        w.add_box_tank(
            Vector::ZERO,
            Vector::new(Self::SIDE, Self::DEPTH + 0.2, Self::SIDE),
            BoundaryOptions::default(),
        )?;
        w.add_block(
            Vector::ZERO,
            Vector::new(Self::SIDE, Self::DEPTH, Self::SIDE),
        )?;
        Ok(w)
    }
}

/// Free-surface height map: for each column of a regular grid over the floor `lo..hi` (x, z)
/// with `cells` columns per side, the height of the highest particle in it plus half a spacing
/// (0 for an empty column), in units of `spacing`.
pub fn height_map(world: &FluidWorld, lo: (f32, f32), hi: (f32, f32), cells: usize) -> Vec<f32> {
    let s = world.fluid_params().spacing;
    let mut h = vec![0.0f32; cells * cells];
    let (dx, dz) = ((hi.0 - lo.0) / cells as f32, (hi.1 - lo.1) / cells as f32);
    for p in world.particles() {
        let i = ((p.position.x - lo.0) / dx).floor();
        let k = ((p.position.z - lo.1) / dz).floor();
        if i < 0.0 || k < 0.0 || i >= cells as f32 || k >= cells as f32 {
            continue;
        }
        let c = &mut h[k as usize * cells + i as usize];
        *c = c.max(p.position.y / s + 0.5);
    }
    h
}
