//! The painting application, opened from the command line.

use std::path::PathBuf;

use anyhow::Result;

/// Opens the painting application on `file` (a mesh) or the built-in character.
pub(crate) fn run_app(file: Option<PathBuf>) -> Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1280.0, 800.0])
            .with_title("Marrow"),
        depth_buffer: 32,
        ..Default::default()
    };
    eframe::run_native(
        "Marrow",
        options,
        Box::new(move |cc| {
            let mut app = marrow::app::MarrowApp::default_character(cc);
            app.check_recovery(marrow::autosave::folder());
            if let Some(f) = &file {
                // opened in the background: the window shows at once; a file that cannot be
                // opened leaves the default character, with the reason
                app.open_in_background(f);
            }
            Ok(Box::new(app))
        }),
    )
        .map_err(|e| anyhow::anyhow!("the window could not open ({e}); on Linux install libxkbcommon-x11-0, libxcursor1 and libxi6, and run under X11 or Wayland"))
}
