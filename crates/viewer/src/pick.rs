//! Picking: from a pixel to the skin under it, exact to the triangle (a CPU ray cast through
//! the lattice crate's BVH, skipping what a cross-section cuts away).

use marrow_lattice::{Bvh, Skin};

use crate::camera::Camera;
use crate::scene::Cut;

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
        let tri = skin.mesh.triangles[hit.triangle as usize];
        let mut uv = [0.0; 2];
        let mut n = [0.0; 3];
        for c in 0..3 {
            let v = tri[c] as usize;
            if let Some(t) = &skin.mesh.texcoords {
                for a in 0..2 {
                    uv[a] += hit.bary[c] * t[v][a];
                }
            } else {
                uv = [f64::NAN; 2];
            }
            for a in 0..3 {
                n[a] += hit.bary[c] * skin.vertex_normals[v][a];
            }
        }
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let normal = if len > 0.0 {
            n.map(|x| x / len)
        } else {
            skin.face_normals[hit.triangle as usize]
        };
        Some(Pick {
            world: hit.point,
            triangle: hit.triangle,
            bary: hit.bary,
            uv,
            normal,
        })
    }
}
