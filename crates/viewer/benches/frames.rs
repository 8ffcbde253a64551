//! Frame time of the 3D view at 1280 x 720 with a cross-section, for spot_dense.glb (or the
//! sample character without MARROW_REFERENCE_MESHES) and a 256-cell lattice
//! (MARROW_BENCH_N overrides), on the headless adapter (lavapipe here). Budget: 33 ms
//! (30 frames per second). Each iteration writes the uniforms, encodes and submits the pass
//! and waits for the GPU to finish it.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use marrow_lattice::{Channel, Lattice, MapImage, MapSource, Scale, Settings};
use marrow_viewer::{
    Camera, Cut, Field, Gpu, Offscreen, SceneRenderer, View, ViewPreset, OFFSCREEN_FORMAT,
};

fn frames(c: &mut Criterion) {
    let (name, mesh) = match marrow_testing::reference_meshes() {
        Some(d) => (
            "spot_dense",
            marrow_io::load_mesh(&d.join("spot_dense.glb")).unwrap().0,
        ),
        None => ("humanoid", marrow_lattice::shapes::humanoid()),
    };
    let n = std::env::var("MARROW_BENCH_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(256);
    let mut lat = Lattice::bake(
        mesh,
        Settings {
            resolution: n,
            ..Default::default()
        },
    )
    .unwrap();
    let w = 1024;
    let texels = (0..w * w)
        .map(|i| ((i % w) as f32 / w as f32 * 7.0).sin() * 0.5 + 0.5)
        .collect();
    let ch = lat
        .add_channel(
            Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap(),
            MapSource::Image(MapImage::new(w, w, texels).unwrap()),
        )
        .unwrap();
    let gpu = Gpu::headless().unwrap();
    let scene = SceneRenderer::new(&gpu, OFFSCREEN_FORMAT, &lat, Some(ch), Field::Value(ch));
    let size = [1280, 720];
    let target = Offscreen::new(&gpu, size);
    let (lo, hi) = scene.bounds;
    let mut view = View::new(Camera::framing(lo, hi, ViewPreset::ThreeQuarter), size);
    view.cut = Some(Cut {
        axis: 0,
        position: ((lo[0] + hi[0]) * 0.5) as f32,
        above: true,
    });
    let mut g = c.benchmark_group(format!(
        "{name}_N{n}_{}",
        gpu.adapter_info
            .name
            .split_whitespace()
            .next()
            .unwrap_or("gpu")
    ));
    g.sample_size(30).measurement_time(Duration::from_secs(10));
    let mut k = 0u32;
    g.bench_function("frame_1280x720_cross_section", |b| {
        b.iter(|| {
            // orbit a little each frame, as a user turning the model does
            k += 1;
            view.camera.yaw = 0.6 + 0.01 * (k % 100) as f32;
            scene.render(&gpu, &target.color_view, &target.depth_view, &view);
            gpu.device
                .poll(wgpu::PollType::wait_indefinitely())
                .unwrap();
        })
    });
    g.finish();
}

criterion_group!(viewer, frames);
criterion_main!(viewer);
