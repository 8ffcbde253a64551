//! CPU-only checks: every WGSL pass parses and validates with naga, and the crate depends on
//! no UI or window crate.

#[test]
fn every_shader_validates_with_naga() {
    let shaders = marrow_viewer::all_shaders();
    assert_eq!(shaders.len(), 4);
    for (name, source) in shaders {
        let module = naga::front::wgsl::parse_str(&source)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {e:?}"));
    }
    // every file in shaders/ is one of them (or the shared prelude)
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shaders");
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(
            name == "common.wgsl" || marrow_viewer::all_shaders().iter().any(|(n, _)| *n == name),
            "{name} is not validated"
        );
    }
}

#[test]
fn viewer_depends_on_no_ui_or_window_crate() {
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "tree",
            "-p",
            "marrow-viewer",
            "-e",
            "normal",
            "--prefix",
            "none",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for line in text.lines() {
        let name = line.split_whitespace().next().unwrap_or("");
        for banned in ["egui", "eframe", "winit", "egui-wgpu", "egui_kittest"] {
            assert_ne!(name, banned, "marrow-viewer depends on {name}");
        }
    }
    assert!(
        text.lines().any(|l| l.starts_with("wgpu ")),
        "wgpu is a dependency"
    );
}
