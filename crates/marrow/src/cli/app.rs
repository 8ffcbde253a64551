//! The painting application, opened from the command line.

use std::path::PathBuf;

use anyhow::Result;

/// What the window opens with.
pub(crate) struct AppArgs {
    /// A mesh or project (None: the built-in character).
    pub file: Option<PathBuf>,
    /// Open playing.
    pub play: bool,
    /// Save the window here after `frames` frames and quit.
    pub screenshot: Option<PathBuf>,
    /// Frames before the screenshot.
    pub frames: u64,
    /// The window's size, points (None: as the last run left it).
    pub window_size: Option<[f32; 2]>,
    /// The mesh's resolution (None: the suggested one).
    pub resolution: Option<u32>,
}

/// Opens the painting application on a file or the built-in character.
pub(crate) fn run_app(args: AppArgs) -> Result<()> {
    let AppArgs {
        file,
        play,
        screenshot,
        frames,
        window_size,
        resolution,
    } = args;
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size(window_size.unwrap_or([1280.0, 800.0]))
            .with_title("Marrow"),
        depth_buffer: 0,
        // a size asked for is not remembered for the next run
        persist_window: window_size.is_none(),
        ..Default::default()
    };
    eframe::run_native(
        "Marrow",
        options,
        Box::new(move |cc| {
            let mut app = marrow::app::MarrowApp::default_character(cc);
            // the brush, colormap, layout and file-dialog choice of the last run
            if let Some(p) = cc.storage.and_then(|s| s.get_string(marrow::prefs::KEY)) {
                app.apply_preferences(&p);
            }
            // eframe restores the remembered size: a size asked for is set on the first frame
            app.resize_to = window_size;
            app.check_recovery(marrow::autosave::folders());
            if play {
                if file.is_some() {
                    app.play_on_open = true;
                } else {
                    app.play_pause();
                }
            }
            if let Some(path) = screenshot {
                app.screenshot_after(frames, path);
            }
            if let Some(f) = &file {
                // opened in the background: the window shows at once; a file that cannot be
                // opened leaves the default character, with the reason
                app.open_in_background_at(f, resolution);
            }
            Ok(Box::new(app))
        }),
    )
        .map_err(|e| anyhow::anyhow!("the window could not open ({e}); on Linux install libxkbcommon-x11-0, libxcursor1 and libxi6, and run under X11 or Wayland"))
}
