//! The document and its files: opening (in the background), saving, recovering the
//! autosaved copy, exports, imported maps, and the file dialogs' choices.

use std::path::Path;

use super::MarrowApp;
use crate::background::Poll;
use crate::dialogs::FileDialog;
use crate::document::{Document, DocumentError};
use crate::files::Browser;
use crate::files::{NativeDialog, Purpose};
use crate::history::History;
use crate::jobs::Opening;
use crate::panels::side::ChannelEdit;

impl MarrowApp {
    // ---- the document and its file ----

    /// The document as a project.
    pub fn project(&self) -> marrow_io::Project {
        let mut p = self.doc.project();
        p.simulation = Some((self.playback.saved_settings(), self.playback.clip));
        p
    }

    /// Saves the document as a project (atomically).
    pub fn save_to(&mut self, path: &Path) -> Result<(), DocumentError> {
        self.end_stroke();
        self.doc.simulation = Some((self.playback.saved_settings(), self.playback.clip));
        self.doc.save_to(path)?;
        self.history.mark_saved();
        self.jobs.autosave.discard();
        self.panels.recent.add(path);
        Ok(())
    }

    /// Opens a project (.marrow) or a mesh at once; on failure the open document is left
    /// untouched.
    pub fn open_path(&mut self, path: &Path) -> Result<(), DocumentError> {
        let loaded = crate::document::load(path)?;
        self.install_document(path, loaded);
        Ok(())
    }

    /// Opens `path` on a thread (the window keeps drawing, with the old document shown and a
    /// note that blocks editing until the new one is in); an error is shown when it arrives.
    pub fn open_in_background(&mut self, path: &Path) {
        self.start_opening(path, false, None);
    }

    /// [`MarrowApp::open_in_background`], a mesh baked at `resolution` (`marrow MESH
    /// --resolution N`; a project keeps its own).
    pub fn open_in_background_at(&mut self, path: &Path, resolution: Option<u32>) {
        self.start_opening(path, false, resolution);
    }

    fn start_opening(&mut self, path: &Path, recovering: bool, resolution: Option<u32>) {
        let p = path.to_owned();
        self.jobs.opening = Some(Opening {
            path: path.to_owned(),
            recovering,
            job: crate::background::Background::spawn(move |_| {
                crate::document::load_at(&p, resolution)
            }),
        });
    }

    /// Whether a file is being opened in the background.
    pub fn opening(&self) -> bool {
        self.jobs.opening.is_some()
    }

    /// Takes the document being opened when it is ready, and shows that it is under way
    /// meanwhile.
    pub(super) fn poll_opening(&mut self, ctx: &egui::Context) {
        let Some(o) = &mut self.jobs.opening else {
            return;
        };
        let result = match o.job.poll() {
            Poll::Running => {
                busy_note(ctx, "opening", "Opening", &o.path, o.job.seconds());
                return;
            }
            Poll::Done(r) => r,
            Poll::Lost => Err(DocumentError::Lost("opening the file")),
        };
        let o = self.jobs.opening.take().expect("polled above");
        match result {
            Ok(loaded) => {
                self.install_document(&o.path, loaded);
                if o.recovering {
                    // recovered work is unsaved work: it has no file of its own yet
                    self.doc.project_path = None;
                    self.doc.name = "recovered work".into();
                    self.history.mark_unsaved();
                    // its copy goes (it is open now); if it cannot, it is offered again
                    // next time, which the status bar says
                    crate::autosave::remove_lock_of(&o.path);
                    if let Err(e) = std::fs::remove_file(&o.path) {
                        self.panels.autosave_error = Some(format!(
                            "the recovered copy {} could not be deleted ({e}); Marrow will \
                             offer it again",
                            o.path.display()
                        ));
                    }
                }
            }
            Err(e) => {
                self.play_on_open = false;
                self.dialogs.error = Some(e.to_string());
            }
        }
    }

    /// Makes `lattice`, read from `path`, the document.
    fn install_document(&mut self, path: &Path, loaded: crate::document::Loaded) {
        self.panels.recent.add(path);
        self.doc = Document::opened(path, loaded);
        self.playback.adopt(&self.doc);
        self.history = History::new();
        self.tools.state = Default::default();
        self.view.reset(&self.doc.lattice);
        // an opened mesh is seen from the front-right and a little above, framed whole
        let skin = &self.doc.lattice.geometry.skin;
        self.view.camera = marrow_viewer::Camera::framing(
            skin.lo,
            skin.hi,
            marrow_viewer::ViewPreset::ThreeQuarter,
        );
        self.panels.channel_edit = ChannelEdit::of(&self.doc.lattice.channels()[0].channel);
        self.panels.pending_settings = self.doc.lattice.geometry.settings;
        self.jobs.rebake = None;
        // the brush keeps its share of the character's size, whatever the file's units
        self.tools.brush.radius = 0.04 * self.doc.lattice.geometry.skin.diagonal;
        self.new_scene();
        if std::mem::take(&mut self.play_on_open) {
            self.play_pause();
        }
    }

    // ---- maps and exports ----

    /// Starts writing the lattice export the file name's extension names (the writers of
    /// `marrow bake`) on a thread: the window goes on drawing, with a note that holds edits
    /// back until the file is written ([`MarrowApp::poll_export`]). A name no format has is
    /// refused at once.
    pub fn export_lattice(&mut self, path: &Path) -> Result<(), DocumentError> {
        marrow_io::Format::of(path)?;
        let packing = if self.panels.vdb_zip {
            marrow_io::VdbCompression::Zip
        } else {
            marrow_io::VdbCompression::None
        };
        let lattice = std::sync::Arc::clone(&self.doc.lattice);
        let out = path.to_owned();
        let job = crate::background::Background::spawn(move |_| {
            crate::document::export_lattice(&lattice, &out, packing)
        });
        self.jobs.export = Some(crate::jobs::Exporting {
            path: path.to_owned(),
            job,
            waiting: Vec::new(),
            close_after: false,
        });
        Ok(())
    }

    /// Whether a lattice export is being written.
    pub fn exporting_lattice(&self) -> bool {
        self.jobs.export.is_some()
    }

    /// Shows the lattice export under way, and when it ends shows its error, if any, then
    /// does what was asked for meanwhile.
    pub(super) fn poll_export(&mut self, ctx: &egui::Context) {
        let Some(e) = &mut self.jobs.export else {
            return;
        };
        let result = match e.job.poll() {
            Poll::Running => {
                busy_note(ctx, "exporting", "Exporting", &e.path, e.job.seconds());
                return;
            }
            Poll::Done(r) => r,
            Poll::Lost => Err(DocumentError::Lost("the lattice export")),
        };
        let e = self.jobs.export.take().expect("polled above");
        if let Err(err) = result {
            self.dialogs.error = Some(err.to_string());
        }
        for r in e.waiting {
            self.apply(r, ctx);
        }
        if e.close_after {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    /// Writes the current channel's map as a 16-bit grey PNG (atomically).
    pub fn export_map(&self, path: &Path) -> Result<(), DocumentError> {
        self.doc.export_map(self.view.channel, path)
    }

    /// Replaces the current channel's map with an image (undoable where the size matches).
    pub fn import_map(&mut self, path: &Path) -> Result<(), DocumentError> {
        let img = marrow_io::read_map(path)?;
        let channel = self.view.channel;
        self.end_stroke();
        match self.doc.map(channel) {
            Some(m) if m.width == img.width && m.height == img.height => {
                let texels = img.texels;
                let dab = crate::tools::fill(self.doc.lattice_mut(), channel, |i| texels[i]);
                self.record_dab(dab);
            }
            _ => {
                let inverse = self.doc.replace_map(channel, img)?;
                self.history.push(inverse);
                self.select_channel(channel);
            }
        }
        Ok(())
    }

    // ---- files ----

    pub(super) fn save_or_ask(&mut self) {
        match self.doc.project_path.clone() {
            Some(p) => {
                if let Err(e) = self.save_to(&p) {
                    self.dialogs.error = Some(e.to_string());
                }
            }
            None => self.choose_file(Purpose::SaveAs),
        }
    }

    /// Opens a file dialog for `purpose`: the platform's where there is one, else the
    /// built-in browser; it starts in the folder last used, with a name proposed.
    pub fn choose_file(&mut self, purpose: Purpose) {
        let dir = self.last_dir.clone().or_else(|| {
            self.doc
                .project_path
                .as_ref()
                .and_then(|p| p.parent().map(Into::into))
        });
        let stem = Path::new(&self.doc.name)
            .file_stem()
            .map_or("untitled".into(), |s| s.to_string_lossy().replace(' ', "-"));
        let name = match purpose {
            Purpose::Open | Purpose::ImportMap => String::new(),
            Purpose::SaveAs => format!("{stem}.marrow"),
            Purpose::ExportLattice => format!("{stem}.mlat"),
            Purpose::ExportMotion => format!("{stem}-motion.npz"),
            Purpose::ExportMap => {
                let ch = &self.doc.lattice.channels()[self.view.channel].channel;
                format!("{}.png", ch.name)
            }
        };
        self.dialogs.file = Some(if self.panels.native_dialogs {
            FileDialog::Native(NativeDialog::open(purpose, dir, name))
        } else {
            FileDialog::Browser(Browser::new(purpose, dir, name))
        });
    }

    /// The built-in file browser, if it is open (for the tests).
    pub fn browser_mut(&mut self) -> Option<&mut Browser> {
        match &mut self.dialogs.file {
            Some(FileDialog::Browser(b)) => Some(b),
            _ => None,
        }
    }

    /// Does what a file was chosen for.
    pub fn use_file(&mut self, purpose: Purpose, path: &Path) -> Result<(), DocumentError> {
        self.last_dir = path.parent().map(Into::into);
        let path = if purpose.writes() {
            purpose.name_to_write(path.to_path_buf(), 0)
        } else {
            path.to_path_buf()
        };
        match purpose {
            Purpose::Open => {
                self.request_open(&path);
                Ok(())
            }
            Purpose::SaveAs => self.save_to(&path),
            Purpose::ExportLattice => self.export_lattice(&path),
            Purpose::ExportMotion => self.export_motion(&path),
            Purpose::ImportMap => self.import_map(&path),
            Purpose::ExportMap => self.export_map(&path),
        }
    }

    /// Looks in `folders` (in order) for work a Marrow that did not end normally left
    /// unsaved; if there is some, the window offers to recover it.
    pub fn check_recovery(&mut self, folders: impl IntoIterator<Item = std::path::PathBuf>) {
        self.dialogs.recovery = folders
            .into_iter()
            .find_map(|f| crate::autosave::find_orphan(&f));
    }

    /// Opens the work offered for recovery (in the background); it arrives unsaved.
    pub fn recover(&mut self) {
        if let Some((path, _)) = self.dialogs.recovery.take() {
            self.start_opening(&path, true, None);
        }
    }

    /// Opens a file of the recent list (a file gone since is dropped from it, with a message).
    pub fn open_recent(&mut self, path: &Path) {
        if !path.exists() {
            self.panels.recent.remove(path);
            self.dialogs.error = Some(format!(
                "{} no longer exists (moved or deleted); it is removed from the recent files",
                path.display()
            ));
            return;
        }
        self.request_open(path);
    }

    /// Opens `path` as File > Open does: at once, or, with unsaved changes, after asking
    /// whether to save them first (the question shows until answered).
    pub fn request_open(&mut self, path: &Path) {
        if self.is_modified() {
            self.dialogs.pending_open = Some(path.to_owned());
        } else {
            self.open_in_background(path);
        }
    }
}

/// The note over the window while a job on file `path` runs (`doing`: "Opening", say), with
/// the seconds it has taken; it blocks the window's controls, and comes back every 50 ms.
fn busy_note(ctx: &egui::Context, id: &str, doing: &str, path: &Path, secs: f64) {
    let name = crate::document::file_name(path, &path.display().to_string());
    egui::Modal::new(egui::Id::unique(id)).show(ctx, |ui| {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label(format!("{doing} {name} ({secs:.1} s)"));
        });
    });
    ctx.request_repaint_after(std::time::Duration::from_millis(50));
}
