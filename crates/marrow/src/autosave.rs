//! Autosave and recovery: while the document has unsaved changes, a copy of it is written
//! every so often (on a thread, atomically) to `<config>/autosave/<pid>-<start>.marrow`. A
//! save, or quitting normally, removes the copy; one left by a Marrow that ended otherwise
//! (a crash, a killed process, a power cut) is offered for recovery at the next start.
//!
//! Which copies are orphans: each running Marrow holds an exclusive lock on its own
//! `<pid>-<start>.lock` for as long as it runs (the operating system lets it go when the
//! process ends, however it ends). A copy whose lock can be taken is an orphan; one whose
//! lock is held belongs to a running Marrow and is left alone. Process ids are not used to
//! decide (off Linux every other process looked dead, and a reused id hid an orphan), except
//! for copies of older versions, named by the process id alone, which have no lock.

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
    /// The lock this instance holds while it runs (and its file).
    lock: Option<(std::fs::File, PathBuf)>,
}

/// The folder of the autosave copies: `autosave` in the platform's data folder
/// ([`crate::files::Folder::Data`]).
pub fn folder() -> Option<PathBuf> {
    crate::files::folder(crate::files::Folder::Data).map(|d| d.join("autosave"))
}

/// The folders to look in for copies a Marrow that did not end normally left: [`folder`],
/// then where earlier versions wrote them ([`crate::files::legacy_dir`]).
pub fn folders() -> Vec<PathBuf> {
    folder()
        .into_iter()
        .chain(crate::files::legacy_dir().map(|d| d.join("autosave")))
        .collect()
}

impl Autosave {
    /// Autosave into `folder` (none: off).
    pub fn new(folder: Option<PathBuf>) -> Autosave {
        let start = SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let stem = format!("{}-{start}", std::process::id());
        // the lock first: a copy is only written where its lock is held
        let lock = folder.as_ref().and_then(|d| {
            std::fs::create_dir_all(d).ok()?;
            let path = d.join(format!("{stem}.lock"));
            let f = std::fs::File::create(&path).ok()?;
            f.try_lock().ok()?;
            Some((f, path))
        });
        Autosave {
            path: folder
                .filter(|_| lock.is_some())
                .map(|d| d.join(format!("{stem}.marrow"))),
            interval: DEFAULT_INTERVAL,
            last: Instant::now(),
            writing: None,
            written_at: None,
            lock,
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

    /// Waits for a copy under way to be written (and collects it).
    pub fn wait(&mut self) {
        if let Some(job) = self.writing.take() {
            if let Some(Ok(())) = job.wait() {
                self.written_at = Some(SystemTime::now());
            }
        }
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

impl Drop for Autosave {
    fn drop(&mut self) {
        // the lock goes with the process anyway; its file goes when no copy needs it
        if let Some((_, lock)) = self.lock.take() {
            if self.path.as_ref().is_none_or(|p| !p.exists()) {
                let _ = std::fs::remove_file(lock);
            }
        }
    }
}

/// Whether a copy with this lock file belongs to a running Marrow: its lock is held.
fn held(lock: &Path) -> bool {
    match std::fs::File::open(lock) {
        Ok(f) => match f.try_lock() {
            Ok(()) => false,
            Err(std::fs::TryLockError::WouldBlock) => true,
            // a file system without locks: count it as running, never delete another's work
            Err(std::fs::TryLockError::Error(_)) => true,
        },
        Err(_) => false,
    }
}

/// Deletes a recovered or discarded copy's lock file (the copy itself is the caller's).
pub fn remove_lock_of(copy: &Path) {
    let _ = std::fs::remove_file(copy.with_extension("lock"));
}

/// Whether process `pid` is running (on Linux; elsewhere only this process is known to be):
/// for copies of older versions, named by the process id alone, which have no lock.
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
            let stem = path
                .file_name()?
                .to_str()?
                .strip_suffix(".marrow")?
                .to_string();
            let running = if let Ok(pid) = stem.parse::<u32>() {
                // an older version's copy: no lock, the process id decides
                alive(pid)
            } else {
                let (pid, start) = stem.split_once('-')?;
                pid.parse::<u32>().ok()?;
                start.parse::<u128>().ok()?;
                held(&path.with_extension("lock"))
            };
            if running {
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
    fn a_copy_is_an_orphan_exactly_when_its_lock_is_free() {
        let dir = std::env::temp_dir().join(format!("marrow-autosave-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        // a running instance (this one): its copy is not an orphan, even to this process
        let a = Autosave::new(Some(dir.clone()));
        let mine = a.path.clone().unwrap();
        std::fs::write(&mine, b"x").unwrap();
        assert_eq!(find_orphan(&dir), None);
        // another instance's copy whose lock is held: not an orphan either
        let other = dir.join("12345-99.marrow");
        std::fs::write(&other, b"x").unwrap();
        let held_lock = std::fs::File::create(dir.join("12345-99.lock")).unwrap();
        held_lock.try_lock().unwrap();
        assert_eq!(find_orphan(&dir), None);
        // its process ends (the lock goes with it): now it is the orphan, whatever its pid
        drop(held_lock);
        assert_eq!(find_orphan(&dir).unwrap().0, other);
        // and this instance's copy becomes one once it has ended without cleaning up
        std::fs::remove_file(&other).unwrap();
        remove_lock_of(&other);
        assert!(!dir.join("12345-99.lock").exists());
        // this instance ends without cleaning up (a crash): the system lets its lock go, and
        // its copy is the orphan
        drop(a);
        assert_eq!(find_orphan(&dir).unwrap().0, mine);
        std::fs::remove_dir_all(&dir).unwrap();
    }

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
