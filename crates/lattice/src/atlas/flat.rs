//! A chart laid flat: projected, turned to its smallest bounding rectangle, moved into a
//! box with its gutter, and its shape in each quarter turn for the packing.

use super::charts::{project, Chart};
use super::{coverage, GUTTER};
use crate::mesh::Skin;

/// The area of a triangle in the plane.
pub(super) fn area_2d(t: &[[f64; 2]; 3]) -> f64 {
    0.5 * ((t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[1][1] - t[0][1]) * (t[2][0] - t[0][0]))
        .abs()
}

/// A chart's shape for packing in one orientation.
pub(crate) struct Shape {
    /// Width and height in texels, gutters included.
    pub(crate) size: [u32; 2],
    /// Per column of `size[0]`: the first row taken and one past the last (gutters
    /// included).
    pub(crate) rows: Vec<[u32; 2]>,
}

/// Point `p` of a chart whose box is `size` after `k` quarter turns (0 to 3).
pub(crate) fn turn(p: [f64; 2], size: [u32; 2], k: u8) -> [f64; 2] {
    let [w, h] = size.map(|s| s as f64);
    match k {
        0 => p,
        1 => [h - p[1], p[0]],
        2 => [w - p[0], h - p[1]],
        _ => [p[1], w - p[0]],
    }
}

/// A chart laid flat in texels: its triangles' corners with the chart's lowest corner at
/// (GUTTER, GUTTER), and its shape for packing.
pub(crate) struct FlatChart {
    /// The mesh triangles.
    pub(crate) triangles: Vec<u32>,
    /// Their corners, in texels from the chart's origin.
    pub(super) corners: Vec<[[f64; 2]; 3]>,
    /// Its shape in each of the four quarter turns ([`turn`]) the packing may lay it in.
    pub(crate) shapes: [Shape; 4],
    /// Area in texels (for the packing's order).
    pub(crate) area: f64,
}

pub(super) fn flatten(skin: &Skin, c: &Chart, texel: f64) -> FlatChart {
    let mut q = project(skin, c, texel);
    let pts: Vec<[f64; 2]> = q.iter().flatten().copied().collect();
    // the rotation of the smallest bounding rectangle (one of the hull's edges), lying flat
    let hull = convex_hull(&pts);
    let (mut best, mut dir) = (f64::INFINITY, [1.0, 0.0]);
    let step = (hull.len() / 256).max(1);
    for i in (0..hull.len()).step_by(step) {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        let e = [b[0] - a[0], b[1] - a[1]];
        let l = (e[0] * e[0] + e[1] * e[1]).sqrt();
        if !(l > 0.0) {
            continue;
        }
        let d = [e[0] / l, e[1] / l];
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &hull {
            let x = [p[0] * d[0] + p[1] * d[1], -p[0] * d[1] + p[1] * d[0]];
            for a in 0..2 {
                lo[a] = lo[a].min(x[a]);
                hi[a] = hi[a].max(x[a]);
            }
        }
        let area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        if area < best {
            best = area;
            // wider than tall
            dir = if hi[0] - lo[0] >= hi[1] - lo[1] {
                d
            } else {
                [-d[1], d[0]]
            };
        }
    }
    let rot = |p: [f64; 2]| {
        [
            p[0] * dir[0] + p[1] * dir[1],
            -p[0] * dir[1] + p[1] * dir[0],
        ]
    };
    let mut lo = [f64::INFINITY; 2];
    for tri in &mut q {
        for p in tri.iter_mut() {
            *p = rot(*p);
            lo = [lo[0].min(p[0]), lo[1].min(p[1])];
        }
    }
    let g = GUTTER as f64;
    let mut hi = [0.0f64; 2];
    for tri in &mut q {
        for p in tri.iter_mut() {
            *p = [p[0] - lo[0] + g, p[1] - lo[1] + g];
            hi = [hi[0].max(p[0]), hi[1].max(p[1])];
        }
    }
    // room for the gutter on both sides in every quarter turn
    let size = [
        (hi[0] + g).ceil() as u32 + GUTTER + 1,
        (hi[1] + g).ceil() as u32 + GUTTER + 1,
    ];
    let shapes = [0u8, 1, 2, 3].map(|k| {
        let sz = if k % 2 == 0 { size } else { [size[1], size[0]] };
        let turned: Vec<[[f64; 2]; 3]> = q.iter().map(|t| t.map(|p| turn(p, size, k))).collect();
        Shape {
            size: sz,
            rows: coverage::column_rows(&turned, sz),
        }
    });
    let area = q.iter().map(area_2d).sum();
    FlatChart {
        triangles: c.triangles.clone(),
        corners: q,
        shapes,
        area,
    }
}

/// The convex hull (Andrew's monotone chain), counter-clockwise.
fn convex_hull(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = pts.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let turn = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in it {
            while h.len() >= start + 2 && turn(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}
