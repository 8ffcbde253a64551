//! SPEC section 3: surface distance, the taxicab distance to the nearest unoccupied site.
//!
//! Computed as a separable L1 distance transform (two sweeps per axis), which equals the
//! breadth-first distance from the boundary; the outside of the grid counts as unoccupied.

use rayon::prelude::*;

use crate::grid::Grid;

/// Surface distance per linear index: 0 where unoccupied, 1 on boundary sites.
///
/// In place in the one buffer it returns: each slab of constant z (a few hundred KiB, in
/// the core's cache) is filled from the occupancy and swept along x and then y by one task;
/// then columns of (i, j), a band of each slab per task, are swept along z. So the grid's
/// memory is passed over three times and no second buffer of its size is made.
pub fn surface_distance(grid: &Grid, occ: &[u8]) -> Vec<u32> {
    let [nx, ny, nz] = grid.dims;
    let plane = nx * ny;
    const INF: u32 = u32::MAX / 2;
    let mut d: Vec<u32> = vec![0; grid.len()];
    // x and y: one slab a task
    d.par_chunks_mut(plane)
        .zip(occ.par_chunks(plane))
        .for_each(|(slab, occ)| {
            for (x, &o) in slab.iter_mut().zip(occ) {
                *x = if o != 0 { INF } else { 0 };
            }
            slab.chunks_mut(nx).for_each(sweep_line);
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
    // z: bands of columns, each task given its band's piece of every slab (disjoint
    // slices), swept down and up
    let band = 1024.min(plane).max(1);
    let bands = plane.div_ceil(band);
    let mut pieces: Vec<Vec<&mut [u32]>> = (0..bands).map(|_| Vec::with_capacity(nz)).collect();
    for slab in d.chunks_mut(plane) {
        for (b, piece) in slab.chunks_mut(band).enumerate() {
            pieces[b].push(piece);
        }
    }
    pieces.into_par_iter().for_each(|mut col| {
        let last = col.len() - 1;
        col[0].iter_mut().for_each(|x| *x = (*x).min(1));
        for k in 1..=last {
            let (prev, cur) = col.split_at_mut(k);
            let p = &prev[k - 1];
            for (x, &q) in cur[0].iter_mut().zip(p.iter()) {
                *x = (*x).min(q + 1);
            }
        }
        col[last].iter_mut().for_each(|x| *x = (*x).min(1));
        for k in (0..last).rev() {
            let (cur, next) = col.split_at_mut(k + 1);
            let n = &next[0];
            for (x, &q) in cur[k].iter_mut().zip(n.iter()) {
                *x = (*x).min(q + 1);
            }
        }
    });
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

    fn random_occupancy(grid: &Grid, seed: u64, percent_full: u64) -> Vec<u8> {
        let mut next = crate::test_random::lcg(seed);
        (0..grid.len())
            .map(|_| ((next() >> 33) % 100 < percent_full) as u8)
            .collect()
    }

    #[test]
    fn equals_breadth_first_on_random_occupancy() {
        let grid = Grid::unit([13, 9, 11]);
        let occ = random_occupancy(&grid, 12345, 80);
        assert_eq!(surface_distance(&grid, &occ), bfs(&grid, &occ));
    }

    /// Slabs of 2 379 cells: the z sweep's bands of 1024 columns are three, the last one
    /// short, and dense occupancy makes distances that cross the bands' edges.
    #[test]
    fn equals_breadth_first_across_bands_of_columns() {
        let grid = Grid::unit([61, 39, 23]);
        for (seed, full) in [(7, 97), (8, 90), (9, 100)] {
            let occ = random_occupancy(&grid, seed, full);
            assert_eq!(
                surface_distance(&grid, &occ),
                bfs(&grid, &occ),
                "{full}% full"
            );
        }
    }

    #[test]
    fn block_three_cubed_has_one_centre_at_two() {
        let grid = Grid::unit([5, 5, 5]);
        let occ: Vec<u8> = (0..grid.len())
            .map(|l| grid.ijk(l).iter().all(|&c| (1..4).contains(&c)) as u8)
            .collect();
        let d = surface_distance(&grid, &occ);
        assert_eq!(d[grid.linear([2, 2, 2])], 2);
        assert_eq!(d.iter().filter(|&&x| x == 1).count(), 26);
        assert_eq!(d.iter().filter(|&&x| x == 2).count(), 1);
    }
}
