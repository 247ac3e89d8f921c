//! Fixed cuboids between 1.2 and 3 spacings thick hold water lower than thick ones: a known
//! defect, measured here and left open (found with the open channel: walls of fixed Rapier
//! cuboids two spacings thick let the water sink and spill).
//!
//! A cuboid is sampled as the shell of the box shrunk by `SAMPLE_INSET` (0.6 spacing): one
//! sheet of samples 0.6 spacing behind each face. Measured (`PROBE=1 cargo test --release
//! --test thin_plates -- --ignored --nocapture`), a column 10 x 10 x 10 particles settled on a
//! floor T spacings thick, the mean height of its bottom layer above the floor's face, in
//! spacings (a floor 5 spacings thick: 0.435):
//!
//! | T | 1.2 | 1.5 | 1.7 | 2.0 | 2.1 | 2.4 | 3.0 |
//! | --- | --- | --- | --- | --- | --- | --- | --- |
//! | bottom layer | 0.435 | 0.235 | 0.166 | 0.113 | 0.305 | 0.392 | 0.435 |
//!
//! Two causes. Below 2.02 spacings the two sheets would be closer than the sampler's smallest
//! gap (0.82 spacing) and are merged into one mid-plane, up to 0.4 spacing deeper than a face's
//! sheet (keeping both sheets down to a 0.4-spacing gap was tried: 1.7 spacings then gives
//! 0.262, 2.0 gives 0.300, still short). Up to about 3.2 spacings, the sheet under the
//! water has the opposite sheet within its kernel support, and a sample's Akinci volume
//! `1 / sum_k W` counts those samples too: the wetted sheet's volumes, and the pressure they
//! give, come out smaller, although the opposite sheet is too far to touch the fluid. The fix
//! to try: leave out of a sample's volume sum the samples of a parallel sheet offset along its
//! normal; it changes the volumes of every thin body (the default scene's boxes are 2.7
//! spacings tall), so it needs the whole suite re-measured.
use sleepy_sph::scene::{Scene, SceneRunner};

const S: f32 = 0.02;

/// Mean height of the lowest 100 particles (the bottom layer of a 10 × 10 column) and of all,
/// in spacings above the floor's top face (y = 0), after 0.6 s of settling.
fn settled_heights(floor_thickness: f32) -> (f32, f32) {
    let half = 0.5 * floor_thickness * S;
    let scene = format!(
        r#"
name = "thin_floor"
preset = "accurate"
duration = 0.6
[sleep]
mode = "off"
[fluid]
spacing = {S}
[rapier]
fluid_friction = 0.0
[[block]]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.2, 0.2]
[[body]]
name = "pool"
type = "fixed"
[[body.collider]]
shape = "cuboid"
half_extents = [0.3, {half}, 0.3]
position = [0.1, -{half}, 0.1]
[[body.collider]]
shape = "cuboid"
half_extents = [0.05, 0.2, 0.3]
position = [-0.05, 0.2, 0.1]
[[body.collider]]
shape = "cuboid"
half_extents = [0.05, 0.2, 0.3]
position = [0.25, 0.2, 0.1]
[[body.collider]]
shape = "cuboid"
half_extents = [0.3, 0.2, 0.05]
position = [0.1, 0.2, -0.05]
[[body.collider]]
shape = "cuboid"
half_extents = [0.3, 0.2, 0.05]
position = [0.1, 0.2, 0.25]
[output]
fps = 50
"#
    );
    let scene = Scene::parse(&scene, "thin_floor").unwrap();
    let mut runner = SceneRunner::new(scene).unwrap();
    while !runner.is_finished() {
        runner.step_frame().unwrap();
        // damped settling: the pool comes to rest within the run
        let fluid = &mut runner.built_mut().fluid;
        let ids: Vec<_> = fluid.particles().map(|p| (p.id, p.velocity)).collect();
        for (id, v) in ids {
            fluid.set_velocity(id, v * 0.5).unwrap();
        }
    }
    let mut ys: Vec<f32> = runner.fluid().particles().map(|p| p.position.y).collect();
    assert_eq!(ys.len(), 1000);
    ys.sort_by(f32::total_cmp);
    let bottom = ys[..100].iter().sum::<f32>() / 100.0 / S;
    let all = ys.iter().sum::<f32>() / ys.len() as f32 / S;
    (bottom, all)
}

#[test]
#[ignore = "known defect (module docs): a floor 1.7 spacings thick holds the water 0.27 spacing low"]
fn plates_two_spacings_thick_hold_water_where_thick_ones_do() {
    let (thick_bottom, thick_all) = settled_heights(5.0);
    println!("floor 5 spacings: bottom layer {thick_bottom:.3}, mean {thick_all:.3} spacings");
    // the lattice starts with the bottom layer half a spacing above the floor
    assert!(
        (thick_bottom - 0.5).abs() < 0.2,
        "thick floor: bottom layer at {thick_bottom:.3} spacings"
    );
    for t in [1.5, 1.7, 2.0, 2.1, 2.4] {
        if std::env::var("PROBE").is_ok() {
            let (b, a) = settled_heights(t);
            println!("floor {t} spacings: bottom layer {b:.3}, mean {a:.3} spacings");
            continue;
        }
        let (bottom, all) = settled_heights(t);
        println!("floor {t} spacings: bottom layer {bottom:.3}, mean {all:.3} spacings");
        assert!(
            (bottom - thick_bottom).abs() < 0.1 && (all - thick_all).abs() < 0.1,
            "floor {t} spacings thick: bottom layer {bottom:.3} and mean {all:.3} spacings, \
             against {thick_bottom:.3} and {thick_all:.3} on a thick floor"
        );
    }
}
