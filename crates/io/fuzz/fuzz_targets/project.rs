//! Project files (.marrow): the zip container, project.json, the mesh, maps and rig.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::file("in.marrow", data);
    if let Ok(p) = marrow_io::open_project(&path) {
        let _ = p.mesh.prepare();
    }
});
