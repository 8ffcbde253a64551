//! glTF extensions as real files use them: quantized accessors (KHR_mesh_quantization, as
//! gltfpack writes by default), a texture transform on the map's texture coordinates
//! (KHR_texture_transform), GPU instancing baked (EXT_mesh_gpu_instancing), extensions that
//! change no geometry accepted, and compression refused by name.

use std::path::PathBuf;

use marrow_io::load_mesh;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("marrow-io-ext-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn write_glb(name: &str, json: &str, bin: &[u8]) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, marrow_testing::glb(json, bin)).unwrap();
    p
}

fn float_tetra() -> Vec<u8> {
    marrow_testing::tetra_buffer()
}

/// The float tetrahedron's glTF, with `extra` spliced into the root object and `node`'s
/// members into its only node.
fn float_tetra_json(extra: &str, node: &str, material: &str) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
        "nodes":[{{"mesh":0{node}}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}},"indices":2{material}}}]}}],
        "buffers":[{{"byteLength":104}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":32}},{{"buffer":0,"byteOffset":80,"byteLength":24}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,1]}},
                     {{"bufferView":1,"componentType":5126,"count":4,"type":"VEC2"}},
                     {{"bufferView":2,"componentType":5123,"count":12,"type":"SCALAR"}}]{extra}}}"#
    )
}

/// As gltfpack quantizes: positions as unnormalized u16 (the node's scale undoes the
/// quantization), normals as normalized i8, texture coordinates as normalized u16, each
/// element aligned to 4 bytes.
#[test]
fn quantized_positions_normals_and_texture_coordinates_are_read() {
    let mut b = Vec::new();
    for p in [[0u16, 0, 0], [1000, 0, 0], [0, 1000, 0], [0, 0, 1000]] {
        p.iter().for_each(|x| b.extend(x.to_le_bytes()));
        b.extend([0, 0]); // stride 8
    }
    for n in [[127i8, 0, 0], [-128, 0, 0], [0, 127, 0], [0, 0, -127]] {
        b.extend(n.map(|x| x as u8));
        b.push(0); // stride 4
    }
    for t in [[0u16, 0], [65535, 0], [0, 65535], [32768, 32768]] {
        t.iter().for_each(|x| b.extend(x.to_le_bytes()));
    }
    for i in [0u16, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3] {
        b.extend(i.to_le_bytes());
    }
    assert_eq!(b.len(), 88);
    let json = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
        "extensionsUsed":["KHR_mesh_quantization"],"extensionsRequired":["KHR_mesh_quantization"],
        "nodes":[{"mesh":0,"scale":[0.001,0.001,0.001]}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2},"indices":3}]}],
        "buffers":[{"byteLength":88}],
        "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":32,"byteStride":8},
                       {"buffer":0,"byteOffset":32,"byteLength":16,"byteStride":4},
                       {"buffer":0,"byteOffset":48,"byteLength":16},
                       {"buffer":0,"byteOffset":64,"byteLength":24}],
        "accessors":[{"bufferView":0,"componentType":5123,"count":4,"type":"VEC3","min":[0,0,0],"max":[1000,1000,1000]},
                     {"bufferView":1,"componentType":5120,"normalized":true,"count":4,"type":"VEC3"},
                     {"bufferView":2,"componentType":5123,"normalized":true,"count":4,"type":"VEC2"},
                     {"bufferView":3,"componentType":5123,"count":12,"type":"SCALAR"}]}"#;
    let path = write_glb("quantized.glb", json, &b);
    let (m, _) = load_mesh(&path).unwrap();
    // within the f32 of the node's 0.001 scale
    let near = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-6);
    let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12);
    assert!(
        near(m.positions[1], [1.0, 0.0, 0.0]),
        "{:?}",
        m.positions[1]
    );
    assert!(
        near(m.positions[3], [0.0, 0.0, 1.0]),
        "{:?}",
        m.positions[3]
    );
    // directions (the node's scale scales them; the importer keeps them unnormalized)
    let n: Vec<[f64; 3]> = m
        .normals
        .as_ref()
        .unwrap()
        .iter()
        .map(|v| {
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            v.map(|x| x / l)
        })
        .collect();
    // i8: c / 127, and -128 clamps to -1
    assert!(
        close(n[0], [1.0, 0.0, 0.0]) && close(n[1], [-1.0, 0.0, 0.0]),
        "{n:?}"
    );
    assert!(close(n[3], [0.0, 0.0, -1.0]));
    let uv = m.texcoords.as_ref().unwrap();
    assert_eq!(uv[1], [1.0, 0.0]);
    assert_eq!(uv[3], [32768.0 / 65535.0, 32768.0 / 65535.0]);
    assert_eq!(m.triangles.len(), 4);
}

/// The base colour texture's transform moves the texture coordinates the map is read at:
/// scale (2, 2), a quarter turn, offset (0.5, 0), so (1, 0) goes to (2, 0), to (0, -2),
/// to (0.5, -2).
#[test]
fn the_base_colour_texture_transform_moves_the_maps_coordinates() {
    let extra = r#","extensionsUsed":["KHR_texture_transform"],"extensionsRequired":["KHR_texture_transform"],
        "materials":[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0,
            "extensions":{"KHR_texture_transform":{"offset":[0.5,0],"rotation":1.5707963267948966,"scale":[2,2]}}}}}],
        "textures":[{"sampler":0,"source":0}],"samplers":[{}],"images":[{"uri":"unread.png"}]"#;
    let path = write_glb(
        "transform.glb",
        &float_tetra_json(extra, "", r#","material":0"#),
        &float_tetra(),
    );
    let (m, _) = load_mesh(&path).unwrap();
    let uv = m.texcoords.as_ref().unwrap();
    let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6;
    assert!(close(uv[0], [0.5, 0.0]), "{:?}", uv[0]);
    assert!(close(uv[1], [0.5, -2.0]), "{:?}", uv[1]);
    // (0, 1): (0, 2), turned to (2, 0), offset to (2.5, 0)
    assert!(close(uv[2], [2.5, 0.0]), "{:?}", uv[2]);
    // a transform on another texture coordinate set leaves TEXCOORD_0 alone
    let other = extra.replace(r#""scale":[2,2]"#, r#""scale":[2,2],"texCoord":1"#);
    let path = write_glb(
        "transform1.glb",
        &float_tetra_json(&other, "", r#","material":0"#),
        &float_tetra(),
    );
    assert_eq!(
        load_mesh(&path).unwrap().0.texcoords.unwrap()[1],
        [1.0, 0.0]
    );
}

/// Two instances of the tetrahedron on a node moved 10 along z: the first where the node
/// is, the second moved 5 along x and scaled by 2, baked into one mesh.
#[test]
fn gpu_instances_are_baked_into_the_mesh() {
    let mut b = float_tetra();
    for t in [[0.0f32, 0.0, 0.0], [5.0, 0.0, 0.0]] {
        t.iter().for_each(|x| b.extend(x.to_le_bytes()));
    }
    for s in [[1.0f32, 1.0, 1.0], [2.0, 2.0, 2.0]] {
        s.iter().for_each(|x| b.extend(x.to_le_bytes()));
    }
    let json = float_tetra_json(
        r#","extensionsUsed":["EXT_mesh_gpu_instancing"],"extensionsRequired":["EXT_mesh_gpu_instancing"]"#,
        r#","translation":[0,0,10],"extensions":{"EXT_mesh_gpu_instancing":{"attributes":{"TRANSLATION":3,"SCALE":4}}}"#,
        "",
    )
    .replace(
        r#""buffers":[{"byteLength":104}]"#,
        r#""buffers":[{"byteLength":152}]"#,
    )
    .replace(
        r#"{"buffer":0,"byteOffset":80,"byteLength":24}]"#,
        r#"{"buffer":0,"byteOffset":80,"byteLength":24},{"buffer":0,"byteOffset":104,"byteLength":24},{"buffer":0,"byteOffset":128,"byteLength":24}]"#,
    )
    .replace(
        r#"{"bufferView":2,"componentType":5123,"count":12,"type":"SCALAR"}]"#,
        r#"{"bufferView":2,"componentType":5123,"count":12,"type":"SCALAR"},
           {"bufferView":3,"componentType":5126,"count":2,"type":"VEC3"},
           {"bufferView":4,"componentType":5126,"count":2,"type":"VEC3"}]"#,
    );
    let path = write_glb("instanced.glb", &json, &b);
    let (m, report) = load_mesh(&path).unwrap();
    assert_eq!(report.primitives, 2);
    assert_eq!(m.positions.len(), 8);
    assert_eq!(m.triangles.len(), 8);
    assert_eq!(m.positions[1], [1.0, 0.0, 10.0]);
    // node (z + 10) of instance (x + 5) of scale 2
    assert_eq!(m.positions[4 + 1], [7.0, 0.0, 10.0]);
    assert_eq!(m.positions[4 + 3], [5.0, 0.0, 12.0]);
    // the second copy's triangles index its own vertices
    assert!(m.triangles[4..]
        .iter()
        .flatten()
        .all(|&v| (4..8).contains(&v)));
}

#[test]
fn extensions_that_change_no_geometry_are_accepted() {
    let extra = r#","extensionsUsed":["KHR_materials_emissive_strength","KHR_lights_punctual","KHR_materials_clearcoat","EXT_texture_webp"],
        "extensionsRequired":["KHR_materials_emissive_strength","KHR_lights_punctual","KHR_materials_clearcoat","EXT_texture_webp"]"#;
    let path = write_glb(
        "neutral.glb",
        &float_tetra_json(extra, "", ""),
        &float_tetra(),
    );
    let (m, _) = load_mesh(&path).unwrap();
    assert_eq!(m.positions.len(), 4);
}

#[test]
fn compression_and_unknown_required_extensions_are_refused_by_name() {
    for (ext, needles) in [
        (
            "KHR_draco_mesh_compression",
            &["KHR_draco_mesh_compression", "decompress", "Blender"][..],
        ),
        (
            "EXT_meshopt_compression",
            &["EXT_meshopt_compression", "decompress"][..],
        ),
        (
            "EXT_made_up_geometry",
            &[
                "requires the glTF extension EXT_made_up_geometry",
                "export it without",
            ][..],
        ),
    ] {
        let extra = format!(r#","extensionsUsed":["{ext}"],"extensionsRequired":["{ext}"]"#);
        let path = write_glb(
            &format!("{ext}.glb"),
            &float_tetra_json(&extra, "", ""),
            &float_tetra(),
        );
        let e = load_mesh(&path).expect_err("refused").to_string();
        for n in needles {
            assert!(e.contains(n), "{ext}: {e}");
        }
        assert!(e.contains(&format!("{ext}.glb")), "names the file: {e}");
    }
    // used but not required (an uncompressed fallback is there): read as usual
    let extra = r#","extensionsUsed":["EXT_meshopt_compression"]"#;
    let path = write_glb(
        "fallback.glb",
        &float_tetra_json(extra, "", ""),
        &float_tetra(),
    );
    assert_eq!(load_mesh(&path).unwrap().0.positions.len(), 4);
}
