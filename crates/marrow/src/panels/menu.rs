//! The menu bar: File, Edit, View and Help, their items the commands of `commands.rs`.

use super::{Request, Rooms};
use crate::commands::Command;
use crate::view::Layout;

/// A menu item for `c`, with its label (or `label`), shortcut and tooltip.
fn item(ui: &mut egui::Ui, r: &mut Rooms, c: Command, label: Option<String>, enabled: bool) {
    let text = c.shortcut_text(ui.ctx());
    let button =
        egui::Button::new(label.unwrap_or_else(|| c.label().to_string())).shortcut_text(text);
    if ui
        .add_enabled(enabled, button)
        .on_hover_text(c.help())
        .clicked()
    {
        r.requests.push(Request::Run(c));
    }
}

/// Lays out the menu bar.
pub fn show(ui: &mut egui::Ui, r: &mut Rooms) {
    ui.horizontal(|ui| {
        ui.menu_button("File", |ui| {
            item(ui, r, Command::Open, None, true);
            ui.menu_button("Open recent", |ui| {
                let recent = &r.state.recent.paths;
                if recent.is_empty() {
                    ui.label("No recent files");
                }
                for p in recent {
                    let name = crate::document::file_name(p, &p.display().to_string());
                    if ui
                        .button(name)
                        .on_hover_text(p.display().to_string())
                        .clicked()
                    {
                        r.requests.push(Request::OpenRecent(p.clone()));
                    }
                }
                ui.separator();
                if ui
                    .add_enabled(!recent.is_empty(), egui::Button::new("Clear list"))
                    .on_hover_text("Forget the recent files (the files stay).")
                    .clicked()
                {
                    r.requests.push(Request::ClearRecent);
                }
            });
            item(ui, r, Command::Save, None, true);
            item(ui, r, Command::SaveAs, None, true);
            ui.separator();
            item(ui, r, Command::ImportMap, None, true);
            item(ui, r, Command::ExportMap, None, true);
            item(ui, r, Command::ExportLattice, None, true);
            item(ui, r, Command::ExportMotion, None, true);
            ui.separator();
            ui.checkbox(&mut r.state.native_dialogs, "System file dialogs")
                .on_hover_text("Use the desktop's own file dialog (the XDG portal or zenity on Linux); off: Marrow's built-in browser.");
            ui.checkbox(&mut r.state.vdb_zip, "Zip .vdb exports")
                .on_hover_text("Compress each leaf of an OpenVDB export with zlib, as OpenVDB writes it without Blosc: about a third of the bytes. Off: unpacked, about twice as fast to write.");
        });
        ui.menu_button("Edit", |ui| {
            let h = r.history;
            let undo = h.undo_name().map(|n| format!("Undo {n}"));
            let can_undo = h.undo_len() > 0;
            item(ui, r, Command::Undo, undo, can_undo);
            let redo = h.redo_name().map(|n| format!("Redo {n}"));
            let can_redo = h.can_redo();
            item(ui, r, Command::Redo, redo, can_redo);
        });
        ui.menu_button("View", |ui| {
            for (l, name, tip) in [
                (
                    Layout::Model,
                    "3D view",
                    "The 3D view in the middle; the map in the side panel.",
                ),
                (
                    Layout::Split,
                    "3D view and map",
                    "The 3D view and a large texture-space map side by side.",
                ),
                (Layout::Map, "Map", "A large texture-space map in the middle."),
            ] {
                if ui
                    .radio(r.view.layout == l, name)
                    .on_hover_text(tip)
                    .clicked()
                {
                    r.view.layout = l;
                    ui.close();
                }
            }
            item(ui, r, Command::FrameAll, None, true);
        });
        ui.menu_button("Help", |ui| {
            item(ui, r, Command::ToggleHelp, None, true);
        });
    });
}
