//! Simulated motion of the skin, written for the tools that play it back: NumPy (`.npz`),
//! point caches (`.pc2`: Blender's Mesh Cache modifier, Maya, 3ds Max) and glTF (`.glb`, the
//! motion as morph targets keyed in time). Every writer is atomic.

use std::path::Path;

use marrow_lattice::Mesh;

use crate::error::{IoError, Result};
use crate::npz::{f32_bytes as f32s, write_arrays, NpyArray};

/// Frames of skin positions, mesh units, in the imported mesh's vertex order.
pub struct Motion<'a> {
    /// The skin (its rest positions, triangles and texture coordinates).
    pub mesh: &'a Mesh,
    /// Time of each frame, seconds.
    pub times: Vec<f64>,
    /// Simulated positions: one `Vec` of vertices a frame.
    pub positions: Vec<Vec<[f32; 3]>>,
    /// The skinning-only (or pinned-only) positions the secondary motion is measured
    /// against, a frame each.
    pub kinematic: Vec<Vec<[f32; 3]>>,
}

/// The output formats of `marrow simulate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionFormat {
    /// NumPy arrays.
    Npz,
    /// Point cache 2.
    Pc2,
    /// glTF binary with morph-target animation.
    Glb,
}

impl MotionFormat {
    /// The format for a file name, by extension.
    pub fn of(path: &Path) -> Result<MotionFormat> {
        match crate::extension(path).as_str() {
            "npz" => Ok(MotionFormat::Npz),
            "pc2" => Ok(MotionFormat::Pc2),
            "glb" => Ok(MotionFormat::Glb),
            _ => Err(IoError::Export {
                path: path.to_owned(),
                message: "name a .npz (NumPy), .pc2 (point cache) or .glb (glTF) file".into(),
            }),
        }
    }
}

/// Writes the motion in the format of the file's extension.
pub fn write_motion(path: &Path, m: &Motion) -> Result<()> {
    match MotionFormat::of(path)? {
        MotionFormat::Npz => write_motion_npz(path, m),
        MotionFormat::Pc2 => write_pc2(path, m),
        MotionFormat::Glb => write_motion_glb(path, m),
    }
}

/// `.npz`: `positions` (frames, vertices, 3) float32, `rest` (vertices, 3), `lbs` (frames,
/// vertices, 3), `times` (frames,) float64 seconds.
pub fn write_motion_npz(path: &Path, m: &Motion) -> Result<()> {
    let nv = m.mesh.positions.len();
    let nf = m.positions.len();
    let frames = |f: &[Vec<[f32; 3]>]| f32s(f.iter().flatten().flatten().copied());
    let arrays = [
        (
            "positions",
            NpyArray::new("<f4", vec![nf, nv, 3], frames(&m.positions)),
        ),
        (
            "rest",
            NpyArray::new(
                "<f4",
                vec![nv, 3],
                f32s(m.mesh.positions.iter().flatten().map(|&x| x as f32)),
            ),
        ),
        (
            "lbs",
            NpyArray::new("<f4", vec![nf, nv, 3], frames(&m.kinematic)),
        ),
        (
            "times",
            NpyArray::new(
                "<f8",
                vec![nf],
                m.times.iter().flat_map(|t| t.to_le_bytes()).collect(),
            ),
        ),
    ];
    write_arrays(path, arrays.iter().map(|(k, a)| (*k, a)))
}

/// `.pc2`: header `POINTCACHE2\0`, version 1, points, start frame 0, sample rate 1 (one
/// sample a frame), samples; then the positions, little-endian float32.
pub fn write_pc2(path: &Path, m: &Motion) -> Result<()> {
    let nv = m.mesh.positions.len() as i32;
    crate::atomic::write_atomic(path, |w| {
        let mut h = Vec::with_capacity(32);
        h.extend_from_slice(b"POINTCACHE2\0");
        h.extend_from_slice(&1i32.to_le_bytes());
        h.extend_from_slice(&nv.to_le_bytes());
        h.extend_from_slice(&0f32.to_le_bytes());
        h.extend_from_slice(&1f32.to_le_bytes());
        h.extend_from_slice(&(m.positions.len() as i32).to_le_bytes());
        w.write_all(&h)?;
        for f in &m.positions {
            w.write_all(&f32s(f.iter().flatten().copied()))?;
        }
        Ok(())
    })
}

/// `.glb`: the skin at rest (one mesh in world space, with its texture coordinates), one
/// morph target a frame (the frame's displacement from rest), and an animation `simulation`
/// that keys the weights so frame k has weight 1 at its time, linearly blended between.
pub fn write_motion_glb(path: &Path, m: &Motion) -> Result<()> {
    use serde_json::json;
    let mesh = m.mesh;
    let nv = mesh.positions.len();
    let nf = m.positions.len();
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut push = |bin: &mut Vec<u8>, bytes: Vec<u8>, accessor: serde_json::Value| -> usize {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend_from_slice(&bytes);
        let mut a = accessor;
        a["bufferView"] = json!(views.len() - 1);
        accessors.push(a);
        accessors.len() - 1
    };
    let bounds = |pts: &mut dyn Iterator<Item = [f32; 3]>| {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in pts {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        if !lo[0].is_finite() {
            ([0.0; 3], [0.0; 3])
        } else {
            (lo, hi)
        }
    };
    let rest: Vec<[f32; 3]> = mesh.positions.iter().map(|p| p.map(|x| x as f32)).collect();
    let (lo, hi) = bounds(&mut rest.iter().copied());
    let pos = push(
        &mut bin,
        f32s(rest.iter().flatten().copied()),
        json!({"componentType": 5126, "count": nv, "type": "VEC3", "min": lo, "max": hi}),
    );
    let idx = push(
        &mut bin,
        mesh.triangles
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect(),
        json!({"componentType": 5125, "count": 3 * mesh.triangles.len(), "type": "SCALAR"}),
    );
    let mut attributes = json!({"POSITION": pos});
    if let Some(tc) = mesh
        .texcoords
        .as_ref()
        .filter(|tc| tc.iter().all(|t| t[0].is_finite() && t[1].is_finite()))
    {
        let uv = push(
            &mut bin,
            f32s(tc.iter().flatten().map(|&x| x as f32)),
            json!({"componentType": 5126, "count": nv, "type": "VEC2"}),
        );
        attributes["TEXCOORD_0"] = json!(uv);
    }
    let mut targets = Vec::with_capacity(nf);
    for f in &m.positions {
        let d: Vec<[f32; 3]> = f
            .iter()
            .zip(&rest)
            .map(|(p, r)| [p[0] - r[0], p[1] - r[1], p[2] - r[2]])
            .collect();
        let (lo, hi) = bounds(&mut d.iter().copied());
        let a = push(
            &mut bin,
            f32s(d.iter().flatten().copied()),
            json!({"componentType": 5126, "count": nv, "type": "VEC3", "min": lo, "max": hi}),
        );
        targets.push(json!({"POSITION": a}));
    }
    let t0 = m.times.first().copied().unwrap_or(0.0);
    let times: Vec<f32> = m.times.iter().map(|t| (t - t0) as f32).collect();
    let tmin = times.first().copied().unwrap_or(0.0);
    let tmax = times.last().copied().unwrap_or(0.0);
    let input = push(
        &mut bin,
        f32s(times.iter().copied()),
        json!({"componentType": 5126, "count": nf, "type": "SCALAR", "min": [tmin], "max": [tmax]}),
    );
    let output = push(
        &mut bin,
        f32s((0..nf).flat_map(|k| (0..nf).map(move |j| if j == k { 1.0 } else { 0.0 }))),
        json!({"componentType": 5126, "count": nf * nf, "type": "SCALAR"}),
    );
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": "Marrow simulate"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "skin"}],
        "meshes": [{
            "name": "skin",
            "primitives": [{"attributes": attributes, "indices": idx, "mode": 4, "targets": targets}],
            "weights": vec![0.0; nf],
            "extras": {"targetNames": (0..nf).map(|k| format!("frame {k}")).collect::<Vec<_>>()}
        }],
        "animations": [{
            "name": "simulation",
            "samplers": [{"input": input, "output": output, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}]
        }],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
    });
    let mut js = serde_json::to_vec(&doc).map_err(|e| IoError::Export {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    if total > u32::MAX as usize {
        return Err(IoError::Export {
            path: path.to_owned(),
            message: "the motion is over 4 GiB, more than a .glb holds; simulate fewer seconds or write .pc2".into(),
        });
    }
    crate::atomic::write_atomic(path, |w| {
        w.write_all(b"glTF")?;
        w.write_all(&2u32.to_le_bytes())?;
        w.write_all(&(total as u32).to_le_bytes())?;
        w.write_all(&(js.len() as u32).to_le_bytes())?;
        w.write_all(b"JSON")?;
        w.write_all(&js)?;
        w.write_all(&(bin.len() as u32).to_le_bytes())?;
        w.write_all(b"BIN\0")?;
        w.write_all(&bin)
    })
}

/// A `.npz` that `marrow simulate` wrote, read back as the sim crate's recording (times,
/// simulated and skinned positions) for [`marrow_sim::fidelity::compare`]; a clear error
/// where an array is missing or its shape is not the writer's.
pub fn read_motion_npz(path: &Path) -> Result<marrow_sim::Recording> {
    let arrays = crate::npz::read_npz(path)?;
    let bad = |m: String| crate::error::malformed(path, &m);
    let get = |name: &str, dtype: &str| {
        let a = arrays.get(name).ok_or_else(|| {
            bad(format!(
                "no '{name}' array; compare .npz files that marrow simulate wrote"
            ))
        })?;
        if a.dtype != dtype {
            return Err(bad(format!(
                "'{name}' is {} where {dtype} was expected",
                a.dtype
            )));
        }
        Ok(a)
    };
    let times = get("times", "<f8")?;
    let frames = times.shape.first().copied().unwrap_or(0);
    let times = times.f64s();
    let frames_of = |name: &str| -> Result<Vec<Vec<[f32; 3]>>> {
        let a = get(name, "<f4")?;
        let [f, nv, 3] = a.shape[..] else {
            return Err(bad(format!(
                "'{name}' has shape {:?}, not (frames, vertices, 3)",
                a.shape
            )));
        };
        if nv == 0 || f == 0 {
            return Err(bad(format!("'{name}' holds no vertices or no frames")));
        }
        if f != frames || a.data.len() != f * nv * 12 {
            return Err(bad(format!(
                "'{name}' holds {f} frames of {nv} vertices in {} bytes, against {frames} frame times",
                a.data.len()
            )));
        }
        let v = a.f32s();
        Ok(v.chunks_exact(nv * 3)
            .take(f)
            .map(|fr| fr.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect())
            .collect())
    };
    let positions = frames_of("positions")?;
    let kinematic = frames_of("lbs")?;
    if times.len() != frames || times.windows(2).any(|w| !(w[1] > w[0])) {
        return Err(bad("'times' is not an increasing list of seconds".into()));
    }
    Ok(marrow_sim::Recording {
        times,
        positions,
        kinematic,
        iterations: 0,
    })
}
