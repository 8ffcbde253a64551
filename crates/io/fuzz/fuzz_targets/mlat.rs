//! The `.mlat` lattice reader.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::file("in.mlat", data);
    let _ = marrow_io::read_binary(&path);
});
