//! Charts: triangles grown into patches by normal angle, each with the axis it is
//! projected along, and split where a projection would cover a texel centre twice.

use rayon::prelude::*;

use super::{coverage, CONE_COS, NONE};
use crate::mesh::{cross, dot, norm, sub, try_normalize, Skin};

/// A triangle's area.
pub(super) fn triangle_area(skin: &Skin, t: usize) -> f64 {
    let [a, b, c] = skin.mesh.triangles[t].map(|v| skin.mesh.positions[v as usize]);
    0.5 * norm(cross(sub(b, a), sub(c, a)))
}

/// An undirected edge's key: its two vertex ids, the smaller first.
#[inline]
pub(super) fn edge_key(a: u32, b: u32) -> u64 {
    (a.min(b) as u64) << 32 | a.max(b) as u64
}

/// Calls `f` with each run of equal keys in `edges`, sorted first.
pub(super) fn for_each_edge<T: Ord + Copy + Send>(
    edges: &mut [(u64, T)],
    mut f: impl FnMut(&[(u64, T)]),
) {
    edges.par_sort_unstable();
    for run in edges.chunk_by(|a, b| a.0 == b.0) {
        f(run);
    }
}

/// The neighbours of each of `tris` (mesh triangles) across its edges, through welded
/// vertices, by index into `tris`: `NONE` where the edge is open, or shared by more than
/// two of them.
fn edge_neighbours(skin: &Skin, tris: &[u32]) -> Vec<[u32; 3]> {
    let mut edges: Vec<(u64, u32)> = tris
        .par_iter()
        .enumerate()
        .flat_map_iter(|(i, &t)| {
            let w = skin.mesh.triangles[t as usize].map(|v| skin.weld[v as usize]);
            (0..3).map(move |k| (edge_key(w[k], w[(k + 1) % 3]), (i as u32) << 2 | k as u32))
        })
        .collect();
    let mut nb = vec![[NONE; 3]; tris.len()];
    for_each_edge(&mut edges, |run| {
        if let [(_, a), (_, b)] = *run {
            if a >> 2 != b >> 2 {
                nb[(a >> 2) as usize][(a & 3) as usize] = b >> 2;
                nb[(b >> 2) as usize][(b & 3) as usize] = a >> 2;
            }
        }
    });
    nb
}

/// A chart: its triangles and the axis it is projected along.
pub(super) struct Chart {
    pub(super) triangles: Vec<u32>,
    pub(super) axis: [f64; 3],
}

/// Charts grown breadth-first from the first unassigned triangle, in triangle order,
/// taking neighbours whose normal lies within the cone of `CONE_COS` around the seed's;
/// each projected along the area-weighted mean normal where every triangle lies within
/// the cone of that too, else along the seed's.
pub(super) fn grow_charts(skin: &Skin) -> Vec<Chart> {
    // neighbours by index into the kept triangles
    let nb = edge_neighbours(skin, &skin.kept);
    let mut local = vec![NONE; skin.mesh.triangles.len()];
    for (i, &t) in skin.kept.iter().enumerate() {
        local[t as usize] = i as u32;
    }
    let n = skin.mesh.triangles.len();
    let mut chart_of = vec![NONE; n];
    let mut charts = Vec::new();
    let mut queue = std::collections::VecDeque::new();
    for &seed in &skin.kept {
        if chart_of[seed as usize] != NONE {
            continue;
        }
        let id = charts.len() as u32;
        let axis = skin.face_normals[seed as usize];
        let mut tris = vec![seed];
        chart_of[seed as usize] = id;
        queue.push_back(seed);
        while let Some(t) = queue.pop_front() {
            for &o in &nb[local[t as usize] as usize] {
                if o == NONE {
                    continue;
                }
                let o = skin.kept[o as usize];
                if chart_of[o as usize] == NONE
                    && dot(skin.face_normals[o as usize], axis) >= CONE_COS
                {
                    chart_of[o as usize] = id;
                    tris.push(o);
                    queue.push_back(o);
                }
            }
        }
        charts.push(Chart {
            triangles: tris,
            axis,
        });
    }
    charts.par_iter_mut().for_each(|c| {
        let mut m = [0.0; 3];
        for &t in &c.triangles {
            let a = triangle_area(skin, t as usize);
            let f = skin.face_normals[t as usize];
            for k in 0..3 {
                m[k] += a * f[k];
            }
        }
        if let Some(m) = try_normalize(m) {
            if c.triangles
                .iter()
                .all(|&t| dot(skin.face_normals[t as usize], m) >= CONE_COS)
            {
                c.axis = m;
            }
        }
    });
    charts
}

/// Two unit vectors spanning the plane normal to `a`, with `u x v = a`.
fn basis(a: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let helper = if a[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = try_normalize(cross(helper, a)).unwrap_or([1.0, 0.0, 0.0]);
    let v = cross(a, u);
    (u, v)
}

/// Each of the chart's triangles projected on its plane, in texels of `texel` world units.
pub(super) fn project(skin: &Skin, c: &Chart, texel: f64) -> Vec<[[f64; 2]; 3]> {
    let (u, v) = basis(c.axis);
    c.triangles
        .iter()
        .map(|&t| {
            skin.mesh.triangles[t as usize].map(|i| {
                let p = skin.mesh.positions[i as usize];
                [dot(p, u) / texel, dot(p, v) / texel]
            })
        })
        .collect()
}

/// Charts whose projection covers a texel centre twice split in two (across the median of
/// their triangles' centres along the wider axis, each half's connected parts a chart of
/// its own), until none does: a single triangle never overlaps itself.
pub(super) fn split_overlapping(skin: &Skin, charts: Vec<Chart>, texel: f64) -> Vec<Chart> {
    let mut done = Vec::with_capacity(charts.len());
    let mut todo = charts;
    while !todo.is_empty() {
        let checked: Vec<(Chart, bool)> = todo
            .into_par_iter()
            .map(|c| {
                let bad = c.triangles.len() > 1 && coverage::overlaps(&project(skin, &c, texel));
                (c, bad)
            })
            .collect();
        todo = Vec::new();
        for (c, bad) in checked {
            if bad {
                todo.extend(split(skin, c, texel));
            } else {
                done.push(c);
            }
        }
    }
    // the order of the input's first triangles, whatever the splits did
    done.sort_by_key(|c| c.triangles[0]);
    done
}

pub(super) fn split(skin: &Skin, c: Chart, texel: f64) -> Vec<Chart> {
    let proj = project(skin, &c, texel);
    let centre: Vec<[f64; 2]> = proj
        .iter()
        .map(|q| [0, 1].map(|a| (q[0][a] + q[1][a] + q[2][a]) / 3.0))
        .collect();
    let extent = |a: usize| {
        let (lo, hi) = centre
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                (l.min(p[a]), h.max(p[a]))
            });
        hi - lo
    };
    let axis = usize::from(extent(1) > extent(0));
    let mut order: Vec<usize> = (0..centre.len()).collect();
    order.sort_by(|&i, &j| centre[i][axis].total_cmp(&centre[j][axis]).then(i.cmp(&j)));
    let half = order.len() / 2;
    let mut side = vec![false; c.triangles.len()];
    for &i in &order[half..] {
        side[i] = true;
    }
    // connected parts of each half, through the chart's own neighbours
    let nb = edge_neighbours(skin, &c.triangles);
    let mut part = vec![u32::MAX; c.triangles.len()];
    let mut out = Vec::new();
    for start in 0..c.triangles.len() {
        if part[start] != u32::MAX {
            continue;
        }
        let id = out.len() as u32;
        let mut tris = vec![];
        let mut stack = vec![start];
        part[start] = id;
        while let Some(i) = stack.pop() {
            tris.push(i);
            for &o in &nb[i] {
                let o = o as usize;
                if o != NONE as usize && part[o] == u32::MAX && side[o] == side[start] {
                    part[o] = id;
                    stack.push(o);
                }
            }
        }
        tris.sort_unstable();
        out.push(Chart {
            triangles: tris.into_iter().map(|i| c.triangles[i]).collect(),
            axis: c.axis,
        });
    }
    out
}
