//! Procedural test shapes and the sample character, made by the project's own code.

use crate::mesh::Mesh;

/// A UV sphere (closed, outward), with texture coordinates (u around, v from the top pole).
pub fn uv_sphere(centre: [f64; 3], radius: f64, segments: u32, rings: u32) -> Mesh {
    ellipsoid(centre, [radius; 3], segments, rings)
}

/// An axis-aligned ellipsoid (closed, outward), with texture coordinates.
pub fn ellipsoid(centre: [f64; 3], radii: [f64; 3], segments: u32, rings: u32) -> Mesh {
    let mut positions = Vec::new();
    let mut texcoords = Vec::new();
    // seam column duplicated so u runs 0..1 without wrapping inside a triangle
    for r in 0..=rings {
        let theta = std::f64::consts::PI * r as f64 / rings as f64;
        for s in 0..=segments {
            // the seam column and the poles repeat positions exactly, so the skin is closed
            let phi = 2.0 * std::f64::consts::PI * (s % segments) as f64 / segments as f64;
            let d = if r == 0 {
                [0.0, 0.0, 1.0]
            } else if r == rings {
                [0.0, 0.0, -1.0]
            } else {
                [
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                ]
            };
            positions.push([
                centre[0] + radii[0] * d[0],
                centre[1] + radii[1] * d[1],
                centre[2] + radii[2] * d[2],
            ]);
            texcoords.push([s as f64 / segments as f64, r as f64 / rings as f64]);
        }
    }
    let row = segments + 1;
    let mut triangles = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let a = r * row + s;
            let b = a + 1;
            let c = a + row;
            let d = c + 1;
            // outward: (a, c, b) and (b, c, d) given theta down, phi counter-clockwise
            if r != 0 {
                triangles.push([a, c, b]);
            }
            if r != rings - 1 {
                triangles.push([b, c, d]);
            }
        }
    }
    Mesh {
        positions,
        triangles,
        texcoords: Some(texcoords),
        normals: None,
        vertex_values: None,
        atlas: None,
    }
}

/// An axis-aligned box from `lo` to `hi` (closed, outward), each face mapped to the whole texture.
pub fn cuboid(lo: [f64; 3], hi: [f64; 3]) -> Mesh {
    let mut m = Mesh::default();
    let mut tc = Vec::new();
    for axis in 0..3 {
        for side in 0..2 {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let w = if side == 0 { lo[axis] } else { hi[axis] };
            let base = m.positions.len() as u32;
            for (a, b) in [(0, 0), (1, 0), (1, 1), (0, 1)] {
                let mut p = [0.0; 3];
                p[axis] = w;
                p[u] = if a == 0 { lo[u] } else { hi[u] };
                p[v] = if b == 0 { lo[v] } else { hi[v] };
                m.positions.push(p);
                tc.push([a as f64, b as f64]);
            }
            // (u, v, axis) is right-handed: counter-clockwise in (u, v) faces +axis
            if side == 1 {
                m.triangles.push([base, base + 1, base + 2]);
                m.triangles.push([base, base + 2, base + 3]);
            } else {
                m.triangles.push([base, base + 2, base + 1]);
                m.triangles.push([base, base + 3, base + 2]);
            }
        }
    }
    m.texcoords = Some(tc);
    m
}

/// The closed surface of a set of unit blocks: `filled[x + nx * (y + ny * z)]` for a
/// `dims` grid of blocks of edge `block`, corner at the origin. Faces between a filled and an
/// empty block (or the outside) become two outward triangles each. No texture coordinates.
pub fn blocks(dims: [usize; 3], filled: &[bool], block: f64) -> Mesh {
    let at = |x: isize, y: isize, z: isize| -> bool {
        if x < 0 || y < 0 || z < 0 {
            return false;
        }
        let (x, y, z) = (x as usize, y as usize, z as usize);
        x < dims[0] && y < dims[1] && z < dims[2] && filled[x + dims[0] * (y + dims[1] * z)]
    };
    let mut m = Mesh::default();
    for z in 0..dims[2] as isize {
        for y in 0..dims[1] as isize {
            for x in 0..dims[0] as isize {
                if !at(x, y, z) {
                    continue;
                }
                let c = [x, y, z];
                for axis in 0..3 {
                    for side in [-1isize, 1] {
                        let mut n = c;
                        n[axis] += side;
                        if at(n[0], n[1], n[2]) {
                            continue;
                        }
                        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                        let w = if side > 0 { c[axis] + 1 } else { c[axis] };
                        let base = m.positions.len() as u32;
                        for (a, b) in [(0, 0), (1, 0), (1, 1), (0, 1)] {
                            let mut p = [0.0; 3];
                            p[axis] = w as f64 * block;
                            p[u] = (c[u] + a) as f64 * block;
                            p[v] = (c[v] + b) as f64 * block;
                            m.positions.push(p);
                        }
                        if side > 0 {
                            m.triangles.push([base, base + 1, base + 2]);
                            m.triangles.push([base, base + 2, base + 3]);
                        } else {
                            m.triangles.push([base, base + 2, base + 1]);
                            m.triangles.push([base, base + 3, base + 2]);
                        }
                    }
                }
            }
        }
    }
    m
}

/// Appends `b` to `a` (a second part of the same skin).
pub fn append(a: &mut Mesh, b: Mesh) {
    let base = a.positions.len() as u32;
    let na = a.positions.len();
    a.positions.extend(b.positions);
    a.triangles
        .extend(b.triangles.iter().map(|t| t.map(|v| v + base)));
    match (&mut a.texcoords, b.texcoords) {
        (Some(ta), Some(tb)) => ta.extend(tb),
        (Some(ta), None) => ta.extend(std::iter::repeat_n([f64::NAN; 2], a.positions.len() - na)),
        (ta @ None, Some(tb)) => {
            let mut v = vec![[f64::NAN; 2]; na];
            v.extend(tb);
            *ta = Some(v);
        }
        (None, None) => {}
    }
}

/// The sample character: a stylised humanoid (head, torso, hips, arms, legs) of overlapping
/// closed ellipsoids, about 1.8 units tall with y up, each part with its own texture
/// coordinates laid side by side in one atlas (part i of 8 in column i % 4, row i / 4).
pub fn humanoid() -> Mesh {
    let parts: [([f64; 3], [f64; 3]); 8] = [
        ([0.0, 1.62, 0.0], [0.11, 0.13, 0.12]),     // head
        ([0.0, 1.28, 0.0], [0.20, 0.24, 0.12]),     // chest
        ([0.0, 0.98, 0.0], [0.17, 0.14, 0.11]),     // hips
        ([-0.36, 1.25, 0.0], [0.22, 0.055, 0.055]), // left arm
        ([0.36, 1.25, 0.0], [0.22, 0.055, 0.055]),  // right arm
        ([-0.10, 0.50, 0.0], [0.075, 0.42, 0.08]),  // left leg
        ([0.10, 0.50, 0.0], [0.075, 0.42, 0.08]),   // right leg
        ([0.0, 1.45, 0.0], [0.05, 0.08, 0.05]),     // neck
    ];
    let mut out = Mesh::default();
    for (i, (c, r)) in parts.into_iter().enumerate() {
        let mut m = ellipsoid(c, r, 32, 16);
        let (cu, cv) = ((i % 4) as f64 * 0.25, (i / 4) as f64 * 0.5);
        if let Some(tc) = &mut m.texcoords {
            for t in tc.iter_mut() {
                *t = [cu + 0.01 + 0.23 * t[0], cv + 0.01 + 0.48 * t[1]];
            }
        }
        append(&mut out, m);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::occupancy::winding_number_direct;

    #[test]
    fn shapes_are_closed_and_outward() {
        for m in [
            uv_sphere([0.0; 3], 1.0, 16, 8),
            cuboid([0.0; 3], [1.0, 2.0, 3.0]),
            blocks([2, 2, 1], &[true, true, true, false], 1.0),
        ] {
            let skin = m.prepare().unwrap();
            assert_eq!(skin.open_edges(), (0, 0));
            let c = [
                0.5 * (skin.lo[0] + skin.hi[0]) * 0.5,
                0.5 * (skin.lo[1] + skin.hi[1]) * 0.5,
                0.5 * (skin.lo[2] + skin.hi[2]),
            ];
            let w = winding_number_direct(&skin, c);
            assert!((w - 1.0).abs() < 1e-9, "winding number {w} inside");
        }
    }
}
