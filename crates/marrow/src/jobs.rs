//! The window's background jobs: a file being opened, a rebake, the autosave.

use std::path::PathBuf;

use marrow_lattice::{Geometry, Settings};

use crate::autosave::Autosave;
use crate::background::Background;
use crate::document::DocumentError;
use crate::history::Transaction;

/// A file being opened on a thread.
pub struct Opening {
    /// The file.
    pub path: PathBuf,
    /// Recovered work (it arrives unsaved, and its copy is deleted once open).
    pub recovering: bool,
    /// The job.
    pub job: Background<Result<crate::document::Loaded, DocumentError>>,
}

/// A rebake of the lattice's geometry on a thread.
pub struct Rebake {
    /// The settings it bakes with.
    pub settings: Settings,
    /// Its history entry, when the user asked for it (an undo's rebake has none): kept when
    /// it succeeds, dropped when it fails or is cancelled.
    pub transaction: Option<Transaction>,
    /// The job.
    pub job: Background<Result<Geometry, DocumentError>>,
}

impl Rebake {
    /// Starts rebaking `mesh` with `settings`.
    pub fn start(
        mesh: marrow_lattice::Mesh,
        settings: Settings,
        transaction: Option<Transaction>,
    ) -> Rebake {
        Rebake {
            settings,
            transaction,
            job: Background::spawn(move |p| {
                Ok(crate::document::for_painting(
                    Geometry::build_with_progress(mesh, settings, &|s| p.step(s))?,
                ))
            }),
        }
    }

    /// The share of the bake done (by steps; the channels' propagation after them is short).
    pub fn fraction(&self) -> f32 {
        let steps = marrow_lattice::BUILD_STEPS;
        let i = steps
            .iter()
            .position(|s| *s == self.job.step())
            .unwrap_or(0);
        (i as f32 + 0.5) / steps.len() as f32
    }

    /// The step it is in.
    pub fn step(&self) -> &str {
        match self.job.step() {
            "" => marrow_lattice::BUILD_STEPS[0],
            s => s,
        }
    }
}

/// The jobs.
pub struct Jobs {
    /// A file being opened.
    pub opening: Option<Opening>,
    /// A rebake under way.
    pub rebake: Option<Rebake>,
    /// Copies of unsaved work, for recovery after a crash.
    pub autosave: Autosave,
    /// A motion export under way: the file it writes, and the job (the frames it wrote).
    pub motion: Option<(PathBuf, Background<Result<usize, String>>)>,
    /// A lattice export under way.
    pub export: Option<Exporting>,
}

/// A lattice export on a thread: it reads the document's lattice in place (a handle on it,
/// never a copy), so what would change the lattice waits for it to end.
pub struct Exporting {
    /// The file it writes.
    pub path: PathBuf,
    /// The job.
    pub job: Background<Result<(), DocumentError>>,
    /// What the window was asked to do meanwhile, in order: done when the export ends.
    pub waiting: Vec<crate::panels::Request>,
    /// The window was asked to close meanwhile: it is asked again when the export ends.
    pub close_after: bool,
}
