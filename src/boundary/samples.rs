use crate::grid::{GridScratch, UniformGrid};
use crate::kernel::CubicSpline;
use crate::math::Vector;
use rayon::prelude::*;

/// Boundary particles of one object, in the object's local frame, with their Akinci volumes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BoundarySamples {
    points: Vec<Vector>,
    volumes: Vec<f32>,
}

impl BoundarySamples {
    /// Samples at `points` (local frame) for a fluid of the given spacing; computes each
    /// sample's volume `V_b = 1 / sum_k W(x_b - x_k)` over these points.
    pub fn from_points(points: Vec<Vector>, spacing: f32) -> Self {
        let kernel = CubicSpline::new(spacing);
        let volumes = akinci_volumes(&points, &kernel);
        Self { points, volumes }
    }

    /// The sample positions in the object's local frame.
    pub fn points(&self) -> &[Vector] {
        &self.points
    }

    /// The volume `V_b` of each sample in m³.
    pub fn volumes(&self) -> &[f32] {
        &self.volumes
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// `1 / sum_k W(x_b - x_k)` for every point, the sum over all points of the set (itself included).
fn akinci_volumes(points: &[Vector], kernel: &CubicSpline) -> Vec<f32> {
    let mut grid = UniformGrid::default();
    let mut order = Vec::new();
    grid.build(
        points.len(),
        |i| points[i],
        0.5 * kernel.support(),
        &mut GridScratch::default(),
        &mut order,
    );
    let sorted: Vec<Vector> = order.iter().map(|&i| points[i as usize]).collect();
    let r2max = kernel.support() * kernel.support();
    let mut volumes = vec![0.0; points.len()];
    let sums: Vec<f32> = sorted
        .par_iter()
        .map(|&p| {
            let mut sum = 0.0;
            grid.for_each_span(p, kernel.support(), |a, b| {
                for &q in &sorted[a..b] {
                    let d2 = (p - q).length_squared();
                    if d2 < r2max {
                        sum += kernel.w(d2.sqrt());
                    }
                }
            });
            sum
        })
        .collect();
    for (k, &i) in order.iter().enumerate() {
        volumes[i as usize] = 1.0 / sums[k];
    }
    volumes
}
