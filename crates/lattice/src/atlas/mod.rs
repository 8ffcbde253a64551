//! A texture space for painting where a mesh has none, or where its own overlaps: charts
//! grown over the skin by normal angle, each projected flat onto its own plane (so a chart
//! never folds, and a triangle's texel area over its 3D area lies between `CONE_COS` and
//! 1 of the atlas's scale), split where a projection would overlap itself, rotated to its
//! smallest bounding rectangle and packed by shape into one map (`pack.rs`), at least
//! `2 * GUTTER` texels apart, so a bilinear sample at a chart's border reads only texels of
//! its own chart.
//!
//! The atlas has its own vertices (a mesh vertex on a chart border has one in each chart
//! it touches) and its own triangles, one per mesh triangle: the mesh keeps its vertices
//! and its own texture coordinates (for its textures, the rig and the exports); painting,
//! registration (SPEC 5's `uv`) and the skin's drawing read the atlas where there is one.

mod coverage;
mod pack;

pub use coverage::{coverage, Coverage};

use rayon::prelude::*;

use crate::mesh::{cross, dot, norm, sub, try_normalize, Skin};

/// The cosine of the largest angle between a triangle's normal and its chart's axis
/// (45.6 degrees): a projected triangle keeps at least this share of its area.
pub const CONE_COS: f64 = 0.7;

/// Empty texels kept around each chart (so charts lie at least twice this apart).
pub const GUTTER: u32 = 2;

/// Texels a brush reaches past a chart's border edges (`raster_triangle_margin`): every
/// texel a bilinear sample inside the chart reads (centres within 1 texel along each axis,
/// so within sqrt 2) is painted.
pub const MARGIN: f64 = 1.5;

/// Smallest side of a generated atlas, in texels: finer than the lattice needs at the
/// suggested resolution, so strokes look smooth on the skin (the maps of meshes with their
/// own texture coordinates are 1024 x 1024).
pub const MIN_SIDE: u32 = 1024;

/// Largest side of a generated atlas, in texels.
pub const MAX_SIDE: u32 = 8192;

/// A generated texture space. Corner `c` of mesh triangle `t` lies at
/// `uv[triangles[t][c]]`; skipped (degenerate) triangles have no corners ([`NONE`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Atlas {
    /// Texture coordinates of the atlas's vertices (glTF's convention: v down), in (0, 1).
    pub uv: Vec<[f64; 2]>,
    /// The mesh vertex each atlas vertex stands for.
    pub vertex: Vec<u32>,
    /// Each mesh triangle's atlas vertices.
    pub triangles: Vec<[u32; 3]>,
    /// The map size (width, height) the charts were laid out for: maps painted on the
    /// atlas have this size.
    pub size: [u32; 2],
    /// Number of charts.
    pub charts: usize,
    /// Per triangle, its edges on its chart's border ([`Atlas::border_edges`]), which a
    /// brush paints past by [`MARGIN`].
    pub border: Vec<u8>,
}

/// The corners of a triangle the atlas does not lay out (skipped as degenerate).
pub const NONE: u32 = u32::MAX;

impl Atlas {
    /// An atlas from its parts (as a project stores them), its border edges found.
    pub fn from_parts(
        uv: Vec<[f64; 2]>,
        vertex: Vec<u32>,
        triangles: Vec<[u32; 3]>,
        size: [u32; 2],
        charts: usize,
    ) -> Atlas {
        let mut a = Atlas {
            uv,
            vertex,
            triangles,
            size,
            charts,
            border: Vec::new(),
        };
        a.border = a.border_edges();
        a
    }

    /// Triangle `t`'s three texture coordinates, or `None` for a skipped triangle.
    #[inline]
    pub fn triangle_uv(&self, t: usize) -> Option<[[f64; 2]; 3]> {
        let c = self.triangles[t];
        if c.iter().any(|&i| i as usize >= self.uv.len()) {
            return None;
        }
        Some(c.map(|i| self.uv[i as usize]))
    }

    /// Checks that the atlas fits a mesh of `triangles` over `vertices` vertices: one entry
    /// a triangle, each corner an atlas vertex standing for that corner's mesh vertex, and
    /// finite coordinates.
    pub fn check(&self, triangles: &[[u32; 3]], vertices: usize) -> crate::Result<()> {
        let bad = |m: String| {
            Err(crate::LatticeError::Map(format!(
                "the generated texture atlas does not fit the mesh: {m}; open the mesh itself to generate it again"
            )))
        };
        if self.triangles.len() != triangles.len() {
            return bad(format!(
                "{} triangles for the mesh's {}",
                self.triangles.len(),
                triangles.len()
            ));
        }
        if self.vertex.len() != self.uv.len() {
            return bad(format!(
                "{} vertices with {} coordinates",
                self.vertex.len(),
                self.uv.len()
            ));
        }
        if self.size[0] == 0 || self.size[1] == 0 || self.size.iter().any(|&s| s > MAX_SIDE) {
            return bad(format!("a map of {}x{} texels", self.size[0], self.size[1]));
        }
        if let Some(i) = self.vertex.iter().position(|&v| v as usize >= vertices) {
            return bad(format!(
                "atlas vertex {i} names mesh vertex {}",
                self.vertex[i]
            ));
        }
        if let Some(i) = self
            .uv
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return bad(format!("atlas vertex {i} has no finite coordinates"));
        }
        if self.border.len() != self.triangles.len() {
            return bad(format!("{} border entries", self.border.len()));
        }
        for (t, (c, m)) in self.triangles.iter().zip(triangles).enumerate() {
            if c[0] == NONE && c[1] == NONE && c[2] == NONE {
                continue;
            }
            for k in 0..3 {
                let ok = (c[k] as usize) < self.uv.len() && self.vertex[c[k] as usize] == m[k];
                if !ok {
                    return bad(format!("triangle {t}'s corner {k} is not its vertex"));
                }
            }
        }
        Ok(())
    }

    /// For each triangle, a bit per edge (edge k joins corners k and k + 1) that lies on its
    /// chart's border: no other triangle of the atlas shares that pair of atlas vertices.
    pub fn border_edges(&self) -> Vec<u8> {
        let mut edges: Vec<(u64, u32)> = Vec::with_capacity(3 * self.triangles.len());
        for (t, c) in self.triangles.iter().enumerate() {
            if c.iter().any(|&i| i as usize >= self.uv.len()) {
                continue;
            }
            for k in 0..3 {
                let (a, b) = (c[k], c[(k + 1) % 3]);
                let key = (a.min(b) as u64) << 32 | a.max(b) as u64;
                edges.push((key, (t as u32) << 2 | k as u32));
            }
        }
        edges.par_sort_unstable();
        let mut border = vec![0u8; self.triangles.len()];
        let mut i = 0;
        while i < edges.len() {
            let mut j = i + 1;
            while j < edges.len() && edges[j].0 == edges[i].0 {
                j += 1;
            }
            if j - i == 1 {
                let e = edges[i].1;
                border[(e >> 2) as usize] |= 1 << (e & 3);
            }
            i = j;
        }
        border
    }

    /// Generates an atlas for `skin` with texels of `texel` world units (see
    /// [`texel_size`]), its side clamped to [`MAX_SIDE`] (the texels grow instead).
    pub fn generate(skin: &Skin, texel: f64) -> Atlas {
        let mut charts = grow_charts(skin);
        let mut texel = texel;
        let mut enlarged = false;
        loop {
            charts = split_overlapping(skin, charts, texel);
            let flat: Vec<FlatChart> = charts.par_iter().map(|c| flatten(skin, c, texel)).collect();
            let placed = pack::pack(&flat);
            let side = placed.size[0].max(placed.size[1]);
            if side > MAX_SIDE {
                // wider than the largest map: the same charts at coarser texels
                texel *= side as f64 / MAX_SIDE as f64 * 1.02;
                continue;
            }
            if side < MIN_SIDE * 9 / 10 && !enlarged {
                // finer texels, as fine as a MIN_SIDE map allows (laid out again, so the
                // gutters and the overlap test are in the map's own texels)
                texel *= side as f64 / MIN_SIDE as f64;
                enlarged = true;
                continue;
            }
            let atlas = assemble(skin, &flat, &placed);
            // a chart whose texel centres fell between its overlapping slivers in its own
            // grid may cover one twice in the map's: split, and laid out again
            let bad = coverage::charts_sharing_texels(&atlas, &flat);
            if bad.is_empty() {
                return atlas;
            }
            charts = charts
                .into_iter()
                .enumerate()
                .flat_map(|(i, c)| {
                    if bad.binary_search(&i).is_ok() && c.triangles.len() > 1 {
                        split(skin, c, texel)
                    } else {
                        vec![c]
                    }
                })
                .collect();
        }
    }
}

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
            let p = q.map(|c| [c[0] * w, c[1] * h]);
            let a2 = 0.5
                * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                    - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]))
                    .abs();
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

/// World units a texel covers on a generated atlas for `skin` at `resolution` sites along
/// its longest axis: at most half a lattice site (a projected texel stretches by at most
/// 1 / CONE_COS), and as fine as a [`MIN_SIDE`] map allows at the atlas's expected fill.
pub fn texel_size(skin: &Skin, resolution: u32) -> f64 {
    let longest = (0..3)
        .map(|a| skin.hi[a] - skin.lo[a])
        .fold(0.0f64, f64::max);
    let site = longest / resolution.max(1) as f64;
    let area: f64 = surface_area(skin);
    let fine = (area / (0.7 * MIN_SIDE as f64 * MIN_SIDE as f64)).sqrt();
    let t = (0.5 * site).min(fine.max(f64::MIN_POSITIVE));
    if t > 0.0 && t.is_finite() {
        t
    } else {
        longest.max(1.0) / MIN_SIDE as f64
    }
}

/// The atlas Marrow paints a mesh in where it has no texture coordinates of its own:
/// [`Atlas::generate`] at [`texel_size`] for the finer of `resolution` and the resolution
/// [`crate::suggested_resolution`] gives the skin.
pub fn for_painting(skin: &Skin, resolution: u32) -> Atlas {
    let suggested = crate::suggested_resolution(skin.lo, skin.hi);
    Atlas::generate(skin, texel_size(skin, resolution.max(suggested)))
}

/// Overlap shares from which Marrow reports a mesh's own texture coordinates as
/// overlapping (below it, the slivers of a careless unwrap).
pub const OVERLAP_REPORTED: f64 = 0.01;

/// The share of the skin's painted texels (at 1024 x 1024, the maps of meshes with their
/// own coordinates) that another triangle paints too, through its own texture coordinates
/// (TEXCOORD_0, not an atlas): [`Coverage::overlap`]. `None` without them.
pub fn uv_overlap(skin: &Skin) -> Option<f64> {
    let tc = skin.mesh.texcoords.as_ref()?;
    let tris = &skin.mesh.triangles;
    Some(
        coverage(
            1024,
            1024,
            skin.kept
                .iter()
                .map(|&t| tris[t as usize].map(|v| tc[v as usize])),
        )
        .overlap(),
    )
}

/// The kept triangles' total area.
pub fn surface_area(skin: &Skin) -> f64 {
    skin.kept
        .par_iter()
        .map(|&t| triangle_area(skin, t as usize))
        .sum()
}

fn triangle_area(skin: &Skin, t: usize) -> f64 {
    let [a, b, c] = skin.mesh.triangles[t].map(|v| skin.mesh.positions[v as usize]);
    0.5 * norm(cross(sub(b, a), sub(c, a)))
}

/// Each kept triangle's neighbours across its edges (`NONE` where the edge is open or
/// shared by more than two triangles), through welded vertices.
fn neighbours(skin: &Skin) -> Vec<[u32; 3]> {
    let tris = &skin.mesh.triangles;
    let mut edges: Vec<(u64, u32)> = skin
        .kept
        .par_iter()
        .flat_map_iter(|&t| {
            let w = tris[t as usize].map(|v| skin.weld[v as usize]);
            (0..3).map(move |k| {
                let (a, b) = (w[k], w[(k + 1) % 3]);
                ((a.min(b) as u64) << 32 | a.max(b) as u64, t << 2 | k as u32)
            })
        })
        .collect();
    edges.par_sort_unstable();
    let mut nb = vec![[NONE; 3]; tris.len()];
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 {
            j += 1;
        }
        if j - i == 2 {
            let (a, b) = (edges[i].1, edges[i + 1].1);
            if a >> 2 != b >> 2 {
                nb[(a >> 2) as usize][(a & 3) as usize] = b >> 2;
                nb[(b >> 2) as usize][(b & 3) as usize] = a >> 2;
            }
        }
        i = j;
    }
    nb
}

/// A chart: its triangles and the axis it is projected along.
struct Chart {
    triangles: Vec<u32>,
    axis: [f64; 3],
}

/// Charts grown breadth-first from the first unassigned triangle, in triangle order,
/// taking neighbours whose normal lies within the cone of `CONE_COS` around the seed's;
/// each projected along the area-weighted mean normal where every triangle lies within
/// the cone of that too, else along the seed's.
fn grow_charts(skin: &Skin) -> Vec<Chart> {
    let nb = neighbours(skin);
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
            for &o in &nb[t as usize] {
                if o != NONE
                    && chart_of[o as usize] == NONE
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
fn project(skin: &Skin, c: &Chart, texel: f64) -> Vec<[[f64; 2]; 3]> {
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
fn split_overlapping(skin: &Skin, charts: Vec<Chart>, texel: f64) -> Vec<Chart> {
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

fn split(skin: &Skin, c: Chart, texel: f64) -> Vec<Chart> {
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
    let nb = local_neighbours(skin, &c.triangles);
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
                if o != usize::MAX && part[o] == u32::MAX && side[o] == side[start] {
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

/// Neighbours within a set of triangles, by index into it.
fn local_neighbours(skin: &Skin, tris: &[u32]) -> Vec<[usize; 3]> {
    let mut edges: Vec<(u64, usize, usize)> = Vec::with_capacity(3 * tris.len());
    for (i, &t) in tris.iter().enumerate() {
        let w = skin.mesh.triangles[t as usize].map(|v| skin.weld[v as usize]);
        for k in 0..3 {
            let (a, b) = (w[k], w[(k + 1) % 3]);
            edges.push(((a.min(b) as u64) << 32 | a.max(b) as u64, i, k));
        }
    }
    edges.sort_unstable();
    let mut nb = vec![[usize::MAX; 3]; tris.len()];
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 {
            j += 1;
        }
        if j - i == 2 && edges[i].1 != edges[i + 1].1 {
            nb[edges[i].1][edges[i].2] = edges[i + 1].1;
            nb[edges[i + 1].1][edges[i + 1].2] = edges[i].1;
        }
        i = j;
    }
    nb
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
    corners: Vec<[[f64; 2]; 3]>,
    /// Its shape in each of the four quarter turns ([`turn`]) the packing may lay it in.
    pub(crate) shapes: [Shape; 4],
    /// Area in texels (for the packing's order).
    pub(crate) area: f64,
}

fn flatten(skin: &Skin, c: &Chart, texel: f64) -> FlatChart {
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
    let area = q
        .iter()
        .map(|t| {
            0.5 * ((t[1][0] - t[0][0]) * (t[2][1] - t[0][1])
                - (t[1][1] - t[0][1]) * (t[2][0] - t[0][0]))
                .abs()
        })
        .sum();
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

/// The atlas from the packed charts: one atlas vertex per (chart, mesh vertex).
fn assemble(skin: &Skin, flat: &[FlatChart], placed: &pack::Placed) -> Atlas {
    let n = skin.mesh.triangles.len();
    let nv = skin.mesh.positions.len();
    let [w, h] = placed.size;
    let mut triangles = vec![[NONE; 3]; n];
    let mut uv = Vec::new();
    let mut vertex = Vec::new();
    let mut stamp = vec![NONE; nv];
    let mut slot = vec![0u32; nv];
    for (ci, c) in flat.iter().enumerate() {
        let [ox, oy] = placed.origin[ci].map(|o| o as f64);
        let (kk, box_size) = (placed.turn[ci], c.shapes[0].size);
        for (k, &t) in c.triangles.iter().enumerate() {
            let tri = skin.mesh.triangles[t as usize];
            for j in 0..3 {
                let v = tri[j] as usize;
                if stamp[v] != ci as u32 {
                    stamp[v] = ci as u32;
                    slot[v] = uv.len() as u32;
                    let p = turn(c.corners[k][j], box_size, kk);
                    uv.push([(ox + p[0]) / w as f64, (oy + p[1]) / h as f64]);
                    vertex.push(v as u32);
                }
                triangles[t as usize][j] = slot[v];
            }
        }
    }
    Atlas::from_parts(uv, vertex, triangles, placed.size, flat.len())
}

#[cfg(test)]
mod tests;
