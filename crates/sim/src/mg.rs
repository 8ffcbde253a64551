//! Geometric multigrid on the node grid, the preconditioner of the conjugate-gradient solve.
//!
//! Every level is a node grid with the same 27-slot block stencil: level 0 is the body's,
//! each coarser level takes every other node along each axis. Prolongation is trilinear
//! (a fine node halfway between coarse nodes takes half of each), restriction its transpose,
//! and the coarse operator is Galerkin's `P^T A P` (so holes, thin parts and a 1:100,000
//! material contrast are seen as they are, not as a re-meshed guess). Smoothing is
//! Gauss-Seidel in eight colours (nodes of equal parity in x, y and z share no stencil
//! entry, so each colour updates in parallel, in a fixed order): forward before the coarse
//! correction, backward after, which makes the V-cycle symmetric, as conjugate gradients
//! need. Pinned nodes are left out of every level.

use glam::{DMat3, DVec3, Mat3, Mat3A, Vec3A};
use rayon::prelude::*;

use crate::body::NONE;
use crate::hex::SELF_SLOT;

/// Below this many nodes work runs on one thread (rayon's hand-off costs more).
const SERIAL: usize = 256;

/// `m x` with `m` widened to double precision.
#[inline(always)]
fn mul(m: &Mat3, x: DVec3) -> DVec3 {
    m.x_axis.as_dvec3() * x.x + m.y_axis.as_dvec3() * x.y + m.z_axis.as_dvec3() * x.z
}

/// One level of the hierarchy.
pub(crate) struct Level {
    /// Node grid coordinates at this level.
    pub(crate) ijk: Vec<[u32; 3]>,
    pub(crate) nbr: Vec<[u32; 27]>,
    /// 27 blocks a node, single precision (see `Simulation::blocks`).
    pub(crate) blocks: Vec<Mat3>,
    inv_diag: Vec<Mat3A>,
    /// Nodes taking part (free, with a positive diagonal).
    active: Vec<bool>,
    colors: [Vec<u32>; 8],
    /// Parents on the next coarser level of each node here: (coarse node, weight).
    pub(crate) parents: Vec<[(u32, f64); 8]>,
}

/// A multigrid hierarchy for one linear system.
pub(crate) struct Multigrid {
    levels: Vec<Level>,
    /// Pre- and post-smoothing sweeps.
    sweeps: usize,
    /// Symmetric sweeps on the coarsest level, where it is not solved directly.
    coarse_sweeps: usize,
    /// The coarsest level's matrix factored, where it is small and positive definite.
    direct: Option<Direct>,
}

/// Most coarsest-level nodes solved directly: a dense Cholesky factor of 3 x 128 unknowns
/// costs about 19 M flops once a step, where the 32 Gauss-Seidel sweeps it replaces cost
/// 110,000 block products every V-cycle (a third of a V-cycle on a 700-node body).
const DIRECT_MAX: usize = 128;

/// The coarsest level's matrix over its active nodes, factored by dense Cholesky (double
/// precision, lower triangle, row-major). An exact solve of a symmetric matrix keeps the
/// V-cycle symmetric.
struct Direct {
    nodes: Vec<u32>,
    l: Vec<f64>,
    n: usize,
}

impl Direct {
    fn new(lv: &Level) -> Option<Direct> {
        let nodes: Vec<u32> = (0..lv.len())
            .filter(|&i| lv.active[i])
            .map(|i| i as u32)
            .collect();
        if nodes.is_empty() || nodes.len() > DIRECT_MAX {
            return None;
        }
        let mut index = vec![NONE; lv.len()];
        for (k, &i) in nodes.iter().enumerate() {
            index[i as usize] = k as u32;
        }
        let n = 3 * nodes.len();
        let mut a = vec![0.0f64; n * n];
        for (k, &i) in nodes.iter().enumerate() {
            let i = i as usize;
            for (s, &j) in lv.nbr[i].iter().enumerate() {
                if j == NONE || index[j as usize] == NONE {
                    continue;
                }
                let c = index[j as usize] as usize;
                let m = lv.blocks[27 * i + s];
                for q in 0..3 {
                    let col = m.col(q);
                    for r in 0..3 {
                        a[(3 * k + r) * n + 3 * c + q] = col[r] as f64;
                    }
                }
            }
        }
        // Cholesky-Crout, row by row of the lower triangle (the upper one is never read)
        for j in 0..n {
            let row_j: Vec<f64> = a[j * n..j * n + j].to_vec();
            let d = a[j * n + j] - row_j.iter().map(|v| v * v).sum::<f64>();
            if !(d > 0.0 && d.is_finite()) {
                return None;
            }
            let d = d.sqrt();
            a[j * n + j] = d;
            for i in j + 1..n {
                let dotp: f64 = a[i * n..i * n + j]
                    .iter()
                    .zip(&row_j)
                    .map(|(p, q)| p * q)
                    .sum();
                a[i * n + j] = (a[i * n + j] - dotp) / d;
            }
        }
        Some(Direct { nodes, l: a, n })
    }

    /// `z = A^-1 r` on the active nodes (the others left at zero).
    fn solve(&self, r: &[Vec3A], z: &mut [Vec3A]) {
        let (n, l) = (self.n, &self.l);
        let mut y: Vec<f64> = self
            .nodes
            .iter()
            .flat_map(|&i| r[i as usize].to_array().map(f64::from))
            .collect();
        for i in 0..n {
            let s: f64 = l[i * n..i * n + i]
                .iter()
                .zip(&y[..i])
                .map(|(p, q)| p * q)
                .sum();
            y[i] = (y[i] - s) / l[i * n + i];
        }
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n).map(|k| l[k * n + i] * y[k]).sum();
            y[i] = (y[i] - s) / l[i * n + i];
        }
        for (k, &i) in self.nodes.iter().enumerate() {
            z[i as usize] = Vec3A::new(y[3 * k] as f32, y[3 * k + 1] as f32, y[3 * k + 2] as f32);
        }
    }
}

/// Numbers the entries of a dense grid map (`dims`, x fastest) marked 0, in grid order, and
/// gives their grid coordinates (the others stay NONE).
pub(crate) fn number_marked(map: &mut [u32], dims: [usize; 3]) -> Vec<[u32; 3]> {
    let mut out = Vec::new();
    for (k, v) in map.iter_mut().enumerate() {
        if *v == 0 {
            *v = out.len() as u32;
            out.push([
                (k % dims[0]) as u32,
                ((k / dims[0]) % dims[1]) as u32,
                (k / (dims[0] * dims[1])) as u32,
            ]);
        }
    }
    out
}

/// Each node's 27 neighbours (slot 13 itself), from a dense map of the grid (`dims`, x
/// fastest) to node indices (NONE where there is no node).
pub(crate) fn stencil_neighbours(
    ijk: &[[u32; 3]],
    dims: [usize; 3],
    map: &[u32],
) -> Vec<[u32; 27]> {
    ijk.par_iter()
        .map(|c| {
            std::array::from_fn(|sl| {
                let d = [sl % 3, (sl / 3) % 3, sl / 9];
                let q = [0, 1, 2].map(|a| c[a] as i64 + d[a] as i64 - 1);
                if (0..3).all(|a| q[a] >= 0 && (q[a] as usize) < dims[a]) {
                    map[q[0] as usize + dims[0] * (q[1] as usize + dims[1] * q[2] as usize)]
                } else {
                    NONE
                }
            })
        })
        .collect()
}

fn colors_of(ijk: &[[u32; 3]], active: &[bool]) -> [Vec<u32>; 8] {
    let mut c: [Vec<u32>; 8] = Default::default();
    for (i, p) in ijk.iter().enumerate() {
        if active[i] {
            c[((p[0] & 1) + 2 * (p[1] & 1) + 4 * (p[2] & 1)) as usize].push(i as u32);
        }
    }
    c
}

fn inverses(blocks: &[Mat3], active: &mut [bool]) -> Vec<Mat3A> {
    active
        .par_iter_mut()
        .enumerate()
        .map(|(i, a)| {
            let d = blocks[27 * i + SELF_SLOT].as_dmat3();
            if *a && d.determinant() > 0.0 {
                Mat3A::from(d.inverse().as_mat3())
            } else {
                *a = false;
                Mat3A::ZERO
            }
        })
        .collect()
}

impl Level {
    fn new(
        ijk: Vec<[u32; 3]>,
        nbr: Vec<[u32; 27]>,
        blocks: Vec<Mat3>,
        mut active: Vec<bool>,
    ) -> Level {
        let inv_diag = inverses(&blocks, &mut active);
        let colors = colors_of(&ijk, &active);
        Level {
            ijk,
            nbr,
            blocks,
            inv_diag,
            active,
            colors,
            parents: Vec::new(),
        }
    }

    /// A level whose blocks the caller fills ([`Level::refresh`] after each fill): every
    /// node taking part that has a positive diagonal.
    pub(crate) fn with_parents(
        ijk: Vec<[u32; 3]>,
        nbr: Vec<[u32; 27]>,
        parents: Vec<[(u32, f64); 8]>,
    ) -> Level {
        let n = ijk.len();
        Level {
            ijk,
            nbr,
            blocks: vec![Mat3::ZERO; 27 * n],
            inv_diag: vec![Mat3A::ZERO; n],
            active: vec![true; n],
            colors: Default::default(),
            parents,
        }
    }

    /// After the blocks changed: the diagonal's inverses, the nodes taking part, colours.
    pub(crate) fn refresh(&mut self) {
        self.active.iter_mut().for_each(|a| *a = true);
        self.inv_diag = inverses(&self.blocks, &mut self.active);
        self.colors = colors_of(&self.ijk, &self.active);
    }

    pub(crate) fn len(&self) -> usize {
        self.ijk.len()
    }

    /// Row `i` of `A x`.
    #[inline]
    fn row(&self, i: usize, x: &[DVec3]) -> DVec3 {
        let bl = &self.blocks[27 * i..27 * i + 27];
        let mut s = DVec3::ZERO;
        for (sl, &j) in self.nbr[i].iter().enumerate() {
            if j != NONE {
                s += mul(&bl[sl], x[j as usize]);
            }
        }
        s
    }

    /// Row `i` of `A x` in single precision (the preconditioner's).
    #[inline]
    fn row32(&self, i: usize, x: &[Vec3A]) -> Vec3A {
        let bl = &self.blocks[27 * i..27 * i + 27];
        let mut s = Vec3A::ZERO;
        for (m, &j) in bl.iter().zip(&self.nbr[i]) {
            if j != NONE {
                let xj = x[j as usize];
                s += Vec3A::from(m.x_axis) * xj.x
                    + Vec3A::from(m.y_axis) * xj.y
                    + Vec3A::from(m.z_axis) * xj.z;
            }
        }
        s
    }

    /// One Gauss-Seidel sweep over the colours in `order`.
    fn sweep(&self, r: &[Vec3A], x: &mut [Vec3A], order: &[usize]) {
        for &c in order {
            let nodes = &self.colors[c];
            if nodes.len() < SERIAL {
                // small: in place (nodes of one colour share no stencil entry)
                for &i in nodes {
                    let i = i as usize;
                    x[i] += self.inv_diag[i] * (r[i] - self.row32(i, x));
                }
                continue;
            }
            let upd: Vec<Vec3A> = nodes
                .par_iter()
                .map(|&i| {
                    let i = i as usize;
                    x[i] + self.inv_diag[i] * (r[i] - self.row32(i, x))
                })
                .collect();
            for (&i, u) in nodes.iter().zip(upd) {
                x[i as usize] = u;
            }
        }
    }

    /// Builds the next coarser level (None when this one is small enough to be the last).
    fn coarsen(&mut self) -> Option<Level> {
        let n = self.len();
        let count = self.active.iter().filter(|&&a| a).count();
        if count <= 64 {
            return None;
        }
        let hi = self.ijk.iter().fold([0u32; 3], |m, p| {
            [m[0].max(p[0]), m[1].max(p[1]), m[2].max(p[2])]
        });
        let cd = hi.map(|h| (h / 2 + 2) as usize);
        let clin = |c: [u32; 3]| c[0] as usize + cd[0] * (c[1] as usize + cd[1] * c[2] as usize);
        // parents of every active fine node
        let parents: Vec<[(u32, f64, [u32; 3]); 8]> = (0..n)
            .into_par_iter()
            .map(|i| {
                let mut out = [(NONE, 0.0, [0u32; 3]); 8];
                if !self.active[i] {
                    return out;
                }
                let p = self.ijk[i];
                let opts = p.map(|v| {
                    if v % 2 == 0 {
                        [(v / 2, 1.0), (NONE, 0.0)]
                    } else {
                        [(v / 2, 0.5), (v / 2 + 1, 0.5)]
                    }
                });
                let mut k = 0;
                for a in opts[0] {
                    for b in opts[1] {
                        for c in opts[2] {
                            if a.0 != NONE && b.0 != NONE && c.0 != NONE {
                                out[k] = (0, a.1 * b.1 * c.1, [a.0, b.0, c.0]);
                                k += 1;
                            }
                        }
                    }
                }
                out
            })
            .collect();
        let mut cmap = vec![NONE; cd[0] * cd[1] * cd[2]];
        for ps in &parents {
            for &(_, w, c) in ps {
                if w > 0.0 {
                    cmap[clin(c)] = 0;
                }
            }
        }
        let cijk = number_marked(&mut cmap, cd);
        if cijk.len() * 2 > count {
            return None; // coarsening no longer pays
        }
        self.parents = parents
            .iter()
            .map(|ps| {
                ps.map(|(_, w, c)| {
                    if w > 0.0 {
                        (cmap[clin(c)], w)
                    } else {
                        (NONE, 0.0)
                    }
                })
            })
            .collect();
        let nc = cijk.len();
        let cnbr = stencil_neighbours(&cijk, cd, &cmap);
        // fine nodes by grid position, to find the children of a coarse node
        let fd = hi.map(|h| h as usize + 1);
        let flin = |c: [i64; 3]| -> Option<usize> {
            if (0..3).all(|a| c[a] >= 0 && (c[a] as usize) < fd[a]) {
                Some(c[0] as usize + fd[0] * (c[1] as usize + fd[1] * c[2] as usize))
            } else {
                None
            }
        };
        let mut fmap = vec![NONE; fd[0] * fd[1] * fd[2]];
        for (i, p) in self.ijk.iter().enumerate() {
            if self.active[i] {
                fmap[flin(p.map(|v| v as i64)).unwrap()] = i as u32;
            }
        }
        let cblocks = self.galerkin(&cijk, &fmap, &flin);
        Some(Level::new(cijk, cnbr, cblocks, vec![true; nc]))
    }
}

impl Level {
    /// The coarse operator `P^T A P` on the coarse nodes `cijk` (27 blocks each), from this
    /// level's blocks and parents; `fmap` finds a fine node by its grid position (`flin`).
    /// First `A P` row by row (each fine node's row reaches the coarse nodes of a 3 x 3 x 3
    /// window: the parents of its neighbours), then each coarse node sums its children's
    /// rows by their weights: every product is formed once, where taking the children of
    /// each coarse node through to their neighbours' parents formed each fine row once
    /// for every parent (3.4 times on average).
    fn galerkin(
        &self,
        cijk: &[[u32; 3]],
        fmap: &[u32],
        flin: &(dyn Fn([i64; 3]) -> Option<usize> + Sync),
    ) -> Vec<Mat3> {
        let n = self.len();
        // the window of fine node i starts at floor((p - 1) / 2) along each axis
        let lo = |p: [u32; 3]| p.map(|v| (v as i64 - 1).div_euclid(2));
        let ap: Vec<[DMat3; 27]> = (0..n)
            .into_par_iter()
            .map(|i| {
                let mut row = [DMat3::ZERO; 27];
                if !self.active[i] {
                    return row;
                }
                let base = lo(self.ijk[i]);
                let bl = &self.blocks[27 * i..27 * i + 27];
                for (sl, &j) in self.nbr[i].iter().enumerate() {
                    if j == NONE || !self.active[j as usize] {
                        continue;
                    }
                    let a = bl[sl].as_dmat3();
                    for &(cj, wj) in &self.parents[j as usize] {
                        if cj == NONE {
                            continue;
                        }
                        let q = cijk[cj as usize];
                        let d = [0, 1, 2].map(|k| (q[k] as i64 - base[k]) as usize);
                        row[d[0] + 3 * d[1] + 9 * d[2]] += a * wj;
                    }
                }
                row
            })
            .collect();
        let mut cblocks = vec![Mat3::ZERO; 27 * cijk.len()];
        cblocks
            .par_chunks_mut(27)
            .enumerate()
            .for_each(|(ci, dst)| {
                let mut out = [DMat3::ZERO; 27];
                let c = cijk[ci];
                for o in 0..27 {
                    let d = [o % 3, (o / 3) % 3, o / 9];
                    let f = [0, 1, 2].map(|a| 2 * c[a] as i64 + d[a] as i64 - 1);
                    let Some(fl) = flin(f) else { continue };
                    let i = fmap[fl];
                    if i == NONE {
                        continue;
                    }
                    let i = i as usize;
                    let wi = self.parents[i]
                        .iter()
                        .find(|p| p.0 == ci as u32)
                        .map_or(0.0, |p| p.1);
                    if wi == 0.0 {
                        continue;
                    }
                    let base = lo(self.ijk[i]);
                    for (s, o) in out.iter_mut().enumerate() {
                        // coarse neighbour s of ci in fine i's window
                        let off = [s % 3, (s / 3) % 3, s / 9];
                        let d = [0, 1, 2].map(|k| c[k] as i64 + off[k] as i64 - 1 - base[k]);
                        if d.iter().all(|&x| (0..3).contains(&x)) {
                            *o += ap[i][(d[0] + 3 * d[1] + 9 * d[2]) as usize] * wi;
                        }
                    }
                }
                for (d, o) in dst.iter_mut().zip(&out) {
                    *d = o.as_mat3();
                }
            });
        cblocks
    }
}

impl Multigrid {
    /// A hierarchy for the system of `blocks` (27 per node) on the node grid `ijk`, pinned
    /// nodes left out.
    pub(crate) fn new(
        ijk: Vec<[u32; 3]>,
        nbr: Vec<[u32; 27]>,
        blocks: Vec<Mat3>,
        pinned: &[bool],
    ) -> Multigrid {
        let active: Vec<bool> = pinned.iter().map(|p| !p).collect();
        let mut levels = vec![Level::new(ijk, nbr, blocks, active)];
        while levels.len() < 12 {
            let last = levels.last_mut().unwrap();
            match last.coarsen() {
                Some(l) => levels.push(l),
                None => break,
            }
        }
        let direct = Direct::new(levels.last().unwrap());
        Multigrid {
            levels,
            sweeps: 1,
            coarse_sweeps: 16,
            direct,
        }
    }

    /// A hierarchy of levels the caller fills (see [`Level::with_parents`]); call
    /// [`Multigrid::refresh`] after each fill.
    pub(crate) fn from_levels(levels: Vec<Level>) -> Multigrid {
        Multigrid {
            levels,
            sweeps: 1,
            coarse_sweeps: 16,
            direct: None,
        }
    }

    /// The levels, to fill their blocks.
    pub(crate) fn levels_mut(&mut self) -> &mut [Level] {
        &mut self.levels
    }

    /// After the blocks of every level changed: inverses, colours, the coarsest factor.
    pub(crate) fn refresh(&mut self) {
        self.levels.par_iter_mut().for_each(Level::refresh);
        self.direct = Direct::new(self.levels.last().unwrap());
    }

    /// Level `l`.
    #[cfg(test)]
    pub(crate) fn level(&self, l: usize) -> &Level {
        &self.levels[l]
    }

    /// Nodes of level `l`.
    pub(crate) fn level_len(&self, l: usize) -> usize {
        self.levels[l].len()
    }

    /// Number of levels.
    pub(crate) fn depth(&self) -> usize {
        self.levels.len()
    }

    /// The fine-level operator's blocks (for the outer iteration's products).
    pub(crate) fn apply(&self, x: &[DVec3], out: &mut [DVec3]) {
        let l = &self.levels[0];
        out.par_iter_mut().enumerate().for_each(|(i, o)| {
            *o = if l.active[i] {
                l.row(i, x)
            } else {
                DVec3::ZERO
            };
        });
    }

    /// Whether node i of the fine level takes part.
    pub(crate) fn active(&self, i: usize) -> bool {
        self.levels[0].active[i]
    }

    /// The fine level's blocks, given back.
    pub(crate) fn into_blocks(mut self) -> Vec<Mat3> {
        std::mem::take(&mut self.levels[0].blocks)
    }

    /// z = V-cycle(r): a symmetric positive definite approximation of `A^-1 r`, computed
    /// in single precision (SIMD-wide, and a preconditioner needs no more; the outer
    /// iteration's products and sums stay in double).
    pub(crate) fn precondition(&self, r: &[DVec3], z: &mut [DVec3]) {
        let r32: Vec<Vec3A> = r.par_iter().map(|v| v.as_vec3a()).collect();
        let mut z32 = vec![Vec3A::ZERO; r.len()];
        self.vcycle(0, &r32, &mut z32);
        z.par_iter_mut()
            .zip(z32.par_iter())
            .for_each(|(z, v)| *z = v.as_dvec3());
    }

    pub(crate) fn vcycle(&self, l: usize, r: &[Vec3A], z: &mut [Vec3A]) {
        const FORWARD: [usize; 8] = [0, 1, 2, 3, 4, 5, 6, 7];
        const BACKWARD: [usize; 8] = [7, 6, 5, 4, 3, 2, 1, 0];
        let lv = &self.levels[l];
        z.iter_mut().for_each(|v| *v = Vec3A::ZERO);
        if l + 1 == self.levels.len() {
            if let Some(d) = &self.direct {
                d.solve(r, z);
                return;
            }
            for _ in 0..self.coarse_sweeps {
                lv.sweep(r, z, &FORWARD);
                lv.sweep(r, z, &BACKWARD);
            }
            return;
        }
        for _ in 0..self.sweeps {
            lv.sweep(r, z, &FORWARD);
        }
        // residual, restricted
        let residual = |i: usize| {
            if lv.active[i] {
                r[i] - lv.row32(i, z)
            } else {
                Vec3A::ZERO
            }
        };
        let res: Vec<Vec3A> = if lv.len() < SERIAL {
            (0..lv.len()).map(residual).collect()
        } else {
            (0..lv.len()).into_par_iter().map(residual).collect()
        };
        let coarse = &self.levels[l + 1];
        let mut rc = vec![Vec3A::ZERO; coarse.len()];
        for (i, ps) in lv.parents.iter().enumerate() {
            if !lv.active[i] {
                continue;
            }
            for &(c, w) in ps {
                if c != NONE {
                    rc[c as usize] += w as f32 * res[i];
                }
            }
        }
        let mut zc = vec![Vec3A::ZERO; coarse.len()];
        self.vcycle(l + 1, &rc, &mut zc);
        let prolong = |(i, zi): (usize, &mut Vec3A)| {
            if lv.active[i] {
                for &(c, w) in &lv.parents[i] {
                    if c != NONE {
                        *zi += w as f32 * zc[c as usize];
                    }
                }
            }
        };
        if lv.len() < SERIAL {
            z.iter_mut().enumerate().for_each(prolong);
        } else {
            z.par_iter_mut().enumerate().for_each(prolong);
        }
        for _ in 0..self.sweeps {
            lv.sweep(r, z, &BACKWARD);
        }
    }
}

impl crate::cg::System for Multigrid {
    fn apply(&mut self, x: &[DVec3], out: &mut [DVec3]) {
        Multigrid::apply(self, x, out);
    }
    fn precondition(&mut self, r: &[DVec3], z: &mut [DVec3]) {
        Multigrid::precondition(self, r, z);
    }
    fn active(&self, i: usize) -> bool {
        Multigrid::active(self, i)
    }
}

#[cfg(test)]
mod tests;
