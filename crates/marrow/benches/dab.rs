//! Time from a brush dab to the updated slice data (issue 5's budget: median under 16 ms at
//! N = 256): the dab on the map, the incremental lattice update and the in-place upload of
//! the changed box of the field texture (waited for), on the generated humanoid with a
//! 1024 x 1024 map, at N = 128 and 256, through the app's own dab path (`tools::dab_skin`,
//! `Document::paint`, `gpu::upload`); the dab is recorded in the stroke's undo tiles (a new
//! stroke every 20 dabs). Besides criterion's figures it prints the median and the 95th
//! percentile of 300 dabs.

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use marrow::brush::Brush;
use marrow::document::Document;
use marrow::gpu::upload;
use marrow::history::Stroke;
use marrow::tools::dab_skin;
mod common;
use marrow_viewer::{Field, Gpu, Picker, SceneRenderer, OFFSCREEN_FORMAT};

struct Setup {
    doc: Document,
    picker: Picker,
    scene: SceneRenderer,
    gpu: Gpu,
    centres: Vec<[f64; 3]>,
    brush: Brush,
    stroke: Stroke,
}

fn setup(n: u32) -> Setup {
    let lat = common::stiffness_lattice(marrow_lattice::shapes::humanoid(), n, 0.5);
    let picker = Picker::new(&lat.geometry.skin);
    let gpu = Gpu::headless().unwrap();
    let scene = SceneRenderer::new(&gpu, OFFSCREEN_FORMAT, &lat, Some(0), Field::Value(0));
    let nb = lat.geometry.boundary_count();
    let centres = (0..97)
        .map(|i| lat.geometry.registration(i * 7919 % nb).hit.point)
        .collect();
    let brush = Brush {
        radius: 0.04 * lat.geometry.skin.diagonal,
        ..Default::default()
    };
    Setup {
        doc: Document::new(lat, "humanoid".into()),
        picker,
        scene,
        gpu,
        centres,
        brush,
        stroke: Stroke::new(0),
    }
}

/// One dab; the seconds its phases took: the dab on the map, its undo record, the lattice
/// update, the upload (waited for).
fn one(s: &mut Setup, k: usize) -> [f64; 4] {
    let t = Instant::now();
    s.brush.value = (k % 5) as f64 / 4.0;
    // the app's own dab path: the dab, its undo record, the lattice update, the upload
    let dab = dab_skin(
        s.doc.lattice_mut(),
        &s.picker,
        0,
        &s.brush,
        s.centres[k % s.centres.len()],
        1.0,
    );
    let dabbed = t.elapsed();
    if k.is_multiple_of(20) {
        s.stroke = Stroke::new(0);
    }
    if let Some(map) = s.doc.map(0) {
        s.stroke.record(map, &dab.before);
    }
    let recorded = t.elapsed();
    let up = s
        .doc
        .paint(0, dab.before.into_keys().collect(), dab.rect)
        .unwrap();
    let updated = t.elapsed();
    upload(&s.gpu, &mut s.scene, &s.doc.lattice, &up, 0);
    s.gpu.queue.submit([]);
    s.gpu
        .device
        .poll(wgpu::PollType::wait_indefinitely())
        .unwrap();
    let uploaded = t.elapsed();
    [
        dabbed,
        recorded - dabbed,
        updated - recorded,
        uploaded - updated,
    ]
    .map(|d| d.as_secs_f64())
}

fn dabs(c: &mut Criterion) {
    for n in [128, 256] {
        let mut s = setup(n);
        let phases: Vec<[f64; 4]> = (0..300).map(|k| one(&mut s, k)).collect();
        // the median and the 95th percentile of a phase (or of their sum), in ms
        let quantiles = |f: &dyn Fn(&[f64; 4]) -> f64| {
            let mut v: Vec<f64> = phases.iter().map(|p| f(p) * 1e3).collect();
            v.sort_by(|a, b| a.total_cmp(b));
            (v[150], v[285])
        };
        let (total, p95) = quantiles(&|p| p.iter().sum());
        let part = |i: usize| quantiles(&|p| p[i]).0;
        eprintln!(
            "humanoid N={n} ({} sites): dab to slice data: median {total:.2} ms, p95 {p95:.2} ms \
             over 300 dabs (medians: dab {:.2}, undo record {:.2}, lattice update {:.2}, \
             upload {:.2} ms)",
            s.doc.lattice.geometry.site_count(),
            part(0),
            part(1),
            part(2),
            part(3)
        );
        let mut g = c.benchmark_group(format!("humanoid_N{n}"));
        g.sample_size(50).measurement_time(Duration::from_secs(5));
        let mut k = 0;
        g.bench_function("dab_to_slice_data", |b| {
            b.iter(|| {
                k += 1;
                one(&mut s, k);
            })
        });
        g.finish();
    }
}

criterion_group!(app, dabs);
criterion_main!(app);
