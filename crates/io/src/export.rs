//! Lattice exports: the format a file name's extension chooses, and nothing else (each
//! format's writer is in its own module).

use std::path::Path;

use crate::error::{IoError, Result};
use crate::sites::Sites;
use crate::vdb::VdbCompression;

/// Export formats, chosen by the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `.json`: the checking tools' layout.
    Json,
    /// `.mlat`: Marrow's binary format.
    Binary,
    /// `.vti`: VTK XML image data.
    Vti,
    /// `.npz`: NumPy arrays.
    Npz,
    /// `.vtu`: VTK XML unstructured grid, the occupied sites as hexahedra.
    Vtu,
    /// `.vdb`: OpenVDB, a grid per field (Houdini, Blender, Maya).
    Vdb,
}

impl Format {
    /// The format of a file name, or an error naming the extensions known.
    pub fn of(path: &Path) -> Result<Format> {
        Ok(match crate::extension(path).as_str() {
            "json" => Format::Json,
            "mlat" => Format::Binary,
            "vti" => Format::Vti,
            "npz" => Format::Npz,
            "vtu" => Format::Vtu,
            "vdb" => Format::Vdb,
            _ => {
                return Err(IoError::Export {
                    path: path.to_owned(),
                    message: "unknown export format; name the file .json, .mlat (binary), .vti (ParaView image), .vtu (hexahedral mesh), .vdb (OpenVDB) or .npz (NumPy)".into(),
                })
            }
        })
    }
}

/// Writes an export in the format its extension names (atomically), a `.vdb` zipped.
pub fn export(path: &Path, s: &dyn Sites) -> Result<()> {
    export_with(path, s, VdbCompression::Zip)
}

/// [`export`], a `.vdb`'s leaves packed as `vdb` says (the other formats have no choice).
pub fn export_with(path: &Path, s: &dyn Sites, vdb: VdbCompression) -> Result<()> {
    match Format::of(path)? {
        Format::Json => crate::json::write_json(path, s),
        Format::Binary => crate::binary::write_binary(path, s),
        Format::Vti => crate::vti::write_vti(path, s),
        Format::Npz => crate::npz::write_npz(path, s),
        Format::Vtu => crate::vtu::write_vtu(path, s),
        Format::Vdb => crate::vdb::write_vdb_with(path, s, vdb),
    }
}
