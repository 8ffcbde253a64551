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
    let result = (|| {
        let f = std::fs::File::create(&tmp)?;
        let mut b = BufWriter::with_capacity(1 << 20, f);
        write(&mut b)?;
        b.flush()?;
        b.get_ref().sync_all()?;
        Ok(())
    })();
    if let Err(e) = result {
        mark_in_flight(None);
        let _ = std::fs::remove_file(&tmp);
        return Err(werr(e));
    }
    let renamed = std::fs::rename(&tmp, path);
    mark_in_flight(None);
    renamed.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        werr(e)
    })
}
