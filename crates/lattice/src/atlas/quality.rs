//! How good an atlas is: triangles left out, texels under two triangles, the share of the
//! map used, and how far each triangle's texel density strays from the mean.

use super::charts::triangle_area;
use super::flat::area_2d;
use super::{coverage, Atlas, Coverage};
use crate::mesh::Skin;

/// What [`Atlas::quality`] measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quality {
    /// Kept triangles the atlas leaves without coordinates, or with a corner outside the
    /// map.
    pub missing: usize,
    /// The coverage of the atlas's triangles at its own size.
    pub coverage: Coverage,
    /// The smallest and the largest of the triangles' texel area over 3D area, each over
    /// the mean of all (the area-weighted mean: total texels over total area).
    pub stretch: [f64; 2],
}

impl Atlas {
    /// Measures the atlas on the skin it was made for.
    pub fn quality(&self, skin: &Skin) -> Quality {
        let [w, h] = self.size.map(|s| s as f64);
        let mut missing = 0;
        let mut ratios = Vec::with_capacity(skin.kept.len());
        let (mut texels, mut area) = (0.0, 0.0);
        for &t in &skin.kept {
            let Some(q) = self.triangle_uv(t as usize) else {
                missing += 1;
                continue;
            };
            if q.iter().flatten().any(|&x| !(0.0..=1.0).contains(&x)) {
                missing += 1;
            }
            let a2 = area_2d(&q.map(|c| [c[0] * w, c[1] * h]));
            let a3 = triangle_area(skin, t as usize);
            texels += a2;
            area += a3;
            ratios.push(a2 / a3);
        }
        let mean = texels / area;
        let stretch = ratios.iter().fold([f64::INFINITY, 0.0f64], |[lo, hi], &r| {
            [lo.min(r / mean), hi.max(r / mean)]
        });
        let coverage = coverage(
            self.size[0],
            self.size[1],
            skin.kept
                .iter()
                .filter_map(|&t| self.triangle_uv(t as usize)),
        );
        Quality {
            missing,
            coverage,
            stretch,
        }
    }
}
