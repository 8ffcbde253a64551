//! Wavefront OBJ import: positions, texture coordinates and normals; polygons fanned into
//! triangles; `o`, `g`, `s`, materials and the rest ignored.
//!
//! OBJ's texture coordinates have v = 0 at the bottom of the image; glTF's (and Marrow's)
//! at the top, so v becomes 1 - v.

use std::collections::HashMap;
use std::path::Path;

use marrow_lattice::Mesh;

use crate::error::{IoError, Result};
use crate::gltf_import::ImportReport;

/// Reads an .obj file.
pub fn load_obj(path: &Path) -> Result<(Mesh, ImportReport)> {
    let bytes = crate::error::read_file(path)?;
    let text = String::from_utf8_lossy(&bytes);
    let err = |line: usize, message: String| IoError::Obj {
        path: path.to_owned(),
        line,
        message,
    };
    let mut pos: Vec<[f64; 3]> = Vec::new();
    let mut tex: Vec<[f64; 2]> = Vec::new();
    let mut nrm: Vec<[f64; 3]> = Vec::new();
    let mut mesh = Mesh::default();
    let mut uvs: Vec<[f64; 2]> = Vec::new();
    let mut normals: Vec<[f64; 3]> = Vec::new();
    let mut index: HashMap<(usize, Option<usize>, Option<usize>), u32> = HashMap::new();
    let (mut any_uv, mut any_normal, mut faces) = (false, false, 0usize);
    for (ln, raw) in text.lines().enumerate() {
        let line = ln + 1;
        let l = raw.split('#').next().unwrap_or("").trim();
        let mut it = l.split_whitespace();
        let Some(tag) = it.next() else { continue };
        let nums = |it: std::str::SplitWhitespace, n: usize| -> Result<Vec<f64>> {
            let v: Vec<f64> = it
                .take(n)
                .map(|s| {
                    s.parse::<f64>()
                        .map_err(|_| err(line, format!("{s:?} is not a number")))
                })
                .collect::<Result<_>>()?;
            if v.len() < n.min(2) {
                return Err(err(line, format!("expected {n} numbers")));
            }
            Ok(v)
        };
        match tag {
            "v" => {
                let v = nums(it, 3)?;
                if v.len() < 3 {
                    return Err(err(line, "a vertex needs x, y and z".into()));
                }
                pos.push([v[0], v[1], v[2]]);
            }
            "vt" => {
                let v = nums(it, 2)?;
                tex.push([v[0], 1.0 - v.get(1).copied().unwrap_or(0.0)]);
            }
            "vn" => {
                let v = nums(it, 3)?;
                if v.len() < 3 {
                    return Err(err(line, "a normal needs x, y and z".into()));
                }
                nrm.push([v[0], v[1], v[2]]);
            }
            "f" => {
                let mut corner = Vec::new();
                for c in it {
                    let mut parts = c.split('/');
                    let resolve = |s: Option<&str>,
                                   n: usize,
                                   what: &str|
                     -> Result<Option<usize>> {
                        match s {
                            None | Some("") => Ok(None),
                            Some(s) => {
                                let i: i64 = s.parse().map_err(|_| {
                                    err(line, format!("{s:?} is not a {what} index"))
                                })?;
                                let k = if i > 0 { i - 1 } else { n as i64 + i };
                                if i == 0 || k < 0 || k >= n as i64 {
                                    return Err(err(line, format!("{what} index {i} is out of range (the file has {n} so far)")));
                                }
                                Ok(Some(k as usize))
                            }
                        }
                    };
                    let p = resolve(parts.next(), pos.len(), "vertex")?
                        .ok_or_else(|| err(line, "a face corner needs a vertex index".into()))?;
                    let t = resolve(parts.next(), tex.len(), "texture coordinate")?;
                    let n = resolve(parts.next(), nrm.len(), "normal")?;
                    let key = (p, t, n);
                    let id = match index.get(&key) {
                        Some(&id) => id,
                        None => {
                            let id = mesh.positions.len() as u32;
                            mesh.positions.push(pos[p]);
                            uvs.push(t.map_or([f64::NAN; 2], |t| tex[t]));
                            normals.push(n.map_or([f64::NAN; 3], |n| nrm[n]));
                            any_uv |= t.is_some();
                            any_normal |= n.is_some();
                            index.insert(key, id);
                            id
                        }
                    };
                    corner.push(id);
                }
                if corner.len() < 3 {
                    return Err(err(
                        line,
                        format!(
                            "a face needs at least 3 corners, this one has {}",
                            corner.len()
                        ),
                    ));
                }
                for k in 1..corner.len() - 1 {
                    mesh.triangles.push([corner[0], corner[k], corner[k + 1]]);
                }
                faces += 1;
            }
            _ => {}
        }
    }
    if mesh.triangles.is_empty() {
        return Err(IoError::NoTriangles {
            path: path.to_owned(),
        });
    }
    mesh.texcoords = any_uv.then_some(uvs);
    mesh.normals = any_normal.then_some(normals);
    let report = ImportReport {
        primitives: 1,
        primitives_without_texcoords: usize::from(!any_uv),
        ..Default::default()
    };
    let _ = faces;
    Ok((mesh, report))
}
