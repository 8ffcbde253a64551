//! The fuzzers go through the readers' own entry points, which take paths (the user's
//! path: file checks, extension dispatch, relative buffer URIs): each input is written to
//! one file in a private temporary folder first.

use std::path::PathBuf;

/// Writes `data` to `name` in this process's temporary folder and returns its path.
pub fn file(name: &str, data: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("marrow-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join(name);
    std::fs::write(&path, data).expect("temporary folder writable");
    path
}
