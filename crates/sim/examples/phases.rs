//! Where a frame's time goes: `cargo run --release -p marrow-sim --example phases --
//! MESH.glb N [assembled|matrix-free] [TOLERANCE] [FRAMES]`. Builds the painted lattice at
//! N (stiffness 10 kPa), plays the mesh's first clip for 10 frames, then times FRAMES more
//! (default 30) and prints the milliseconds a frame of each phase, iterations a frame and
//! the node-frames per core-second.

use marrow_lattice::{Channel, Geometry, Lattice, MapSource, Scale, Settings};
use marrow_sim::{simulate, Method, SimSettings};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .expect("usage: phases MESH.glb N [assembled|matrix-free] [TOL] [FRAMES]");
    let n: u32 = args.get(1).map_or(64, |s| s.parse().unwrap());
    let method = match args.get(2).map(String::as_str) {
        Some("assembled") => Method::Assembled,
        _ => Method::MatrixFree,
    };
    let tolerance: f64 = args.get(3).map_or(1e-6, |s| s.parse().unwrap());
    let frames: usize = args.get(4).map_or(30, |s| s.parse().unwrap());
    // `humanoid`: the built-in humanoid, pinned at the feet and shaken (as the frame bench)
    let (mesh, rig) = if path == "humanoid" {
        (marrow_lattice::shapes::humanoid(), None)
    } else {
        let (mesh, _, rig) = marrow_io::load_gltf_rig(std::path::Path::new(path)).unwrap();
        (mesh, Some(rig))
    };
    let geo = Geometry::build(
        mesh,
        Settings {
            resolution: n,
            ..Settings::default()
        },
    )
    .unwrap();
    let mut lat = Lattice::new(geo);
    lat.add_channel(
        Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap(),
        MapSource::None,
    )
    .unwrap();
    let mut settings = SimSettings {
        method,
        tolerance,
        ..SimSettings::default()
    };
    if rig.is_none() {
        settings.pins = vec![marrow_sim::Pin {
            axis: 1,
            below: true,
            fraction: 0.05,
        }];
        settings.shake = Some(marrow_sim::Shake {
            axis: 0,
            amplitude: 0.05,
            hz: 2.0,
        });
    }
    let clip = rig
        .as_ref()
        .and_then(|r| (!r.clips.is_empty()).then_some(0));
    let mut sim = simulate(&lat, rig, clip, &settings).unwrap();
    for _ in 0..10 {
        sim.advance(1.0 / 60.0, 1);
    }
    let before = sim.phases;
    let mut iterations = 0;
    let start = std::time::Instant::now();
    let mut each = Vec::with_capacity(frames);
    for _ in 0..frames {
        let t = std::time::Instant::now();
        iterations += sim.advance(1.0 / 60.0, 1).iterations;
        std::hint::black_box(sim.skin_positions());
        each.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let total = start.elapsed().as_secs_f64() * 1e3 / frames as f64;
    each.sort_by(f64::total_cmp);
    let median = each[each.len() / 2];
    let p = sim.phases;
    let ms = |a: std::time::Duration, b: std::time::Duration| {
        (a - b).as_secs_f64() * 1e3 / frames as f64
    };
    let cores = rayon::current_num_threads();
    println!(
        "{method:?} N = {n}: {} elements, {} nodes, {} levels, {cores} threads, tolerance {tolerance:e}",
        sim.body.element_count(),
        sim.body.node_count(),
        sim.levels
    );
    println!(
        "frame {total:.1} ms (median {median:.1}): targets {:.1}, rotations {:.1}, setup {:.1}, forces {:.1}, solve {:.1} ({:.1} iterations); {:.0} node-frames per core-second",
        ms(p.targets, before.targets),
        ms(p.rotations, before.rotations),
        ms(p.setup, before.setup),
        ms(p.forces, before.forces),
        ms(p.solve, before.solve),
        iterations as f64 / frames as f64,
        sim.body.node_count() as f64 / (total / 1e3) / cores as f64,
    );
}
