//! The skin mesh, independent of any file format, and the derived data the lattice needs.

use std::collections::HashMap;

use rayon::prelude::*;

use crate::atlas::Atlas;
use crate::error::{LatticeError, Result};

/// A triangle mesh in world space (at rest), in SPEC 1's triangle order.
///
/// Texture coordinates and normals are per vertex; a vertex of a part without them carries
/// NaN (for example a primitive without TEXCOORD_0 in a file where others have it).
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    /// Vertex positions, world units.
    pub positions: Vec<[f64; 3]>,
    /// Triangles as vertex indices; their order breaks SPEC 5's ties.
    pub triangles: Vec<[u32; 3]>,
    /// TEXCOORD_0 per vertex (glTF convention: (0, 0) is the top-left of the image).
    pub texcoords: Option<Vec<[f64; 2]>>,
    /// Unit vertex normals (for `NormalMode::Mesh`); area-weighted normals are used where absent.
    pub normals: Option<Vec<[f64; 3]>>,
    /// Per-vertex values `t` in [0, 1] (for example COLOR_0's first channel), for vertex painting.
    pub vertex_values: Option<Vec<f32>>,
    /// A texture space generated for painting ([`Atlas`]): where present, image maps are
    /// painted, registered and drawn through it rather than through `texcoords` (which the
    /// mesh keeps for its own textures).
    pub atlas: Option<Atlas>,
}

/// The mesh checked and prepared for the lattice: degenerate triangles skipped (SPEC 1).
#[derive(Debug, Clone)]
pub struct Skin {
    /// The mesh as given.
    pub mesh: Mesh,
    /// Indices (into `mesh.triangles`) of the triangles with non-zero area, in order.
    pub kept: Vec<u32>,
    /// Bounding box of the vertices referenced by kept triangles.
    pub lo: [f64; 3],
    /// See `lo`.
    pub hi: [f64; 3],
    /// Length of the bounding box's diagonal (SPEC 5's tie scale).
    pub diagonal: f64,
    /// Unit face normal per mesh triangle (zero for skipped ones).
    pub face_normals: Vec<[f64; 3]>,
    /// Unit vertex normal per vertex (given ones, else area-weighted over welded positions).
    pub vertex_normals: Vec<[f64; 3]>,
    /// Welded vertex id per vertex (vertices with bit-identical positions share one).
    pub weld: Vec<u32>,
    /// Number of welded vertices.
    pub welded_count: usize,
    /// Number of triangles skipped as degenerate.
    pub degenerate: usize,
}

#[inline]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
#[inline]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
/// `a / |a|`, or `None` where `|a|` is zero (or not finite).
#[inline]
pub(crate) fn try_normalize(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = norm(a);
    if n > 0.0 && n.is_finite() {
        Some([a[0] / n, a[1] / n, a[2] / n])
    } else {
        None
    }
}

impl Mesh {
    /// The texture coordinates image maps are painted in at triangle `t`'s corners: the
    /// generated atlas's where there is one, else TEXCOORD_0's; `None` where neither lays
    /// the triangle out.
    #[inline]
    pub fn paint_uv(&self, t: usize) -> Option<[[f64; 2]; 3]> {
        match (&self.atlas, &self.texcoords) {
            (Some(a), _) => a.triangle_uv(t),
            (None, Some(tc)) => Some(self.triangles[t].map(|v| tc[v as usize])),
            (None, None) => None,
        }
    }

    /// Whether image maps can be laid on the mesh (it has texture coordinates or an atlas).
    pub fn has_paint_uv(&self) -> bool {
        self.atlas.is_some() || self.texcoords.is_some()
    }

    /// Checks the mesh and prepares it (SPEC 1: zero-area triangles are skipped everywhere).
    pub fn prepare(self) -> Result<Skin> {
        let nv = self.positions.len();
        if self.triangles.is_empty() {
            return Err(LatticeError::NoTriangles);
        }
        for (what, len) in [
            (
                "texture coordinates",
                self.texcoords.as_ref().map(|v| v.len()),
            ),
            ("normals", self.normals.as_ref().map(|v| v.len())),
            (
                "vertex values",
                self.vertex_values.as_ref().map(|v| v.len()),
            ),
        ] {
            if let Some(len) = len {
                if len != nv {
                    return Err(LatticeError::AttributeLength {
                        what,
                        got: len,
                        expected: nv,
                    });
                }
            }
        }
        if let Some(a) = &self.atlas {
            a.check(&self.triangles, nv)?;
        }
        // the checks and each triangle's normal in parallel; an error names the first
        // offending triangle, as a loop in order would
        if let Some(t) = self
            .triangles
            .par_iter()
            .position_first(|tri| tri.iter().any(|&v| v as usize >= nv))
        {
            let vertex = *self.triangles[t]
                .iter()
                .find(|&&v| v as usize >= nv)
                .expect("the triangle found has an index out of range");
            return Err(LatticeError::BadIndex {
                triangle: t,
                vertex,
                vertices: nv,
            });
        }
        let bad_position =
            |p: [f64; 3]| !p.iter().all(|x| x.is_finite()) || p.iter().any(|x| x.abs() > 1e150);
        if let Some(t) = self.triangles.par_iter().position_first(|tri| {
            tri.iter()
                .any(|&v| bad_position(self.positions[v as usize]))
        }) {
            for &v in &self.triangles[t] {
                let p = self.positions[v as usize];
                if !p.iter().all(|x| x.is_finite()) {
                    return Err(LatticeError::NonFinitePosition {
                        vertex: v as usize,
                        position: p,
                    });
                }
                if p.iter().any(|x| x.abs() > 1e150) {
                    return Err(LatticeError::PositionTooLarge {
                        vertex: v as usize,
                        position: p,
                    });
                }
            }
        }
        // each triangle's unit face normal, and whether it has non-zero area (a degenerate
        // one keeps a zero normal)
        let (face_normals, keep): (Vec<[f64; 3]>, Vec<bool>) = self
            .triangles
            .par_iter()
            .map(|tri| {
                let [a, b, c] = tri.map(|v| self.positions[v as usize]);
                let cr = cross(sub(b, a), sub(c, a));
                let e2 = dot(sub(b, a), sub(b, a))
                    .max(dot(sub(c, a), sub(c, a)))
                    .max(dot(sub(c, b), sub(c, b)));
                // zero area up to rounding: |(B-A) x (C-A)| <= 1e-12 (longest edge)^2
                if norm(cr) > 1e-12 * e2.max(1e-300) {
                    (try_normalize(cr).unwrap_or([0.0; 3]), true)
                } else {
                    ([0.0; 3], false)
                }
            })
            .unzip();
        let kept: Vec<u32> = (0..keep.len() as u32)
            .into_par_iter()
            .filter(|&t| keep[t as usize])
            .collect();
        drop(keep);
        let mut referenced = vec![false; nv];
        for &t in &kept {
            for &v in &self.triangles[t as usize] {
                referenced[v as usize] = true;
            }
        }
        if kept.is_empty() {
            return Err(LatticeError::AllDegenerate(self.triangles.len()));
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (v, p) in self.positions.iter().enumerate() {
            if referenced[v] {
                for a in 0..3 {
                    lo[a] = lo[a].min(p[a]);
                    hi[a] = hi[a].max(p[a]);
                }
            }
        }
        let diagonal = norm(sub(hi, lo));
        // weld by exact position: glTF splits vertices at UV seams and hard edges
        // (a fast hash: the keys are the file's own positions, hashed once each; with the
        // default SipHash, the map's hashing and probing were this loop's samples in `perf`)
        let mut ids: rustc_hash::FxHashMap<[u64; 3], u32> =
            HashMap::with_capacity_and_hasher(nv, Default::default());
        let weld: Vec<u32> = self
            .positions
            .iter()
            .map(|p| {
                let key = p.map(|x| (if x == 0.0 { 0.0 } else { x }).to_bits());
                let next = ids.len() as u32;
                *ids.entry(key).or_insert(next)
            })
            .collect();
        let welded_count = ids.len();
        let mut acc = vec![[0.0f64; 3]; welded_count];
        for &t in &kept {
            let tri = self.triangles[t as usize];
            let [a, b, c] = tri.map(|v| self.positions[v as usize]);
            let cr = cross(sub(b, a), sub(c, a));
            for &v in &tri {
                let w = &mut acc[weld[v as usize] as usize];
                for a in 0..3 {
                    w[a] += cr[a];
                }
            }
        }
        let vertex_normals = (0..nv)
            .into_par_iter()
            .map(|v| {
                let given = self
                    .normals
                    .as_ref()
                    .map(|n| n[v])
                    .filter(|n| n.iter().all(|x| x.is_finite()))
                    .and_then(try_normalize);
                given
                    .or_else(|| try_normalize(acc[weld[v] as usize]))
                    .unwrap_or([0.0; 3])
            })
            .collect();
        let degenerate = self.triangles.len() - kept.len();
        Ok(Skin {
            mesh: self,
            kept,
            lo,
            hi,
            diagonal,
            face_normals,
            vertex_normals,
            weld,
            welded_count,
            degenerate,
        })
    }
}

impl Skin {
    /// Corner positions of mesh triangle `t`.
    #[inline]
    pub fn corners(&self, t: u32) -> [[f64; 3]; 3] {
        self.mesh.triangles[t as usize].map(|v| self.mesh.positions[v as usize])
    }

    /// Number of (welded) edges used by exactly one kept triangle, and by more than two:
    /// a closed manifold skin has neither.
    pub fn open_edges(&self) -> (usize, usize) {
        let mut count: HashMap<(u32, u32), u32> = HashMap::new();
        for &t in &self.kept {
            let w = self.mesh.triangles[t as usize].map(|v| self.weld[v as usize]);
            for e in 0..3 {
                let (a, b) = (w[e], w[(e + 1) % 3]);
                *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        let boundary = count.values().filter(|&&c| c == 1).count();
        let nonmanifold = count.values().filter(|&&c| c > 2).count();
        (boundary, nonmanifold)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_triangles_are_skipped_and_counted() {
        let m = Mesh {
            positions: vec![
                [0.0; 3],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [2.0, 0.0, 0.0],
                [9.0; 3],
            ],
            triangles: vec![[0, 1, 2], [0, 1, 3], [4, 4, 4]],
            ..Default::default()
        };
        let s = m.prepare().unwrap();
        assert_eq!(s.kept, vec![0]);
        assert_eq!(s.degenerate, 2);
        // the bounding box ignores vertices only degenerate triangles use
        assert_eq!(s.hi, [1.0, 1.0, 0.0]);
        assert_eq!(s.face_normals[0], [0.0, 0.0, 1.0]);
    }

    #[test]
    fn bad_input_is_refused() {
        let nan = Mesh {
            positions: vec![[0.0; 3], [f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]],
            triangles: vec![[0, 1, 2]],
            ..Default::default()
        };
        assert!(matches!(
            nan.prepare(),
            Err(LatticeError::NonFinitePosition { vertex: 1, .. })
        ));
        // a real triangle far out: its area overflows, and the message says so (it used to
        // read "every triangle has zero area")
        let far = Mesh {
            positions: vec![[0.0; 3], [1e200, 0.0, 0.0], [0.0, 1e200, 0.0]],
            triangles: vec![[0, 1, 2]],
            ..Default::default()
        };
        let e = far.prepare().unwrap_err();
        assert!(matches!(
            e,
            LatticeError::PositionTooLarge { vertex: 1, .. }
        ));
        assert!(e.to_string().contains("scale the mesh down"), "{e}");
        // large but representable: kept
        let big = Mesh {
            positions: vec![[0.0; 3], [1e140, 0.0, 0.0], [0.0, 1e140, 0.0]],
            triangles: vec![[0, 1, 2]],
            ..Default::default()
        };
        assert_eq!(big.prepare().unwrap().kept, vec![0]);
        let idx = Mesh {
            positions: vec![[0.0; 3]],
            triangles: vec![[0, 1, 2]],
            ..Default::default()
        };
        assert!(matches!(idx.prepare(), Err(LatticeError::BadIndex { .. })));
        assert_eq!(
            Mesh::default().prepare().unwrap_err(),
            LatticeError::NoTriangles
        );
    }
}
