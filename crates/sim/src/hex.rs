//! The voxel element: a cube of side `h` with trilinear shape functions, its stiffness
//! matrices and the rotation of its deformation.
//!
//! Corner `a` of a voxel sits at `(a & 1, (a >> 1) & 1, (a >> 2) & 1)` in cell units.
//! Linear elasticity in index form,
//! `K_(a i)(b j) = integral of mu (delta_ij grad N_a . grad N_b + d_j N_a d_i N_b) + lambda d_i N_a d_j N_b`,
//! split in its shear (`mu`) and volume
//! (`lambda`) parts. Selective reduced integration: the `mu` part with 2 x 2 x 2 Gauss
//! points (no zero-energy modes), the `lambda` part at the centre alone, so that a nearly
//! incompressible material (Poisson's ratio 0.49) does not lock (a fully integrated
//! trilinear hexahedron turns rigid in bending as lambda grows).

use glam::{DMat3, DQuat, DVec3};

/// Offsets of a voxel's eight corners, in cells.
pub const CORNERS: [[usize; 3]; 8] = {
    let mut c = [[0; 3]; 8];
    let mut a = 0;
    while a < 8 {
        c[a] = [a & 1, (a >> 1) & 1, (a >> 2) & 1];
        a += 1;
    }
    c
};

/// Slot of node `b` in the 3 x 3 x 3 neighbourhood of node `a`, both corners of one voxel.
pub const fn slot(a: usize, b: usize) -> usize {
    let (ca, cb) = (CORNERS[a], CORNERS[b]);
    (cb[0] + 1 - ca[0]) + 3 * (cb[1] + 1 - ca[1]) + 9 * (cb[2] + 1 - ca[2])
}

/// The centre slot (a node with itself).
pub const SELF_SLOT: usize = 13;

/// The element matrices of the unit cube as 8 x 8 blocks of 3 x 3; a cube of side h has
/// `h (mu K_mu + lambda K_lambda)`.
pub struct UnitMatrices {
    /// Shear part (mu = 1), full integration.
    pub k_mu: [[DMat3; 8]; 8],
    /// Volume part (lambda = 1), one point.
    pub k_lambda: [[DMat3; 8]; 8],
    /// Gradients of the shape functions at the centre of the unit cube.
    pub centre_gradients: [DVec3; 8],
}

/// The gradient of corner `a`'s trilinear shape function at `p` in the unit cube.
pub fn gradient(a: usize, p: [f64; 3]) -> DVec3 {
    let c = CORNERS[a];
    let n = |k: usize| if c[k] == 1 { p[k] } else { 1.0 - p[k] };
    let dn = |k: usize| if c[k] == 1 { 1.0 } else { -1.0 };
    DVec3::new(
        dn(0) * n(1) * n(2),
        n(0) * dn(1) * n(2),
        n(0) * n(1) * dn(2),
    )
}

fn block(ga: DVec3, gb: DVec3, mu: f64, lambda: f64) -> DMat3 {
    // entry (i, j): mu (delta_ij ga.gb + ga_j gb_i) + lambda ga_i gb_j; glam is column-major
    let d = ga.dot(gb);
    let (a, b) = (ga.to_array(), gb.to_array());
    let mut cols = [[0.0; 3]; 3];
    for (j, col) in cols.iter_mut().enumerate() {
        for (i, e) in col.iter_mut().enumerate() {
            let delta = if i == j { d } else { 0.0 };
            *e = mu * (delta + a[j] * b[i]) + lambda * a[i] * b[j];
        }
    }
    DMat3::from_cols_array_2d(&cols)
}

impl UnitMatrices {
    /// Computes the matrices.
    pub fn new() -> UnitMatrices {
        let g = 0.5 / 3f64.sqrt();
        let pts = [0.5 - g, 0.5 + g];
        let mut k_mu = [[DMat3::ZERO; 8]; 8];
        for &x in &pts {
            for &y in &pts {
                for &z in &pts {
                    let p = [x, y, z];
                    for a in 0..8 {
                        for b in 0..8 {
                            k_mu[a][b] += block(gradient(a, p), gradient(b, p), 1.0, 0.0) * 0.125;
                        }
                    }
                }
            }
        }
        let centre_gradients = std::array::from_fn(|a| gradient(a, [0.5; 3]));
        let mut k_lambda = [[DMat3::ZERO; 8]; 8];
        for a in 0..8 {
            for b in 0..8 {
                k_lambda[a][b] = block(centre_gradients[a], centre_gradients[b], 0.0, 1.0);
            }
        }
        UnitMatrices {
            k_mu,
            k_lambda,
            centre_gradients,
        }
    }
}

impl Default for UnitMatrices {
    fn default() -> Self {
        Self::new()
    }
}

/// The rotation closest to `a`, refined from `q`: Mueller et al. 2016's iteration ("A
/// robust method to extract the rotational part of deformations": always a rotation, also
/// for inverted elements), with its scalar step replaced by Newton's where that is defined.
/// With `B = A R^T`, the correction `omega` solves `(tr(B_s) I - B_s) omega = sum r_i x a_i`
/// (`B_s` the symmetric part; Mueller's divides by `tr(B)` alone, two thirds of the step
/// near the solution, so each iteration gained a factor 3); where that matrix is not
/// positive definite (far from the solution, an inverted element) Mueller's step is taken.
/// Warm-started from the previous step's rotation it converges in two or three iterations,
/// and stops when a correction turns by less than 1e-9 radians (the forces left out are
/// then 1e-9 of the element's, five orders under the solve's tolerance).
pub fn extract_rotation(a: &DMat3, mut q: DQuat, iterations: usize) -> DQuat {
    for _ in 0..iterations {
        let r = DMat3::from_quat(q);
        let v = r.x_axis.cross(a.x_axis) + r.y_axis.cross(a.y_axis) + r.z_axis.cross(a.z_axis);
        let b = *a * r.transpose();
        let trace = b.x_axis.x + b.y_axis.y + b.z_axis.z;
        let bs = (b + b.transpose()) * 0.5;
        let h = DMat3::from_diagonal(DVec3::splat(trace)) - bs;
        let minors = (
            h.x_axis.x,
            h.x_axis.x * h.y_axis.y - h.y_axis.x * h.x_axis.y,
            h.determinant(),
        );
        let omega = if minors.0 > 0.0 && minors.1 > 0.0 && minors.2 > 0.0 {
            h.inverse() * v
        } else {
            v / (trace.abs() + 1e-9)
        };
        let w2 = omega.length_squared();
        if !(w2 >= 1e-18) {
            break;
        }
        let step = if w2 < 1e-2 {
            // the exponential to third order, no sine or cosine (same fixed point)
            let h = 0.5 * omega;
            DQuat::from_xyzw(h.x, h.y, h.z, 1.0)
        } else {
            let w = w2.sqrt();
            DQuat::from_axis_angle(omega / w, w)
        };
        q = (step * q).normalize();
    }
    q
}

/// Lamé parameters from Young's modulus and Poisson's ratio.
pub fn lame(youngs: f64, poisson: f64) -> (f64, f64) {
    let mu = youngs / (2.0 * (1.0 + poisson));
    let lambda = youngs * poisson / ((1.0 + poisson) * (1.0 - 2.0 * poisson));
    (mu, lambda)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn k(m: &UnitMatrices, mu: f64, lambda: f64) -> Vec<Vec<f64>> {
        let mut out = vec![vec![0.0; 24]; 24];
        for a in 0..8 {
            for b in 0..8 {
                let blk = m.k_mu[a][b] * mu + m.k_lambda[a][b] * lambda;
                for i in 0..3 {
                    for j in 0..3 {
                        out[3 * a + i][3 * b + j] = blk.col(j)[i];
                    }
                }
            }
        }
        out
    }

    #[test]
    fn rigid_motions_cost_nothing_and_the_matrix_is_symmetric() {
        let m = UnitMatrices::new();
        let kk = k(&m, 1.0, 4.0);
        for r in 0..24 {
            for c in 0..24 {
                assert!((kk[r][c] - kk[c][r]).abs() < 1e-14);
            }
        }
        // translations and infinitesimal rotations
        let modes: Vec<Box<dyn Fn(DVec3) -> DVec3>> = vec![
            Box::new(|_| DVec3::X),
            Box::new(|_| DVec3::Y),
            Box::new(|_| DVec3::Z),
            Box::new(|p| DVec3::X.cross(p)),
            Box::new(|p| DVec3::Y.cross(p)),
            Box::new(|p| DVec3::Z.cross(p)),
        ];
        for mode in &modes {
            let u: Vec<f64> = (0..8)
                .flat_map(|a| {
                    let c = CORNERS[a];
                    mode(DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)).to_array()
                })
                .collect();
            for row in &kk {
                let f: f64 = row.iter().zip(&u).map(|(a, b)| a * b).sum();
                assert!(f.abs() < 1e-13, "force {f}");
            }
        }
    }

    #[test]
    fn uniform_stretch_energy_is_the_continuum_energy() {
        // u = e x along x: energy density mu e^2 + lambda e^2 / 2 on the unit cube
        let m = UnitMatrices::new();
        let (mu, lambda) = (1.3, 2.9);
        let kk = k(&m, mu, lambda);
        let e = 0.01;
        let u: Vec<f64> = (0..8)
            .flat_map(|a| [e * CORNERS[a][0] as f64, 0.0, 0.0])
            .collect();
        let energy: f64 = 0.5
            * (0..24)
                .map(|r| u[r] * (0..24).map(|c| kk[r][c] * u[c]).sum::<f64>())
                .sum::<f64>();
        let expected = mu * e * e + 0.5 * lambda * e * e;
        assert!((energy - expected).abs() < 1e-15, "{energy} {expected}");
    }

    #[test]
    fn rotation_is_extracted_from_a_rotated_stretch() {
        let r = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 1.1);
        let a = DMat3::from_quat(r) * DMat3::from_diagonal(DVec3::new(1.2, 0.9, 1.05));
        let q = extract_rotation(&a, DQuat::IDENTITY, 50);
        assert!(q.dot(r).abs() > 1.0 - 1e-10, "{q:?} {r:?}");
        // warm-started near the answer, Newton's step converges in a few iterations
        let near = (DQuat::from_axis_angle(DVec3::X, 0.02) * r).normalize();
        let q = extract_rotation(&a, near, 4);
        assert!(q.dot(r).abs() > 1.0 - 1e-14, "{q:?} {r:?}");
        // an inverted element still gives a rotation
        let flip = a * DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0));
        let q = extract_rotation(&flip, DQuat::IDENTITY, 50);
        assert!((q.length() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn slots_pair_up() {
        for a in 0..8 {
            assert_eq!(slot(a, a), SELF_SLOT);
            for b in 0..8 {
                assert_eq!(slot(a, b) + slot(b, a), 26);
            }
        }
    }
}
