//! The status bar: the lattice, the last update's time, the history's depth, what lies
//! under the pointer, and the autosave's error.

use super::Rooms;

/// Lays out the status bar; `readout` is what lies under the pointer.
pub fn show(ui: &mut egui::Ui, r: &mut Rooms, readout: Option<String>) {
    ui.label(format!(
        "{} | last update {:.2} ms | undo: {}{}",
        r.doc.lattice.geometry.summary(),
        r.state.last_update_ms,
        r.history.undo_len(),
        readout.map_or(String::new(), |t| format!(" | {t}"))
    ));
    if let Some(e) = &r.state.autosave_error {
        ui.colored_label(egui::Color32::from_rgb(230, 110, 90), e);
    }
}
