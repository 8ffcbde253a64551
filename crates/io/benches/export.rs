//! The exports against the disk: for each format, writing the lattice's export (atomic, as
//! `marrow bake` does) and writing the same number of bytes with one `write` (then
//! `sync_all`, as the atomic writer does), interleaved, seven times each. Prints the medians
//! and their ratio (issue 14's target: at most 2).
//!
//! The lattice is spot_dense.glb (`$MARROW_REFERENCE_MESHES`) or the generated sample
//! character, with one painted channel, at N = 256 (`MARROW_BENCH_N`). `MARROW_BENCH_FORMATS`
//! (say `json,vtu`) measures only those formats. `MARROW_BENCH_GATHER=1` first times how
//! long each per-site quantity takes to gather from the lattice, the disk aside.
//! `MARROW_BENCH_FRESH=1` removes each file before it is written again (untimed): by
//! default both sides write over the file of the round before.

use std::io::Write;
use std::time::{Duration, Instant};

use marrow_io::LatticeSites;
use marrow_lattice::{Channel, Lattice, MapImage, MapSource, Scale, Settings};

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let n: u32 = std::env::var("MARROW_BENCH_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(256);
    let (name, mesh) = match marrow_testing::reference_meshes() {
        Some(dir) => (
            "spot_dense",
            marrow_io::load_mesh(&dir.join("spot_dense.glb")).unwrap().0,
        ),
        None => ("humanoid", marrow_lattice::shapes::humanoid()),
    };
    let settings = Settings {
        resolution: n,
        ..Default::default()
    };
    let mut lat = Lattice::bake(mesh, settings).unwrap();
    let w = 1024;
    let texels = (0..w * w)
        .map(|i| 0.5 + 0.25 * ((i % w) as f32 / 40.0).sin())
        .collect();
    let channel = Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap();
    lat.add_channel(
        channel,
        MapSource::Image(MapImage::new(w, w, texels).unwrap()),
    )
    .unwrap();
    let maps = [None];
    let sites = LatticeSites::new(&lat, &maps);
    let dir = std::env::temp_dir().join(format!("marrow-export-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    println!(
        "{name} at N = {n}: {} sites, {} threads",
        lat.geometry.site_count(),
        rayon::current_num_threads()
    );
    if std::env::var("MARROW_BENCH_GATHER").is_ok() {
        gather(&sites);
    }
    println!("format   bytes        export (median)   one write (median)   ratio");
    let only = std::env::var("MARROW_BENCH_FORMATS").unwrap_or_default();
    // each file removed before it is written again (untimed), so neither side's time holds
    // the file system freeing the previous file (a rename over it, or `File::create`'s
    // truncation: 15 ms for the 60 MB of an uncompressed .vdb)
    let fresh = std::env::var("MARROW_BENCH_FRESH").is_ok_and(|v| v == "1");
    // "vdb-raw": the .vdb without zlib (VdbCompression::None)
    for name in ["mlat", "npz", "vdb", "vdb-raw", "vti", "vtu", "json"] {
        if !only.is_empty() && !only.split(',').any(|f| f == name) {
            continue;
        }
        let ext = name.trim_end_matches("-raw");
        let path = dir.join(format!("lattice.{ext}"));
        let write_it = |path: &std::path::Path| match name {
            "vdb-raw" => marrow_io::write_vdb_with(path, &sites, marrow_io::VdbCompression::None),
            _ => marrow_io::export(path, &sites),
        };
        write_it(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let plain = dir.join("plain.bin");
        let (mut export, mut write) = (Vec::new(), Vec::new());
        for _ in 0..7 {
            if fresh {
                std::fs::remove_file(&path).unwrap();
                let _ = std::fs::remove_file(&plain);
            }
            let t = Instant::now();
            write_it(&path).unwrap();
            export.push(t.elapsed());
            // the file it replaced is freed by a thread of the writer's own: not in the
            // next timing
            std::thread::sleep(Duration::from_millis(100));
            let t = Instant::now();
            let mut f = std::fs::File::create(&plain).unwrap();
            f.write_all(&bytes).unwrap();
            f.sync_all().unwrap();
            write.push(t.elapsed());
        }
        let (e, o) = (median(export), median(write));
        println!(
            "{name:<8} {:>11}  {:>10.1} ms       {:>10.1} ms          {:.2}",
            bytes.len(),
            e.as_secs_f64() * 1e3,
            o.as_secs_f64() * 1e3,
            e.as_secs_f64() / o.as_secs_f64()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Each quantity's bytes made chunk by chunk, as the array formats make their fields, the
/// disk aside: on one thread and on all of them (medians of seven).
fn gather(s: &LatticeSites) {
    use marrow_io::{Quantity, Sites};
    use rayon::prelude::*;
    let m = s.count();
    let mut qs = vec![
        ("index", Quantity::Index),
        ("distance", Quantity::Distance),
        ("normal", Quantity::Normal),
        ("depth_weight", Quantity::DepthWeight),
        ("influence", Quantity::Influence),
    ];
    for c in 0..s.channel_count() {
        qs.push(("propagated", Quantity::Propagated(c)));
        qs.push(("value", Quantity::Value(c)));
    }
    // the sites of a chunk, as the writers' (`CHUNK` in marrow-io's chunks.rs)
    let chunk = 1 << 15;
    let starts: Vec<usize> = (0..m).step_by(chunk).collect();
    let fill = |out: &mut Vec<u8>, q, a: usize| {
        out.clear();
        s.put(q, a, (a + chunk).min(m), out);
        std::hint::black_box(&out);
    };
    let time = |run: &dyn Fn()| {
        median(
            (0..7)
                .map(|_| {
                    let t = Instant::now();
                    run();
                    t.elapsed()
                })
                .collect(),
        )
        .as_secs_f64()
            * 1e3
    };
    println!("quantity        one thread   all threads");
    let (mut one, mut all) = (0.0, 0.0);
    for (name, q) in qs {
        let serial = time(&|| {
            let mut out = Vec::with_capacity(chunk * 12);
            starts.iter().for_each(|&a| fill(&mut out, q, a));
        });
        let parallel = time(&|| {
            starts
                .par_iter()
                .for_each_init(|| Vec::with_capacity(chunk * 12), |out, &a| fill(out, q, a));
        });
        println!("{name:<14} {serial:>8.1} ms   {parallel:>8.1} ms");
        one += serial;
        all += parallel;
    }
    println!("{:<14} {one:>8.1} ms   {all:>8.1} ms", "all");
}
