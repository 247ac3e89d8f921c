//! Boundary samples per shape, so that colliders of the same shape (twenty identical boxes in a
//! harbour) are sampled once.

use crate::boundary::{BoundarySamples, SamplingOptions, sample_shape};
use crate::error::SphResult;
use rapier3d::geometry::{SharedShape, TypedShape};
use std::collections::HashMap;

/// What identifies a shape's samples: the shape (by value for the primitives, whose `Debug`
/// form prints every parameter exactly; by object for the others, whose clone the cache keeps
/// alive, so that the address cannot be reused) and the sampling options.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum ShapeKey {
    Value(String, [u32; 2]),
    Object(usize, [u32; 2]),
}

/// How often [`crate::coupling::RapierCoupling`] sampled a shape and how often it reused the
/// samples of an identical one ([`crate::coupling::RapierCoupling::sampling_counts`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SamplingCounts {
    /// Shapes sampled (meshes, heightfields and compounds sampled near the fluid included).
    pub sampled: usize,
    /// Colliders that got the samples of a shape sampled before.
    pub reused: usize,
}

/// Samples of the shapes sampled so far, without a region (meshes and heightfields sampled
/// near the fluid are not kept: their region differs with the pose).
#[derive(Clone, Default)]
pub(crate) struct SampleCache {
    entries: HashMap<ShapeKey, (SharedShape, BoundarySamples)>,
    pub counts: SamplingCounts,
}

impl std::fmt::Debug for SampleCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SampleCache")
            .field("shapes", &self.entries.len())
            .field("counts", &self.counts)
            .finish()
    }
}

fn key(shape: &SharedShape, opts: &SamplingOptions) -> ShapeKey {
    let o = [opts.spacing.to_bits(), opts.inset.to_bits()];
    match shape.as_typed_shape() {
        TypedShape::Ball(_)
        | TypedShape::Cuboid(_)
        | TypedShape::Capsule(_)
        | TypedShape::Cylinder(_)
        | TypedShape::Cone(_)
        | TypedShape::RoundCuboid(_)
        | TypedShape::RoundCylinder(_)
        | TypedShape::RoundCone(_)
        | TypedShape::Segment(_)
        | TypedShape::Triangle(_)
        | TypedShape::RoundTriangle(_)
        | TypedShape::HalfSpace(_) => ShapeKey::Value(format!("{:?}", shape.as_typed_shape()), o),
        _ => ShapeKey::Object(std::sync::Arc::as_ptr(&shape.0) as *const u8 as usize, o),
    }
}

impl SampleCache {
    /// The samples of `shape` with `opts`: sampled (and, without a region, kept), or those of
    /// the identical shape sampled before. Errors are [`sample_shape`]'s.
    pub fn samples(
        &mut self,
        shape: &SharedShape,
        opts: &SamplingOptions,
    ) -> SphResult<BoundarySamples> {
        let k = (opts.region.is_none()).then(|| key(shape, opts));
        if let Some(k) = &k
            && let Some((_, s)) = self.entries.get(k)
        {
            self.counts.reused += 1;
            return Ok(s.clone());
        }
        let points = sample_shape(shape.as_ref(), opts)?;
        let samples = BoundarySamples::from_points(points, opts.spacing).with_depth(opts.inset);
        self.counts.sampled += 1;
        if let Some(k) = k {
            self.entries.insert(k, (shape.clone(), samples.clone()));
        }
        Ok(samples)
    }
}
