use marrow_lattice::*;
fn main() {
    let (mesh, _) = marrow_io::load_mesh(std::path::Path::new("../shared/meshes/spot_dense.glb")).unwrap();
    let mut lat = Lattice::bake(mesh, Settings { resolution: 256, ..Default::default() }).unwrap();
    let w = 1024u32;
    let texels = (0..w * w).map(|i| { let (x, y) = ((i % w) as f32 / w as f32, (i / w) as f32 / w as f32); 0.5 + 0.25 * (12.0 * x).sin() * (9.0 * y).cos() }).collect();
    let ch = lat.add_channel(Channel::new("s", "", 10.0, 1.0, 1000.0, Scale::Log).unwrap(), MapSource::Image(MapImage::new(w, w, texels).unwrap())).unwrap();
    let nb = lat.geometry.boundary_count();
    let mut times = Vec::new(); let mut ch_total = 0usize;
    for k in 0..(std::env::var("DABS").map(|s| s.parse().unwrap()).unwrap_or(10usize)) {
        let uv = lat.geometry.registration((k % 64) * 7919 % nb).uv;
        let MapSource::Image(img) = lat.source_mut(ch).unwrap() else { panic!() };
        let r = 0.03 * w as f64; let (cx, cy) = (uv[0] * w as f64, uv[1] * w as f64);
        let (x0, x1, y0, y1) = (((cx - r) as i64).max(0) as u32, ((cx + r) as i64 + 1).min(w as i64) as u32, ((cy - r) as i64).max(0) as u32, ((cy + r) as i64 + 1).min(w as i64) as u32);
        for y in y0..y1 { for x in x0..x1 { let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy); if dx * dx + dy * dy <= r * r { img.texels[(x + w * y) as usize] = (k % 7) as f32 / 7.0; } } }
        let t = std::time::Instant::now();
        let rep = lat.update(ch, &Dirty::Rect { x0, y0, x1, y1 }).unwrap();
        times.push(t.elapsed().as_secs_f64()); ch_total += rep.changed.len();
        if k < 10 { println!("dab {k}: touched {} changed {} in {:?}", rep.touched_boundary, rep.changed.len(), t.elapsed()); }
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap()); println!("median {:.3} ms mean changed {}", times[times.len()/2]*1e3, ch_total / times.len());
    let t = std::time::Instant::now();
    lat.propagate_full(ch).unwrap();
    println!("full {:?} sites {}", t.elapsed(), lat.geometry.site_count());
}
