//! Painting a mesh without texture coordinates: the window generates an atlas, a stroke
//! driven through egui_kittest paints it and the sites under it, and a project keeps it.

use egui::pos2;
use egui_kittest::kittest::Queryable;
use marrow::app::MarrowApp;
use marrow_lattice::{Geometry, Lattice};

mod common;
use common::{chest_path, harness_on, map_of, stroke, values_of};

/// The generated humanoid with its texture coordinates removed, opened as a mesh is
/// opened (N = 64): an unpainted stiffness channel on a generated atlas.
fn atlas_lattice() -> Lattice {
    let mut m = marrow_lattice::shapes::humanoid();
    m.texcoords = None;
    marrow::document::from_mesh(m, None, Some(64))
        .unwrap()
        .lattice
}

/// The same lattice built from scratch: the mesh (with its atlas) baked again, the
/// channels laid on it.
fn recomputed(app: &MarrowApp) -> Lattice {
    let g = &app.doc.lattice.geometry;
    Lattice::assemble(
        Geometry::build(g.skin.mesh.clone(), g.settings).unwrap(),
        app.doc.lattice.d_max_setting(),
        app.doc.channels(),
    )
    .unwrap()
}

#[test]
fn a_stroke_paints_a_mesh_without_texture_coordinates() {
    let mut h = harness_on(|cc| MarrowApp::new(cc, atlas_lattice(), "humanoid".into()));
    h.run_steps(2);
    let atlas = h.state().doc.lattice.geometry.skin.mesh.atlas.clone();
    let atlas = atlas.expect("a mesh without texture coordinates gets an atlas");
    {
        let m = h.state().doc.map(0).expect("the channel has an image map");
        assert_eq!([m.width, m.height], atlas.size);
    }
    let map0 = map_of(h.state());
    let values0 = values_of(&h.state().doc.lattice);
    // across the chest, as the stroke test on the mesh's own coordinates
    stroke(&mut h, &chest_path());
    let app = h.state();
    let map1 = map_of(app);
    let changed = (0..map0.len()).filter(|&i| map0[i] != map1[i]).count();
    assert!(changed > 100, "the stroke painted {changed} texels");
    let values1 = values_of(&app.doc.lattice);
    let g = &app.doc.lattice.geometry;
    let changed_sites: Vec<usize> = (0..values0.len())
        .filter(|&r| values0[r] != values1[r])
        .collect();
    assert!(!changed_sites.is_empty(), "no site changed");
    let chest = [0.0, 1.28, 0.0];
    for &r in &changed_sites {
        let c = g.grid.site_centre(g.grid.ijk(g.linear(r)));
        let d = ((c[0] - chest[0]).powi(2) + (c[1] - chest[1]).powi(2)).sqrt();
        assert!(d < 0.35, "site {r} at {c:?} changed, {d} from the chest");
    }
    // the incremental update equals a full recompute, bit for bit
    assert_eq!(values_of(&recomputed(app)), values1);
    // the skin drawn with the field's colours (looked at: a lighter band across the chest);
    // the status line's update time varies from run to run, so it reads 0 here
    h.state_mut().panels.last_update_ms = 0.0;
    h.run();
    h.snapshot("atlas_stroke");
    // undo restores the map and the lattice
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    assert_eq!(map_of(h.state()), map0);
    assert_eq!(values_of(&h.state().doc.lattice), values0);
}

#[test]
fn a_project_on_a_generated_atlas_reopens_identical() {
    let mut h = harness_on(|cc| MarrowApp::new(cc, atlas_lattice(), "humanoid".into()));
    h.run_steps(2);
    stroke(
        &mut h,
        &[pos2(600.0, 300.0), pos2(630.0, 300.0), pos2(660.0, 300.0)],
    );
    let dir = tempfile_dir("atlas-project");
    let path = dir.join("painted.marrow");
    h.state_mut().save_to(&path).unwrap();
    let loaded = marrow::document::load(&path).unwrap();
    let app = h.state();
    assert_eq!(
        loaded.lattice.geometry.skin.mesh.atlas,
        app.doc.lattice.geometry.skin.mesh.atlas
    );
    assert_eq!(values_of(&loaded.lattice), values_of(&app.doc.lattice));
    // and it says its texture space was generated
    let json = marrow_io_json(&path);
    assert_eq!(json["texture_space"], "generated atlas");
    assert_eq!(json["version"], 3);
    // headless, the project bakes to the lattice the window has, value for value
    let cli = dir.join("cli.json");
    assert_cmd::Command::cargo_bin("marrow")
        .unwrap()
        .arg("bake")
        .arg(&path)
        .args(["-q", "-o"])
        .arg(&cli)
        .assert()
        .success();
    let window = dir.join("window.json");
    h.state_mut().export_lattice(&window).unwrap();
    common::step_while(&mut h, MarrowApp::exporting_lattice, "the lattice export");
    let values = |p: &std::path::Path| marrow_io::read_json(p).unwrap().channels[0].values.clone();
    let (a, b) = (values(&cli), values(&window));
    assert_eq!(a.len(), b.len());
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    // and it simulates headless (no skeleton: the feet held)
    assert_cmd::Command::cargo_bin("marrow")
        .unwrap()
        .arg("simulate")
        .arg(&path)
        .args([
            "--pin",
            "y<0.05",
            "--seconds",
            "0.05",
            "--sim-resolution",
            "12",
            "-q",
            "-o",
        ])
        .arg(dir.join("motion.npz"))
        .assert()
        .success();
}

fn tempfile_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("marrow-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// project.json of a saved project.
fn marrow_io_json(path: &std::path::Path) -> serde_json::Value {
    let members = marrow_io::read_zip(path).unwrap();
    let (_, bytes) = members
        .iter()
        .find(|m| m.0 == "project.json")
        .expect("project.json");
    serde_json::from_slice(bytes).unwrap()
}

/// The y of each site whose channel-0 value differs between `a` and `b`.
fn changed_ys(lat: &Lattice, a: &[u64], b: &[u64]) -> Vec<f64> {
    let g = &lat.geometry;
    (0..a.len())
        .filter(|&r| a[r] != b[r])
        .map(|r| g.grid.site_centre(g.grid.ijk(g.linear(r)))[1])
        .collect()
}

/// A mesh whose halves y > 0 and y < 0 share their texels opens with the share said in
/// the status line, and a stroke on one half lands on both. "Paint in a generated atlas"
/// carries the paint into an atlas (the lattice keeps its values, within the resampling),
/// after which a stroke lands on its own half only; one undo takes the atlas back off,
/// bit for bit. One with separate halves says nothing.
#[test]
fn overlapping_texture_coordinates_are_reported_and_painted_apart_in_an_atlas() {
    let folded = || {
        let mut m = marrow_lattice::shapes::uv_sphere([0.0; 3], 1.0, 48, 24);
        for t in m.texcoords.as_mut().unwrap() {
            t[0] = 0.5 - (t[0] - 0.5).abs();
        }
        marrow::document::from_mesh(m, None, Some(32))
            .unwrap()
            .lattice
    };
    let mut h = harness_on(move |cc| MarrowApp::new(cc, folded(), "mirrored".into()));
    h.run_steps(2);
    let o = h.state().doc.uv_overlap.expect("reported");
    assert!((o - 0.5).abs() < 0.02, "{o}");
    // painted on its own coordinates, as the user made them
    assert!(h.state().doc.lattice.geometry.skin.mesh.atlas.is_none());
    h.get_by_label_contains("% of the skin's painted texels overlap another part's");
    // the note and its button in the status line (looked at)
    h.snapshot("overlap_offer");
    // a stroke on one half paints its mirror image too
    let path = [pos2(620.0, 300.0), pos2(650.0, 300.0)];
    let v0 = values_of(&h.state().doc.lattice);
    stroke(&mut h, &path);
    let v1 = values_of(&h.state().doc.lattice);
    let ys = changed_ys(&h.state().doc.lattice, &v0, &v1);
    assert!(ys.iter().any(|&y| y > 0.1) && ys.iter().any(|&y| y < -0.1));
    let side = ys.iter().sum::<f64>().signum();
    let map1 = map_of(h.state());
    let undo_before = h.state().history.undo_len();
    // one click: a generated atlas, the paint carried over
    h.get_by_label("Paint in a generated atlas").click();
    h.run();
    let app = h.state();
    let atlas = app
        .doc
        .lattice
        .geometry
        .skin
        .mesh
        .atlas
        .clone()
        .expect("an atlas");
    assert_eq!(app.history.undo_len(), undo_before + 1);
    assert_eq!(
        [
            app.doc.map(0).unwrap().width,
            app.doc.map(0).unwrap().height
        ],
        atlas.size
    );
    let v2 = values_of(&app.doc.lattice);
    let range = 1000f64.ln();
    let worst = v1
        .iter()
        .zip(&v2)
        .map(|(a, b)| (f64::from_bits(*a).ln() - f64::from_bits(*b).ln()).abs() / range)
        .fold(0.0, f64::max);
    assert!(worst < 0.02, "the paint moved: {worst}");
    h.get_by_label_contains("painting in a generated atlas");
    // the same stroke now paints its own half only
    stroke(&mut h, &path);
    let v3 = values_of(&h.state().doc.lattice);
    let ys = changed_ys(&h.state().doc.lattice, &v2, &v3);
    assert!(!ys.is_empty());
    assert!(
        ys.iter().all(|&y| y * side > -0.1),
        "a mirrored site changed"
    );
    // undo the stroke, then the atlas: the mesh's own coordinates and the map as they were
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    assert!(h.state().doc.lattice.geometry.skin.mesh.atlas.is_none());
    assert_eq!(map_of(h.state()), map1);
    assert_eq!(values_of(&h.state().doc.lattice), v1);
    // redo lays the atlas on again
    h.key_press_modifiers(
        egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
        egui::Key::Z,
    );
    h.run();
    assert_eq!(
        h.state().doc.lattice.geometry.skin.mesh.atlas.as_ref(),
        Some(&atlas)
    );
    assert_eq!(values_of(&h.state().doc.lattice), v2);
    let plain = marrow::document::from_mesh(
        marrow_lattice::shapes::uv_sphere([0.0; 3], 1.0, 48, 24),
        None,
        Some(32),
    )
    .unwrap()
    .lattice;
    let h = harness_on(move |cc| MarrowApp::new(cc, plain, "sphere".into()));
    assert_eq!(h.state().doc.uv_overlap, None);
}
