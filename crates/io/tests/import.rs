//! Import tests: glTF written here (embedded and external buffers, node transforms,
//! instancing, strips and fans), OBJ, the reference meshes, and broken input.

use std::path::{Path, PathBuf};

use marrow_io::{load_mesh, IoError};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("marrow-io-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn b64(data: &[u8]) -> String {
    marrow_testing::base64(data)
}

fn tetra_buffer() -> Vec<u8> {
    marrow_testing::tetra_buffer()
}

fn tetra_gltf(uri: &str, nodes: &str, scene_nodes: &str) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":{scene_nodes}}}],"nodes":{nodes},
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}},"indices":2}}]}}],
        "buffers":[{{"byteLength":104,"uri":"{uri}"}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":32}},{{"buffer":0,"byteOffset":80,"byteLength":24}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,1]}},
                     {{"bufferView":1,"componentType":5126,"count":4,"type":"VEC2"}},
                     {{"bufferView":2,"componentType":5123,"count":12,"type":"SCALAR"}}]}}"#
    )
}

#[test]
fn gltf_with_embedded_buffer_instancing_and_hierarchy() {
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        b64(&tetra_buffer())
    );
    // node 0 (translated by x + 10) has child 1 (scaled by 2); node 2 instances the mesh again
    let nodes = r#"[{"translation":[10,0,0],"mesh":0,"children":[1]},{"scale":[2,2,2],"mesh":0},{"mesh":0,"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,5,0,1]}]"#;
    let path = tmp("embedded.gltf");
    std::fs::write(&path, tetra_gltf(&uri, nodes, "[0, 2]")).unwrap();
    let (m, report) = load_mesh(&path).unwrap();
    assert_eq!(report.primitives, 3);
    assert_eq!(m.triangles.len(), 12);
    // depth-first order: node 0, its child 1, then node 2
    assert_eq!(m.positions[1], [11.0, 0.0, 0.0]);
    assert_eq!(m.positions[4 + 1], [12.0, 0.0, 0.0]); // child: translate(scale(p))
    assert_eq!(m.positions[8 + 2], [0.0, 6.0, 0.0]);
    assert_eq!(m.texcoords.as_ref().unwrap()[3], [0.5, 0.5]);
    assert_eq!(m.triangles[4], [4, 6, 5]);
}

#[test]
fn gltf_with_external_buffer_and_mirrored_node() {
    let bin = tmp("tetra.bin");
    std::fs::write(&bin, tetra_buffer()).unwrap();
    let nodes = r#"[{"scale":[-1,1,1],"mesh":0}]"#;
    let path = tmp("external.gltf");
    std::fs::write(&path, tetra_gltf("tetra.bin", nodes, "[0]")).unwrap();
    let (m, _) = load_mesh(&path).unwrap();
    assert_eq!(m.positions[1], [-1.0, 0.0, 0.0]);
    // a mirrored instance keeps its faces outward: the winding is flipped
    assert_eq!(m.triangles[0], [0, 1, 2]);
    let skin = m.prepare().unwrap();
    assert!(marrow_lattice::winding_number_direct(&skin, [-0.1, 0.1, 0.1]) > 0.99);
}

#[test]
fn obj_polygons_uvs_and_negative_indices() {
    let path = tmp("quad.obj");
    std::fs::write(
        &path,
        "# a square and a triangle\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\no square\nf 1/1 2/2 3/3 4/4\nf -4/-4 -2/-2 -1/-1\n",
    )
    .unwrap();
    let (m, _) = load_mesh(&path).unwrap();
    assert_eq!(m.triangles.len(), 3);
    assert_eq!(m.triangles[0], [0, 1, 2]);
    // OBJ's v runs up, glTF's down
    assert_eq!(m.texcoords.as_ref().unwrap()[0], [0.0, 1.0]);
    assert_eq!(m.texcoords.as_ref().unwrap()[2], [1.0, 0.0]);
}

#[test]
fn obj_errors_name_the_line() {
    let path = tmp("bad.obj");
    std::fs::write(&path, "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    let e = load_mesh(&path).unwrap_err();
    assert!(matches!(e, IoError::Obj { line: 3, .. }), "{e}");
    assert!(e.to_string().contains("out of range"), "{e}");
    std::fs::write(&path, "v 0 0 0\nv 1 zero 0\n").unwrap();
    assert!(load_mesh(&path).unwrap_err().to_string().contains("line 2"));
    std::fs::write(&path, "v 0 0 0\n").unwrap();
    assert!(matches!(
        load_mesh(&path).unwrap_err(),
        IoError::NoTriangles { .. }
    ));
}

#[test]
fn unknown_and_missing_files() {
    let p = tmp("mesh.stl");
    std::fs::write(&p, b"solid").unwrap();
    assert!(matches!(
        load_mesh(&p).unwrap_err(),
        IoError::UnknownFormat { .. }
    ));
    let e = load_mesh(Path::new("/nonexistent/mesh.glb")).unwrap_err();
    assert!(e.to_string().contains("cannot read"), "{e}");
}

/// Truncations and random bytes never panic: each is a clean error (or, rarely, a mesh).
#[test]
fn truncated_and_random_bytes_are_errors_not_panics() {
    let mut seeds = vec![tetra_glb()];
    if let Some(dir) = marrow_testing::reference_meshes() {
        seeds.push(std::fs::read(dir.join("RiggedSimple.glb")).unwrap());
    }
    let mut rng = 12345u64;
    let mut next = || {
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (rng >> 33) as usize
    };
    for (s, seed) in seeds.iter().enumerate() {
        for ext in ["glb", "obj"] {
            let p = tmp(&format!("fuzz{s}.{ext}"));
            for cut in (0..seed.len()).step_by((seed.len() / 97).max(1)) {
                std::fs::write(&p, &seed[..cut]).unwrap();
                let _ = load_mesh(&p);
            }
            for _ in 0..100 {
                let mut b = seed.clone();
                for _ in 0..1 + next() % 8 {
                    let i = next() % b.len();
                    b[i] = next() as u8;
                }
                std::fs::write(&p, &b).unwrap();
                if let Ok((m, _)) = load_mesh(&p) {
                    let _ = m.prepare();
                }
            }
            let noise: Vec<u8> = (0..4096).map(|_| next() as u8).collect();
            std::fs::write(&p, &noise).unwrap();
            assert!(load_mesh(&p).is_err());
        }
    }
}

fn tetra_glb() -> Vec<u8> {
    let json = tetra_gltf("", r#"[{"mesh":0}]"#, "[0]").replace(r#","uri":"""#, "");
    marrow_testing::glb(&json, &tetra_buffer())
}

#[test]
fn glb_written_here_loads() {
    let p = tmp("tetra.glb");
    std::fs::write(&p, tetra_glb()).unwrap();
    let (m, _) = load_mesh(&p).unwrap();
    assert_eq!(m.triangles.len(), 4);
    let mut cut = tetra_glb();
    cut.truncate(cut.len() - 30);
    std::fs::write(&p, &cut).unwrap();
    let e = load_mesh(&p).unwrap_err();
    assert!(e.to_string().contains("not a readable glTF"), "{e}");
}

#[test]
fn reference_meshes_import() {
    for path in marrow_testing::reference_mesh_files() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let (m, report) = load_mesh(&path).unwrap();
        let skin = m.clone().prepare().unwrap();
        match name.as_str() {
            "CesiumMan.glb" => {
                assert_eq!(report.renormalized_weights, 210);
                assert!(report.warnings[0].contains("210 vertices"));
                assert_eq!(m.triangles.len(), 4672);
            }
            "CesiumMan_normalized.glb" => assert_eq!(report.renormalized_weights, 0),
            "spot_dense.glb" => assert_eq!(m.triangles.len(), 93_696),
            "multi_node.glb" => assert_eq!(m.triangles.len(), 22_400),
            "Suzanne.glb" => assert_eq!(skin.open_edges().0, 42),
            "RiggedSimple.glb" => {
                assert_eq!(m.triangles.len(), 188);
                assert!(m.texcoords.is_none());
                assert_eq!(report.skinned_instances, 1);
            }
            _ => {}
        }
    }
}

#[test]
fn maps_from_png_and_exr() {
    // 16-bit RGB PNG: the first channel over 65535
    let p = tmp("rgb16.png");
    let img = image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(3, 2, |x, y| {
        image::Rgb([(x * 1000 + y) as u16, 65535, 0])
    });
    img.save(&p).unwrap();
    let m = marrow_io::read_map(&p).unwrap();
    assert_eq!((m.width, m.height), (3, 2));
    assert_eq!(m.texels[1], 1000.0 / 65535.0);
    assert_eq!(m.texels[3], 1.0 / 65535.0);
    // 8-bit grey
    let p = tmp("grey8.png");
    image::GrayImage::from_fn(2, 2, |x, _| image::Luma([if x == 0 { 0 } else { 255 }]))
        .save(&p)
        .unwrap();
    assert_eq!(
        marrow_io::read_map(&p).unwrap().texels,
        vec![0.0, 1.0, 0.0, 1.0]
    );
    // float EXR: the first channel, clamped to [0, 1]
    let p = tmp("float.exr");
    let img = image::ImageBuffer::<image::Rgba<f32>, _>::from_fn(2, 1, |x, _| {
        image::Rgba([if x == 0 { 0.25 } else { 7.0 }, 0.0, 0.0, 1.0])
    });
    image::DynamicImage::ImageRgba32F(img).save(&p).unwrap();
    assert_eq!(marrow_io::read_map(&p).unwrap().texels, vec![0.25, 1.0]);
    // not an image
    let p = tmp("junk.png");
    std::fs::write(&p, b"junk").unwrap();
    assert!(marrow_io::read_map(&p)
        .unwrap_err()
        .to_string()
        .contains("cannot read the map image"));
}

#[test]
fn vertex_colours_become_vertex_values() {
    let mut buf = tetra_buffer();
    for v in 0..4 {
        for c in [v as f32 / 3.0, 0.5, 0.5, 1.0] {
            buf.extend(c.to_le_bytes());
        }
    }
    let uri = format!("data:application/octet-stream;base64,{}", b64(&buf));
    let json = tetra_gltf(&uri, r#"[{"mesh":0}]"#, "[0]")
        .replace(r#""byteLength":104"#, r#""byteLength":168"#)
        .replace(r#""TEXCOORD_0":1}"#, r#""TEXCOORD_0":1,"COLOR_0":3}"#)
        .replace(
            r#"{"buffer":0,"byteOffset":80,"byteLength":24}]"#,
            r#"{"buffer":0,"byteOffset":80,"byteLength":24},{"buffer":0,"byteOffset":104,"byteLength":64}]"#,
        )
        .replace(
            r#""type":"SCALAR"}]"#,
            r#""type":"SCALAR"},{"bufferView":3,"componentType":5126,"count":4,"type":"VEC4"}]"#,
        );
    let path = tmp("colours.gltf");
    std::fs::write(&path, json).unwrap();
    let (m, _) = load_mesh(&path).unwrap();
    let v = m.vertex_values.unwrap();
    assert_eq!(v.len(), 4);
    assert!((v[3] - 1.0).abs() < 1e-6 && v[0] == 0.0);
}

#[test]
fn gltf_without_accessor_bounds_still_loads() {
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        b64(&tetra_buffer())
    );
    let json =
        tetra_gltf(&uri, r#"[{"mesh":0}]"#, "[0]").replace(r#","min":[0,0,0],"max":[1,1,1]"#, "");
    assert!(!json.contains("\"min\""));
    let path = tmp("nobounds.gltf");
    std::fs::write(&path, json).unwrap();
    assert_eq!(load_mesh(&path).unwrap().0.triangles.len(), 4);
    // other validation errors are still refused, with the parser's words
    std::fs::write(
        &path,
        r#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":5}}]}]}"#,
    )
    .unwrap();
    assert!(load_mesh(&path)
        .unwrap_err()
        .to_string()
        .contains("not a readable glTF"));
}

/// Every number in a valid glTF replaced by others (indices out of range, wrong counts,
/// offsets past the buffer): an error or a mesh, never a panic.
#[test]
fn gltf_with_wrong_numbers_is_an_error_not_a_panic() {
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        b64(&tetra_buffer())
    );
    let json = tetra_gltf(&uri, r#"[{"mesh":0,"children":[]}]"#, "[0]");
    let path = tmp("numbers.gltf");
    let spans: Vec<(usize, usize)> = {
        let b = json.as_bytes();
        let mut v = Vec::new();
        let mut i = 0;
        while i < b.len() {
            // numbers outside the base64 payload
            if b[i].is_ascii_digit() && i > 0 && matches!(b[i - 1], b':' | b'[' | b',') {
                let s = i;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
                v.push((s, i));
            }
            i += 1;
        }
        v
    };
    assert!(spans.len() > 20);
    for &(s, e) in &spans {
        for replacement in ["0", "1", "3", "7", "999", "4294967295"] {
            let mutated = format!("{}{}{}", &json[..s], replacement, &json[e..]);
            std::fs::write(&path, &mutated).unwrap();
            if let Ok((m, _)) = load_mesh(&path) {
                let _ = m.prepare();
            }
        }
    }
}

/// Data that lies about its size is a malformed file, named, not a mesh without indices.
#[test]
fn accessors_and_views_outside_their_buffers_are_refused_by_name() {
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        b64(&tetra_buffer())
    );
    let json = tetra_gltf(&uri, r#"[{"mesh":0,"children":[]}]"#, "[0]");
    let path = tmp("lying.gltf");
    std::fs::write(&path, &json).unwrap();
    assert!(load_mesh(&path).is_ok());
    // the index accessor counts more indices than its view holds
    let more = json.replace(
        r#""componentType":5123,"count":12"#,
        r#""componentType":5123,"count":30"#,
    );
    assert_ne!(more, json);
    std::fs::write(&path, &more).unwrap();
    let Err(e) = load_mesh(&path) else {
        panic!("a lying file was accepted")
    };
    let e = e.to_string();
    assert!(e.contains("accessor 2") && e.contains("malformed"), "{e}");
    // a buffer view starting past the end of the buffer
    let past = json.replace(r#""byteOffset":80"#, r#""byteOffset":200"#);
    assert_ne!(past, json);
    std::fs::write(&path, &past).unwrap();
    let Err(e) = load_mesh(&path) else {
        panic!("a lying file was accepted")
    };
    let e = e.to_string();
    assert!(
        e.contains("buffer view 2") && e.contains("malformed"),
        "{e}"
    );
}

/// Messages that name the real problem (issue 12, class 8): a glTF 1.0 file, a buffer URI
/// whose percent-escapes do not decode.
#[test]
fn gltf_1_and_broken_uri_escapes_are_named() {
    // glTF 1.0: meshes as an object, asset.version "1.0"
    let path = tmp("v1.gltf");
    std::fs::write(
        &path,
        r#"{"asset":{"version":"1.0"},"meshes":{"m":{"primitives":[]}},"scene":"s","scenes":{"s":{"nodes":[]}}}"#,
    )
    .unwrap();
    let e = load_mesh(&path).unwrap_err().to_string();
    assert!(
        e.contains("glTF 1.x is not supported") && e.contains("2.0"),
        "{e}"
    );
    // without a version but with 1.0's dictionaries
    std::fs::write(&path, r#"{"meshes":{"m":{}}}"#).unwrap();
    let e = load_mesh(&path).unwrap_err().to_string();
    assert!(e.contains("glTF 1.x"), "{e}");
    // a binary glTF container of version 1
    let glb = tmp("v1.glb");
    let mut b = b"glTF".to_vec();
    b.extend(1u32.to_le_bytes());
    b.extend(20u32.to_le_bytes());
    b.extend(0u32.to_le_bytes());
    b.extend(0u32.to_le_bytes());
    std::fs::write(&glb, &b).unwrap();
    let e = load_mesh(&glb).unwrap_err().to_string();
    assert!(e.contains("glTF 1.x"), "{e}");
    // %FF is not UTF-8: named, not an internal unwrap
    let json = tetra_gltf("buffer%FF.bin", r#"[{"mesh":0,"children":[]}]"#, "[0]");
    std::fs::write(&path, &json).unwrap();
    let e = load_mesh(&path).unwrap_err().to_string();
    assert!(
        e.contains("buffer 0's URI") && e.contains("percent-encoded"),
        "{e}"
    );
    assert!(!e.contains("unwrap"), "{e}");
    // a well-formed escape of a missing file is a plain missing file
    let json = tetra_gltf("no%20such.bin", r#"[{"mesh":0,"children":[]}]"#, "[0]");
    std::fs::write(&path, &json).unwrap();
    let e = load_mesh(&path).unwrap_err().to_string();
    assert!(!e.contains("percent-encoded"), "{e}");
}

/// A valid PNG too large to decode at once is told so (it used to be told to be saved "as
/// an 8- or 16-bit PNG", which it is); only its header is needed to know.
#[test]
fn a_map_beyond_the_decoding_limit_names_its_size() {
    fn crc(bytes: &[u8]) -> u32 {
        let mut c = 0xffff_ffffu32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xedb8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    let chunk = |kind: &[u8], data: &[u8]| {
        let mut out = (data.len() as u32).to_be_bytes().to_vec();
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&body);
        out.extend(crc(&body).to_be_bytes());
        out
    };
    let mut ihdr = 16_000u32.to_be_bytes().to_vec();
    ihdr.extend(16_000u32.to_be_bytes());
    ihdr.extend([8, 6, 0, 0, 0]); // 8 bits, RGBA
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(chunk(b"IHDR", &ihdr));
    // a first data chunk (an empty zlib stream): the decoder reads this far before it
    // weighs the image against its limits
    png.extend(chunk(
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    ));
    png.extend(chunk(b"IEND", &[]));
    let path = tmp("huge.png");
    std::fs::write(&path, &png).unwrap();
    let e = marrow_io::read_map(&path).unwrap_err().to_string();
    assert!(e.contains("16000 x 16000") && e.contains("downsize"), "{e}");
    assert!(!e.contains("save it as"), "{e}");
}

/// A buffer file is read only up to its declared byteLength (issue 12, class 5): a file
/// with more behind the buffer loads as the buffer alone, an endless device terminates, and
/// a file shorter than declared is refused by name.
#[test]
fn buffer_files_are_read_up_to_their_declared_length() {
    let dir = tmp("buffers-dir");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let data = tetra_buffer();
    let reference = {
        let path = dir.join("plain.gltf");
        std::fs::write(dir.join("plain.bin"), &data).unwrap();
        std::fs::write(
            &path,
            tetra_gltf("plain.bin", r#"[{"mesh":0,"children":[]}]"#, "[0]"),
        )
        .unwrap();
        load_mesh(&path).unwrap().0
    };
    // 8 MiB of something else after the buffer
    let mut longer = data.clone();
    longer.extend(vec![0xAB; 8 << 20]);
    std::fs::write(dir.join("longer.bin"), &longer).unwrap();
    let path = dir.join("longer.gltf");
    std::fs::write(
        &path,
        tetra_gltf("longer.bin", r#"[{"mesh":0,"children":[]}]"#, "[0]"),
    )
    .unwrap();
    let m = load_mesh(&path).unwrap().0;
    assert_eq!(m.positions, reference.positions);
    assert_eq!(m.triangles, reference.triangles);
    // shorter than declared
    std::fs::write(dir.join("short.bin"), &data[..data.len() / 2]).unwrap();
    let path = dir.join("short.gltf");
    std::fs::write(
        &path,
        tetra_gltf("short.bin", r#"[{"mesh":0,"children":[]}]"#, "[0]"),
    )
    .unwrap();
    let e = load_mesh(&path).unwrap_err().to_string();
    assert!(
        e.contains("buffer 0 declares") && e.contains("truncated"),
        "{e}"
    );
    // an endless device: read up to the declared length (104 zero bytes: four vertices at
    // the origin, every index 0), never read forever
    #[cfg(unix)]
    {
        let path = dir.join("zero.gltf");
        std::fs::write(
            &path,
            tetra_gltf("/dev/zero", r#"[{"mesh":0,"children":[]}]"#, "[0]"),
        )
        .unwrap();
        let m = load_mesh(&path).unwrap().0;
        assert_eq!(m.positions, vec![[0.0; 3]; 4]);
        assert!(m.prepare().is_err(), "nothing to fill");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Instances are counted before any vertex is copied (issue 12, class 5): a scene placing
/// one large mesh 60 times (60 million vertices) is refused at once with the figure.
#[test]
fn too_many_instanced_vertices_are_refused_before_importing() {
    let dir = tmp("instances-dir");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let n = 999_999usize;
    std::fs::write(dir.join("big.bin"), vec![0u8; n * 12]).unwrap();
    let nodes: Vec<String> = (0..60).map(|_| r#"{"mesh":0}"#.to_string()).collect();
    let scene: Vec<String> = (0..60).map(|i| i.to_string()).collect();
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[{}]}}],"nodes":[{}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
        "buffers":[{{"byteLength":{},"uri":"big.bin"}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{}}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":{n},"type":"VEC3","min":[0,0,0],"max":[0,0,0]}}]}}"#,
        scene.join(","),
        nodes.join(","),
        n * 12,
        n * 12
    );
    let path = dir.join("many.gltf");
    std::fs::write(&path, json).unwrap();
    let e = load_mesh(&path).unwrap_err().to_string();
    assert!(
        e.contains("60 mesh instances") && e.contains("59999940 vertices") && e.contains("fewer"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A single-channel (Y) OpenEXR map, as compositing and texturing tools write greyscale
/// maps (issue 12's class 7: the image crate refuses it, though the README promises EXR
/// maps): read as that channel, clamped to [0, 1], row 0 at the top.
#[test]
fn a_single_channel_exr_map_reads_as_its_channel() {
    use exr::prelude::*;
    let dir = std::env::temp_dir().join(format!("marrow-exr-y-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("y.exr");
    let (w, h) = (5usize, 3usize);
    // texel (x, y) = (x + 10 y) / 20, with one below 0 and one above 1
    let mut values: Vec<f32> = (0..w * h)
        .map(|i| ((i % w) + 10 * (i / w)) as f32 / 20.0)
        .collect();
    values[1] = -0.5;
    values[14] = 3.0;
    let layer = Layer::new(
        (w, h),
        LayerAttributes::named("map"),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(vec![AnyChannel::new(
            "Y",
            FlatSamples::F32(values.clone()),
        )])),
    );
    Image::from_layer(layer).write().to_file(&path).unwrap();
    // the image crate alone refuses it
    assert!(image::open(&path).is_err());
    let map = marrow_io::read_map(&path).unwrap();
    assert_eq!((map.width, map.height), (5, 3));
    let want: Vec<f32> = values.iter().map(|v| v.clamp(0.0, 1.0)).collect();
    assert_eq!(map.texels, want);
    assert_eq!(map.texels[5 + 2], 12.0 / 20.0, "row 1, column 2");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Found by the `map` fuzzer (crates/io/fuzz): a single-channel EXR whose header claims a
/// data window of about 6.5 TB of samples, in 525 bytes. The EXR reader allocated the
/// samples from the claim and the process aborted; now the header is read first (this one
/// is refused as damaged, its chunk table missing), and a whole header that claims too
/// much is refused by its size, as an oversized PNG is.
#[test]
fn an_exr_that_claims_terabytes_is_refused_not_allocated() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fuzz-exr-huge-window.exr");
    let e = marrow_io::read_map(&path).expect_err("refused");
    let text = e.to_string();
    assert!(
        text.contains("fuzz-exr-huge-window.exr") && text.contains("OpenExr"),
        "{text}"
    );
    // a valid single-channel file of 40,000 x 4,000 (640 MB of samples, past the 512 MiB
    // the image crate allows a PNG) is refused by its size before its samples are read
    use exr::prelude::*;
    let dir = std::env::temp_dir().join(format!("marrow-exr-big-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let big = dir.join("big.exr");
    let layer = Layer::new(
        (40_000, 4_000),
        LayerAttributes::named("map"),
        // run-length: a constant image is written fast and small
        Encoding {
            compression: Compression::RLE,
            blocks: Blocks::ScanLines,
            line_order: LineOrder::Increasing,
        },
        AnyChannels::sort(SmallVec::from_vec(vec![AnyChannel::new(
            "Y",
            FlatSamples::F16(vec![f16::from_f32(0.5); 40_000 * 4_000]),
        )])),
    );
    Image::from_layer(layer).write().to_file(&big).unwrap();
    let e = marrow_io::read_map(&big).expect_err("refused");
    assert!(
        matches!(
            e,
            IoError::MapTooLarge {
                width: 40_000,
                height: 4_000,
                ..
            }
        ),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
