//! SPEC section 2: occupancy by the generalized winding number, computed exactly on the grid.
//!
//! The winding number `w` of the skin `S` is found as `w_S = w_{S+C} - w_C`, where `C` is a
//! cap: a fan of triangles over every boundary loop of `S` (from the loop's centroid), so
//! that the chain `S + C` is closed. The winding number of a closed chain is an integer, the
//! signed count of its crossings with a ray; along each grid row (a line parallel to x
//! through site centres) those crossings are found by rasterizing every triangle's
//! projection on the yz plane with exact orientation predicates and a top-left rule, so no
//! crossing is lost or counted twice at shared edges and vertices. The cap's winding number
//! is the exact sum of its triangles' solid angles (only needed for open skins, and skipped
//! per boundary loop where a bound shows it cannot change the decision `w >= 0.5`).
//!
//! For closed skins this is exact and costs one pass over the grid; for open skins the cost
//! grows with the number of boundary edges near each site.

use std::collections::HashMap;

use rayon::prelude::*;

use crate::grid::Grid;
use crate::mesh::{cross, dot, norm, sub, Skin};

/// One crossing of a grid row with a triangle.
#[derive(Clone, Copy)]
struct Crossing {
    row: u32,
    x: f64,
    sign: i32,
}

/// The cap over one connected set of boundary loops.
struct CapPart {
    centre: [f64; 3],
    radius: f64,
    area: f64,
    tris: std::ops::Range<usize>,
}

/// What the occupancy pass found.
#[derive(Debug, Clone, Copy, Default)]
pub struct OccupancyStats {
    /// Net boundary edges of the skin (0 for a closed, consistently oriented skin).
    pub boundary_edges: usize,
    /// Triangles of the cap that closes them.
    pub cap_triangles: usize,
    /// Row crossings found.
    pub crossings: usize,
}

#[inline]
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    robust::orient2d(
        robust::Coord { x: a[0], y: a[1] },
        robust::Coord { x: b[0], y: b[1] },
        robust::Coord { x: c[0], y: c[1] },
    )
}

/// Whether a point on the edge line counts as inside (a symbolic perturbation of the query
/// point by (+1, +delta) in (y, z)): exactly one of `d` and `-d` is top-left.
#[inline]
fn top_left(d: [f64; 2]) -> bool {
    d[1] < 0.0 || (d[1] == 0.0 && d[0] > 0.0)
}

/// Signed solid angle of triangle (a, b, c) seen from p (Van Oosterom and Strackee).
#[inline]
pub(crate) fn solid_angle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let (a, b, c) = (sub(a, p), sub(b, p), sub(c, p));
    let (la, lb, lc) = (norm(a), norm(b), norm(c));
    let num = dot(a, cross(b, c));
    let den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la;
    2.0 * num.atan2(den)
}

/// Generalized winding number of the skin at point `p`, by direct summation (slow; for tests).
pub fn winding_number_direct(skin: &Skin, p: [f64; 3]) -> f64 {
    skin.kept
        .iter()
        .map(|&t| {
            let [a, b, c] = skin.corners(t);
            solid_angle(p, a, b, c)
        })
        .sum::<f64>()
        / (4.0 * std::f64::consts::PI)
}

/// Builds the cap triangles that close the skin's boundary loops.
fn build_cap(skin: &Skin) -> (Vec<[[f64; 3]; 3]>, Vec<CapPart>, usize) {
    let mut pos = vec![[0.0; 3]; skin.welded_count];
    for (v, &w) in skin.weld.iter().enumerate() {
        pos[w as usize] = skin.mesh.positions[v];
    }
    // every edge of every triangle as its welded ends in increasing order, +1 where the
    // triangle runs it that way and -1 where it runs it back; sorted (in parallel), each
    // edge's sum is its net count: 0 on a closed, consistently oriented skin
    // (an indexed iterator, collected in place: a flat map's pieces were joined on one core)
    let mut uses: Vec<(u64, i32)> = (0..skin.kept.len() * 3)
        .into_par_iter()
        .map(|i| {
            let tri = skin.mesh.triangles[skin.kept[i / 3] as usize];
            let e = i % 3;
            let (a, b) = (
                skin.weld[tri[e] as usize] as u64,
                skin.weld[tri[(e + 1) % 3] as usize] as u64,
            );
            if a < b {
                (a << 32 | b, 1)
            } else {
                (b << 32 | a, -1)
            }
        })
        .collect();
    uses.par_sort_unstable_by_key(|u| u.0);
    // directed boundary edges a -> b with multiplicity
    let mut edges: Vec<(u32, u32, i32)> = uses
        .chunk_by(|u, v| u.0 == v.0)
        .filter_map(|run| {
            let c: i32 = run.iter().map(|u| u.1).sum();
            let (a, b) = ((run[0].0 >> 32) as u32, run[0].0 as u32);
            match c.cmp(&0) {
                std::cmp::Ordering::Equal => None,
                std::cmp::Ordering::Greater => Some((a, b, c)),
                std::cmp::Ordering::Less => Some((b, a, -c)),
            }
        })
        .collect();
    drop(uses);
    edges.sort_unstable();
    let boundary_edges = edges.iter().map(|e| e.2 as usize).sum();
    if edges.is_empty() {
        return (Vec::new(), Vec::new(), 0);
    }
    // connected parts of the boundary (union-find over welded vertices)
    let mut parent: HashMap<u32, u32> = HashMap::new();
    fn find(parent: &mut HashMap<u32, u32>, x: u32) -> u32 {
        let mut r = x;
        while let Some(&p) = parent.get(&r) {
            if p == r {
                break;
            }
            r = p;
        }
        let mut y = x;
        while y != r {
            let p = parent[&y];
            parent.insert(y, r);
            y = p;
        }
        r
    }
    for &(a, b, _) in &edges {
        parent.entry(a).or_insert(a);
        parent.entry(b).or_insert(b);
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent.insert(ra.max(rb), ra.min(rb));
        }
    }
    let mut groups: HashMap<u32, Vec<(u32, u32, i32)>> = HashMap::new();
    for &e in &edges {
        let r = find(&mut parent, e.0);
        groups.entry(r).or_default().push(e);
    }
    let mut keys: Vec<u32> = groups.keys().copied().collect();
    keys.sort_unstable();
    let mut tris = Vec::new();
    let mut parts = Vec::new();
    for key in keys {
        let g = &groups[&key];
        let mut verts: Vec<u32> = g.iter().flat_map(|e| [e.0, e.1]).collect();
        verts.sort_unstable();
        verts.dedup();
        let mut centre = [0.0; 3];
        for &v in &verts {
            for a in 0..3 {
                centre[a] += pos[v as usize][a];
            }
        }
        centre = centre.map(|c| c / verts.len() as f64);
        let radius = verts
            .iter()
            .map(|&v| norm(sub(pos[v as usize], centre)))
            .fold(0.0, f64::max);
        let start = tris.len();
        let mut area = 0.0;
        for &(a, b, m) in g {
            let t = [pos[b as usize], pos[a as usize], centre];
            let ar = 0.5 * norm(cross(sub(t[1], t[0]), sub(t[2], t[0])));
            for _ in 0..m {
                tris.push(t);
                area += ar;
            }
        }
        parts.push(CapPart {
            centre,
            radius,
            area,
            tris: start..tris.len(),
        });
    }
    (tris, parts, boundary_edges)
}

/// Rows a triangle's projection can cover: centres within [lo, hi], widened by one.
fn row_range(grid: &Grid, axis: usize, lo: f64, hi: f64) -> Option<(usize, usize)> {
    let h = grid.cell_size;
    let o = grid.origin[axis];
    let n = grid.dims[axis] as f64;
    let a = ((lo - o) / h - 0.5).floor() - 1.0;
    let b = ((hi - o) / h - 0.5).ceil() + 1.0;
    if b < 0.0 || a > n - 1.0 || !(a.is_finite() && b.is_finite()) {
        return None;
    }
    Some((a.max(0.0) as usize, b.min(n - 1.0) as usize))
}

fn rasterize(grid: &Grid, tri: &[[f64; 3]; 3], out: &mut Vec<Crossing>) {
    let p2 = tri.map(|p| [p[1], p[2]]);
    let o = orient(p2[0], p2[1], p2[2]);
    if o == 0.0 {
        return;
    }
    let sign = if o > 0.0 { 1 } else { -1 };
    // vertices in counter-clockwise order in (y, z)
    let ccw = if o > 0.0 { [0, 1, 2] } else { [0, 2, 1] };
    let ymin = p2.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let ymax = p2.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
    let zmin = p2.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let zmax = p2.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    let (Some((j0, j1)), Some((k0, k1))) = (
        row_range(grid, 1, ymin, ymax),
        row_range(grid, 2, zmin, zmax),
    ) else {
        return;
    };
    let [a, b, c] = *tri;
    let area2 = (b[1] - a[1]) * (c[2] - a[2]) - (b[2] - a[2]) * (c[1] - a[1]);
    let dirs = [0, 1, 2].map(|e| {
        let u = p2[ccw[e]];
        let v = p2[ccw[(e + 1) % 3]];
        (u, v, top_left([v[0] - u[0], v[1] - u[1]]))
    });
    for k in k0..=k1 {
        let qz = grid.centre_along(2, k);
        for j in j0..=j1 {
            let qy = grid.centre_along(1, j);
            let q = [qy, qz];
            let inside = dirs.iter().all(|&(u, v, tl)| {
                let e = orient(u, v, q);
                e > 0.0 || (e == 0.0 && tl)
            });
            if !inside {
                continue;
            }
            // barycentric coordinates in the yz projection give the crossing's x
            let lb = ((qy - a[1]) * (c[2] - a[2]) - (qz - a[2]) * (c[1] - a[1])) / area2;
            let lc = ((b[1] - a[1]) * (qz - a[2]) - (b[2] - a[2]) * (qy - a[1])) / area2;
            let x = a[0] + lb * (b[0] - a[0]) + lc * (c[0] - a[0]);
            out.push(Crossing {
                row: (j + grid.dims[1] * k) as u32,
                x,
                sign,
            });
        }
    }
}

/// Occupancy of every site (SPEC 2: generalized winding number >= 0.5), as 0/1 per linear index.
pub fn occupancy(skin: &Skin, grid: &Grid) -> (Vec<u8>, OccupancyStats) {
    let (cap, parts, boundary_edges) = build_cap(skin);
    let mut crossings: Vec<Crossing> = skin
        .kept
        .par_iter()
        .map(|&t| skin.corners(t))
        .chain(cap.par_iter().copied())
        .fold(Vec::new, |mut v, tri| {
            rasterize(grid, &tri, &mut v);
            v
        })
        .reduce(Vec::new, |mut a, mut b| {
            a.append(&mut b);
            a
        });
    crossings.par_sort_unstable_by(|p, q| p.row.cmp(&q.row).then(q.x.total_cmp(&p.x)));
    let [nx, ny, nz] = grid.dims;
    let rows = ny * nz;
    let mut row_start = vec![0u32; rows + 1];
    for c in &crossings {
        row_start[c.row as usize + 1] += 1;
    }
    for r in 0..rows {
        row_start[r + 1] += row_start[r];
    }
    let stats = OccupancyStats {
        boundary_edges,
        cap_triangles: cap.len(),
        crossings: crossings.len(),
    };
    let mut occ = vec![0u8; grid.len()];
    occ.par_chunks_mut(nx).enumerate().for_each(|(row, line)| {
        let cs = &crossings[row_start[row] as usize..row_start[row + 1] as usize];
        let (j, k) = (row % ny, row / ny);
        let mut next = 0; // crossings are sorted by decreasing x
        let mut count = 0i32;
        for i in (0..nx).rev() {
            let x = grid.centre_along(0, i);
            while next < cs.len() && cs[next].x > x {
                count += cs[next].sign;
                next += 1;
            }
            if parts.is_empty() && next == cs.len() && count < 1 {
                // no crossing left and no cap: the rest of the row is outside, as the
                // buffer already says (a row no crossing reaches is not written at all)
                break;
            }
            let inside = if parts.is_empty() {
                count >= 1
            } else {
                let p = [x, grid.centre_along(1, j), grid.centre_along(2, k)];
                count as f64 - cap_winding(p, &cap, &parts, count) >= 0.5
            };
            line[i] = inside as u8;
        }
    });
    (occ, stats)
}

/// Winding number of the cap at p, exact wherever it can decide `count - w_C >= 0.5`.
fn cap_winding(p: [f64; 3], cap: &[[[f64; 3]; 3]], parts: &[CapPart], count: i32) -> f64 {
    const FOUR_PI: f64 = 4.0 * std::f64::consts::PI;
    let exact = |part: &CapPart| {
        cap[part.tris.clone()]
            .iter()
            .map(|t| solid_angle(p, t[0], t[1], t[2]))
            .sum::<f64>()
            / FOUR_PI
    };
    let mut near = 0.0;
    let mut far_bound = 0.0;
    let mut far = Vec::new();
    for (i, part) in parts.iter().enumerate() {
        let d = norm(sub(p, part.centre)) - part.radius;
        let bound = if d > 0.0 {
            part.area / (FOUR_PI * d * d)
        } else {
            f64::INFINITY
        };
        if bound < 1e-3 {
            far_bound += bound;
            far.push(i);
        } else {
            near += exact(part);
        }
    }
    // the far parts cannot move w across 0.5: their bound is enough (with a safety factor)
    if ((count as f64 - near) - 0.5).abs() > 2.0 * far_bound + 1e-12 {
        return near;
    }
    near + far.iter().map(|&i| exact(&parts[i])).sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    fn check_against_direct(skin: &Skin, grid: &Grid, occ: &[u8]) -> usize {
        let mut wrong = 0;
        for lin in 0..grid.len() {
            let w = winding_number_direct(skin, grid.site_centre(grid.ijk(lin)));
            if (w >= 0.5) != (occ[lin] == 1) && (w - 0.5).abs() > 1e-9 {
                wrong += 1;
            }
        }
        wrong
    }

    #[test]
    fn closed_sphere_matches_direct_winding_number() {
        let skin = shapes::uv_sphere([0.1, 0.2, 0.3], 1.0, 24, 12)
            .prepare()
            .unwrap();
        let grid = Grid::place(skin.lo, skin.hi, 12).unwrap();
        let (occ, stats) = occupancy(&skin, &grid);
        assert_eq!(stats.boundary_edges, 0);
        assert_eq!(check_against_direct(&skin, &grid, &occ), 0);
        assert!(occ.iter().filter(|&&o| o == 1).count() > 500);
    }

    #[test]
    fn open_sphere_with_a_hole_matches_direct_winding_number() {
        let mut m = shapes::uv_sphere([0.0; 3], 1.0, 20, 10);
        // remove the triangles of the top cap: a hole with a boundary loop
        m.triangles
            .retain(|t| !t.iter().all(|&v| m.positions[v as usize][2] > 0.5));
        let skin = m.prepare().unwrap();
        let grid = Grid::place(skin.lo, skin.hi, 10).unwrap();
        let (occ, stats) = occupancy(&skin, &grid);
        assert!(stats.boundary_edges > 0);
        assert_eq!(check_against_direct(&skin, &grid, &occ), 0);
    }

    #[test]
    fn overlapping_closed_parts_are_the_union() {
        let mut m = shapes::cuboid([0.0; 3], [2.0, 1.0, 1.0]);
        let b = shapes::cuboid([1.0, 0.0, 0.0], [3.0, 1.0, 1.0]);
        shapes::append(&mut m, b);
        let skin = m.prepare().unwrap();
        let grid = Grid::place(skin.lo, skin.hi, 6).unwrap();
        let (occ, _) = occupancy(&skin, &grid);
        // every site centre with x in (0, 3) and y, z in (0, 1) is inside
        for lin in 0..grid.len() {
            let c = grid.site_centre(grid.ijk(lin));
            let inside = c[0] > 0.0 && c[0] < 3.0 && c.iter().skip(1).all(|&x| x > 0.0 && x < 1.0);
            assert_eq!(occ[lin] == 1, inside, "site {:?}", grid.ijk(lin));
        }
    }
}
