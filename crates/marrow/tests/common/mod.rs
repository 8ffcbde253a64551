//! What the window tests share: a harness on lavapipe with the built-in file browser and
//! a configuration folder of the test process's own.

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
