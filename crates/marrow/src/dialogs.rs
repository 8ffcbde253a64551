//! The windows over the main one: the file dialog, the questions before dropping unsaved
//! changes, the offer to recover work, the error message and the shortcut list. Each pushes
//! the user's answer as a request.

use std::path::PathBuf;

use crate::commands::{Command, GESTURES};
use crate::files::{Browser, Choice, NativeDialog};
use crate::panels::Request;

/// A file dialog: the platform's (on its own thread) or the built-in browser.
pub enum FileDialog {
    /// The platform's.
    Native(NativeDialog),
    /// Marrow's own.
    Browser(Browser),
}

/// The dialogs' state.
#[derive(Default)]
pub struct Dialogs {
    /// The file dialog open, if any.
    pub file: Option<FileDialog>,
    /// The last error, shown until dismissed.
    pub error: Option<String>,
    /// A file to open once the user has said what becomes of the unsaved changes.
    pub pending_open: Option<PathBuf>,
    /// A close was requested with unsaved changes: asking.
    pub confirm_close: bool,
    /// The user chose to quit without saving.
    pub allow_close: bool,
    /// Unsaved work a Marrow that did not end normally left: offered at start.
    pub recovery: Option<(PathBuf, std::time::SystemTime)>,
    /// The shortcut list is shown.
    pub show_help: bool,
}

/// Shows the open dialogs; `can_save` says whether the document has a file to save to.
pub fn show(ctx: &egui::Context, d: &mut Dialogs, can_save: bool, requests: &mut Vec<Request>) {
    file_dialog(ctx, d, requests);
    recovery(ctx, d, requests);
    confirm_open(ctx, d, can_save, requests);
    confirm_close(ctx, d, requests);
    if let Some(e) = d.error.clone() {
        egui::Window::new("Could not complete that")
            .collapsible(false)
            .show(ctx, |ui| {
                ui.label(e);
                ui.label("The open document is unchanged.");
                if ui
                    .button("OK")
                    .on_hover_text("Close this message.")
                    .clicked()
                {
                    d.error = None;
                }
            });
    }
    if d.show_help {
        help(ctx, d);
    }
}

fn file_dialog(ctx: &egui::Context, d: &mut Dialogs, requests: &mut Vec<Request>) {
    let (purpose, choice) = match &mut d.file {
        None => return,
        Some(FileDialog::Native(n)) => {
            // the platform dialog runs on its own thread: look again soon
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
            match n.poll() {
                None => (n.purpose, Choice::Open),
                Some(Some(p)) => (n.purpose, Choice::Chosen(p)),
                Some(None) => (n.purpose, Choice::Cancelled),
            }
        }
        Some(FileDialog::Browser(b)) => (b.purpose, b.show(ctx)),
    };
    match choice {
        Choice::Open => {}
        Choice::Cancelled => d.file = None,
        Choice::Chosen(p) => {
            d.file = None;
            requests.push(Request::FileChosen(purpose, p));
        }
    }
}

fn recovery(ctx: &egui::Context, d: &mut Dialogs, requests: &mut Vec<Request>) {
    let Some((_, time)) = &d.recovery else {
        return;
    };
    let minutes = time.elapsed().map_or(0, |t| t.as_secs() / 60);
    egui::Window::new("Recover unsaved work")
        .collapsible(false)
        .show(ctx, |ui| {
            ui.label(format!(
                "Marrow found work that was not saved, autosaved {minutes} min ago by a \
                 session that did not end normally."
            ));
            ui.horizontal(|ui| {
                if ui
                    .button("Recover")
                    .on_hover_text("Open it (unsaved: save it under a name of your choice).")
                    .clicked()
                {
                    requests.push(Request::Recover);
                }
                if ui
                    .button("Discard")
                    .on_hover_text("Delete the autosaved copy.")
                    .clicked()
                {
                    requests.push(Request::DiscardRecovery);
                }
                if ui
                    .button("Not now")
                    .on_hover_text("Keep the copy; Marrow asks again next time.")
                    .clicked()
                {
                    d.recovery = None;
                }
            });
        });
}

fn confirm_open(ctx: &egui::Context, d: &mut Dialogs, can_save: bool, requests: &mut Vec<Request>) {
    let Some(path) = d.pending_open.clone() else {
        return;
    };
    let name = crate::document::file_name(&path, &path.display().to_string());
    egui::Window::new("Open over unsaved changes")
        .collapsible(false)
        .show(ctx, |ui| {
            ui.label(format!(
                "The document has changes that are not saved. Open {name} anyway?"
            ));
            ui.horizontal(|ui| {
                if ui
                    .add_enabled(can_save, egui::Button::new("Save, then open"))
                    .on_hover_text("Save the project where it was saved last, then open.")
                    .on_disabled_hover_text(
                        "The document was never saved: use File > Save as first.",
                    )
                    .clicked()
                {
                    d.pending_open = None;
                    requests.push(Request::SaveThenOpen(path.clone()));
                }
                if ui
                    .button("Open without saving")
                    .on_hover_text("Open the file; the changes since the last save are dropped.")
                    .clicked()
                {
                    d.pending_open = None;
                    requests.push(Request::OpenNow(path.clone()));
                }
                if ui
                    .button("Cancel")
                    .on_hover_text("Keep the document open as it is.")
                    .clicked()
                {
                    d.pending_open = None;
                }
            });
        });
}

fn confirm_close(ctx: &egui::Context, d: &mut Dialogs, requests: &mut Vec<Request>) {
    if !d.confirm_close {
        return;
    }
    egui::Window::new("Unsaved changes")
        .collapsible(false)
        .show(ctx, |ui| {
            ui.label("The document has changes that are not saved.");
            ui.horizontal(|ui| {
                if ui
                    .button("Save")
                    .on_hover_text(
                        "Save the project (asks for a name if it has none), then quit again.",
                    )
                    .clicked()
                {
                    d.confirm_close = false;
                    requests.push(Request::Run(Command::Save));
                }
                if ui
                    .button("Quit without saving")
                    .on_hover_text("Quit; the changes since the last save are lost.")
                    .clicked()
                {
                    requests.push(Request::QuitWithoutSaving);
                }
                if ui.button("Cancel").on_hover_text("Keep working.").clicked() {
                    d.confirm_close = false;
                }
            });
        });
}

fn help(ctx: &egui::Context, d: &mut Dialogs) {
    egui::Window::new("Shortcuts")
        .collapsible(false)
        .show(ctx, |ui| {
            for (k, what) in GESTURES {
                ui.horizontal(|ui| {
                    ui.strong(k);
                    ui.label(what);
                });
            }
            for c in Command::ALL {
                if c.shortcuts().is_empty() {
                    continue;
                }
                ui.horizontal(|ui| {
                    ui.strong(c.shortcut_text(ui.ctx()));
                    ui.label(c.help());
                });
            }
            if ui
                .button("Close")
                .on_hover_text("Close the shortcut list (F1 again also does).")
                .clicked()
            {
                d.show_help = false;
            }
        });
}
