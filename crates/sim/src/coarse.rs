//! Coarse elements that carry the fine material: numerical coarsening of the painted sites
//! onto a simulation element several sites wide.
//!
//! A coarse element of `f x f x f` painted sites is a trilinear hexahedron like a fine one.
//! Its shear stiffness is the Galerkin projection of the fine elements' (`P^T K_fine P`,
//! with `P` the coarse element's trilinear interpolation of the fine sites' corners): the
//! exact integral, over the occupied sites only, of each site's `mu` times the coarse
//! shape functions' gradient products. A thin stiff layer keeps its stiffness (its energy
//! under the coarse deformation is summed, not averaged in ln away), and an element of
//! which the body fills a corner is as stiff as that corner, not as a full cube. The volume
//! part keeps the fine element's one-point rule (selective reduced integration, so a nearly
//! incompressible material does not lock): `lambda` summed over the occupied sites, times
//! their share of the element, at the element's centre. Mass and attach go to the corners
//! with the same interpolation: each site's at the trilinear weights of its centre.
//!
//! The empty part of a partly filled element gets [`ERSATZ`] of its sites' mean
//! material, which ties the corners its sites barely reach (an "ersatz material", as
//! topology optimisation has it).
//!
//! For an element whose sites are all occupied and alike, the projection is exactly the
//! element the mean gives (the 2 x 2 x 2 Gauss rule of the shear part is exact), so the
//! rule changes only elements that are partly filled or painted unevenly.
//!
//! The integrals factor by axis: over the site's interval `[i/f, (i + 1)/f]` of one axis,
//! products of the 1-D shape functions `N_0 = 1 - x`, `N_1 = x` and their derivatives.

use glam::{DMat3, DVec3};

use crate::hex::{gradient, UnitMatrices, CORNERS};

/// The share of its sites' geometric mean material a partly filled element's empty part
/// is given. Corners its sites barely reach are otherwise held by next to nothing: a soft
/// seat of the built-in character simulated at 27 elements (N = 81) flew apart within a
/// second.
pub const ERSATZ: f64 = 0.05;

/// Stiffness-proportional damping of the ersatz material alone, seconds (a step's length
/// at 60 Hz). Its floppy corners are light and fast; undamped, the corotated forces fed
/// them energy and the character's jog grew without bound after 2.5 s at 5%, 10% (and at
/// 5% without the predicted rotations after 1 s), and was only held at 20%, which made a
/// bar's half-filled side elements 19 to 28% too stiff in bending. Damped, 5% stays bounded
/// over 30 s (the character at 16 to 27 elements) while the material the body has is not
/// damped at all.
pub const ERSATZ_DAMPING: f64 = 1.0 / 60.0;

/// A coarse element's stiffness: 8 x 8 blocks of 3 x 3, N/m.
pub type ElementMatrix = [[DMat3; 8]; 8];

/// The 1-D integrals of a coarsening by `factor` sites an element edge.
pub struct Coarsening {
    /// Sites per element edge.
    pub factor: usize,
    /// Per interval i: `[kind][alpha][beta]`, kind 0: N N, 1: N' N, 2: N N', 3: N' N'.
    moments: Vec<[[[f64; 2]; 2]; 4]>,
}

impl Coarsening {
    /// The tables for `factor` sites an element edge.
    pub fn new(factor: usize) -> Coarsening {
        let f = factor.max(1) as f64;
        let moments = (0..factor.max(1))
            .map(|i| {
                let (a, b) = (i as f64 / f, (i + 1) as f64 / f);
                let one = b - a;
                let x = (b * b - a * a) / 2.0;
                let xx = (b * b * b - a * a * a) / 3.0;
                // integrals of N_alpha and of N_alpha N_beta over [a, b]
                let n = [one - x, x];
                let nn = [[one - 2.0 * x + xx, x - xx], [x - xx, xx]];
                let sign = [-1.0, 1.0];
                let mut m = [[[0.0; 2]; 2]; 4];
                for al in 0..2 {
                    for be in 0..2 {
                        m[0][al][be] = nn[al][be];
                        m[1][al][be] = sign[al] * n[be];
                        m[2][al][be] = n[al] * sign[be];
                        m[3][al][be] = sign[al] * sign[be] * one;
                    }
                }
                m
            })
            .collect();
        Coarsening { factor, moments }
    }

    /// The trilinear weights of the element's eight corners at the centre of the site at
    /// `offset` (its position in the element, in sites).
    pub fn corner_weights(&self, offset: [usize; 3]) -> [f64; 8] {
        let f = self.factor as f64;
        let c = offset.map(|o| (o as f64 + 0.5) / f);
        CORNERS.map(|k| {
            (0..3)
                .map(|a| if k[a] == 1 { c[a] } else { 1.0 - c[a] })
                .product()
        })
    }

    /// The gradients (in the element's unit cube) of its eight shape functions averaged
    /// over the centres of `offsets`, its occupied sites: what the element's rotation is
    /// taken from, so that it turns with its material and not with its empty part (the
    /// gradients at the centre where every site is occupied).
    pub fn mean_gradients(&self, offsets: impl Iterator<Item = [usize; 3]>) -> [DVec3; 8] {
        let f = self.factor as f64;
        let mut g = [DVec3::ZERO; 8];
        let mut n = 0usize;
        for off in offsets {
            let c = off.map(|o| (o as f64 + 0.5) / f);
            for (a, ga) in g.iter_mut().enumerate() {
                *ga += gradient(a, c);
            }
            n += 1;
        }
        g.map(|v| v / n.max(1) as f64)
    }

    /// The stiffness of an element of edge `h` (metres) from its occupied sites, each
    /// `(offset in the element, mu, lambda)` in pascals.
    pub fn stiffness(
        &self,
        unit: &UnitMatrices,
        h: f64,
        sites: impl Iterator<Item = ([usize; 3], f64, f64)>,
    ) -> (ElementMatrix, (f64, f64)) {
        // g[p][q][a][b] = sum over sites of mu times the integral of d_p N_a d_q N_b
        let mut g = [[[[0.0f64; 8]; 8]; 3]; 3];
        let (mut lambda, mut mu_sum, mut ln_mu, mut count) = (0.0, 0.0, 0.0, 0usize);
        for (off, mu, la) in sites {
            lambda += la;
            mu_sum += mu;
            ln_mu += mu.max(f64::MIN_POSITIVE).ln();
            count += 1;
            if mu == 0.0 {
                continue;
            }
            let m = [0, 1, 2].map(|k| &self.moments[off[k]]);
            for (p, gp) in g.iter_mut().enumerate() {
                for (q, gpq) in gp.iter_mut().enumerate() {
                    // per axis the kind of factor: derivative of N_a where p is the axis,
                    // of N_b where q is
                    let kind = [0, 1, 2].map(|k| usize::from(p == k) + 2 * usize::from(q == k));
                    let (mx, my, mz) = (&m[0][kind[0]], &m[1][kind[1]], &m[2][kind[2]]);
                    for (a, row) in gpq.iter_mut().enumerate() {
                        let ca = CORNERS[a];
                        for (b, v) in row.iter_mut().enumerate() {
                            let cb = CORNERS[b];
                            *v += mu * mx[ca[0]][cb[0]] * my[ca[1]][cb[1]] * mz[ca[2]][cb[2]];
                        }
                    }
                }
            }
        }
        let f3 = (self.factor * self.factor * self.factor) as f64;
        // the empty part of the cube: ERSATZ of the sites' geometric mean material (in ln,
        // as the channels average: a stiff skin over soft flesh does not stiffen it)
        let n = count.max(1) as f64;
        let empty = ERSATZ * (1.0 - count as f64 / f3).max(0.0);
        let mu_mean = if count > 0 && mu_sum > 0.0 {
            (ln_mu / n).exp()
        } else {
            0.0
        };
        let ratio = if mu_sum > 0.0 { lambda / mu_sum } else { 0.0 };
        let (mu_e, la_e) = (empty * mu_mean, empty * mu_mean * ratio);
        let la = lambda / f3 + la_e;
        let k = std::array::from_fn(|a| {
            std::array::from_fn(|b| {
                // entry (i, j): delta_ij sum_k g_kk + g_ji, as `hex::block` has it
                let trace = g[0][0][a][b] + g[1][1][a][b] + g[2][2][a][b];
                let mut cols = [[0.0; 3]; 3];
                for (j, col) in cols.iter_mut().enumerate() {
                    for (i, e) in col.iter_mut().enumerate() {
                        *e = if i == j { trace } else { 0.0 } + g[j][i][a][b];
                    }
                }
                (DMat3::from_cols_array_2d(&cols)
                    + unit.k_mu[a][b] * mu_e
                    + unit.k_lambda[a][b] * la)
                    * h
            })
        });
        (k, (mu_e, la_e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &ElementMatrix, b: &ElementMatrix, tol: f64) -> bool {
        (0..8).all(|i| (0..8).all(|j| a[i][j].abs_diff_eq(b[i][j], tol)))
    }

    fn mean_element(unit: &UnitMatrices, h: f64, mu: f64, la: f64) -> ElementMatrix {
        std::array::from_fn(|a| {
            std::array::from_fn(|b| (unit.k_mu[a][b] * mu + unit.k_lambda[a][b] * la) * h)
        })
    }

    fn all_sites(f: usize, mu: f64, la: f64) -> Vec<([usize; 3], f64, f64)> {
        let mut v = Vec::new();
        for z in 0..f {
            for y in 0..f {
                for x in 0..f {
                    v.push(([x, y, z], mu, la));
                }
            }
        }
        v
    }

    #[test]
    fn a_full_uniform_element_is_the_fine_element_of_its_size() {
        let unit = UnitMatrices::new();
        for f in [1, 2, 3, 5] {
            let c = Coarsening::new(f);
            let k = c
                .stiffness(&unit, 0.3, all_sites(f, 7.0, 40.0).into_iter())
                .0;
            assert!(
                close(&k, &mean_element(&unit, 0.3, 7.0, 40.0), 1e-12),
                "factor {f}"
            );
        }
    }

    #[test]
    fn a_partly_filled_element_is_as_stiff_as_its_sites() {
        // one site of eight (factor 2): its energy under a uniform stretch along x is an
        // eighth of the full element's, plus the ersatz material's share of the seven
        // empty eighths; rigid motions cost nothing
        let unit = UnitMatrices::new();
        let c = Coarsening::new(2);
        let k = c
            .stiffness(&unit, 1.0, [([1, 0, 1], 1.0, 3.0)].into_iter())
            .0;
        let full = c
            .stiffness(&unit, 1.0, all_sites(2, 1.0, 3.0).into_iter())
            .0;
        let energy = |k: &ElementMatrix, u: &dyn Fn(usize) -> glam::DVec3| {
            let mut s = 0.0;
            for a in 0..8 {
                for b in 0..8 {
                    s += u(a).dot(k[a][b] * u(b));
                }
            }
            s
        };
        let stretch = |a: usize| glam::DVec3::new(CORNERS[a][0] as f64, 0.0, 0.0);
        let want = energy(&full, &stretch) * (1.0 + ERSATZ * 7.0) / 8.0;
        assert!((energy(&k, &stretch) - want).abs() < 1e-12);
        let shift = |_: usize| glam::DVec3::new(0.3, -1.0, 2.0);
        assert!(energy(&k, &shift).abs() < 1e-12);
        let turn = |a: usize| {
            let p = glam::DVec3::new(CORNERS[a][0] as f64, CORNERS[a][1] as f64, 0.0);
            glam::DVec3::new(-p.y, p.x, 0.0)
        };
        // a small rotation about z: linear elasticity's rotation costs nothing
        assert!(energy(&k, &turn).abs() < 1e-12);
        // the weights of a site's centre sum to one and favour its own corner
        let w = c.corner_weights([1, 0, 1]);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert_eq!(w[5], 0.75 * 0.75 * 0.75);
    }
}
