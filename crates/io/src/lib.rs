//! # marrow-io
//!
//! File formats for Marrow, kept out of the lattice crate: glTF import into
//! [`marrow_lattice::Mesh`], material maps from images, and lattice exports.

mod atomic;
mod binary;
mod chunks;
mod direct;
mod error;
mod exp32;
mod export;
mod gltf_buffers;
mod gltf_extensions;
mod gltf_import;
mod header;
mod json;
mod maps;
mod motion;
mod npz;
mod obj;
mod project;
mod rig_json;
mod sites;
mod vdb;
mod vti;
mod vtu;
mod zip;

pub use atomic::{in_flight_temp, write_atomic};
pub use binary::{read_binary, write_binary, MAGIC};
pub use error::{IoError, Result};
pub use export::{export, export_with, Format};
pub use gltf_import::{load_gltf, load_gltf_rig, ImportReport};
pub use header::header_json;
pub use json::{read_json, write_json};
pub use maps::read_map;
pub use motion::{
    read_motion_npz, write_motion, write_motion_glb, write_motion_npz, write_pc2, Motion,
    MotionFormat,
};
pub use npz::{read_npz, write_npz, NpyArray, NPZ_LAYOUT};
pub use obj::load_obj;
pub use project::{
    open_project, save_project, Project, PROJECT_VERSION, PROJECT_VERSION_WITHOUT_ATLAS,
};
pub use rig_json::{rig_from_json, rig_to_json, simulation_from_json, simulation_to_json};
pub use sites::{ChannelArrays, LatticeSites, Quantity, SiteArrays, Sites};
pub use vdb::{write_vdb, write_vdb_with, VdbCompression};
pub use vti::write_vti;
pub use zip::{read_zip, write_zip, write_zip_with, Packing};

use std::path::Path;

/// A file name's extension in lower case ("" without one): what picks a format.
pub(crate) fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Reads a mesh file with its rig where it has one (glTF; an OBJ has none), by its
/// extension (.gltf, .glb, .obj).
pub fn load_mesh_rig(
    path: &Path,
) -> Result<(marrow_lattice::Mesh, ImportReport, Option<marrow_sim::Rig>)> {
    match extension(path).as_str() {
        "gltf" | "glb" => load_gltf_rig(path).map(|(m, r, g)| (m, r, Some(g))),
        "obj" => load_obj(path).map(|(m, r)| (m, r, None)),
        _ => Err(IoError::UnknownFormat {
            path: path.to_owned(),
        }),
    }
}

/// Reads a mesh file, by its extension (.gltf, .glb, .obj).
pub fn load_mesh(path: &Path) -> Result<(marrow_lattice::Mesh, ImportReport)> {
    load_mesh_rig(path).map(|(m, r, _)| (m, r))
}
