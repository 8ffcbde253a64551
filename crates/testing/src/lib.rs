//! marrow-testing: support for the workspace's tests and benchmarks (the reference meshes,
//! the dependency checks). A development-only crate: no shipped crate depends on it.

use std::path::PathBuf;

/// The folder named by `MARROW_REFERENCE_MESHES`, or `None` where it is unset.
///
/// A relative path is taken from the current folder, else from the workspace root (cargo runs
/// tests and benchmarks in their crate's folder). Panics where the variable is set but names
/// no folder: tests over the reference meshes must fail then, not pass vacuously.
pub fn reference_meshes() -> Option<PathBuf> {
    let raw = PathBuf::from(std::env::var_os("MARROW_REFERENCE_MESHES")?);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let found = [raw.clone(), root.join(&raw)]
        .into_iter()
        .find(|p| p.is_dir());
    match found {
        Some(p) => Some(p),
        None => panic!(
            "MARROW_REFERENCE_MESHES={} names no folder (looked in {} and the workspace root)",
            raw.display(),
            std::env::current_dir()
                .map(|d| d.display().to_string())
                .unwrap_or_default()
        ),
    }
}

/// The reference meshes (*.glb, *.gltf) in [`reference_meshes`], sorted; empty where unset.
pub fn reference_mesh_files() -> Vec<PathBuf> {
    let Some(dir) = reference_meshes() else {
        return Vec::new();
    };
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("reference mesh folder is readable")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("glb") | Some("gltf")
            )
        })
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no .glb or .gltf file in {}", dir.display());
    v
}

/// Crates any of Marrow's pure crates may pull in: rayon and thiserror with their own
/// dependencies.
pub const BASE_DEPENDENCIES: [&str; 12] = [
    "rayon",
    "rayon-core",
    "crossbeam-deque",
    "crossbeam-epoch",
    "crossbeam-utils",
    "either",
    "thiserror",
    "thiserror-impl",
    "proc-macro2",
    "quote",
    "syn",
    "unicode-ident",
];

/// Fails unless `package` depends (normally, transitively) only on itself, the crates in
/// `allowed` and [`BASE_DEPENDENCIES`]: for the tests that keep the pure crates free of GPU, UI and file-format crates.
pub fn assert_depends_only_on(package: &str, allowed: &[&str]) {
    for name in normal_dependencies(package) {
        assert!(
            name == package
                || allowed.contains(&name.as_str())
                || BASE_DEPENDENCIES.contains(&name.as_str()),
            "{package} depends on {name}"
        );
    }
}

/// The names of the crates `package` depends on (normal dependencies, transitively, itself
/// included), from `cargo tree`: for the tests that keep a crate's dependencies one-way.
pub fn normal_dependencies(package: &str) -> Vec<String> {
    let out = std::process::Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args([
            "tree",
            "-p",
            package,
            "-e",
            "normal",
            "--prefix",
            "none",
            "--offline",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .collect()
}

/// Standard base64 with padding (for glTF data URIs written by tests and the fuzz seeds).
pub fn base64(data: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for i in 0..4 {
            if i <= c.len() {
                s.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A unit tetrahedron's glTF buffer: 4 positions (f32, 48 bytes), 4 texture coordinates
/// (f32, 32 bytes), 12 u16 indices (24 bytes), the faces wound outwards.
pub fn tetra_buffer() -> Vec<u8> {
    let p: [[f32; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let uv: [[f32; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.5]];
    let idx: [u16; 12] = [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3];
    let mut b = Vec::new();
    p.iter().flatten().for_each(|x| b.extend(x.to_le_bytes()));
    uv.iter().flatten().for_each(|x| b.extend(x.to_le_bytes()));
    idx.iter().for_each(|x| b.extend(x.to_le_bytes()));
    b
}

/// A binary glTF (.glb) of `json` and `bin`: the header, the JSON chunk padded with spaces
/// and the binary chunk padded with zeros to 4 bytes, as the specification frames them.
pub fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut js = json.as_bytes().to_vec();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut out = Vec::new();
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend(((28 + js.len() + bin.len()) as u32).to_le_bytes());
    out.extend((js.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&js);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&bin);
    out
}
