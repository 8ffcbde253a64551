//! The step's linear solve without an assembled fine matrix: conjugate gradients
//! preconditioned by a multigrid V-cycle whose fine level is matrix-free (`kernel.rs`:
//! products element by element, smoothing by Chebyshev polynomials in the block-Jacobi
//! preconditioned operator) and whose coarse levels are kept across steps and turned by the
//! elements' rotations (`cells.rs`), smoothed by the colour Gauss-Seidel of `mg.rs` and
//! solved directly at the coarsest.
//!
//! The fine matrix of `mg.rs`'s method (27 blocks a node, 39.5 MB at 40,000 nodes) had to
//! be assembled every step and streamed four times an iteration; here a product reads each
//! element's rotation, two coefficients and its eight node indices (about 80 bytes), and
//! the arithmetic runs on the shared unit-cube matrix that stays in the first-level cache.

pub(crate) mod cells;
pub(crate) mod kernel;

use glam::{DMat3, DQuat, DVec3, Mat3A, Vec3A};
use rayon::prelude::*;

use crate::body::Body;
use crate::cg::System;
use crate::mg::{Level, Multigrid};
use cells::{CellLevel, Children, Elements};
use kernel::{Corners, Incidence, Op, Shared};

/// Coarsening stops at this many nodes (the coarsest level is then solved directly).
const COARSEST: usize = 64;
/// Chebyshev smoothing: polynomial degree, and the part of the spectrum it damps,
/// `[lambda_max / RANGE, lambda_max]` (the coarse levels take the rest).
const DEGREE: usize = 2;
const RANGE: f64 = 8.0;
/// Power iterations estimating `lambda_max`, and the margin over the estimate (a
/// polynomial smoother amplifies what lies above its interval).
const POWER: usize = 12;
const MARGIN: f64 = 1.1;
/// The fine residual is restricted in this many fixed parts (summed in order).
const RESTRICT_CHUNKS: usize = 4;

/// The solver's state: the hierarchy kept across steps and the step's operator.
pub(crate) struct MatrixFree {
    shared64: Shared<f64>,
    shared32: Shared<f32>,
    /// Nodes taking part (not pinned).
    active: Vec<bool>,
    all: Vec<bool>,
    cells: Vec<CellLevel>,
    coarse: Option<Multigrid>,
    /// The fine nodes' parents on the first coarse level.
    fine_parents: Vec<[(u32, f64); 8]>,
    spring_share: Vec<f64>,
    ersatz: bool,
    /// `lambda_max` of the block-Jacobi preconditioned operator and the coefficients it
    /// was estimated for.
    lambda: Option<([u64; 3], f64)>,
    rot64: Vec<[f64; 9]>,
    rot32: Vec<[f32; 9]>,
    coef64: Vec<[f64; 2]>,
    coef32: Vec<[f32; 2]>,
    diag64: Vec<f64>,
    diag32: Vec<f32>,
    zeros: Vec<f64>,
    inv_diag: Vec<Mat3A>,
    buf64: Vec<Corners<f64>>,
    buf32: Vec<Corners<f32>>,
    /// The smoother's residual and step, kept between calls.
    res: Vec<Vec3A>,
    d: Vec<Vec3A>,
    /// The matrix's coefficients this step: stiffness, ersatz damping, springs.
    c: f64,
}

fn columns<T: kernel::Real>(m: &DMat3) -> [T; 9] {
    let a = m.to_cols_array();
    std::array::from_fn(|k| T::of(a[k]))
}

impl MatrixFree {
    /// The hierarchy of `body` (its pinned nodes left out).
    pub(crate) fn new(body: &mut Body) -> MatrixFree {
        let _ = body.take_changes();
        let n = body.node_count();
        let ne = body.element_count();
        let active: Vec<bool> = (0..n).map(|i| !body.is_pinned(i)).collect();
        let ersatz = body.ersatz.iter().any(|&e| e != (0.0, 0.0));
        let mut mf = MatrixFree {
            shared64: Shared::new(&body.unit),
            shared32: Shared::new(&body.unit),
            active,
            all: vec![true; n],
            cells: Vec::new(),
            coarse: None,
            fine_parents: Vec::new(),
            spring_share: Vec::new(),
            ersatz,
            lambda: None,
            rot64: vec![[0.0; 9]; ne],
            rot32: vec![[0.0; 9]; ne],
            coef64: vec![[0.0; 2]; ne],
            coef32: vec![[0.0; 2]; ne],
            diag64: vec![0.0; n],
            diag32: vec![0.0; n],
            zeros: vec![0.0; n],
            inv_diag: vec![Mat3A::ZERO; n],
            buf64: kernel::corners(ne),
            buf32: kernel::corners(ne),
            res: Vec::new(),
            d: Vec::new(),
            c: 0.0,
        };
        mf.share_springs(body);
        if n > COARSEST {
            let mut levels: Vec<Level> = Vec::new();
            let mut min: Vec<[u32; 3]> = body
                .element_nodes
                .iter()
                .map(|ns| body.node_ijk[ns[0] as usize])
                .collect();
            let mut ijk = body.node_ijk.clone();
            while levels.len() < 12 {
                let (cells, level, parents) = cells::coarsen(&min, &ijk);
                let shrank = level.len() * 3 < ijk.len() * 2;
                match levels.last_mut() {
                    Some(l) => l.parents = parents,
                    None => mf.fine_parents = parents,
                }
                min = cells.cell_min(&level.ijk);
                ijk = level.ijk.clone();
                let last = level.len() <= COARSEST || !shrank || cells.len() == 1;
                mf.cells.push(cells);
                levels.push(level);
                if last {
                    break;
                }
            }
            mf.coarse = Some(Multigrid::from_levels(levels));
            mf.rebuild(body, None);
        }
        mf
    }

    fn share_springs(&mut self, body: &Body) {
        self.spring_share = (0..body.node_count())
            .map(|n| {
                let k = body.incident_of(n).len();
                if k > 0 {
                    body.spring[n] / k as f64
                } else {
                    0.0
                }
            })
            .collect();
    }

    /// Recomputes the coarse levels' rest matrices above the `elements` (all where None).
    fn rebuild(&mut self, body: &Body, elements: Option<&[u32]>) {
        let mut dirty: Option<Vec<u32>> = elements.map(|e| self.cells[0].parents_of(e));
        let ersatz = self.ersatz;
        for l in 0..self.cells.len() {
            let (below, here) = self.cells.split_at_mut(l);
            let here = &mut here[0];
            match below.last() {
                None => {
                    let kids = Elements {
                        body,
                        active: &self.active,
                        spring_share: &self.spring_share,
                    };
                    here.rebuild(&kids, ersatz, dirty.as_deref());
                }
                Some(b) => here.rebuild(b as &dyn Children, ersatz, dirty.as_deref()),
            }
            if let (Some(d), Some(next)) = (&dirty, self.cells.get(l + 1)) {
                dirty = Some(next.parents_of(d));
            }
        }
        self.lambda = None;
    }

    /// Takes the body's changes since the last step (a dab): the coarse levels above them.
    fn follow_changes(&mut self, body: &mut Body) {
        let (elements, nodes) = body.take_changes();
        if elements.is_empty() && nodes.is_empty() {
            return;
        }
        self.share_springs(body);
        if self.cells.is_empty() {
            return;
        }
        let mut touched = elements;
        for &n in &nodes {
            touched.extend(body.incident_of(n as usize).iter().map(|&(e, _)| e));
        }
        touched.sort_unstable();
        touched.dedup();
        self.rebuild(body, Some(&touched));
    }

    /// Sets up the step's matrix `M + c R K R^T + ce R K_ersatz R^T + s (springs + pulls)`
    /// at the elements' rotations `rot`.
    pub(crate) fn prepare(
        &mut self,
        body: &mut Body,
        rot: &[DQuat],
        (c, ce, s): (f64, f64, f64),
        pulls: &[(u32, f64, DVec3)],
    ) {
        self.follow_changes(body);
        self.c = c;
        let body = &*body;
        let h = body.h;
        let stored = body.stiffness.is_some();
        let mats: Vec<DMat3> = rot.par_iter().map(|q| DMat3::from_quat(*q)).collect();
        self.rot64
            .par_iter_mut()
            .zip(&mats)
            .for_each(|(r, m)| *r = columns(m));
        self.rot32
            .par_iter_mut()
            .zip(&mats)
            .for_each(|(r, m)| *r = columns(m));
        self.coef64.par_iter_mut().enumerate().for_each(|(e, k)| {
            let (mu, la) = if stored { (0.0, 0.0) } else { body.lame[e] };
            let (me, le) = body.ersatz[e];
            *k = [h * (c * mu + ce * me), h * (c * la + ce * le)];
        });
        self.coef32
            .par_iter_mut()
            .zip(&self.coef64)
            .for_each(|(k, d)| *k = d.map(|v| v as f32));
        self.diag64
            .par_iter_mut()
            .enumerate()
            .for_each(|(n, d)| *d = body.mass[n] + s * body.spring[n]);
        for &(n, k, _) in pulls {
            self.diag64[n as usize] += s * k;
        }
        self.diag32
            .par_iter_mut()
            .zip(&self.diag64)
            .for_each(|(f, d)| *f = *d as f32);
        // the block diagonal in single precision (it only scales the smoother's steps)
        let unit: [(Mat3A, Mat3A); 8] = std::array::from_fn(|a| {
            let m = |mu, la| {
                Mat3A::from(
                    DMat3::from_cols_array_2d(&self.shared64.diagonal_block(a, mu, la)).as_mat3(),
                )
            };
            (m(1.0, 0.0), m(0.0, 1.0))
        });
        let (coef, diag, active, rot32) = (&self.coef32, &self.diag32, &self.active, &self.rot32);
        self.inv_diag
            .par_iter_mut()
            .enumerate()
            .for_each(|(n, inv)| {
                if !active[n] {
                    *inv = Mat3A::ZERO;
                    return;
                }
                let mut d = Mat3A::from_diagonal(glam::Vec3::splat(diag[n]));
                for &(e, a) in body.incident_of(n) {
                    let (e, a) = (e as usize, a as usize);
                    let [cm, cl] = coef[e];
                    let mut k = unit[a].0 * cm + unit[a].1 * cl;
                    if let Some(st) = &body.stiffness {
                        k += Mat3A::from((st[e][a][a] * c).as_mat3());
                    }
                    let r = Mat3A::from_cols_array(&rot32[e]);
                    d += r * k * r.transpose();
                }
                *inv = if d.determinant() > 0.0 {
                    d.inverse()
                } else {
                    Mat3A::ZERO
                };
            });
        if let Some(mg) = &mut self.coarse {
            let levels = mg.levels_mut();
            let mut below: Vec<DQuat> = rot.to_vec();
            for (cl, lv) in self.cells.iter_mut().zip(levels.iter_mut()) {
                cl.rotate(&below);
                cl.assemble(lv, c, ce, s);
                below = cl.rot.clone();
            }
            mg.refresh();
        }
        let key = [c.to_bits(), ce.to_bits(), s.to_bits()];
        if self.lambda.is_none_or(|(k, _)| k != key) {
            self.lambda = Some((key, self.estimate_lambda(body)));
        }
    }

    fn op64<'a>(&'a self, body: &'a Body) -> Op<'a, f64> {
        Op {
            shared: &self.shared64,
            nodes: &body.element_nodes,
            rot: &self.rot64,
            coef: &self.coef64,
            stored: body.stiffness.as_deref().map(|k| (k, self.c)),
        }
    }

    fn op32<'a>(&'a self, body: &'a Body) -> Op<'a, f32> {
        Op {
            shared: &self.shared32,
            nodes: &body.element_nodes,
            rot: &self.rot32,
            coef: &self.coef32,
            stored: body.stiffness.as_deref().map(|k| (k, self.c)),
        }
    }

    /// The elastic forces at `x` with this step's rotations, per node:
    /// `-sum R K (R^T (x - x_0) - (X - X_0))`.
    pub(crate) fn forces(&mut self, body: &Body, x: &[DVec3]) -> Vec<DVec3> {
        let h = body.h;
        let coef: Vec<[f64; 2]> = match body.stiffness {
            Some(_) => vec![[0.0; 2]; body.element_count()],
            None => body
                .lame
                .iter()
                .map(|&(mu, la)| [-h * mu, -h * la])
                .collect(),
        };
        let op = Op {
            shared: &self.shared64,
            nodes: &body.element_nodes,
            rot: &self.rot64,
            coef: &coef,
            stored: body.stiffness.as_deref().map(|k| (k, -1.0)),
        };
        let mut buf = std::mem::take(&mut self.buf64);
        kernel::products_f64(&op, x, Some(&body.rest), &mut buf);
        let mut f = vec![DVec3::ZERO; x.len()];
        kernel::gather(&incidence(body), &buf, &self.zeros, &self.all, x, &mut f);
        self.buf64 = buf;
        f
    }

    /// `lambda_max` of `D^-1 A` by power iteration from a fixed start, with a margin.
    fn estimate_lambda(&mut self, body: &Body) -> f64 {
        let n = body.node_count();
        let mut v: Vec<Vec3A> = (0..n)
            .map(|i| {
                let h = (i as u32).wrapping_mul(2654435761);
                let f = |s: u32| ((h.rotate_left(s) & 0xffff) as f32 / 65535.0) - 0.5;
                if self.active[i] {
                    Vec3A::new(f(0), f(11), f(22))
                } else {
                    Vec3A::ZERO
                }
            })
            .collect();
        let mut av = vec![Vec3A::ZERO; n];
        let mut lambda = 1.0;
        for _ in 0..POWER {
            let norm = v
                .iter()
                .map(|p| p.length_squared() as f64)
                .sum::<f64>()
                .sqrt();
            if norm == 0.0 {
                return 1.0;
            }
            v.iter_mut().for_each(|p| *p /= norm as f32);
            self.product32(body, &v);
            for (i, a) in av.iter_mut().enumerate() {
                *a = self.inv_diag[i] * self.row32(body, i, v[i]);
            }
            lambda = av
                .iter()
                .map(|p| p.length_squared() as f64)
                .sum::<f64>()
                .sqrt();
            std::mem::swap(&mut v, &mut av);
        }
        lambda * MARGIN
    }

    /// The elements' products with `x` into the single-precision buffer; a node's row of
    /// `A x` is then [`MatrixFree::row32`].
    fn product32(&mut self, body: &Body, x: &[Vec3A]) {
        let mut buf = std::mem::take(&mut self.buf32);
        kernel::products_f32(&self.op32(body), x, &mut buf);
        self.buf32 = buf;
    }

    /// Node `n`'s row of `A x` after [`MatrixFree::product32`] of `x` (`xn = x[n]`); 0
    /// where the node does not take part.
    #[inline(always)]
    fn row32(&self, body: &Body, n: usize, xn: Vec3A) -> Vec3A {
        if !self.active[n] {
            return Vec3A::ZERO;
        }
        Vec3A::from_array(kernel::row(
            &incidence(body),
            &self.buf32,
            n,
            self.diag32[n],
            xn.to_array(),
        ))
    }

    /// Chebyshev smoothing of `A z = r` from `z` (from zero where `zero`), DEGREE steps,
    /// each product's gather fused with the updates of the residual, the step and `z`.
    fn smooth(&mut self, body: &Body, r: &[Vec3A], z: &mut [Vec3A], zero: bool) {
        let lmax = self.lambda.map_or(2.0, |l| l.1);
        let lmin = lmax / RANGE;
        let theta = 0.5 * (lmax + lmin);
        let delta = 0.5 * (lmax - lmin);
        let sigma = theta / delta;
        let mut rho = 1.0 / sigma;
        let n = r.len();
        let mut res = std::mem::take(&mut self.res);
        let mut d = std::mem::take(&mut self.d);
        res.resize(n, Vec3A::ZERO);
        d.resize(n, Vec3A::ZERO);
        let t = (1.0 / theta) as f32;
        if zero {
            let inv = &self.inv_diag;
            (&mut res[..], &mut d[..], &mut z[..])
                .into_par_iter()
                .enumerate()
                .for_each(|(i, (res, d, z))| {
                    *res = r[i];
                    *d = t * (inv[i] * r[i]);
                    *z = *d;
                });
        } else {
            self.product32(body, z);
            let this = &*self;
            (&mut res[..], &mut d[..], &mut z[..])
                .into_par_iter()
                .enumerate()
                .for_each(|(i, (res, d, z))| {
                    *res = r[i] - this.row32(body, i, *z);
                    *d = t * (this.inv_diag[i] * *res);
                    *z += *d;
                });
        }
        for _ in 1..DEGREE {
            self.product32(body, &d);
            let rho1 = 1.0 / (2.0 * sigma - rho);
            let (a, b) = ((rho1 * rho) as f32, (2.0 * rho1 / delta) as f32);
            let this = &*self;
            (&mut res[..], &mut d[..], &mut z[..])
                .into_par_iter()
                .enumerate()
                .for_each(|(i, (res, d, z))| {
                    *res -= this.row32(body, i, *d);
                    *d = a * *d + b * (this.inv_diag[i] * *res);
                    *z += *d;
                });
            rho = rho1;
        }
        self.res = res;
        self.d = d;
    }

    /// One V-cycle from the fine level: `z ~ A^-1 r`, symmetric (the same polynomial
    /// before and after the coarse correction).
    fn vcycle(&mut self, body: &Body, r: &[Vec3A], z: &mut [Vec3A]) {
        self.smooth(body, r, z, true);
        if self.coarse.is_none() {
            return;
        }
        self.product32(body, z);
        let mut res = std::mem::take(&mut self.res);
        let this = &*self;
        res.par_iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = r[i] - this.row32(body, i, z[i]));
        // restricted in fixed chunks, each into its own copy, summed in order
        let nc = self.coarse.as_ref().unwrap().level_len(0);
        let chunk = res.len().div_ceil(RESTRICT_CHUNKS).max(1);
        let parts: Vec<Vec<Vec3A>> = res
            .par_chunks(chunk)
            .enumerate()
            .map(|(k, part)| {
                let mut rc = vec![Vec3A::ZERO; nc];
                for (j, v) in part.iter().enumerate() {
                    let i = k * chunk + j;
                    if !this.active[i] {
                        continue;
                    }
                    for &(c, w) in &this.fine_parents[i] {
                        if w > 0.0 {
                            rc[c as usize] += w as f32 * *v;
                        }
                    }
                }
                rc
            })
            .collect();
        self.res = res;
        let mut rc = vec![Vec3A::ZERO; nc];
        for p in parts {
            rc.iter_mut().zip(p).for_each(|(a, b)| *a += b);
        }
        let mut zc = vec![Vec3A::ZERO; nc];
        let mg = self.coarse.as_ref().unwrap();
        mg.vcycle(0, &rc, &mut zc);
        let (active, parents) = (&self.active, &self.fine_parents);
        z.par_iter_mut().enumerate().for_each(|(i, zi)| {
            if active[i] {
                for &(c, w) in &parents[i] {
                    if w > 0.0 {
                        *zi += w as f32 * zc[c as usize];
                    }
                }
            }
        });
        self.smooth(body, r, z, false);
    }

    /// Levels of the hierarchy, the fine one included.
    pub(crate) fn depth(&self) -> usize {
        1 + self.cells.len()
    }
}

fn incidence(body: &Body) -> Incidence<'_> {
    Incidence {
        start: &body.incident_start,
        list: &body.incident,
    }
}

/// The step's system as conjugate gradients see it.
pub(crate) struct Step<'a> {
    pub mf: &'a mut MatrixFree,
    pub body: &'a Body,
}

// The products of conjugate gradients stay in double precision: in single precision
// (tried: relative error 1e-7, half the bytes) the stiff cantilever's solve converged to the
// rounded system's solution, 1.5% of the motion away (trajectory error 0.015 over 2 s at
// every tolerance from 1e-5 to 1e-3; the condition number is about 1e5).

impl System for Step<'_> {
    fn apply(&mut self, x: &[DVec3], out: &mut [DVec3]) {
        let mf = &mut *self.mf;
        let mut buf = std::mem::take(&mut mf.buf64);
        kernel::products_f64(&mf.op64(self.body), x, None, &mut buf);
        kernel::gather(&incidence(self.body), &buf, &mf.diag64, &mf.active, x, out);
        mf.buf64 = buf;
    }

    fn precondition(&mut self, r: &[DVec3], z: &mut [DVec3]) {
        let r32: Vec<Vec3A> = r.par_iter().map(|v| v.as_vec3a()).collect();
        let mut z32 = vec![Vec3A::ZERO; r.len()];
        self.mf.vcycle(self.body, &r32, &mut z32);
        z.par_iter_mut()
            .zip(&z32)
            .for_each(|(z, v)| *z = v.as_dvec3());
    }

    fn active(&self, i: usize) -> bool {
        self.mf.active[i]
    }
}

#[cfg(test)]
mod tests;
