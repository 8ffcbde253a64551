//! Which texels triangles cover in texture space: the rows of each column a chart takes
//! (for packing), whether a chart's projection covers a texel centre twice, and the
//! coverage of a whole texture space (an atlas's fill, or how much of a mesh's own UVs
//! overlap).

use super::{Atlas, FlatChart, GUTTER};

/// Whether texel centre `c` lies strictly inside the triangle `q` (either orientation),
/// decided exactly: two triangles that share an edge never both hold a centre on it.
#[inline]
fn strictly_inside(q: &[[f64; 2]; 3], c: [f64; 2]) -> bool {
    let pt = |p: [f64; 2]| robust::Coord { x: p[0], y: p[1] };
    let s = [(0, 1), (1, 2), (2, 0)].map(|(a, b)| robust::orient2d(pt(q[a]), pt(q[b]), pt(c)));
    (s[0] > 0.0 && s[1] > 0.0 && s[2] > 0.0) || (s[0] < 0.0 && s[1] < 0.0 && s[2] < 0.0)
}

/// Calls `f(x, y)` for every texel centre `(x + 0.5, y + 0.5)` strictly inside `q` (texel
/// coordinates), `x` and `y` possibly outside any map.
fn centres_in(q: &[[f64; 2]; 3], mut f: impl FnMut(i64, i64)) {
    if q.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
        return;
    }
    let lo = [0, 1].map(|a| q.iter().map(|p| p[a]).fold(f64::INFINITY, f64::min));
    let hi = [0, 1].map(|a| q.iter().map(|p| p[a]).fold(f64::NEG_INFINITY, f64::max));
    let (x0, x1) = ((lo[0] - 0.5).ceil() as i64, (hi[0] - 0.5).floor() as i64);
    let (y0, y1) = ((lo[1] - 0.5).ceil() as i64, (hi[1] - 0.5).floor() as i64);
    for y in y0..=y1 {
        for x in x0..=x1 {
            if strictly_inside(q, [x as f64 + 0.5, y as f64 + 0.5]) {
                f(x, y);
            }
        }
    }
}

/// Whether any texel centre lies strictly inside two of the triangles (texel coordinates).
pub(crate) fn overlaps(tris: &[[[f64; 2]; 3]]) -> bool {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in tris.iter().flatten() {
        for a in 0..2 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let (ox, oy) = (lo[0].floor() as i64 - 1, lo[1].floor() as i64 - 1);
    let w = (hi[0].ceil() as i64 - ox + 2) as usize;
    let h = (hi[1].ceil() as i64 - oy + 2) as usize;
    let mut seen = vec![0u64; (w * h).div_ceil(64)];
    let mut twice = false;
    for q in tris {
        centres_in(q, |x, y| {
            let i = (x - ox) as usize + w * (y - oy) as usize;
            let (word, bit) = (i / 64, 1u64 << (i % 64));
            twice |= seen[word] & bit != 0;
            seen[word] |= bit;
        });
        if twice {
            return true;
        }
    }
    false
}

/// Per column of a chart `size[0]` texels wide, the rows `[first, last + 1)` its triangles
/// touch (any part of a texel), widened by [`GUTTER`] texels each way and across
/// neighbouring columns; columns nothing touches are `[0, 0)`.
pub(crate) fn column_rows(tris: &[[[f64; 2]; 3]], size: [u32; 2]) -> Vec<[u32; 2]> {
    let w = size[0] as usize;
    let mut raw = vec![[u32::MAX, 0u32]; w];
    for q in tris {
        let x_lo = q.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
        let x_hi = q.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
        let c0 = (x_lo.floor().max(0.0) as usize).min(w - 1);
        let c1 = (x_hi.floor().max(0.0) as usize).min(w - 1);
        for c in c0..=c1 {
            // the triangle's y range within the slab [c, c + 1]: its corners there and its
            // edges' crossings of the slab's sides
            let (a, b) = (c as f64, c as f64 + 1.0);
            let (mut ylo, mut yhi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..3 {
                let (p, r) = (q[k], q[(k + 1) % 3]);
                if p[0] >= a && p[0] <= b {
                    ylo = ylo.min(p[1]);
                    yhi = yhi.max(p[1]);
                }
                for x in [a, b] {
                    if (p[0] - x) * (r[0] - x) < 0.0 {
                        let y = p[1] + (x - p[0]) / (r[0] - p[0]) * (r[1] - p[1]);
                        ylo = ylo.min(y);
                        yhi = yhi.max(y);
                    }
                }
            }
            if ylo <= yhi {
                let e = &mut raw[c];
                e[0] = e[0].min(ylo.floor().max(0.0) as u32);
                e[1] = e[1].max(yhi.floor().max(0.0) as u32 + 1);
            }
        }
    }
    let g = GUTTER as usize;
    (0..w)
        .map(|c| {
            let (mut lo, mut hi) = (u32::MAX, 0u32);
            for r in &raw[c.saturating_sub(g)..(c + g + 1).min(w)] {
                if r[0] < r[1] {
                    lo = lo.min(r[0]);
                    hi = hi.max(r[1]);
                }
            }
            if lo < hi {
                [lo.saturating_sub(GUTTER), (hi + GUTTER).min(size[1])]
            } else {
                [0, 0]
            }
        })
        .collect()
}

/// How triangles cover a `width` x `height` texture space, counted at texel centres (a
/// texel is covered where its centre lies strictly inside a triangle; coordinates outside
/// [0, 1) repeat, as glTF's REPEAT wrap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coverage {
    /// Texel centres inside at least one triangle.
    pub covered: u64,
    /// Texel centres inside two triangles or more.
    pub shared: u64,
    /// The sum over triangles of the centres each holds.
    pub total: u64,
    /// Texels of the map.
    pub texels: u64,
}

impl Coverage {
    /// The share of the triangles' texels that lie on a texel another triangle covers too:
    /// `1 - covered / total` (0 for a layout that never overlaps, 0.5 where every texel is
    /// painted from two places, as mirrored halves are).
    pub fn overlap(&self) -> f64 {
        if self.total == 0 {
            0.0
        } else {
            1.0 - self.covered as f64 / self.total as f64
        }
    }

    /// The share of the map's texels covered.
    pub fn used(&self) -> f64 {
        self.covered as f64 / self.texels.max(1) as f64
    }
}

/// The coverage of the triangles `uv` (texture coordinates) at `width` x `height` texels.
pub fn coverage(width: u32, height: u32, uv: impl Iterator<Item = [[f64; 2]; 3]>) -> Coverage {
    let (w, h) = (width as i64, height as i64);
    let mut count = vec![0u8; (w * h) as usize];
    let mut total = 0u64;
    for t in uv {
        let q = t.map(|p| [p[0] * w as f64, p[1] * h as f64]);
        // a triangle spanning more than the map many times over is counted once a texel
        let span = [0, 1].map(|a| {
            q.iter().map(|p| p[a]).fold(f64::NEG_INFINITY, f64::max)
                - q.iter().map(|p| p[a]).fold(f64::INFINITY, f64::min)
        });
        if !(span[0] <= 4.0 * w as f64 && span[1] <= 4.0 * h as f64) {
            continue;
        }
        centres_in(&q, |x, y| {
            let i = (x.rem_euclid(w) + w * y.rem_euclid(h)) as usize;
            count[i] = count[i].saturating_add(1);
            total += 1;
        });
    }
    let covered = count.iter().filter(|&&c| c > 0).count() as u64;
    let shared = count.iter().filter(|&&c| c > 1).count() as u64;
    Coverage {
        covered,
        shared,
        total,
        texels: (w * h) as u64,
    }
}

/// The charts (indices into `charts`, increasing) with a texel centre of the atlas's map
/// strictly inside two triangles.
pub(crate) fn charts_sharing_texels(atlas: &Atlas, charts: &[FlatChart]) -> Vec<usize> {
    let [w, h] = atlas.size.map(|s| s as i64);
    let mut owner = vec![u32::MAX; (w * h) as usize];
    let mut bad = Vec::new();
    for (ci, c) in charts.iter().enumerate() {
        for &t in &c.triangles {
            let Some(q) = atlas.triangle_uv(t as usize) else {
                continue;
            };
            let q = q.map(|p| [p[0] * w as f64, p[1] * h as f64]);
            centres_in(&q, |x, y| {
                if !(0..w).contains(&x) || !(0..h).contains(&y) {
                    return;
                }
                let o = &mut owner[(x + w * y) as usize];
                if *o != u32::MAX {
                    bad.push(ci);
                    bad.push(*o as usize);
                }
                *o = ci as u32;
            });
        }
    }
    bad.sort_unstable();
    bad.dedup();
    bad
}
