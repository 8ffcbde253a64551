use super::*;
use crate::shapes;
use charts::project;

fn check(skin: &Skin, atlas: &Atlas) -> Quality {
    atlas
        .check(&skin.mesh.triangles, skin.mesh.positions.len())
        .unwrap();
    let q = atlas.quality(skin);
    assert_eq!(q.missing, 0, "{q:?}");
    assert_eq!(q.coverage.shared, 0, "no texel under two triangles: {q:?}");
    assert!(q.stretch[0] >= 0.5 && q.stretch[1] <= 2.0, "{q:?}");
    assert!(q.coverage.used() >= 0.6, "{q:?}, {} charts", atlas.charts);
    eprintln!(
        "{} charts, {:?} texels, {:.3} used, stretch {:.3} to {:.3}",
        atlas.charts,
        atlas.size,
        q.coverage.used(),
        q.stretch[0],
        q.stretch[1]
    );
    q
}

fn without_uv(mut m: crate::Mesh) -> Skin {
    m.texcoords = None;
    m.prepare().unwrap()
}

#[test]
fn a_cube_is_six_charts_each_square_and_unstretched() {
    let skin = without_uv(shapes::cuboid([0.0; 3], [1.0, 2.0, 3.0]));
    let atlas = Atlas::generate(&skin, texel_size(&skin, 64));
    assert_eq!(atlas.charts, 6);
    let q = check(&skin, &atlas);
    // flat faces projected along their own normals: every triangle at the mean scale
    assert!((q.stretch[0] - 1.0).abs() < 1e-9 && (q.stretch[1] - 1.0).abs() < 1e-9);
    // one atlas vertex per face corner: 6 faces x 4
    assert_eq!(atlas.uv.len(), 24);
    for (i, &v) in atlas.vertex.iter().enumerate() {
        assert!((v as usize) < skin.mesh.positions.len(), "atlas vertex {i}");
    }
}

#[test]
fn charts_keep_their_shape_on_curved_shapes() {
    for m in [
        shapes::uv_sphere([0.0; 3], 1.0, 64, 32),
        shapes::ellipsoid([0.0; 3], [0.3, 1.0, 0.5], 48, 24),
        shapes::humanoid(),
    ] {
        let skin = without_uv(m);
        let atlas = Atlas::generate(&skin, texel_size(&skin, 96));
        check(&skin, &atlas);
        let side = atlas.size[0].max(atlas.size[1]);
        assert!(
            (MIN_SIDE * 9 / 10..=MAX_SIDE).contains(&side),
            "{:?}",
            atlas.size
        );
        // a chart's triangles all face its axis: the texel area of a triangle keeps at
        // least CONE_COS of its share
        let q = atlas.quality(&skin);
        assert!(
            q.stretch[1] / q.stretch[0] <= 1.0 / CONE_COS + 1e-9,
            "{q:?}"
        );
    }
}

#[test]
fn the_texel_is_at_most_half_a_site_and_fine_enough_for_a_smooth_stroke() {
    let skin = without_uv(shapes::uv_sphere([0.0; 3], 1.0, 32, 16));
    // coarse lattice: MIN_SIDE decides
    let t = texel_size(&skin, 32);
    assert!(t <= 0.5 * 2.0 / 32.0);
    // a fine lattice: half a site
    let t = texel_size(&skin, 4000);
    assert!((t - 0.25 / 1000.0).abs() < 1e-12);
    // the generated map grows with the resolution
    let a = Atlas::generate(&skin, texel_size(&skin, 64));
    let b = Atlas::generate(&skin, texel_size(&skin, 2048));
    assert!(b.size[0] > 2 * a.size[0], "{:?} {:?}", a.size, b.size);
    check(&skin, &b);
}

#[test]
fn the_same_mesh_gives_the_same_atlas() {
    let skin = without_uv(shapes::humanoid());
    let t = texel_size(&skin, 80);
    assert_eq!(Atlas::generate(&skin, t), Atlas::generate(&skin, t));
}

#[test]
fn border_edges_are_those_of_no_other_atlas_triangle() {
    let skin = without_uv(shapes::cuboid([0.0; 3], [1.0; 3]));
    let atlas = Atlas::generate(&skin, texel_size(&skin, 16));
    let border = atlas.border_edges();
    // each square face: two triangles, the diagonal inside, the four sides on the border
    let edges: u32 = border.iter().map(|b| b.count_ones()).sum();
    assert_eq!(edges, 6 * 4);
}

#[test]
fn a_chart_that_would_cover_itself_is_split() {
    // a flat spiral ramp: every triangle faces up, but the ramp passes over itself, so a
    // chart along z would fold onto itself
    let (turns, steps, width) = (2.0, 200usize, 0.3);
    let mut m = crate::Mesh::default();
    for i in 0..=steps {
        let a = turns * std::f64::consts::TAU * i as f64 / steps as f64;
        let z = 0.02 * a;
        for r in [1.0, 1.0 + width] {
            m.positions.push([r * a.cos(), r * a.sin(), z]);
        }
    }
    for i in 0..steps as u32 {
        let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
        m.triangles.push([a, c, b]);
        m.triangles.push([b, c, d]);
    }
    let skin = m.prepare().unwrap();
    let charts = grow_charts(&skin);
    assert_eq!(charts.len(), 1, "one cone holds the whole ramp");
    let t = texel_size(&skin, 64);
    assert!(coverage::overlaps(&project(&skin, &charts[0], t)));
    let atlas = Atlas::generate(&skin, t);
    assert!(atlas.charts >= 2);
    let q = atlas.quality(&skin);
    assert_eq!(q.coverage.shared, 0, "{q:?}");
    assert_eq!(q.missing, 0);
}

#[test]
fn coverage_counts_mirrored_halves_as_half_overlapping() {
    // two triangles on the same texels (a mirrored layout) and one beside them
    let a = [[0.1, 0.1], [0.4, 0.1], [0.1, 0.4]];
    let b = [[0.1, 0.1], [0.1, 0.4], [0.4, 0.1]];
    let c = [[0.6, 0.6], [0.9, 0.6], [0.6, 0.9]];
    let two = coverage(64, 64, [a, b].into_iter());
    assert_eq!(two.covered * 2, two.total);
    assert_eq!(two.shared, two.covered);
    assert!((two.overlap() - 0.5).abs() < 1e-12);
    let three = coverage(64, 64, [a, b, c].into_iter());
    assert!((three.overlap() - 1.0 / 3.0).abs() < 0.02, "{three:?}");
    // two triangles that share an edge: no texel counted twice, even on the diagonal
    let d = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
    let e = [[0.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let square = coverage(16, 16, [d, e].into_iter());
    assert_eq!(square.shared, 0);
    // centres on the diagonal lie in neither (strictly inside only)
    assert_eq!(square.covered, 16 * 16 - 16);
}
