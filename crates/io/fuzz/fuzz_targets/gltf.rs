//! The glTF importer (mesh and rig), .glb and .gltf: any input is refused with an error or
//! loaded, never a panic, a hang or an unbounded allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let name = if data.starts_with(b"glTF") { "in.glb" } else { "in.gltf" };
    let path = common::file(name, data);
    if let Ok((mesh, _, _)) = marrow_io::load_gltf_rig(&path) {
        // what the importer returns is a mesh the lattice can check
        let _ = mesh.prepare();
    }
});
