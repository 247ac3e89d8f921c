use super::SAMPLE_INSET;
use crate::math::Vector;

/// Sample points of an open-top box tank whose inner (wetted) faces are the box
/// `inner_min..inner_max`: a floor and four side walls, one layer, placed
/// [`SAMPLE_INSET`]` * spacing` behind the inner faces (see the module docs). The walls rise to
/// `inner_max.y`. Points lie on a lattice of step close to `spacing` along each axis, each point
/// once.
pub fn box_tank_samples(inner_min: Vector, inner_max: Vector, spacing: f32) -> Vec<Vector> {
    box_samples(inner_min, inner_max, spacing, false)
}

/// As [`box_tank_samples`], with a lid: a closed box whose inner faces are
/// `inner_min..inner_max`.
pub fn closed_box_samples(inner_min: Vector, inner_max: Vector, spacing: f32) -> Vec<Vector> {
    box_samples(inner_min, inner_max, spacing, true)
}

fn box_samples(inner_min: Vector, inner_max: Vector, spacing: f32, lid: bool) -> Vec<Vector> {
    let inset = SAMPLE_INSET * spacing;
    let lo = inner_min - Vector::splat(inset);
    let top = if lid {
        inner_max.y + inset
    } else {
        inner_max.y
    };
    let hi = Vector::new(inner_max.x + inset, top, inner_max.z + inset);
    let ext = hi - lo;
    let count = |e: f32| ((e / spacing).round() as i64).max(1);
    let (nx, ny, nz) = (count(ext.x), count(ext.y), count(ext.z));
    let step = Vector::new(ext.x / nx as f32, ext.y / ny as f32, ext.z / nz as f32);
    let mut points = Vec::new();
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                let on_wall = i == 0 || i == nx || k == 0 || k == nz || j == 0 || (lid && j == ny);
                if on_wall {
                    points.push(lo + Vector::new(i as f32, j as f32, k as f32) * step);
                }
            }
        }
    }
    points
}
