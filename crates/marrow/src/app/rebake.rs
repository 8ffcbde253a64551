//! Rebakes: new lattice settings bake a new geometry on a thread (undoable), and the
//! channels are laid on it when it arrives.

use marrow_lattice::Settings;

use super::MarrowApp;
use crate::background::Poll;
use crate::document::DocumentError;
use crate::history::Action;
use crate::jobs::Rebake;

impl MarrowApp {
    /// Whether a rebake is running (the old lattice stays shown until it is ready).
    pub fn rebaking(&self) -> bool {
        self.jobs.rebake.is_some()
    }

    /// The lattice settings of the document: those of a rebake under way, else the lattice's.
    pub fn document_settings(&self) -> Settings {
        self.jobs
            .rebake
            .as_ref()
            .map_or(self.doc.lattice.geometry.settings, |r| r.settings)
    }

    /// Changes the lattice settings (undoable): rebakes in the background. The history
    /// entry is kept only if the rebake succeeds.
    pub fn change_settings(&mut self, settings: Settings) {
        let before = self.document_settings();
        if settings != before {
            self.cancel_rebake();
            let t = self.history.begin(Action::Settings(before));
            self.start_rebake(settings, Some(t));
        }
    }

    /// Starts rebaking with `settings` (an undo's or redo's rebake: no history entry of its
    /// own).
    pub fn request_rebake(&mut self, settings: Settings) {
        self.cancel_rebake();
        self.start_rebake(settings, None);
    }

    fn start_rebake(&mut self, settings: Settings, t: Option<crate::history::Transaction>) {
        self.panels.pending_settings = settings;
        self.panels.rebake_error = None;
        if settings == self.doc.lattice.geometry.settings {
            if let Some(t) = t {
                self.history.abort(t);
            }
            return;
        }
        let mesh = self.doc.lattice.geometry.skin.mesh.clone();
        self.jobs.rebake = Some(Rebake::start(mesh, settings, t));
    }

    /// Stops the rebake under way, its history entry dropped.
    pub(super) fn cancel_rebake(&mut self) {
        if let Some(r) = self.jobs.rebake.take() {
            if let Some(t) = r.transaction {
                self.history.abort(t);
            }
            self.panels.pending_settings = self.doc.lattice.geometry.settings;
        }
    }

    /// Takes a finished rebake's geometry, if any, and lays the channels on it (as they are
    /// then, so painting during a rebake is kept).
    pub fn poll_rebake(&mut self) {
        // (a lattice export reads the lattice: the new one comes in once it ends, so the
        // two are not in memory together)
        if self.exporting_lattice() {
            return;
        }
        let Some(r) = &mut self.jobs.rebake else {
            return;
        };
        let result = match r.job.poll() {
            Poll::Running => return,
            Poll::Done(g) => g,
            Poll::Lost => Err(DocumentError::Lost("the rebake")),
        };
        let r = self.jobs.rebake.take().expect("polled above");
        match result.and_then(|g| self.doc.relaid(g)) {
            Ok(lat) => {
                if let Some(t) = r.transaction {
                    self.history.commit(t);
                }
                self.doc.set_lattice(lat);
                self.view.follow(&self.doc.lattice);
                self.new_scene();
            }
            Err(e) => {
                // the settings stay as they were: the change leaves the history
                if let Some(t) = r.transaction {
                    self.history.abort(t);
                }
                self.panels.pending_settings = self.doc.lattice.geometry.settings;
                self.panels.rebake_error = Some(e.to_string());
            }
        }
    }
}
