//! Autosave and recovery: while the document has unsaved changes, a copy of it is written
//! every so often (on a thread, atomically) to `<config>/autosave/<process id>.marrow`. A
//! save, or quitting normally, removes the copy; one left by a Marrow that ended otherwise
//! (a crash, a killed process, a power cut) is offered for recovery at the next start.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use crate::background::{Background, Poll};
use crate::document::DocumentError;

/// How often unsaved work is copied by default.
pub const DEFAULT_INTERVAL: Duration = Duration::from_secs(120);

/// The autosave state of one running app.
#[derive(Debug)]
pub struct Autosave {
    /// Where this process's copy goes (none: no autosave).
    pub path: Option<PathBuf>,
    /// How long unsaved changes wait before they are copied.
    pub interval: Duration,
    /// When the copy was last written (or the app started).
    last: Instant,
    /// A write under way: its result arrives here.
    writing: Option<Background<Result<(), DocumentError>>>,
    /// When the last copy was completed (wall clock), for the status bar.
    pub written_at: Option<SystemTime>,
}

/// The folder of the autosave copies.
pub fn folder() -> Option<PathBuf> {
    crate::files::config_dir().map(|d| d.join("autosave"))
}

impl Autosave {
    /// Autosave into `folder` (none: off).
    pub fn new(folder: Option<PathBuf>) -> Autosave {
        Autosave {
            path: folder.map(|d| d.join(format!("{}.marrow", std::process::id()))),
            interval: DEFAULT_INTERVAL,
            last: Instant::now(),
            writing: None,
            written_at: None,
        }
    }

    /// Collects a finished copy; returns its error, if it failed.
    pub fn poll(&mut self) -> Option<String> {
        let job = self.writing.as_mut()?;
        let result = match job.poll() {
            Poll::Running => return None,
            Poll::Done(r) => r,
            Poll::Lost => Err(DocumentError::Lost("the autosave")),
        };
        self.writing = None;
        match result {
            Ok(()) => {
                self.written_at = Some(SystemTime::now());
                None
            }
            Err(e) => Some(format!("autosave failed: {e}")),
        }
    }

    pub fn due(&mut self, modified: bool) -> bool {
        if !modified {
            self.last = Instant::now();
            return false;
        }
        self.path.is_some() && self.writing.is_none() && self.last.elapsed() >= self.interval
    }

    /// Writes `project` on a thread (atomically: a crash mid-write leaves the last copy).
    pub fn start(&mut self, project: marrow_io::Project) {
        let Some(path) = self.path.clone() else {
            return;
        };
        self.last = Instant::now();
        self.writing = Some(Background::spawn(move |_| {
            if let Some(d) = path.parent() {
                std::fs::create_dir_all(d).map_err(|error| marrow_io::IoError::Write {
                    path: d.to_owned(),
                    error,
                })?;
            }
            Ok(marrow_io::save_project(&path, &project)?)
        }));
    }

    /// Removes this process's copy (after a save, or when quitting normally).
    pub fn discard(&mut self) {
        // a write under way finishes first, so it cannot bring the copy back
        if let Some(job) = self.writing.take() {
            let _ = job.wait();
        }
        if let Some(p) = &self.path {
            let _ = std::fs::remove_file(p);
        }
        self.written_at = None;
        self.last = Instant::now();
    }
}

/// Whether process `pid` is running (on Linux; elsewhere only this process is known to be).
fn alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    cfg!(target_os = "linux") && Path::new(&format!("/proc/{pid}")).exists()
}

/// The newest copy in `folder` left by a Marrow that is not running, with its time.
pub fn find_orphan(folder: &Path) -> Option<(PathBuf, SystemTime)> {
    std::fs::read_dir(folder)
        .ok()?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let path = e.path();
            let pid: u32 = path
                .file_name()?
                .to_str()?
                .strip_suffix(".marrow")?
                .parse()
                .ok()?;
            if alive(pid) {
                return None;
            }
            let time = e.metadata().ok()?.modified().ok()?;
            Some((path, time))
        })
        .max_by_key(|(_, t)| *t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn copies_of_ended_processes_are_found_and_running_ones_are_not() {
        let dir = std::env::temp_dir().join(format!("marrow-autosave-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // this process's own copy is not an orphan; one of a pid that cannot exist is
        std::fs::write(dir.join(format!("{}.marrow", std::process::id())), b"x").unwrap();
        std::fs::write(dir.join("not-a-pid.marrow"), b"x").unwrap();
        assert_eq!(find_orphan(&dir), None);
        std::fs::write(dir.join("4294967295.marrow"), b"x").unwrap();
        let (p, _) = find_orphan(&dir).unwrap();
        assert!(p.ends_with("4294967295.marrow"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
