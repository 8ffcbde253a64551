//! Atomic writing: every file Marrow writes goes through here, so a failed or interrupted
//! write leaves no partial file and an existing file untouched.

use std::ffi::c_char;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicPtr, Ordering};

use crate::error::{IoError, Result};

/// The temporary file being written now (a leaked C string, null when none), for a signal
/// handler to delete: `unlink` of a path read from an atomic is async-signal-safe, where
/// anything that locks or allocates is not.
static IN_FLIGHT: AtomicPtr<c_char> = AtomicPtr::new(std::ptr::null_mut());

/// The temporary file being written now, as a NUL-terminated path (null when none). A
/// SIGINT or SIGTERM handler unlinks it, so an interrupted export leaves nothing behind
/// (the `marrow` binary installs one).
pub fn in_flight_temp() -> *const c_char {
    IN_FLIGHT.load(Ordering::SeqCst)
}

/// Marks `tmp` as the file being written (None: no longer). The marks are never freed (a
/// handler may hold one at any moment, and freeing would need unsafe code): a path's bytes
/// an export, nothing beside what the export writes.
fn mark_in_flight(tmp: Option<&Path>) {
    let new = tmp
        .and_then(|t| std::ffi::CString::new(t.as_os_str().as_encoded_bytes()).ok())
        .map_or(std::ptr::null_mut(), |c| c.into_raw());
    IN_FLIGHT.store(new, Ordering::SeqCst);
}

/// The buffer in front of an atomic write's file: small pieces (headers, text) gather in
/// it, and any write at least this long goes to the file directly.
pub(crate) const BUFFER: usize = 64 << 10;

/// Writes `path` atomically: into a temporary file beside it, then renamed over it, so a
/// failure leaves no partial file and an existing file untouched.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut (dyn Write + Send)) -> std::io::Result<()>,
) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // the temporary name stays within the 255 bytes file systems allow, however long the
    // output's own name (legal up to 255 itself)
    let mut short = String::new();
    for c in name.chars() {
        if short.len() + c.len_utf8() > 200 {
            break;
        }
        short.push(c);
    }
    let tmp: PathBuf = dir.join(format!(".{short}.{}.tmp", std::process::id()));
    let werr = |error| IoError::Write {
        path: path.to_owned(),
        error,
    };
    mark_in_flight(Some(&tmp));
    // from here on, an error or a panic (a bug in a writer) leaves no temporary file
    let mut temp = Temp {
        path: &tmp,
        armed: true,
    };
    let result = (|| {
        // past the page cache where the file system allows it (see `direct`)
        match crate::direct::DirectFile::create(&tmp) {
            Ok(mut d) => {
                write(&mut d)?;
                return d.finish();
            }
            Err(e) if crate::direct::refused(&e) => {}
            Err(e) => return Err(e),
        }
        // where no file opens for direct I/O: through the page cache, its writeback
        // started as the file grows
        let f = std::fs::File::create(&tmp)?;
        // a buffer smaller than the exports' chunks (128 KiB and up), so those go to the
        // file directly: one of 1 MiB took a copy of every chunk first
        let mut b = BufWriter::with_capacity(BUFFER, EarlySync::new(f)?);
        write(&mut b)?;
        b.flush()?;
        b.into_inner().map_err(|e| e.into_error())?.finish()?;
        Ok(())
    })();
    result.map_err(werr)?;
    // the file being replaced, held open across the rename (on Unix a name can be given to
    // another file while its own is open) and closed on a thread of its own: the file
    // system frees its blocks when it is closed, 23-25 ms for 85 MB here, and the rename
    // itself then returns at once. Only a regular file: opening a named pipe to read
    // would wait for a writer, and a link's target is not what the rename frees
    #[cfg(unix)]
    let replaced = std::fs::symlink_metadata(path)
        .is_ok_and(|m| m.is_file())
        .then(|| std::fs::File::open(path).ok())
        .flatten();
    let renamed = std::fs::rename(&tmp, path);
    #[cfg(unix)]
    if let Some(f) = replaced {
        let _ = std::thread::Builder::new()
            .name("marrow-close-replaced".into())
            .spawn(move || drop(f));
    }
    renamed.map_err(werr)?;
    temp.armed = false;
    mark_in_flight(None);
    Ok(())
}

/// An atomic write's temporary file: removed when dropped armed (the write failed or
/// panicked), and no longer marked for the signal handler.
struct Temp<'a> {
    path: &'a Path,
    armed: bool,
}

impl Drop for Temp<'_> {
    fn drop(&mut self) {
        if self.armed {
            mark_in_flight(None);
            let _ = std::fs::remove_file(self.path);
        }
    }
}

/// A file that starts its own writeback as it grows: after every [`EarlySync::EVERY`]
/// bytes a helper thread syncs what has been written so far (`fdatasync` on a second
/// handle), so the disk writes the start of a large export while the rest is still being
/// made, and the last sync (which makes the file durable before it is renamed into place)
/// waits only for the tail.
struct EarlySync {
    file: std::fs::File,
    written: u64,
    next: u64,
    wake: Option<std::sync::mpsc::Sender<()>>,
    helper: Option<std::thread::JoinHandle<()>>,
}

impl EarlySync {
    /// Bytes between two early syncs: the most the last sync may wait for. (16 MiB before
    /// 2026-12-20: in 8 interleaved rounds of spot_dense's N = 256 bake, one thread against
    /// two went from 1.73 to 1.79 with 4.)
    const EVERY: u64 = 4 << 20;

    fn new(file: std::fs::File) -> std::io::Result<EarlySync> {
        let second = file.try_clone()?;
        let (wake, woken) = std::sync::mpsc::channel::<()>();
        let helper = std::thread::Builder::new()
            .name("marrow-writeback".into())
            .spawn(move || {
                while woken.recv().is_ok() {
                    // one sync covers every wake-up queued meanwhile
                    while woken.try_recv().is_ok() {}
                    // an error here shows again in the final sync, which is checked
                    let _ = second.sync_data();
                }
            })?;
        Ok(EarlySync {
            file,
            written: 0,
            next: Self::EVERY,
            wake: Some(wake),
            helper: Some(helper),
        })
    }

    /// Stops the helper, then syncs the whole file.
    fn finish(mut self) -> std::io::Result<()> {
        self.stop();
        self.file.sync_all()
    }

    fn stop(&mut self) {
        self.wake = None;
        if let Some(h) = self.helper.take() {
            let _ = h.join();
        }
    }
}

impl Drop for EarlySync {
    fn drop(&mut self) {
        self.stop();
    }
}

impl Write for EarlySync {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.file.write(buf)?;
        self.written += n as u64;
        if self.written >= self.next {
            self.next = self.written + Self::EVERY;
            if let Some(w) = &self.wake {
                let _ = w.send(());
            }
        }
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file of several early syncs' worth, written in uneven pieces: every byte arrives, in
    /// order, and no temporary file is left beside it.
    #[test]
    fn a_large_write_arrives_whole_through_the_early_syncs() {
        let dir = std::env::temp_dir().join(format!("marrow-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("large.bin");
        let len = (EarlySync::EVERY as usize) * 3 + 12_345;
        let bytes: Vec<u8> = (0..len).map(|i| (i * 7 + i / 4099) as u8).collect();
        write_atomic(&path, |w| {
            let mut at = 0;
            let mut piece = 1;
            while at < len {
                let end = (at + piece).min(len);
                w.write_all(&bytes[at..end])?;
                at = end;
                piece = piece * 3 % 5_000_001 + 1;
            }
            Ok(())
        })
        .unwrap();
        assert!(std::fs::read(&path).unwrap() == bytes);
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, vec![std::ffi::OsString::from("large.bin")]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Writing over a named pipe replaces it, as a rename does, without waiting for a writer
    /// of the pipe (the file being replaced is held open only where it is a regular file).
    #[cfg(unix)]
    #[test]
    fn a_named_pipe_is_replaced_without_waiting() {
        let dir = std::env::temp_dir().join(format!("marrow-atomic-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("pipe.mlat");
        let made = std::process::Command::new("mkfifo")
            .arg(&path)
            .status()
            .unwrap();
        assert!(made.success(), "mkfifo");
        let (done, wait) = std::sync::mpsc::channel();
        let p = path.clone();
        std::thread::spawn(move || {
            let _ = done.send(write_atomic(&p, |w| w.write_all(b"lattice")).is_ok());
        });
        let ok = wait
            .recv_timeout(std::time::Duration::from_secs(30))
            .expect("the write waited on the pipe");
        assert!(ok);
        assert_eq!(std::fs::read(&path).unwrap(), b"lattice");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A writer that panics part way (a bug) leaves the file as it was and no temporary
    /// file beside it: the app's exports write on a thread of their own, and the window
    /// goes on after one dies.
    #[test]
    fn a_writer_that_panics_leaves_the_old_file_and_no_temporary() {
        let dir = std::env::temp_dir().join(format!("marrow-atomic-panic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("kept.bin");
        std::fs::write(&path, b"old").unwrap();
        let chunk = vec![1u8; 1 << 20];
        let caught = std::panic::catch_unwind(|| {
            write_atomic(&path, |w| {
                for _ in 0..5 {
                    w.write_all(&chunk)?;
                }
                panic!("a bug in a writer")
            })
        });
        assert!(caught.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A write that fails part way leaves the file as it was (the helper thread stopped with it).
    #[test]
    fn a_failed_large_write_leaves_the_old_file() {
        let dir = std::env::temp_dir().join(format!("marrow-atomic-fail-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("kept.bin");
        std::fs::write(&path, b"old").unwrap();
        let chunk = vec![1u8; 1 << 20];
        let r = write_atomic(&path, |w| {
            for _ in 0..40 {
                w.write_all(&chunk)?;
            }
            Err(std::io::Error::other("stopped"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
