//! The elements' product without an assembled matrix: every element is the same cube, so
//! its stiffness is `h (mu K_mu + lambda g g^T)` with one shared 24 x 24 shear matrix and
//! the centre gradients `g` (the volume part is integrated at the centre, a rank-one
//! matrix). An element's product is a rotation of its corners into its frame, one dense
//! 24 x 24 multiply-add by columns (which the compiler turns into AVX2 fused multiply-adds
//! where the processor has them: the functions below are compiled twice and chosen at
//! run time), a rank-one update and the rotation back; each node then gathers its corners
//! from its (at most eight) elements in a fixed order, so the sums never race and a run is
//! bit-for-bit repeatable. Elements several painted sites wide (the preview) add their
//! stored matrices (`coarse.rs`) to the same product.

use glam::{DVec3, Vec3A};
use multiversion::{multiversion, target::selected_target};
use rayon::prelude::*;

use crate::coarse::ElementMatrix;
use crate::hex::UnitMatrices;

/// Elements per parallel task.
const TASK: usize = 512;

/// A floating-point type the kernels run in.
pub(crate) trait Real:
    Copy
    + Default
    + Send
    + Sync
    + 'static
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::AddAssign
{
    fn of(v: f64) -> Self;
    fn wide(self) -> f64;
    /// `self * b + c`, fused where `fma` (a constant where it is called, so the branch
    /// compiles away: the fused instruction in the AVX2 version, two roundings elsewhere).
    fn madd(self, b: Self, c: Self, fma: bool) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn madd(self, b: f64, c: f64, fma: bool) -> f64 {
        if fma {
            self.mul_add(b, c)
        } else {
            self * b + c
        }
    }
    #[inline(always)]
    fn of(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn wide(self) -> f64 {
        self
    }
}

impl Real for f32 {
    #[inline(always)]
    fn madd(self, b: f32, c: f32, fma: bool) -> f32 {
        if fma {
            self.mul_add(b, c)
        } else {
            self * b + c
        }
    }
    #[inline(always)]
    fn of(v: f64) -> f32 {
        v as f32
    }
    #[inline(always)]
    fn wide(self) -> f64 {
        self as f64
    }
}

/// A node vector of one precision.
pub(crate) trait Vector: Copy + Send + Sync + Default + 'static {
    type R: Real;
    fn get(self) -> [Self::R; 3];
    fn put(v: [Self::R; 3]) -> Self;
}

impl Vector for DVec3 {
    type R = f64;
    #[inline(always)]
    fn get(self) -> [f64; 3] {
        self.to_array()
    }
    #[inline(always)]
    fn put(v: [f64; 3]) -> Self {
        DVec3::from_array(v)
    }
}

impl Vector for Vec3A {
    type R = f32;
    #[inline(always)]
    fn get(self) -> [f32; 3] {
        self.to_array()
    }
    #[inline(always)]
    fn put(v: [f32; 3]) -> Self {
        Vec3A::from_array(v)
    }
}

/// The unit cube's matrices as the kernels read them.
pub(crate) struct Shared<T> {
    /// `K_mu` by columns: column `3b + j` holds `K_(ai)(bj)` at row `3a + i`.
    kmu: Box<[[T; 24]; 24]>,
    /// The shape functions' gradients at the centre, `g[3a + i] = d_i N_a`.
    g: [T; 24],
}

impl<T: Real> Shared<T> {
    pub(crate) fn new(unit: &UnitMatrices) -> Shared<T> {
        let mut kmu = Box::new([[T::default(); 24]; 24]);
        for a in 0..8 {
            for b in 0..8 {
                for j in 0..3 {
                    for i in 0..3 {
                        kmu[3 * b + j][3 * a + i] = T::of(unit.k_mu[a][b].col(j)[i]);
                    }
                }
            }
        }
        let g = std::array::from_fn(|k| T::of(unit.centre_gradients[k / 3][k % 3]));
        Shared { kmu, g }
    }

    /// Block (a, a) of `mu K_mu + lambda g g^T` (column-major 3 x 3).
    pub(crate) fn diagonal_block(&self, a: usize, mu: f64, lambda: f64) -> [[f64; 3]; 3] {
        std::array::from_fn(|j| {
            std::array::from_fn(|i| {
                mu * self.kmu[3 * a + j][3 * a + i].wide()
                    + lambda * self.g[3 * a + i].wide() * self.g[3 * a + j].wide()
            })
        })
    }
}

/// One product's operator: `R_e (coef0 K_mu + coef1 g g^T + scale K_stored) R_e^T` for
/// every element `e`.
pub(crate) struct Op<'a, T> {
    pub shared: &'a Shared<T>,
    pub nodes: &'a [[u32; 8]],
    /// Each element's rotation, column-major.
    pub rot: &'a [[T; 9]],
    /// Each element's coefficients of `K_mu` and of `g g^T`.
    pub coef: &'a [[T; 2]],
    /// Stored element matrices and their scale (elements several sites wide).
    pub stored: Option<(&'a [ElementMatrix], f64)>,
}

/// Eight elements' results at their corners (world frame), by lanes: entry `k` of
/// element `8 g + l` (corner `k / 3`, component `k % 3`) at `[g][k][l]`, so a batch stores
/// whole vectors and a node reads three values an element.
pub(crate) type Corners<T> = [[T; 8]; 24];

/// The buffer of `elements` elements' products.
pub(crate) fn corners<T: Real>(elements: usize) -> Vec<Corners<T>> {
    vec![[[T::default(); 8]; 24]; elements.div_ceil(8)]
}

/// `W` elements at once, one in each lane of every operation (so each scalar step of an
/// element's product is one vector instruction across `W` elements: 8 in single precision
/// and 4 in double with AVX2), written to `out` (at most `W` entries; lanes past its end
/// repeat its last element and are dropped).
#[inline(always)]
fn batch<V: Vector, const W: usize>(
    op: &Op<V::R>,
    first: usize,
    x: &[V],
    rest: Option<&[DVec3]>,
    out: &mut Corners<V::R>,
    lane0: usize,
    count: usize,
    fma: bool,
) {
    type L<T, const W: usize> = [T; W];
    let zero = V::R::default();
    let lane_e: [usize; W] = std::array::from_fn(|l| first + l.min(count - 1));
    // the rotation of each lane's element, and its corners in its frame: u = R^T x
    let r: [L<V::R, W>; 9] = std::array::from_fn(|k| std::array::from_fn(|l| op.rot[lane_e[l]][k]));
    let mut u = [[zero; W]; 24];
    for b in 0..8 {
        let mut xb: [L<V::R, W>; 3] = [[zero; W]; 3];
        for l in 0..W {
            let nodes = &op.nodes[lane_e[l]];
            let p = x[nodes[b] as usize].get();
            if rest.is_some() {
                // displacements from corner 0 (large coordinates cancel before the product)
                let p0 = x[nodes[0] as usize].get();
                for i in 0..3 {
                    xb[i][l] = p[i] - p0[i];
                }
            } else {
                for i in 0..3 {
                    xb[i][l] = p[i];
                }
            }
        }
        for i in 0..3 {
            for l in 0..W {
                u[3 * b + i][l] = r[3 * i + 2][l].madd(
                    xb[2][l],
                    r[3 * i + 1][l].madd(xb[1][l], r[3 * i][l] * xb[0][l], fma),
                    fma,
                );
            }
        }
    }
    if let Some(rest) = rest {
        for l in 0..W {
            let nodes = &op.nodes[lane_e[l]];
            let r0 = rest[nodes[0] as usize];
            for b in 0..8 {
                let d = rest[nodes[b] as usize] - r0;
                for i in 0..3 {
                    u[3 * b + i][l] = u[3 * b + i][l] - V::R::of(d[i]);
                }
            }
        }
    }
    // f = K_mu u, row by row (one accumulator across the lanes), then the volume part
    let kmu = &op.shared.kmu;
    let g = &op.shared.g;
    let mut gu = [zero; W];
    for (j, uj) in u.iter().enumerate() {
        for l in 0..W {
            gu[l] = g[j].madd(uj[l], gu[l], fma);
        }
    }
    let cm: L<V::R, W> = std::array::from_fn(|l| op.coef[lane_e[l]][0]);
    let cl: L<V::R, W> = std::array::from_fn(|l| op.coef[lane_e[l]][1] * gu[l]);
    let mut f = [[zero; W]; 24];
    // rows in blocks of eight accumulators (registers), each corner value loaded once a block
    for blk in 0..3 {
        let mut acc = [[zero; W]; 8];
        for (j, uj) in u.iter().enumerate() {
            for (r, a) in acc.iter_mut().enumerate() {
                let k = kmu[j][8 * blk + r];
                for l in 0..W {
                    a[l] = k.madd(uj[l], a[l], fma);
                }
            }
        }
        for (r, a) in acc.iter().enumerate() {
            let i = 8 * blk + r;
            for l in 0..W {
                f[i][l] = cm[l].madd(a[l], cl[l] * g[i], fma);
            }
        }
    }
    if let Some((k, scale)) = op.stored {
        for l in 0..count.min(W) {
            let k = &k[lane_e[l]];
            for b in 0..8 {
                for j in 0..3 {
                    let ub = u[3 * b + j][l].wide() * scale;
                    for a in 0..8 {
                        let col = k[a][b].col(j);
                        for i in 0..3 {
                            f[3 * a + i][l] += V::R::of(col[i] * ub);
                        }
                    }
                }
            }
        }
    }
    // back to the world frame: y = R f
    for b in 0..8 {
        for j in 0..3 {
            let mut y = [zero; W];
            for l in 0..W {
                y[l] = r[6 + j][l].madd(
                    f[3 * b + 2][l],
                    r[3 + j][l].madd(f[3 * b + 1][l], r[j][l] * f[3 * b][l], fma),
                    fma,
                );
            }
            out[3 * b + j][lane0..lane0 + W].copy_from_slice(&y);
        }
    }
}

#[inline(always)]
fn elements<V: Vector, const W: usize>(
    op: &Op<V::R>,
    first: usize,
    x: &[V],
    rest: Option<&[DVec3]>,
    out: &mut [Corners<V::R>],
    fma: bool,
) {
    let total = op.nodes.len();
    for (k, o) in out.iter_mut().enumerate() {
        for lane0 in (0..8).step_by(W) {
            let e = first + 8 * k + lane0;
            if e < total {
                batch::<V, W>(op, e, x, rest, o, lane0, W.min(total - e), fma);
            }
        }
    }
}

#[multiversion(targets("x86_64+avx2+fma"))]
fn elements_f64(
    op: &Op<f64>,
    first: usize,
    x: &[DVec3],
    rest: Option<&[DVec3]>,
    out: &mut [Corners<f64>],
) {
    const FMA: bool = selected_target!().supports_feature_str("fma");
    elements::<DVec3, 4>(op, first, x, rest, out, FMA);
}

#[multiversion(targets("x86_64+avx2+fma"))]
fn elements_f32(op: &Op<f32>, first: usize, x: &[Vec3A], out: &mut [Corners<f32>]) {
    const FMA: bool = selected_target!().supports_feature_str("fma");
    elements::<Vec3A, 8>(op, first, x, None, out, FMA);
}

/// Every element's product with `x` into `out` (one entry an element).
pub(crate) fn products_f64(
    op: &Op<f64>,
    x: &[DVec3],
    rest: Option<&[DVec3]>,
    out: &mut [Corners<f64>],
) {
    out.par_chunks_mut(TASK / 8)
        .enumerate()
        .for_each(|(k, o)| elements_f64(op, k * TASK, x, rest, o));
}

/// [`products_f64`] in single precision (the preconditioner's).
pub(crate) fn products_f32(op: &Op<f32>, x: &[Vec3A], out: &mut [Corners<f32>]) {
    out.par_chunks_mut(TASK / 8)
        .enumerate()
        .for_each(|(k, o)| elements_f32(op, k * TASK, x, o));
}

/// Which elements' corners each node sums: `incident[start[n]..start[n + 1]]`.
pub(crate) struct Incidence<'a> {
    pub start: &'a [u32],
    pub list: &'a [(u32, u8)],
}

/// Row `n` of the product: the sum of node `n`'s corners in `per_element` plus `d xn`.
#[inline(always)]
pub(crate) fn row<R: Real>(
    inc: &Incidence,
    per_element: &[Corners<R>],
    n: usize,
    d: R,
    xn: [R; 3],
) -> [R; 3] {
    let mut s = [d * xn[0], d * xn[1], d * xn[2]];
    for &(e, a) in &inc.list[inc.start[n] as usize..inc.start[n + 1] as usize] {
        let (g, l, k) = (e as usize / 8, e as usize % 8, 3 * a as usize);
        let c = &per_element[g];
        s[0] += c[k][l];
        s[1] += c[k + 1][l];
        s[2] += c[k + 2][l];
    }
    s
}

/// `out[n] = sum of its corners + diag[n] x[n]` for the nodes taking part, 0 elsewhere.
pub(crate) fn gather<V: Vector>(
    inc: &Incidence,
    per_element: &[Corners<V::R>],
    diag: &[V::R],
    active: &[bool],
    x: &[V],
    out: &mut [V],
) {
    out.par_iter_mut().enumerate().for_each(|(n, o)| {
        if !active[n] {
            *o = V::default();
            return;
        }
        *o = V::put(row(inc, per_element, n, diag[n], x[n].get()));
    });
}
