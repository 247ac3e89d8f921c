//! Coupling at the edges (docs/stability.md): colliders whose shape changes are sampled again,
//! meshes and heightfields sampled near the fluid grow their sampled part as the fluid spreads,
//! and identical shapes are sampled once.

mod common;

use rapier3d::geometry::{Cuboid, SharedShape};
use rapier3d::pipeline::PhysicsWorld;
use rapier3d::prelude::{ColliderBuilder, RigidBodyBuilder};
use sleepy_sph::coupling::{CouplingMode, DISPLACE_GAP, RapierCoupling, SamplingCounts};
use sleepy_sph::prelude::*;

const FRAME: f32 = 1.0 / 60.0;
/// The settled pool's surface (0.16 m of water) plus a spacing: a collider that displaces the
/// water it takes the place of raises nothing above it.
const SURFACE: f32 = 0.18;
/// Speed of a particle falling one spacing, `sqrt(2 g 0.02)` = 0.63 m/s: the pool's
/// re-settling around a new shape stays below it (a body pushed into deep water throws the
/// water out at metres per second: 18 m/s in the measurement of `CouplingOptions::displace_fluid`).
const SETTLING: f32 = 0.63;

/// The highest particle and the largest speed.
fn bounds(fluid: &FluidWorld) -> (f32, f32) {
    fluid.particles().fold((f32::MIN, 0.0f32), |(y, v), p| {
        (y.max(p.position.y), v.max(p.velocity.length()))
    })
}

/// Steps `coupling` until the fluid's time reaches `t`.
fn run_until(fluid: &mut FluidWorld, physics: &mut PhysicsWorld, c: &mut RapierCoupling, t: f64) {
    while fluid.time() < t {
        c.step(fluid, physics, FRAME, &(), &()).unwrap();
    }
}

/// Particles inside the axis-aligned box `centre ± half`, more than half a spacing behind its
/// faces.
fn inside_box(fluid: &FluidWorld, centre: Vector, half: Vector, s: f32) -> usize {
    fluid
        .particles()
        .filter(|p| {
            let d = (p.position - centre).abs();
            d.cmplt(half - Vector::splat(0.5 * s)).all()
        })
        .count()
}

/// A fixed collider whose shape changes is sampled again. A parentless cube of 0.1 m is
/// coupled above a settled, sleeping pool 0.16 m deep; its shape is then replaced
/// (`Collider::set_shape`) by a box 0.12 x 0.4 x 0.12 m whose lower 6 cm (3 spacings) are under
/// the surface, and later shrunk in place (`Collider::shape_mut`) to 0.06 x 0.4 x 0.06 m.
/// Expectations: after each change a new boundary object of the new shape stands for the
/// collider (more samples after the growth, fewer after the shrink); the grown box displaces
/// the fluid it occupies as a newly coupled collider does (exactly the particles inside it or
/// within `DISPLACE_GAP` of its faces), none is inside it 0.5 s later, and the pool stays still
/// (nothing above its surface plus a spacing, nothing as fast as a fall of one spacing);
/// 0.5 s after the shrink the pool is still bounded and the water has flowed into the freed
/// ring below the surface, at least half of the ring's lattice capacity. Before the fix the
/// samples of the first cube stayed where they were: the grown box stood in the water with
/// nothing in it, and the water inside stayed asleep.
#[test]
fn extreme_collider_reshaped() {
    let s = 0.02;
    let mut fluid = FluidWorld::builder()
        .spacing(s)
        .sleep(SleepMode::Adaptive(Default::default()))
        .build()
        .unwrap();
    fluid
        .add_box_tank(
            Vector::ZERO,
            Vector::new(0.3, 0.5, 0.3),
            BoundaryOptions::default(),
        )
        .unwrap();
    fluid
        .add_block(Vector::ZERO, Vector::new(0.3, 0.16, 0.3))
        .unwrap();
    let mut physics = PhysicsWorld::default();
    let centre = Vector::new(0.15, 0.3, 0.15);
    let cube = physics.insert_collider(
        ColliderBuilder::cuboid(0.05, 0.05, 0.05).translation(centre),
        None,
    );
    let mut coupling = RapierCoupling::new(CouplingMode::Lockstep).couple_only([cube]);
    common::rapier::settle_to_sleep(&mut fluid, &mut physics, &mut coupling);
    assert_eq!(
        fluid.state_counts().asleep,
        fluid.num_particles(),
        "the pool sleeps before the change"
    );
    let samples = |c: &RapierCoupling| c.coupled().find(|(h, _)| *h == cube).unwrap().1.samples;
    let (b0, n0) = (coupling.boundary_of(cube).unwrap(), samples(&coupling));

    // grow: a new shape object
    let grown = Vector::new(0.06, 0.2, 0.06);
    physics.colliders[cube].set_shape(SharedShape::cuboid(grown.x, grown.y, grown.z));
    let t0 = fluid.time();
    let n_before = fluid.num_particles();
    // what the grown box occupies: inside it or within a quarter spacing of its faces
    // (`DISPLACE_GAP`), the fluid a newly coupled collider of that shape would displace
    let occupied = fluid
        .particles()
        .filter(|p| {
            let d = (p.position - centre).abs() - grown;
            d.max(Vector::ZERO).length() < DISPLACE_GAP * s
        })
        .count();
    run_until(&mut fluid, &mut physics, &mut coupling, t0 + 0.5);
    let (b1, n1) = (coupling.boundary_of(cube).unwrap(), samples(&coupling));
    let (top1, vmax1) = bounds(&fluid);
    let inside = inside_box(&fluid, centre, grown, s);
    let removed = n_before - fluid.num_particles();
    println!(
        "grown: samples {n0} -> {n1}, boundary {b0:?} -> {b1:?}; {removed} particles removed \
         ({occupied} occupied the grown box); after 0.5 s {inside} particles inside it, highest \
         particle at {top1:.3} m, fastest {vmax1:.3} m/s"
    );
    assert_ne!(b0, b1, "a new boundary object for the new shape");
    assert!(
        n1 > n0,
        "the grown shape has more samples ({n1} against {n0})"
    );
    assert_eq!(
        removed, occupied,
        "the fluid the grown box occupies is displaced"
    );
    assert_eq!(inside, 0, "particles inside the grown box");
    assert!(
        top1 < SURFACE && vmax1 < SETTLING,
        "the pool stays still: highest particle {top1} m (surface {SURFACE}), fastest {vmax1} m/s"
    );

    // shrink in place: `shape_mut` copies the shape the coupling holds
    let shrunk = Vector::new(0.03, 0.2, 0.03);
    physics.colliders[cube]
        .shape_mut()
        .as_shape_mut::<Cuboid>()
        .unwrap()
        .half_extents = shrunk;
    let t1 = fluid.time();
    run_until(&mut fluid, &mut physics, &mut coupling, t1 + 0.5);
    let (top2, vmax2) = bounds(&fluid);
    let (b2, n2) = (coupling.boundary_of(cube).unwrap(), samples(&coupling));
    // the freed ring below the surface: outside the shrunk box (plus the half spacing its
    // samples keep the water from), inside the grown one, from the grown box's bottom to 0.14 m
    let ring = fluid
        .particles()
        .filter(|p| {
            let d = (p.position - centre).abs();
            let r = d.x.max(d.z);
            p.position.y > centre.y - grown.y
                && p.position.y < 0.14
                && r < grown.x
                && r > shrunk.x + 0.5 * s
        })
        .count();
    let ring_volume = ((2.0 * grown.x).powi(2) - (2.0 * (shrunk.x + 0.5 * s)).powi(2))
        * (0.14 - (centre.y - grown.y));
    let capacity = ring_volume / (s * s * s);
    println!(
        "shrunk: samples {n1} -> {n2}, boundary {b1:?} -> {b2:?}; after 0.5 s {ring} particles \
         in the freed ring below 0.14 m (lattice capacity {capacity:.0}), highest particle at \
         {top2:.3} m, fastest {vmax2:.3} m/s"
    );
    assert!(
        top2 < SURFACE && vmax2 < 2.0 * SETTLING,
        "the pool stays bounded: highest particle {top2} m, fastest {vmax2} m/s"
    );
    assert_ne!(b1, b2, "a new boundary object for the shrunk shape");
    assert!(
        n2 < n1,
        "the shrunk shape has fewer samples ({n2} against {n1})"
    );
    assert!(
        ring as f32 >= 0.5 * capacity,
        "the water flows into the freed ring: {ring} particles, capacity {capacity:.0}"
    );
}

/// A collapsing column of water on a large fixed floor (a mesh, then a heightfield, 4 x 4 m):
/// the floor is sampled only near the fluid when it is coupled (the block's box grown by half
/// its side and four spacings: 0.56 m wide), and the water spreads beyond that within half a
/// second. Expectation: the sampled part grows as the water comes near its edge, so that after
/// 1.5 s no particle has fallen through the floor (none below it by more than a spacing), and
/// the floor has more samples than at registration. Before the fix the water ran off the
/// sampled patch and fell.
fn floor_grows(name: &str, floor: ColliderBuilder) {
    let s = 0.02;
    let mut fluid = FluidWorld::builder().spacing(s).build().unwrap();
    fluid
        .add_block(Vector::new(-0.1, 0.0, -0.1), Vector::new(0.1, 0.2, 0.1))
        .unwrap();
    let mut physics = PhysicsWorld::default();
    let h = physics.insert_collider(floor, None);
    let mut coupling = RapierCoupling::new(CouplingMode::Lockstep);
    coupling
        .sync(&mut fluid, &physics.bodies, &physics.colliders)
        .unwrap();
    let n0 = coupling.coupled().find(|(c, _)| *c == h).unwrap().1.samples;
    run_until(&mut fluid, &mut physics, &mut coupling, 1.5);
    let n1 = coupling.coupled().find(|(c, _)| *c == h).unwrap().1.samples;
    let fallen = fluid.particles().filter(|p| p.position.y < -s).count();
    let spread = fluid
        .particles()
        .map(|p| p.position.x.abs().max(p.position.z.abs()))
        .fold(0.0f32, f32::max);
    println!(
        "{name}: floor samples {n0} -> {n1}; after 1.5 s the water reaches {spread:.2} m from \
         the centre, {fallen} of {} particles below the floor",
        fluid.num_particles()
    );
    assert!(
        spread > 0.4,
        "the water spreads beyond the first patch ({spread} m)"
    );
    assert!(n1 > n0, "the sampled part grew ({n0} -> {n1} samples)");
    assert_eq!(fallen, 0, "particles fell through the floor");
}

#[test]
fn extreme_mesh_floor_region_grows() {
    let (a, y) = (2.0, 0.0);
    let vertices = vec![
        Vector::new(-a, y, -a),
        Vector::new(a, y, -a),
        Vector::new(a, y, a),
        Vector::new(-a, y, a),
    ];
    // faces wound so that their normals point up, into the water
    let indices = vec![[0, 2, 1], [0, 3, 2]];
    floor_grows("mesh", ColliderBuilder::trimesh(vertices, indices).unwrap());
}

#[test]
fn extreme_heightfield_floor_region_grows() {
    let n = 21;
    let heights = rapier3d::parry::utils::Array2::new(n, n, vec![0.0; n * n]);
    floor_grows(
        "heightfield",
        ColliderBuilder::heightfield(heights, Vector::new(4.0, 1.0, 4.0)),
    );
}

/// Identical shapes are sampled once: twenty floating boxes built separately with the same
/// half extents and two of another size, coupled to a pool. Expectation: two shapes sampled,
/// twenty colliders given the samples of one sampled before, and every box of a size with the
/// same number of samples.
#[test]
fn coupling_identical_shapes_sampled_once() {
    let s = 0.02;
    let mut fluid = FluidWorld::builder().spacing(s).build().unwrap();
    fluid
        .add_box_tank(
            Vector::ZERO,
            Vector::new(1.2, 0.4, 1.2),
            BoundaryOptions::default(),
        )
        .unwrap();
    fluid
        .add_block(Vector::ZERO, Vector::new(1.2, 0.1, 1.2))
        .unwrap();
    let mut physics = PhysicsWorld::default();
    let mut small = Vec::new();
    let mut large = Vec::new();
    for k in 0..22 {
        let (i, j) = (k % 5, k / 5);
        let p = Vector::new(0.15 + 0.22 * i as f32, 0.2, 0.15 + 0.22 * j as f32);
        let body = physics.insert_body(RigidBodyBuilder::dynamic().translation(p));
        let half = if k < 20 { 0.04 } else { 0.06 };
        let c = physics.insert_collider(
            ColliderBuilder::cuboid(half, half, half).density(500.0),
            Some(body),
        );
        if k < 20 {
            small.push(c)
        } else {
            large.push(c)
        };
    }
    let mut coupling = RapierCoupling::new(CouplingMode::Lockstep);
    coupling
        .sync(&mut fluid, &physics.bodies, &physics.colliders)
        .unwrap();
    let counts = coupling.sampling_counts();
    let samples = |hs: &[rapier3d::prelude::ColliderHandle]| -> Vec<usize> {
        hs.iter()
            .map(|h| coupling.coupled().find(|(c, _)| c == h).unwrap().1.samples)
            .collect()
    };
    let (ns, nl) = (samples(&small), samples(&large));
    println!("{counts:?}; small boxes {:?}, large {:?}", ns[0], nl[0]);
    assert_eq!(
        counts,
        SamplingCounts {
            sampled: 2,
            reused: 20
        }
    );
    assert!(ns.iter().all(|&n| n == ns[0]) && nl.iter().all(|&n| n == nl[0]));
    assert!(nl[0] > ns[0]);
    // and the coupled world steps
    run_until(&mut fluid, &mut physics, &mut coupling, 0.05);
}

/// Spray thrown fast onto terrain: 25 lone drops 3 spacings apart (no neighbours, so no
/// pressure of their own) released 0.1 m above a fixed floor (a heightfield, then a mesh,
/// 2 x 2 m) at `speed` downwards. Meshes and heightfields get no solid behind their one layer
/// of samples (they may be open surfaces), so nothing would put back a drop that passed it.
/// Expectation: after 0.3 s no drop is below the floor by more than half a spacing within its
/// extent (one thrown past the edge falls). Measured: none passes at 5, 20, 50 or 100 m/s (the
/// CFL step keeps each substep's motion a fraction of the support, and the samples' pressure
/// stops a lone drop), nor a block of 125 particles at 5-20 m/s.
fn fast_onto_floor(name: &str, floor: ColliderBuilder, speed: f32) -> usize {
    let s = 0.02;
    let mut fluid = FluidWorld::builder().spacing(s).build().unwrap();
    // spray: 25 lone drops 3 spacings apart (no neighbours, so no pressure of their own)
    let drops: Vec<Vector> = (0..25)
        .map(|k| {
            Vector::new(
                3.0 * s * (k % 5) as f32 - 0.12,
                0.1,
                3.0 * s * (k / 5) as f32 - 0.12,
            )
        })
        .collect();
    fluid.add_particles(&drops, |_| Vector::ZERO).unwrap();
    let ids: Vec<_> = fluid.particles().map(|p| p.id).collect();
    for id in ids {
        fluid
            .set_velocity(id, Vector::new(0.0, -speed, 0.0))
            .unwrap();
    }
    let mut physics = PhysicsWorld::default();
    physics.insert_collider(floor, None);
    let mut coupling = RapierCoupling::new(CouplingMode::Lockstep);
    // below the floor, within its extent (splash thrown beyond its edge falls past it)
    let through = |f: &FluidWorld| {
        f.particles()
            .filter(|p| {
                p.position.y < -0.5 * s && p.position.x.abs().max(p.position.z.abs()) < 1.0 - s
            })
            .count()
    };
    let mut below_max = 0;
    while fluid.time() < 0.3 {
        coupling
            .step(&mut fluid, &mut physics, FRAME, &(), &())
            .unwrap();
        below_max = below_max.max(through(&fluid));
    }
    let below = through(&fluid);
    println!(
        "{name} at {speed} m/s: after 0.3 s {below} of {} particles through the floor (at most \
         {below_max} after a frame)",
        fluid.num_particles()
    );
    below
}

fn flat_heightfield() -> ColliderBuilder {
    let n = 11;
    let heights = rapier3d::parry::utils::Array2::new(n, n, vec![0.0; n * n]);
    ColliderBuilder::heightfield(heights, Vector::new(2.0, 1.0, 2.0))
}

fn mesh_floor() -> ColliderBuilder {
    let a = 1.0;
    let vertices = vec![
        Vector::new(-a, 0.0, -a),
        Vector::new(a, 0.0, -a),
        Vector::new(a, 0.0, a),
        Vector::new(-a, 0.0, a),
    ];
    let indices = vec![[0, 2, 1], [0, 3, 2]];
    ColliderBuilder::trimesh(vertices, indices).unwrap()
}

#[test]
fn extreme_fast_water_onto_terrain() {
    for speed in [5.0, 20.0, 50.0] {
        let hf = fast_onto_floor("heightfield", flat_heightfield(), speed);
        let mesh = fast_onto_floor("mesh", mesh_floor(), speed);
        assert_eq!(
            (hf, mesh),
            (0, 0),
            "particles below the floor at {speed} m/s"
        );
    }
}

/// A mesh floor whose sampled part grew, checkpointed and resumed as `RapierCoupling`'s docs
/// say (a new world built the same way, a new coupling synced, then the saved coupling and the
/// fluid snapshot restored through JSON): the resumed coupling samples the grown part again, so
/// the water that has spread beyond the first patch does not fall through. Expectation: 0 of
/// the particles below the floor at 1.5 s, and the floor's samples after the resume as many as
/// before the checkpoint.
#[test]
fn extreme_mesh_floor_region_after_resume() {
    let s = 0.02;
    let build = || {
        let mut fluid = FluidWorld::builder().spacing(s).build().unwrap();
        fluid
            .add_block(Vector::new(-0.1, 0.0, -0.1), Vector::new(0.1, 0.2, 0.1))
            .unwrap();
        let a = 2.0;
        let vertices = vec![
            Vector::new(-a, 0.0, -a),
            Vector::new(a, 0.0, -a),
            Vector::new(a, 0.0, a),
            Vector::new(-a, 0.0, a),
        ];
        let mut physics = PhysicsWorld::default();
        let h = physics.insert_collider(
            ColliderBuilder::trimesh(vertices, vec![[0, 2, 1], [0, 3, 2]]).unwrap(),
            None,
        );
        let mut coupling = RapierCoupling::new(CouplingMode::Lockstep);
        coupling
            .sync(&mut fluid, &physics.bodies, &physics.colliders)
            .unwrap();
        (fluid, physics, coupling, h)
    };
    let (mut fluid, mut physics, mut coupling, h) = build();
    let first = coupling.coupled().find(|(c, _)| *c == h).unwrap().1.samples;
    run_until(&mut fluid, &mut physics, &mut coupling, 0.6);
    let grown = coupling.coupled().find(|(c, _)| *c == h).unwrap().1.samples;
    let snap = serde_json::to_string(&fluid.snapshot()).unwrap();
    let saved = serde_json::to_string(&coupling).unwrap();

    let (mut fluid2, mut physics2, _fresh, _) = build();
    let mut coupling2: RapierCoupling = serde_json::from_str(&saved).unwrap();
    fluid2
        .restore(&serde_json::from_str(&snap).unwrap())
        .unwrap();
    run_until(&mut fluid2, &mut physics2, &mut coupling2, 0.6 + 1.0 / 60.0);
    let resumed = coupling2
        .coupled()
        .find(|(c, _)| *c == h)
        .unwrap()
        .1
        .samples;
    run_until(&mut fluid2, &mut physics2, &mut coupling2, 1.5);
    let fallen = fluid2.particles().filter(|p| p.position.y < -s).count();
    println!(
        "floor samples {first} at registration, {grown} at the checkpoint (0.6 s), {resumed} \
         after the resume; {fallen} of {} particles below the floor at 1.5 s",
        fluid2.num_particles()
    );
    assert!(grown > first, "the patch grew before the checkpoint");
    assert!(resumed >= grown, "the resumed floor has the grown patch");
    assert_eq!(
        fallen, 0,
        "particles fell through the floor after the resume"
    );
}
