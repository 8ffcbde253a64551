//! The status bar: the lattice, the last update's time, the history's depth, what lies
//! under the pointer, and what could not be kept (the autosave, the recent files).

use super::Rooms;

/// Lays out the status bar; `readout` is what lies under the pointer.
pub fn show(ui: &mut egui::Ui, r: &mut Rooms, readout: Option<String>) {
    let dropped = match r.history.dropped {
        0 => String::new(),
        n => format!(
            " ({n} oldest dropped to stay within {} steps and {} MiB)",
            crate::history::UNDO_DEPTH,
            r.history.budget >> 20
        ),
    };
    ui.label(format!(
        "{} | last update {:.2} ms | undo: {}{dropped}{}",
        r.doc.lattice.geometry.summary(),
        r.state.last_update_ms,
        r.history.undo_len(),
        readout.map_or(String::new(), |t| format!(" | {t}"))
    ));
    for e in [&r.state.autosave_error, &r.state.recent.error]
        .into_iter()
        .flatten()
    {
        ui.colored_label(egui::Color32::from_rgb(230, 110, 90), e);
    }
    if let Some(o) = r.doc.uv_overlap {
        if r.doc.lattice.geometry.skin.mesh.atlas.is_none() {
            ui.horizontal(|ui| {
                ui.colored_label(
                    egui::Color32::from_rgb(230, 190, 90),
                    format!(
                        "{:.0}% of the skin's painted texels overlap another part's (mirrored or \
                         stacked UVs): a stroke there lands on both",
                        100.0 * o
                    ),
                );
                if ui
                    .button("Paint in a generated atlas")
                    .on_hover_text(
                        "Paint in a texture space Marrow generates without overlaps; every map \
                         is carried into it, and the mesh keeps its own UVs for its textures. \
                         One undo takes it back.",
                    )
                    .clicked()
                {
                    r.requests.push(super::Request::PaintInAtlas);
                }
            });
        } else {
            ui.label(format!(
                "painting in a generated atlas (the mesh's own UVs overlap by {:.0}%)",
                100.0 * o
            ));
        }
    }
    if let Some(note) = r.gpu.as_deref().and_then(|g| g.display_note()) {
        ui.colored_label(egui::Color32::from_rgb(230, 190, 90), note);
    }
}
