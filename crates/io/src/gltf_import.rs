//! glTF 2.0 import: every triangle primitive of the default scene in SPEC 1's order, placed
//! by node transforms, skinned meshes by linear-blend skinning in their bind pose.

use std::path::Path;

use glam::{DMat4, DQuat, DVec3};
use gltf::mesh::Mode;
use marrow_lattice::Mesh;
use marrow_sim::rig;

use crate::error::{IoError, Result};
use crate::gltf_buffers::{check_bounds, gltf_major_version, import_buffers, percent_decode};
use crate::gltf_extensions::{
    check_required, gpu_instances, read_floats, trs_matrix, uv_transform, IDENTITY, M4,
};

fn mul(a: &M4, b: &M4) -> M4 {
    let mut r = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            r[i][j] = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

/// glTF stores matrices column-major.
fn from_columns(c: [[f32; 4]; 4]) -> M4 {
    let mut r = [[0.0; 4]; 4];
    for (j, col) in c.iter().enumerate() {
        for (i, &v) in col.iter().enumerate() {
            r[i][j] = v as f64;
        }
    }
    r
}

fn local_matrix(node: &gltf::Node) -> M4 {
    match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => from_columns(matrix),
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => trs_matrix(
            translation.map(|v| v as f64),
            rotation.map(|v| v as f64),
            scale.map(|v| v as f64),
        ),
    }
}

fn det3(m: &M4) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Inverse transpose of the upper 3x3 (how normals transform), `None` where singular.
fn normal_matrix(m: &M4) -> Option<[[f64; 3]; 3]> {
    let d = det3(m);
    if d.abs() <= 1e-300 || !d.is_finite() {
        return None;
    }
    // inverse transpose = cofactor matrix / det
    let c =
        |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    Some([
        [c(1, 2, 1, 2) / d, -c(1, 2, 0, 2) / d, c(1, 2, 0, 1) / d],
        [-c(0, 2, 1, 2) / d, c(0, 2, 0, 2) / d, -c(0, 2, 0, 1) / d],
        [c(0, 1, 1, 2) / d, -c(0, 1, 0, 2) / d, c(0, 1, 0, 1) / d],
    ])
}

fn apply(m: &M4, p: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3])
}

fn apply3(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

/// What the importer found besides the mesh.
#[derive(Debug, Clone, Default)]
pub struct ImportReport {
    /// Triangle primitives read.
    pub primitives: usize,
    /// Primitives without TEXCOORD_0.
    pub primitives_without_texcoords: usize,
    /// Mesh instances placed by skinning.
    pub skinned_instances: usize,
    /// Vertices whose skin weights did not sum to 1 (renormalized).
    pub renormalized_weights: usize,
    /// Human-readable warnings.
    pub warnings: Vec<String>,
}

thread_local! {
    static QUIET_PANICS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Reads a .gltf or .glb file.
///
/// The glTF parser can panic on some malformed files (an index out of range during its own
/// validation); such a panic is caught here and reported as a malformed file, without the
/// panic message on stderr.
pub fn load_gltf(path: &Path) -> Result<(Mesh, ImportReport)> {
    load_gltf_rig(path).map(|(m, r, _)| (m, r))
}

/// Reads a .gltf or .glb file with its rig: every node, the joints of its skins (and the
/// nodes of unskinned meshes, which their vertices follow rigidly), each vertex's
/// position before skinning and its renormalized influences (in the mesh's vertex order),
/// and every animation clip (translation, rotation and scale tracks; morph weights are not
/// read).
pub fn load_gltf_rig(path: &Path) -> Result<(Mesh, ImportReport, rig::Rig)> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET_PANICS.with(|q| q.get()) {
                previous(info);
            }
        }));
    });
    QUIET_PANICS.with(|q| q.set(true));
    let result = std::panic::catch_unwind(|| load_gltf_inner(path));
    QUIET_PANICS.with(|q| q.set(false));
    result.unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        Err(IoError::Gltf {
            path: path.to_owned(),
            message: format!("its references are inconsistent ({what})"),
        })
    })
}

/// Most vertices an import makes, instances counted (about 100 bytes each while importing
/// and baking: 50 million is 5 GB, beyond what a bake of the result could take anyway).
pub const MAX_VERTICES: u64 = 50_000_000;

fn load_gltf_inner(path: &Path) -> Result<(Mesh, ImportReport, rig::Rig)> {
    let bytes = crate::error::read_file(path)?;
    let gerr = |message: String| IoError::Gltf {
        path: path.to_owned(),
        message,
    };
    if let Some(major) = gltf_major_version(&bytes) {
        if major < 2 {
            return Err(gerr(format!(
                "glTF {major}.x is not supported: Marrow reads glTF 2.0; convert the file (for \
                 example with gltf-pipeline, or import it into Blender and export glTF 2.0)"
            )));
        }
    }
    let gltf = match gltf::Gltf::from_slice(&bytes) {
        Ok(g) => g,
        // accessor bounds are required by the specification but often missing in files
        // from real tools, and nothing here reads them: accept a file whose only problem
        // is missing min / max
        // and required extensions the crate does not know: Marrow judges them below
        Err(gltf::Error::Validation(errors))
            if errors.iter().all(|(path, e)| {
                let p = path.as_str();
                (matches!(e, gltf::json::validation::Error::Missing)
                    && (p.ends_with(".min") || p.ends_with(".max")))
                    || (matches!(e, gltf::json::validation::Error::Unsupported)
                        && p.starts_with("extensionsRequired"))
            }) =>
        {
            gltf::Gltf::from_slice_without_validation(&bytes).map_err(|e| gerr(e.to_string()))?
        }
        Err(e) => return Err(gerr(e.to_string())),
    };
    for b in gltf.document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = b.source() {
            if !uri.starts_with("data:") && percent_decode(uri).is_none() {
                return Err(gerr(format!(
                    "buffer {}'s URI {uri:?} is not a valid percent-encoded file name (each % \
                     must start two hex digits of UTF-8); fix the name in the file",
                    b.index()
                )));
            }
        }
    }
    let base = path.parent().unwrap_or(Path::new("."));
    // the binary chunk moves into the buffers (a copy of it was a fresh allocation's page
    // faults on the load's one core)
    let gltf::Gltf { document, blob } = gltf;
    drop(bytes);
    let buffers = import_buffers(&document, base, blob).map_err(gerr)?;
    let doc = &document;
    check_bounds(doc, &buffers).map_err(gerr)?;
    for ext in doc.extensions_required() {
        check_required(ext).map_err(gerr)?;
    }
    // world matrices of every node
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    let mut parent = vec![None; nodes.len()];
    for n in &nodes {
        for c in n.children() {
            parent[c.index()] = Some(n.index());
        }
    }
    let mut world: Vec<Option<M4>> = vec![None; nodes.len()];
    fn world_of(
        i: usize,
        nodes: &[gltf::Node],
        parent: &[Option<usize>],
        world: &mut Vec<Option<M4>>,
        depth: usize,
    ) -> M4 {
        if let Some(m) = world[i] {
            return m;
        }
        let l = local_matrix(&nodes[i]);
        let m = match parent[i] {
            Some(p) if depth < 1000 => mul(&world_of(p, nodes, parent, world, depth + 1), &l),
            _ => l,
        };
        world[i] = Some(m);
        m
    }
    let w: Vec<M4> = (0..nodes.len())
        .map(|i| world_of(i, &nodes, &parent, &mut world, 0))
        .collect();
    // the default scene's nodes, depth-first in the order listed
    let roots: Vec<usize> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().map(|n| n.index()).collect(),
        None => (0..nodes.len()).filter(|&i| parent[i].is_none()).collect(),
    };
    let mut order = Vec::new();
    let mut seen = vec![false; nodes.len()];
    let mut stack: Vec<usize> = roots.into_iter().rev().collect();
    while let Some(i) = stack.pop() {
        if std::mem::replace(&mut seen[i], true) {
            continue;
        }
        order.push(i);
        let ch: Vec<usize> = nodes[i].children().map(|c| c.index()).collect();
        stack.extend(ch.into_iter().rev());
    }

    let mut rg = rig::Rig {
        nodes: nodes
            .iter()
            .map(|n| rig::RigNode {
                name: n.name().unwrap_or_default().to_string(),
                parent: parent[n.index()],
                rest: match n.transform() {
                    gltf::scene::Transform::Matrix { matrix } => rig::Local::Matrix(
                        DMat4::from_cols_array_2d(&matrix.map(|c| c.map(|v| v as f64))),
                    ),
                    gltf::scene::Transform::Decomposed {
                        translation,
                        rotation,
                        scale,
                    } => rig::Local::Trs {
                        t: DVec3::from_array(translation.map(|v| v as f64)),
                        r: DQuat::from_array(rotation.map(|v| v as f64)).normalize(),
                        s: DVec3::from_array(scale.map(|v| v as f64)),
                    },
                },
            })
            .collect(),
        ..Default::default()
    };
    let mut skin_base = vec![0u32; doc.skins().len()];
    for skin in doc.skins() {
        skin_base[skin.index()] = rg.joints.len() as u32;
        let reader = skin.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let ibm: Vec<[[f32; 4]; 4]> = reader
            .read_inverse_bind_matrices()
            .map(|it| it.collect())
            .unwrap_or_default();
        for (k, j) in skin.joints().enumerate() {
            rg.joints.push(rig::Joint {
                node: j.index(),
                inverse_bind: ibm.get(k).map_or(DMat4::IDENTITY, |m| {
                    DMat4::from_cols_array_2d(&m.map(|c| c.map(|v| v as f64)))
                }),
                bone: true,
            });
        }
    }
    let mut node_joint: Vec<Option<u32>> = vec![None; nodes.len()];
    let mut node_joint_of = |rg: &mut rig::Rig, ni: usize| -> u32 {
        *node_joint[ni].get_or_insert_with(|| {
            rg.joints.push(rig::Joint {
                node: ni,
                inverse_bind: DMat4::IDENTITY,
                bone: false,
            });
            rg.joints.len() as u32 - 1
        })
    };
    read_clips(doc, &buffers, &mut rg);

    // what instancing makes of the file, known before a vertex is copied: many instances of
    // a small mesh can ask for more than any bake takes
    let (mut instanced_vertices, mut instances) = (0u64, 0u64);
    // EXT_mesh_gpu_instancing: a node's instances, each its own copy of the mesh
    let mut placements: Vec<(usize, Option<M4>)> = Vec::new();
    for &ni in &order {
        if let Some(mesh) = nodes[ni].mesh() {
            let copies = match gpu_instances(&nodes[ni], doc, &buffers).map_err(gerr)? {
                Some(trs) if nodes[ni].skin().is_none() => {
                    let n = trs.len() as u64;
                    placements.extend(trs.into_iter().map(|m| (ni, Some(m))));
                    n
                }
                _ => {
                    placements.push((ni, None));
                    1
                }
            };
            instances += copies;
            for prim in mesh.primitives() {
                if let Some(a) = prim.get(&gltf::Semantic::Positions) {
                    instanced_vertices += copies * a.count() as u64;
                }
            }
        }
    }
    if instanced_vertices > MAX_VERTICES {
        return Err(gerr(format!(
            "the scene places {instances} mesh instances, {instanced_vertices} vertices in all \
             (about {} MiB imported), over the {MAX_VERTICES} Marrow imports; bake fewer \
             instances or a simplified mesh",
            (instanced_vertices * 100) >> 20
        )));
    }
    let mut out = Mesh::default();
    let mut uvs: Vec<[f64; 2]> = Vec::new();
    let mut normals: Vec<[f64; 3]> = Vec::new();
    let mut colors: Vec<f32> = Vec::new();
    let (mut any_uv, mut any_normal, mut any_color) = (false, false, false);
    let mut report = ImportReport::default();
    for &(ni, instance) in &placements {
        let node = &nodes[ni];
        let Some(mesh) = node.mesh() else { continue };
        let morph_weights: Vec<f32> = node
            .weights()
            .or_else(|| mesh.weights())
            .map(|w| w.to_vec())
            .unwrap_or_default();
        let joints: Option<Vec<M4>> = node.skin().map(|skin| {
            let reader = skin.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let ibm: Vec<M4> = reader
                .read_inverse_bind_matrices()
                .map(|it| it.map(from_columns).collect())
                .unwrap_or_default();
            skin.joints()
                .enumerate()
                .map(|(k, j)| mul(&w[j.index()], ibm.get(k).unwrap_or(&IDENTITY)))
                .collect()
        });
        if joints.is_some() {
            report.skinned_instances += 1;
        }
        for prim in mesh.primitives() {
            let mode = prim.mode();
            if !matches!(
                mode,
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                continue;
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            // float or quantized (KHR_mesh_quantization), dense or sparse
            let attr3 = |a: Option<gltf::Accessor>| -> Result<Option<Vec<[f64; 3]>>> {
                a.map(|a| read_floats::<3>(&a, &buffers).map_err(gerr))
                    .transpose()
            };
            // the part's arrays read at once, in parallel (the load is otherwise the bake's
            // one core); their errors are taken below in the order they were read before
            let (positions, (part_normals, (indices, (texcoords, part_colors)))) = rayon::join(
                || attr3(prim.get(&gltf::Semantic::Positions)),
                || {
                    rayon::join(
                        || attr3(prim.get(&gltf::Semantic::Normals)),
                        || {
                            rayon::join(
                                || {
                                    reader
                                        .read_indices()
                                        .map(|i| i.into_u32().collect::<Vec<u32>>())
                                },
                                || {
                                    rayon::join(
                                        || {
                                            prim.get(&gltf::Semantic::TexCoords(0))
                                                .map(|a| {
                                                    read_floats::<2>(&a, &buffers).map_err(gerr)
                                                })
                                                .transpose()
                                        },
                                        || {
                                            reader.read_colors(0).map(|c| {
                                                c.into_rgba_f32()
                                                    .map(|v| v[0])
                                                    .collect::<Vec<f32>>()
                                            })
                                        },
                                    )
                                },
                            )
                        },
                    )
                },
            );
            let Some(mut p) = positions? else {
                return Err(gerr(format!(
                    "mesh {} has a primitive without POSITION",
                    mesh.index()
                )));
            };
            let nv = p.len();
            let mut nrm = part_normals?;
            for (t, target) in prim.morph_targets().enumerate() {
                let wt = morph_weights.get(t).copied().unwrap_or(0.0) as f64;
                if wt == 0.0 {
                    continue;
                }
                let (tp, tn) = (attr3(target.positions())?, attr3(target.normals())?);
                if let Some(tp) = tp {
                    for (v, d) in p.iter_mut().zip(tp) {
                        for a in 0..3 {
                            v[a] += wt * d[a];
                        }
                    }
                }
                if let (Some(n), Some(tn)) = (nrm.as_mut(), tn) {
                    for (v, d) in n.iter_mut().zip(tn) {
                        for a in 0..3 {
                            v[a] += wt * d[a];
                        }
                    }
                }
            }
            let idx: Vec<u32> = indices.unwrap_or_else(|| (0..nv as u32).collect());
            if let Some(&bad) = idx.iter().find(|&&i| i as usize >= nv) {
                return Err(gerr(format!(
                    "mesh {} indexes vertex {bad} of {nv}",
                    mesh.index()
                )));
            }
            let mut tris: Vec<[u32; 3]> = match mode {
                Mode::Triangles => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
                Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
                    .map(|k| {
                        if k % 2 == 0 {
                            [idx[k], idx[k + 1], idx[k + 2]]
                        } else {
                            [idx[k + 1], idx[k], idx[k + 2]]
                        }
                    })
                    .collect(),
                _ => (1..idx.len().saturating_sub(1))
                    .map(|k| [idx[0], idx[k], idx[k + 1]])
                    .collect(),
            };
            let skin_data = match (&joints, reader.read_joints(0), reader.read_weights(0)) {
                (Some(jm), Some(j), Some(wt)) => Some((
                    jm,
                    j.into_u16().collect::<Vec<_>>(),
                    wt.into_f32().collect::<Vec<_>>(),
                )),
                _ => None,
            };
            if let Some(m) = &instance {
                // an instance's own transform (EXT_mesh_gpu_instancing), after the morph
                // targets and before the node's; a mirroring one flips its triangles
                for v in p.iter_mut() {
                    *v = apply(m, *v);
                }
                if let Some(n) = nrm.as_mut() {
                    let nm = normal_matrix(m);
                    for v in n.iter_mut() {
                        *v = nm.map_or([f64::NAN; 3], |nm| apply3(&nm, *v));
                    }
                }
                if det3(m) < 0.0 {
                    for t in tris.iter_mut() {
                        t.swap(1, 2);
                    }
                }
            }
            let locals = p.clone();
            if let Some((jm, js, ws)) = skin_data {
                let base = node.skin().map_or(0, |s| skin_base[s.index()]);
                let mut det_sign = vec![1.0f64; nv];
                for v in 0..nv {
                    let (j, wv) = (
                        js.get(v).copied().unwrap_or([0; 4]),
                        ws.get(v).copied().unwrap_or([0.0; 4]),
                    );
                    let sum: f64 = wv.iter().map(|&x| x as f64).sum();
                    if (sum - 1.0).abs() > 1e-3 {
                        report.renormalized_weights += 1;
                    }
                    let mut influences = [(0u32, 0.0f64); 4];
                    if sum > 0.0 {
                        for k in 0..4 {
                            influences[k] = (base + j[k] as u32, wv[k] as f64 / sum);
                        }
                    } else {
                        influences[0] = (node_joint_of(&mut rg, ni), 1.0);
                    }
                    rg.vertices.push(rig::VertexSkin {
                        local: DVec3::from_array(locals[v]),
                        influences,
                    });
                    let m = if sum > 0.0 {
                        let mut m = [[0.0; 4]; 4];
                        for k in 0..4 {
                            let wk = wv[k] as f64 / sum;
                            if wk == 0.0 {
                                continue;
                            }
                            let Some(jmk) = jm.get(j[k] as usize) else {
                                return Err(gerr(format!(
                                    "a vertex of mesh {} is weighted to joint {} of a skin with {}",
                                    mesh.index(),
                                    j[k],
                                    jm.len()
                                )));
                            };
                            for r in 0..4 {
                                for c in 0..4 {
                                    m[r][c] += wk * jmk[r][c];
                                }
                            }
                        }
                        m
                    } else {
                        w[ni]
                    };
                    p[v] = apply(&m, p[v]);
                    det_sign[v] = det3(&m).signum();
                    if let Some(n) = nrm.as_mut() {
                        n[v] = match normal_matrix(&m) {
                            Some(nm) => apply3(&nm, n[v]),
                            None => [f64::NAN; 3],
                        };
                    }
                }
                for t in tris.iter_mut() {
                    if t.iter().map(|&v| det_sign[v as usize]).sum::<f64>() < 0.0 {
                        t.swap(1, 2);
                    }
                }
            } else {
                let joint = node_joint_of(&mut rg, ni);
                rg.vertices.extend(locals.iter().map(|l| rig::VertexSkin {
                    local: DVec3::from_array(*l),
                    influences: [(joint, 1.0), (0, 0.0), (0, 0.0), (0, 0.0)],
                }));
                let m = w[ni];
                for v in p.iter_mut() {
                    *v = apply(&m, *v);
                }
                if let Some(n) = nrm.as_mut() {
                    let nm = normal_matrix(&m);
                    for v in n.iter_mut() {
                        *v = nm.map_or([f64::NAN; 3], |nm| apply3(&nm, *v));
                    }
                }
                if det3(&m) < 0.0 {
                    for t in tris.iter_mut() {
                        t.swap(1, 2);
                    }
                }
            }
            let base = out.positions.len() as u32;
            let tc = texcoords?;
            match tc {
                Some(tc) => {
                    any_uv = true;
                    // KHR_texture_transform of the base colour texture, where it reads
                    // TEXCOORD_0: the map is painted in the texture's space
                    let t = uv_transform(&prim.material());
                    uvs.extend(tc.into_iter().map(|uv| t.as_ref().map_or(uv, |t| t(uv))));
                }
                None => {
                    report.primitives_without_texcoords += 1;
                    uvs.extend(std::iter::repeat_n([f64::NAN; 2], nv));
                }
            }
            match nrm {
                Some(n) => {
                    any_normal = true;
                    normals.extend(n);
                }
                None => normals.extend(std::iter::repeat_n([f64::NAN; 3], nv)),
            }
            match part_colors {
                Some(c) => {
                    any_color = true;
                    colors.extend(c);
                }
                None => colors.extend(std::iter::repeat_n(f32::NAN, nv)),
            }
            // attribute arrays shorter or longer than POSITION are cut or padded with NaN
            let end = out.positions.len() + nv;
            uvs.resize(end, [f64::NAN; 2]);
            normals.resize(end, [f64::NAN; 3]);
            colors.resize(end, f32::NAN);
            if out.positions.is_empty() && out.triangles.is_empty() {
                // the first part's arrays become the mesh's (no copy)
                out.positions = p;
                out.triangles = tris;
            } else {
                out.positions.extend(p);
                out.triangles
                    .extend(tris.into_iter().map(|t| t.map(|v| v + base)));
            }
            report.primitives += 1;
        }
    }
    if out.triangles.is_empty() {
        return Err(IoError::NoTriangles {
            path: path.to_owned(),
        });
    }
    if report.renormalized_weights > 0 {
        report.warnings.push(format!(
            "{} vertices have skin weights that do not sum to 1; they were renormalized",
            report.renormalized_weights
        ));
    }
    out.texcoords = any_uv.then_some(uvs);
    out.normals = any_normal.then_some(normals);
    out.vertex_values = any_color.then_some(colors);
    debug_assert_eq!(rg.vertices.len(), out.positions.len());
    Ok((out, report, rg))
}

/// Every animation's translation, rotation and scale tracks.
fn read_clips(doc: &gltf::Document, buffers: &[gltf::buffer::Data], rg: &mut rig::Rig) {
    use gltf::animation::util::ReadOutputs;
    for anim in doc.animations() {
        let mut clip = rig::Clip {
            name: anim
                .name()
                .map(str::to_string)
                .unwrap_or_else(|| format!("animation {}", anim.index())),
            tracks: Vec::new(),
        };
        for ch in anim.channels() {
            let reader = ch.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let Some(times) = reader.read_inputs() else {
                continue;
            };
            let times: Vec<f64> = times.map(|t| t as f64).collect();
            let interpolation = match ch.sampler().interpolation() {
                gltf::animation::Interpolation::Step => rig::Interpolation::Step,
                gltf::animation::Interpolation::Linear => rig::Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => rig::Interpolation::CubicSpline,
            };
            let (property, values): (rig::Property, Vec<f64>) = match reader.read_outputs() {
                Some(ReadOutputs::Translations(it)) => (
                    rig::Property::Translation,
                    it.flat_map(|v| v.map(|x| x as f64)).collect(),
                ),
                Some(ReadOutputs::Rotations(it)) => (
                    rig::Property::Rotation,
                    it.into_f32().flat_map(|v| v.map(|x| x as f64)).collect(),
                ),
                Some(ReadOutputs::Scales(it)) => (
                    rig::Property::Scale,
                    it.flat_map(|v| v.map(|x| x as f64)).collect(),
                ),
                _ => continue,
            };
            // times must increase; a broken sampler is skipped rather than misread
            if times.windows(2).any(|w| !(w[1] >= w[0])) || times.iter().any(|t| !t.is_finite()) {
                continue;
            }
            clip.tracks.push(rig::Track {
                node: ch.target().node().index(),
                property,
                interpolation,
                times,
                values,
            });
        }
        if !clip.tracks.is_empty() {
            rg.clips.push(clip);
        }
    }
}
