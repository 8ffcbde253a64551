//! Map images (PNG, EXR and the other formats `image` decodes, sniffed from the bytes).
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::file("in.map", data);
    if let Ok(map) = marrow_io::read_map(&path) {
        assert_eq!(map.texels.len(), (map.width * map.height) as usize);
        assert!(map.texels.iter().all(|t| (0.0..=1.0).contains(t)), "texels in [0, 1]");
    }
});
