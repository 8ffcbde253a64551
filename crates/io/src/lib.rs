//! # marrow-io
//!
//! File formats for Marrow, kept out of the lattice crate: glTF import into
//! [`marrow_lattice::Mesh`], material maps from images, and lattice exports.

mod error;
mod export;
mod gltf_import;
mod maps;
pub mod testing;

pub use error::{IoError, Result};
pub use export::{write_atomic, write_json, ExportParams};
pub use gltf_import::{load_gltf, ImportReport};
pub use maps::read_map;

use std::path::Path;

/// Reads a mesh file, by its extension (.gltf, .glb).
pub fn load_mesh(path: &Path) -> Result<(marrow_lattice::Mesh, ImportReport)> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "gltf" | "glb" => load_gltf(path),
        _ => Err(IoError::UnknownFormat {
            path: path.to_owned(),
        }),
    }
}
