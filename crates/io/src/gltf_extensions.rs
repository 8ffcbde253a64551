//! The glTF extensions the importer reads (`KHR_mesh_quantization`'s integer attributes,
//! `KHR_texture_transform`, `EXT_mesh_gpu_instancing`) and which required ones it accepts.

/// A 4 x 4 matrix, row-major: m[row][col].
pub(crate) type M4 = [[f64; 4]; 4]; // row-major: m[row][col]

pub(crate) const IDENTITY: M4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// Translation times rotation (a unit quaternion x, y, z, w) times scale.
pub(crate) fn trs_matrix(translation: [f64; 3], rotation: [f64; 4], s: [f64; 3]) -> M4 {
    let [x, y, z, w] = rotation;
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    let mut m = IDENTITY;
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = r[i][j] * s[j];
        }
        m[i][3] = translation[i];
    }
    m
}

/// Extensions a file may require that change nothing Marrow reads (materials, lights,
/// texture formats, metadata), and the three it reads.
pub(crate) fn check_required(ext: &str) -> std::result::Result<(), String> {
    const READ: [&str; 3] = [
        "KHR_mesh_quantization",
        "KHR_texture_transform",
        "EXT_mesh_gpu_instancing",
    ];
    const NEUTRAL: [&str; 8] = [
        "KHR_lights_punctual",
        "KHR_texture_basisu",
        "EXT_texture_webp",
        "EXT_texture_avif",
        "MSFT_texture_dds",
        "KHR_xmp_json_ld",
        "EXT_lights_image_based",
        "KHR_materials_variants",
    ];
    if READ.contains(&ext) || NEUTRAL.contains(&ext) || ext.starts_with("KHR_materials_") {
        return Ok(());
    }
    if ext.contains("draco") || ext.contains("meshopt") {
        return Err(format!(
            "the meshes are compressed with {ext}, which Marrow does not decode; decompress the \
             file first (for example import it into Blender and export glTF without \
             compression)"
        ));
    }
    Err(format!(
        "the file requires the glTF extension {ext}, which Marrow does not read; export it \
         without {ext}"
    ))
}

/// An accessor's elements of `N` components as numbers: float, or the integer types
/// KHR_mesh_quantization allows (normalized ones mapped to [0, 1] or [-1, 1] as glTF
/// defines), dense or sparse.
pub(crate) fn read_floats<const N: usize>(
    a: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
) -> std::result::Result<Vec<[f64; N]>, String>
where
    [f32; N]: gltf::accessor::Item,
    [i8; N]: gltf::accessor::Item,
    [u8; N]: gltf::accessor::Item,
    [i16; N]: gltf::accessor::Item,
    [u16; N]: gltf::accessor::Item,
    [u32; N]: gltf::accessor::Item,
{
    use gltf::accessor::DataType as D;
    if a.dimensions().multiplicity() != N {
        return Err(format!(
            "accessor {} holds {:?} elements where {N} components are expected",
            a.index(),
            a.dimensions()
        ));
    }
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| &d.0[..]);
    let norm = a.normalized();
    let out: Option<Vec<[f64; N]>> = match a.data_type() {
        D::F32 => gltf::accessor::Iter::<[f32; N]>::new(a.clone(), get)
            .map(|i| i.map(|v| v.map(f64::from)).collect()),
        D::I8 => gltf::accessor::Iter::<[i8; N]>::new(a.clone(), get).map(|i| {
            i.map(|v| {
                v.map(|x| {
                    if norm {
                        (x as f64 / 127.0).max(-1.0)
                    } else {
                        x as f64
                    }
                })
            })
            .collect()
        }),
        D::U8 => gltf::accessor::Iter::<[u8; N]>::new(a.clone(), get).map(|i| {
            i.map(|v| v.map(|x| if norm { x as f64 / 255.0 } else { x as f64 }))
                .collect()
        }),
        D::I16 => gltf::accessor::Iter::<[i16; N]>::new(a.clone(), get).map(|i| {
            i.map(|v| {
                v.map(|x| {
                    if norm {
                        (x as f64 / 32767.0).max(-1.0)
                    } else {
                        x as f64
                    }
                })
            })
            .collect()
        }),
        D::U16 => gltf::accessor::Iter::<[u16; N]>::new(a.clone(), get).map(|i| {
            i.map(|v| v.map(|x| if norm { x as f64 / 65535.0 } else { x as f64 }))
                .collect()
        }),
        D::U32 => gltf::accessor::Iter::<[u32; N]>::new(a.clone(), get)
            .map(|i| i.map(|v| v.map(f64::from)).collect()),
    };
    out.ok_or_else(|| format!("accessor {} has no data to read", a.index()))
}

/// A node's EXT_mesh_gpu_instancing instances as matrices (mesh to node: translation,
/// rotation, scale), or None without the extension.
pub(crate) fn gpu_instances(
    node: &gltf::Node,
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> std::result::Result<Option<Vec<M4>>, String> {
    let Some(ext) = node.extension_value("EXT_mesh_gpu_instancing") else {
        return Ok(None);
    };
    let bad = |what: &str| format!("node {}'s EXT_mesh_gpu_instancing {what}", node.index());
    let attrs = ext
        .get("attributes")
        .and_then(|v| v.as_object())
        .ok_or_else(|| bad("has no attributes"))?;
    let accessor = |name: &str| -> std::result::Result<Option<gltf::Accessor>, String> {
        attrs
            .get(name)
            .map(|v| {
                v.as_u64()
                    .and_then(|i| doc.accessors().nth(i as usize))
                    .ok_or_else(|| bad(&format!("names no accessor for {name}")))
            })
            .transpose()
    };
    let t = accessor("TRANSLATION")?
        .map(|a| read_floats::<3>(&a, buffers))
        .transpose()?;
    let r = accessor("ROTATION")?
        .map(|a| read_floats::<4>(&a, buffers))
        .transpose()?;
    let s = accessor("SCALE")?
        .map(|a| read_floats::<3>(&a, buffers))
        .transpose()?;
    let counts: Vec<usize> = [
        t.as_ref().map(Vec::len),
        r.as_ref().map(Vec::len),
        s.as_ref().map(Vec::len),
    ]
    .into_iter()
    .flatten()
    .collect();
    let Some(&n) = counts.first() else {
        return Err(bad("has none of TRANSLATION, ROTATION and SCALE"));
    };
    if counts.iter().any(|&c| c != n) {
        return Err(bad("has attributes of different counts"));
    }
    Ok(Some(
        (0..n)
            .map(|k| {
                let q = r.as_ref().map_or([0.0, 0.0, 0.0, 1.0], |r| r[k]);
                let len = q.iter().map(|x| x * x).sum::<f64>().sqrt();
                let q = if len > 0.0 {
                    q.map(|x| x / len)
                } else {
                    [0.0, 0.0, 0.0, 1.0]
                };
                trs_matrix(
                    t.as_ref().map_or([0.0; 3], |t| t[k]),
                    q,
                    s.as_ref().map_or([1.0; 3], |s| s[k]),
                )
            })
            .collect(),
    ))
}

/// The KHR_texture_transform of a material's base colour texture, where it applies to
/// TEXCOORD_0, as a function of the texture coordinates.
pub(crate) fn uv_transform(m: &gltf::Material) -> Option<impl Fn([f64; 2]) -> [f64; 2]> {
    let info = m.pbr_metallic_roughness().base_color_texture()?;
    let t = info.texture_transform()?;
    if t.tex_coord().unwrap_or(info.tex_coord()) != 0 {
        return None;
    }
    let ([ox, oy], r, [sx, sy]) = (t.offset(), t.rotation(), t.scale());
    let (c, s) = ((r as f64).cos(), (r as f64).sin());
    let (ox, oy, sx, sy) = (ox as f64, oy as f64, sx as f64, sy as f64);
    // translation * rotation * scale, as the extension defines
    Some(move |[u, v]: [f64; 2]| {
        let (x, y) = (sx * u, sy * v);
        [c * x + s * y + ox, -s * x + c * y + oy]
    })
}
