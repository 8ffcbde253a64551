//! One frame of the window while the character plays (issue 11's budget: 30 frames a second
//! at 1280 x 720): a simulation step of 1/60 s at the window's default settings, the skin
//! deformed with its normals (on the GPU as the window does, and on the CPU as a baseline
//! measured in the same run, frames alternating), and the 3D view drawn offscreen (waited
//! for). Cases:
//! the built-in character (its default lattice, N = 80) and, with MARROW_REFERENCE_MESHES,
//! CesiumMan painted at N = 128. Besides criterion's figures it prints the median and the
//! 95th percentile of 300 frames.

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use marrow::document::{default_document, Document};
use marrow::playback::{Playback, FRAME};
mod common;
use marrow_viewer::{
    Camera, Field, Gpu, Offscreen, SceneRenderer, View, ViewPreset, OFFSCREEN_FORMAT,
};

struct Setup {
    doc: Document,
    playback: Playback,
    scene: SceneRenderer,
    gpu: Gpu,
    target: Offscreen,
    view: View,
}

fn setup(doc: Document) -> Setup {
    let gpu = Gpu::headless().unwrap();
    let scene = SceneRenderer::new(
        &gpu,
        OFFSCREEN_FORMAT,
        &doc.lattice,
        Some(0),
        Field::Value(0),
    );
    let skin = &doc.lattice.geometry.skin;
    let view = View::new(
        Camera::framing(skin.lo, skin.hi, ViewPreset::ThreeQuarter),
        [1280, 720],
    );
    let target = Offscreen::new(&gpu, [1280, 720]);
    let mut playback = Playback::new(&doc);
    playback.toggle();
    // the body moving before timing starts
    for _ in 0..10 {
        playback.tick(&doc, FRAME);
    }
    Setup {
        doc,
        playback,
        scene,
        gpu,
        target,
        view,
    }
}

/// How the frame's skin is deformed.
#[derive(Clone, Copy, PartialEq)]
enum Skin {
    /// On the GPU, as the window does: the palette and the node deviations uploaded, two
    /// compute passes (their time lands in the draw, which waits for the queue).
    Gpu,
    /// On the CPU, the baseline: positions, normals and the vertex upload.
    Cpu,
}

/// One frame; returns the times of its parts in ms: the step, the skin (on the CPU: moved,
/// normals, uploaded; on the GPU: the uploads and the dispatch) and the draw (waited for).
fn one(s: &mut Setup, how: Skin) -> [f64; 3] {
    let t0 = Instant::now();
    s.playback.tick(&s.doc, FRAME);
    let t1 = Instant::now();
    let diagonal = s.doc.lattice.geometry.skin.diagonal;
    if how == Skin::Cpu {
        let (skin, ghost, values) = s.playback.skins(diagonal).expect("moving");
        s.scene
            .set_pose(&s.gpu, Some(&skin), ghost.as_deref(), values.as_deref());
    } else {
        if s.scene.bound() != Some(s.playback.built) {
            let (id, binding) = s.playback.skin_binding().expect("built");
            s.scene.bind_skin(&s.gpu, id, binding);
        }
        let (palette, deviation, shown) = s.playback.deformation(diagonal).expect("moving");
        let frame = marrow_viewer::Deformation {
            palette: &palette,
            deviation: &deviation,
            shown,
        };
        s.scene.deform(&s.gpu, &frame);
    }
    let t2 = Instant::now();
    s.scene
        .render(&s.gpu, &s.target.color_view, &s.target.depth_view, &s.view);
    s.gpu
        .device
        .poll(wgpu::PollType::wait_indefinitely())
        .unwrap();
    let t3 = Instant::now();
    let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
    [ms(t0, t1), ms(t1, t2), ms(t2, t3)]
}

fn cesium_man(n: u32) -> Option<Document> {
    let dir = marrow_testing::reference_meshes()?;
    let (mesh, _, rig) = marrow_io::load_gltf_rig(&dir.join("CesiumMan.glb")).unwrap();
    let lat = common::stiffness_lattice(mesh, n, 0.3);
    let mut doc = Document::new(lat, "CesiumMan".into());
    doc.rig = Some(rig);
    Some(doc)
}

fn frames(c: &mut Criterion) {
    let mut cases = vec![("character_N80".to_string(), default_document())];
    if let Some(d) = cesium_man(128) {
        cases.push(("cesium_man_N128".into(), d));
    }
    for (name, doc) in cases {
        let mut s = setup(doc);
        // alternating, so both ways see the same machine
        let mut both = (Vec::new(), Vec::new());
        for k in 0..600 {
            if k % 2 == 0 {
                both.0.push(one(&mut s, Skin::Gpu));
            } else {
                both.1.push(one(&mut s, Skin::Cpu));
            }
        }
        report(&name, &mut s, "skin on the GPU", &both.0);
        report(&name, &mut s, "skin on the CPU (baseline)", &both.1);
        let mut g = c.benchmark_group(name);
        g.sample_size(30).measurement_time(Duration::from_secs(8));
        g.bench_function("play_frame", |b| b.iter(|| one(&mut s, Skin::Gpu)[0]));
        g.finish();
    }
}

fn report(name: &str, s: &mut Setup, how: &str, parts: &[[f64; 3]]) {
    let sorted = |f: &dyn Fn(&[f64; 3]) -> f64| {
        let mut v: Vec<f64> = parts.iter().map(f).collect();
        v.sort_by(|a, b| a.total_cmp(b));
        v
    };
    let times = sorted(&|p| p.iter().sum());
    let [step, skin, draw] = [0, 1, 2].map(|i| sorted(&|p| p[i])[150]);
    let sim = s.playback.current().unwrap();
    eprintln!(
        "{name}, {how}: {} elements, {} nodes, {} skin vertices: frame (step, skin, draw \
             1280x720): median {:.2} ms, p95 {:.2} ms over 300 frames; medians of the parts: \
             step {step:.2} ms, skin {skin:.2} ms, draw {draw:.2} ms",
        sim.body.element_count(),
        sim.body.node_count(),
        s.doc.lattice.geometry.skin.mesh.positions.len(),
        times[150],
        times[285]
    );
}

criterion_group!(play, frames);
criterion_main!(play);
