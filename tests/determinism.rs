//! Results must not depend on the number of worker threads, nor on the run: the fluid world
//! alone on 1 and 2 threads (`determinism_threads`), and a scene file run through the library's
//! scene runner twice and on 1 and 2 threads, frame by frame and file by file
//! (`determinism_scene_file`; issue 16, docs/stability.md).

mod common;

use sleepy_sph::math::Vector;
use sleepy_sph::scene::{RunOutput, Scene, SceneRunner};
use sleepy_sph::{BoundaryOptions, FluidWorld, ParticleId};
use std::path::Path;

const SPACING: f32 = 0.01;
const SUBSTEPS: usize = 200;

/// `(id, position bits, velocity bits)` of one particle.
type Bits = (ParticleId, [u32; 3], [u32; 3]);

/// A small dam break (15 x 20 x 10 = 3000 particles in a box tank) run for 200 substeps on a
/// pool of `threads` threads; returns `(id, position bits, velocity bits)` sorted by id.
fn run(threads: usize) -> (Vec<Bits>, u32) {
    let mut world = FluidWorld::builder()
        .spacing(SPACING)
        .thread_pool(common::pool(threads))
        .build()
        .expect("valid parameters");
    world
        .add_box_tank(
            Vector::ZERO,
            Vector::new(0.4, 0.3, 0.1),
            BoundaryOptions {
                friction: 0.0,
                ..Default::default()
            },
        )
        .expect("tank");
    world
        .add_block(Vector::ZERO, Vector::new(0.15, 0.2, 0.1))
        .expect("block");
    let mut rebuilds = 0;
    for _ in 0..SUBSTEPS {
        let s = world.substep(1e-3).expect("step");
        rebuilds += s.rebuilt_neighbors as u32;
    }
    let bits = |v: Vector| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
    let mut out: Vec<_> = world
        .particles()
        .map(|p| (p.id, bits(p.position), bits(p.velocity)))
        .collect();
    out.sort_by_key(|e| e.0);
    println!(
        "{threads} thread(s): {} particles, t = {:.5} s, {rebuilds} neighbour rebuilds",
        out.len(),
        world.time()
    );
    (out, rebuilds)
}

#[test]
fn determinism_threads() {
    let (one, r1) = run(1);
    let (two, r2) = run(2);
    assert_eq!(one.len(), two.len(), "particle counts differ");
    assert!(
        r1 > 1,
        "the run should rebuild the neighbour lists several times, got {r1}"
    );
    assert_eq!(
        r1, r2,
        "neighbour rebuild counts differ between 1 and 2 threads"
    );
    let differing: Vec<ParticleId> = one
        .iter()
        .zip(&two)
        .filter(|(a, b)| a != b)
        .map(|(a, _)| a.0)
        .collect();
    println!(
        "{} of {} particles differ in position or velocity bits",
        differing.len(),
        one.len()
    );
    assert!(
        differing.is_empty(),
        "1-thread and 2-thread runs must be bit-identical after {SUBSTEPS} substeps; {} particles \
         differ, first ids: {:?}",
        differing.len(),
        &differing[..differing.len().min(10)]
    );
}

/// Each frame of a scene run: every particle's `(id, position bits, velocity bits)` sorted by id,
/// then every body's position, rotation, linear and angular velocity bits.
type SceneFrame = (Vec<Bits>, Vec<[u32; 13]>);

/// `scenes/dam_break.toml` (three floating boxes coupled in lockstep, adaptive sleeping, two
/// probes) at about 3000 particles for 0.2 s (6 frames), run by the library's scene runner on a
/// pool of `threads` threads and written into `dir`.
fn run_scene(threads: usize, dir: &Path) -> Vec<SceneFrame> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/dam_break.toml");
    let mut scene = Scene::load(path).expect("the shipped scene loads");
    scene.set_particle_count(3000).expect("3000 particles");
    scene.duration = 0.2;
    common::pool(threads).install(|| {
        let mut runner = SceneRunner::new(scene)
            .expect("built")
            .with_output(RunOutput::new(dir))
            .expect("output");
        let bits = |v: Vector| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        let mut frames = Vec::new();
        let mut asleep = 0;
        loop {
            let mut particles: Vec<Bits> = runner
                .fluid()
                .particles()
                .map(|p| (p.id, bits(p.position), bits(p.velocity)))
                .collect();
            particles.sort_by_key(|e| e.0);
            let bodies: Vec<[u32; 13]> = runner
                .built()
                .bodies
                .iter()
                .map(|b| {
                    let rb = &runner.physics().bodies[b.handle];
                    let (t, q, v, w) = (rb.translation(), rb.rotation(), rb.linvel(), rb.angvel());
                    let mut out = [0u32; 13];
                    let values = [
                        t.x, t.y, t.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z,
                    ];
                    for (o, x) in out.iter_mut().zip(values) {
                        *o = x.to_bits();
                    }
                    out
                })
                .collect();
            frames.push((particles, bodies));
            if runner.is_finished() {
                break;
            }
            asleep = asleep.max(runner.step_frame().expect("frame").asleep);
        }
        println!(
            "{threads} thread(s): {} frames, {} particles, {} bodies, at most {asleep} asleep",
            frames.len(),
            frames[0].0.len(),
            frames[0].1.len()
        );
        frames
    })
}

/// The files of a run folder that must be byte-identical between runs: the particle frames and
/// the tables without wall times (`stats.csv` has them, so it is left out).
fn run_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .expect("run folder")
        .map(|e| e.expect("entry").path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.starts_with("particles_") || n == "bodies.csv" || n == "probes.csv"
        })
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).expect("read"),
            )
        })
        .collect();
    out.sort();
    out
}

/// The first frame at which two runs differ, with what differs.
fn first_difference(a: &[SceneFrame], b: &[SceneFrame]) -> Option<String> {
    if a.len() != b.len() {
        return Some(format!("{} frames against {}", a.len(), b.len()));
    }
    for (k, (fa, fb)) in a.iter().zip(b).enumerate() {
        if fa.0 != fb.0 {
            let n = fa.0.iter().zip(&fb.0).filter(|(x, y)| x != y).count();
            return Some(format!(
                "frame {k}: {} against {} particles, {n} differ in position or velocity bits",
                fa.0.len(),
                fb.0.len()
            ));
        }
        if fa.1 != fb.1 {
            return Some(format!("frame {k}: the bodies' poses or velocities differ"));
        }
    }
    None
}

#[test]
fn determinism_scene_file() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let (d1, d1b, d2) = (
        tmp.path().join("one"),
        tmp.path().join("one-again"),
        tmp.path().join("two"),
    );
    let one = run_scene(1, &d1);
    let again = run_scene(1, &d1b);
    let two = run_scene(2, &d2);
    assert_eq!(one.len(), 7, "frames 0 to 6");
    assert!(
        one.last().is_some_and(|f| !f.1.is_empty()),
        "the scene has bodies"
    );
    if let Some(d) = first_difference(&one, &again) {
        panic!("the same scene run twice must give bit-identical frames: {d}");
    }
    if let Some(d) = first_difference(&one, &two) {
        panic!("1-thread and 2-thread runs must give bit-identical frames: {d}");
    }
    let (f1, f1b, f2) = (run_files(&d1), run_files(&d1b), run_files(&d2));
    assert_eq!(f1.len(), 7 + 2, "7 particle frames, bodies.csv, probes.csv");
    for (other, what) in [(&f1b, "run twice"), (&f2, "on 2 threads")] {
        assert_eq!(
            f1.iter().map(|f| &f.0).collect::<Vec<_>>(),
            other.iter().map(|f| &f.0).collect::<Vec<_>>(),
            "the same files ({what})"
        );
        for (a, b) in f1.iter().zip(other.iter()) {
            assert!(a.1 == b.1, "{} differs byte for byte ({what})", a.0);
        }
    }
    println!(
        "{} frames and {} files bit-identical across two 1-thread runs and a 2-thread run",
        one.len(),
        f1.len()
    );
}
