//! Benchmarks of the lattice core at N = 256 (budgets from issue 2, on a 2-core machine):
//! - occupancy of spot_dense.glb: under 1.0 s;
//! - the closest-point hierarchy's build (`bvh_build`, part of registration);
//! - distance, normals, registration and full propagation of one channel: under 0.5 s;
//! - each step of the build alone (`..._steps`: distance, ranks, registration,
//!   normals_weights, and reverse: the index incremental updates walk, made on first use),
//!   from the build's own clock;
//! - an incremental update after a brush dab (a disc of radius 3% of the map's width):
//!   median under 5 ms and at least 50 times faster than `propagate_full` in the same run.
//!
//! The mesh is `$MARROW_REFERENCE_MESHES/spot_dense.glb` where that variable is set (it must
//! then exist), else the generated sample character. `MARROW_BENCH_N` overrides N.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use marrow_lattice::{
    occupancy, BakeStats, Bvh, Channel, Dirty, Geometry, Grid, Lattice, MapImage, MapSource, Mesh,
    Scale, Settings,
};

fn mesh() -> (String, Mesh) {
    match marrow_testing::reference_meshes() {
        Some(dir) => {
            let p = dir.join("spot_dense.glb");
            let (m, _) = marrow_io::load_mesh(&p)
                .unwrap_or_else(|e| panic!("MARROW_REFERENCE_MESHES is set but {e}"));
            ("spot_dense".into(), m)
        }
        None => ("humanoid".into(), marrow_lattice::shapes::humanoid()),
    }
}

fn resolution() -> u32 {
    std::env::var("MARROW_BENCH_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(256)
}

/// A map with structure everywhere, so every dab changes something.
fn test_map(w: u32) -> MapImage {
    let texels = (0..w * w)
        .map(|i| {
            let (x, y) = ((i % w) as f32 / w as f32, (i / w) as f32 / w as f32);
            0.5 + 0.25 * (12.0 * x).sin() * (9.0 * y).cos()
        })
        .collect();
    MapImage::new(w, w, texels).unwrap()
}

fn stiffness() -> Channel {
    Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap()
}

fn benches(c: &mut Criterion) {
    let (name, mesh) = mesh();
    let n = resolution();
    let settings = Settings {
        resolution: n,
        ..Default::default()
    };
    let skin = mesh.clone().prepare().unwrap();
    let grid = Grid::place(skin.lo, skin.hi, n).unwrap();
    let mut g = c.benchmark_group(format!("{name}_N{n}"));
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    g.bench_function("occupancy", |b| {
        b.iter(|| black_box(occupancy(&skin, &grid)))
    });
    // the closest-point hierarchy registration builds first (part of its step)
    g.bench_function("bvh_build", |b| b.iter(|| black_box(Bvh::new(&skin))));
    let (occ, _) = occupancy(&skin, &grid);
    let map = test_map(1024);
    g.bench_function("distance_normals_registration_propagation", |b| {
        b.iter_batched(
            || (skin.clone(), occ.clone(), map.clone()),
            |(skin, occ, map)| {
                let geo = Geometry::from_occupancy(skin, grid, occ, settings, BakeStats::default())
                    .unwrap();
                let mut lat = Lattice::new(geo);
                lat.add_channel(stiffness(), MapSource::Image(map)).unwrap();
                lat
            },
            BatchSize::PerIteration,
        )
    });
    g.finish();

    // each step of the build on its own, timed by the build's own clock (BakeStats), so a
    // regression shows in the step it is in
    let mut g = c.benchmark_group(format!("{name}_N{n}_steps"));
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for step in [
        "distance",
        "ranks",
        "registration",
        "normals_weights",
        "reverse",
    ] {
        g.bench_function(step, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let geo = Geometry::from_occupancy(
                        skin.clone(),
                        grid,
                        occ.clone(),
                        settings,
                        BakeStats::default(),
                    )
                    .unwrap();
                    // the reverse index is made on first use, not by the build
                    let s = match step {
                        "reverse" => geo.prepare_updates(),
                        _ => {
                            geo.stats
                                .seconds
                                .iter()
                                .find(|(k, _)| *k == step)
                                .expect("a timed step")
                                .1
                        }
                    };
                    total += Duration::from_secs_f64(s);
                    black_box(geo);
                }
                total
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group(format!("{name}_N{n}"));
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    let mut lat = Lattice::bake(mesh, settings).unwrap();
    let ch = lat
        .add_channel(stiffness(), MapSource::Image(test_map(1024)))
        .unwrap();
    g.bench_function("propagate_full", |b| {
        b.iter(|| lat.propagate_full(ch).unwrap())
    });
    g.finish();

    // brush dabs at boundary sites' texture coordinates, cycling through the surface
    let nb = lat.geometry.boundary_count();
    let centres: Vec<[f64; 2]> = (0..64)
        .map(|i| lat.geometry.registration(i * 7919 % nb).uv)
        .filter(|uv| uv[0].is_finite())
        .collect();
    let mut g = c.benchmark_group(format!("{name}_N{n}_dab"));
    g.sample_size(100).measurement_time(Duration::from_secs(5));
    let mut k = 0usize;
    g.bench_function("incremental_update_disc_3pct", |b| {
        b.iter(|| {
            k += 1;
            let uv = centres[k % centres.len()];
            let dirty = dab(&mut lat, ch, uv, 0.03, (k % 7) as f32 / 7.0);
            black_box(lat.update(ch, &dirty).unwrap())
        })
    });
    g.finish();
}

/// Sets a disc of radius `radius` (fraction of the width) around `uv` to `t`.
fn dab(lat: &mut Lattice, ch: usize, uv: [f64; 2], radius: f64, t: f32) -> Dirty {
    let MapSource::Image(img) = lat.source_mut(ch).unwrap() else {
        unreachable!()
    };
    let (w, h) = (img.width as i64, img.height as i64);
    let r = radius * w as f64;
    let (cx, cy) = (
        uv[0].rem_euclid(1.0) * w as f64,
        uv[1].rem_euclid(1.0) * h as f64,
    );
    let x0 = ((cx - r).floor() as i64).max(0);
    let x1 = ((cx + r).ceil() as i64).min(w);
    let y0 = ((cy - r).floor() as i64).max(0);
    let y1 = ((cy + r).ceil() as i64).min(h);
    for y in y0..y1 {
        for x in x0..x1 {
            let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
            if dx * dx + dy * dy <= r * r {
                img.texels[(x + w * y) as usize] = t;
            }
        }
    }
    Dirty::Rect {
        x0: x0 as u32,
        y0: y0 as u32,
        x1: x1 as u32,
        y1: y1 as u32,
    }
}

criterion_group!(lattice, benches);
criterion_main!(lattice);
