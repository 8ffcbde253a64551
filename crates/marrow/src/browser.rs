//! The file browser drawn with egui, where no platform dialog is available.

use std::path::{Path, PathBuf};

use crate::files::Purpose;

/// One row of the browser.
#[derive(Debug, Clone)]
struct Entry {
    name: String,
    dir: bool,
}

/// What the browser's window decided this frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Choice {
    /// Still choosing.
    Open,
    /// This file.
    Chosen(PathBuf),
    /// Closed without a file.
    Cancelled,
}

/// The file browser drawn with egui, where no platform dialog is available: folders and the
/// files of the chosen type, places (home, the document's folder), a name field, and a
/// question before an existing file is replaced.
pub struct Browser {
    /// What the file is for.
    pub purpose: Purpose,
    /// The folder shown.
    pub dir: PathBuf,
    /// The file name field.
    pub name: String,
    /// The file type chosen (an index into the purpose's filters, or past them: all files).
    pub filter: usize,
    /// The path typed in the location field.
    location: String,
    entries: Vec<Entry>,
    error: Option<String>,
    show_hidden: bool,
    /// An existing file to replace, waiting for the user's yes.
    confirm: Option<PathBuf>,
    places: Vec<(String, PathBuf)>,
}

impl Browser {
    /// A browser in `dir` (the current folder when it cannot be read) with `name` proposed.
    pub fn new(purpose: Purpose, dir: Option<PathBuf>, name: String) -> Browser {
        let mut places = Vec::new();
        if let Some(home) = std::env::var_os("HOME").map(PathBuf::from) {
            places.push(("Home".to_string(), home));
        }
        if let Some(d) = &dir {
            places.push(("Document's folder".to_string(), d.clone()));
        }
        if let Ok(cwd) = std::env::current_dir() {
            places.push(("Working folder".to_string(), cwd));
        }
        places.push(("Root".to_string(), PathBuf::from("/")));
        let start = dir
            .filter(|d| d.is_dir())
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_else(|| PathBuf::from("/"));
        let mut b = Browser {
            purpose,
            dir: PathBuf::new(),
            name,
            filter: 0,
            location: String::new(),
            entries: Vec::new(),
            error: None,
            show_hidden: false,
            confirm: None,
            places,
        };
        b.go(start);
        b
    }

    /// Shows folder `dir`.
    pub fn go(&mut self, dir: PathBuf) {
        match read_dir(&dir, self.show_hidden) {
            Ok(entries) => {
                self.entries = entries;
                self.location = dir.display().to_string();
                self.dir = dir;
                self.error = None;
            }
            Err(e) => self.error = Some(format!("cannot open {}: {e}", dir.display())),
        }
    }

    /// The extensions of the file type chosen (empty: all files).
    fn extensions(&self) -> &'static [&'static str] {
        self.purpose.filters().get(self.filter).map_or(&[], |f| f.1)
    }

    fn shown(&self, e: &Entry) -> bool {
        let ext = self.extensions();
        e.dir
            || ext.is_empty()
            || Path::new(&e.name)
                .extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| ext.iter().any(|w| w.eq_ignore_ascii_case(x)))
    }

    /// The path the name field names (relative names are in the folder shown; a writing
    /// purpose adds the type's extension).
    pub fn target(&self) -> Option<PathBuf> {
        let name = self.name.trim();
        if name.is_empty() {
            return None;
        }
        let p = self.dir.join(name);
        if !self.purpose.writes() {
            return Some(p);
        }
        Some(self.purpose.name_to_write(p, self.filter))
    }

    /// Confirms the name field: opens a folder, or chooses the file (asking before an
    /// existing file is replaced).
    pub fn confirm(&mut self) -> Choice {
        let Some(p) = self.target() else {
            return Choice::Open;
        };
        if p.is_dir() {
            self.name.clear();
            self.go(p);
            return Choice::Open;
        }
        if self.purpose.writes() {
            if p.exists() {
                self.confirm = Some(p);
                return Choice::Open;
            }
            if !p.parent().is_some_and(Path::is_dir) {
                self.error = Some(format!("the folder of {} does not exist", p.display()));
                return Choice::Open;
            }
        } else if !p.is_file() {
            self.error = Some(format!("{} does not exist", p.display()));
            return Choice::Open;
        }
        Choice::Chosen(p)
    }

    /// Draws the browser's window; returns what was decided.
    pub fn show(&mut self, ctx: &egui::Context) -> Choice {
        let mut choice = Choice::Open;
        let mut open = true;
        let mut go = None;
        egui::Window::new(self.purpose.title())
            .id(egui::Id::unique("file browser"))
            .collapsible(false)
            .resizable(true)
            .default_size([560.0, 420.0])
            .open(&mut open)
            .show(ctx, |ui| {
                ui.horizontal(|ui| {
                    if ui
                        .button("Up")
                        .on_hover_text("The folder above this one.")
                        .clicked()
                    {
                        go = self.dir.parent().map(Path::to_path_buf);
                    }
                    let r = ui.add(
                        egui::TextEdit::singleline(&mut self.location)
                            .desired_width(f32::INFINITY)
                            .id_salt("file browser location"),
                    );
                    if r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                        go = Some(PathBuf::from(self.location.trim()));
                    }
                    r.on_hover_text("The folder shown; type a path and press Enter to go there.");
                });
                let size = egui::vec2(ui.available_width(), 260.0);
                ui.allocate_ui_with_layout(
                    size,
                    egui::Layout::left_to_right(egui::Align::Min),
                    |ui| {
                        ui.set_min_height(size.y);
                        ui.vertical(|ui| {
                            ui.set_width(130.0);
                            for (n, p) in &self.places {
                                if ui
                                    .selectable_label(self.dir == *p, n)
                                    .on_hover_text(p.display().to_string())
                                    .clicked()
                                {
                                    go = Some(p.clone());
                                }
                            }
                            if ui
                                .checkbox(&mut self.show_hidden, "hidden files")
                                .on_hover_text(
                                    "Show files and folders whose names start with a dot.",
                                )
                                .changed()
                            {
                                go = Some(self.dir.clone());
                            }
                        });
                        egui::Frame::group(ui.style()).show(ui, |ui| {
                            egui::ScrollArea::vertical()
                                .max_height(size.y - 12.0)
                                .auto_shrink([false, false])
                                .show(ui, |ui| {
                                    // one entry per row, each row clickable across the list
                                    let layout = egui::Layout::top_down_justified(egui::Align::Min);
                                    ui.with_layout(layout, |ui| {
                                        let shown: Vec<Entry> = self
                                            .entries
                                            .iter()
                                            .filter(|e| self.shown(e))
                                            .cloned()
                                            .collect();
                                        if shown.is_empty() {
                                            ui.weak("No folders or files of this type here.");
                                        }
                                        for e in &shown {
                                            // folders end in a slash, as in a shell listing
                                            let label = if e.dir {
                                                format!("{}/", e.name)
                                            } else {
                                                e.name.clone()
                                            };
                                            let r = ui.selectable_label(
                                                !e.dir && self.name == e.name,
                                                label,
                                            );
                                            if r.double_clicked() {
                                                if e.dir {
                                                    go = Some(self.dir.join(&e.name));
                                                } else {
                                                    self.name = e.name.clone();
                                                    choice = Choice::Chosen(self.dir.join(&e.name));
                                                }
                                            } else if r.clicked() {
                                                if e.dir {
                                                    go = Some(self.dir.join(&e.name));
                                                } else {
                                                    self.name = e.name.clone();
                                                }
                                            }
                                        }
                                    });
                                });
                        });
                    },
                );
                ui.separator();
                ui.horizontal(|ui| {
                    let label = ui.label("name");
                    let r = ui
                        .add(
                            egui::TextEdit::singleline(&mut self.name)
                                .desired_width(260.0)
                                .id_salt("file browser name"),
                        )
                        .labelled_by(label.id)
                        .on_hover_text("The file's name (or a whole path); Enter confirms.");
                    if r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                        choice = self.confirm();
                    }
                    let filters = self.purpose.filters();
                    let label = |i: usize| {
                        filters.get(i).map_or("All files".to_string(), |(n, e)| {
                            format!("{n} (*.{})", e.join(", *."))
                        })
                    };
                    egui::ComboBox::from_label("type")
                        .selected_text(label(self.filter))
                        .show_ui(ui, |ui| {
                            for i in 0..=filters.len() {
                                ui.selectable_value(&mut self.filter, i, label(i));
                            }
                        })
                        .response
                        .on_hover_text(
                            "Which files the list shows (and the extension a new name gets).",
                        );
                });
                if let Some(e) = &self.error {
                    ui.colored_label(egui::Color32::from_rgb(230, 110, 90), e);
                }
                if let Some(p) = self.confirm.clone() {
                    ui.colored_label(
                        egui::Color32::from_rgb(240, 200, 90),
                        format!("{} exists already. Replace it?", p.display()),
                    );
                    ui.horizontal(|ui| {
                        if ui
                            .button("Replace")
                            .on_hover_text("Write over the existing file.")
                            .clicked()
                        {
                            choice = Choice::Chosen(p);
                            self.confirm = None;
                        }
                        if ui
                            .button("Keep it")
                            .on_hover_text("Leave the existing file; choose another name.")
                            .clicked()
                        {
                            self.confirm = None;
                        }
                    });
                }
                ui.horizontal(|ui| {
                    if ui
                        .button(self.purpose.verb())
                        .on_hover_text("Use the file named above.")
                        .clicked()
                    {
                        choice = self.confirm();
                    }
                    if ui
                        .button("Cancel")
                        .on_hover_text("Close without choosing a file.")
                        .clicked()
                    {
                        choice = Choice::Cancelled;
                    }
                });
            });
        if let Some(d) = go {
            self.go(d);
        }
        if !open {
            return Choice::Cancelled;
        }
        choice
    }
}

/// The folders then the files of `dir`, each sorted by name (case-insensitively).
fn read_dir(dir: &Path, hidden: bool) -> std::io::Result<Vec<Entry>> {
    let mut v: Vec<Entry> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().to_string();
            if !hidden && name.starts_with('.') {
                return None;
            }
            // follows links, so a link to a folder opens like one
            let dir = e.path().is_dir();
            Some(Entry { name, dir })
        })
        .collect();
    v.sort_by(|a, b| {
        b.dir
            .cmp(&a.dir)
            .then_with(|| a.name.to_lowercase().cmp(&b.name.to_lowercase()))
    });
    Ok(v)
}
