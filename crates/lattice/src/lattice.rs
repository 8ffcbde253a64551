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
use crate::mesh::{try_normalize, Mesh, Skin};
use crate::occupancy::{occupancy, OccupancyStats};
use crate::weights::{interior, Interior};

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
        lap(&mut stats, "ranks");
        progress(BUILD_STEPS[2]);

        let nb = layer_start[1] as usize;
        let bvh = Bvh::new(&skin);
        // collected in place (an indexed iterator): a flat map's pieces were concatenated
        // afterwards on one core. The hint (the last hit of a run of ranks) only speeds the
        // search up, so where the pool splits the runs changes nothing
        let mut registrations: Vec<Registration> = Vec::with_capacity(nb);
        (0..nb)
            .into_par_iter()
            .with_min_len(256)
            .map_init(
                || None,
                |hint, r| {
                    let p = grid.site_centre(grid.ijk(lin[r] as usize));
                    let hit = bvh.closest(p, *hint);
                    *hint = Some(hit.slot as usize);
                    register(&skin, hit)
                },
            )
            .collect_into_vec(&mut registrations);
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
        let Interior {
            normal,
            defined,
            influence,
            flow_start,
            flow,
        } = interior(&grid, &cell_rank, &lin, &layer_start, n, settings.tau);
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

    /// Lays the skin's image maps out in `atlas` (a generated texture space), or back in the
    /// mesh's own texture coordinates with `None`: the mesh and every registration's `uv`
    /// change, nothing else. A lattice built on this geometry must lay its channels again
    /// ([`crate::Lattice::assemble`]).
    pub fn set_atlas(&mut self, atlas: Option<crate::Atlas>) -> Result<()> {
        if let Some(a) = &atlas {
            a.check(&self.skin.mesh.triangles, self.skin.mesh.positions.len())?;
        }
        self.skin.mesh.atlas = atlas;
        let skin = &self.skin;
        self.registrations
            .par_iter_mut()
            .for_each(|r| r.uv = paint_uv_at(skin, &r.hit));
        Ok(())
    }

    /// Ranks in increasing linear index (the export order).
    pub fn ranks_by_linear(&self) -> &[u32] {
        &self.by_linear
    }

    /// Every rank's linear index, surface distance, normal and influence, by rank: what
    /// [`Geometry::linear`], [`Geometry::distance`], [`Geometry::normal`] and
    /// [`Geometry::influence`] read one rank at a time, for readers of many sites.
    pub fn site_fields(&self) -> SiteFields<'_> {
        SiteFields {
            linear: &self.lin,
            distance: &self.dist,
            normal: &self.normal,
            influence: &self.influence,
        }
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
        if self.down.get().is_some() {
            return 0.0;
        }
        let clock = std::time::Instant::now();
        self.reverse();
        clock.elapsed().as_secs_f64()
    }

    /// Each site's consumer slots (see `down`), made on the first call.
    pub(crate) fn reverse(&self) -> &[[u32; 6]] {
        self.down.get_or_init(|| {
            let steps = self.grid.neighbour_steps();
            consumers(
                &self.layer_start,
                &self.flow_start,
                &self.flow,
                &self.lin,
                steps,
            )
        })
    }

    /// The sites whose average reads this rank (the next layer's consumers). The first
    /// call makes their index ([`Geometry::prepare_updates`]).
    #[inline]
    pub fn consumers(&self, rank: usize) -> impl Iterator<Item = u32> + '_ {
        slot_consumers(&self.reverse()[rank])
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

/// The consumers a site's slots name (each stored plus one, 0 past the last).
#[inline]
pub(crate) fn slot_consumers(slots: &[u32; 6]) -> impl Iterator<Item = u32> + '_ {
    slots.iter().take_while(|&&u| u != 0).map(|&u| u - 1)
}

/// A geometry's per-rank arrays ([`Geometry::site_fields`]), indexed by rank.
#[derive(Debug, Clone, Copy)]
pub struct SiteFields<'a> {
    /// Linear index `i + nx * (j + ny * k)`.
    pub linear: &'a [u32],
    /// Surface distance (SPEC 3).
    pub distance: &'a [u16],
    /// Unit normal (SPEC 4).
    pub normal: &'a [[f32; 3]],
    /// `dot(m, n)`, 0 outside every influence area.
    pub influence: &'a [f32],
}

/// SPEC 7: `s = clamp(1 - (d - 1) / (d_max - 1), 0, 1)`.
#[inline]
pub fn depth_weight(d: u32, d_max: u32) -> f64 {
    (1.0 - (d as f64 - 1.0) / (d_max as f64 - 1.0)).clamp(0.0, 1.0)
}

/// SPEC 7's final value in the working space of a site with propagated value `p` and depth
/// weight `s` ([`depth_weight`]): the channel's default `def` blended toward `p`.
#[inline(always)]
pub fn blend(def: f64, s: f64, p: f64) -> f64 {
    def + s * (p - def)
}

fn register(skin: &Skin, hit: SurfaceHit) -> Registration {
    Registration {
        hit,
        uv: paint_uv_at(skin, &hit),
        face_normal: skin.face_normals[hit.triangle as usize],
    }
}

/// The texture coordinates image maps are painted in at a hit (SPEC 5's `uv`: TEXCOORD_0,
/// or the generated atlas's), NaN where the triangle has none.
fn paint_uv_at(skin: &Skin, hit: &SurfaceHit) -> [f64; 2] {
    match skin.mesh.paint_uv(hit.triangle as usize) {
        Some(tc) => {
            let mut uv = [0.0; 2];
            for c in 0..3 {
                for a in 0..2 {
                    uv[a] += hit.bary[c] * tc[c][a];
                }
            }
            uv
        }
        None => [f64::NAN; 2],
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
