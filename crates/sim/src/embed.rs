//! The skin embedded in the simulation's elements: each vertex's element corners and
//! trilinear weights, through which it follows the nodes' deviation from their targets.

use rayon::prelude::*;

use crate::body::{Body, NONE};
use crate::hex::CORNERS;

/// Each skin vertex's element and trilinear weights: the element holding it, or the
/// nearest occupied one (its weights at the vertex's closest point in that element).
pub(crate) fn embed(
    body: &Body,
    positions: &[[f64; 3]],
    cell_elem: &[u32],
) -> Vec<([u32; 8], [f64; 8])> {
    let hu = body.h / body.meters_per_unit;
    let dims = body.dims;
    let o = body.origin;
    positions
        .par_iter()
        .map(|p| {
            let f = [0, 1, 2].map(|a| (p[a] - o[a]) / hu);
            let c = f.map(|x| x.floor() as isize);
            let mut best: Option<(f64, usize, [f64; 3])> = None;
            // search growing shells of cells until the best found is nearer than the shell
            for ring in 0..(dims.iter().max().copied().unwrap_or(1) as isize + 1) {
                if let Some((d, _, _)) = best {
                    if d < (ring as f64 - 1.0).max(0.0) {
                        break;
                    }
                }
                for dz in -ring..=ring {
                    for dy in -ring..=ring {
                        for dx in -ring..=ring {
                            if dx.abs().max(dy.abs()).max(dz.abs()) != ring {
                                continue;
                            }
                            let q = [c[0] + dx, c[1] + dy, c[2] + dz];
                            if (0..3).any(|a| q[a] < 0 || q[a] as usize >= dims[a]) {
                                continue;
                            }
                            let lin =
                                q[0] as usize + dims[0] * (q[1] as usize + dims[1] * q[2] as usize);
                            let e = cell_elem[lin];
                            if e == NONE {
                                continue;
                            }
                            let local = [0, 1, 2].map(|a| (f[a] - q[a] as f64).clamp(0.0, 1.0));
                            let d = [0, 1, 2]
                                .map(|a| (f[a] - q[a] as f64 - local[a]).powi(2))
                                .iter()
                                .sum::<f64>()
                                .sqrt();
                            if best
                                .is_none_or(|(bd, be, _)| d < bd || (d == bd && (e as usize) < be))
                            {
                                best = Some((d, e as usize, local));
                            }
                        }
                    }
                }
            }
            let (_, e, l) = best.expect("the body has an element");
            let w = CORNERS.map(|c| {
                (0..3)
                    .map(|a| if c[a] == 1 { l[a] } else { 1.0 - l[a] })
                    .product::<f64>()
            });
            (body.element_nodes[e], w)
        })
        .collect()
}
