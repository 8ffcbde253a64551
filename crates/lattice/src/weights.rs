//! SPEC 4's interior normals and SPEC 6's weights, carried normals and influence, made in
//! one pass per layer, and the flow's CSR arrays they fill.

use rayon::prelude::*;

use crate::grid::Grid;
use crate::lattice::FlowEntry;
use crate::mesh::{dot, try_normalize};

/// Per rank: the normal, whether the carried normal is defined, the influence, and the
/// flow in CSR form (`flow_start` has one entry more than the sites).
pub(crate) struct Interior {
    pub normal: Vec<[f32; 3]>,
    pub defined: Vec<bool>,
    pub influence: Vec<f32>,
    pub flow_start: Vec<u32>,
    pub flow: Vec<FlowEntry>,
}

/// The sites' normals, weights and influence from the boundary's normals `n` (ranks
/// `0..layer_start[1]`), the ranks (`lin`, `layer_start`) and the rank index over the grid
/// (`cell_rank`), with SPEC 6's threshold `tau`.
pub(crate) fn interior(
    grid: &Grid,
    cell_rank: &[u32],
    lin: &[u32],
    layer_start: &[u32],
    n: Vec<[f64; 3]>,
    tau: f64,
) -> Interior {
    let m = lin.len();
    let nb = layer_start[1] as usize;
    let dmax = layer_start.len() - 1;
    // SPEC 4 (interior normals) and SPEC 6 (weights, carried normals, influence), fused:
    // one pass per layer over each site's lower neighbours, which all lie in the layer
    // below. So the f64 normals and carried normals are kept for two layers only, and
    // each layer's flow goes straight into the CSR arrays (entries in rank order): the
    // build never holds a per-site buffer of six slots or an f64 vector per site.
    let thr = tau - 1e-6;
    let mut normal: Vec<[f32; 3]> = vec![[0.0; 3]; m];
    let mut defined = vec![false; m];
    let mut influence = vec![0.0f32; m];
    let mut flow_start = vec![0u32; m + 1];
    let interior = m - nb;
    let mut flow = FlowBuilder::new(interior * 3 + interior / 4);
    // (in parallel, as every pass here: the first touch of these fresh arrays' pages)
    (&mut normal[..nb], &mut defined[..nb], &mut influence[..nb])
        .into_par_iter()
        .zip(&n[..])
        .for_each(|((normal, defined, influence), v)| {
            *normal = v.map(|x| x as f32);
            *defined = true;
            *influence = dot(*v, *v) as f32;
        });
    // the layer below (its first rank, its normals and carried normals, f64) and the
    // layer being made: scratch arrays allocated once, at the widest layer's size, and
    // reused (a fresh allocation per layer cost page faults on first touch and a TLB
    // flush on every core when it was given back)
    let widest = (1..=dmax)
        .map(|d| (layer_start[d] - layer_start[d - 1]) as usize)
        .max()
        .unwrap_or(0);
    let mut below_lo = 0usize;
    let mut n_below: Vec<[f64; 3]> = n;
    n_below.resize(widest, [0.0; 3]);
    let mut m_below: Vec<[f64; 3]> = n_below.par_iter().copied().collect();
    let mut n_layer: Vec<[f64; 3]> = vec![[0.0; 3]; widest];
    let mut m_layer: Vec<[f64; 3]> = vec![[0.0; 3]; widest];
    // filled in parallel: `vec!` of a type that is not plain zeros writes it on one core
    let mut outs_buf: Vec<Out> = (0..widest)
        .into_par_iter()
        .map(|_| Out::default())
        .collect();
    let steps = grid.neighbour_steps();
    for d in 2..=dmax {
        let (lo, hi) = (layer_start[d - 1] as usize, layer_start[d] as usize);
        let (def_head, def_rest) = defined.split_at_mut(lo);
        let def_below = &def_head[below_lo..];
        let len = hi - lo;
        let below_len = lo - below_lo;
        let outs = &mut outs_buf[..len];
        // a block of sites at a time: first every site's six neighbours' ranks, loads
        // that do not wait on each other (the +z and -z neighbours lie a slab away and
        // mostly miss the cache), then each site's sums from them
        const BATCH: usize = 64;
        (
            n_layer[..len].par_chunks_mut(BATCH),
            m_layer[..len].par_chunks_mut(BATCH),
            outs.par_chunks_mut(BATCH),
            normal[lo..hi].par_chunks_mut(BATCH),
            def_rest[..len].par_chunks_mut(BATCH),
            influence[lo..hi].par_chunks_mut(BATCH),
        )
            .into_par_iter()
            .with_min_len(4)
            .enumerate()
            .for_each(|(b, (n_c, m_c, out_c, normal_c, def_c, infl_c))| {
                let r0 = lo + b * BATCH;
                let mut probed = [[0u32; 6]; BATCH];
                for (i, ks) in probed[..n_c.len()].iter_mut().enumerate() {
                    let at_lin = lin[r0 + i] as isize;
                    for (k, step) in ks.iter_mut().zip(steps) {
                        *k = cell_rank[(at_lin + step) as usize];
                    }
                }
                let sites = n_c
                    .iter_mut()
                    .zip(m_c.iter_mut())
                    .zip(out_c.iter_mut())
                    .zip(normal_c.iter_mut())
                    .zip(def_c.iter_mut())
                    .zip(infl_c.iter_mut())
                    .zip(&probed);
                for ((((((n_out, m_out), out), normal_out), def_out), infl_out), ks) in sites {
                    // lower neighbours in SPEC 4's order -x, +x, -y, +y, -z, +z. An interior
                    // site's six neighbours are all occupied and inside the grid (SPEC 3), and
                    // ranks go by distance, so a neighbour is lower exactly when its rank lies
                    // in the layer below: no bounds check, no distance read
                    let mut lower = [0u32; 6];
                    let mut nl = 0;
                    for &k in ks {
                        if (k as usize).wrapping_sub(below_lo) < below_len {
                            lower[nl] = k;
                            nl += 1;
                        }
                    }
                    let lower = &lower[..nl];
                    let at = |k: u32| k as usize - below_lo;
                    let mut s = [0.0; 3];
                    for &k in lower {
                        let v = n_below[at(k)];
                        for a in 0..3 {
                            s[a] += v[a];
                        }
                    }
                    let len = dot(s, s).sqrt();
                    // "where that sum is zero": |sum| <= 1e-9 (a cancelling sum leaves ~1e-16)
                    let ni = if len <= 1e-9 {
                        n_below[at(*lower
                            .first()
                            .expect("an interior site has a lower neighbour"))]
                    } else {
                        [s[0] / len, s[1] / len, s[2] / len]
                    };
                    let mut src = [0u32; 6];
                    let mut w = [0.0f64; 6];
                    let mut count = 0;
                    let mut total = 0.0;
                    let mut ms = [0.0; 3];
                    for &k in lower {
                        if !def_below[at(k)] {
                            continue;
                        }
                        let mk = m_below[at(k)];
                        let raw = dot(mk, ni);
                        if raw >= thr && raw != 0.0 {
                            src[count] = k;
                            w[count] = raw;
                            count += 1;
                            total += raw;
                            for a in 0..3 {
                                ms[a] += raw * mk[a];
                            }
                        }
                    }
                    let mi = if count > 0 && total != 0.0 {
                        try_normalize(ms)
                    } else {
                        None
                    };
                    *n_out = ni;
                    *normal_out = ni.map(|x| x as f32);
                    if let Some(mi) = mi {
                        out.src = src;
                        for e in 0..count {
                            out.w[e] = (w[e] / total) as f32;
                        }
                        out.count = count as u8;
                        *m_out = mi;
                        *def_out = true;
                        *infl_out = dot(mi, ni) as f32;
                    } else {
                        out.count = 0;
                    }
                }
            });
        flow.push_layer(outs, &mut flow_start[lo + 1..hi + 1]);
        below_lo = lo;
        std::mem::swap(&mut n_below, &mut n_layer);
        std::mem::swap(&mut m_below, &mut m_layer);
    }
    drop((n_below, m_below, n_layer, m_layer, outs_buf));
    let flow = flow.finish();
    Interior {
        normal,
        defined,
        influence,
        flow_start,
        flow,
    }
}

/// One site's flow entries (source rank, weight), `count` of them (0 where the carried
/// normal is undefined), before they go into the CSR arrays.
#[derive(Clone, Copy, Default)]
struct Out {
    src: [u32; 6],
    w: [f32; 6],
    count: u8,
}

/// The flow's entries, appended a layer at a time.
struct FlowBuilder {
    /// Zeroed, so that its pages are mapped where the layers' blocks first write them, in
    /// parallel; sized for an estimate, grown if that is short, cut at the end.
    entries: Vec<FlowEntry>,
    used: usize,
}

impl FlowBuilder {
    fn new(estimate: usize) -> FlowBuilder {
        FlowBuilder {
            entries: vec![(0, 0.0); estimate],
            used: 0,
        }
    }

    /// Appends a layer's entries, `outs` a site each, and writes each site's end offset
    /// into `ends` (the CSR starts of the sites after them). In parallel by blocks of sites:
    /// each block's count of entries, their running sum over the blocks (a few dozen), then
    /// each block's offsets and entries written into its own pieces.
    fn push_layer(&mut self, outs: &[Out], ends: &mut [u32]) {
        const BLOCK: usize = 1 << 12;
        let counts: Vec<usize> = outs
            .par_chunks(BLOCK)
            .map(|b| b.iter().map(|o| o.count as usize).sum())
            .collect();
        let total: usize = counts.iter().sum();
        let need = self.used + total;
        if need > self.entries.len() {
            let grown = self.entries.len() + self.entries.len() / 4;
            self.entries.resize(need.max(grown), (0, 0.0));
        }
        let mut pieces = Vec::with_capacity(counts.len());
        let mut rest = &mut self.entries[self.used..need];
        let mut ends = ends;
        let mut at = self.used as u32;
        for (block, &count) in outs.chunks(BLOCK).zip(&counts) {
            let (piece, tail) = rest.split_at_mut(count);
            let (end, ends_tail) = ends.split_at_mut(block.len());
            pieces.push((block, piece, end, at));
            (rest, ends) = (tail, ends_tail);
            at += count as u32;
        }
        pieces
            .into_par_iter()
            .for_each(|(block, piece, end, mut at)| {
                let mut k = 0;
                for (o, end) in block.iter().zip(end) {
                    for e in 0..o.count as usize {
                        piece[k] = (o.src[e], o.w[e]);
                        k += 1;
                    }
                    at += o.count as u32;
                    *end = at;
                }
            });
        self.used = need;
    }

    fn finish(mut self) -> Vec<FlowEntry> {
        self.entries.truncate(self.used);
        self.entries
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Layers of random counts appended from an estimate far too small (so the entries
    /// grow several times, blocks straddling the growth) equal a serial CSR build.
    #[test]
    fn flow_layers_equal_a_serial_build() {
        let mut state = crate::test_random::lcg(99);
        let mut next = move || (state() >> 33) as u32;
        let layers = [1usize, 5000, 9000, 0, 12_345, 3];
        let sites: usize = layers.iter().sum();
        let mut flow = FlowBuilder::new(10);
        let mut starts = vec![0u32; sites + 1];
        let (mut expected, mut expected_starts) = (Vec::new(), vec![0u32]);
        let mut lo = 0;
        for len in layers {
            let outs: Vec<Out> = (0..len)
                .map(|_| {
                    let mut o = Out {
                        count: (next() % 7) as u8,
                        ..Default::default()
                    };
                    for e in 0..o.count as usize {
                        o.src[e] = next();
                        o.w[e] = next() as f32;
                    }
                    o
                })
                .collect();
            flow.push_layer(&outs, &mut starts[lo + 1..lo + len + 1]);
            for o in &outs {
                expected.extend((0..o.count as usize).map(|e| (o.src[e], o.w[e])));
                expected_starts.push(expected.len() as u32);
            }
            lo += len;
        }
        assert!(expected.len() > 40_000, "{} entries", expected.len());
        assert_eq!(starts, expected_starts);
        assert_eq!(flow.finish(), expected);
    }
}
