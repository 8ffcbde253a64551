//! The lattice geometry: SPEC sections 1 to 6 for everything that does not depend on a map
//! (sites, surface distance, normals, registration and the propagation weights).

use rayon::prelude::*;
use std::sync::OnceLock;

use crate::budget::{check_budget, check_expected_sites, DEFAULT_MEMORY_BUDGET};
use crate::bvh::{Bvh, SurfaceHit};
use crate::distance::surface_distance;
use crate::error::{LatticeError, Result};
use crate::grid::{Grid, AXES};
use crate::layers::{consumers, ranks, Ranks};
use crate::mesh::{dot, try_normalize, Mesh, Skin};
use crate::occupancy::{occupancy, OccupancyStats};

/// Which normal the boundary sites take (SPEC 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NormalMode {
    /// The poster's rule: away from the occupied neighbours (default).
    #[default]
    Lattice,
    /// The skin's interpolated vertex normal at the closest surface point (smoother).
    Mesh,
}

impl NormalMode {
    /// The name used in exports: "lattice" or "mesh".
    pub fn name(self) -> &'static str {
        match self {
            NormalMode::Lattice => "lattice",
            NormalMode::Mesh => "mesh",
        }
    }
}

/// Settings that fix the lattice geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Cells along the longest axis of the skin's bounding box (SPEC 1's N).
    pub resolution: u32,
    /// Influence threshold tau in [0, 1] (SPEC 6).
    pub tau: f64,
    /// Boundary normal rule.
    pub normals: NormalMode,
    /// Bytes a bake may use; a larger request is refused before it allocates.
    pub memory_budget: u64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            resolution: 64,
            tau: 0.0,
            normals: NormalMode::Lattice,
            memory_budget: DEFAULT_MEMORY_BUDGET,
        }
    }
}

/// Where a boundary site's paint comes from on the skin (SPEC 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Registration {
    /// Closest point on the skin.
    pub hit: SurfaceHit,
    /// TEXCOORD_0 there (NaN where the triangle has none).
    pub uv: [f64; 2],
    /// Unit face normal of the triangle.
    pub face_normal: [f64; 3],
}

/// Counts and timings of a bake, for reports.
#[derive(Debug, Clone, Default)]
pub struct BakeStats {
    /// Occupancy details.
    pub occupancy: OccupancyStats,
    /// Triangles skipped as degenerate.
    pub degenerate_triangles: usize,
    /// Boundary sites whose lattice normal used the face-normal fallback.
    pub normal_fallbacks: usize,
    /// Seconds per step: occupancy, distance, registration, normals, weights.
    pub seconds: Vec<(&'static str, f64)>,
}

/// The lattice geometry of one skin at one resolution.
///
/// Sites are numbered by *rank*: in increasing surface distance,
/// so each layer of equal distance is contiguous and the boundary sites are ranks `0..nb`;
/// within a layer, sites follow 8 x 8 x 8 bricks of the grid (see `from_occupancy`).
pub struct Geometry {
    /// The grid.
    pub grid: Grid,
    /// The settings it was built with.
    pub settings: Settings,
    /// The prepared skin.
    pub skin: Skin,
    pub(crate) cell_rank: Vec<u32>,
    pub(crate) lin: Vec<u32>,
    pub(crate) dist: Vec<u16>,
    pub(crate) layer_start: Vec<u32>,
    pub(crate) normal: Vec<[f32; 3]>,
    pub(crate) influence: Vec<f32>,
    pub(crate) defined: Vec<bool>,
    /// Per rank (and one past the last): start of its entries in `flow`.
    pub(crate) flow_start: Vec<u32>,
    /// (source rank, normalised weight) of each interior site's average.
    pub(crate) flow: Vec<FlowEntry>,
    /// The consumers of each site (the reverse of `flow`) plus one, 0-padded: made on
    /// first use ([`Geometry::prepare_updates`]), since only incremental updates read it
    /// and a bake that is only exported never needs it.
    pub(crate) down: OnceLock<Vec<[u32; 6]>>,
    pub(crate) registrations: Vec<Registration>,
    pub(crate) by_linear: Vec<u32>,
    /// What the bake found and how long it took.
    pub stats: BakeStats,
}

/// No site at this cell.
pub const EMPTY: u32 = u32::MAX;

/// A flow entry: source rank, weight.
pub(crate) type FlowEntry = (u32, f32);

/// The steps of [`Geometry::build_with_progress`], in order, as it names them.
pub const BUILD_STEPS: [&str; 4] = [
    "occupancy",
    "distance",
    "registration",
    "normals and weights",
];

impl Geometry {
    /// Builds the lattice geometry of `mesh` (SPEC 1 to 6, without maps).
    pub fn build(mesh: Mesh, settings: Settings) -> Result<Geometry> {
        Geometry::build_with_progress(mesh, settings, &|_| {})
    }

    /// [`Geometry::build`], telling `progress` the name of each step as it starts (the
    /// names of [`BUILD_STEPS`], in order).
    pub fn build_with_progress(
        mesh: Mesh,
        settings: Settings,
        progress: &(dyn Fn(&str) + Sync),
    ) -> Result<Geometry> {
        if !(0.0..=1.0).contains(&settings.tau) {
            return Err(LatticeError::Parameter(format!(
                "tau must lie in [0, 1] (got {}); 0 lets every inward neighbour contribute",
                settings.tau
            )));
        }
        let skin = mesh.prepare()?;
        let grid = Grid::place(skin.lo, skin.hi, settings.resolution)?;
        check_budget(&grid, None, settings.memory_budget)?;
        check_expected_sites(&skin, &grid, settings.memory_budget)?;
        let mut stats = BakeStats {
            degenerate_triangles: skin.degenerate,
            ..Default::default()
        };
        let mut clock = std::time::Instant::now();
        let mut lap = |stats: &mut BakeStats, name: &'static str| {
            let now = std::time::Instant::now();
            stats.seconds.push((name, (now - clock).as_secs_f64()));
            clock = now;
        };

        progress(BUILD_STEPS[0]);
        let (occ, occ_stats) = occupancy(&skin, &grid);
        stats.occupancy = occ_stats;
        lap(&mut stats, "occupancy");
        Geometry::from_occupancy_with_progress(skin, grid, occ, settings, stats, progress)
    }

    /// The rest of [`Geometry::build`] given the occupancy (0/1 per linear index) of `grid`:
    /// SPEC 3 to 6.
    pub fn from_occupancy(
        skin: Skin,
        grid: Grid,
        occ: Vec<u8>,
        settings: Settings,
        stats: BakeStats,
    ) -> Result<Geometry> {
        Geometry::from_occupancy_with_progress(skin, grid, occ, settings, stats, &|_| {})
    }

    fn from_occupancy_with_progress(
        skin: Skin,
        grid: Grid,
        occ: Vec<u8>,
        settings: Settings,
        mut stats: BakeStats,
        progress: &(dyn Fn(&str) + Sync),
    ) -> Result<Geometry> {
        progress(BUILD_STEPS[1]);
        if occ.len() != grid.len() {
            return Err(LatticeError::Parameter(format!(
                "occupancy has {} entries for a grid of {}",
                occ.len(),
                grid.len()
            )));
        }
        let mut clock = std::time::Instant::now();
        let mut lap = |stats: &mut BakeStats, name: &'static str| {
            let now = std::time::Instant::now();
            stats.seconds.push((name, (now - clock).as_secs_f64()));
            clock = now;
        };
        let dense = surface_distance(&grid, &occ);
        drop(occ);
        lap(&mut stats, "distance");
        let dmax = dense.par_iter().copied().max().unwrap_or(0) as usize;
        if dmax == 0 {
            return Err(LatticeError::Empty);
        }
        if grid.len() > u32::MAX as usize {
            return Err(LatticeError::Parameter(format!(
                "a lattice of {:?} sites is more than this version indexes (2^32); lower the resolution",
                grid.dims
            )));
        }
        if dmax > u16::MAX as usize {
            return Err(LatticeError::Parameter(format!(
                "the lattice is {dmax} sites deep, more than this version supports (65535); lower the resolution"
            )));
        }
        let Ranks {
            layer_start,
            lin,
            dist,
            cell_rank,
            by_linear,
        } = ranks(&grid, dense, dmax, settings.memory_budget)?;
        let m = lin.len();
        lap(&mut stats, "ranks");
        progress(BUILD_STEPS[2]);

        let nb = layer_start[1] as usize;
        let bvh = Bvh::new(&skin);
        let registrations: Vec<Registration> = (0..nb)
            .into_par_iter()
            .chunks(256)
            .flat_map_iter(|ranks| {
                let mut hint = None;
                ranks
                    .into_iter()
                    .map(|r| {
                        let p = grid.site_centre(grid.ijk(lin[r] as usize));
                        let hit = bvh.closest(p, hint);
                        hint = Some(hit.slot as usize);
                        register(&skin, hit)
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        lap(&mut stats, "registration");
        progress(BUILD_STEPS[3]);

        // SPEC 4: boundary normals
        let mut n = vec![[0.0f64; 3]; nb];
        let fallbacks: usize = n[..nb]
            .par_iter_mut()
            .enumerate()
            .map(|(r, out)| {
                let reg = &registrations[r];
                match settings.normals {
                    NormalMode::Lattice => {
                        let mut s = [0.0; 3];
                        for (d, nbr) in grid.neighbours(lin[r] as usize).iter().enumerate() {
                            if nbr.is_some_and(|c| cell_rank[c] != EMPTY) {
                                for a in 0..3 {
                                    s[a] += AXES[d][a];
                                }
                            }
                        }
                        match try_normalize([-s[0], -s[1], -s[2]]) {
                            Some(v) => {
                                *out = v;
                                0
                            }
                            None => {
                                *out = reg.face_normal;
                                1
                            }
                        }
                    }
                    NormalMode::Mesh => match skin_normal(&skin, &reg.hit) {
                        Some(v) => {
                            *out = v;
                            0
                        }
                        None => {
                            *out = reg.face_normal;
                            1
                        }
                    },
                }
            })
            .sum();
        stats.normal_fallbacks = fallbacks;
        // SPEC 4 (interior normals) and SPEC 6 (weights, carried normals, influence), fused:
        // one pass per layer over each site's lower neighbours, which all lie in the layer
        // below. So the f64 normals and carried normals are kept for two layers only, and
        // each layer's flow goes straight into the CSR arrays (entries in rank order): the
        // build never holds a per-site buffer of six slots or an f64 vector per site.
        let thr = settings.tau - 1e-6;
        let mut normal: Vec<[f32; 3]> = vec![[0.0; 3]; m];
        let mut defined = vec![false; m];
        let mut influence = vec![0.0f32; m];
        let mut flow_start = vec![0u32; m + 1];
        let interior = m - nb;
        let mut flow = FlowBuilder::new(interior * 3 + interior / 4);
        for r in 0..nb {
            normal[r] = n[r].map(|x| x as f32);
            defined[r] = true;
            influence[r] = dot(n[r], n[r]) as f32;
        }
        // the layer below (its first rank, its normals and carried normals, f64) and the
        // layer being made: scratch arrays allocated once, at the widest layer's size, and
        // reused (a fresh allocation per layer cost page faults on first touch and a TLB
        // flush on every core when it was given back)
        let widest = (1..=dmax)
            .map(|d| (layer_start[d] - layer_start[d - 1]) as usize)
            .max()
            .unwrap_or(0);
        let mut below_lo = 0usize;
        let mut n_below: Vec<[f64; 3]> = n;
        n_below.resize(widest, [0.0; 3]);
        let mut m_below: Vec<[f64; 3]> = n_below.clone();
        let mut n_layer: Vec<[f64; 3]> = vec![[0.0; 3]; widest];
        let mut m_layer: Vec<[f64; 3]> = vec![[0.0; 3]; widest];
        let mut outs_buf = vec![Out::default(); widest];
        let steps = grid.neighbour_steps();
        for d in 2..=dmax {
            let (lo, hi) = (layer_start[d - 1] as usize, layer_start[d] as usize);
            let (def_head, def_rest) = defined.split_at_mut(lo);
            let def_below = &def_head[below_lo..];
            let len = hi - lo;
            let below_len = lo - below_lo;
            let outs = &mut outs_buf[..len];
            // a block of sites at a time: first every site's six neighbours' ranks, loads
            // that do not wait on each other (the +z and -z neighbours lie a slab away and
            // mostly miss the cache), then each site's sums from them
            const BATCH: usize = 64;
            (
                n_layer[..len].par_chunks_mut(BATCH),
                m_layer[..len].par_chunks_mut(BATCH),
                outs.par_chunks_mut(BATCH),
                normal[lo..hi].par_chunks_mut(BATCH),
                def_rest[..len].par_chunks_mut(BATCH),
                influence[lo..hi].par_chunks_mut(BATCH),
            )
                .into_par_iter()
                .with_min_len(4)
                .enumerate()
                .for_each(|(b, (n_c, m_c, out_c, normal_c, def_c, infl_c))| {
                    let r0 = lo + b * BATCH;
                    let mut probed = [[0u32; 6]; BATCH];
                    for (i, ks) in probed[..n_c.len()].iter_mut().enumerate() {
                        let at_lin = lin[r0 + i] as isize;
                        for (k, step) in ks.iter_mut().zip(steps) {
                            *k = cell_rank[(at_lin + step) as usize];
                        }
                    }
                    let sites = n_c
                        .iter_mut()
                        .zip(m_c.iter_mut())
                        .zip(out_c.iter_mut())
                        .zip(normal_c.iter_mut())
                        .zip(def_c.iter_mut())
                        .zip(infl_c.iter_mut())
                        .zip(&probed);
                    for ((((((n_out, m_out), out), normal_out), def_out), infl_out), ks) in sites {
                        // lower neighbours in SPEC 4's order -x, +x, -y, +y, -z, +z. An interior
                        // site's six neighbours are all occupied and inside the grid (SPEC 3), and
                        // ranks go by distance, so a neighbour is lower exactly when its rank lies
                        // in the layer below: no bounds check, no distance read
                        let mut lower = [0u32; 6];
                        let mut nl = 0;
                        for &k in ks {
                            if (k as usize).wrapping_sub(below_lo) < below_len {
                                lower[nl] = k;
                                nl += 1;
                            }
                        }
                        let lower = &lower[..nl];
                        let at = |k: u32| k as usize - below_lo;
                        let mut s = [0.0; 3];
                        for &k in lower {
                            let v = n_below[at(k)];
                            for a in 0..3 {
                                s[a] += v[a];
                            }
                        }
                        let len = dot(s, s).sqrt();
                        // "where that sum is zero": |sum| <= 1e-9 (a cancelling sum leaves ~1e-16)
                        let ni = if len <= 1e-9 {
                            n_below[at(*lower
                                .first()
                                .expect("an interior site has a lower neighbour"))]
                        } else {
                            [s[0] / len, s[1] / len, s[2] / len]
                        };
                        let mut src = [0u32; 6];
                        let mut w = [0.0f64; 6];
                        let mut count = 0;
                        let mut total = 0.0;
                        let mut ms = [0.0; 3];
                        for &k in lower {
                            if !def_below[at(k)] {
                                continue;
                            }
                            let mk = m_below[at(k)];
                            let raw = dot(mk, ni);
                            if raw >= thr && raw != 0.0 {
                                src[count] = k;
                                w[count] = raw;
                                count += 1;
                                total += raw;
                                for a in 0..3 {
                                    ms[a] += raw * mk[a];
                                }
                            }
                        }
                        let mi = if count > 0 && total != 0.0 {
                            try_normalize(ms)
                        } else {
                            None
                        };
                        *n_out = ni;
                        *normal_out = ni.map(|x| x as f32);
                        if let Some(mi) = mi {
                            out.src = src;
                            for e in 0..count {
                                out.w[e] = (w[e] / total) as f32;
                            }
                            out.count = count as u8;
                            *m_out = mi;
                            *def_out = true;
                            *infl_out = dot(mi, ni) as f32;
                        } else {
                            out.count = 0;
                        }
                    }
                });
            flow.push_layer(outs, &mut flow_start[lo + 1..hi + 1]);
            below_lo = lo;
            std::mem::swap(&mut n_below, &mut n_layer);
            std::mem::swap(&mut m_below, &mut m_layer);
        }
        drop((n_below, m_below, n_layer, m_layer, outs_buf));
        let flow = flow.finish();
        lap(&mut stats, "normals_weights");
        Ok(Geometry {
            grid,
            settings,
            skin,
            cell_rank,
            lin,
            dist,
            layer_start,
            normal,
            influence,
            defined,
            flow_start,
            flow,
            down: OnceLock::new(),
            registrations,
            by_linear,
            stats,
        })
    }

    /// One line for status bars and reports: dimensions, sites, boundary sites, depth.
    pub fn summary(&self) -> String {
        let d = self.grid.dims;
        format!(
            "{} x {} x {} lattice: {} sites inside ({} on the boundary), {} deep",
            d[0],
            d[1],
            d[2],
            self.site_count(),
            self.boundary_count(),
            self.largest_distance()
        )
    }

    /// Number of occupied sites.
    pub fn site_count(&self) -> usize {
        self.lin.len()
    }

    /// Number of boundary sites (ranks `0..boundary_count()`).
    pub fn boundary_count(&self) -> usize {
        self.layer_start[1] as usize
    }

    /// The largest surface distance.
    pub fn largest_distance(&self) -> u32 {
        (self.layer_start.len() - 1) as u32
    }

    /// Ranks of the sites with surface distance `d` (1-based).
    pub fn layer(&self, d: u32) -> std::ops::Range<usize> {
        self.layer_start[d as usize - 1] as usize..self.layer_start[d as usize] as usize
    }

    /// Rank of the site at a linear index, or `None` where unoccupied.
    pub fn rank_at(&self, lin: usize) -> Option<usize> {
        let r = *self.cell_rank.get(lin)?;
        (r != EMPTY).then_some(r as usize)
    }

    /// Linear index of a rank.
    pub fn linear(&self, rank: usize) -> usize {
        self.lin[rank] as usize
    }

    /// Surface distance of a rank.
    pub fn distance(&self, rank: usize) -> u32 {
        self.dist[rank] as u32
    }

    /// Unit normal of a rank (SPEC 4).
    pub fn normal(&self, rank: usize) -> [f32; 3] {
        self.normal[rank]
    }

    /// Influence `dot(m, n)` of a rank; 0 outside every influence area.
    pub fn influence(&self, rank: usize) -> f32 {
        self.influence[rank]
    }

    /// Whether the propagated value is defined at a rank (inside some influence area).
    pub fn is_defined(&self, rank: usize) -> bool {
        self.defined[rank]
    }

    /// Registration of a boundary rank.
    pub fn registration(&self, rank: usize) -> &Registration {
        &self.registrations[rank]
    }

    /// Ranks in increasing linear index (the export order).
    pub fn ranks_by_linear(&self) -> &[u32] {
        &self.by_linear
    }

    /// The sites and normalised weights a rank's propagated value is averaged from.
    pub fn sources(&self, rank: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.flow[self.flow_start[rank] as usize..self.flow_start[rank + 1] as usize]
            .iter()
            .map(|&(s, w)| (s as usize, w as f64))
    }

    /// Makes the index incremental updates walk (each site's consumers, the flow's
    /// reverse: 24 B a site) if it is not made yet, and returns the seconds that took (0
    /// where it was there). A bake does not make it, since an export never reads it; the
    /// app calls this on its bake's worker so that the first brush stroke does not wait.
    /// Made in parallel: call it from outside the thread pool's own tasks, since a task
    /// that waited on it from inside could be the one it waits on.
    pub fn prepare_updates(&self) -> f64 {
        let mut seconds = 0.0;
        self.reverse(&mut seconds);
        seconds
    }

    fn reverse(&self, seconds: &mut f64) -> &[[u32; 6]] {
        self.down.get_or_init(|| {
            let clock = std::time::Instant::now();
            let steps = self.grid.neighbour_steps();
            let down = consumers(
                &self.layer_start,
                &self.flow_start,
                &self.flow,
                &self.lin,
                steps,
            );
            *seconds = clock.elapsed().as_secs_f64();
            down
        })
    }

    /// The sites whose average reads this rank (the next layer's consumers). The first
    /// call makes their index ([`Geometry::prepare_updates`]).
    #[inline]
    pub fn consumers(&self, rank: usize) -> impl Iterator<Item = u32> + '_ {
        self.reverse(&mut 0.0)[rank]
            .iter()
            .take_while(|&&u| u != 0)
            .map(|&u| u - 1)
    }

    /// Depth falloff `s` of SPEC 7 at a rank for a given `d_max`.
    pub fn depth_weight(&self, rank: usize, d_max: u32) -> f64 {
        depth_weight(self.dist[rank] as u32, d_max)
    }

    /// Approximate bytes held by this geometry.
    pub fn heap_bytes(&self) -> usize {
        self.cell_rank.len() * 4
            + self.lin.len() * (4 + 2 + 12 + 4 + 1 + 4 + 4 + 4)
            + self.flow_start.len() * 4
            + self.down.get().map_or(0, |d| d.len() * 24)
            + self.flow.len() * 8
            + self.registrations.len() * std::mem::size_of::<Registration>()
    }
}

/// One site's flow entries (source rank, weight), `count` of them (0 where the carried
/// normal is undefined), before they go into the CSR arrays.
#[derive(Clone, Copy, Default)]
struct Out {
    src: [u32; 6],
    w: [f32; 6],
    count: u8,
}

/// The flow's entries, appended a layer at a time.
struct FlowBuilder {
    /// Zeroed, so that its pages are mapped where the layers' blocks first write them, in
    /// parallel; sized for an estimate, grown if that is short, cut at the end.
    entries: Vec<FlowEntry>,
    used: usize,
}

impl FlowBuilder {
    fn new(estimate: usize) -> FlowBuilder {
        FlowBuilder {
            entries: vec![(0, 0.0); estimate],
            used: 0,
        }
    }

    /// Appends a layer's entries, `outs` a site each, and writes each site's end offset
    /// into `ends` (the CSR starts of the sites after them). In parallel by blocks of sites:
    /// each block's count of entries, their running sum over the blocks (a few dozen), then
    /// each block's offsets and entries written into its own pieces.
    fn push_layer(&mut self, outs: &[Out], ends: &mut [u32]) {
        const BLOCK: usize = 1 << 12;
        let counts: Vec<usize> = outs
            .par_chunks(BLOCK)
            .map(|b| b.iter().map(|o| o.count as usize).sum())
            .collect();
        let total: usize = counts.iter().sum();
        let need = self.used + total;
        if need > self.entries.len() {
            let grown = self.entries.len() + self.entries.len() / 4;
            self.entries.resize(need.max(grown), (0, 0.0));
        }
        let mut pieces = Vec::with_capacity(counts.len());
        let mut rest = &mut self.entries[self.used..need];
        let mut ends = ends;
        let mut at = self.used as u32;
        for (block, &count) in outs.chunks(BLOCK).zip(&counts) {
            let (piece, tail) = rest.split_at_mut(count);
            let (end, ends_tail) = ends.split_at_mut(block.len());
            pieces.push((block, piece, end, at));
            (rest, ends) = (tail, ends_tail);
            at += count as u32;
        }
        pieces
            .into_par_iter()
            .for_each(|(block, piece, end, mut at)| {
                let mut k = 0;
                for (o, end) in block.iter().zip(end) {
                    for e in 0..o.count as usize {
                        piece[k] = (o.src[e], o.w[e]);
                        k += 1;
                    }
                    at += o.count as u32;
                    *end = at;
                }
            });
        self.used = need;
    }

    fn finish(mut self) -> Vec<FlowEntry> {
        self.entries.truncate(self.used);
        self.entries
    }
}

/// SPEC 7: `s = clamp(1 - (d - 1) / (d_max - 1), 0, 1)`.
#[inline]
pub fn depth_weight(d: u32, d_max: u32) -> f64 {
    (1.0 - (d as f64 - 1.0) / (d_max as f64 - 1.0)).clamp(0.0, 1.0)
}

fn register(skin: &Skin, hit: SurfaceHit) -> Registration {
    let tri = skin.mesh.triangles[hit.triangle as usize];
    let uv = match &skin.mesh.texcoords {
        Some(tc) => {
            let mut uv = [0.0; 2];
            for c in 0..3 {
                for a in 0..2 {
                    uv[a] += hit.bary[c] * tc[tri[c] as usize][a];
                }
            }
            uv
        }
        None => [f64::NAN; 2],
    };
    Registration {
        hit,
        uv,
        face_normal: skin.face_normals[hit.triangle as usize],
    }
}

/// The skin's interpolated vertex normal at a hit (`None` where it cancels).
fn skin_normal(skin: &Skin, hit: &SurfaceHit) -> Option<[f64; 3]> {
    let tri = skin.mesh.triangles[hit.triangle as usize];
    let mut v = [0.0; 3];
    for c in 0..3 {
        let n = skin.vertex_normals[tri[c] as usize];
        for a in 0..3 {
            v[a] += hit.bary[c] * n[a];
        }
    }
    try_normalize(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Layers of random counts appended from an estimate far too small (so the entries
    /// grow several times, blocks straddling the growth) equal a serial CSR build.
    #[test]
    fn flow_layers_equal_a_serial_build() {
        let mut state = crate::test_random::lcg(99);
        let mut next = move || (state() >> 33) as u32;
        let layers = [1usize, 5000, 9000, 0, 12_345, 3];
        let sites: usize = layers.iter().sum();
        let mut flow = FlowBuilder::new(10);
        let mut starts = vec![0u32; sites + 1];
        let (mut expected, mut expected_starts) = (Vec::new(), vec![0u32]);
        let mut lo = 0;
        for len in layers {
            let outs: Vec<Out> = (0..len)
                .map(|_| {
                    let mut o = Out {
                        count: (next() % 7) as u8,
                        ..Default::default()
                    };
                    for e in 0..o.count as usize {
                        o.src[e] = next();
                        o.w[e] = next() as f32;
                    }
                    o
                })
                .collect();
            flow.push_layer(&outs, &mut starts[lo + 1..lo + len + 1]);
            for o in &outs {
                expected.extend((0..o.count as usize).map(|e| (o.src[e], o.w[e])));
                expected_starts.push(expected.len() as u32);
            }
            lo += len;
        }
        assert!(expected.len() > 40_000, "{} entries", expected.len());
        assert_eq!(starts, expected_starts);
        assert_eq!(flow.finish(), expected);
    }
}
