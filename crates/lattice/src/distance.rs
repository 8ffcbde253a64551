//! SPEC section 3: surface distance, the taxicab distance to the nearest unoccupied site.
//!
//! Computed as a separable L1 distance transform (two sweeps per axis), which equals the
//! breadth-first distance from the boundary; the outside of the grid counts as unoccupied.

use rayon::prelude::*;

use crate::grid::Grid;

/// Surface distance per linear index: 0 where unoccupied, 1 on boundary sites.
pub fn surface_distance(grid: &Grid, occ: &[u8]) -> Vec<u32> {
    let [nx, ny, nz] = grid.dims;
    const INF: u32 = u32::MAX / 2;
    let mut d: Vec<u32> = occ
        .par_iter()
        .map(|&o| if o != 0 { INF } else { 0 })
        .collect();
    // x: along each row
    d.par_chunks_mut(nx).for_each(sweep_line);
    // y: rows of a slab against the previous row
    d.par_chunks_mut(nx * ny).for_each(|slab| {
        for j in 0..ny {
            let (prev, cur) = slab.split_at_mut(j * nx);
            let cur = &mut cur[..nx];
            if j == 0 {
                cur.iter_mut().for_each(|x| *x = (*x).min(1));
            } else {
                let p = &prev[(j - 1) * nx..];
                for i in 0..nx {
                    cur[i] = cur[i].min(p[i] + 1);
                }
            }
        }
        for j in (0..ny).rev() {
            let (cur, next) = slab.split_at_mut((j + 1) * nx);
            let cur = &mut cur[j * nx..];
            if j + 1 == ny {
                cur.iter_mut().for_each(|x| *x = (*x).min(1));
            } else {
                for i in 0..nx {
                    cur[i] = cur[i].min(next[i] + 1);
                }
            }
        }
    });
    // z: slabs against the previous slab, in parallel over columns of (i, j)
    let plane = nx * ny;
    let chunk = 4096.min(plane).max(1);
    let starts: Vec<usize> = (0..plane).step_by(chunk).collect();
    let cols: Vec<Vec<u32>> = starts
        .par_iter()
        .map(|&s| {
            let e = (s + chunk).min(plane);
            let w = e - s;
            let mut col = vec![0u32; w * nz];
            for k in 0..nz {
                col[k * w..(k + 1) * w].copy_from_slice(&d[k * plane + s..k * plane + e]);
            }
            for k in 0..nz {
                let (prev, cur) = col.split_at_mut(k * w);
                let cur = &mut cur[..w];
                if k == 0 {
                    cur.iter_mut().for_each(|x| *x = (*x).min(1));
                } else {
                    let p = &prev[(k - 1) * w..];
                    for i in 0..w {
                        cur[i] = cur[i].min(p[i] + 1);
                    }
                }
            }
            for k in (0..nz).rev() {
                let (cur, next) = col.split_at_mut((k + 1) * w);
                let cur = &mut cur[k * w..];
                if k + 1 == nz {
                    cur.iter_mut().for_each(|x| *x = (*x).min(1));
                } else {
                    for i in 0..w {
                        cur[i] = cur[i].min(next[i] + 1);
                    }
                }
            }
            col
        })
        .collect();
    for (&s, col) in starts.iter().zip(&cols) {
        let e = (s + chunk).min(plane);
        let w = e - s;
        for k in 0..nz {
            d[k * plane + s..k * plane + e].copy_from_slice(&col[k * w..(k + 1) * w]);
        }
    }
    d
}

fn sweep_line(row: &mut [u32]) {
    let n = row.len();
    row[0] = row[0].min(1);
    for i in 1..n {
        row[i] = row[i].min(row[i - 1] + 1);
    }
    row[n - 1] = row[n - 1].min(1);
    for i in (0..n - 1).rev() {
        row[i] = row[i].min(row[i + 1] + 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The literal definition: boundary sites get 1, then breadth-first through occupied sites.
    fn bfs(grid: &Grid, occ: &[u8]) -> Vec<u32> {
        let mut d = vec![0u32; grid.len()];
        let mut frontier = Vec::new();
        for lin in 0..grid.len() {
            if occ[lin] == 1
                && grid
                    .neighbours(lin)
                    .iter()
                    .any(|n| n.is_none_or(|n| occ[n] == 0))
            {
                d[lin] = 1;
                frontier.push(lin);
            }
        }
        let mut level = 1;
        while !frontier.is_empty() {
            level += 1;
            let mut next = Vec::new();
            for &s in &frontier {
                for n in grid.neighbours(s).into_iter().flatten() {
                    if occ[n] == 1 && d[n] == 0 {
                        d[n] = level;
                        next.push(n);
                    }
                }
            }
            frontier = next;
        }
        d
    }

    #[test]
    fn equals_breadth_first_on_random_occupancy() {
        let grid = Grid {
            origin: [0.0; 3],
            cell_size: 1.0,
            dims: [13, 9, 11],
        };
        let mut seed = 12345u64;
        let occ: Vec<u8> = (0..grid.len())
            .map(|_| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((seed >> 33) % 10 < 8) as u8
            })
            .collect();
        assert_eq!(surface_distance(&grid, &occ), bfs(&grid, &occ));
    }

    #[test]
    fn block_three_cubed_has_one_centre_at_two() {
        let grid = Grid {
            origin: [0.0; 3],
            cell_size: 1.0,
            dims: [5, 5, 5],
        };
        let occ: Vec<u8> = (0..grid.len())
            .map(|l| grid.ijk(l).iter().all(|&c| (1..4).contains(&c)) as u8)
            .collect();
        let d = surface_distance(&grid, &occ);
        assert_eq!(d[grid.linear([2, 2, 2])], 2);
        assert_eq!(d.iter().filter(|&&x| x == 1).count(), 26);
        assert_eq!(d.iter().filter(|&&x| x == 2).count(), 1);
    }
}
