//! Atomic writing: every file Marrow writes goes through here, so a failed or interrupted
//! write leaves no partial file and an existing file untouched.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{IoError, Result};

/// Writes `path` atomically: into a temporary file beside it, then renamed over it, so a
/// failure leaves no partial file and an existing file untouched.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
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
    let result = (|| {
        let f = std::fs::File::create(&tmp)?;
        let mut b = BufWriter::with_capacity(1 << 20, f);
        write(&mut b)?;
        b.flush()?;
        b.get_ref().sync_all()?;
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(werr(e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        werr(e)
    })
}
