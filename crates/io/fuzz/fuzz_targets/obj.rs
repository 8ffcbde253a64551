//! The Wavefront OBJ importer.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::file("in.obj", data);
    if let Ok((mesh, _)) = marrow_io::load_obj(&path) {
        let _ = mesh.prepare();
    }
});
