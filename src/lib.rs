//! # sleepy-sph
//!
//! Weakly compressible SPH fluids (WCSPH: Tait equation, cubic spline kernel, uniform-grid
//! neighbour search, CFL time step) for applications built on the Rapier physics engine, made
//! cheap by the sleeping strategy of Nie, Chen & Xiang (2014).
//!
//! ```
//! use sleepy_sph::prelude::*;
//!
//! let mut world = FluidWorld::builder().spacing(0.05).build().unwrap();
//! world
//!     .add_box_tank(Vector::ZERO, Vector::new(1.0, 1.0, 0.5), BoundaryOptions::default())
//!     .unwrap();
//! world
//!     .add_block(Vector::ZERO, Vector::new(0.4, 0.6, 0.5))
//!     .unwrap();
//! let report = world.step_frame(1.0 / 60.0).unwrap();
//! assert!(report.substeps > 0);
//! for p in world.particles().take(3) {
//!     println!("{} at {:?}, density {}", p.id, p.position, p.density);
//! }
//! ```

#![deny(missing_docs)]

pub mod boundary;
pub mod coupling;
pub mod error;
pub(crate) mod fluid;
mod id_map;
// The uniform grid is internal; it stays reachable (hidden from the docs, not a supported API)
// because tests/neighbors.rs checks it against a brute-force search.
#[doc(hidden)]
pub mod grid;
mod handles;
pub mod io;
pub mod kernel;
pub mod math;
pub mod open_boundary;
pub mod params;
pub mod probes;
pub mod scene;
pub(crate) mod solver;
pub mod stats;
pub mod world;

pub use error::{SphError, SphResult};
pub use fluid::ParticleState;
pub use open_boundary::{OpenBoundary, OpenBoundaryBuilder, OpenBoundaryCounts, OpenBoundaryKind};
pub use params::{
    AdaptiveSleep, Domain, FluidParams, NegativePressure, PaperSleep, Periodic, RepulsionReference,
    SimdMode, SleepMode, SolverParams, SpeedOfSound, Viscosity,
};
pub use stats::{DensityError, DtLimit, FrameReport, StageTimes, StateCounts, StepStats};
pub use world::{
    BoundaryForce, BoundaryHandle, BoundaryMotion, BoundaryOptions, FluidWorld, FluidWorldBuilder,
    OpenBoundaryHandle, ParticleData, ParticleId, ParticleIds, WallHandle,
};

/// The README's examples, compiled and run as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

/// The common imports: `use sleepy_sph::prelude::*;` (works next to
/// `use rapier3d::prelude::*;`).
pub mod prelude {
    pub use crate::boundary::{BoundarySamples, Wall};
    pub use crate::coupling::{CouplingMode, CouplingOptions, RapierCoupling};
    pub use crate::math::{Pose, Rotation, Vector};
    pub use crate::{
        AdaptiveSleep, BoundaryHandle, BoundaryMotion, BoundaryOptions, DensityError, FluidParams,
        FluidWorld, FrameReport, NegativePressure, OpenBoundary, OpenBoundaryBuilder,
        OpenBoundaryHandle, PaperSleep, ParticleData, ParticleId, ParticleIds, ParticleState,
        SleepMode, SolverParams, SpeedOfSound, SphError, SphResult, StateCounts, StepStats,
        Viscosity, WallHandle,
    };
}
