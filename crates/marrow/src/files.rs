//! Choosing files: the platform's own file dialog where there is one (through rfd: the XDG
//! desktop portal or zenity on Linux, the system dialogs on Windows and macOS), run on its own
//! thread so the window keeps drawing; else a file browser drawn with egui. And the list of
//! recent files.

use std::path::{Path, PathBuf};

use crate::background::{Background, Poll};

/// What a file is chosen for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    /// Open a project or a mesh.
    Open,
    /// Save the project under a new name.
    SaveAs,
    /// Write the lattice (JSON, binary, VTK, npz).
    ExportLattice,
    /// Read an image into the channel's map.
    ImportMap,
    /// Write the channel's map as an image.
    ExportMap,
}

impl Purpose {
    /// The dialog's title.
    pub fn title(self) -> &'static str {
        match self {
            Purpose::Open => "Open a project or mesh",
            Purpose::SaveAs => "Save project as",
            Purpose::ExportLattice => "Export lattice",
            Purpose::ImportMap => "Import map",
            Purpose::ExportMap => "Export map",
        }
    }

    /// The confirming button's label.
    pub fn verb(self) -> &'static str {
        match self {
            Purpose::Open => "Open",
            Purpose::SaveAs => "Save",
            Purpose::ExportLattice | Purpose::ExportMap => "Export",
            Purpose::ImportMap => "Import",
        }
    }

    /// Whether it writes a file (a name may be new; an existing file is replaced after asking).
    pub fn writes(self) -> bool {
        matches!(
            self,
            Purpose::SaveAs | Purpose::ExportLattice | Purpose::ExportMap
        )
    }

    /// The file types offered, first the default: (name, extensions).
    pub fn filters(self) -> &'static [(&'static str, &'static [&'static str])] {
        match self {
            Purpose::Open => &[
                ("Projects and meshes", &["marrow", "glb", "gltf", "obj"]),
                ("Marrow projects", &["marrow"]),
                ("Meshes", &["glb", "gltf", "obj"]),
            ],
            Purpose::SaveAs => &[("Marrow projects", &["marrow"])],
            Purpose::ExportLattice => &[
                ("Marrow binary lattice", &["mlat"]),
                ("JSON", &["json"]),
                ("VTK image data", &["vti"]),
                ("NumPy arrays", &["npz"]),
            ],
            Purpose::ImportMap => &[("Images", &["png", "exr"])],
            Purpose::ExportMap => &[("16-bit PNG", &["png"])],
        }
    }

    /// The name a file written for this purpose gets: `path` as it is where its extension is
    /// one of the purpose's types (it names the format), else with the first extension of
    /// file type `filter` added (none past the types: all files).
    pub fn name_to_write(self, path: PathBuf, filter: usize) -> PathBuf {
        let known = self.filters().iter().any(|(_, ext)| {
            path.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| ext.iter().any(|x| x.eq_ignore_ascii_case(e)))
        });
        if known {
            path
        } else {
            with_extension(path, self.filters().get(filter).map_or(&[], |f| f.1))
        }
    }
}

/// `name` with the filter's first extension added where it has none of the filter's.
pub fn with_extension(path: PathBuf, extensions: &[&str]) -> PathBuf {
    let has = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| extensions.iter().any(|x| x.eq_ignore_ascii_case(e)));
    if has || extensions.is_empty() {
        path
    } else {
        let mut s = path.into_os_string();
        s.push(".");
        s.push(extensions[0]);
        PathBuf::from(s)
    }
}

/// Whether the platform's own file dialog can be shown. `MARROW_FILE_DIALOG=native` or
/// `builtin` decides; otherwise on Linux it needs a session bus with the desktop portal
/// installed, or zenity on the PATH (rfd falls back to zenity where the portal fails).
pub fn native_available() -> bool {
    match std::env::var("MARROW_FILE_DIALOG").as_deref() {
        Ok("native") => return true,
        Ok("builtin") => return false,
        _ => {}
    }
    if !cfg!(target_os = "linux") {
        return true;
    }
    let on_path = |name: &str| {
        std::env::var_os("PATH")
            .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(name).is_file()))
    };
    let bus = std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some()
        || std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| Path::new(&d).join("bus").exists());
    let portal = [
        "/usr/share/dbus-1/services/org.freedesktop.portal.Desktop.service",
        "/usr/local/share/dbus-1/services/org.freedesktop.portal.Desktop.service",
    ]
    .iter()
    .any(|p| Path::new(p).exists());
    (bus && portal) || on_path("zenity")
}

/// A platform file dialog open on its own thread.
pub struct NativeDialog {
    /// What the file is for.
    pub purpose: Purpose,
    job: Background<Option<PathBuf>>,
}

impl NativeDialog {
    /// Shows the dialog, starting in `dir` with `name` proposed.
    pub fn open(purpose: Purpose, dir: Option<PathBuf>, name: String) -> NativeDialog {
        let job = Background::spawn(move |_| {
            let mut d = rfd::FileDialog::new().set_title(purpose.title());
            for (n, ext) in purpose.filters() {
                d = d.add_filter(*n, ext);
            }
            if let Some(dir) = dir {
                d = d.set_directory(dir);
            }
            if purpose.writes() {
                d.set_file_name(name).save_file()
            } else {
                d.pick_file()
            }
        });
        NativeDialog { purpose, job }
    }

    /// `None` while the dialog is open; then the path chosen, or `Some(None)` if cancelled.
    pub fn poll(&mut self) -> Option<Option<PathBuf>> {
        match self.job.poll() {
            Poll::Running => None,
            Poll::Done(p) => Some(p),
            Poll::Lost => Some(None),
        }
    }
}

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

/// How many recent files are kept.
pub const RECENT_MAX: usize = 10;

/// The recently opened and saved files, newest first, kept in a text file (one path per line)
/// in the user's configuration folder.
#[derive(Debug, Clone, Default)]
pub struct Recent {
    /// Where the list is kept (none: not kept).
    pub store: Option<PathBuf>,
    /// The paths, newest first.
    pub paths: Vec<PathBuf>,
}

/// Marrow's configuration folder: `$MARROW_CONFIG_DIR`, else `$XDG_CONFIG_HOME/marrow`, else
/// `~/.config/marrow` (`%APPDATA%\Marrow` on Windows).
pub fn config_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("MARROW_CONFIG_DIR") {
        return Some(PathBuf::from(d));
    }
    if cfg!(windows) {
        return std::env::var_os("APPDATA").map(|d| PathBuf::from(d).join("Marrow"));
    }
    if let Some(d) = std::env::var_os("XDG_CONFIG_HOME").filter(|d| !d.is_empty()) {
        return Some(PathBuf::from(d).join("marrow"));
    }
    std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config").join("marrow"))
}

impl Recent {
    /// The list kept in `store` (empty when the file is missing or unreadable).
    pub fn load(store: PathBuf) -> Recent {
        let paths = std::fs::read_to_string(&store)
            .map(|s| {
                s.lines()
                    .filter(|l| !l.trim().is_empty())
                    .map(PathBuf::from)
                    .take(RECENT_MAX)
                    .collect()
            })
            .unwrap_or_default();
        Recent {
            store: Some(store),
            paths,
        }
    }

    /// The user's list, in [`config_dir`].
    pub fn user() -> Recent {
        config_dir().map_or_else(Recent::default, |d| {
            Recent::load(d.join("recent-files.txt"))
        })
    }

    /// Puts `path` first (made absolute) and writes the list (atomically; a failure to write
    /// it is not the user's problem and is ignored).
    pub fn add(&mut self, path: &Path) {
        let p = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
        self.paths.retain(|q| *q != p);
        self.paths.insert(0, p);
        self.paths.truncate(RECENT_MAX);
        self.save();
    }

    /// Drops `path` from the list.
    pub fn remove(&mut self, path: &Path) {
        self.paths.retain(|q| q != path);
        self.save();
    }

    /// Empties the list.
    pub fn clear(&mut self) {
        self.paths.clear();
        self.save();
    }

    fn save(&self) {
        let Some(store) = &self.store else {
            return;
        };
        if let Some(d) = store.parent() {
            let _ = std::fs::create_dir_all(d);
        }
        let text: String = self
            .paths
            .iter()
            .map(|p| format!("{}\n", p.display()))
            .collect();
        let _ = marrow_io::write_atomic(store, |w| w.write_all(text.as_bytes()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extensions_are_added_only_where_missing() {
        let e = &["marrow"][..];
        assert_eq!(with_extension("a/b".into(), e), PathBuf::from("a/b.marrow"));
        assert_eq!(
            with_extension("a/b.MARROW".into(), e),
            PathBuf::from("a/b.MARROW")
        );
        assert_eq!(
            with_extension("a/b.v2".into(), e),
            PathBuf::from("a/b.v2.marrow")
        );
        assert_eq!(with_extension("a/b".into(), &[]), PathBuf::from("a/b"));
    }

    #[test]
    fn recent_files_are_kept_newest_first_without_repeats() {
        let dir = std::env::temp_dir().join(format!("marrow-recent-{}", std::process::id()));
        let store = dir.join("sub").join("recent-files.txt");
        let mut r = Recent::load(store.clone());
        assert!(r.paths.is_empty());
        for i in 0..12 {
            r.add(&dir.join(format!("f{i}.marrow")));
        }
        r.add(&dir.join("f5.marrow"));
        let back = Recent::load(store.clone());
        assert_eq!(back.paths.len(), RECENT_MAX);
        assert_eq!(back.paths[0], dir.join("f5.marrow"));
        assert_eq!(back.paths[1], dir.join("f11.marrow"));
        assert_eq!(
            back.paths
                .iter()
                .filter(|p| p.ends_with("f5.marrow"))
                .count(),
            1
        );
        r.remove(&dir.join("f11.marrow"));
        assert_eq!(Recent::load(store.clone()).paths[1], dir.join("f10.marrow"));
        r.clear();
        assert!(Recent::load(store).paths.is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
