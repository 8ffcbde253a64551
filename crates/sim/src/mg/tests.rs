//! Tests of the multigrid hierarchy (`mg.rs`).

use super::*;

/// A 3 x 3 x 3 node grid of a discrete Laplacian-like SPD system (diagonal 30, -1 to the
/// 26 neighbours), one node pinned: the direct solve of the coarsest level is exact.
#[test]
fn the_direct_coarse_solve_inverts_the_level() {
    let mut ijk = Vec::new();
    for z in 0..3u32 {
        for y in 0..3u32 {
            for x in 0..3u32 {
                ijk.push([x, y, z]);
            }
        }
    }
    let at = |p: [i64; 3]| -> u32 {
        if p.iter().all(|&v| (0..3).contains(&v)) {
            (p[0] + 3 * p[1] + 9 * p[2]) as u32
        } else {
            NONE
        }
    };
    let mut nbr = Vec::new();
    let mut blocks = Vec::new();
    for p in &ijk {
        let mut row = [NONE; 27];
        for s in 0..27 {
            let d = [
                (s % 3) as i64 - 1,
                ((s / 3) % 3) as i64 - 1,
                (s / 9) as i64 - 1,
            ];
            row[s] = at([p[0] as i64 + d[0], p[1] as i64 + d[1], p[2] as i64 + d[2]]);
            let m = if s == SELF_SLOT {
                Mat3::from_diagonal(glam::Vec3::new(30.0, 31.0, 32.0))
            } else {
                Mat3::from_diagonal(glam::Vec3::splat(-1.0))
                    + Mat3::from_cols_array(&[0.0, 0.25, 0.0, 0.25, 0.0, 0.0, 0.0, 0.0, 0.0])
            };
            blocks.push(m);
        }
        nbr.push(row);
    }
    let mut pinned = [false; 27];
    pinned[13] = true;
    let level = Level::new(ijk, nbr, blocks, pinned.iter().map(|p| !p).collect());
    let direct = Direct::new(&level).expect("positive definite");
    let r: Vec<Vec3A> = (0..27)
        .map(|i| Vec3A::new(i as f32, 1.0 - i as f32 * 0.5, 2.0))
        .collect();
    let mut z = vec![Vec3A::ZERO; 27];
    direct.solve(&r, &mut z);
    assert_eq!(z[13], Vec3A::ZERO);
    for i in 0..27 {
        if i == 13 {
            continue;
        }
        // row i of A z over the active nodes equals r_i
        let bl = &level.blocks[27 * i..27 * i + 27];
        let mut s = Vec3A::ZERO;
        for (m, &j) in bl.iter().zip(&level.nbr[i]) {
            if j != NONE && j != 13 {
                s += Vec3A::from(*m * glam::Vec3::from(z[j as usize]));
            }
        }
        assert!(
            (s - r[i]).abs().max_element() < 1e-4,
            "row {i}: {s} against {}",
            r[i]
        );
    }
}

/// The coarse level's blocks equal `P^T A P` formed densely: a 5 x 6 x 5 node grid with
/// a missing node and a pinned one, blocks varying from node to node and slot to slot,
/// prolongation trilinear from the parents.
#[test]
fn the_coarse_operator_is_p_transpose_a_p() {
    let dims = [5i64, 6, 5];
    let hole = [2i64, 3, 1];
    let mut ijk = Vec::new();
    let mut index = std::collections::HashMap::new();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                if [x, y, z] != hole {
                    index.insert([x, y, z], ijk.len() as u32);
                    ijk.push([x as u32, y as u32, z as u32]);
                }
            }
        }
    }
    let n = ijk.len();
    let mut nbr = Vec::new();
    let mut blocks = Vec::new();
    for (i, p) in ijk.iter().enumerate() {
        let mut row = [NONE; 27];
        for (s, r) in row.iter_mut().enumerate() {
            let d = [s % 3, (s / 3) % 3, s / 9].map(|v| v as i64 - 1);
            let q = [0, 1, 2].map(|k| p[k] as i64 + d[k]);
            *r = index.get(&q).copied().unwrap_or(NONE);
            let f = (i * 27 + s) as f32;
            blocks.push(if s == SELF_SLOT {
                Mat3::from_diagonal(glam::Vec3::new(40.0, 41.0, 42.0 + (i % 5) as f32))
            } else {
                Mat3::from_cols_array(&[
                    -1.0 + 0.01 * (f * 0.37).sin(),
                    0.2 * (f * 0.11).cos(),
                    0.05,
                    0.1,
                    -0.9,
                    0.03 * (f * 0.7).sin(),
                    0.0,
                    0.02,
                    -1.1,
                ])
            });
        }
        nbr.push(row);
    }
    let mut active = vec![true; n];
    active[7] = false;
    let mut level = Level::new(ijk.clone(), nbr.clone(), blocks.clone(), active.clone());
    let coarse = level.coarsen().expect("coarsened");
    // dense A over the active nodes, P from the parents
    let nc = coarse.len();
    let mut a = vec![0.0f64; 9 * n * n];
    for i in 0..n {
        for (s, &j) in nbr[i].iter().enumerate() {
            if j == NONE || !active[i] || !active[j as usize] {
                continue;
            }
            let m = blocks[27 * i + s].as_dmat3();
            for r in 0..3 {
                for c in 0..3 {
                    a[(3 * i + r) * 3 * n + 3 * j as usize + c] = m.col(c)[r];
                }
            }
        }
    }
    let mut pw = vec![0.0f64; n * nc];
    for i in 0..n {
        for &(c, w) in &level.parents[i] {
            if c != NONE {
                pw[i * nc + c as usize] += w;
            }
        }
    }
    let mut checked = 0;
    for ci in 0..nc {
        for (s, &cj) in coarse.nbr[ci].iter().enumerate() {
            if cj == NONE {
                continue;
            }
            let cj = cj as usize;
            // (P^T A P)_{ci, cj} = sum_ij P_i,ci A_ij P_j,cj
            let mut want = DMat3::ZERO;
            for i in 0..n {
                let wi = pw[i * nc + ci];
                if wi == 0.0 {
                    continue;
                }
                for j in 0..n {
                    let wj = pw[j * nc + cj];
                    if wj == 0.0 {
                        continue;
                    }
                    let mut m = DMat3::ZERO;
                    for r in 0..3 {
                        for c in 0..3 {
                            let v = a[(3 * i + r) * 3 * n + 3 * j + c];
                            match c {
                                0 => m.x_axis[r] = v,
                                1 => m.y_axis[r] = v,
                                _ => m.z_axis[r] = v,
                            }
                        }
                    }
                    want += m * (wi * wj);
                }
            }
            let got = coarse.blocks[27 * ci + s].as_dmat3();
            let err = (got - want)
                .to_cols_array()
                .iter()
                .fold(0.0f64, |e, v| e.max(v.abs()));
            let size = want
                .to_cols_array()
                .iter()
                .fold(0.0f64, |e, v| e.max(v.abs()));
            assert!(
                err <= 1e-5 * size.max(1.0),
                "block ({ci}, {cj}): {got} against {want}"
            );
            checked += usize::from(size > 0.0);
        }
    }
    assert!(checked > 8 * nc, "{checked} blocks compared");
}
