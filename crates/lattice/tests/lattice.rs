//! Integration tests of the lattice core: hand-checked small lattices, analytic shapes,
//! propagation cases, incremental updates, the reference meshes, memory and dependencies.

use marrow_lattice::shapes::{blocks, cuboid, uv_sphere};
use marrow_lattice::{
    winding_number_direct, Channel, Dirty, Grid, Lattice, LatticeError, MapImage, MapSource, Mesh,
    NormalMode, Scale, Settings,
};

fn settings(n: u32) -> Settings {
    Settings {
        resolution: n,
        ..Default::default()
    }
}

fn linear(name: &str) -> Channel {
    Channel::new(name, "", 5.0, 0.0, 10.0, Scale::Linear).unwrap()
}

/// A blocks mesh of `dims` filled where `f(x, y, z)`, one site per block (N = longest dim).
fn block_lattice(dims: [usize; 3], f: impl Fn(usize, usize, usize) -> bool) -> Lattice {
    let mut filled = vec![false; dims[0] * dims[1] * dims[2]];
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                filled[x + dims[0] * (y + dims[1] * z)] = f(x, y, z);
            }
        }
    }
    let mesh = blocks(dims, &filled, 1.0);
    let n = *dims.iter().max().unwrap() as u32;
    Lattice::bake(mesh, settings(n)).unwrap()
}

/// Rank of the site in block (x, y, z) of a block lattice (the grid has one cell of padding).
fn rank(lat: &Lattice, x: usize, y: usize, z: usize) -> usize {
    let g = &lat.geometry.grid;
    lat.geometry
        .rank_at(g.linear([x + 1, y + 1, z + 1]))
        .expect("occupied")
}

fn close3(a: [f32; 3], b: [f64; 3]) -> bool {
    (0..3).all(|i| (a[i] as f64 - b[i]).abs() < 1e-6)
}

// ---------------------------------------------------------------- small hand-checked lattices

#[test]
fn block_3x3x3_distances_normals_and_centre_value() {
    let mut lat = block_lattice([3, 3, 3], |_, _, _| true);
    let g = &lat.geometry;
    assert_eq!(g.grid.dims, [5, 5, 5]);
    assert_eq!(g.site_count(), 27);
    assert_eq!(g.boundary_count(), 26);
    assert_eq!(g.largest_distance(), 2);
    let s3 = 1.0 / 3f64.sqrt();
    // a corner points away from its three occupied neighbours
    assert!(close3(g.normal(rank(&lat, 0, 0, 0)), [-s3, -s3, -s3]));
    assert!(close3(g.normal(rank(&lat, 2, 2, 2)), [s3, s3, s3]));
    // an edge and a face centre
    let s2 = 1.0 / 2f64.sqrt();
    assert!(close3(g.normal(rank(&lat, 1, 0, 0)), [0.0, -s2, -s2]));
    assert!(close3(g.normal(rank(&lat, 1, 1, 0)), [0.0, 0.0, -1.0]));
    // the centre's six lower neighbours cancel: the first in -x, +x, ... order gives (-1, 0, 0)
    let c = rank(&lat, 1, 1, 1);
    assert_eq!(g.distance(c), 2);
    assert!(close3(g.normal(c), [-1.0, 0.0, 0.0]));
    // only the -x face centre passes with a positive weight (the others give 0 or -1)
    let sources: Vec<(usize, f64)> = g.sources(c).collect();
    assert_eq!(sources, vec![(rank(&lat, 0, 1, 1), 1.0)]);
    assert!((g.influence(c) - 1.0).abs() < 1e-6);

    // vertex values t = x / 3: the -x face centre registers to x = 0 (t = 0)
    let t: Vec<f32> = lat
        .geometry
        .skin
        .mesh
        .positions
        .iter()
        .map(|p| (p[0] / 3.0) as f32)
        .collect();
    let ch = lat.add_channel(linear("v"), MapSource::Vertex(t)).unwrap();
    assert!((lat.propagated(ch, rank(&lat, 0, 1, 1)).unwrap() - 0.0).abs() < 1e-12);
    assert!((lat.propagated(ch, rank(&lat, 2, 1, 1)).unwrap() - 10.0).abs() < 1e-12);
    assert!((lat.propagated(ch, c).unwrap() - 0.0).abs() < 1e-12);
    // default d_max = max(2, 2): the centre has s = 0 and keeps the default
    assert_eq!(lat.d_max(), 2);
    assert!((lat.value(ch, c) - 5.0).abs() < 1e-12);
    lat.set_d_max(Some(3)).unwrap();
    assert!((lat.value(ch, c) - 2.5).abs() < 1e-12);
    assert!(lat.set_d_max(Some(1)).is_err());
}

#[test]
fn slab_distances_and_step() {
    // 8 x 8 x 4: layers z = 0..3 have d = 1, 2, 2, 1 away from the sides
    let lat = block_lattice([8, 8, 4], |_, _, _| true);
    let g = &lat.geometry;
    for z in 0..4 {
        assert_eq!(g.distance(rank(&lat, 4, 4, z)), [1, 2, 2, 1][z]);
    }
    assert!(close3(g.normal(rank(&lat, 4, 4, 3)), [0.0, 0.0, 1.0]));
    assert!(close3(g.normal(rank(&lat, 4, 4, 2)), [0.0, 0.0, 1.0]));
    assert!(close3(g.normal(rank(&lat, 4, 4, 1)), [0.0, 0.0, -1.0]));

    // a textured slab painted on its left half: a step in x, carried straight down
    let mesh = cuboid([0.0; 3], [8.0, 8.0, 4.0]);
    let mut lat = Lattice::bake(mesh, settings(8)).unwrap();
    let w = 64;
    let texels = (0..w * w)
        .map(|i| if i % w < w / 2 { 1.0 } else { 0.0 })
        .collect();
    let ch = lat
        .add_channel(
            linear("step"),
            MapSource::Image(MapImage::new(w, w, texels).unwrap()),
        )
        .unwrap();
    for z in 0..4 {
        for x in 2..6 {
            let p = lat.propagated(ch, rank(&lat, x, 4, z)).unwrap();
            let want = if x < 4 { 10.0 } else { 0.0 };
            assert!((p - want).abs() < 1e-9, "x {x} z {z}: {p}");
        }
    }
}

#[test]
fn thin_slab_middle_takes_its_fallback_side_and_top_paint_stops() {
    // thickness 3: the middle layer's lower neighbours (+z and -z faces) cancel; the fallback
    // takes -z, and the top face's m = +z has weight -1 < tau - 1e-6, so top paint stops
    let mut lat = block_lattice([7, 7, 3], |_, _, _| true);
    let mid = rank(&lat, 3, 3, 1);
    assert_eq!(lat.geometry.distance(mid), 2);
    assert!(close3(lat.geometry.normal(mid), [0.0, 0.0, -1.0]));
    // t = 1 on the top (z = 3) only
    let t: Vec<f32> = lat
        .geometry
        .skin
        .mesh
        .positions
        .iter()
        .map(|p| (p[2] > 2.5) as u8 as f32)
        .collect();
    let ch = lat
        .add_channel(linear("top"), MapSource::Vertex(t))
        .unwrap();
    assert!((lat.propagated(ch, rank(&lat, 3, 3, 2)).unwrap() - 10.0).abs() < 1e-12);
    assert!((lat.propagated(ch, mid).unwrap() - 0.0).abs() < 1e-12);
}

#[test]
fn tau_cuts_oblique_contributions() {
    // 5^3 block: site (1, 1, 2) sits inside the edge; its lower neighbours' normals are at 45
    // degrees to its own, weight cos 45 = 0.707
    for (tau, defined) in [(0.0, true), (0.7, true), (0.75, false)] {
        let mesh = blocks([5, 5, 5], &[true; 125], 1.0);
        let mut lat = Lattice::bake(
            mesh,
            Settings {
                resolution: 5,
                tau,
                ..Default::default()
            },
        )
        .unwrap();
        let r = rank(&lat, 1, 1, 2);
        let s2 = 1.0 / 2f64.sqrt();
        assert!(close3(lat.geometry.normal(r), [-s2, -s2, 0.0]));
        assert_eq!(lat.geometry.is_defined(r), defined, "tau {tau}");
        let ch = lat
            .add_channel(
                linear("c"),
                MapSource::Vertex(vec![1.0; lat.geometry.skin.mesh.positions.len()]),
            )
            .unwrap();
        if defined {
            assert!((lat.propagated(ch, r).unwrap() - 10.0).abs() < 1e-12);
            assert!((lat.geometry.influence(r) - 1.0).abs() < 1e-6);
        } else {
            assert_eq!(lat.propagated(ch, r), None);
            assert_eq!(lat.value(ch, r), 5.0);
            assert_eq!(lat.geometry.influence(r), 0.0);
        }
    }
}

#[test]
fn l_shape_inner_corner() {
    // an L (arms two blocks wide) three blocks thick: one site, at the inner corner, is deep
    let lat = block_lattice([4, 4, 3], |x, y, _| x < 2 || y < 2);
    let g = &lat.geometry;
    assert_eq!(g.site_count(), 12 * 3);
    assert_eq!(g.layer(2).len(), 1);
    let c = rank(&lat, 1, 1, 1);
    assert_eq!(g.distance(c), 2);
    assert!(close3(g.normal(rank(&lat, 2, 1, 1)), [0.0, 1.0, 0.0]));
    assert!(close3(g.normal(rank(&lat, 1, 2, 1)), [1.0, 0.0, 0.0]));
    // its six lower neighbours' normals cancel: the -x neighbour's (-1, 0, 0) is taken
    assert!(close3(g.normal(c), [-1.0, 0.0, 0.0]));
}

#[test]
fn sheet_one_site_thick_uses_the_face_normal() {
    let lat = block_lattice([6, 6, 1], |_, _, _| true);
    let g = &lat.geometry;
    assert_eq!(g.grid.dims, [8, 8, 3]);
    assert_eq!(g.boundary_count(), 36);
    // inside the sheet the occupied neighbours cancel; the top and bottom faces tie at 0.5
    // and the bottom (-z) face comes first in triangle order
    let r = rank(&lat, 3, 3, 0);
    assert!(close3(g.normal(r), [0.0, 0.0, -1.0]));
    assert_eq!(g.stats.normal_fallbacks, 16);
    // at the rim the lattice rule applies
    assert!(close3(g.normal(rank(&lat, 0, 3, 0)), [-1.0, 0.0, 0.0]));
}

// ---------------------------------------------------------------- analytic shapes

#[test]
fn box_distances_are_exact() {
    let lat = Lattice::bake(cuboid([0.0; 3], [2.0, 1.5, 1.0]), settings(8)).unwrap();
    let g = &lat.geometry;
    assert_eq!(g.grid.dims, [10, 8, 6]);
    assert_eq!(g.site_count(), 8 * 6 * 4);
    for lin in 0..g.grid.len() {
        let [i, j, k] = g.grid.ijk(lin);
        let inside = (1..9).contains(&i) && (1..7).contains(&j) && (1..5).contains(&k);
        assert_eq!(g.rank_at(lin).is_some(), inside);
        if let Some(r) = g.rank_at(lin) {
            let (i, j, k) = (i - 1, j - 1, k - 1);
            let want = 1 + [i, 7 - i, j, 5 - j, k, 3 - k].into_iter().min().unwrap() as u32;
            assert_eq!(g.distance(r), want);
        }
    }
}

fn angle_deg(a: [f32; 3], b: [f64; 3]) -> f64 {
    let d: f64 = (0..3).map(|i| a[i] as f64 * b[i]).sum();
    d.clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn sphere_boundary_normals_are_near_radial() {
    let centre = [0.3, -0.2, 0.1];
    for (mode, max_deg, mean_deg) in [
        // the lattice rule averages axis directions ((1,0,0), (1,1,0)/sqrt2, (1,1,1)/sqrt3, ...):
        // on a convex surface it stays within the 54.7 degrees between an axis and a diagonal;
        // its mean error is about 22 degrees at this resolution
        (NormalMode::Lattice, 55.0, 25.0),
        // the skin's interpolated normals of a 64 x 32 UV sphere: within a few degrees
        (NormalMode::Mesh, 4.0, 1.5),
    ] {
        let mesh = uv_sphere(centre, 1.0, 64, 32);
        let lat = Lattice::bake(
            mesh,
            Settings {
                resolution: 40,
                normals: mode,
                ..Default::default()
            },
        )
        .unwrap();
        let g = &lat.geometry;
        let (mut worst, mut sum) = (0.0f64, 0.0);
        for r in 0..g.boundary_count() {
            let c = g.grid.site_centre(g.grid.ijk(g.linear(r)));
            let radial = [c[0] - centre[0], c[1] - centre[1], c[2] - centre[2]];
            let len = radial.iter().map(|x| x * x).sum::<f64>().sqrt();
            let a = angle_deg(g.normal(r), radial.map(|x| x / len));
            worst = worst.max(a);
            sum += a;
        }
        let mean = sum / g.boundary_count() as f64;
        assert!(worst < max_deg, "{mode:?}: worst {worst}");
        assert!(mean < mean_deg, "{mode:?}: mean {mean}");
        // the depth of a ball of radius 20 cells is about 20 sites
        assert!(
            (19..=21).contains(&g.largest_distance()),
            "{}",
            g.largest_distance()
        );
    }
}

#[test]
fn sphere_occupancy_is_the_winding_number() {
    let mesh = uv_sphere([0.0; 3], 1.0, 48, 24);
    let lat = Lattice::bake(mesh, settings(24)).unwrap();
    let g = &lat.geometry;
    for lin in 0..g.grid.len() {
        let w = winding_number_direct(&g.skin, g.grid.site_centre(g.grid.ijk(lin)));
        assert_eq!(
            g.rank_at(lin).is_some(),
            w >= 0.5,
            "site {:?} w {w}",
            g.grid.ijk(lin)
        );
    }
}

// ---------------------------------------------------------------- propagation cases

#[test]
fn uniform_map_gives_uniform_values() {
    let mut lat = Lattice::bake(uv_sphere([0.0; 3], 1.0, 32, 16), settings(32)).unwrap();
    let ch = lat
        .add_channel(linear("u"), MapSource::Image(MapImage::filled(16, 16, 0.3)))
        .unwrap();
    let d_max = lat.d_max();
    let mut defined = 0;
    for r in 0..lat.geometry.site_count() {
        if let Some(p) = lat.propagated(ch, r) {
            defined += 1;
            assert!((p - 3.0).abs() < 1e-6, "rank {r}: {p}");
            let s = lat.geometry.depth_weight(r, d_max);
            assert!((lat.value(ch, r) - (5.0 + s * (3.0 - 5.0))).abs() < 1e-6);
        } else {
            assert_eq!(lat.value(ch, r), 5.0);
        }
    }
    assert!(defined > lat.geometry.site_count() * 9 / 10);
}

#[test]
fn log_channels_average_in_ln() {
    let mut lat = block_lattice([3, 3, 3], |_, _, _| true);
    let nv = lat.geometry.skin.mesh.positions.len();
    let e = Channel::new("E", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap();
    let ch = lat
        .add_channel(e, MapSource::Vertex(vec![1.0; nv]))
        .unwrap();
    lat.set_d_max(Some(3)).unwrap();
    let c = rank(&lat, 1, 1, 1);
    // p is stored in f32 in the working space (ln): relative error below 1e-6 in the unit
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(rel(lat.propagated(ch, c).unwrap(), 1000.0) < 1e-6);
    // s = 0.5 at the centre: the geometric mean of the default and the paint
    assert!(rel(lat.value(ch, c), (10.0f64 * 1000.0).sqrt()) < 1e-6);
    // a map of t = 1/3 is 10 kPa, one decade up from the minimum
    lat.set_source(ch, MapSource::Vertex(vec![1.0 / 3.0; nv]))
        .unwrap();
    assert!(rel(lat.propagated(ch, 0).unwrap(), 10.0) < 1e-6);
}

#[test]
fn channels_share_the_geometry() {
    let mut lat = Lattice::bake(uv_sphere([0.0; 3], 1.0, 16, 8), settings(12)).unwrap();
    let a = lat
        .add_channel(linear("a"), MapSource::Image(MapImage::filled(4, 4, 1.0)))
        .unwrap();
    let b = lat.add_channel(linear("b"), MapSource::None).unwrap();
    assert_eq!(lat.propagated(a, 0), Some(10.0));
    assert_eq!(lat.propagated(b, 0), Some(5.0));
    assert!(lat.add_channel(linear("a"), MapSource::None).is_err());
    assert!(lat.update(a, &Dirty::Vertices(vec![0])).is_err());
    // a channel inserted in front moves the others up; past the end is refused
    let c = lat
        .insert_channel(
            0,
            linear("c"),
            MapSource::Image(MapImage::filled(4, 4, 0.0)),
        )
        .unwrap();
    assert_eq!(c, 0);
    let names: Vec<&str> = lat
        .channels()
        .iter()
        .map(|l| l.channel.name.as_str())
        .collect();
    assert_eq!(names, ["c", "a", "b"]);
    assert_eq!(lat.propagated(0, 0), Some(0.0));
    assert_eq!(lat.propagated(1, 0), Some(10.0));
    assert!(lat.insert_channel(4, linear("d"), MapSource::None).is_err());
}

#[test]
fn image_map_on_a_mesh_without_texture_coordinates_is_refused() {
    let mut lat = block_lattice([2, 2, 2], |_, _, _| true);
    let err = lat
        .add_channel(linear("m"), MapSource::Image(MapImage::filled(2, 2, 0.5)))
        .unwrap_err();
    assert!(err.to_string().contains("no texture coordinates"), "{err}");
}

// ---------------------------------------------------------------- incremental updates

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

fn snapshot(lat: &Lattice, ch: usize) -> Vec<f64> {
    (0..lat.geometry.site_count())
        .map(|r| lat.propagated_work(ch, r))
        .collect()
}

fn assert_same(a: &[f64], b: &[f64], what: &str) {
    for (r, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x.is_nan() && y.is_nan()) || (x - y).abs() <= 1e-6,
            "{what}: rank {r}: incremental {x} full {y}"
        );
    }
}

/// Random edits (rectangles, texel sets) of an image map: each incremental update must
/// equal a full recompute, and it must touch only sites downstream of the edit.
fn randomized_image_edits(mut lat: Lattice, edits: usize, seed: u64) {
    let w = 256;
    let ch = lat
        .add_channel(
            Channel::new("E", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap(),
            MapSource::Image(MapImage::filled(w, w, 0.5)),
        )
        .unwrap();
    let mut rng = Rng(seed);
    let mut total_changed = 0;
    for e in 0..edits {
        let before = snapshot(&lat, ch);
        let dirty = {
            let MapSource::Image(img) = lat.source_mut(ch).unwrap() else {
                unreachable!()
            };
            if e % 3 == 2 {
                let set: Vec<u32> = (0..50).map(|_| rng.below((w * w) as u64) as u32).collect();
                for &i in &set {
                    img.texels[i as usize] = rng.below(1000) as f32 / 999.0;
                }
                Dirty::Texels(set)
            } else {
                let (x0, y0) = (rng.below(w as u64) as u32, rng.below(w as u64) as u32);
                let (x1, y1) = (
                    (x0 + 1 + rng.below(40) as u32).min(w),
                    (y0 + 1 + rng.below(40) as u32).min(w),
                );
                let t = rng.below(1000) as f32 / 999.0;
                for y in y0..y1 {
                    for x in x0..x1 {
                        img.texels[(x + w * y) as usize] = t;
                    }
                }
                Dirty::Rect { x0, y0, x1, y1 }
            }
        };
        let report = lat.update(ch, &dirty).unwrap();
        let inc = snapshot(&lat, ch);
        // nothing outside the reported set changed
        let mut changed = vec![false; inc.len()];
        for &r in &report.changed {
            changed[r as usize] = true;
        }
        for r in 0..inc.len() {
            if !changed[r] {
                assert_eq!(
                    inc[r].to_bits(),
                    before[r].to_bits(),
                    "rank {r} changed unreported"
                );
            }
        }
        total_changed += report.changed.len();
        lat.propagate_full(ch).unwrap();
        assert_same(&inc, &snapshot(&lat, ch), "after edit");
    }
    assert!(total_changed > 0, "the edits changed nothing");
}

#[test]
fn incremental_equals_full_on_the_sample_character() {
    let lat = Lattice::bake(marrow_lattice::shapes::humanoid(), settings(48)).unwrap();
    randomized_image_edits(lat, 60, 7);
}

#[test]
fn incremental_vertex_edits_equal_full() {
    let mut lat = Lattice::bake(uv_sphere([0.0; 3], 1.0, 24, 12), settings(24)).unwrap();
    let nv = lat.geometry.skin.mesh.positions.len();
    let ch = lat
        .add_channel(linear("v"), MapSource::Vertex(vec![0.2; nv]))
        .unwrap();
    let mut rng = Rng(3);
    for _ in 0..30 {
        let vs: Vec<u32> = (0..5).map(|_| rng.below(nv as u64) as u32).collect();
        if let MapSource::Vertex(v) = lat.source_mut(ch).unwrap() {
            for &i in &vs {
                v[i as usize] = rng.below(100) as f32 / 99.0;
            }
        }
        lat.update(ch, &Dirty::Vertices(vs)).unwrap();
        let inc = snapshot(&lat, ch);
        lat.propagate_full(ch).unwrap();
        assert_same(&inc, &snapshot(&lat, ch), "vertex edit");
    }
}

// ---------------------------------------------------------------- reference meshes

/// Every reference mesh at N = 64: SPEC 1's grid, occupancy against the direct winding number
/// on sampled sites, distance against a breadth-first search, boundary normals against the
/// rule, and randomized incremental edits.
#[test]
fn reference_meshes_at_64() {
    let files = marrow_testing::reference_mesh_files();
    for path in &files {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let (mesh, _) = marrow_io::load_mesh(path).unwrap();
        let lat = Lattice::bake(mesh.clone(), settings(64)).unwrap();
        let g = &lat.geometry;
        // SPEC 1, computed here from the vertices of the non-degenerate triangles
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &t in &g.skin.kept {
            for v in mesh.triangles[t as usize] {
                let p = mesh.positions[v as usize];
                for a in 0..3 {
                    lo[a] = lo[a].min(p[a]);
                    hi[a] = hi[a].max(p[a]);
                }
            }
        }
        let ext: Vec<f64> = (0..3).map(|a| hi[a] - lo[a]).collect();
        let h = ext.iter().cloned().fold(0.0, f64::max) / 64.0;
        assert_eq!(g.grid.cell_size, h, "{name}");
        for a in 0..3 {
            assert_eq!(g.grid.origin[a], lo[a] - h, "{name}");
            assert_eq!(
                g.grid.dims[a],
                ((ext[a] / h - 1e-6).ceil() as usize).max(1) + 2,
                "{name}"
            );
        }
        assert_eq!(*g.grid.dims.iter().max().unwrap(), 66, "{name}");
        if name == "spot.glb" {
            // the independent reference implementation's grid for spot at N = 64
            assert_eq!(g.grid.dims, [38, 65, 66]);
            assert_eq!(g.site_count(), 37176);
        }
        // occupancy: the winding number summed directly at sampled sites
        let mut rng = Rng(11);
        let samples = if mesh.triangles.len() > 50_000 {
            150
        } else {
            600
        };
        for _ in 0..samples {
            // half near the surface (boundary sites and their neighbours), half anywhere
            let lin = if rng.below(2) == 0 {
                rng.below(g.grid.len() as u64) as usize
            } else {
                let b = g.linear(rng.below(g.boundary_count() as u64) as usize);
                g.grid.neighbours(b)[rng.below(6) as usize].unwrap_or(b)
            };
            let w = winding_number_direct(&g.skin, g.grid.site_centre(g.grid.ijk(lin)));
            if (w - 0.5).abs() > 1e-9 {
                assert_eq!(
                    g.rank_at(lin).is_some(),
                    w >= 0.5,
                    "{name}: site {:?} w {w}",
                    g.grid.ijk(lin)
                );
            }
        }
        // distance: breadth-first from the boundary
        let occupied = |l: Option<usize>| l.is_some_and(|l| g.rank_at(l).is_some());
        let mut d = vec![0u32; g.grid.len()];
        let mut frontier: Vec<usize> = (0..g.grid.len())
            .filter(|&l| occupied(Some(l)) && g.grid.neighbours(l).iter().any(|&n| !occupied(n)))
            .collect();
        frontier.iter().for_each(|&l| d[l] = 1);
        let mut level = 1;
        while !frontier.is_empty() {
            level += 1;
            let mut next = Vec::new();
            for &l in &frontier {
                for n in g.grid.neighbours(l).into_iter().flatten() {
                    if occupied(Some(n)) && d[n] == 0 {
                        d[n] = level;
                        next.push(n);
                    }
                }
            }
            frontier = next;
        }
        for r in 0..g.site_count() {
            assert_eq!(g.distance(r), d[g.linear(r)], "{name}: rank {r}");
        }
        // normals: unit length; boundary sites follow the rule or the face-normal fallback
        for r in 0..g.site_count() {
            let n = g.normal(r);
            let len = (n.iter().map(|x| (*x as f64).powi(2)).sum::<f64>()).sqrt();
            assert!((len - 1.0).abs() < 1e-5, "{name}: rank {r} |n| = {len}");
        }
        let mut fallbacks = 0;
        for r in 0..g.boundary_count() {
            let mut s = [0.0f64; 3];
            for (k, nb) in g.grid.neighbours(g.linear(r)).iter().enumerate() {
                if occupied(*nb) {
                    for a in 0..3 {
                        s[a] -= marrow_lattice::AXES[k][a];
                    }
                }
            }
            let len = (s.iter().map(|x| x * x).sum::<f64>()).sqrt();
            if len == 0.0 {
                fallbacks += 1;
                let f = g.registration(r).face_normal;
                assert!(close3(g.normal(r), f), "{name}: fallback at rank {r}");
            } else {
                assert!(close3(g.normal(r), s.map(|x| x / len)), "{name}: rank {r}");
            }
        }
        assert_eq!(fallbacks, g.stats.normal_fallbacks, "{name}");
        // registration: the closest point is on the skin, at most a cell's diagonal away
        for r in 0..g.boundary_count() {
            assert!(
                g.registration(r).hit.distance <= g.grid.cell_size * 3f64.sqrt(),
                "{name}"
            );
        }
        if mesh.texcoords.is_some() {
            randomized_image_edits(lat, 12, 5);
        }
    }
}

// ---------------------------------------------------------------- memory and dependencies

#[test]
fn over_budget_requests_are_refused_with_the_estimate() {
    let err = Lattice::bake(
        uv_sphere([0.0; 3], 1.0, 16, 8),
        Settings {
            resolution: 2000,
            memory_budget: 1 << 30,
            ..Default::default()
        },
    )
    .err()
    .unwrap();
    match &err {
        LatticeError::OverBudget {
            estimate, budget, ..
        } => {
            assert!(*estimate > *budget);
            assert!(err.to_string().contains("MiB"));
            assert!(err.to_string().contains("lower the resolution"));
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(matches!(
        Lattice::bake(uv_sphere([0.0; 3], 1.0, 16, 8), settings(5000)),
        Err(LatticeError::Resolution(5000))
    ));
    assert!(Lattice::bake(Mesh::default(), settings(8)).is_err());
}

/// A bake whose sites would not fit is refused before the occupancy, which allocates and
/// works over the whole grid, even starts (issue 12, class 5): a sphere fills about half its
/// box, so at N = 250 it needs about 0.8 GiB, over a 0.5 GiB budget its cells alone (0.14
/// GiB) fit in.
#[test]
fn a_bake_that_cannot_fit_is_refused_before_any_work() {
    let steps = std::sync::Mutex::new(Vec::new());
    let err = marrow_lattice::Geometry::build_with_progress(
        uv_sphere([0.0; 3], 1.0, 16, 8),
        Settings {
            resolution: 250,
            memory_budget: 1 << 29,
            ..Default::default()
        },
        &|s| steps.lock().unwrap().push(s.to_string()),
    )
    .err()
    .expect("refused");
    let LatticeError::OverBudget {
        sites, estimate, ..
    } = err
    else {
        panic!("unexpected {err:?}")
    };
    assert!(
        steps.lock().unwrap().is_empty(),
        "refused before the occupancy"
    );
    // the expected sites: the share of the box the skin fills, as a real bake at N = 100
    // finds it (the 16 x 8 polyhedron fills less than a sphere's pi/6)
    let fraction = sites as f64 / 252f64.powi(3);
    let small = Lattice::bake(uv_sphere([0.0; 3], 1.0, 16, 8), settings(100)).unwrap();
    let g = &small.geometry;
    let truth = g.site_count() as f64 / g.grid.len() as f64;
    assert!(
        (fraction - truth).abs() < 0.03,
        "{fraction} against {truth}"
    );
    assert!(estimate > 1 << 29);
}

#[test]
fn grid_of_a_placed_lattice_matches_spec() {
    let g = Grid::place([-1.0, 0.0, 2.0], [1.0, 0.5, 2.25], 16).unwrap();
    assert_eq!(g.dims, [18, 6, 4]);
    assert_eq!(g.cell_size, 0.125);
    assert_eq!(g.origin, [-1.125, -0.125, 1.875]);
}

#[test]
fn lattice_crate_depends_on_no_gpu_ui_or_file_format_crate() {
    // only the crate itself, rayon, robust, rustc-hash (a hasher, no dependencies of its
    // own), thiserror and their own dependencies
    marrow_testing::assert_depends_only_on("marrow-lattice", &["robust", "rustc-hash"]);
}

/// Each site's consumers are its face neighbours, in SPEC 4's order (-x, +x, -y, +y, -z,
/// +z), whose flow reads it: exactly what a scan of the neighbours finds (the build scatters
/// them from the flow and sorts them).
#[test]
fn consumers_are_the_neighbours_whose_flow_reads_a_site_in_neighbour_order() {
    let mut several = 0;
    for mesh in [
        uv_sphere([0.0; 3], 1.0, 48, 24),
        cuboid([0.0; 3], [2.0, 1.0, 0.5]),
        marrow_lattice::shapes::humanoid(),
    ] {
        let lat = Lattice::bake(mesh, settings(40)).unwrap();
        let g = &lat.geometry;
        let mut with_several = 0;
        for r in 0..g.site_count() {
            let want: Vec<u32> = g
                .grid
                .neighbours(g.linear(r))
                .into_iter()
                .flatten()
                .filter_map(|c| g.rank_at(c))
                .filter(|&u| g.sources(u).any(|(s, _)| s == r))
                .map(|u| u as u32)
                .collect();
            let got: Vec<u32> = g.consumers(r).collect();
            assert_eq!(got, want, "site {r}");
            with_several += (want.len() > 1) as usize;
        }
        eprintln!(
            "{with_several} of {} sites with several consumers",
            g.site_count()
        );
        several += with_several;
    }
    // the order is exercised: many sites have more than one consumer
    assert!(several > 100, "{several} sites with several consumers");
}
