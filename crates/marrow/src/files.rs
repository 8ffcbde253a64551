//! Choosing files: the platform's own file dialog where there is one (through rfd: the XDG
//! desktop portal or zenity on Linux, the system dialogs on Windows and macOS), run on its own
//! thread so the window keeps drawing; else the file browser drawn with egui (`browser.rs`).
//! And the list of recent files.

use std::path::{Path, PathBuf};

use crate::background::{Background, Poll};
pub use crate::browser::{Browser, Choice};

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
    /// Simulate the clip and write the skin's motion (npz, pc2, glb).
    ExportMotion,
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
            Purpose::ExportMotion => "Export motion",
        }
    }

    /// The confirming button's label.
    pub fn verb(self) -> &'static str {
        match self {
            Purpose::Open => "Open",
            Purpose::SaveAs => "Save",
            Purpose::ExportLattice | Purpose::ExportMap | Purpose::ExportMotion => "Export",
            Purpose::ImportMap => "Import",
        }
    }

    /// Whether it writes a file (a name may be new; an existing file is replaced after asking).
    pub fn writes(self) -> bool {
        matches!(
            self,
            Purpose::SaveAs | Purpose::ExportLattice | Purpose::ExportMap | Purpose::ExportMotion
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
            Purpose::ExportMotion => &[
                ("NumPy arrays", &["npz"]),
                ("Point cache", &["pc2"]),
                ("glTF with morph targets", &["glb"]),
            ],
            Purpose::ExportLattice => &[
                ("Marrow binary lattice", &["mlat"]),
                ("JSON", &["json"]),
                ("VTK image data", &["vti"]),
                ("VTK hexahedral mesh", &["vtu"]),
                ("OpenVDB volume", &["vdb"]),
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
    /// Why the list could not be kept, the last time it could not (shown in the status bar).
    pub error: Option<String>,
}

/// The kinds of folder Marrow keeps its own files in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Folder {
    /// Data worth keeping (the autosave copies): `~/.local/share/marrow` on Linux
    /// (`$XDG_DATA_HOME`), `~/Library/Application Support/Marrow` on macOS,
    /// `%LOCALAPPDATA%\Marrow\data` on Windows.
    Data,
    /// State that may be lost (the recent files): `~/.local/state/marrow` on Linux
    /// (`$XDG_STATE_HOME`); the data folder elsewhere (macOS and Windows have no state
    /// folder).
    State,
}

/// One of Marrow's folders, as the platform names it (the `directories` crate), or
/// `$MARROW_CONFIG_DIR` for all of them when that is set (tests, a portable install). None
/// where the platform gives no home folder.
pub fn folder(kind: Folder) -> Option<PathBuf> {
    if let Some(d) = named_folder() {
        return Some(d);
    }
    let p = directories::ProjectDirs::from("", "", "Marrow")?;
    Some(match kind {
        Folder::Data => p.data_local_dir().to_path_buf(),
        Folder::State => p.state_dir().unwrap_or(p.data_local_dir()).to_path_buf(),
    })
}

/// `$MARROW_CONFIG_DIR`, the one folder of every kind when it is set (and not empty).
fn named_folder() -> Option<PathBuf> {
    std::env::var_os("MARROW_CONFIG_DIR")
        .filter(|d| !d.is_empty())
        .map(PathBuf::from)
}

/// Where Marrow kept the recent files and the autosave copies before it used the platform's
/// data and state folders: `$XDG_CONFIG_HOME/marrow` (`~/.config/marrow`; `%APPDATA%\Marrow`
/// on Windows). Read once, to carry the recent list over and to offer copies left there.
pub fn legacy_dir() -> Option<PathBuf> {
    if named_folder().is_some() {
        return None;
    }
    if cfg!(windows) {
        return std::env::var_os("APPDATA").map(|d| PathBuf::from(d).join("Marrow"));
    }
    if let Some(d) = std::env::var_os("XDG_CONFIG_HOME").filter(|d| !d.is_empty()) {
        return Some(PathBuf::from(d).join("marrow"));
    }
    std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config").join("marrow"))
}

/// The recent list's file name.
const RECENT_FILE: &str = "recent-files.txt";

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
            error: None,
        }
    }

    /// The user's list, in the [`Folder::State`] folder; on the first run after an update,
    /// the list an earlier Marrow kept in [`legacy_dir`] (then written to the new place).
    pub fn user() -> Recent {
        folder(Folder::State).map_or_else(Recent::default, |d| {
            Recent::kept(
                d.join(RECENT_FILE),
                legacy_dir().map(|d| d.join(RECENT_FILE)),
            )
        })
    }

    /// The list kept in `store`; where `store` does not exist yet and `old` does, the list in
    /// `old`, written to `store` (the old file stays, for an older Marrow).
    pub fn kept(store: PathBuf, old: Option<PathBuf>) -> Recent {
        match old.filter(|o| !store.exists() && o.exists()) {
            Some(o) => {
                let mut r = Recent::load(o);
                r.store = Some(store);
                r.save();
                r
            }
            None => Recent::load(store),
        }
    }

    /// Puts `path` first (made absolute) and writes the list (atomically; a failure to write
    /// it is kept in `error`, for the status bar, and stops nothing).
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

    fn save(&mut self) {
        let Some(store) = &self.store else {
            return;
        };
        let text: String = self
            .paths
            .iter()
            .map(|p| format!("{}\n", p.display()))
            .collect();
        let result = store
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .map_err(|error| marrow_io::IoError::Write {
                path: store.clone(),
                error,
            })
            .and_then(|()| marrow_io::write_atomic(store, |w| w.write_all(text.as_bytes())));
        self.error = result
            .err()
            .map(|e| format!("the recent files could not be kept: {e}"));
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
    fn marrows_folders_are_the_platforms_unless_one_is_named() {
        // (the only test of this binary that touches these variables)
        let base = std::env::temp_dir().join(format!("marrow-xdg-{}", std::process::id()));
        std::env::remove_var("MARROW_CONFIG_DIR");
        std::env::set_var("XDG_DATA_HOME", base.join("data"));
        std::env::set_var("XDG_STATE_HOME", base.join("state"));
        std::env::set_var("XDG_CONFIG_HOME", base.join("config"));
        if cfg!(target_os = "linux") {
            assert_eq!(folder(Folder::Data), Some(base.join("data/marrow")));
            assert_eq!(folder(Folder::State), Some(base.join("state/marrow")));
            assert_eq!(
                crate::autosave::folder(),
                Some(base.join("data/marrow/autosave"))
            );
            assert_eq!(
                crate::autosave::folders(),
                [
                    base.join("data/marrow/autosave"),
                    base.join("config/marrow/autosave")
                ]
            );
        }
        assert_eq!(legacy_dir(), Some(base.join("config/marrow")));
        std::env::set_var("MARROW_CONFIG_DIR", base.join("mine"));
        assert_eq!(folder(Folder::Data), Some(base.join("mine")));
        assert_eq!(folder(Folder::State), Some(base.join("mine")));
        assert_eq!(legacy_dir(), None, "a named folder is the only one");
        std::env::remove_var("MARROW_CONFIG_DIR");
    }

    #[test]
    fn an_earlier_recent_list_is_carried_over_once() {
        let dir = std::env::temp_dir().join(format!("marrow-recent-old-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let old = dir.join("old.txt");
        std::fs::write(&old, "/a/one.marrow\n/b/two.glb\n").unwrap();
        let store = dir.join("state").join("recent-files.txt");
        let r = Recent::kept(store.clone(), Some(old.clone()));
        let want = vec![PathBuf::from("/a/one.marrow"), PathBuf::from("/b/two.glb")];
        assert_eq!(r.paths, want);
        assert_eq!(r.store.as_ref(), Some(&store));
        assert_eq!(
            Recent::load(store.clone()).paths,
            want,
            "written to the new place"
        );
        // once the new list exists, the old one is not read again
        let mut r = Recent::kept(store.clone(), Some(old.clone()));
        r.clear();
        assert!(Recent::kept(store, Some(old)).paths.is_empty());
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
