//! The generated paint atlas on the reference meshes with their texture coordinates
//! removed (with `MARROW_REFERENCE_MESHES`), and the overlap of their own coordinates.

use marrow_lattice::atlas::{self, Atlas};

fn assert_good(name: &str, skin: &marrow_lattice::Skin, a: &Atlas) {
    a.check(&skin.mesh.triangles, skin.mesh.positions.len())
        .unwrap();
    let q = a.quality(skin);
    eprintln!(
        "{name}: {} triangles, {} charts, {}x{} texels, {:.3} used, stretch {:.3} to {:.3}",
        skin.kept.len(),
        a.charts,
        a.size[0],
        a.size[1],
        q.coverage.used(),
        q.stretch[0],
        q.stretch[1]
    );
    assert_eq!(q.missing, 0, "{name}: every triangle laid out");
    assert_eq!(q.coverage.shared, 0, "{name}: no texel under two triangles");
    assert!(
        q.stretch[0] >= 0.5 && q.stretch[1] <= 2.0,
        "{name}: texel area over 3D area within a factor of 2 of the mean: {q:?}"
    );
    assert!(q.coverage.used() >= 0.6, "{name}: {q:?}");
}

#[test]
fn reference_meshes_without_texture_coordinates() {
    for path in marrow_testing::reference_mesh_files() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let (mut mesh, _) = marrow_io::load_mesh(&path).unwrap();
        mesh.texcoords = None;
        let skin = mesh.prepare().unwrap();
        let suggested = marrow_lattice::suggested_resolution(skin.lo, skin.hi);
        let a = atlas::for_painting(&skin, suggested);
        assert_good(&name, &skin, &a);
        // a texel no larger than a lattice site at the suggested resolution: half a site
        // on the atlas's plane, at most 1 / CONE_COS of that on the skin
        let longest = (0..3).map(|k| skin.hi[k] - skin.lo[k]).fold(0.0, f64::max);
        let site = longest / suggested as f64;
        let t = atlas::texel_size(&skin, suggested);
        assert!(
            t / atlas::CONE_COS <= site,
            "{name}: texel {t} for sites of {site}"
        );
    }
}

/// The reference meshes' own texture coordinates: multi_node.glb's instances share
/// their texels (54% of the painted ones lie under another instance's), RiggedSimple has
/// none, the others' islands stay apart.
#[test]
fn reference_meshes_own_coordinates_overlap_as_measured() {
    for path in marrow_testing::reference_mesh_files() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let (mesh, _) = marrow_io::load_mesh(&path).unwrap();
        let skin = mesh.prepare().unwrap();
        let o = atlas::uv_overlap(&skin);
        eprintln!("{name}: {o:?} of its own texels shared");
        match name.as_str() {
            "multi_node.glb" => assert!(o.is_some_and(|o| (0.5..0.56).contains(&o)), "{o:?}"),
            "RiggedSimple.glb" => assert_eq!(o, None),
            _ => assert!(
                o.is_some_and(|o| o < atlas::OVERLAP_REPORTED),
                "{name}: {o:?}"
            ),
        }
    }
}

/// A mirrored mesh (left and right halves on the same texels) is reported as
/// overlapping, by half; its generated atlas is not.
#[test]
fn a_mirrored_mesh_overlaps_and_its_atlas_does_not() {
    let mut m = marrow_lattice::shapes::uv_sphere([0.0; 3], 1.0, 48, 24);
    // u folded at 0.5: the halves x > 0 and x < 0 share texels
    for t in m.texcoords.as_mut().unwrap() {
        t[0] = 0.5 - (t[0] - 0.5).abs();
    }
    let skin = m.prepare().unwrap();
    let o = atlas::uv_overlap(&skin).unwrap();
    assert!((o - 0.5).abs() < 0.02, "{o}");
    let a = atlas::for_painting(&skin, 64);
    assert_good("mirrored sphere", &skin, &a);
    // the sphere's own unfolded coordinates do not overlap
    let own = marrow_lattice::shapes::uv_sphere([0.0; 3], 1.0, 48, 24)
        .prepare()
        .unwrap();
    assert!(atlas::uv_overlap(&own).unwrap() < 1e-9);
}

/// Painting a mirrored mesh in a generated atlas instead: the map carried into the atlas
/// keeps the values the lattice had (a map smooth on the skin, resampled), and going back
/// gives them back bit for bit.
#[test]
fn a_lattice_moves_into_a_generated_atlas_and_back() {
    use marrow_lattice::{Channel, Geometry, Lattice, MapImage, MapSource, Scale, Settings};
    let mut m = marrow_lattice::shapes::uv_sphere([0.0; 3], 1.0, 48, 24);
    for t in m.texcoords.as_mut().unwrap() {
        t[0] = 0.5 - (t[0] - 0.5).abs();
    }
    // t = v, from the top of the map to its bottom: the same on both mirrored halves
    let (w, h) = (256u32, 256u32);
    let texels = (0..w * h)
        .map(|i| ((i / w) as f32 + 0.5) / h as f32)
        .collect();
    let map = MapImage::new(w, h, texels).unwrap();
    let channel = Channel::new("stiffness", "kPa", 10.0, 1.0, 1000.0, Scale::Log).unwrap();
    let settings = Settings {
        resolution: 32,
        ..Default::default()
    };
    let geometry = Geometry::build(m, settings).unwrap();
    let mut lat = Lattice::assemble(geometry, None, [(channel, MapSource::Image(map))]).unwrap();
    let values = |l: &Lattice| -> Vec<f64> {
        (0..l.geometry.site_count())
            .map(|r| l.value(0, r))
            .collect()
    };
    let before = values(&lat);
    let skin = &lat.geometry.skin;
    let atlas = atlas::for_painting(skin, 32);
    let MapSource::Image(old) = lat.source(0).unwrap() else {
        unreachable!()
    };
    let moved = atlas::resample(skin, old, &atlas);
    assert_eq!([moved.width, moved.height], atlas.size);
    let (was, sources) = lat
        .set_paint_space(Some(atlas.clone()), vec![MapSource::Image(moved)])
        .unwrap();
    assert_eq!(was, None);
    assert_eq!(lat.geometry.skin.mesh.atlas.as_ref(), Some(&atlas));
    let after = values(&lat);
    // within 1% of the range in ln(value) wherever paint reaches
    let range = 1000f64.ln();
    let worst = before
        .iter()
        .zip(&after)
        .map(|(a, b)| (a.ln() - b.ln()).abs() / range)
        .fold(0.0, f64::max);
    assert!(worst < 0.01, "{worst}");
    // and back
    lat.set_paint_space(was, sources).unwrap();
    assert_eq!(lat.geometry.skin.mesh.atlas, None);
    let back = values(&lat);
    assert!(back
        .iter()
        .zip(&before)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    // a wrong number of maps is refused and changes nothing
    assert!(lat.set_paint_space(Some(atlas), Vec::new()).is_err());
    assert_eq!(lat.geometry.skin.mesh.atlas, None);
}
