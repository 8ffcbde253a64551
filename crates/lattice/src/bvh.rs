//! A bounding-volume hierarchy over the skin's triangles for closest-point queries (SPEC 5).

use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use crate::mesh::{dot, sub, Skin};

#[derive(Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Leaf: first triangle; inner: index of the left child (the right one follows it).
    first: u32,
    /// Leaf: number of triangles; inner: 0.
    count: u32,
}

/// Closest point of a query on the skin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    /// Mesh triangle index (SPEC 1's triangle order).
    pub triangle: u32,
    /// Barycentric coordinates on that triangle.
    pub bary: [f64; 3],
    /// The closest point, world space.
    pub point: [f64; 3],
    /// Distance from the query to the point.
    pub distance: f64,
    /// Position of the triangle in the hierarchy's order: a `hint` for a nearby query.
    pub slot: u32,
}

/// BVH over the kept (non-degenerate) triangles of a skin.
pub struct Bvh {
    nodes: Vec<Node>,
    /// Triangle corners in leaf order.
    tris: Vec<[[f64; 3]; 3]>,
    /// Mesh triangle index per entry of `tris`.
    ids: Vec<u32>,
    /// Distances within this of the smallest tie (SPEC 5: 1e-9 of the bounding box's diagonal).
    tie: f64,
}

/// Closest point on triangle (a, b, c) to p, as barycentric coordinates (Ericson, Real-Time
/// Collision Detection 5.1.5; the same branch order as the reference implementation).
#[inline]
pub fn closest_on_triangle(p: [f64; 3], a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let bp = sub(p, b);
    let cp = sub(p, c);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    let va = d3 * d6 - d5 * d4;
    let vb = d5 * d2 - d1 * d6;
    let vc = d1 * d4 - d3 * d2;
    if d1 <= 0.0 && d2 <= 0.0 {
        [1.0, 0.0, 0.0]
    } else if d3 >= 0.0 && d4 <= d3 {
        [0.0, 1.0, 0.0]
    } else if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let t = d1 / (d1 - d3);
        [1.0 - t, t, 0.0]
    } else if d6 >= 0.0 && d5 <= d6 {
        [0.0, 0.0, 1.0]
    } else if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let t = d2 / (d2 - d6);
        [1.0 - t, 0.0, t]
    } else if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        [0.0, 1.0 - t, t]
    } else {
        let den = 1.0 / (va + vb + vc);
        let v = vb * den;
        let w = vc * den;
        [1.0 - v - w, v, w]
    }
}

/// A ray's hit on the skin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Mesh triangle index.
    pub triangle: u32,
    /// Barycentric coordinates on it.
    pub bary: [f64; 3],
    /// The point, world space.
    pub point: [f64; 3],
    /// Ray parameter (distance in units of the direction's length).
    pub t: f64,
}

/// Entry parameter of a ray into a box (slab test), `None` if it misses.
#[inline]
fn ray_box(o: [f64; 3], inv: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> Option<f64> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        let (mut ta, mut tb) = ((lo[a] - o[a]) * inv[a], (hi[a] - o[a]) * inv[a]);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        // NaN (a ray in the box's face plane) keeps the interval as it is
        t0 = if ta > t0 { ta } else { t0 };
        t1 = if tb < t1 { tb } else { t1 };
        if t0 > t1 {
            return None;
        }
    }
    Some(t0)
}

/// Moller-Trumbore: (t, u, v) of a ray's hit on a triangle, both sides.
#[inline]
fn ray_triangle(o: [f64; 3], d: [f64; 3], tri: &[[f64; 3]; 3]) -> Option<(f64, f64, f64)> {
    let e1 = sub(tri[1], tri[0]);
    let e2 = sub(tri[2], tri[0]);
    let p = crate::mesh::cross(d, e2);
    let det = dot(e1, p);
    if det.abs() < 1e-300 {
        return None;
    }
    let s = sub(o, tri[0]);
    let u = dot(s, p) / det;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = crate::mesh::cross(s, e1);
    let v = dot(d, q) / det;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = dot(e2, q) / det;
    (t > 0.0).then_some((t, u, v))
}

#[inline]
fn point_at(t: &[[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|a| b[0] * t[0][a] + b[1] * t[1][a] + b[2] * t[2][a])
}

#[inline]
fn box_distance2(p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> f64 {
    let mut s = 0.0;
    for a in 0..3 {
        let g = (lo[a] - p[a]).max(p[a] - hi[a]).max(0.0);
        s += g * g;
    }
    s
}

/// Most triangles a leaf holds.
const LEAF: usize = 4;

/// Nodes of the subtree over `n` triangles (the median split makes it a function of `n`).
fn subtree_nodes(n: usize) -> usize {
    if n <= LEAF {
        1
    } else {
        1 + subtree_nodes(n / 2) + subtree_nodes(n - n / 2)
    }
}

/// Subtrees over fewer triangles than this are built on one thread.
const PARALLEL_FROM: usize = 4096;

/// What every level of the build reads: the kept triangles' centroids and bounds, and a
/// flag per triangle saying which half of its node's split it went to.
struct Build<'a> {
    centroid: &'a [[f64; 3]],
    lo: &'a [[f64; 3]],
    hi: &'a [[f64; 3]],
    left: &'a [AtomicBool],
}

/// Fills `node` over the triangles listed in `by_axis` (the same set three times, each in
/// increasing (centroid along that axis, index); triangles `first..` of the leaf order, which
/// `order` receives) and its descendants into `below`, which starts at node index `at`:
/// the two children first, then the left child's descendants, then the right one's. The
/// split is at the median along the centroids' longest extent, read off the sorted lists;
/// the two other lists are split by a stable partition, so each half's lists stay sorted
/// and no level sorts or selects.
#[allow(clippy::too_many_arguments)]
fn build(
    b: &Build,
    by_axis: [&mut [u32]; 3],
    scratch: &mut [u32],
    order: &mut [u32],
    first: usize,
    node: &mut Node,
    below: &mut [Node],
    at: usize,
) {
    let n = by_axis[0].len();
    if n <= LEAF {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &i in by_axis[0].iter() {
            for a in 0..3 {
                lo[a] = lo[a].min(b.lo[i as usize][a]);
                hi[a] = hi[a].max(b.hi[i as usize][a]);
            }
        }
        order.copy_from_slice(by_axis[0]);
        *node = Node {
            lo,
            hi,
            first: first as u32,
            count: n as u32,
        };
        return;
    }
    let ext = [0, 1, 2]
        .map(|a| b.centroid[by_axis[a][n - 1] as usize][a] - b.centroid[by_axis[a][0] as usize][a]);
    let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
        0
    } else if ext[1] >= ext[2] {
        1
    } else {
        2
    };
    let mid = n / 2;
    for (k, &i) in by_axis[axis].iter().enumerate() {
        b.left[i as usize].store(k < mid, Ordering::Relaxed);
    }
    let [x, y, z] = by_axis;
    let mut lists = [x, y, z];
    for (a, list) in lists.iter_mut().enumerate() {
        if a == axis {
            continue;
        }
        // without a branch: which half is a coin toss, and a mispredicted branch a
        // triangle cost more than the rest of the step
        let (mut l, mut r) = (0, mid);
        for &i in list.iter() {
            let goes_left = b.left[i as usize].load(Ordering::Relaxed);
            scratch[if goes_left { l } else { r }] = i;
            l += goes_left as usize;
            r += !goes_left as usize;
        }
        list.copy_from_slice(scratch);
    }
    let [x, y, z] = lists;
    let ((xl, xr), (yl, yr), (zl, zr)) = (
        x.split_at_mut(mid),
        y.split_at_mut(mid),
        z.split_at_mut(mid),
    );
    let (sl, sr) = scratch.split_at_mut(mid);
    let (ol, or) = order.split_at_mut(mid);
    let (pair, rest) = below.split_at_mut(2);
    let (left, right) = pair.split_at_mut(1);
    let left_below = subtree_nodes(mid) - 1;
    let (lrest, rrest) = rest.split_at_mut(left_below);
    let mut l = || build(b, [xl, yl, zl], sl, ol, first, &mut left[0], lrest, at + 2);
    let mut r = || {
        build(
            b,
            [xr, yr, zr],
            sr,
            or,
            first + mid,
            &mut right[0],
            rrest,
            at + 2 + left_below,
        )
    };
    if n >= PARALLEL_FROM {
        rayon::join(l, r);
    } else {
        l();
        r();
    }
    let (l, r) = (&left[0], &right[0]);
    *node = Node {
        lo: [0, 1, 2].map(|a| l.lo[a].min(r.lo[a])),
        hi: [0, 1, 2].map(|a| l.hi[a].max(r.hi[a])),
        first: at as u32,
        count: 0,
    };
}

impl Bvh {
    /// Builds the hierarchy over the skin's kept triangles: each node split at the median
    /// of its triangles' centroids along the centroids' longest extent, down to leaves of at
    /// most [`LEAF`]. A node's two halves are disjoint and their sizes known beforehand, so
    /// the two subtrees are built in parallel into their own parts of the node array (the
    /// same tree, whatever the threads).
    pub fn new(skin: &Skin) -> Bvh {
        let kept = &skin.kept;
        let n = kept.len();
        let mut centroid = vec![[0.0; 3]; n];
        let mut lo = vec![[0.0; 3]; n];
        let mut hi = vec![[0.0; 3]; n];
        (&mut centroid[..], &mut lo[..], &mut hi[..])
            .into_par_iter()
            .zip(kept.par_iter())
            .for_each(|((c, l, h), &t)| {
                let p = skin.corners(t);
                *c = [0, 1, 2].map(|a| (p[0][a] + p[1][a] + p[2][a]) / 3.0);
                *l = [0, 1, 2].map(|a| p[0][a].min(p[1][a]).min(p[2][a]));
                *h = [0, 1, 2].map(|a| p[0][a].max(p[1][a]).max(p[2][a]));
            });
        // the triangles (by their place in `kept`, which is in mesh order) sorted along each
        // axis by centroid, ties in mesh order, the three sorts at once
        let sorted = |a: usize| {
            // f64::total_cmp's order as an integer's, so the tuples sort by their own order
            let key = |x: f64| {
                let bits = x.to_bits() as i64;
                bits ^ (((bits >> 63) as u64) >> 1) as i64
            };
            let mut keyed: Vec<(i64, u32)> = (0..n as u32)
                .map(|i| (key(centroid[i as usize][a]), i))
                .collect();
            keyed.par_sort_unstable();
            keyed.into_iter().map(|k| k.1).collect::<Vec<u32>>()
        };
        let (mut x, (mut y, mut z)) =
            rayon::join(|| sorted(0), || rayon::join(|| sorted(1), || sorted(2)));
        let left: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
        let b = Build {
            centroid: &centroid,
            lo: &lo,
            hi: &hi,
            left: &left,
        };
        let empty = Node {
            lo: [0.0; 3],
            hi: [0.0; 3],
            first: 0,
            count: 0,
        };
        // written in parallel (`vec!` of a struct writes it on one core)
        let mut nodes: Vec<Node> = rayon::iter::repeat_n(empty, subtree_nodes(n)).collect();
        let mut scratch = vec![0u32; n];
        let mut order = vec![0u32; n];
        let (root, below) = nodes.split_at_mut(1);
        build(
            &b,
            [&mut x, &mut y, &mut z],
            &mut scratch,
            &mut order,
            0,
            &mut root[0],
            below,
            1,
        );
        // fresh memory, whose first touch is the cost here: in parallel
        let ids: Vec<u32> = order.par_iter().map(|&i| kept[i as usize]).collect();
        let tris = ids.par_iter().map(|&t| skin.corners(t)).collect();
        Bvh {
            nodes,
            tris,
            ids,
            tie: 1e-9 * skin.diagonal,
        }
    }

    /// The closest skin point to `p`; among triangles within the tie distance of the
    /// smallest distance, the first in triangle order (SPEC 5). `hint` is a triangle
    /// (mesh index) expected to be close, which only speeds the search up.
    pub fn closest(&self, p: [f64; 3], hint: Option<usize>) -> SurfaceHit {
        let mut best2 = f64::INFINITY;
        if let Some(h) = hint {
            let t = &self.tris[h];
            let b = closest_on_triangle(p, t[0], t[1], t[2]);
            let d = sub(p, point_at(t, b));
            best2 = dot(d, d);
        }
        // one traversal: boxes farther than (best so far + tie) are skipped, and every
        // triangle within that reach is kept as a candidate (best only shrinks, so every
        // triangle within the final best + tie is among them)
        const KEEP: usize = 16;
        let mut cand = [(0u32, [0.0f64; 3], 0.0f64, 0u32); KEEP];
        let mut nc = 0usize;
        let mut overflow = false;
        let mut best = best2.sqrt();
        // nodes to visit with their boxes' squared distances, worked out once by the parent
        // (a median split keeps the depth within 33 levels for any u32 count, so the
        // stack, one entry a level plus one, fits)
        let mut stack = [(0u32, 0.0f64); 64];
        let mut sp = 1;
        let margin = 1.0 + 1e-12;
        while sp > 0 {
            sp -= 1;
            let (n, box2) = stack[sp];
            let reach = best + self.tie;
            let reach2 = reach * reach * margin;
            if box2 > reach2 {
                continue;
            }
            let node = &self.nodes[n as usize];
            if node.count > 0 {
                for e in node.first..node.first + node.count {
                    let t = &self.tris[e as usize];
                    let b = closest_on_triangle(p, t[0], t[1], t[2]);
                    let d = sub(p, point_at(t, b));
                    let d2 = dot(d, d);
                    // past the reach with room for rounding: the square root is not needed
                    // to tell, and the comparisons below would reject it
                    let reach = best + self.tie;
                    if d2 > reach * reach * margin {
                        continue;
                    }
                    let dist = d2.sqrt();
                    if dist <= best + self.tie {
                        if dist < best {
                            best = dist;
                            // drop candidates that fell out of reach
                            let mut k = 0;
                            for i in 0..nc {
                                if cand[i].2 <= best + self.tie {
                                    cand[k] = cand[i];
                                    k += 1;
                                }
                            }
                            nc = k;
                        }
                        if nc < KEEP {
                            cand[nc] = (self.ids[e as usize], b, dist, e);
                            nc += 1;
                        } else {
                            overflow = true;
                        }
                    }
                }
            } else {
                let l = node.first;
                let (left, right) = (&self.nodes[l as usize], &self.nodes[l as usize + 1]);
                let dl = box_distance2(p, left.lo, left.hi);
                let dr = box_distance2(p, right.lo, right.hi);
                // the nearer child on top; a child already out of reach is not pushed
                let (near, far) = if dl <= dr {
                    ((l, dl), (l + 1, dr))
                } else {
                    ((l + 1, dr), (l, dl))
                };
                for child in [far, near] {
                    if child.1 <= reach2 {
                        debug_assert!(sp < stack.len());
                        stack[sp] = child;
                        sp += 1;
                    }
                }
            }
        }
        let mut stack: Vec<u32> = Vec::new();
        if !overflow {
            let limit = best + self.tie;
            let w = cand[..nc]
                .iter()
                .filter(|c| c.2 <= limit)
                .min_by_key(|c| c.0)
                .expect("the closest triangle is a candidate");
            return SurfaceHit {
                triangle: w.0,
                bary: w.1,
                point: point_at(&self.tris[w.3 as usize], w.1),
                distance: w.2,
                slot: w.3,
            };
        }
        best2 = best * best;
        // phase 2: the first triangle in order within the tie distance
        let limit = best2.sqrt() + self.tie;
        let limit2 = limit * limit * (1.0 + 1e-12);
        let mut win: Option<(u32, [f64; 3], f64, usize)> = None;
        stack.push(0);
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if box_distance2(p, node.lo, node.hi) > limit2 {
                continue;
            }
            if node.count > 0 {
                for e in node.first..node.first + node.count {
                    let id = self.ids[e as usize];
                    if win.is_some_and(|w| w.0 < id) {
                        continue;
                    }
                    let t = &self.tris[e as usize];
                    let b = closest_on_triangle(p, t[0], t[1], t[2]);
                    let d = sub(p, point_at(t, b));
                    let dist = dot(d, d).sqrt();
                    if dist <= limit {
                        win = Some((id, b, dist, e as usize));
                    }
                }
            } else {
                stack.push(node.first);
                stack.push(node.first + 1);
            }
        }
        let (triangle, bary, distance, e) =
            win.expect("the smallest distance is within its own limit");
        SurfaceHit {
            triangle,
            bary,
            point: point_at(&self.tris[e], bary),
            distance,
            slot: e as u32,
        }
    }

    /// The nearest intersection of the ray `origin + t * dir` (t > 0) with the skin whose
    /// point passes `keep` (for example: not in the part a cross-section cuts away).
    pub fn raycast(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        keep: &dyn Fn([f64; 3]) -> bool,
    ) -> Option<RayHit> {
        let inv = dir.map(|d| 1.0 / d);
        let mut best: Option<RayHit> = None;
        let mut stack: Vec<u32> = vec![0];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            let Some(t_box) = ray_box(origin, inv, node.lo, node.hi) else {
                continue;
            };
            if best.is_some_and(|b| t_box > b.t) {
                continue;
            }
            if node.count > 0 {
                for e in node.first..node.first + node.count {
                    let tri = &self.tris[e as usize];
                    if let Some((t, u, v)) = ray_triangle(origin, dir, tri) {
                        if best.is_some_and(|b| t >= b.t) {
                            continue;
                        }
                        let p = [0, 1, 2].map(|a| origin[a] + t * dir[a]);
                        if keep(p) {
                            best = Some(RayHit {
                                triangle: self.ids[e as usize],
                                bary: [1.0 - u - v, u, v],
                                point: p,
                                t,
                            });
                        }
                    }
                }
            } else {
                stack.push(node.first);
                stack.push(node.first + 1);
            }
        }
        best
    }

    /// Mesh triangles with a point within `radius` of `p` (a brush's reach), in mesh order.
    pub fn triangles_within(&self, p: [f64; 3], radius: f64) -> Vec<u32> {
        let r2 = radius * radius;
        let mut out = Vec::new();
        let mut stack: Vec<u32> = vec![0];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if box_distance2(p, node.lo, node.hi) > r2 {
                continue;
            }
            if node.count > 0 {
                for e in node.first..node.first + node.count {
                    let t = &self.tris[e as usize];
                    let b = closest_on_triangle(p, t[0], t[1], t[2]);
                    let d = sub(p, point_at(t, b));
                    if dot(d, d) <= r2 {
                        out.push(self.ids[e as usize]);
                    }
                }
            } else {
                stack.push(node.first);
                stack.push(node.first + 1);
            }
        }
        out.sort_unstable();
        out
    }

    /// Internal triangle count.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the hierarchy holds no triangle.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Brute-force closest point (for tests).
    pub fn closest_brute(&self, p: [f64; 3]) -> SurfaceHit {
        let mut all: Vec<(f64, u32, [f64; 3], usize)> = (0..self.tris.len())
            .map(|e| {
                let t = &self.tris[e];
                let b = closest_on_triangle(p, t[0], t[1], t[2]);
                let d = sub(p, point_at(t, b));
                (dot(d, d).sqrt(), self.ids[e], b, e)
            })
            .collect();
        let min = all.iter().map(|a| a.0).fold(f64::INFINITY, f64::min);
        all.retain(|a| a.0 <= min + self.tie);
        let w = all.iter().min_by_key(|a| a.1).unwrap();
        SurfaceHit {
            triangle: w.1,
            bary: w.2,
            point: point_at(&self.tris[w.3], w.2),
            distance: w.0,
            slot: w.3 as u32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    #[test]
    fn closest_matches_brute_force_with_ties() {
        // a box has exact ties (a query above a face's diagonal, at equal distance to faces)
        let mut m = shapes::uv_sphere([0.0; 3], 1.0, 20, 10);
        shapes::append(&mut m, shapes::cuboid([-0.5; 3], [1.5, 0.5, 0.5]));
        let skin = m.prepare().unwrap();
        let bvh = Bvh::new(&skin);
        let mut next = crate::test_random::lcg(99);
        let mut rnd = || ((next() >> 11) as f64 / (1u64 << 53) as f64) * 3.0 - 1.5;
        let mut queries: Vec<[f64; 3]> = (0..2000).map(|_| [rnd(), rnd(), rnd()]).collect();
        // points equidistant from two faces of the box, and the box's centre
        queries.extend([
            [0.5, 0.0, 0.0],
            [0.5, 0.25, 0.25],
            [1.25, 0.25, 0.25],
            [0.0, 0.0, 0.0],
        ]);
        let mut hint = None;
        for q in queries {
            let a = bvh.closest(q, hint);
            let b = bvh.closest_brute(q);
            assert_eq!(a.triangle, b.triangle, "query {q:?}");
            assert!((a.distance - b.distance).abs() < 1e-12);
            hint = Some(a.slot as usize);
        }
    }

    #[test]
    fn raycast_hits_the_nearest_kept_triangle() {
        let skin = shapes::cuboid([0.0; 3], [1.0, 1.0, 1.0]).prepare().unwrap();
        let bvh = Bvh::new(&skin);
        let hit = bvh
            .raycast([0.25, 0.5, 5.0], [0.0, 0.0, -1.0], &|_| true)
            .unwrap();
        assert!((hit.point[2] - 1.0).abs() < 1e-12 && (hit.t - 4.0).abs() < 1e-12);
        assert_eq!(skin.face_normals[hit.triangle as usize], [0.0, 0.0, 1.0]);
        // skipping the top face (as a cut would) gives the bottom one
        let hit = bvh
            .raycast([0.25, 0.5, 5.0], [0.0, 0.0, -1.0], &|p| p[2] < 0.5)
            .unwrap();
        assert!(hit.point[2].abs() < 1e-12);
        assert!(bvh
            .raycast([3.0, 3.0, 5.0], [0.0, 0.0, -1.0], &|_| true)
            .is_none());
    }

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = ([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        assert_eq!(
            closest_on_triangle([-1.0, -1.0, 0.0], a, b, c),
            [1.0, 0.0, 0.0]
        );
        assert_eq!(
            closest_on_triangle([0.5, -1.0, 3.0], a, b, c),
            [0.5, 0.5, 0.0]
        );
        let w = closest_on_triangle([0.25, 0.25, -2.0], a, b, c);
        assert!((w[0] - 0.5).abs() < 1e-15 && (w[1] - 0.25).abs() < 1e-15);
    }
}
