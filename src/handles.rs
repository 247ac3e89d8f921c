//! Opaque handles and ids of what a [`FluidWorld`](crate::FluidWorld) holds, in the style of
//! Rapier's handles: small `Copy` values that compare, hash and sort, and never expose how the
//! world stores what they name.

use std::fmt;
use std::iter::FusedIterator;

/// Stable id of a fluid particle of a [`FluidWorld`](crate::FluidWorld).
///
/// Given when the particle is added ([`FluidWorld::add_block`](crate::FluidWorld::add_block),
/// [`FluidWorld::add_particles`](crate::FluidWorld::add_particles)), it survives the internal
/// re-sorting and is never reused after the particle is removed. Ids are given consecutively from 0
/// in the order particles are added.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(transparent)]
#[repr(transparent)]
pub struct ParticleId(u32);

impl ParticleId {
    /// The id with this raw value ([`ParticleId::index`]), e.g. read back from an output file.
    /// Whether a particle has it is checked where it is used
    /// ([`FluidWorld::particle`](crate::FluidWorld::particle)).
    pub const fn from_raw(index: u32) -> Self {
        Self(index)
    }

    /// The raw value: stable for the particle's lifetime, and the integer written as the
    /// particle's id in output files (CSV, VTK, PLY) and checkpoints.
    pub const fn index(self) -> u32 {
        self.0
    }
}

/// Prints the raw value ([`ParticleId::index`]), as in error messages and output files.
impl fmt::Display for ParticleId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

/// The ids of particles added together ([`FluidWorld::add_block`](crate::FluidWorld::add_block),
/// [`FluidWorld::add_particles`](crate::FluidWorld::add_particles)): consecutive, the `k`-th for
/// the `k`-th point added.
///
/// An iterator over the ids (like a `Range`: iterating consumes it, so clone it to keep it),
/// with random access by position ([`ParticleIds::get`]) and its inverse
/// ([`ParticleIds::offset_of`]).
///
/// ```
/// use sleepy_sph::prelude::*;
///
/// let mut world = FluidWorld::builder().spacing(0.1).build()?;
/// let ids = world.add_block(Vector::ZERO, Vector::splat(0.3))?;
/// assert_eq!(ids.len(), 27);
/// let first = ids.first().unwrap();
/// assert_eq!(ids.offset_of(first), Some(0));
/// for id in ids.clone() {
///     assert!(world.particle(id).is_some());
/// }
/// # Ok::<(), SphError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ParticleIds {
    start: u32,
    end: u32,
}

impl ParticleIds {
    pub(crate) fn new(start: u32, end: u32) -> Self {
        Self { start, end }
    }

    /// The first id left, if any.
    pub fn first(&self) -> Option<ParticleId> {
        self.get(0)
    }

    /// The id at position `k` of the ids left (the `k`-th point added, before any iteration).
    pub fn get(&self, k: usize) -> Option<ParticleId> {
        (k < self.len()).then(|| ParticleId(self.start + k as u32))
    }

    /// The position of `id` among the ids left: the inverse of [`ParticleIds::get`].
    pub fn offset_of(&self, id: ParticleId) -> Option<usize> {
        self.contains(id).then(|| (id.0 - self.start) as usize)
    }

    /// Whether `id` is one of the ids left.
    pub fn contains(&self, id: ParticleId) -> bool {
        (self.start..self.end).contains(&id.0)
    }

    /// Number of ids left.
    pub fn len(&self) -> usize {
        (self.end - self.start) as usize
    }

    /// Whether no id is left.
    pub fn is_empty(&self) -> bool {
        self.start == self.end
    }
}

impl Iterator for ParticleIds {
    type Item = ParticleId;

    fn next(&mut self) -> Option<ParticleId> {
        let id = self.first()?;
        self.start += 1;
        Some(id)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.len(), Some(self.len()))
    }
}

impl DoubleEndedIterator for ParticleIds {
    fn next_back(&mut self) -> Option<ParticleId> {
        if self.start == self.end {
            return None;
        }
        self.end -= 1;
        Some(ParticleId(self.end))
    }
}

impl ExactSizeIterator for ParticleIds {}

impl FusedIterator for ParticleIds {}

/// Handle of a boundary object added to a [`FluidWorld`](crate::FluidWorld)
/// ([`FluidWorld::add_boundary`](crate::FluidWorld::add_boundary)). Stays valid (and is never
/// reused) after other objects are removed.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct BoundaryHandle(u32);

impl BoundaryHandle {
    pub(crate) fn from_index(index: usize) -> Self {
        Self(index as u32)
    }

    pub(crate) fn index(self) -> usize {
        self.0 as usize
    }
}

/// Handle of a wall-weight wall added to a [`FluidWorld`](crate::FluidWorld)
/// ([`FluidWorld::add_wall`](crate::FluidWorld::add_wall)). Stays valid (and is never reused) after
/// other walls are removed.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct WallHandle(u32);

impl WallHandle {
    pub(crate) fn from_index(index: usize) -> Self {
        Self(index as u32)
    }

    pub(crate) fn index(self) -> usize {
        self.0 as usize
    }
}

/// Handle of an open boundary (an inflow or outflow) added to a [`FluidWorld`](crate::FluidWorld)
/// ([`FluidWorld::add_open_boundary`](crate::FluidWorld::add_open_boundary)). Stays valid (and is
/// never reused) after others are removed.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct OpenBoundaryHandle(u32);

impl OpenBoundaryHandle {
    pub(crate) fn from_index(index: usize) -> Self {
        Self(index as u32)
    }

    pub(crate) fn index(self) -> usize {
        self.0 as usize
    }
}
