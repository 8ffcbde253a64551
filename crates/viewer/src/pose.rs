//! A moving skin: the rest vertices at new positions, with normals recomputed from the
//! moved triangles (area-weighted, as the rest normals are), for the 3D view while a
//! simulation plays.

use crate::gpu_data::Vertex;

/// `rest` moved to `positions` (one a vertex, in order): texture coordinates kept, normals
/// the area-weighted mean of the moved faces in `triangles` around each vertex (a vertex of
/// no triangle keeps its rest normal).
pub fn moved_vertices(rest: &[Vertex], triangles: &[u32], positions: &[[f32; 3]]) -> Vec<Vertex> {
    use glam::Vec3;
    let mut acc = vec![Vec3::ZERO; rest.len()];
    for t in triangles.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
        let [pa, pb, pc] = [a, b, c].map(|i| Vec3::from_array(positions[i]));
        // the cross product's length is twice the area: area weighting for free
        let n = (pb - pa).cross(pc - pa);
        acc[a] += n;
        acc[b] += n;
        acc[c] += n;
    }
    rest.iter()
        .zip(positions)
        .zip(acc)
        .map(|((r, p), n)| Vertex {
            position: *p,
            normal: if n.length_squared() > 0.0 {
                n.normalize().to_array()
            } else {
                r.normal
            },
            uv: r.uv,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rotated_triangle_turns_its_normal() {
        let rest = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]].map(|p| Vertex {
            position: p,
            normal: [0.0, 0.0, 1.0],
            uv: [0.5, 0.5],
        });
        // turned a quarter about x: z goes to -y
        let moved = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        let v = moved_vertices(&rest, &[0, 1, 2], &moved);
        for x in &v {
            assert_eq!(x.normal, [0.0, -1.0, 0.0]);
            assert_eq!(x.uv, [0.5, 0.5]);
        }
        assert_eq!(v[2].position, [0.0, 0.0, 1.0]);
    }
}
