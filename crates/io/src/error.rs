//! Errors of the I/O crate.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong reading or writing Marrow's files.
#[derive(Debug, Error)]
pub enum IoError {
    /// A file could not be read.
    #[error("cannot read {path}: {error}; check the path and its permissions")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// A file could not be written.
    #[error("cannot write {path}: {error}; check that the folder exists and is writable")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// The file is not a mesh format Marrow reads.
    #[error("{path} is not a glTF 2.0 (.gltf, .glb) or Wavefront OBJ file; export the mesh as glTF or OBJ")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// The glTF file is malformed.
    #[error(
        "{path}: not a readable glTF 2.0 file ({message}); re-export it from the modelling tool"
    )]
    Gltf {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// The mesh has no triangles in its default scene.
    #[error("{path}: no triangle primitives in the default scene; the file holds nothing to fill")]
    NoTriangles {
        /// The file.
        path: PathBuf,
    },
    /// A map image could not be decoded.
    #[error("{path}: cannot read the map image ({message}); save it as an 8- or 16-bit PNG")]
    Map {
        /// The file.
        path: PathBuf,
        /// What the decoder said.
        message: String,
    },
    /// A map image too large to decode at once.
    #[error("{path}: the map is {width} x {height} pixels, more than Marrow decodes at once (512 MiB of decoded pixels); downsize it, to 8192 x 8192 or less")]
    MapTooLarge {
        /// The file.
        path: PathBuf,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
    },
    /// An export could not be written or read back.
    #[error("{path}: {message}")]
    Export {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// An OBJ file is malformed.
    #[error("{path}, line {line}: {message}; fix the line or re-export the mesh")]
    Obj {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What was wrong.
        message: String,
    },
    /// The lattice refused the input.
    #[error(transparent)]
    Lattice(#[from] marrow_lattice::LatticeError),
}

/// Result alias of the I/O crate.
pub type Result<T, E = IoError> = std::result::Result<T, E>;

/// Reads the whole of `path`, the error naming it.
pub(crate) fn read_file(path: &std::path::Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|error| IoError::Read {
        path: path.to_owned(),
        error,
    })
}

/// A malformed export or archive at `path`: what is wrong with it.
pub(crate) fn malformed(path: &std::path::Path, message: &str) -> IoError {
    IoError::Export {
        path: path.to_owned(),
        message: message.to_string(),
    }
}
