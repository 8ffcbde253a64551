//! One frame of the window while the character plays (issue 11's budget: 30 frames a second
//! at 1280 x 720): a simulation step of 1/60 s at the window's default settings, the skin
//! deformed with its normals, and the 3D view drawn offscreen (waited for). Three ways,
//! frames interleaved so all see the same machine: one after the other with the skin
//! deformed by the GPU's compute passes, the same with the skin deformed on the CPU and
//! uploaded, and as the window plays: the step on the simulation's own thread while the
//! previous step's skin is uploaded and drawn (the frame waits for the step sent off the
//! frame before; the window would draw the older pose instead). Cases:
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
    /// Stepping on its own thread, as in the window.
    window: Playback,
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
    let mut window = Playback::new(&doc);
    window.set_background(true);
    // the body moving before timing starts
    for p in [&mut playback, &mut window] {
        p.toggle();
        for _ in 0..10 {
            p.tick(&doc, FRAME);
            p.launch(&doc);
        }
    }
    Setup {
        doc,
        playback,
        window,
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

/// One frame as the window plays it on a software adapter: the step sent off last frame
/// waited for, this frame's step queued, the skin it left moved on the CPU and uploaded,
/// the step sent off, the 3D view drawn (waited for) while it runs. The parts in ms: the
/// wait for the step, the skin with the launch, the draw.
fn pipelined(s: &mut Setup) -> [f64; 3] {
    let t0 = Instant::now();
    let _ = s.window.current();
    s.window.tick(&s.doc, FRAME);
    let t1 = Instant::now();
    let diagonal = s.doc.lattice.geometry.skin.diagonal;
    let (skin, ghost, values) = s.window.skins(diagonal).expect("moving");
    s.scene
        .set_pose(&s.gpu, Some(&skin), ghost.as_deref(), values.as_deref());
    s.window.launch(&s.doc);
    draw(s, [t0, t1, Instant::now()])
}

/// Draws the 3D view and waits for it; the frame's parts in ms from the instants at which
/// it began, its step ended and its skin was uploaded.
fn draw(s: &mut Setup, [t0, t1, t2]: [Instant; 3]) -> [f64; 3] {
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
    draw(s, [t0, t1, Instant::now()])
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
        // interleaved, so the three ways see the same machine
        let mut all = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..900 {
            match k % 3 {
                0 => all.0.push(one(&mut s, Skin::Gpu)),
                1 => all.1.push(one(&mut s, Skin::Cpu)),
                _ => all.2.push(pipelined(&mut s)),
            }
        }
        report(&name, &mut s, "step, then skin on the GPU", &all.0);
        report(
            &name,
            &mut s,
            "step, then skin on the CPU (baseline)",
            &all.1,
        );
        report(
            &name,
            &mut s,
            "as the window plays (step on its thread; parts: wait, skin, draw)",
            &all.2,
        );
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
