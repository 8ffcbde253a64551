//! Preconditioned conjugate gradients for the step's system, whichever way its products
//! and preconditioner are made (`mg.rs`'s assembled matrix or `matrix_free`).

use glam::DVec3;
use rayon::prelude::*;

use crate::solver::StepStats;

const CHUNK: usize = 2048;

/// The products and preconditioner of one step's system `A v = b`.
pub(crate) trait System {
    /// `out = A x` on the nodes taking part (0 elsewhere).
    fn apply(&mut self, x: &[DVec3], out: &mut [DVec3]);
    /// `z ~ A^-1 r`, symmetric positive definite.
    fn precondition(&mut self, r: &[DVec3], z: &mut [DVec3]);
    /// Whether node `i` takes part (is free).
    fn active(&self, i: usize) -> bool;
}

pub(crate) fn dot(a: &[DVec3], b: &[DVec3]) -> f64 {
    let parts: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p.dot(*q)).sum::<f64>())
        .collect();
    parts.iter().sum()
}

/// Solves `A v = b` for the free nodes, the pinned entries of `v` prescribed (and its
/// free entries the first guess), to a relative residual of `tolerance` or `max_iterations`.
pub(crate) fn solve(
    sys: &mut impl System,
    b: &[DVec3],
    v: &mut [DVec3],
    pinned: &[bool],
    tolerance: f64,
    max_iterations: usize,
) -> StepStats {
    let n = v.len();
    // the right-hand side of the free unknowns: b minus the pinned columns
    let vp: Vec<DVec3> = (0..n)
        .map(|i| if pinned[i] { v[i] } else { DVec3::ZERO })
        .collect();
    let mut ap = vec![DVec3::ZERO; n];
    sys.apply(&vp, &mut ap);
    let rhs: Vec<DVec3> = (0..n)
        .map(|i| {
            if sys.active(i) {
                b[i] - ap[i]
            } else {
                DVec3::ZERO
            }
        })
        .collect();
    let rhs_norm = dot(&rhs, &rhs).sqrt();
    let mut x: Vec<DVec3> = (0..n)
        .map(|i| if sys.active(i) { v[i] } else { DVec3::ZERO })
        .collect();
    let mut r = vec![DVec3::ZERO; n];
    sys.apply(&x, &mut ap);
    r.par_iter_mut()
        .zip(rhs.par_iter().zip(ap.par_iter()))
        .for_each(|(r, (b, a))| *r = *b - *a);
    let mut z = vec![DVec3::ZERO; n];
    sys.precondition(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let goal = tolerance * rhs_norm;
    let mut res = dot(&r, &r).sqrt();
    let mut it = 0;
    while res > goal && it < max_iterations && rhs_norm > 0.0 {
        sys.apply(&p, &mut ap);
        let pap = dot(&p, &ap);
        if !(pap > 0.0) {
            break;
        }
        let alpha = rz / pap;
        x.par_iter_mut()
            .zip(p.par_iter())
            .for_each(|(x, p)| *x += alpha * *p);
        r.par_iter_mut()
            .zip(ap.par_iter())
            .for_each(|(r, a)| *r -= alpha * *a);
        // Polak-Ribiere's beta (flexible conjugate gradients): the single-precision
        // V-cycle is symmetric only to its rounding, which the plain beta would turn
        // into stagnation near the tolerance
        let r_zold = dot(&r, &z);
        sys.precondition(&r, &mut z);
        let rz1 = dot(&r, &z);
        let beta = ((rz1 - r_zold) / rz).max(0.0);
        rz = rz1;
        p.par_iter_mut()
            .zip(z.par_iter())
            .for_each(|(p, z)| *p = *z + beta * *p);
        res = dot(&r, &r).sqrt();
        it += 1;
    }
    for i in 0..n {
        if !pinned[i] {
            v[i] = if sys.active(i) { x[i] } else { DVec3::ZERO };
        }
    }
    StepStats {
        iterations: it,
        residual: if rhs_norm > 0.0 { res / rhs_norm } else { 0.0 },
    }
}
