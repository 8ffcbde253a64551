//! The attach channel's default from the skeleton: a map painted by how near the skin lies
//! to a bone.
//!
//! Where the skin is close to a bone (fingers, shins, the skull's thin scalp) there is little
//! flesh to move, and it follows the skinning; where it lies far from every bone (a belly, a
//! seat) it is free to jiggle. The map is a starting point the artist paints on like any
//! other: the bones' own cores are held whatever it says ([`crate::Body`] takes the larger
//! of the channel and what the bones hold, `hold.rs`). A leaf bone's part (a head, a hand,
//! a foot: the skin weighted [`crate::LEAF_HOLD`] or more on leaf bones) is 1, as the
//! bones hold it.

use glam::DVec3;
use marrow_lattice::{closest_on_triangle, raster_triangle, MapImage, Mesh};
use rayon::prelude::*;

use crate::rig::{segment_distance, Rig};

/// Skin within this fraction of the bounding box's longest side from a bone is attached
/// fully (1).
pub const ATTACH_NEAR: f64 = 0.03;
/// Skin farther than this fraction from every bone is free (0); linear in between.
pub const ATTACH_FAR: f64 = 0.06;

/// The attach value (in [0, 1]) of a skin point at distance `d` from the nearest bone, on a
/// body whose bounding box's longest side is `size`.
pub fn attach_at(d: f64, size: f64) -> f64 {
    let (near, far) = (ATTACH_NEAR * size, ATTACH_FAR * size);
    ((far - d) / (far - near)).clamp(0.0, 1.0)
}

/// A `width` x `height` attach map of `mesh` (world units, its texture coordinates) from
/// `rig`'s bones in the rest pose: each texel the value of [`attach_at`] at the skin point
/// under it, texels no triangle covers filled from their neighbours (two texels out, so that
/// bilinear samples across a seam read painted values). None without texture coordinates
/// or a skeleton.
pub fn attach_map_from_skeleton(
    rig: &Rig,
    mesh: &Mesh,
    width: u32,
    height: u32,
) -> Option<MapImage> {
    if !mesh.has_paint_uv() || !rig.has_skeleton() || width == 0 || height == 0 {
        return None;
    }
    let segments = rig.bone_segments();
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in &mesh.positions {
        lo = lo.min(DVec3::from_array(*p));
        hi = hi.max(DVec3::from_array(*p));
    }
    let size = (hi - lo).max_element();
    // each vertex's weight on leaf bones: a leaf bone's part is held whole, as the body
    // holds it (crate::LEAF_HOLD)
    let leaf = rig.leaf_joints();
    let leaf_weight: Vec<f64> = (0..mesh.positions.len())
        .map(|v| {
            rig.vertices
                .get(v)
                .map_or(0.0, |vs| crate::hold::leaf_weight(&leaf, &vs.influences))
        })
        .collect();
    let mut points: Vec<(u32, [f64; 3], f64)> = Vec::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let Some(uv) = mesh.paint_uv(t) else {
            continue;
        };
        let p = tri.map(|v| mesh.positions[v as usize]);
        let w = tri.map(|v| leaf_weight[v as usize]);
        raster_triangle(width, height, uv, p, |i, s| {
            let b = closest_on_triangle(s, p[0], p[1], p[2]);
            points.push((i, s, b[0] * w[0] + b[1] * w[1] + b[2] * w[2]))
        });
    }
    let values: Vec<(u32, f32)> = points
        .par_iter()
        .map(|&(i, s, leaf)| {
            if leaf >= crate::hold::LEAF_HOLD {
                return (i, 1.0);
            }
            let s = DVec3::from_array(s);
            let d = segments
                .iter()
                .map(|&(a, b)| segment_distance(s, a, b))
                .fold(f64::INFINITY, f64::min);
            (i, attach_at(d, size) as f32)
        })
        .collect();
    let n = width as usize * height as usize;
    let mut texels = vec![0.0f32; n];
    let mut covered = vec![false; n];
    // a texel two triangles cover takes the larger value (attached wins at a seam)
    for (i, v) in values {
        let (t, c) = (&mut texels[i as usize], &mut covered[i as usize]);
        *t = if *c { t.max(v) } else { v };
        *c = true;
    }
    dilate(width, height, &mut texels, &mut covered, 2);
    MapImage::new(width, height, texels).ok()
}

/// Fills uncovered texels with the mean of their covered 4-neighbours, `rings` times.
fn dilate(width: u32, height: u32, texels: &mut [f32], covered: &mut [bool], rings: usize) {
    let (w, h) = (width as i64, height as i64);
    for _ in 0..rings {
        let mut fill = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let i = (x + w * y) as usize;
                if covered[i] {
                    continue;
                }
                let (mut sum, mut k) = (0.0f32, 0);
                for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                    let j = ((x + dx).rem_euclid(w) + w * (y + dy).rem_euclid(h)) as usize;
                    if covered[j] {
                        sum += texels[j];
                        k += 1;
                    }
                }
                if k > 0 {
                    fill.push((i, sum / k as f32));
                }
            }
        }
        for (i, v) in fill {
            texels[i] = v;
            covered[i] = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::{Joint, RigNode};

    #[test]
    fn the_value_falls_from_one_to_zero_between_the_two_distances() {
        assert_eq!(attach_at(0.0, 2.0), 1.0);
        assert_eq!(attach_at(0.06, 2.0), 1.0);
        assert!((attach_at(0.09, 2.0) - 0.5).abs() < 1e-12);
        assert_eq!(attach_at(0.12, 2.0), 0.0);
        assert_eq!(attach_at(5.0, 2.0), 0.0);
    }

    #[test]
    fn texels_near_the_bone_are_attached_and_far_ones_free() {
        // one quad in the plane z = 0 from x = 0 to 1, y = 0 to 1, its texture the unit square;
        // a bone along x at y = 0, z = 0 from x = 0 to 1; the box's longest side is 1, so
        // skin within 0.03 of the bone is 1 and beyond 0.06 is 0
        let mesh = Mesh {
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            texcoords: Some(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]),
            normals: None,
            vertex_values: None,
            atlas: None,
        };
        let rig = Rig {
            nodes: vec![
                RigNode::translated("root", None, glam::DVec3::ZERO),
                RigNode::translated("tip", Some(0), glam::DVec3::X),
            ],
            joints: vec![
                Joint {
                    node: 0,
                    inverse_bind: glam::DMat4::IDENTITY,
                    bone: true,
                },
                Joint {
                    node: 1,
                    inverse_bind: glam::DMat4::from_translation(glam::DVec3::new(-1.0, 0.0, 0.0)),
                    bone: true,
                },
            ],
            ..Rig::default()
        };
        let map = attach_map_from_skeleton(&rig, &mesh, 100, 100).unwrap();
        // row y has its centre at v = (y + 0.5) / 100, the skin point at that height
        for y in 0..100u32 {
            let d = (y as f64 + 0.5) / 100.0;
            let want = attach_at(d, 1.0) as f32;
            for x in [0u32, 37, 99] {
                let got = map.texels[(x + 100 * y) as usize];
                assert!(
                    (got - want).abs() < 1e-6,
                    "texel ({x}, {y}): {got} against {want}"
                );
            }
        }
        assert_eq!(map.texels[50], 1.0);
        assert_eq!(map.texels[50 + 100 * 80], 0.0);
        assert!(attach_map_from_skeleton(&Rig::default(), &mesh, 8, 8).is_none());
    }
}
