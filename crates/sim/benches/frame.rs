//! One output frame (1/60 s of simulated time, the skin's embedding included) of
//! CesiumMan's walk at N = 96 and 128 (with MARROW_REFERENCE_MESHES) and of the built-in
//! humanoid at N = 128 (pinned at the feet and shaken), each twice: `matrix_free` (the
//! default solver at the default tolerance) and `assembled_1e-6` (the solver before it, at
//! its default: the baseline the speed-up is measured against, in the same run). The
//! figure to compare with real time is the median: under 16.7 ms is faster than real
//! time. Each benchmark first runs 10 frames so the body is moving. `BENCH_METHODS=matrix_free`
//! runs only the default (for the thread-scaling runs under RAYON_NUM_THREADS).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use marrow_lattice::{Channel, Geometry, Lattice, MapSource, Mesh, Scale, Settings};
use marrow_sim::{simulate, Method, Pin, Rig, Shake, SimSettings, Simulation};

fn build(mesh: Mesh, rig: Option<Rig>, n: u32, settings: &SimSettings) -> Simulation {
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
    let clip = rig
        .as_ref()
        .and_then(|r| (!r.clips.is_empty()).then_some(0));
    let mut sim = simulate(&lat, rig, clip, settings).unwrap();
    for _ in 0..10 {
        sim.advance(1.0 / 60.0, 1);
    }
    eprintln!(
        "N = {n}: {} sites, {} elements, {} nodes",
        lat.geometry.site_count(),
        sim.body.element_count(),
        sim.body.node_count()
    );
    sim
}

fn frame(c: &mut Criterion) {
    let only = std::env::var("BENCH_METHODS").ok();
    let methods: Vec<(&str, SimSettings)> = [
        ("matrix_free", SimSettings::default()),
        (
            "assembled_1e-6",
            SimSettings {
                method: Method::Assembled,
                tolerance: 1e-6,
                ..SimSettings::default()
            },
        ),
    ]
    .into_iter()
    .filter(|(name, _)| only.as_deref().is_none_or(|o| o == *name))
    .collect();
    let mut g = c.benchmark_group("frame");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let mut cases: Vec<(String, Simulation)> = Vec::new();
    let mut add = |name: &str, mesh: &Mesh, rig: Option<&Rig>, n: u32, base: &SimSettings| {
        for (m, s) in &methods {
            let s = SimSettings {
                method: s.method,
                tolerance: s.tolerance,
                ..base.clone()
            };
            cases.push((
                format!("{name}/{m}"),
                build(mesh.clone(), rig.cloned(), n, &s),
            ));
        }
    };
    if let Some(dir) = marrow_testing::reference_meshes() {
        let (mesh, _, rig) = marrow_io::load_gltf_rig(&dir.join("CesiumMan.glb")).unwrap();
        for n in [96, 128] {
            add(
                &format!("cesium_man_{n}"),
                &mesh,
                Some(&rig),
                n,
                &SimSettings::default(),
            );
        }
    }
    let pinned = SimSettings {
        pins: vec![Pin {
            axis: 1,
            below: true,
            fraction: 0.05,
        }],
        shake: Some(Shake {
            axis: 0,
            amplitude: 0.05,
            hz: 2.0,
        }),
        ..SimSettings::default()
    };
    add(
        "humanoid_128",
        &marrow_lattice::shapes::humanoid(),
        None,
        128,
        &pinned,
    );
    for (name, mut sim) in cases {
        g.bench_function(&name, |b| {
            b.iter(|| {
                sim.advance(1.0 / 60.0, 1);
                black_box(sim.skin_positions());
            })
        });
    }
    g.finish();
}

criterion_group!(benches, frame);
criterion_main!(benches);
