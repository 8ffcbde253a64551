//! Generating a paint atlas (issue 30: under 1 s for 500,000 triangles on a 2-core
//! machine): a sphere of 500,000 triangles without texture coordinates, at the suggested
//! resolution; beside it spot_dense.glb (93,696 triangles) where
//! `MARROW_REFERENCE_MESHES` is set.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use marrow_lattice::{atlas, shapes, Skin};

fn sphere() -> Skin {
    // 500 segments x 500 rings: 2 x 500 x 499 triangles kept (the poles' fans are 500 each)
    let mut m = shapes::uv_sphere([0.0; 3], 1.0, 500, 500);
    m.texcoords = None;
    m.prepare().unwrap()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("atlas");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let mut cases = vec![("sphere_500k".to_string(), sphere())];
    if let Some(dir) = marrow_testing::reference_meshes() {
        let (mut m, _) = marrow_io::load_mesh(&dir.join("spot_dense.glb")).unwrap();
        m.texcoords = None;
        cases.push(("spot_dense".into(), m.prepare().unwrap()));
    }
    for (name, skin) in &cases {
        eprintln!("{name}: {} triangles kept", skin.kept.len());
        let n = marrow_lattice::suggested_resolution(skin.lo, skin.hi);
        g.bench_function(name.as_str(), |b| {
            b.iter(|| black_box(atlas::for_painting(skin, n)))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
