//! Vertex colours as paint: a mesh with COLOR_0 starts a channel from them in the window
//! (Channels > Add from COLOR_0), equal to what `marrow bake --map NAME=@COLOR_0` bakes.

use assert_cmd::Command;
use egui_kittest::kittest::Queryable;
use marrow::app::{ChannelEdit, MarrowApp};

mod common;
use common::{harness_on, step_while};

/// A sphere without texture coordinates whose COLOR_0 runs from 0 at z = -1 to 1 at
/// z = 1 (red; green, blue and alpha constant), as a .glb.
fn coloured_sphere_glb() -> Vec<u8> {
    let m = marrow_lattice::shapes::uv_sphere([0.0; 3], 1.0, 32, 16);
    let mut bin = Vec::new();
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in &m.positions {
        for a in 0..3 {
            let x = p[a] as f32;
            lo[a] = lo[a].min(x);
            hi[a] = hi[a].max(x);
            bin.extend(x.to_le_bytes());
        }
    }
    let colours_at = bin.len();
    for p in &m.positions {
        for c in [(p[2] as f32 + 1.0) / 2.0, 0.5, 0.5, 1.0] {
            bin.extend(c.to_le_bytes());
        }
    }
    let indices_at = bin.len();
    for i in m.triangles.iter().flatten() {
        bin.extend(i.to_le_bytes());
    }
    let (nv, ni) = (m.positions.len(), 3 * m.triangles.len());
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"COLOR_0":1}},"indices":2}}]}}],
        "buffers":[{{"byteLength":{len}}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{colours_at}}},
          {{"buffer":0,"byteOffset":{colours_at},"byteLength":{cl}}},
          {{"buffer":0,"byteOffset":{indices_at},"byteLength":{il}}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":{nv},"type":"VEC3","min":{lo:?},"max":{hi:?}}},
          {{"bufferView":1,"componentType":5126,"count":{nv},"type":"VEC4"}},
          {{"bufferView":2,"componentType":5125,"count":{ni},"type":"SCALAR"}}]}}"#,
        len = bin.len(),
        cl = indices_at - colours_at,
        il = bin.len() - indices_at,
    );
    marrow_testing::glb(&json, &bin)
}

fn colour_values(path: &std::path::Path) -> Vec<f64> {
    let arrays = marrow_io::read_json(path).unwrap();
    let c = arrays
        .channels
        .iter()
        .find(|c| c.channel.name == "colour")
        .expect("the colour channel");
    c.values.clone()
}

#[test]
fn a_colour_channel_in_the_window_equals_the_headless_colour_bake() {
    let d = std::env::temp_dir().join(format!("marrow-colours-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let mesh = d.join("coloured.glb");
    std::fs::write(&mesh, coloured_sphere_glb()).unwrap();
    // headless
    let cli = d.join("cli.json");
    Command::cargo_bin("marrow")
        .unwrap()
        .arg("bake")
        .arg(&mesh)
        .args(["-r", "24", "--channel", "colour:kPa:10:1:1000:log"])
        .args(["--map", "colour=@COLOR_0", "-q", "-o"])
        .arg(&cli)
        .assert()
        .success();
    // the window, opened on the mesh at the same resolution
    let loaded = marrow::document::load_at(&mesh, Some(24)).unwrap();
    let mut h = harness_on(move |cc| MarrowApp::new(cc, loaded.lattice, "coloured".into()));
    h.run_steps(2);
    h.state_mut().panels.channel_edit = ChannelEdit {
        name: "colour".into(),
        unit: "kPa".into(),
        min: 1.0,
        max: 1000.0,
        default: 10.0,
        log: true,
    };
    h.run();
    let undo0 = h.state().history.undo_len();
    h.get_by_label("Add from COLOR_0").click();
    h.run();
    assert_eq!(h.state().panels.channel_error, None);
    assert_eq!(h.state().doc.lattice.channels().len(), 2);
    assert_eq!(h.state().history.undo_len(), undo0 + 1);
    let window = d.join("window.json");
    h.state_mut().export_lattice(&window).unwrap();
    step_while(&mut h, MarrowApp::exporting_lattice, "the lattice export");
    let (a, b) = (colour_values(&cli), colour_values(&window));
    assert_eq!(a.len(), b.len());
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    // the colours are not constant: the channel holds what they say
    let (lo, hi) = a
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
    assert!(hi > 10.0 * lo, "{lo} to {hi}");
    // undo removes it
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    assert_eq!(h.state().doc.lattice.channels().len(), 1);
    std::fs::remove_dir_all(&d).unwrap();
}
