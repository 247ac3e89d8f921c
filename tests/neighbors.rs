//! The uniform-grid neighbour search against brute force.

use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use sleepy_sph::grid::{GridScratch, UniformGrid};
use sleepy_sph::math::Vector;
use std::collections::BTreeSet;

/// A random point set: a cluster around a base point (which may be far from the origin and have
/// negative coordinates), optionally snapped to a lattice so that pairs sit exactly at the search
/// radius and points exactly on cell faces, plus a few sparse outliers.
#[derive(Debug, Clone)]
struct Case {
    points: Vec<Vector>,
    radius: f32,
    /// Cell size requested from the grid, as a multiple of the radius (>= 1).
    cell_factor: f32,
}

fn coord() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(0.0f32),
        -10.0f32..10.0,
        1.0e3f32..1.0e4,
        -1.0e4f32..-1.0e3,
    ]
}

fn case() -> impl Strategy<Value = Case> {
    (
        (coord(), coord(), coord()),
        prop_oneof![Just(0.01f32), 0.005f32..1.0, Just(0.1f32)],
        1.0f32..2.5,
        1.0f32..8.0,
        any::<bool>(),
        prop::collection::vec((0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0), 1..400),
        prop::collection::vec((-2.0e4f32..2.0e4, -2.0e4f32..2.0e4, -2.0e4f32..2.0e4), 0..4),
    )
        .prop_map(
            |(base, radius, cell_factor, extent_r, lattice, unit, outliers)| {
                let base = Vector::new(base.0, base.1, base.2);
                let extent = extent_r * radius;
                let step = 0.5 * radius;
                let mut points: Vec<Vector> = unit
                    .iter()
                    .map(|&(x, y, z)| {
                        let mut d = Vector::new(x, y, z) * extent;
                        if lattice {
                            d = (d / step).round() * step;
                        }
                        base + d
                    })
                    .collect();
                points.extend(outliers.iter().map(|&(x, y, z)| Vector::new(x, y, z)));
                // an outlier next to a cluster point far from everything else
                if let Some(&p) = points.first() {
                    points.push(p + Vector::new(0.5 * radius, 0.0, 0.0));
                }
                Case {
                    points,
                    radius,
                    cell_factor,
                }
            },
        )
}

fn within(a: Vector, b: Vector, r: f32) -> bool {
    (a - b).length_squared() < r * r
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn neighbor_search_matches_brute_force(c in case()) {
        let n = c.points.len();
        let r = c.radius;
        let mut grid = UniformGrid::default();
        let mut scratch = GridScratch::default();
        let mut order = Vec::new();
        let pts = &c.points;
        grid.build(n, |i| pts[i], r * c.cell_factor, &mut scratch, &mut order);
        prop_assert!(grid.cell_size() >= r, "cell {} smaller than radius {}", grid.cell_size(), r);
        prop_assert_eq!(grid.len(), n);
        // order is a permutation
        let perm: BTreeSet<u32> = order.iter().copied().collect();
        prop_assert_eq!(perm.len(), n, "order is not a permutation of 0..n");
        prop_assert!(order.iter().all(|&k| (k as usize) < n));
        for i in 0..n {
            let p = pts[i];
            let brute: BTreeSet<usize> =
                (0..n).filter(|&j| j != i && within(p, pts[j], r)).collect();
            let mut found = BTreeSet::new();
            let mut visits = 0usize;
            grid.for_each_span(p, r, |a, b| {
                for &o in &order[a..b] {
                    let j = o as usize;
                    visits += 1;
                    if j != i && within(p, pts[j], r) {
                        found.insert(j);
                    }
                }
            });
            prop_assert!(visits <= 27 * n, "point visited more than once per span set");
            prop_assert_eq!(
                &found, &brute,
                "point {} at {:?}: grid found {:?}, brute force {:?} (radius {}, cell {})",
                i, p, found, brute, r, grid.cell_size()
            );
        }
    }
}
