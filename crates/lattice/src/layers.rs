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
    // each slab of bricks (8 z-layers) is sorted into layers on its own, in parallel
    const B: usize = 8;
    let [nx, ny, nz] = grid.dims;
    let slabs: Vec<Vec<Vec<u32>>> = (0..nz.div_ceil(B))
        .into_par_iter()
        .map(|sz| {
            let mut per_layer: Vec<Vec<u32>> = vec![Vec::new(); dmax];
            for by in 0..ny.div_ceil(B) {
                for bx in 0..nx.div_ceil(B) {
                    for z in sz * B..((sz + 1) * B).min(nz) {
                        for y in by * B..((by + 1) * B).min(ny) {
                            let row = nx * (y + ny * z);
                            for x in bx * B..((bx + 1) * B).min(nx) {
                                let d = dense[row + x];
                                if d > 0 {
                                    per_layer[d as usize - 1].push((row + x) as u32);
                                }
                            }
                        }
                    }
                }
            }
            per_layer
        })
        .collect();
    let mut layer_start = vec![0u32; dmax + 1];
    for d in 1..=dmax {
        layer_start[d] =
            layer_start[d - 1] + slabs.iter().map(|s| s[d - 1].len() as u32).sum::<u32>();
    }
    let m = layer_start[dmax] as usize;
    check_budget(grid, Some(m), budget)?;
    // where each slab's piece of each layer starts in rank order
    let mut piece_start = vec![0u32; dmax * slabs.len()];
    for d in 0..dmax {
        let mut at = layer_start[d];
        for (s, slab) in slabs.iter().enumerate() {
            piece_start[d * slabs.len() + s] = at;
            at += slab[d].len() as u32;
        }
    }
    // the rank arrays and the rank index, in parallel: layer by layer for `lin` and `dist`,
    // slab by slab for `cell_rank` (a slab's sites lie in its own z-range)
    let mut lin: Vec<u32> = vec![0; m];
    let mut dist: Vec<u16> = vec![0; m];
    (
        split_by_layer(&mut lin, &layer_start),
        split_by_layer(&mut dist, &layer_start),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(d, (lin_d, dist_d))| {
            let mut at = 0;
            for slab in &slabs {
                let piece = &slab[d];
                lin_d[at..at + piece.len()].copy_from_slice(piece);
                at += piece.len();
            }
            dist_d.fill(d as u16 + 1);
        });
    // each slab's thread fills its own part of the index
    let mut cell_rank = dense;
    let slab_cells = nx * ny * B;
    let by_linear: Vec<u32> = cell_rank
        .par_chunks_mut(slab_cells)
        .enumerate()
        .flat_map_iter(|(s, cells)| {
            cells.fill(EMPTY);
            let base = s * slab_cells;
            for d in 0..dmax {
                for (r, &l) in (piece_start[d * slabs.len() + s]..).zip(&slabs[s][d]) {
                    cells[l as usize - base] = r;
                }
            }
            cells
                .iter()
                .copied()
                .filter(|&r| r != EMPTY)
                .collect::<Vec<_>>()
        })
        .collect();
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
