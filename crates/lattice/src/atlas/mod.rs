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

mod charts;
mod coverage;
mod flat;
mod pack;
mod quality;
mod resample;

pub use coverage::{coverage, Coverage};
pub use quality::Quality;
pub use resample::resample;

use rayon::prelude::*;

use crate::mesh::Skin;
use charts::{edge_key, for_each_edge, grow_charts, split, split_overlapping, triangle_area};
use flat::{flatten, turn, FlatChart};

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
                edges.push((edge_key(c[k], c[(k + 1) % 3]), (t as u32) << 2 | k as u32));
            }
        }
        let mut border = vec![0u8; self.triangles.len()];
        for_each_edge(&mut edges, |run| {
            if let [(_, e)] = *run {
                border[(e >> 2) as usize] |= 1 << (e & 3);
            }
        });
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
