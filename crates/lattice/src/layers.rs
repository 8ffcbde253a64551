//! The build's two layer-by-layer index steps: the ranks (sites numbered by surface distance,
//! in brick order within a layer) and the flow's reverse (each site's consumers). Both
//! split their arrays by layer and fill the layers in parallel.

use rayon::prelude::*;

use crate::budget::check_budget;
use crate::error::Result;
use crate::grid::Grid;
use crate::lattice::{FlowEntry, EMPTY};

/// The rank arrays of a lattice (see `Geometry`'s fields of the same names).
pub(crate) struct Ranks {
    pub layer_start: Vec<u32>,
    pub lin: Vec<u32>,
    pub dist: Vec<u16>,
    pub cell_rank: Vec<u32>,
    pub by_linear: Vec<u32>,
}

/// `v` (indexed by rank) cut into its layers, `layer_start` giving where each starts.
fn split_by_layer<'a, T>(mut v: &'a mut [T], layer_start: &[u32]) -> Vec<&'a mut [T]> {
    let mut layers = Vec::with_capacity(layer_start.len().saturating_sub(1));
    for w in layer_start.windows(2) {
        let (a, b) = v.split_at_mut((w[1] - w[0]) as usize);
        layers.push(a);
        v = b;
    }
    layers
}

/// Ranks the occupied cells of `dense` (surface distance per cell, 0 outside; deepest
/// `dmax`): by distance, then in brick order within each layer (8 x 8 x 8 bricks, each in
/// linear order), so that sites near each other in space are near each other in memory,
/// which is what a brush dab's incremental update walks through. Refuses a lattice whose
/// sites the memory budget cannot hold. The rank index is written over `dense` once the
/// layers are listed (both are a `u32` a cell: the build never holds the two at once, and
/// the index's pages are the distance's, already mapped).
pub(crate) fn ranks(grid: &Grid, dense: Vec<u32>, dmax: usize, budget: u64) -> Result<Ranks> {
    // slabs of bricks (8 z-layers), each on its own, in parallel: a first pass counts each
    // slab's sites per layer, which places every (layer, slab) piece of the rank order; the
    // second visits the slab's cells in brick order again and writes each site's cell into
    // its piece and its rank over its distance, then lists the slab's ranks in linear order.
    // No per-layer list is made and moved.
    const B: usize = 8;
    let [nx, ny, nz] = grid.dims;
    let slab_cells = nx * ny * B;
    let slab_count = nz.div_ceil(B);
    let counts: Vec<Vec<u32>> = dense
        .par_chunks(slab_cells)
        .map(|cells| {
            let mut per_layer = vec![0u32; dmax];
            for &d in cells {
                if d > 0 {
                    per_layer[d as usize - 1] += 1;
                }
            }
            per_layer
        })
        .collect();
    let mut layer_start = vec![0u32; dmax + 1];
    for d in 1..=dmax {
        layer_start[d] = layer_start[d - 1] + counts.iter().map(|c| c[d - 1]).sum::<u32>();
    }
    let m = layer_start[dmax] as usize;
    check_budget(grid, Some(m), budget)?;
    // `lin` cut into its layers, and each layer into its slabs' pieces, handed to the slabs
    let mut lin: Vec<u32> = vec![0; m];
    let mut pieces: Vec<Vec<&mut [u32]>> =
        (0..slab_count).map(|_| Vec::with_capacity(dmax)).collect();
    let mut piece_start = vec![0u32; dmax * slab_count];
    for (d, mut layer) in split_by_layer(&mut lin, &layer_start)
        .into_iter()
        .enumerate()
    {
        let mut at = layer_start[d];
        for (s, slab) in pieces.iter_mut().enumerate() {
            let (piece, rest) = layer.split_at_mut(counts[s][d] as usize);
            slab.push(piece);
            layer = rest;
            piece_start[s * dmax + d] = at;
            at += counts[s][d];
        }
    }
    // the slabs' runs of `by_linear`
    let per_slab: Vec<usize> = counts
        .iter()
        .map(|c| c.iter().sum::<u32>() as usize)
        .collect();
    let mut by_linear: Vec<u32> = vec![0; m];
    let mut runs: Vec<&mut [u32]> = Vec::with_capacity(slab_count);
    let mut rest = &mut by_linear[..];
    for &n in &per_slab {
        let (run, tail) = rest.split_at_mut(n);
        runs.push(run);
        rest = tail;
    }
    let mut cell_rank = dense;
    cell_rank
        .par_chunks_mut(slab_cells)
        .zip(pieces)
        .zip(runs)
        .enumerate()
        .for_each(|(sz, ((cells, mut pieces), run))| {
            let base = sz * slab_cells;
            let mut next = piece_start[sz * dmax..(sz + 1) * dmax].to_vec();
            let mut filled = vec![0usize; dmax];
            for by in 0..ny.div_ceil(B) {
                for bx in 0..nx.div_ceil(B) {
                    for z in sz * B..((sz + 1) * B).min(nz) {
                        for y in by * B..((by + 1) * B).min(ny) {
                            let row = nx * (y + ny * z);
                            for x in bx * B..((bx + 1) * B).min(nx) {
                                let c = &mut cells[row + x - base];
                                if *c > 0 {
                                    let d = *c as usize - 1;
                                    pieces[d][filled[d]] = (row + x) as u32;
                                    filled[d] += 1;
                                    *c = next[d];
                                    next[d] += 1;
                                } else {
                                    *c = EMPTY;
                                }
                            }
                        }
                    }
                }
            }
            let mut k = 0;
            for &r in cells.iter() {
                if r != EMPTY {
                    run[k] = r;
                    k += 1;
                }
            }
        });
    let mut dist: Vec<u16> = vec![0; m];
    split_by_layer(&mut dist, &layer_start)
        .into_par_iter()
        .enumerate()
        .for_each(|(d, dist_d)| dist_d.fill(d as u16 + 1));
    Ok(Ranks {
        layer_start,
        lin,
        dist,
        cell_rank,
        by_linear,
    })
}

/// The flow's reverse: each site's consumers (its neighbours one layer up whose flow reads
/// it) plus one, in six fixed slots, 0-padded, read in one place by incremental updates.
/// Scattered from the flow (each entry of u names a lower neighbour r: u consumes r), then
/// each site's slots put in neighbour order (`steps`: -x, +x, -y, +y, -z, +z), as a scan of
/// its neighbours would list them. A site's consumers all lie in the layer above it, so
/// each layer's slots are filled from the next layer's flow on their own, the layers in
/// parallel.
pub(crate) fn consumers(
    layer_start: &[u32],
    flow_start: &[u32],
    flow: &[FlowEntry],
    lin: &[u32],
    steps: [isize; 6],
) -> Vec<[u32; 6]> {
    let m = lin.len();
    let dmax = layer_start.len() - 1;
    let mut down: Vec<[u32; 6]> = vec![[0; 6]; m];
    split_by_layer(&mut down, layer_start)
        .into_par_iter()
        .enumerate()
        .for_each(|(i, slots)| {
            let d = i + 1;
            // written before it is read: a zeroed page that is read first is mapped to the
            // shared zero page, and its first write then costs a copy and a TLB flush on
            // every core
            slots.fill([0; 6]);
            let lo = layer_start[d - 1] as usize;
            if d < dmax {
                for u in layer_start[d] as usize..layer_start[d + 1] as usize {
                    for e in &flow[flow_start[u] as usize..flow_start[u + 1] as usize] {
                        let s = &mut slots[e.0 as usize - lo];
                        let free = s.iter().position(|&x| x == 0).expect("six neighbours");
                        s[free] = u as u32 + 1;
                    }
                }
            }
            for (i, s) in slots.iter_mut().enumerate() {
                let c = s.iter().take_while(|&&x| x != 0).count();
                if c > 1 {
                    let at = lin[lo + i] as isize;
                    let direction = |x: &u32| {
                        let step = lin[*x as usize - 1] as isize - at;
                        steps.iter().position(|&d| d == step)
                    };
                    s[..c].sort_unstable_by_key(direction);
                }
            }
        });
    down
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On distances that are random (not a real distance field: any value per cell will
    /// do for the numbering), on a grid whose dimensions are not multiples of the bricks',
    /// the ranks equal a sort of the occupied cells by (distance, brick, cell in the brick)
    /// and the other arrays follow from it.
    #[test]
    fn ranks_follow_distance_then_bricks() {
        let grid = Grid::unit([19, 13, 21]);
        let dmax = 5;
        let mut next = crate::test_random::lcg(4242);
        let dense: Vec<u32> = (0..grid.len())
            .map(|_| ((next() >> 33) % (dmax as u64 + 2)).min(dmax as u64) as u32)
            .collect();
        let key = |l: usize| {
            let [x, y, z] = grid.ijk(l);
            (dense[l], z / 8, y / 8, x / 8, z, y, x)
        };
        let mut expected: Vec<usize> = (0..grid.len()).filter(|&l| dense[l] > 0).collect();
        expected.sort_by_key(|&l| key(l));
        let r = ranks(&grid, dense.clone(), dmax, u64::MAX).unwrap();
        assert_eq!(
            r.lin,
            expected.iter().map(|&l| l as u32).collect::<Vec<_>>()
        );
        let dist: Vec<u16> = expected.iter().map(|&l| dense[l] as u16).collect();
        assert_eq!(r.dist, dist);
        for d in 1..=dmax {
            let n = dist.iter().filter(|&&x| x as usize == d).count() as u32;
            assert_eq!(r.layer_start[d] - r.layer_start[d - 1], n, "layer {d}");
        }
        for (l, &c) in r.cell_rank.iter().enumerate() {
            match dense[l] {
                0 => assert_eq!(c, EMPTY),
                _ => assert_eq!(r.lin[c as usize] as usize, l),
            }
        }
        let mut by_linear: Vec<u32> = (0..r.lin.len() as u32).collect();
        by_linear.sort_by_key(|&k| r.lin[k as usize]);
        assert_eq!(r.by_linear, by_linear);
    }
}
