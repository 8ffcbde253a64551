//! CPU-only checks: every WGSL pass parses and validates with naga, and the crate depends on
//! no UI or window crate.

#[test]
fn every_shader_validates_with_naga() {
    let shaders = marrow_viewer::all_shaders();
    assert_eq!(shaders.len(), 6);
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
    let deps = marrow_testing::normal_dependencies("marrow-viewer");
    for banned in ["egui", "eframe", "winit", "egui-wgpu", "egui_kittest"] {
        assert!(
            !deps.iter().any(|d| d == banned),
            "marrow-viewer depends on {banned}"
        );
    }
    assert!(deps.iter().any(|d| d == "wgpu"), "wgpu is a dependency");
}
