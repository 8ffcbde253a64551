//! Carrying a map into a generated atlas: each texel the atlas's triangles reach (their
//! chart margins included) takes the old map's bilinear sample at the same surface point,
//! read through the texture coordinates the skin paints in now.

use super::{Atlas, MARGIN};
use crate::maps::{raster_triangle_margin, MapImage};
use crate::mesh::Skin;

/// `map`, painted on `skin` through its present texture coordinates
/// ([`crate::Mesh::paint_uv`]), carried into `atlas`: a map of the atlas's size. Texels no
/// triangle reaches (between charts) take the old map's mean.
pub fn resample(skin: &Skin, map: &MapImage, atlas: &Atlas) -> MapImage {
    let [w, h] = atlas.size;
    let mean = map.texels.iter().map(|&t| t as f64).sum::<f64>() / map.texels.len() as f64;
    let mut out = MapImage::filled(w, h, mean as f32);
    for &t in &skin.kept {
        let t = t as usize;
        let (Some(to), Some(from)) = (atlas.triangle_uv(t), skin.mesh.paint_uv(t)) else {
            continue;
        };
        // the old coordinates ride as the "point" the raster interpolates
        let p = from.map(|u| [u[0], u[1], 0.0]);
        raster_triangle_margin(w, h, to, p, atlas.border[t], MARGIN, |i, q| {
            out.texels[i as usize] = map.sample([q[0], q[1]]) as f32;
        });
    }
    out
}
