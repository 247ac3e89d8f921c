//! Times the boundary sampler on a 1 m cube: the cuboid (lattice) path at spacing 0.02 and the
//! same cube as a triangle mesh (the relaxed mesh path, much slower) at 0.05. Release build:
//!
//! ```text
//! cargo run --release --example sampling_bench
//! ```

use rapier3d::parry::shape::{Cuboid, TriMesh};
use sleepy_sph::boundary::{SamplingOptions, sample_shape};
use sleepy_sph::math::Vector;
use std::time::Instant;

/// Median of `runs` timings of `f`, in ms, and the sample count.
fn time(runs: usize, f: impl Fn() -> usize) -> (f64, usize) {
    let mut ms = Vec::with_capacity(runs);
    let mut n = 0;
    for _ in 0..runs {
        let t0 = Instant::now();
        n = f();
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    ms.sort_by(f64::total_cmp);
    (ms[runs / 2], n)
}

fn main() {
    let cube = Cuboid::new(Vector::splat(0.5));
    let (ms, n) = time(5, || {
        sample_shape(&cube, &SamplingOptions::new(0.02))
            .expect("cuboid")
            .len()
    });
    println!("1 m cube at 0.02: {n} samples, median of 5: {ms:.2} ms");
    let (v, i) = cube.to_trimesh();
    let mesh = TriMesh::new(v, i).expect("mesh");
    let (ms, n) = time(5, || {
        sample_shape(&mesh, &SamplingOptions::new(0.05))
            .expect("trimesh")
            .len()
    });
    println!("1 m cube as a trimesh at 0.05: {n} samples, median of 5: {ms:.1} ms");
}
