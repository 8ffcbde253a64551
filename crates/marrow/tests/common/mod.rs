//! What the window tests share: a harness on lavapipe with the built-in file browser and
//! a configuration folder of the test process's own, a stroke, the first channel's map.
// each test file uses a part of it
#![allow(dead_code)]

use egui_kittest::Harness;
use marrow::app::MarrowApp;

/// A 1280 x 800 harness on the app `app` makes.
pub fn harness_on(
    app: impl FnOnce(&mut eframe::CreationContext<'_>) -> MarrowApp + 'static,
) -> Harness<'static, MarrowApp> {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let d = std::env::temp_dir().join("marrow-xdg");
        let _ = std::fs::create_dir_all(&d);
        std::env::set_var("XDG_RUNTIME_DIR", d);
    }
    // the tests use the built-in file browser, and keep their recent files to themselves
    std::env::set_var("MARROW_FILE_DIALOG", "builtin");
    std::env::set_var(
        "MARROW_CONFIG_DIR",
        std::env::temp_dir().join(format!("marrow-config-{}", std::process::id())),
    );
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(|cc| {
            let mut a = app(cc);
            // kittest clears to transparent where the window clears to the panels' colour
            a.paint_background = true;
            a
        })
}

/// Steps the app while `busy` holds (a background task), a minute at most.
pub fn step_while(h: &mut Harness<'static, MarrowApp>, busy: fn(&MarrowApp) -> bool, what: &str) {
    let t = std::time::Instant::now();
    while busy(h.state()) {
        assert!(t.elapsed().as_secs() < 60, "{what} did not finish");
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.step();
    }
}

/// A left-button stroke through `path` (screen points), one frame per point.
pub fn stroke(h: &mut Harness<'static, MarrowApp>, path: &[egui::Pos2]) {
    h.hover_at(path[0]);
    h.run();
    h.drag_at(path[0]);
    h.run();
    for p in &path[1..] {
        h.hover_at(*p);
        h.run();
    }
    h.drop_at(*path.last().unwrap());
    h.run();
}

/// The texels of channel 0's image map.
pub fn map_of(app: &MarrowApp) -> Vec<f32> {
    match app.doc.lattice.source(0).unwrap() {
        marrow_lattice::MapSource::Image(m) => m.texels.clone(),
        _ => panic!("the default channel has an image map"),
    }
}

/// Channel 0's value at every site, as bits (what equality of two lattices compares).
pub fn values_of(lat: &marrow_lattice::Lattice) -> Vec<u64> {
    (0..lat.geometry.site_count())
        .map(|r| lat.value(0, r).to_bits())
        .collect()
}

/// A stroke across the chest of the generated humanoid: the middle of the 3D view, a
/// little above its centre, eight points to the right.
pub fn chest_path() -> Vec<egui::Pos2> {
    (0..8)
        .map(|i| egui::pos2(600.0 + 8.0 * i as f32, 280.0))
        .collect()
}
