//! The lattice geometry: SPEC sections 1 to 6 for everything that does not depend on a map
//! (sites, surface distance, normals, registration and the propagation weights).

use rayon::prelude::*;

use crate::bvh::{Bvh, SurfaceHit};
use crate::distance::surface_distance;
use crate::error::{LatticeError, Result};
use crate::grid::{Grid, AXES};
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

/// Default memory budget of a bake: 8 GiB.
pub const DEFAULT_MEMORY_BUDGET: u64 = 8 << 30;

/// Bytes per grid cell while building (occupancy, dense distance, dense site index).
pub const BYTES_PER_CELL: u64 = 9;
/// Bytes per occupied site while building (peak, one channel); see ARCHITECTURE.md.
pub const BYTES_PER_SITE: u64 = 170;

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
/// Sites are numbered by *rank*: in increasing surface distance, then increasing linear index,
/// so each layer of equal distance is contiguous and the boundary sites are ranks `0..nb`.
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
    pub(crate) flow_start: Vec<u32>,
    pub(crate) flow_src: Vec<u32>,
    pub(crate) flow_w: Vec<f64>,
    pub(crate) down_start: Vec<u32>,
    pub(crate) down_dst: Vec<u32>,
    pub(crate) registrations: Vec<Registration>,
    pub(crate) by_linear: Vec<u32>,
    /// What the bake found and how long it took.
    pub stats: BakeStats,
}

/// No site at this cell.
pub const EMPTY: u32 = u32::MAX;

fn check_budget(grid: &Grid, sites: Option<usize>, budget: u64) -> Result<()> {
    let cells = grid.len() as u64;
    let s = sites.unwrap_or(0) as u64;
    let estimate = cells * BYTES_PER_CELL + s * BYTES_PER_SITE;
    if estimate > budget {
        return Err(LatticeError::OverBudget {
            dims: grid.dims,
            sites: sites.unwrap_or(grid.len()),
            estimate,
            budget,
        });
    }
    Ok(())
}

/// Estimated peak bytes of a bake of `mesh`'s bounding box at `resolution`, before knowing
/// how many sites are inside (assumes half the grid is).
pub fn estimate_bytes(grid: &Grid) -> u64 {
    grid.len() as u64 * BYTES_PER_CELL + grid.len() as u64 / 2 * BYTES_PER_SITE
}

impl Geometry {
    /// Builds the lattice geometry of `mesh` (SPEC 1 to 6, without maps).
    pub fn build(mesh: Mesh, settings: Settings) -> Result<Geometry> {
        if !(0.0..=1.0).contains(&settings.tau) {
            return Err(LatticeError::Parameter(format!(
                "tau must lie in [0, 1] (got {}); 0 lets every inward neighbour contribute",
                settings.tau
            )));
        }
        let skin = mesh.prepare()?;
        let grid = Grid::place(skin.lo, skin.hi, settings.resolution)?;
        check_budget(&grid, None, settings.memory_budget)?;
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

        let (occ, occ_stats) = occupancy(&skin, &grid);
        stats.occupancy = occ_stats;
        lap(&mut stats, "occupancy");
        Geometry::from_occupancy(skin, grid, occ, settings, stats)
    }

    /// The rest of [`Geometry::build`] given the occupancy (0/1 per linear index) of `grid`:
    /// SPEC 3 to 6.
    pub fn from_occupancy(
        skin: Skin,
        grid: Grid,
        occ: Vec<u8>,
        settings: Settings,
        mut stats: BakeStats,
    ) -> Result<Geometry> {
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
        let dmax = dense.par_iter().copied().max().unwrap_or(0) as usize;
        if dmax == 0 {
            return Err(LatticeError::Empty);
        }
        if dmax > u16::MAX as usize {
            return Err(LatticeError::Parameter(format!(
                "the lattice is {dmax} sites deep, more than this version supports (65535); lower the resolution"
            )));
        }
        // ranks: counting sort by distance, stable in linear index
        let mut layer_start = vec![0u32; dmax + 1];
        for &d in &dense {
            if d > 0 {
                layer_start[d as usize] += 1;
            }
        }
        for d in 1..=dmax {
            layer_start[d] += layer_start[d - 1];
        }
        let m = layer_start[dmax] as usize;
        check_budget(&grid, Some(m), settings.memory_budget)?;
        let mut next: Vec<u32> = layer_start[..dmax].to_vec();
        let mut cell_rank = vec![EMPTY; grid.len()];
        let mut lin = vec![0u32; m];
        let mut dist = vec![0u16; m];
        let mut by_linear = Vec::with_capacity(m);
        for (l, &d) in dense.iter().enumerate() {
            if d > 0 {
                let r = next[d as usize - 1];
                next[d as usize - 1] += 1;
                cell_rank[l] = r;
                lin[r as usize] = l as u32;
                dist[r as usize] = d as u16;
                by_linear.push(r);
            }
        }
        drop(dense);
        lap(&mut stats, "distance");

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

        // SPEC 4: boundary normals
        let mut n = vec![[0.0f64; 3]; m];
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
        // interior normals, layer by layer
        for d in 2..=dmax {
            let (lo, hi) = (layer_start[d - 1] as usize, layer_start[d] as usize);
            let (below, rest) = n.split_at_mut(lo);
            rest[..hi - lo]
                .par_iter_mut()
                .enumerate()
                .for_each(|(off, out)| {
                    let r = lo + off;
                    let mut s = [0.0; 3];
                    let mut first = None;
                    for nbr in grid.neighbours(lin[r] as usize).into_iter().flatten() {
                        let k = cell_rank[nbr];
                        if k != EMPTY && dist[k as usize] as usize == d - 1 {
                            let v = below[k as usize];
                            first.get_or_insert(v);
                            for a in 0..3 {
                                s[a] += v[a];
                            }
                        }
                    }
                    let len = dot(s, s).sqrt();
                    // "where that sum is zero": |sum| <= 1e-9 (a cancelling sum leaves ~1e-16)
                    *out = if len <= 1e-9 {
                        first.expect("an interior site has a lower neighbour")
                    } else {
                        [s[0] / len, s[1] / len, s[2] / len]
                    };
                });
        }
        lap(&mut stats, "normals");

        // SPEC 6: weights, carried normals and influence
        let thr = settings.tau - 1e-6;
        let mut mvec = vec![[0.0f64; 3]; m];
        let mut defined = vec![false; m];
        let mut influence = vec![0.0f32; m];
        let mut flow_start = vec![0u32; m + 1];
        let mut flow_src: Vec<u32> = Vec::with_capacity(m * 3);
        let mut flow_w: Vec<f64> = Vec::with_capacity(m * 3);
        for r in 0..nb {
            mvec[r] = n[r];
            defined[r] = true;
            influence[r] = dot(n[r], n[r]) as f32;
        }
        struct SiteFlow {
            src: [u32; 6],
            w: [f64; 6],
            count: u8,
            m: [f64; 3],
        }
        // one buffer for every layer: a fresh allocation per layer costs more in page faults
        // than the work itself
        let mut flows: Vec<Option<SiteFlow>> = Vec::new();
        for d in 2..=dmax {
            let (lo, hi) = (layer_start[d - 1] as usize, layer_start[d] as usize);
            (lo..hi)
                .into_par_iter()
                .map(|r| {
                    let ni = n[r];
                    let mut f = SiteFlow {
                        src: [0; 6],
                        w: [0.0; 6],
                        count: 0,
                        m: [0.0; 3],
                    };
                    let mut total = 0.0;
                    let mut any = false;
                    for nbr in grid.neighbours(lin[r] as usize).into_iter().flatten() {
                        let k = cell_rank[nbr];
                        if k == EMPTY || dist[k as usize] as usize != d - 1 || !defined[k as usize] {
                            continue;
                        }
                        let mk = mvec[k as usize];
                        let raw = dot(mk, ni);
                        if raw >= thr {
                            let c = f.count as usize;
                            f.src[c] = k;
                            f.w[c] = raw;
                            f.count += 1;
                            total += raw;
                            any |= raw != 0.0;
                            for a in 0..3 {
                                f.m[a] += raw * mk[a];
                            }
                        }
                    }
                    if !any || total == 0.0 {
                        return None;
                    }
                    // keep only the non-zero weights, normalised
                    let mut c = 0;
                    for e in 0..f.count as usize {
                        if f.w[e] != 0.0 {
                            f.src[c] = f.src[e];
                            f.w[c] = f.w[e] / total;
                            c += 1;
                        }
                    }
                    f.count = c as u8;
                    f.m = try_normalize(f.m)?;
                    Some(f)
                })
                .collect_into_vec(&mut flows);
            for (off, f) in flows.iter().enumerate() {
                let r = lo + off;
                if let Some(f) = f {
                    for e in 0..f.count as usize {
                        flow_src.push(f.src[e]);
                        flow_w.push(f.w[e]);
                    }
                    mvec[r] = f.m;
                    defined[r] = true;
                    influence[r] = dot(f.m, n[r]) as f32;
                }
                flow_start[r + 1] = flow_src.len() as u32;
            }
        }
        for r in 0..nb {
            flow_start[r + 1] = 0;
        }
        drop(mvec);
        lap(&mut stats, "weights");
        // consumers of each site (the reverse of the flow)
        let mut down_start = vec![0u32; m + 1];
        for &s in &flow_src {
            down_start[s as usize + 1] += 1;
        }
        for r in 0..m {
            down_start[r + 1] += down_start[r];
        }
        let mut fill = down_start.clone();
        let mut down_dst = vec![0u32; flow_src.len()];
        for r in 0..m {
            for e in flow_start[r] as usize..flow_start[r + 1] as usize {
                let s = flow_src[e] as usize;
                down_dst[fill[s] as usize] = r as u32;
                fill[s] += 1;
            }
        }
        let normal = n
            .par_iter()
            .map(|v| [v[0] as f32, v[1] as f32, v[2] as f32])
            .collect();
        lap(&mut stats, "reverse");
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
            flow_src,
            flow_w,
            down_start,
            down_dst,
            registrations,
            by_linear,
            stats,
        })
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
        let r = self.flow_start[rank] as usize..self.flow_start[rank + 1] as usize;
        self.flow_src[r.clone()]
            .iter()
            .zip(&self.flow_w[r])
            .map(|(&s, &w)| (s as usize, w))
    }

    /// Depth falloff `s` of SPEC 7 at a rank for a given `d_max`.
    pub fn depth_weight(&self, rank: usize, d_max: u32) -> f64 {
        depth_weight(self.dist[rank] as u32, d_max)
    }

    /// Approximate bytes held by this geometry.
    pub fn heap_bytes(&self) -> usize {
        self.cell_rank.len() * 4
            + self.lin.len() * (4 + 2 + 12 + 4 + 1 + 4 + 4 + 4)
            + self.flow_src.len() * (4 + 8 + 4)
            + self.registrations.len() * std::mem::size_of::<Registration>()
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
