//! Picking: from a pixel to the skin under it, exact to the triangle (a CPU ray cast through
//! the lattice crate's BVH, skipping what a cross-section cuts away).

use marrow_lattice::{Bvh, Skin};

use crate::camera::Camera;
use crate::view::Cut;

/// What lies under a pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pick {
    /// The point on the skin (world).
    pub world: [f64; 3],
    /// Mesh triangle index.
    pub triangle: u32,
    /// Barycentric coordinates on it.
    pub bary: [f64; 3],
    /// TEXCOORD_0 there (NaN where the part has none).
    pub uv: [f64; 2],
    /// The skin's interpolated normal there (unit).
    pub normal: [f64; 3],
}

/// Ray casts against one skin.
pub struct Picker {
    bvh: Bvh,
}

impl Picker {
    /// A picker for `skin` (builds its BVH).
    pub fn new(skin: &Skin) -> Picker {
        Picker {
            bvh: Bvh::new(skin),
        }
    }

    /// The hierarchy (for the brush's reach queries).
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    /// The skin under pixel `(x, y)` of a viewport of `size` seen by `camera`, skipping the
    /// part `cut` removes.
    pub fn pick(
        &self,
        skin: &Skin,
        camera: &Camera,
        pixel: [f32; 2],
        size: [u32; 2],
        cut: Option<Cut>,
    ) -> Option<Pick> {
        let (o, d) = camera.ray(pixel, size);
        let hit = self
            .bvh
            .raycast(o, d, &|p| cut.is_none_or(|c| !c.removes(p)))?;
        Some(pick_at(skin, hit.point, hit.triangle, hit.bary))
    }

    /// [`Picker::pick`] against the skin moved to `moved` (mesh vertex order, world, as the
    /// 3D view draws it while the simulation plays): the nearest hit among the kept
    /// triangles (every one tried: a moving skin has no hierarchy), given back on the rest
    /// skin (its point, normal and texture coordinates there), which is where dabs paint.
    pub fn pick_moved(
        &self,
        skin: &Skin,
        moved: &[[f32; 3]],
        camera: &Camera,
        pixel: [f32; 2],
        size: [u32; 2],
        cut: Option<Cut>,
    ) -> Option<Pick> {
        let (o, d) = camera.ray(pixel, size);
        let (o, d) = (glam::DVec3::from_array(o), glam::DVec3::from_array(d));
        let at = |v: u32| moved[v as usize].map(f64::from);
        let mut best: Option<(f64, u32, [f64; 3])> = None;
        for &t in &skin.kept {
            let [a, b, c] = skin.mesh.triangles[t as usize];
            let [pa, pb, pc] = [a, b, c].map(|v| glam::DVec3::from_array(at(v)));
            // Moller-Trumbore, both faces
            let (e1, e2) = (pb - pa, pc - pa);
            let q = d.cross(e2);
            let det = e1.dot(q);
            if det.abs() < 1e-300 {
                continue;
            }
            let s = (o - pa) / det;
            let u = s.dot(q);
            let r = s.cross(e1);
            let v = d.dot(r);
            let dist = e2.dot(r);
            if u < 0.0 || v < 0.0 || u + v > 1.0 || dist <= 0.0 {
                continue;
            }
            if best.is_some_and(|(bd, _, _)| bd <= dist) {
                continue;
            }
            let p = o + dist * d;
            if cut.is_some_and(|c| c.removes(p.to_array())) {
                continue;
            }
            best = Some((dist, t, [1.0 - u - v, u, v]));
        }
        let (_, triangle, bary) = best?;
        let tri = skin.mesh.triangles[triangle as usize];
        let mut world = [0.0; 3];
        for c in 0..3 {
            for a in 0..3 {
                world[a] += bary[c] * skin.mesh.positions[tri[c] as usize][a];
            }
        }
        Some(pick_at(skin, world, triangle, bary))
    }
}

/// The pick at `world` on `triangle` at `bary`: texture coordinates and the normal
/// interpolated there (the face normal where the vertex normals cancel).
fn pick_at(skin: &Skin, world: [f64; 3], triangle: u32, bary: [f64; 3]) -> Pick {
    let tri = skin.mesh.triangles[triangle as usize];
    let corners = skin.mesh.paint_uv(triangle as usize);
    let mut uv = [0.0; 2];
    let mut n = [0.0; 3];
    for c in 0..3 {
        let v = tri[c] as usize;
        match &corners {
            Some(t) => {
                for a in 0..2 {
                    uv[a] += bary[c] * t[c][a];
                }
            }
            None => uv = [f64::NAN; 2],
        }
        for a in 0..3 {
            n[a] += bary[c] * skin.vertex_normals[v][a];
        }
    }
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let normal = if len > 0.0 {
        n.map(|x| x / len)
    } else {
        skin.face_normals[triangle as usize]
    };
    Pick {
        world,
        triangle,
        bary,
        uv,
        normal,
    }
}
